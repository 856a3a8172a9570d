/* Dahlquist's test equation der(x) = -k x (x(0) = 1): the solution is exp(-k t). */
#include "model.h"

static void model_start(Model *m) { m->r[S_X] = 1.0; m->r[S_K] = 1.0; }
static int model_derivatives(Model *m) { m->r[S_DER_X_] = -m->r[S_K] * m->r[S_X]; return 0; }
static int model_calculate(Model *m) { return model_derivatives(m); }
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
