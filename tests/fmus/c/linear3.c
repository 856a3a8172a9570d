/* linear3: y = k*u + b as an FMI 3.0 co-simulation FMU, for the engine tests.
 *   vr 1 u Float64 input, vr 2 y Float64 output, vr 3 k, vr 4 b Float64 parameters,
 *   vr 5 n Int32 output (steps taken), vr 6 positive Boolean output (y > 0),
 *   vr 7 terminate_at Float64 parameter: doStep sets terminateSimulation once t+h >= it.
 */
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

typedef struct {
    double u, y, k, b, terminate_at;
    int n;
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment env;
} M;

static void upd(M* m) { m->y = m->k * m->u + m->b; }

const char* fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String c[]) { (void)i; (void)on; (void)n; (void)c; return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
    fmi3Boolean log, fmi3Boolean evm, fmi3Boolean early, const fmi3ValueReference req[], size_t nreq,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback logcb, fmi3IntermediateUpdateCallback iu) {
    (void)name; (void)token; (void)res; (void)vis; (void)log; (void)evm; (void)early; (void)req; (void)nreq; (void)iu;
    M* m = (M*)calloc(1, sizeof(M));
    m->k = 1.0; m->terminate_at = -1.0; m->log = logcb; m->env = env;
    upd(m);
    return m;
}
void fmi3FreeInstance(fmi3Instance i) { free(i); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean td, fmi3Float64 tol, fmi3Float64 t0, fmi3Boolean sd, fmi3Float64 t1) {
    (void)i; (void)td; (void)tol; (void)t0; (void)sd; (void)t1; return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance i) { upd((M*)i); return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance i) { (void)i; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance i) { (void)i; return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    M* m = (M*)i; (void)nv;
    for (size_t j = 0; j < n; j++) {
        switch (vr[j]) {
        case 1: v[j] = m->u; break; case 2: v[j] = m->y; break; case 3: v[j] = m->k; break;
        case 4: v[j] = m->b; break; case 7: v[j] = m->terminate_at; break; default: return fmi3Error;
        }
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    M* m = (M*)i; (void)nv;
    for (size_t j = 0; j < n; j++) {
        switch (vr[j]) {
        case 1: m->u = v[j]; break; case 3: m->k = v[j]; break; case 4: m->b = v[j]; break;
        case 7: m->terminate_at = v[j]; break; default: return fmi3Error;
        }
    }
    upd(m);
    return fmi3OK;
}
fmi3Status fmi3GetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    M* m = (M*)i; (void)nv;
    for (size_t j = 0; j < n; j++) { if (vr[j] != 5) return fmi3Error; v[j] = m->n; }
    return fmi3OK;
}
fmi3Status fmi3SetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[], size_t nv) {
    (void)i; (void)vr; (void)v; (void)nv; return n ? fmi3Error : fmi3OK;  /* n is an output */
}
fmi3Status fmi3GetBoolean(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv) {
    M* m = (M*)i; (void)nv;
    for (size_t j = 0; j < n; j++) { if (vr[j] != 6) return fmi3Error; v[j] = m->y > 0.0; }
    return fmi3OK;
}
fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean nsp, fmi3Boolean* ev,
                      fmi3Boolean* term, fmi3Boolean* early, fmi3Float64* last) {
    M* m = (M*)i; (void)nsp;
    upd(m);
    m->n++;
    *ev = fmi3False; *early = fmi3False; *last = t + h;
    *term = (m->terminate_at >= 0.0 && t + h >= m->terminate_at - 1e-12) ? fmi3True : fmi3False;
    if (*term && m->log) m->log(m->env, fmi3OK, "logAll", "linear3: terminating as asked");
    return fmi3OK;
}
