/* supplier_thrusters: an eight-thruster bank as a thruster maker would ship it.
 *
 * An FMI 2.0 co-simulation FMU in plain C, written the way suppliers' FMUs are: its own
 * variable names (Thruster<k>.ForceDemand, ...) and its own units (kgf for force, g/cm3
 * for density, rpm, percent, kW), none of which match the recovery's thrusters slot
 * directly; cosim converts the units (they are declared, and convert) and a mapping file
 * (thrusters.ssm) names the slot's variables in it. It has no velocity inputs (no inflow
 * model): the slot's nu.* inputs are reported unused.
 *
 * Each thruster's drive controller turns the force demand into a rotor speed for the
 * nominal density; the delivered thrust follows with a first-order lag (the rotor's spin-up)
 * and scales with the actual density, within the forward and reverse limits:
 *   F_cmd = clamp(demand, -reverse_max, forward_max)
 *   dF/dt = (F_cmd * rho / rho_nominal - F) / tau           (exact per step: exponential)
 *   n     = sign(F) * sqrt(|F| g / (Kt rho D^4)) * 60          (rpm)
 *   P     = sum |F g| * v_jet / efficiency, v_jet = sqrt(|F g| / (2 rho A))   (kW)
 *
 *   Real vr 0-7    Thruster<k>.ForceDemand  input   kgf
 *        vr 8      WaterDensity             input   g/cm3
 *        vr 9-16   Thruster<k>.Force        output  kgf
 *        vr 17-24  Thruster<k>.Speed        output  rpm
 *        vr 25-32  Thruster<k>.Load         output  %   (|F| of the limit in its direction)
 *        vr 33     TotalPower               output  kW
 *        vr 34     TimeConstant             parameter s
 *        vr 35     ForwardMax               parameter kgf
 *        vr 36     ReverseMax               parameter kgf
 *        vr 37     Kt                       parameter 1
 *        vr 38     Diameter                 parameter m
 *        vr 39     Efficiency               parameter 1
 *        vr 40     NominalDensity           parameter g/cm3
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "fmu_state.h"

#define NT 8
#define NR 41
#define G0 9.80665

typedef struct {
    double r[NR];
    fmi2CallbackFunctions cb;
    char name[128];
    double time;
} Bank;

static void defaults(Bank* b) {
    memset(b->r, 0, sizeof b->r);
    b->r[8] = 1.025;
    b->r[34] = 0.15;
    b->r[35] = 150.0 / G0;
    b->r[36] = 112.0 / G0;
    b->r[37] = 0.40;
    b->r[38] = 0.10;
    b->r[39] = 0.5;
    b->r[40] = 1.025;
    b->time = 0.0;
}

static void outputs(Bank* b) {
    double rho = b->r[8] * 1000.0, d = b->r[38], kt = b->r[37], power = 0.0;
    for (int k = 0; k < NT; k++) {
        double f = b->r[9 + k], fn = fabs(f) * G0;
        double n = (rho > 0 && kt > 0 && d > 0) ? sqrt(fn / (kt * rho * pow(d, 4))) : 0.0;
        b->r[17 + k] = (f < 0 ? -n : n) * 60.0;
        double lim = f < 0 ? b->r[36] : b->r[35];
        b->r[25 + k] = lim > 0 ? 100.0 * fabs(f) / lim : 0.0;
        double area = 3.14159265358979 * d * d / 4.0;
        double vj = rho > 0 ? sqrt(fn / (2.0 * rho * area)) : 0.0;
        power += fn * vj / (b->r[39] > 0 ? b->r[39] : 1.0);
    }
    b->r[33] = power / 1000.0;
}

static void logf_(Bank* b, fmi2Status s, const char* msg) {
    if (b->cb.logger) b->cb.logger(b->cb.componentEnvironment, b->name, s, "logStatusError", "%s", msg);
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
    Bank* b = (Bank*)calloc(1, sizeof(Bank));
    if (!b) return NULL;
    if (cb) b->cb = *cb;
    strncpy(b->name, name ? name : "supplier_thrusters", sizeof(b->name) - 1);
    defaults(b);
    return b;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd, fmi2Real t1) {
    (void)td; (void)tol; (void)sd; (void)t1; ((Bank*)c)->time = t0; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Bank* b = (Bank*)c;
    if (!(b->r[34] >= 0 && b->r[35] > 0 && b->r[36] > 0 && b->r[38] > 0 && b->r[40] > 0)) {
        logf_(b, fmi2Error, "supplier_thrusters: TimeConstant >= 0 and positive limits, Diameter, NominalDensity required");
        return fmi2Error;
    }
    outputs(b);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { defaults((Bank*)c); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Bank* b = (Bank*)c;
    for (size_t i = 0; i < n; i++) { if (vr[i] >= NR) return fmi2Error; v[i] = b->r[vr[i]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Bank* b = (Bank*)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR || (vr[i] >= 9 && vr[i] <= 33)) return fmi2Error;  /* outputs are read-only */
        if (!isfinite(v[i])) { logf_(b, fmi2Error, "supplier_thrusters: a non-finite value was set"); return fmi2Error; }
        b->r[vr[i]] = v[i];
    }
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    (void)noSet;
    Bank* b = (Bank*)c;
    if (h <= 0) return fmi2Error;
    double scale = b->r[40] > 0 ? b->r[8] / b->r[40] : 1.0;
    double a = b->r[34] > 0 ? exp(-h / b->r[34]) : 0.0;
    for (int k = 0; k < NT; k++) {
        double cmd = b->r[k];
        if (cmd > b->r[35]) cmd = b->r[35];
        if (cmd < -b->r[36]) cmd = -b->r[36];
        b->r[9 + k] = cmd * scale + (b->r[9 + k] - cmd * scale) * a;
    }
    b->time = t + h;
    outputs(b);
    return fmi2OK;
}

/* the rest of the FMI 2.0 API: no Integer, Boolean or String variables, no state */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
/* the state: every variable (the lagged thrust is an output) and the time */
typedef struct {
    double r[NR];
    double time;
} Saved;
static void save(const Bank* b, Saved* s) { memcpy(s->r, b->r, sizeof s->r); s->time = b->time; }
static void load(Bank* b, const Saved* s) { memcpy(b->r, s->r, sizeof s->r); b->time = s->time; }
FMI2_STATE_FUNCTIONS(Bank, Saved, save, load, "supplier thrusters 1")
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz; return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* v) { (void)s; *v = ((Bank*)c)->time; return fmi2OK; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* v) { (void)c; (void)s; *v = fmi2False; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* v) { (void)c; (void)s; (void)v; return fmi2Discard; }
