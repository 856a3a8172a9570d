/* pressure_gauge: a supplier's quartz depth gauge as an FMI 3.0 co-simulation FMU in C.
 *
 * It speaks bar (the slot speaks Pa) and its own names (ambient_pressure, reading; the
 * slot's p_abs, p_meas): cosim converts the declared units and a mapping names the
 * variables. Reading = ambient + fixed offset (within +-accuracy of full scale, drawn
 * from the seed) + white noise, quantized to the resolution, clipped to [0, 1.5 FS].
 *
 *   Float64 vr 1 ambient_pressure input  bar     vr 2 reading output bar
 *           vr 3 full_scale parameter bar  vr 4 accuracy parameter (fraction of FS)
 *           vr 5 noise parameter bar (1 sigma)  vr 6 resolution parameter bar
 *   Int32   vr 7 seed parameter
 *   Boolean vr 8 in_range output (the ambient pressure within full scale)
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"
#include "fmu_state.h"

typedef struct {
    double p, reading, fs, accuracy, noise, resolution, offset;
    int32_t seed;
    uint64_t rng;
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment env;
} G;

static uint64_t next(G* g) {  /* splitmix64 */
    uint64_t z = (g->rng += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}
static double uniform(G* g) { return ((next(g) >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
static double normal(G* g) { return sqrt(-2.0 * log(uniform(g))) * cos(6.283185307179586 * uniform(g)); }

static void measure(G* g, int draw) {
    double x = g->p + g->offset + (draw ? g->noise * normal(g) : 0.0);
    if (g->resolution > 0) x = floor(x / g->resolution + 0.5) * g->resolution;
    if (x < 0) x = 0;
    if (x > 1.5 * g->fs) x = 1.5 * g->fs;
    g->reading = x;
}

/* the state: the reading, the calibration offset and the generator (the rest is parameters) */
typedef struct {
    double p, reading, fs, accuracy, noise, resolution, offset;
    int32_t seed;
    uint64_t rng;
} Saved;
static void save(const G* g, Saved* s) {
    s->p = g->p; s->reading = g->reading; s->fs = g->fs; s->accuracy = g->accuracy; s->noise = g->noise;
    s->resolution = g->resolution; s->offset = g->offset; s->seed = g->seed; s->rng = g->rng;
}
static void load(G* g, const Saved* s) {
    g->p = s->p; g->reading = s->reading; g->fs = s->fs; g->accuracy = s->accuracy; g->noise = s->noise;
    g->resolution = s->resolution; g->offset = s->offset; g->seed = s->seed; g->rng = s->rng;
}
FMI3_STATE_FUNCTIONS(G, Saved, save, load, "pressure gauge 1")

const char* fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String c[]) { (void)i; (void)on; (void)n; (void)c; return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
    fmi3Boolean log, fmi3Boolean evm, fmi3Boolean early, const fmi3ValueReference req[], size_t nreq,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback logcb, fmi3IntermediateUpdateCallback iu) {
    (void)name; (void)token; (void)res; (void)vis; (void)log; (void)evm; (void)early; (void)req; (void)nreq; (void)iu;
    G* g = (G*)calloc(1, sizeof(G));
    if (!g) return NULL;
    g->p = 1.01325; g->fs = 700.0; g->accuracy = 1e-4; g->noise = 2e-7 * 700.0; g->resolution = 1e-8 * 700.0;
    g->log = logcb; g->env = env;
    return g;
}
void fmi3FreeInstance(fmi3Instance i) { free(i); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean td, fmi3Float64 tol, fmi3Float64 t0, fmi3Boolean sd, fmi3Float64 t1) {
    (void)i; (void)td; (void)tol; (void)t0; (void)sd; (void)t1; return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance i) {
    G* g = (G*)i;
    if (!(g->fs > 0 && g->accuracy >= 0 && g->noise >= 0 && g->resolution >= 0)) {
        if (g->log) g->log(g->env, fmi3Error, "logStatusError", "pressure_gauge: full_scale > 0 and non-negative accuracy, noise, resolution required");
        return fmi3Error;
    }
    g->rng = 0x853C49E6748FEA9BULL ^ (uint64_t)(uint32_t)g->seed;
    g->offset = (2.0 * uniform(g) - 1.0) * g->accuracy * g->fs;
    measure(g, 0);
    return fmi3OK;
}
fmi3Status fmi3Terminate(fmi3Instance i) { (void)i; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance i) { (void)i; return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    G* g = (G*)i; (void)nv;
    for (size_t j = 0; j < n; j++) {
        switch (vr[j]) {
        case 1: v[j] = g->p; break; case 2: v[j] = g->reading; break; case 3: v[j] = g->fs; break;
        case 4: v[j] = g->accuracy; break; case 5: v[j] = g->noise; break; case 6: v[j] = g->resolution; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    G* g = (G*)i; (void)nv;
    for (size_t j = 0; j < n; j++) {
        if (!isfinite(v[j])) return fmi3Error;
        switch (vr[j]) {
        case 1: g->p = v[j]; break; case 3: g->fs = v[j]; break; case 4: g->accuracy = v[j]; break;
        case 5: g->noise = v[j]; break; case 6: g->resolution = v[j]; break; default: return fmi3Error;
        }
    }
    return fmi3OK;
}
fmi3Status fmi3GetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    G* g = (G*)i; (void)nv;
    for (size_t j = 0; j < n; j++) { if (vr[j] != 7) return fmi3Error; v[j] = g->seed; }
    return fmi3OK;
}
fmi3Status fmi3SetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv) {
    G* g = (G*)i; (void)nv;
    for (size_t j = 0; j < n; j++) { if (vr[j] != 7) return fmi3Error; g->seed = v[j]; }
    return fmi3OK;
}
fmi3Status fmi3GetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv) {
    G* g = (G*)i;
    (void)nv;
    for (size_t j = 0; j < n; j++) { if (vr[j] != 8) return fmi3Error; v[j] = g->p <= g->fs; }
    return fmi3OK;
}
fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean nsp, fmi3Boolean* ev,
                      fmi3Boolean* term, fmi3Boolean* early, fmi3Float64* last) {
    G* g = (G*)i; (void)nsp;
    measure(g, 1);
    *ev = fmi3False; *term = fmi3False; *early = fmi3False; *last = t + h;
    return fmi3OK;
}
