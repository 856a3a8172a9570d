/* The functions of OSP's system structures (libcosim's LinearTransformation, Sum and
 * VectorSum) as one FMI 2.0 co-simulation FMU binary, so that a system that uses them runs
 * like any other: cosim/osp/functions.py writes, per function, a modelDescription and a
 * resources/function.txt ("kind inputs dimension factor offset") beside a copy of this
 * library.
 *
 * Value references: Real inputs 0 .. n*d-1 (input i, element j: i*d + j), Real outputs
 * 100000 + j. Outputs follow the inputs at once (direct feed-through, also in
 * Initialization Mode); the state (the inputs) can be saved, restored and serialized. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))
#define OUT0 100000u
enum { LINEAR = 0, SUM = 1, VECTOR_SUM = 2 };

typedef struct {
    int kind, n, d;
    double factor, offset, time;
    double *in;
    const fmi2CallbackFunctions *cb;
    char name[128];
} Fn;

static void say(Fn *f, fmi2Status st, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (f && f->cb && f->cb->logger)
        f->cb->logger(f->cb->componentEnvironment, f->name, st, st == fmi2OK ? "logAll" : "logStatusError", "%s", buf);
    else
        fprintf(stderr, "%s\n", buf);
}

static double out(const Fn *f, int j) {
    if (f->kind == LINEAR) return f->factor * f->in[0] + f->offset;
    double s = 0.0;
    for (int i = 0; i < f->n; i++) s += f->in[i * f->d + j];
    return s;
}

static int n_in(const Fn *f) { return f->n * f->d; }

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)guid; (void)visible; (void)logging;
    Fn tmp = {0};
    tmp.cb = cb;
    snprintf(tmp.name, sizeof tmp.name, "%s", name ? name : "function");
    if (type != fmi2CoSimulation) {
        say(&tmp, fmi2Error, "%s: an OSP function has a co-simulation interface only", tmp.name);
        return NULL;
    }
    char path[4096];
    const char *loc = resources ? resources : "";
    if (strncmp(loc, "file://", 7) == 0) loc += 7;
    if (strncmp(loc, "localhost", 9) == 0) loc += 9;
    snprintf(path, sizeof path, "%s%sfunction.txt", loc, (*loc && loc[strlen(loc) - 1] == '/') ? "" : "/");
    FILE *fp = fopen(path, "r");
    int kind = -1, n = 0, d = 0;
    double factor = 1.0, offset = 0.0;
    if (!fp || fscanf(fp, "%d %d %d %lf %lf", &kind, &n, &d, &factor, &offset) != 5 || kind < 0 || kind > 2 ||
        n < 1 || d < 1) {
        say(&tmp, fmi2Error, "%s: cannot read the function's definition %s", tmp.name, path);
        if (fp) fclose(fp);
        return NULL;
    }
    fclose(fp);
    Fn *f = (Fn *)calloc(1, sizeof(Fn));
    if (!f) return NULL;
    *f = tmp;
    f->kind = kind, f->n = n, f->d = d, f->factor = factor, f->offset = offset;
    f->in = (double *)calloc((size_t)(n * d), sizeof(double));
    if (!f->in) {
        free(f);
        return NULL;
    }
    return f;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Fn *f = (Fn *)c;
    if (!f) return;
    free(f->in);
    free(f);
}

#define CHECK(c) do { if (!(c)) return fmi2Error; } while (0)

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)on; (void)n; (void)cat; CHECK(c); return fmi2OK;
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real tv, fmi2Real t0, fmi2Boolean stop,
                                      fmi2Real t1) {
    (void)tol; (void)tv; (void)stop; (void)t1; CHECK(c); ((Fn *)c)->time = t0; return fmi2OK;
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { CHECK(c); return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { CHECK(c); return fmi2OK; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { CHECK(c); return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Fn *f = (Fn *)c;
    CHECK(f);
    memset(f->in, 0, sizeof(double) * (size_t)n_in(f));
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real v[]) {
    Fn *f = (Fn *)c;
    CHECK(f);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] < (unsigned)n_in(f)) v[k] = f->in[vr[k]];
        else if (vr[k] >= OUT0 && vr[k] < OUT0 + (unsigned)f->d) v[k] = out(f, (int)(vr[k] - OUT0));
        else {
            say(f, fmi2Error, "%s: fmi2GetReal: no variable has value reference %u", f->name, vr[k]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real v[]) {
    Fn *f = (Fn *)c;
    CHECK(f);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= (unsigned)n_in(f)) {
            say(f, fmi2Error, "%s: fmi2SetReal: value reference %u is not an input", f->name, vr[k]);
            return fmi2Error;
        }
        f->in[vr[k]] = v[k];
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)vr; (void)v; CHECK(c); return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)vr; (void)v; CHECK(c); return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr; (void)v; CHECK(c); return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr; (void)v; CHECK(c); return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr; (void)v; CHECK(c); return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)vr; (void)v; CHECK(c); return n ? fmi2Error : fmi2OK;
}

typedef struct { double time; double in[1]; } Saved;

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Fn *f = (Fn *)c;
    CHECK(f && s);
    Saved *sv = *s ? (Saved *)*s : (Saved *)malloc(sizeof(double) * (size_t)(1 + n_in(f)));
    CHECK(sv);
    sv->time = f->time;
    memcpy(sv->in, f->in, sizeof(double) * (size_t)n_in(f));
    *s = sv;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    Fn *f = (Fn *)c;
    CHECK(f && s);
    f->time = ((Saved *)s)->time;
    memcpy(f->in, ((Saved *)s)->in, sizeof(double) * (size_t)n_in(f));
    return fmi2OK;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    if (s && *s) { free(*s); *s = NULL; }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; CHECK(c && n); *n = sizeof(double) * (size_t)(1 + n_in((Fn *)c)); return fmi2OK;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    CHECK(c && s && n >= sizeof(double) * (size_t)(1 + n_in((Fn *)c)));
    memcpy(b, s, sizeof(double) * (size_t)(1 + n_in((Fn *)c)));
    return fmi2OK;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    Fn *f = (Fn *)c;
    size_t need = sizeof(double) * (size_t)(1 + n_in(f));
    CHECK(f && s);
    if (n != need) {
        say(f, fmi2Error, "%s: a state of %zu bytes, not %zu: another function's", f->name, n, need);
        return fmi2Error;
    }
    Saved *sv = (Saved *)malloc(need);
    CHECK(sv);
    memcpy(sv, b, need);
    *s = sv;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)noSet; CHECK(c); ((Fn *)c)->time = t + h; return fmi2OK;
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    CHECK(c);
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Fn *)c)->time;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    CHECK(c);
    if (s != fmi2Terminated) return fmi2Discard;
    *v = 0;
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
