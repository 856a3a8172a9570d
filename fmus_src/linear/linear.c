/* linear: y = k*u + b, a minimal FMI 2.0 co-simulation FMU in C.
 *
 * The reference trivial component of cosim's benchmarks (chains of 5 and 20) and of
 * the engine tests that need an FMU with no Python inside. Variables:
 *   vr 0  u  input      Real
 *   vr 1  y  output     Real   (depends on u: direct feed-through)
 *   vr 2  k  parameter  Real   start 1
 *   vr 3  b  parameter  Real   start 0
 *   vr 4  fail_at  parameter Real start -1: doStep returns fmi2Error once t >= fail_at >= 0
 */
#include <stdlib.h>
#include <string.h>
#include <stdio.h>
#include "fmi2Functions.h"
#include "fmu_state.h"

#define NVARS 5

typedef struct {
    double r[NVARS];
    fmi2CallbackFunctions cb;
    char name[128];
} Model;

static void update(Model* m) { m->r[1] = m->r[2] * m->r[0] + m->r[3]; }

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions* cb,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)guid; (void)resources; (void)visible; (void)loggingOn;
    if (type != fmi2CoSimulation) return NULL;
    Model* m = (Model*)calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->r[2] = 1.0; m->r[3] = 0.0; m->r[4] = -1.0;
    if (cb) m->cb = *cb;
    strncpy(m->name, name ? name : "linear", sizeof(m->name) - 1);
    update(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDef, fmi2Real stop) {
    (void)c; (void)tolDef; (void)tol; (void)start; (void)stopDef; (void)stop; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { update((Model*)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Model* m = (Model*)c; m->r[0] = 0; m->r[2] = 1; m->r[3] = 0; m->r[4] = -1; update(m); return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model* m = (Model*)c;
    for (size_t i = 0; i < n; i++) { if (vr[i] >= NVARS) return fmi2Error; v[i] = m->r[vr[i]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Model* m = (Model*)c;
    for (size_t i = 0; i < n; i++) { if (vr[i] >= NVARS || vr[i] == 1) return fmi2Error; m->r[vr[i]] = v[i]; }
    update(m);
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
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

typedef struct {
    double r[NVARS];
} Saved;
static void save(const Model* m, Saved* s) { memcpy(s->r, m->r, sizeof s->r); }
static void load(Model* m, const Saved* s) { memcpy(m->r, s->r, sizeof s->r); }
FMI2_STATE_FUNCTIONS(Model, Saved, save, load, "cosim linear 1")
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dz[], fmi2Real du[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)du; return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    Model* m = (Model*)c; (void)noPrior;
    if (m->r[4] >= 0.0 && t + h > m->r[4]) {
        if (m->cb.logger)
            m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "logStatusError",
                         "linear: injected failure at t = %g s (fail_at = %g)", t, m->r[4]);
        return fmi2Error;
    }
    update(m);
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* v) { (void)c; (void)s; *v = fmi2False; return fmi2OK; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
