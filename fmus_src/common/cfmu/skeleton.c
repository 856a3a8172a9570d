/* cosim's generic C FMU skeleton: the FMI 2.0 / FMI 3.0 layer, written once, around a
 * model that follows model.h. Model exchange and co-simulation; the state machine of
 * the standard is enforced (a call in the wrong state returns Error and logs why).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

#if FMI_VERSION == 2
#include "fmi2Functions.h"
typedef fmi2Status Status;
#define OK fmi2OK
#define WARNING fmi2Warning
#define DISCARD fmi2Discard
#define ERROR fmi2Error
#else
#include "fmi3Functions.h"
typedef fmi3Status Status;
#define OK fmi3OK
#define WARNING fmi3Warning
#define DISCARD fmi3Discard
#define ERROR fmi3Error
#endif

#ifndef CS_SUBSTEP
#define CS_SUBSTEP 1e-3
#endif

enum {
    S_INSTANTIATED = 1 << 0,
    S_INIT = 1 << 1,
    S_EVENT = 1 << 2,
    S_CONT = 1 << 3,
    S_STEP = 1 << 4,
    S_TERMINATED = 1 << 5,
    S_ERROR = 1 << 6,
};
#define S_ANY (S_INSTANTIATED | S_INIT | S_EVENT | S_CONT | S_STEP | S_TERMINATED | S_ERROR)
#define S_RUNNING (S_INIT | S_EVENT | S_CONT | S_STEP | S_TERMINATED | S_ERROR)

#define NX N_STATES
#define NZ N_INDICATORS

#if NX > 0
static const unsigned STATE_SLOT[NX] = STATE_SLOTS;
static const unsigned DER_SLOT[NX] = DER_SLOTS;
#ifdef NOMINALS
static const double NOMINAL[NX] = NOMINALS;
#endif
#endif

#ifdef INPUT_SLOTS /* co-simulation: the Real inputs it interpolates (canInterpolateInputs) */
static const unsigned INPUT_SLOT[] = INPUT_SLOTS;
#define N_IN (sizeof(INPUT_SLOT) / sizeof(INPUT_SLOT[0]))
#endif

#ifdef ARRAYS
static const unsigned ARRAY_TABLE[][2] = ARRAYS;
#define N_ARRAYS (sizeof(ARRAY_TABLE) / sizeof(ARRAY_TABLE[0]))
#endif

typedef struct {
    Model m;
    int state;
    int me;
    char name[256];
    char resources[4096];
#if FMI_VERSION == 2
    const fmi2CallbackFunctions *cb;
#else
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
#endif
    int logging;
    int dirty;
    int next_defined;
    double next_time;
    int terminate;
    int states_changed;
    double last_time; /* co-simulation: lastSuccessfulTime */
#ifdef INPUT_SLOTS
    double in_u0[N_IN], in_du[N_IN][2], in_t0; /* the inputs' value and derivatives at the step's start */
#endif
} Instance;

static void say(Instance *inst, Status status, const char *category, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (!inst) return;
    if (status == OK && !inst->logging) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
#if FMI_VERSION == 2
    if (inst->cb && inst->cb->logger)
        inst->cb->logger(inst->cb->componentEnvironment, inst->name, status, category, "%s", buf);
#else
    if (inst->log) inst->log(inst->env, status, category, buf);
#endif
}

static void model_log(Model *m, const char *message) {
    say((Instance *)m->instance, WARNING, "logStatusWarning", "%s", message);
}

static void model_error(Model *m, const char *message) {
    say((Instance *)m->instance, ERROR, "logStatusError", "%s", message);
}

static int allowed(Instance *inst, const char *f, int mask) {
    if (!inst) return 0;
    if (inst->state & mask) return 1;
    say(inst, ERROR, "logStatusError", "%s must not be called in the current state (0x%x).", f, inst->state);
    inst->state = S_ERROR;
    return 0;
}

static Status calculate(Instance *inst) {
    if (inst->dirty) {
        inst->dirty = 0;
        if (model_calculate(&inst->m)) {
            say(inst, ERROR, "logStatusError", "the model failed to compute its outputs at t = %g", inst->m.time);
            return ERROR;
        }
    }
    return OK;
}

/* value reference -> (slot, length) */
static int real_slot(unsigned vr, unsigned *length) {
    *length = 1;
#ifdef ARRAYS
    for (size_t k = 0; k < N_ARRAYS; k++)
        if (ARRAY_TABLE[k][0] == vr) {
            *length = ARRAY_TABLE[k][1];
            break;
        }
#endif
    if (vr < VR_REAL || vr - VR_REAL + *length > (unsigned)N_REAL) return -1;
    return (int)(vr - VR_REAL);
}

static int int_slot(unsigned vr) { return (vr >= VR_INT && vr - VR_INT < (unsigned)N_INT) ? (int)(vr - VR_INT) : -1; }
static int bool_slot(unsigned vr) {
    return (vr >= VR_BOOL && vr - VR_BOOL < (unsigned)N_BOOL) ? (int)(vr - VR_BOOL) : -1;
}

static Status get_reals(Instance *inst, const unsigned vr[], size_t nvr, double v[], size_t nv) {
    size_t k = 0;
    if (calculate(inst) != OK) return ERROR;
    for (size_t j = 0; j < nvr; j++) {
        unsigned len;
        if (vr[j] == 3000 && k < nv) { /* the independent variable */
            v[k++] = inst->m.time;
            continue;
        }
        int s = real_slot(vr[j], &len);
        if (s < 0 || k + len > nv) {
            say(inst, ERROR, "logStatusError", "get: unknown Float64 value reference %u (or too few values)", vr[j]);
            return ERROR;
        }
        for (unsigned e = 0; e < len; e++) v[k++] = inst->m.r[s + (int)e];
    }
    return OK;
}

static Status set_reals(Instance *inst, const unsigned vr[], size_t nvr, const double v[], size_t nv) {
    size_t k = 0;
    for (size_t j = 0; j < nvr; j++) {
        unsigned len;
        int s = real_slot(vr[j], &len);
        if (s < 0 || k + len > nv) {
            say(inst, ERROR, "logStatusError", "set: unknown Float64 value reference %u (or too few values)", vr[j]);
            return ERROR;
        }
        for (unsigned e = 0; e < len; e++) inst->m.r[s + (int)e] = v[k++];
    }
    inst->dirty = 1;
    return OK;
}

static Status get_ints(Instance *inst, const unsigned vr[], size_t nvr, int32_t v[]) {
    if (calculate(inst) != OK) return ERROR;
    for (size_t j = 0; j < nvr; j++) {
        int s = int_slot(vr[j]);
        if (s < 0) {
            say(inst, ERROR, "logStatusError", "get: unknown Int32 value reference %u", vr[j]);
            return ERROR;
        }
        v[j] = inst->m.i[s];
    }
    return OK;
}

static Status set_ints(Instance *inst, const unsigned vr[], size_t nvr, const int32_t v[]) {
    for (size_t j = 0; j < nvr; j++) {
        int s = int_slot(vr[j]);
        if (s < 0) {
            say(inst, ERROR, "logStatusError", "set: unknown Int32 value reference %u", vr[j]);
            return ERROR;
        }
        inst->m.i[s] = v[j];
    }
    inst->dirty = 1;
    return OK;
}

static Status get_bools(Instance *inst, const unsigned vr[], size_t nvr, bool v[]) {
    if (calculate(inst) != OK) return ERROR;
    for (size_t j = 0; j < nvr; j++) {
        int s = bool_slot(vr[j]);
        if (s < 0) {
            say(inst, ERROR, "logStatusError", "get: unknown Boolean value reference %u", vr[j]);
            return ERROR;
        }
        v[j] = inst->m.b[s];
    }
    return OK;
}

static Status set_bools(Instance *inst, const unsigned vr[], size_t nvr, const bool v[]) {
    for (size_t j = 0; j < nvr; j++) {
        int s = bool_slot(vr[j]);
        if (s < 0) {
            say(inst, ERROR, "logStatusError", "set: unknown Boolean value reference %u", vr[j]);
            return ERROR;
        }
        inst->m.b[s] = v[j];
    }
    inst->dirty = 1;
    return OK;
}

/* -- states ------------------------------------------------------------------------ */

static void get_x(Instance *inst, double *x) {
#if NX > 0
    for (int k = 0; k < NX; k++) x[k] = inst->m.r[STATE_SLOT[k]];
#else
    (void)inst; (void)x;
#endif
}

static void set_x(Instance *inst, const double *x) {
#if NX > 0
    for (int k = 0; k < NX; k++) inst->m.r[STATE_SLOT[k]] = x[k];
    inst->dirty = 1;
#else
    (void)inst; (void)x;
#endif
}

static int get_dx(Instance *inst, double *dx) {
#if NX > 0
    if (model_derivatives(&inst->m)) return 1;
    for (int k = 0; k < NX; k++) dx[k] = inst->m.r[DER_SLOT[k]];
#else
    (void)inst; (void)dx;
#endif
    return 0;
}

static void get_z(Instance *inst, double *z) {
#if NZ > 0
    model_indicators(&inst->m, z);
#else
    (void)inst; (void)z;
#endif
}

/* one event iteration step: the model's discrete update */
static int event_update(Instance *inst) {
    int changed = 0, term = 0, defined = 0;
    double next = 0.0;
    if (model_event(&inst->m, &changed, &term, &defined, &next)) return 1;
    inst->dirty = 1;
    inst->states_changed |= changed;
    inst->terminate |= term;
    inst->next_defined = defined;
    inst->next_time = next;
    return 0;
}

/* -- co-simulation: RK4 with event location --------------------------------------------- */

#ifndef HAS_STEP
/* the inputs at the model's time, from their values and derivatives at the step's start */
static void follow_inputs(Instance *inst) {
#ifdef INPUT_SLOTS
    double dt = inst->m.time - inst->in_t0;
    for (unsigned k = 0; k < N_IN; k++)
        inst->m.r[INPUT_SLOT[k]] = inst->in_u0[k] + dt * (inst->in_du[k][0] + 0.5 * dt * inst->in_du[k][1]);
#else
    (void)inst;
#endif
}

static int rk4(Instance *inst, double t, double h, const double *x0, double *x1) {
#if NX > 0
    double k1[NX], k2[NX], k3[NX], k4[NX], y[NX];
    Model *m = &inst->m;
    m->time = t; follow_inputs(inst); set_x(inst, x0); if (get_dx(inst, k1)) return 1;
    for (int j = 0; j < NX; j++) y[j] = x0[j] + 0.5 * h * k1[j];
    m->time = t + 0.5 * h; follow_inputs(inst); set_x(inst, y); if (get_dx(inst, k2)) return 1;
    for (int j = 0; j < NX; j++) y[j] = x0[j] + 0.5 * h * k2[j];
    set_x(inst, y); if (get_dx(inst, k3)) return 1;
    for (int j = 0; j < NX; j++) y[j] = x0[j] + h * k3[j];
    m->time = t + h; follow_inputs(inst); set_x(inst, y); if (get_dx(inst, k4)) return 1;
    for (int j = 0; j < NX; j++) x1[j] = x0[j] + h / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    set_x(inst, x1);
#else
    (void)x0; (void)x1;
    inst->m.time = t + h;
#endif
    return 0;
}

static int crossed(const double *a, const double *b) {
#if NZ > 0
    for (int k = 0; k < NZ; k++)
        if ((a[k] > 0) != (b[k] > 0)) return 1;
#else
    (void)a; (void)b;
#endif
    return 0;
}

static Status cs_step(Instance *inst, double t, double h) {
    double tend = t + h, x0[NX > 0 ? NX : 1], x1[NX > 0 ? NX : 1];
    double z0[NZ > 0 ? NZ : 1], z1[NZ > 0 ? NZ : 1];
    double eps = 1e-12 * (fabs(tend) > 1 ? fabs(tend) : 1);
    Model *m = &inst->m;
    m->time = t;
#ifdef INPUT_SLOTS
    for (unsigned k = 0; k < N_IN; k++) inst->in_u0[k] = m->r[INPUT_SLOT[k]];
    inst->in_t0 = t;
#endif
    while (m->time < tend - eps) {
        double tc = m->time, dt = CS_SUBSTEP;
        if (tc + dt > tend) dt = tend - tc;
        if (inst->next_defined && inst->next_time > tc + eps && inst->next_time < tc + dt) dt = inst->next_time - tc;
        get_x(inst, x0);
        get_z(inst, z0);
        if (rk4(inst, tc, dt, x0, x1)) return ERROR;
        get_z(inst, z1);
        int state_event = crossed(z0, z1);
        if (state_event) { /* bisection on the step for the first crossing */
            double lo = 0.0, hi = dt;
            for (int it = 0; it < 60; it++) {
                double mid = 0.5 * (lo + hi);
                if (rk4(inst, tc, mid, x0, x1)) return ERROR;
                get_z(inst, z1);
                if (crossed(z0, z1)) hi = mid; else lo = mid;
            }
            if (rk4(inst, tc, hi, x0, x1)) return ERROR;
            m->time = tc + hi;
        } else {
            m->time = tc + dt;
        }
        int time_event = inst->next_defined && m->time >= inst->next_time - eps;
        if (state_event || time_event) {
            if (time_event) m->time = inst->next_time;
            if (event_update(inst)) return ERROR;
            if (inst->terminate) {
                inst->last_time = m->time;
                return DISCARD;
            }
        }
    }
    m->time = tend;
    follow_inputs(inst); /* the outputs at the end see the inputs there */
#ifdef INPUT_SLOTS
    for (unsigned k = 0; k < N_IN; k++) inst->in_du[k][0] = inst->in_du[k][1] = 0.0;
#endif
    inst->last_time = tend;
    inst->dirty = 1;
    return OK;
}
#endif

static Status do_cs_step(Instance *inst, double t, double h) {
#ifdef HAS_STEP
    int term = 0;
    int st = model_step(&inst->m, t, h, &term);
    inst->dirty = 1;
    if (term) {
        inst->terminate = 1;
        inst->last_time = inst->m.time;
        return DISCARD;
    }
    inst->m.time = t + h;
    inst->last_time = t + h;
    return (Status)st;
#else
    return cs_step(inst, t, h);
#endif
}

/* -- the FMU state: get, set and serialize (FMI 2.0 section 2.1.8, FMI 3.0 section 2.2.8) --
 *
 * A state is a copy of every value the instance computes with, in one fixed layout of plain
 * values (never a pointer): the slots, the time, the state machine and the event flags, and
 * the model's own memory (MODEL_DATA, of which the first MODEL_DATA_STATE_BYTES bytes are
 * state and the rest scratch; a model whose data holds pointers must say so). The serialized
 * form is that layout's bytes, after a header that names the FMU (a hash of its instantiation
 * token) and the layout's sizes, so a state is only ever restored into the FMU that made it.
 */
#include <stdint.h>

#define STATE_MAGIC 0x53464d43u /* "CMFS" */
#define STATE_VERSION 1u
#ifdef MODEL_DATA
#ifndef MODEL_DATA_STATE_BYTES
#define MODEL_DATA_STATE_BYTES sizeof(MODEL_DATA)
#endif
#else
#define MODEL_DATA_STATE_BYTES 0
#endif

typedef struct {
    uint32_t magic, version, token, n_real, n_int, n_bool, n_data, pad;
    int32_t state, me, dirty, next_defined, terminate, states_changed, initialized, pad2;
    double time, next_time, last_time;
    double r[N_REAL > 0 ? N_REAL : 1];
    int32_t i[N_INT > 0 ? N_INT : 1];
    uint8_t b[N_BOOL > 0 ? N_BOOL : 1];
    unsigned char data[MODEL_DATA_STATE_BYTES > 0 ? MODEL_DATA_STATE_BYTES : 1];
} Saved;

static uint32_t token_hash(void) { /* FNV-1a of the instantiation token */
    uint32_t h = 2166136261u;
    for (const char *p = INSTANTIATION_TOKEN; *p; p++) h = (h ^ (uint8_t)*p) * 16777619u;
    return h;
}

static void state_save(const Instance *inst, Saved *s) {
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->version = STATE_VERSION;
    s->token = token_hash();
    s->n_real = N_REAL;
    s->n_int = N_INT;
    s->n_bool = N_BOOL;
    s->n_data = (uint32_t)MODEL_DATA_STATE_BYTES;
    s->state = inst->state;
    s->me = inst->me;
    s->dirty = inst->dirty;
    s->next_defined = inst->next_defined;
    s->terminate = inst->terminate;
    s->states_changed = inst->states_changed;
    s->initialized = inst->m.initialized;
    s->time = inst->m.time;
    s->next_time = inst->next_time;
    s->last_time = inst->last_time;
#if N_REAL > 0
    memcpy(s->r, inst->m.r, sizeof s->r);
#endif
#if N_INT > 0
    memcpy(s->i, inst->m.i, sizeof s->i);
#endif
    for (int k = 0; k < N_BOOL; k++) s->b[k] = inst->m.b[k] ? 1 : 0;
#ifdef MODEL_DATA
    memcpy(s->data, &inst->m.data, MODEL_DATA_STATE_BYTES);
#endif
}

static void state_load(Instance *inst, const Saved *s) {
    inst->state = s->state;
    inst->me = s->me;
    inst->dirty = s->dirty;
    inst->next_defined = s->next_defined;
    inst->terminate = s->terminate;
    inst->states_changed = s->states_changed;
    inst->m.initialized = s->initialized;
    inst->m.time = s->time;
    inst->next_time = s->next_time;
    inst->last_time = s->last_time;
#if N_REAL > 0
    memcpy(inst->m.r, s->r, sizeof s->r);
#endif
#if N_INT > 0
    memcpy(inst->m.i, s->i, sizeof s->i);
#endif
    for (int k = 0; k < N_BOOL; k++) inst->m.b[k] = s->b[k] != 0;
#ifdef MODEL_DATA
    memcpy(&inst->m.data, s->data, MODEL_DATA_STATE_BYTES);
#endif
}

/* why the bytes are not a state of this FMU (NULL: they are) */
static const char *state_invalid(const Saved *s, size_t n) {
    if (n != sizeof(Saved) || s->magic != STATE_MAGIC) return "it is not a state of a cosim C FMU of this build";
    if (s->version != STATE_VERSION) return "it was saved by another version of the FMU skeleton";
    if (s->token != token_hash()) return "it was saved by another FMU (its instantiation token differs)";
    if (s->n_real != N_REAL || s->n_int != N_INT || s->n_bool != N_BOOL ||
        s->n_data != (uint32_t)MODEL_DATA_STATE_BYTES)
        return "its layout differs from this FMU's";
    return NULL;
}

static Status get_state(Instance *inst, void **state) {
    Saved *s = (Saved *)*state;
    if (!s) s = (Saved *)malloc(sizeof(Saved));
    if (!s) {
        say(inst, ERROR, "logStatusError", "out of memory saving the FMU state");
        return ERROR;
    }
    state_save(inst, s);
    *state = s;
    return OK;
}

static Status set_state(Instance *inst, const void *state) {
    const char *why = state ? state_invalid((const Saved *)state, sizeof(Saved)) : "it is NULL";
    if (why) {
        say(inst, ERROR, "logStatusError", "cannot set the FMU state: %s", why);
        return ERROR;
    }
    state_load(inst, (const Saved *)state);
    return OK;
}

static Status deserialize_state(Instance *inst, const unsigned char *bytes, size_t n, void **state) {
    Saved tmp;
    const char *why;
    if (n != sizeof(Saved)) {
        say(inst, ERROR, "logStatusError", "cannot deserialize the FMU state: %zu bytes, this FMU's are %zu", n,
            sizeof(Saved));
        return ERROR;
    }
    memcpy(&tmp, bytes, n);
    why = state_invalid(&tmp, n);
    if (why) {
        say(inst, ERROR, "logStatusError", "cannot deserialize the FMU state: %s", why);
        return ERROR;
    }
    Saved *s = (Saved *)(*state ? *state : malloc(sizeof(Saved)));
    if (!s) return ERROR;
    memcpy(s, &tmp, sizeof tmp);
    *state = s;
    return OK;
}

/* -- life cycle shared by both versions --------------------------------------------- */

static void resources_from(Instance *inst, const char *location) {
    const char *p = location ? location : "";
    size_t n = 0;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    }
    while (*p && n + 2 < sizeof inst->resources) { /* percent-decoding of the file URI */
        if (*p == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            inst->resources[n++] = (char)strtol(hex, NULL, 16);
            p += 3;
        } else {
            inst->resources[n++] = *p++;
        }
    }
    if (n > 0 && inst->resources[n - 1] != '/') inst->resources[n++] = '/';
    inst->resources[n] = 0;
    inst->m.resources = inst->resources;
}

static Instance *new_instance(const char *name, const char *token, const char *resources, int me, int logging) {
    Instance *inst = (Instance *)calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    snprintf(inst->name, sizeof inst->name, "%s", name ? name : "");
    inst->me = me;
    inst->logging = logging;
    inst->m.instance = inst;
    resources_from(inst, resources);
    (void)token;
    model_start(&inst->m);
    inst->dirty = 1;
    inst->state = S_INSTANTIATED;
    return inst;
}

static Status exit_init(Instance *inst) {
    if (calculate(inst) != OK) return ERROR;
    inst->m.initialized = 1;
    if (inst->me) {
        inst->state = S_EVENT;
        return OK;
    }
    if (event_update(inst)) return ERROR;
    inst->state = S_STEP;
    return OK;
}

/* ===================================================================================== */
#if FMI_VERSION == 2

#define I ((Instance *)c)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)n; (void)cat;
    if (!allowed(I, "fmi2SetDebugLogging", S_ANY)) return fmi2Error;
    I->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)visible;
    if (!cb || !cb->logger) return NULL;
    if (!guid || strcmp(guid, INSTANTIATION_TOKEN) != 0) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError", "wrong GUID %s", guid ? guid : "");
        return NULL;
    }
#if !defined(ME)
    if (type == fmi2ModelExchange) return NULL;
#endif
#if !defined(CS)
    if (type == fmi2CoSimulation) return NULL;
#endif
    Instance *inst = new_instance(name, guid, resources, type == fmi2ModelExchange, logging);
    if (inst) inst->cb = cb;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    if (!allowed(I, "fmi2SetupExperiment", S_INSTANTIATED)) return fmi2Error;
    I->m.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!allowed(I, "fmi2EnterInitializationMode", S_INSTANTIATED)) return fmi2Error;
    I->state = S_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!allowed(I, "fmi2ExitInitializationMode", S_INIT)) return fmi2Error;
    return exit_init(I);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (!allowed(I, "fmi2Terminate", S_EVENT | S_CONT | S_STEP | S_ERROR)) return fmi2Error;
    I->state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (!allowed(I, "fmi2Reset", S_ANY)) return fmi2Error;
    I->m.initialized = 0;
    model_start(&I->m);
    I->dirty = 1;
    I->state = S_INSTANTIATED;
    return fmi2OK;
}

#define GET_MASK (S_INIT | S_EVENT | S_CONT | S_STEP | S_TERMINATED | S_ERROR)
#define SET_MASK (S_INSTANTIATED | S_INIT | S_EVENT | S_CONT | S_STEP)
#define SET_DISCRETE_MASK (S_INSTANTIATED | S_INIT | S_EVENT | S_STEP)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    if (!allowed(I, "fmi2GetReal", GET_MASK)) return fmi2Error;
    return get_reals(I, vr, n, v, n);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    if (!allowed(I, "fmi2GetInteger", GET_MASK)) return fmi2Error;
    return get_ints(I, vr, n, (int32_t *)v);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    bool tmp[64] = {0};
    if (!allowed(I, "fmi2GetBoolean", GET_MASK)) return fmi2Error;
    if (n > 64) return fmi2Error;
    Status st = get_bools(I, vr, n, tmp);
    for (size_t k = 0; k < n && k < 64; k++) v[k] = tmp[k];
    return st;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr; (void)v;
    if (!allowed(I, "fmi2GetString", GET_MASK)) return fmi2Error;
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    if (!allowed(I, "fmi2SetReal", SET_MASK)) return fmi2Error;
    return set_reals(I, vr, n, v, n);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    if (!allowed(I, "fmi2SetInteger", SET_DISCRETE_MASK)) return fmi2Error;
    return set_ints(I, vr, n, (const int32_t *)v);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    bool tmp[64];
    if (!allowed(I, "fmi2SetBoolean", SET_DISCRETE_MASK)) return fmi2Error;
    if (n > 64) return fmi2Error;
    for (size_t k = 0; k < n; k++) tmp[k] = v[k] != 0;
    return set_bools(I, vr, n, tmp);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)vr; (void)v;
    if (!allowed(I, "fmi2SetString", SET_DISCRETE_MASK)) return fmi2Error;
    return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    if (!allowed(I, "fmi2GetFMUstate", S_ANY)) return fmi2Error;
    return get_state(I, s);
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    if (!allowed(I, "fmi2SetFMUstate", S_ANY)) return fmi2Error;
    return set_state(I, s);
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    if (s && *s) {
        free(*s);
        *s = NULL;
    }
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s;
    *n = sizeof(Saved);
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    if (!s || n < sizeof(Saved)) {
        say(I, ERROR, "logStatusError", "fmi2SerializeFMUstate: no state, or a buffer of %zu bytes for %zu", n,
            sizeof(Saved));
        return fmi2Error;
    }
    memcpy(b, s, sizeof(Saved));
    return fmi2OK;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    return deserialize_state(I, (const unsigned char *)b, n, s);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}

/* model exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) {
    if (!allowed(I, "fmi2EnterEventMode", S_EVENT | S_CONT)) return fmi2Error;
    I->state = S_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *ei) {
    if (!allowed(I, "fmi2NewDiscreteStates", S_EVENT)) return fmi2Error;
    I->states_changed = 0;
    if (calculate(I) != OK || event_update(I)) return fmi2Error;
    ei->newDiscreteStatesNeeded = fmi2False;
    ei->terminateSimulation = I->terminate ? fmi2True : fmi2False;
    ei->nominalsOfContinuousStatesChanged = fmi2False;
    ei->valuesOfContinuousStatesChanged = I->states_changed ? fmi2True : fmi2False;
    ei->nextEventTimeDefined = I->next_defined ? fmi2True : fmi2False;
    ei->nextEventTime = I->next_time;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    if (!allowed(I, "fmi2EnterContinuousTimeMode", S_EVENT)) return fmi2Error;
    I->state = S_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter, fmi2Boolean *term) {
    (void)noSet;
    if (!allowed(I, "fmi2CompletedIntegratorStep", S_CONT)) return fmi2Error;
    *enter = fmi2False;
    *term = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    if (!allowed(I, "fmi2SetTime", S_EVENT | S_CONT)) return fmi2Error;
    I->m.time = t;
    I->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (!allowed(I, "fmi2SetContinuousStates", S_CONT)) return fmi2Error;
    if (nx != NX) {
        say(I, ERROR, "logStatusError", "fmi2SetContinuousStates: nx = %zu, expected %d", nx, NX);
        return fmi2Error;
    }
    set_x(I, x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    if (!allowed(I, "fmi2GetDerivatives", S_EVENT | S_CONT | S_TERMINATED | S_ERROR)) return fmi2Error;
    if (nx != NX) {
        say(I, ERROR, "logStatusError", "fmi2GetDerivatives: nx = %zu, expected %d", nx, NX);
        return fmi2Error;
    }
    if (calculate(I) != OK || get_dx(I, dx)) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    if (!allowed(I, "fmi2GetEventIndicators", S_INIT | S_EVENT | S_CONT | S_TERMINATED | S_ERROR)) return fmi2Error;
    if (nz != NZ) {
        say(I, ERROR, "logStatusError", "fmi2GetEventIndicators: nz = %zu, expected %d", nz, NZ);
        return fmi2Error;
    }
    if (calculate(I) != OK) return fmi2Error;
    get_z(I, z);
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (!allowed(I, "fmi2GetContinuousStates", S_INIT | S_EVENT | S_CONT | S_TERMINATED | S_ERROR))
        return fmi2Error;
    if (nx != NX) return fmi2Error;
    get_x(I, x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (!allowed(I, "fmi2GetNominalsOfContinuousStates", S_INSTANTIATED | S_EVENT | S_CONT | S_TERMINATED | S_ERROR))
        return fmi2Error;
    if (nx != NX) return fmi2Error;
    for (size_t k = 0; k < nx; k++) {
#if NX > 0 && defined(NOMINALS)
        x[k] = NOMINAL[k];
#else
        x[k] = 1.0;
#endif
    }
    return fmi2OK;
}

/* co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
#ifdef INPUT_SLOTS
    if (!allowed(I, "fmi2SetRealInputDerivatives", S_INSTANTIATED | S_INIT | S_STEP)) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        unsigned k = 0;
        while (k < N_IN && VR_REAL + INPUT_SLOT[k] != vr[i]) k++;
        if (k == N_IN || o[i] < 1 || o[i] > 2) {
            say(I, ERROR, "logStatusError", "fmi2SetRealInputDerivatives: vr %u order %d is not an input's first or second derivative", (unsigned)vr[i], (int)o[i]);
            return fmi2Error;
        }
        I->in_du[k][o[i] - 1] = v[i];
    }
    return fmi2OK;
#else
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
#endif
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)noSet;
    if (!allowed(I, "fmi2DoStep", S_STEP)) return fmi2Error;
    if (fabs(t - I->m.time) > 1e-9 * (1 + fabs(t))) {
        say(I, ERROR, "logStatusError", "fmi2DoStep: currentCommunicationPoint %g is not the FMU's time %g", t, I->m.time);
        return fmi2Error;
    }
    return do_cs_step(I, t, h);
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = I->last_time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    if (s != fmi2Terminated) return fmi2Discard;
    *v = I->terminate ? fmi2True : fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}

#undef I
/* ===================================================================================== */
#else /* FMI 3.0 */

#define I ((Instance *)instance)

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String cat[]) {
    (void)n; (void)cat;
    if (!allowed(I, "fmi3SetDebugLogging", S_ANY)) return fmi3Error;
    I->logging = on;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean logging,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)visible;
#if !defined(ME)
    (void)name; (void)token; (void)resources; (void)logging; (void)env; (void)log;
    return NULL;
#else
    if (!token || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "wrong instantiation token");
        return NULL;
    }
    Instance *inst = new_instance(name, token, resources, 1, logging);
    if (inst) { inst->env = env; inst->log = log; }
    return inst;
#endif
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean logging, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed, const fmi3ValueReference req[],
                                         size_t nReq, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update) {
    (void)visible; (void)eventModeUsed; (void)earlyReturnAllowed; (void)req; (void)nReq; (void)update;
#if !defined(CS)
    (void)name; (void)token; (void)resources; (void)logging; (void)env; (void)log;
    return NULL;
#else
    if (!token || strcmp(token, INSTANTIATION_TOKEN) != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "wrong instantiation token");
        return NULL;
    }
    Instance *inst = new_instance(name, token, resources, 0, logging);
    if (inst) { inst->env = env; inst->log = log; }
    return inst;
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback cu, fmi3LockPreemptionCallback lp,
                                               fmi3UnlockPreemptionCallback up) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)env; (void)log;
    (void)cu; (void)lp; (void)up;
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDef, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDef, fmi3Float64 stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    if (!allowed(I, "fmi3EnterInitializationMode", S_INSTANTIATED)) return fmi3Error;
    I->m.time = start;
    I->state = S_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    if (!allowed(I, "fmi3ExitInitializationMode", S_INIT)) return fmi3Error;
    return exit_init(I);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    if (!allowed(I, "fmi3EnterEventMode", S_EVENT | S_CONT)) return fmi3Error;
    I->state = S_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    if (!allowed(I, "fmi3Terminate", S_EVENT | S_CONT | S_STEP | S_ERROR)) return fmi3Error;
    I->state = S_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    if (!allowed(I, "fmi3Reset", S_ANY)) return fmi3Error;
    I->m.initialized = 0;
    model_start(&I->m);
    I->dirty = 1;
    I->state = S_INSTANTIATED;
    return fmi3OK;
}

#define GET_MASK (S_INIT | S_EVENT | S_CONT | S_STEP | S_TERMINATED | S_ERROR)
#define SET_MASK (S_INSTANTIATED | S_INIT | S_EVENT | S_CONT | S_STEP)
#define SET_DISCRETE_MASK (S_INSTANTIATED | S_INIT | S_EVENT | S_STEP)

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 v[],
                          size_t nv) {
    if (!allowed(I, "fmi3GetFloat64", GET_MASK)) return fmi3Error;
    return get_reals(I, vr, nvr, v, nv);
}
fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 v[], size_t nv) {
    if (!allowed(I, "fmi3SetFloat64", SET_MASK)) return fmi3Error;
    return set_reals(I, vr, nvr, v, nv);
}
fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 v[], size_t nv) {
    (void)nv;
    if (!allowed(I, "fmi3GetInt32", GET_MASK)) return fmi3Error;
    return get_ints(I, vr, nvr, v);
}
fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 v[],
                        size_t nv) {
    (void)nv;
    if (!allowed(I, "fmi3SetInt32", SET_DISCRETE_MASK)) return fmi3Error;
    return set_ints(I, vr, nvr, v);
}
fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean v[],
                          size_t nv) {
    (void)nv;
    if (!allowed(I, "fmi3GetBoolean", GET_MASK)) return fmi3Error;
    return get_bools(I, vr, nvr, v);
}
fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean v[], size_t nv) {
    (void)nv;
    if (!allowed(I, "fmi3SetBoolean", SET_DISCRETE_MASK)) return fmi3Error;
    return set_bools(I, vr, nvr, v);
}

#define UNSUPPORTED_GET(T, CT)                                                                          \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, CT v[],    \
                          size_t nv) {                                                                 \
        (void)vr; (void)v; (void)nv;                                                                   \
        if (!allowed(I, "fmi3Get" #T, GET_MASK)) return fmi3Error;                                     \
        return nvr ? fmi3Error : fmi3OK;                                                               \
    }
#define UNSUPPORTED_SET(T, CT)                                                                          \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,             \
                          const CT v[], size_t nv) {                                                   \
        (void)vr; (void)v; (void)nv;                                                                   \
        if (!allowed(I, "fmi3Set" #T, SET_DISCRETE_MASK)) return fmi3Error;                            \
        return nvr ? fmi3Error : fmi3OK;                                                               \
    }
UNSUPPORTED_GET(Float32, fmi3Float32) UNSUPPORTED_SET(Float32, fmi3Float32)
UNSUPPORTED_GET(Int8, fmi3Int8) UNSUPPORTED_SET(Int8, fmi3Int8)
UNSUPPORTED_GET(UInt8, fmi3UInt8) UNSUPPORTED_SET(UInt8, fmi3UInt8)
UNSUPPORTED_GET(Int16, fmi3Int16) UNSUPPORTED_SET(Int16, fmi3Int16)
UNSUPPORTED_GET(UInt16, fmi3UInt16) UNSUPPORTED_SET(UInt16, fmi3UInt16)
UNSUPPORTED_GET(UInt32, fmi3UInt32) UNSUPPORTED_SET(UInt32, fmi3UInt32)
UNSUPPORTED_GET(Int64, fmi3Int64) UNSUPPORTED_SET(Int64, fmi3Int64)
UNSUPPORTED_GET(UInt64, fmi3UInt64) UNSUPPORTED_SET(UInt64, fmi3UInt64)
UNSUPPORTED_GET(String, fmi3String) UNSUPPORTED_SET(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                         fmi3Binary v[], size_t nv) {
    (void)instance; (void)vr; (void)sizes; (void)v; (void)nv; return nvr ? fmi3Error : fmi3OK;
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    (void)instance; (void)vr; (void)sizes; (void)v; (void)nv; return nvr ? fmi3Error : fmi3OK;
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock v[]) {
    (void)instance; (void)vr; (void)v; return nvr ? fmi3Error : fmi3OK;
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock v[]) {
    (void)instance; (void)vr; (void)v; return nvr ? fmi3Error : fmi3OK;
}
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr, size_t *n) {
    (void)instance; (void)vr; (void)n; return fmi3Error;
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dep, size_t ei[],
                                       fmi3ValueReference ind[], size_t ii[], fmi3DependencyKind k[],
                                       size_t n) {
    (void)instance; (void)dep; (void)ei; (void)ind; (void)ii; (void)k; (void)n; return fmi3Error;
}
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s) {
    if (!allowed(I, "fmi3GetFMUState", S_ANY)) return fmi3Error;
    return get_state(I, s);
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s) {
    if (!allowed(I, "fmi3SetFMUState", S_ANY)) return fmi3Error;
    return set_state(I, s);
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *s) {
    (void)instance;
    if (s && *s) {
        free(*s);
        *s = NULL;
    }
    return fmi3OK;
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState s, size_t *n) {
    (void)instance; (void)s;
    *n = sizeof(Saved);
    return fmi3OK;
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState s, fmi3Byte b[], size_t n) {
    if (!s || n < sizeof(Saved)) {
        say(I, ERROR, "logStatusError", "fmi3SerializeFMUState: no state, or a buffer of %zu bytes for %zu", n,
            sizeof(Saved));
        return fmi3Error;
    }
    memcpy(b, s, sizeof(Saved));
    return fmi3OK;
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte b[], size_t n, fmi3FMUState *s) {
    return deserialize_state(I, (const unsigned char *)b, n, s);
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[],
                                        size_t ns, fmi3Float64 r[], size_t nr) {
    (void)instance; (void)u; (void)nu; (void)k; (void)nk; (void)s; (void)ns; (void)r; (void)nr; return fmi3Error;
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[],
                                    size_t ns, fmi3Float64 r[], size_t nr) {
    (void)instance; (void)u; (void)nu; (void)k; (void)nk; (void)s; (void)ns; (void)r; (void)nr; return fmi3Error;
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { (void)instance; return fmi3Error; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { (void)instance; return fmi3Error; }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 iv[], fmi3IntervalQualifier q[]) {
    (void)instance; (void)vr; (void)n; (void)iv; (void)q; return fmi3Error;
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 c[], fmi3UInt64 r[], fmi3IntervalQualifier q[]) {
    (void)instance; (void)vr; (void)n; (void)c; (void)r; (void)q; return fmi3Error;
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]) {
    (void)instance; (void)vr; (void)n; (void)s; return fmi3Error;
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],
                                fmi3UInt64 r[]) {
    (void)instance; (void)vr; (void)n; (void)c; (void)r; return fmi3Error;
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 iv[]) {
    (void)instance; (void)vr; (void)n; (void)iv; return fmi3Error;
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 c[], const fmi3UInt64 r[]) {
    (void)instance; (void)vr; (void)n; (void)c; (void)r; return fmi3Error;
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 s[]) {
    (void)instance; (void)vr; (void)n; (void)s; return fmi3Error;
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 c[], const fmi3UInt64 r[]) {
    (void)instance; (void)vr; (void)n; (void)c; (void)r; return fmi3Error;
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { (void)instance; return fmi3Error; }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *need, fmi3Boolean *term,
                                    fmi3Boolean *nominals, fmi3Boolean *values, fmi3Boolean *defined,
                                    fmi3Float64 *next) {
    if (!allowed(I, "fmi3UpdateDiscreteStates", S_EVENT)) return fmi3Error;
    I->states_changed = 0;
    if (calculate(I) != OK || event_update(I)) return fmi3Error;
    *need = fmi3False;
    *term = I->terminate;
    *nominals = fmi3False;
    *values = I->states_changed;
    *defined = I->next_defined;
    *next = I->next_time;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    if (!allowed(I, "fmi3EnterContinuousTimeMode", S_EVENT)) return fmi3Error;
    I->state = S_CONT;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSet, fmi3Boolean *enter,
                                       fmi3Boolean *term) {
    (void)noSet;
    if (!allowed(I, "fmi3CompletedIntegratorStep", S_CONT)) return fmi3Error;
    *enter = fmi3False;
    *term = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) {
    if (!allowed(I, "fmi3SetTime", S_EVENT | S_CONT)) return fmi3Error;
    I->m.time = t;
    I->dirty = 1;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
    if (!allowed(I, "fmi3SetContinuousStates", S_CONT)) return fmi3Error;
    if (nx != NX) return fmi3Error;
    set_x(I, x);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
    if (!allowed(I, "fmi3GetContinuousStateDerivatives", S_EVENT | S_CONT | S_TERMINATED | S_ERROR))
        return fmi3Error;
    if (nx != NX) return fmi3Error;
    if (calculate(I) != OK || get_dx(I, dx)) return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
    if (!allowed(I, "fmi3GetEventIndicators", S_INIT | S_EVENT | S_CONT | S_TERMINATED | S_ERROR)) return fmi3Error;
    if (nz != NZ) return fmi3Error;
    if (calculate(I) != OK) return fmi3Error;
    get_z(I, z);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    if (!allowed(I, "fmi3GetContinuousStates", S_INIT | S_EVENT | S_CONT | S_TERMINATED | S_ERROR))
        return fmi3Error;
    if (nx != NX) return fmi3Error;
    get_x(I, x);
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    if (!allowed(I, "fmi3GetNominalsOfContinuousStates", S_INSTANTIATED | S_EVENT | S_CONT | S_TERMINATED | S_ERROR))
        return fmi3Error;
    if (nx != NX) return fmi3Error;
    for (size_t k = 0; k < nx; k++) {
#if NX > 0 && defined(NOMINALS)
        x[k] = NOMINAL[k];
#else
        x[k] = 1.0;
#endif
    }
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    if (!allowed(I, "fmi3GetNumberOfEventIndicators", S_ANY)) return fmi3Error;
    *n = NZ;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    if (!allowed(I, "fmi3GetNumberOfContinuousStates", S_ANY)) return fmi3Error;
    *n = NX;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { (void)instance; return fmi3Error; }

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 o[], fmi3Float64 v[], size_t nv) {
    (void)instance; (void)vr; (void)n; (void)o; (void)v; (void)nv; return fmi3Error;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
                      fmi3Boolean *eventNeeded, fmi3Boolean *term, fmi3Boolean *early, fmi3Float64 *last) {
    (void)noSet;
    if (!allowed(I, "fmi3DoStep", S_STEP)) return fmi3Error;
    if (fabs(t - I->m.time) > 1e-9 * (1 + fabs(t))) {
        say(I, ERROR, "logStatusError", "fmi3DoStep: currentCommunicationPoint %g is not the FMU's time %g", t, I->m.time);
        return fmi3Error;
    }
    Status st = do_cs_step(I, t, h);
    *eventNeeded = fmi3False;
    *early = fmi3False;
    *term = I->terminate;
    *last = I->last_time;
    return st == DISCARD && I->terminate ? fmi3OK : st;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clock, fmi3Float64 t) {
    (void)instance; (void)clock; (void)t; return fmi3Error;
}

#undef I
#endif

/* every model function counts as used, whichever interfaces this build has */
static void cfmu_uses(void) __attribute__((unused));
static void cfmu_uses(void) {
    (void)model_log;
    (void)model_error;
    (void)model_indicators;
    (void)model_derivatives;
}
