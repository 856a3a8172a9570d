/* allocation: the thruster allocation QP as an FMI 2.0 co-simulation FMU in C.
 *
 * The solver is CasADi-generated (allocation_qp.c: a box-constrained active-set QP unrolled in
 * CasADi symbols, and allocation_unc, the same objective without bounds, tried first: when no
 * thruster saturates it is the QP's solution at the cost of one 8x8 solve; written by
 * build.py with the thruster geometry baked in, allocation_geometry.h); this file is the
 * hand-written FMI layer. No Python at run time.
 *
 *   Real    vr 0-5   tau.X tau.Y tau.Z tau.K tau.M tau.N   input   (N, N.m)
 *           vr 6-13  thrust_sp[1..8]                        output  (N)
 *           vr 14    residual  = |W (B f - tau)|            output
 *           vr 15-20 w.X .. w.N  wrench weights            parameter
 *           vr 21    lambda      effort weight             parameter
 *           vr 22    f_max       forward thrust limit      parameter (N)
 *           vr 23    f_min       reverse thrust limit      parameter (N, negative)
 *   Integer vr 0     status      0: solved, 1: the solver failed (last solution kept)
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "fmu_state.h"
#include "allocation_qp.h"
#include "allocation_geometry.h"

#define NR 24
#define NT 8

typedef struct {
    double r[NR];
    double f[NT];
    int status;
    int dirty;
    fmi2CallbackFunctions cb;
    char name[128];
    const casadi_real* arg[allocation_qp_SZ_ARG];
    casadi_real* res[allocation_qp_SZ_RES];
    casadi_int iw[allocation_qp_SZ_IW];
    casadi_real w[allocation_qp_SZ_W];
    int mem;
    const casadi_real* uarg[allocation_unc_SZ_ARG];
    casadi_real* ures[allocation_unc_SZ_RES];
    casadi_int uiw[allocation_unc_SZ_IW];
    casadi_real uw[allocation_unc_SZ_W];
    int umem;
    long qp_calls, unc_hits;
} Model;

static void defaults(Model* m) {
    memset(m->r, 0, sizeof m->r);
    memset(m->f, 0, sizeof m->f);
    m->r[15] = 1.0; m->r[16] = 1.0; m->r[17] = 1.0; m->r[18] = 0.1; m->r[19] = 0.1; m->r[20] = 1.0;
    m->r[21] = 1e-3; m->r[22] = 150.0; m->r[23] = -112.0;
    m->status = 0;
    m->dirty = 1;
}

static void logf_(Model* m, fmi2Status s, const char* msg) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, s, "logStatusError", "%s", msg);
}

/* The bounds-free minimizer; when within the bounds it is the QP's solution (exact). */
static int unconstrained(Model* m, double x[NT]) {
    for (int i = 0; i < allocation_unc_SZ_ARG; i++) m->uarg[i] = 0;
    for (int i = 0; i < allocation_unc_SZ_RES; i++) m->ures[i] = 0;
    m->uarg[0] = &m->r[0]; m->uarg[1] = &m->r[15]; m->uarg[2] = &m->r[21];
    m->ures[0] = x;
    if (allocation_unc(m->uarg, m->ures, m->uiw, m->uw, m->umem) != 0) return 0;
    for (int i = 0; i < NT; i++)
        if (!isfinite(x[i]) || x[i] > m->r[22] || x[i] < m->r[23]) return 0;
    return 1;
}

static int solve(Model* m) {
    /* allocation_qp(tau[6], w[6], lambda, f_min, f_max, f0[8]) -> f[8] */
    double x0[NT], x[NT];
    int ok = 1;
    if (unconstrained(m, x)) {  /* no thruster saturates: the QP's solution, one solve */
        m->unc_hits++;
        for (int i = 0; i < NT; i++) m->f[i] = x[i];
    } else {
        m->qp_calls++;
        for (int i = 0; i < NT; i++) x0[i] = m->f[i];  /* warm start from the last solution */
        for (int i = 0; i < allocation_qp_SZ_ARG; i++) m->arg[i] = 0;
        for (int i = 0; i < allocation_qp_SZ_RES; i++) m->res[i] = 0;
        m->arg[0] = &m->r[0]; m->arg[1] = &m->r[15]; m->arg[2] = &m->r[21];
        m->arg[3] = &m->r[23]; m->arg[4] = &m->r[22]; m->arg[5] = x0;
        m->res[0] = x;
        ok = (allocation_qp(m->arg, m->res, m->iw, m->w, m->mem) == 0);
        for (int i = 0; i < NT && ok; i++) if (!isfinite(x[i])) ok = 0;
        if (ok) {
            for (int i = 0; i < NT; i++) {  /* the QP respects the bounds; clamp rounding */
                double v = x[i];
                if (v > m->r[22]) v = m->r[22];
                if (v < m->r[23]) v = m->r[23];
                m->f[i] = v;
            }
        }
    }
    double res2 = 0.0;
    for (int k = 0; k < 6; k++) {
        double s = -m->r[k];
        for (int i = 0; i < NT; i++) s += ALLOCATION_B[k][i] * m->f[i];
        res2 += (m->r[15 + k] * s) * (m->r[15 + k] * s);
    }
    for (int i = 0; i < NT; i++) m->r[6 + i] = m->f[i];
    m->r[14] = sqrt(res2);
    m->status = ok ? 0 : 1;
    m->dirty = 0;
    if (!ok) logf_(m, fmi2Warning, "allocation: the QP solver failed; the last solution is kept");
    return ok;
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions* cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)guid; (void)res; (void)vis; (void)log;
    if (type != fmi2CoSimulation) return NULL;
    Model* m = (Model*)calloc(1, sizeof(Model));
    if (!m) return NULL;
    if (cb) m->cb = *cb;
    strncpy(m->name, name ? name : "allocation", sizeof(m->name) - 1);
    defaults(m);
    allocation_qp_incref();
    m->mem = allocation_qp_checkout();
    allocation_unc_incref();
    m->umem = allocation_unc_checkout();
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Model* m = (Model*)c;
    if (!m) return;
    allocation_qp_release(m->mem);
    allocation_qp_decref();
    allocation_unc_release(m->umem);
    allocation_unc_decref();
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1) {
    (void)c; (void)td; (void)tol; (void)t0; (void)sd; (void)t1; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { solve((Model*)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { defaults((Model*)c); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model* m = (Model*)c;
    if (m->dirty) solve(m);  /* outputs follow the inputs directly (feed-through) */
    for (size_t i = 0; i < n; i++) { if (vr[i] >= NR) return fmi2Error; v[i] = m->r[vr[i]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Model* m = (Model*)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR || (vr[i] >= 6 && vr[i] <= 14)) {
            logf_(m, fmi2Error, "allocation: cannot set an output or unknown value reference");
            return fmi2Error;
        }
        if (!isfinite(v[i])) { logf_(m, fmi2Error, "allocation: a value set is not finite"); return fmi2Error; }
        m->r[vr[i]] = v[i];
    }
    if (m->r[22] <= 0.0 || m->r[23] >= 0.0) {
        logf_(m, fmi2Error, "allocation: f_max must be > 0 and f_min < 0");
        return fmi2Error;
    }
    m->dirty = 1;
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Model* m = (Model*)c;
    if (m->dirty) solve(m);
    for (size_t i = 0; i < n; i++) { if (vr[i] != 0) return fmi2Error; v[i] = m->status; }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean np) {
    (void)t; (void)h; (void)np;
    Model* m = (Model*)c;
    if (m->dirty) solve(m);
    return fmi2OK;
}
/* the state: the variables, the last solution (the QP's warm start) and the counters */
typedef struct {
    double r[NR], f[NT];
    int32_t status, dirty;
    int64_t qp_calls, unc_hits;
} Saved;
static void save(const Model* m, Saved* s) {
    memcpy(s->r, m->r, sizeof s->r);
    memcpy(s->f, m->f, sizeof s->f);
    s->status = m->status;
    s->dirty = m->dirty;
    s->qp_calls = m->qp_calls;
    s->unc_hits = m->unc_hits;
}
static void load(Model* m, const Saved* s) {
    memcpy(m->r, s->r, sizeof s->r);
    memcpy(m->f, s->f, sizeof s->f);
    m->status = s->status;
    m->dirty = s->dirty;
    m->qp_calls = s->qp_calls;
    m->unc_hits = s->unc_hits;
}
FMI2_STATE_FUNCTIONS(Model, Saved, save, load, "cosim allocation 1")
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real du[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)du; return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* v) { (void)c; (void)s; *v = fmi2False; return fmi2OK; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
