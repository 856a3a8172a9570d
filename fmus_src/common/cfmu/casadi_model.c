/* The model half of a C FMU whose numbers come from CasADi (fmus_src/common/casadi_fmu.py).
 *
 * The generator writes, before including this file: the CasADi-generated C of two
 * functions,
 *
 *     CORE_INIT(u, p)          -> (x0, y, err)    the state and outputs at initialization
 *     CORE_STEP(x, u, p, t, h) -> (x1, y, err)    one step of h seconds from time t
 *
 * (u: every input, p: every parameter, y: every output, each in the order of the
 * modelDescription, Integer and Boolean values as doubles; x: the model's internal
 * state; err: 0, or k for the k-th message of ERRORS), and the tables that place those
 * vectors in the skeleton's value slots (U_TYPE/U_SLOT, P_..., Y_...), the start values,
 * the ranges to check and the names of the Real inputs. This file turns them into the
 * model.h functions and includes the FMI layer (skeleton.c): no Python, no compiler, no
 * file access at run time.
 *
 * The semantics are those of cosim's Python FMUs (fmus_src/common/runtime.py), so the
 * two are interchangeable: in initialization mode the outputs follow the latest
 * parameters and inputs (CORE_INIT runs again on the next get after a set); on leaving
 * it the parameters are checked against their ranges; a step checks the inputs for NaN,
 * then runs CORE_STEP, SUBSTEPS times when SUBSTEP_SLOT names the parameter bounding
 * the internal step (n = ceil(h / bound), the same rule as the Python models).
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "casadi_model.h"
#ifdef CW_STREAMS
#include "noise.h"
#endif

/* the model's memory: its state (x, and the last inputs, parameters and outputs it computed
 * with) first, then CasADi's scratch, which no call keeps anything in (not part of the FMU
 * state: MODEL_DATA_STATE_BYTES) */
typedef struct {
    double x[CX_SIZE];
    double x1[CX_SIZE];
    double u[CU_SIZE];
    double p[CP_SIZE];
    double y[CY_SIZE];
    double t, h, err;
#ifdef CW_STREAMS
    CosimNoise noise[CW_STREAMS]; /* the noise streams (components/noise.py's generator) */
    double wn0[CW0_SIZE], wn[CW_SIZE];
    double seeded; /* the seed the streams were last started from */
#endif
    double w[SZ_W > 0 ? SZ_W : 1];
    casadi_int iw[SZ_IW > 0 ? SZ_IW : 1];
    const casadi_real *arg[SZ_ARG > 0 ? SZ_ARG : 1];
    casadi_real *res[SZ_RES > 0 ? SZ_RES : 1];
} CoreData;

#define MODEL_DATA CoreData
#define MODEL_DATA_STATE_BYTES offsetof(CoreData, w)
#include "model.h"
#include "checks.h" /* slot_value, check_values, check_inputs: the Python twins' checks */

static void pack(const Model *m, const signed char *type, const short *slot, int n, double *out) {
    for (int k = 0; k < n; k++) out[k] = slot_value(m, type[k], slot[k]);
}

static void publish(Model *m) {
    for (int k = 0; k < CY_N; k++) {
        double v = m->data.y[k];
        int s = Y_SLOT[k];
        if (Y_TYPE[k] == T_REAL) m->r[s] = v;
        else if (Y_TYPE[k] == T_INT) m->i[s] = (int32_t)v;
        else m->b[s] = v != 0.0;
    }
}

static void model_start(Model *m) {
    memset(&m->data, 0, sizeof m->data);
#if N_REAL > 0
    memcpy(m->r, R_START, sizeof R_START);
#endif
#if N_INT > 0
    memcpy(m->i, I_START, sizeof I_START);
#endif
#if N_BOOL > 0
    for (int k = 0; k < N_BOOL; k++) m->b[k] = B_START[k] != 0;
#endif
}

static int failed(Model *m, double err, double t) {
    char msg[512];
    int k = (int)err;
    const char *what = (k >= 1 && k <= N_ERRORS) ? ERRORS[k - 1] : "the model failed";
    snprintf(msg, sizeof msg, "%s at t = %g s", what, t);
    model_error(m, msg);
    return 1;
}

#ifdef CW_STREAMS
/* start every stream from the seed parameter (stream 0; 1 for a seed set while stepping) */
static void seed_noise(Model *m, uint64_t stream) {
    CoreData *d = &m->data;
    double seed = slot_value(m, SEED_TYPE, SEED_SLOT);
    for (int k = 0; k < CW_STREAMS; k++) cosim_noise_seed(&d->noise[k], (int64_t)seed + CW_OFFSET[k], stream);
    d->seeded = seed;
}

/* draw each stream's variates (when 0: at initialization, 1: a step; 'n' normal, 'u' uniform)
 * into out, stream by stream */
static void draw_noise(Model *m, int when, double *out) {
    CoreData *d = &m->data;
    for (int k = 0, j = 0; k < CW_STREAMS; k++)
        for (const char *c = CW_KINDS[k][when]; *c; c++)
            out[j++] = *c == 'u' ? cosim_noise_uniform(&d->noise[k]) : cosim_noise_normal(&d->noise[k]);
}
#endif

static int model_calculate(Model *m) {
    CoreData *d = &m->data;
    if (m->initialized) return 0; /* stepping: the outputs change only in a step */
    if (check_values(m)) return 1;
    pack(m, U_TYPE, U_SLOT, CU_N, d->u);
    pack(m, P_TYPE, P_SLOT, CP_N, d->p);
    d->arg[0] = d->u;
    d->arg[1] = d->p;
    d->res[0] = d->x;
    d->res[1] = d->y;
    d->res[2] = &d->err;
    d->err = 0.0;
#ifdef CW_STREAMS
    seed_noise(m, 0); /* the model made afresh, as a Python twin's initialize() makes it */
    draw_noise(m, 0, d->wn0);
    d->arg[2] = d->wn0;
#endif
    if (CORE_INIT(d->arg, d->res, d->iw, d->w, 0)) return failed(m, 0.0, m->time);
    if (d->err != 0.0) return failed(m, d->err, m->time);
    publish(m);
    return 0;
}

static int model_step(Model *m, double t, double h, int *terminate) {
    CoreData *d = &m->data;
    (void)terminate;
    if (check_inputs(m, t)) return 3; /* Error */
    pack(m, U_TYPE, U_SLOT, CU_N, d->u);
    pack(m, P_TYPE, P_SLOT, CP_N, d->p);
#ifdef CW_STREAMS
    if (slot_value(m, SEED_TYPE, SEED_SLOT) != d->seeded) seed_noise(m, 1); /* a branch: new noise */
#endif
    int n = 1;
#ifdef SUBSTEP_SLOT
    {
        double bound = m->r[SUBSTEP_SLOT];
        double q = ceil(h / bound - 1e-9);
        n = q > 1.0 ? (int)q : 1;
    }
#endif
    d->h = h / n;
    for (int k = 0; k < n; k++) {
        d->t = t + k * d->h;
        d->arg[0] = d->x;
        d->arg[1] = d->u;
        d->arg[2] = d->p;
        d->arg[3] = &d->t;
        d->arg[4] = &d->h;
        d->res[0] = d->x1;
        d->res[1] = d->y;
        d->res[2] = &d->err;
        d->err = 0.0;
#ifdef CW_STREAMS
        draw_noise(m, 1, d->wn);
        d->arg[5] = d->wn;
#endif
        if (CORE_STEP(d->arg, d->res, d->iw, d->w, 0) || d->err != 0.0) {
            failed(m, d->err, t + h);
            return 3;
        }
        memcpy(d->x, d->x1, sizeof d->x);
    }
    publish(m);
    return 0;
}

static int model_derivatives(Model *m) { (void)m; return 0; }
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
