/* The Van der Pol oscillator: der(x0) = x1, der(x1) = mu (1 - x0^2) x1 - x0. */
#include "model.h"

static void model_start(Model *m) { m->r[S_X0] = 2.0; m->r[S_X1] = 0.0; m->r[S_MU] = 1.0; }
static int model_derivatives(Model *m) {
    double x0 = m->r[S_X0], x1 = m->r[S_X1];
    m->r[S_DER_X0_] = x1;
    m->r[S_DER_X1_] = m->r[S_MU] * (1.0 - x0 * x0) * x1 - x0;
    return 0;
}
static int model_calculate(Model *m) { return model_derivatives(m); }
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
