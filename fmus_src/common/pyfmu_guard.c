/* The binary of cosim's Python FMUs: a guard in front of PythonFMU's exporter.
 *
 * PythonFMU (pythonfmu-export, 0.7) handles a Python exception by releasing the instance's
 * Python objects and returning fmi2Fatal; a master that calls the instance again (ecos
 * applies its start values after a failed fmi2SetupExperiment) then dereferences freed
 * objects and crashes, and fmi2FreeInstance releases them a second time (a corrupted heap
 * at exit). A failed fmi2Instantiate returns NULL, which some masters do not check.
 *
 * This guard loads the exporter (<this library>_pythonfmu.so, beside it) and forwards every
 * FMI 2.0 call. cosim's Python FMUs let no exception reach the exporter: a failure is logged
 * with the status fmi2Error or fmi2Fatal (fmus_src/common/runtime.py), and the guard, which
 * stands between the exporter and the master's logger, sees it. From the first failure (or
 * a failed fmi2Instantiate) every call on the instance returns fmi2Error, with a message
 * naming the FMU and the failure, without reaching the exporter; fmi2FreeInstance frees
 * only the guard when the exporter already released the instance. So a failed FMU says why,
 * through the master's logger and on stderr, in any master, and never crashes it.
 *
 * The guard also serves a stepping instance's gets and sets itself, from arrays the model
 * made for it (the bridge, fmus_src/common/runtime.py: _Bridge): the exporter calls into
 * Python for each (about 3 us a call); the arrays answer in nanoseconds, without the GIL.
 * fmi2DoStep calls the model's _cosim_step, which takes the inputs set since the last step,
 * steps and writes the outputs back. What the arrays cannot serve (a String, a parameter,
 * a value reference they do not hold, initialization mode) goes to the exporter as before.
 * Python's functions are found in the process (dlsym): in a process without Python (where
 * the exporter cannot run either) the guard has no bridge and still says why it failed. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* the bridge's layout: must equal _BridgeStruct in fmus_src/common/runtime.py */
#define BRIDGE_ABI 2
enum { K_REAL = 1, K_INTEGER = 2, K_BOOLEAN = 3, K_TYPE = 3, K_INPUT = 4 };
typedef struct {
    int32_t abi;
    int32_t active; /* 1: stepping, the arrays hold every value */
    int32_t nvr;
    int32_t dirty;  /* bit 1 << kind: an input of that kind set since the last step */
    const int32_t *slot;
    const uint8_t *kind;
    double *real;
    int32_t *integer;
    int32_t *boolean;
    /* the model's quiescence: while real[wake_slot] < wake_below (an input), a step would
     * change nothing (the model said so after its last step), and fmi2DoStep only counts it
     * in skipped, for the model to account for when it next runs; -1: the model steps */
    int32_t wake_slot;
    int32_t reserved;
    double wake_below;
    int64_t skipped;
} Bridge;

typedef struct {
    fmi2Component real;
    Bridge *br;    /* the model's arrays (NULL: no bridge) */
    void *step;    /* PyObject*: the model's bound _cosim_step (a reference the guard holds) */
    int failed;
    /* the exporter released the instance's Python objects (an exception reached it) */
    int released;
    int refusals;
    char why[512];
    char name[256];
    fmi2CallbackFunctions cb;   /* the master's */
    fmi2CallbackFunctions mine; /* given to the exporter: its messages pass through the guard */
} Guard;

static void *lib;
static char lib_error[1024];

#define REAL(f) static f##TYPE *r_##f
REAL(fmi2GetTypesPlatform); REAL(fmi2GetVersion); REAL(fmi2SetDebugLogging); REAL(fmi2Instantiate);
REAL(fmi2FreeInstance); REAL(fmi2SetupExperiment); REAL(fmi2EnterInitializationMode);
REAL(fmi2ExitInitializationMode); REAL(fmi2Terminate); REAL(fmi2Reset); REAL(fmi2GetReal); REAL(fmi2GetInteger);
REAL(fmi2GetBoolean); REAL(fmi2GetString); REAL(fmi2SetReal); REAL(fmi2SetInteger); REAL(fmi2SetBoolean);
REAL(fmi2SetString); REAL(fmi2GetFMUstate); REAL(fmi2SetFMUstate); REAL(fmi2FreeFMUstate);
REAL(fmi2SerializedFMUstateSize); REAL(fmi2SerializeFMUstate); REAL(fmi2DeSerializeFMUstate);
REAL(fmi2GetDirectionalDerivative); REAL(fmi2SetRealInputDerivatives); REAL(fmi2GetRealOutputDerivatives);
REAL(fmi2DoStep); REAL(fmi2CancelStep); REAL(fmi2GetStatus); REAL(fmi2GetRealStatus); REAL(fmi2GetIntegerStatus);
REAL(fmi2GetBooleanStatus); REAL(fmi2GetStringStatus);

static int load(void) {
    if (lib) return 1;
    Dl_info info;
    char path[4096];
    if (!dladdr((void *)&load, &info) || !info.dli_fname) {
        snprintf(lib_error, sizeof lib_error, "cannot locate its own binary");
        return 0;
    }
    size_t n = strlen(info.dli_fname);
    if (n < 3 || n + 16 > sizeof path) return 0;
    memcpy(path, info.dli_fname, n - 3); /* strip ".so" */
    strcpy(path + n - 3, "_pythonfmu.so");
    /* never unloaded: the exporter's embedded interpreter must not be finalized under the master */
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!lib) {
        snprintf(lib_error, sizeof lib_error, "cannot load PythonFMU's exporter %s: %s", path, dlerror());
        return 0;
    }
#define GET(f) r_##f = (f##TYPE *)dlsym(lib, #f)
    GET(fmi2GetTypesPlatform); GET(fmi2GetVersion); GET(fmi2SetDebugLogging); GET(fmi2Instantiate);
    GET(fmi2FreeInstance); GET(fmi2SetupExperiment); GET(fmi2EnterInitializationMode);
    GET(fmi2ExitInitializationMode); GET(fmi2Terminate); GET(fmi2Reset); GET(fmi2GetReal); GET(fmi2GetInteger);
    GET(fmi2GetBoolean); GET(fmi2GetString); GET(fmi2SetReal); GET(fmi2SetInteger); GET(fmi2SetBoolean);
    GET(fmi2SetString); GET(fmi2GetFMUstate); GET(fmi2SetFMUstate); GET(fmi2FreeFMUstate);
    GET(fmi2SerializedFMUstateSize); GET(fmi2SerializeFMUstate); GET(fmi2DeSerializeFMUstate);
    GET(fmi2GetDirectionalDerivative); GET(fmi2SetRealInputDerivatives); GET(fmi2GetRealOutputDerivatives);
    GET(fmi2DoStep); GET(fmi2CancelStep); GET(fmi2GetStatus); GET(fmi2GetRealStatus); GET(fmi2GetIntegerStatus);
    GET(fmi2GetBooleanStatus); GET(fmi2GetStringStatus);
    if (!r_fmi2Instantiate) {
        snprintf(lib_error, sizeof lib_error, "PythonFMU's exporter %s has no fmi2Instantiate", path);
        return 0;
    }
    return 1;
}

/* -- Python, found in the process ------------------------------------------------------ */

typedef void PyObject;
static struct {
    int tried, ok;
    int (*IsInitialized)(void);
    int (*Ensure)(void);
    void (*Release)(int);
    PyObject *(*SysGet)(const char *);
    PyObject *(*LongFromUL)(unsigned long);
    PyObject *(*DictGet)(PyObject *, PyObject *);
    int (*DictDel)(PyObject *, PyObject *);
    PyObject *(*CallObject)(PyObject *, PyObject *);
    PyObject *(*CallMethod)(PyObject *, const char *, const char *, ...);
    PyObject *(*CallFunction)(PyObject *, const char *, ...);
    PyObject *(*GetAttr)(PyObject *, const char *);
    void *(*LongAsVoidPtr)(PyObject *);
    long (*LongAsLong)(PyObject *);
    void (*DecRef)(PyObject *);
    void (*ErrClear)(void);
    void (*ErrPrint)(void);
    PyObject *None;
} py;

static int python(void) {
    if (py.tried) return py.ok;
    py.tried = 1;
#define SYM(field, name) if (!(*(void **)&py.field = dlsym(RTLD_DEFAULT, name))) return 0
    SYM(IsInitialized, "Py_IsInitialized"); SYM(Ensure, "PyGILState_Ensure"); SYM(Release, "PyGILState_Release");
    SYM(SysGet, "PySys_GetObject"); SYM(LongFromUL, "PyLong_FromUnsignedLong"); SYM(DictGet, "PyDict_GetItem");
    SYM(DictDel, "PyDict_DelItem"); SYM(CallObject, "PyObject_CallObject"); SYM(CallMethod, "PyObject_CallMethod");
    SYM(CallFunction, "PyObject_CallFunction"); SYM(GetAttr, "PyObject_GetAttrString");
    SYM(LongAsVoidPtr, "PyLong_AsVoidPtr"); SYM(LongAsLong, "PyLong_AsLong"); SYM(DecRef, "Py_DecRef");
    SYM(ErrClear, "PyErr_Clear"); SYM(ErrPrint, "PyErr_Print"); SYM(None, "_Py_NoneStruct");
#undef SYM
    py.ok = 1;
    return 1;
}

/* Find the instance the model announced as it was built in this thread (runtime.py:
 * _announce) and take its arrays and its step; without them the guard forwards everything. */
static void bind(Guard *g) {
    if (!python() || !py.IsInitialized()) return;
    int gil = py.Ensure();
    PyObject *pending = py.SysGet("_cosim_bridge_pending"); /* borrowed */
    PyObject *key = pending ? py.LongFromUL((unsigned long)pthread_self()) : NULL;
    PyObject *ref = key ? py.DictGet(pending, key) : NULL; /* borrowed */
    PyObject *obj = ref ? py.CallObject(ref, NULL) : NULL;
    if (ref) py.DictDel(pending, key);
    if (obj && obj != py.None) {
        PyObject *addr = py.CallMethod(obj, "_cosim_bind", "is", BRIDGE_ABI, g->name);
        Bridge *br = addr ? (Bridge *)py.LongAsVoidPtr(addr) : NULL;
        void *step = br ? py.GetAttr(obj, "_cosim_step") : NULL;
        if (br && step && br->abi == BRIDGE_ABI) {
            g->br = br;
            g->step = step;
        } else if (step) {
            py.DecRef(step);
        }
        if (addr) py.DecRef(addr);
    }
    if (obj) py.DecRef(obj);
    if (key) py.DecRef(key);
    py.ErrClear();
    py.Release(gil);
}

static void unbind(Guard *g) {
    if (g->step && py.IsInitialized()) {
        int gil = py.Ensure();
        py.DecRef(g->step);
        py.Release(gil);
    }
    g->step = NULL;
    g->br = NULL;
}

/* whether the arrays hold every one of vr[] as a `kind` (and, for a set, as an input) */
static int served(const Guard *g, const fmi2ValueReference vr[], size_t n, int kind, int set) {
    const Bridge *b = g->br;
    if (!b || !b->active || g->failed || (n && !vr)) return 0;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= (fmi2ValueReference)b->nvr) return 0;
        uint8_t k = b->kind[vr[i]];
        if ((k & K_TYPE) != kind || (set && !(k & K_INPUT))) return 0;
    }
    return 1;
}

static void tell(Guard *g, fmi2Status st, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    fprintf(stderr, "[%s] %s\n", g->name, buf);
    if (g->cb.logger) g->cb.logger(g->cb.componentEnvironment, g->name, st, "logStatusError", "%s", buf);
}

static fmi2Status refused(Guard *g, const char *f) {
    if (!g) { /* a master that calls a failed (NULL) instance */
        static int told;
        if (told++ < 3) fprintf(stderr, "%s called on an instance that failed to instantiate: refused\n", f);
        return fmi2Error;
    }
    if (g->refusals++ < 3)
        tell(g, fmi2Error, "%s refused: the FMU failed earlier (%s); free it and instantiate it anew%s", f,
             g->why, g->refusals == 3 ? " (further refusals are not reported)" : "");
    return fmi2Error;
}

/* the exporter's messages, on their way to the master's logger: an error or fatal one marks
 * the instance failed (its message is its reason) */
static void watch(fmi2ComponentEnvironment env, fmi2String name, fmi2Status st, fmi2String cat, fmi2String fmt,
                  ...) {
    Guard *g = (Guard *)env;
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt ? fmt : "", ap);
    va_end(ap);
    if ((st == fmi2Error || st == fmi2Fatal) && !g->failed) {
        g->failed = 1;
        snprintf(g->why, sizeof g->why, "%s", buf);
        if (strstr(buf, "Fatal py exception")) g->released = 1;
    }
    if (g->cb.logger) g->cb.logger(g->cb.componentEnvironment, name, st, cat, "%s", buf);
}

static fmi2Status seen(Guard *g, const char *f, fmi2Status st) {
    if ((st == fmi2Error || st == fmi2Fatal) && !g->failed) {
        g->failed = 1;
        snprintf(g->why, sizeof g->why, "%s returned %s", f, st == fmi2Fatal ? "fmi2Fatal" : "fmi2Error");
    }
    if (st == fmi2Fatal) g->released = 1;
    /* a failure the model logged but returned from: an error all the same */
    return g->failed && st < fmi2Error ? fmi2Error : st;
}

#define G ((Guard *)c)
#define FORWARD(f, ...)                                                              \
    do {                                                                             \
        if (!G || G->failed || !r_##f) return refused(G, #f);                        \
        return seen(G, #f, r_##f(G->real, __VA_ARGS__));                             \
    } while (0)
#define FORWARD0(f)                                                                  \
    do {                                                                             \
        if (!G || G->failed || !r_##f) return refused(G, #f);                        \
        return seen(G, #f, r_##f(G->real));                                          \
    } while (0)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Guard *g = (Guard *)calloc(1, sizeof(Guard));
    if (!g) return NULL;
    snprintf(g->name, sizeof g->name, "%s", name ? name : "");
    if (cb) g->cb = *cb;
    g->mine = g->cb;
    g->mine.logger = watch;
    g->mine.componentEnvironment = g;
    if (!load()) {
        tell(g, fmi2Fatal, "fmi2Instantiate failed: %s", lib_error);
        free(g);
        return NULL;
    }
    g->real = r_fmi2Instantiate(name, type, guid, resources, &g->mine, visible, logging);
    if (g->real && !g->failed && r_fmi2GetReal) {
        /* an empty read: the exporter delivers what the model logged while it was built */
        fmi2Real none = 0.0;
        r_fmi2GetReal(g->real, NULL, 0, &none);
    }
    if (g->real && !g->failed) bind(g);
    if (!g->real || g->failed) {
        /* NULL, as the standard says; every function of this binary answers NULL with fmi2Error */
        if (g->failed) /* the FMU's own message went to the master's logger: stderr only */
            fprintf(stderr, "[%s] fmi2Instantiate failed: %s\n", g->name, g->why);
        else
            tell(g, fmi2Fatal, "fmi2Instantiate failed (the FMU's message is above)");
        if (g->real && !g->released && r_fmi2FreeInstance) r_fmi2FreeInstance(g->real);
        free(g);
        return NULL;
    }
    return g;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!G) return;
    unbind(G);
    if (G->real && !G->released && r_fmi2FreeInstance) r_fmi2FreeInstance(G->real);
    /* an instance whose Python objects the exporter released already: not twice */
    free(G);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    FORWARD(fmi2SetDebugLogging, on, n, cat);
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real tv, fmi2Real t0, fmi2Boolean stop,
                               fmi2Real t1) {
    FORWARD(fmi2SetupExperiment, tol, tv, t0, stop, t1);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { FORWARD0(fmi2EnterInitializationMode); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { FORWARD0(fmi2ExitInitializationMode); }
fmi2Status fmi2Terminate(fmi2Component c) {
    if (G && G->failed) return fmi2Error; /* the master cleaning up: it knows already */
    FORWARD0(fmi2Terminate);
}
fmi2Status fmi2Reset(fmi2Component c) {
    if (!G || G->failed || !r_fmi2Reset) return refused(G, "fmi2Reset");
    unbind(G); /* the exporter may build the model anew: its new arrays are taken after */
    fmi2Status st = seen(G, "fmi2Reset", r_fmi2Reset(G->real));
    if (st <= fmi2Warning) bind(G);
    return st;
}

/* the arrays' values, while stepping; anything else through the exporter */
#define SERVE_GET(kind, arr)                                                            \
    do {                                                                                \
        if (G && served(G, vr, n, kind, 0)) {                                           \
            const Bridge *b = G->br;                                                    \
            for (size_t i = 0; i < n; i++) v[i] = b->arr[b->slot[vr[i]]];               \
            return fmi2OK;                                                              \
        }                                                                               \
    } while (0)
#define SERVE_SET(kind, arr, conv)                                                      \
    do {                                                                                \
        if (G && served(G, vr, n, kind, 1)) {                                           \
            Bridge *b = G->br;                                                          \
            for (size_t i = 0; i < n; i++) b->arr[b->slot[vr[i]]] = conv(v[i]);         \
            if (n) b->dirty |= 1 << kind;                                               \
            return fmi2OK;                                                              \
        }                                                                               \
    } while (0)
#define AS_IS(x) (x)
#define TRUTH(x) ((x) != fmi2False)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    SERVE_GET(K_REAL, real);
    FORWARD(fmi2GetReal, vr, n, v);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    SERVE_GET(K_INTEGER, integer);
    FORWARD(fmi2GetInteger, vr, n, v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    SERVE_GET(K_BOOLEAN, boolean);
    FORWARD(fmi2GetBoolean, vr, n, v);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    FORWARD(fmi2GetString, vr, n, v);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    SERVE_SET(K_REAL, real, AS_IS);
    FORWARD(fmi2SetReal, vr, n, v);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    SERVE_SET(K_INTEGER, integer, AS_IS);
    FORWARD(fmi2SetInteger, vr, n, v);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    SERVE_SET(K_BOOLEAN, boolean, TRUTH);
    FORWARD(fmi2SetBoolean, vr, n, v);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    FORWARD(fmi2SetString, vr, n, v);
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { FORWARD(fmi2GetFMUstate, s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { FORWARD(fmi2SetFMUstate, s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { FORWARD(fmi2FreeFMUstate, s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    FORWARD(fmi2SerializedFMUstateSize, s, n);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    FORWARD(fmi2SerializeFMUstate, s, b, n);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    FORWARD(fmi2DeSerializeFMUstate, b, n, s);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    FORWARD(fmi2GetDirectionalDerivative, u, nu, z, nz, dv, dz);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    FORWARD(fmi2SetRealInputDerivatives, vr, n, o, v);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    FORWARD(fmi2GetRealOutputDerivatives, vr, n, o, v);
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    if (G && !G->failed && G->step && G->br && G->br->active) {
        Bridge *b = G->br;
        if (b->wake_slot >= 0 && b->real[b->wake_slot] < b->wake_below) { /* (NaN: it steps) */
            b->skipped++;
            return fmi2OK;
        }
        int gil = py.Ensure();
        PyObject *r = py.CallFunction(G->step, "dd", t, h);
        long code = r ? py.LongAsLong(r) : -1;
        if (r) py.DecRef(r);
        else py.ErrPrint(); /* cosim's own failure (never the model's: it logs those): on stderr */
        py.Release(gil);
        if (code < 0) {
            G->failed = 1;
            snprintf(G->why, sizeof G->why, "fmi2DoStep at t = %g s: cosim's bridge to the model failed "
                     "(the traceback is on stderr)", t);
            tell(G, fmi2Error, "%s", G->why);
            return fmi2Error;
        }
        if (code & 1) { /* the model logged: the exporter delivers its messages (an error fails it) */
            fmi2Real none = 0.0;
            if (r_fmi2GetReal) r_fmi2GetReal(G->real, NULL, 0, &none);
        }
        return seen(G, "fmi2DoStep", (code & 2) ? fmi2Discard : fmi2OK);
    }
    FORWARD(fmi2DoStep, t, h, noSet);
}
fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD0(fmi2CancelStep); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { FORWARD(fmi2GetStatus, s, v); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    FORWARD(fmi2GetRealStatus, s, v);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    FORWARD(fmi2GetIntegerStatus, s, v);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    FORWARD(fmi2GetBooleanStatus, s, v);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    FORWARD(fmi2GetStringStatus, s, v);
}
