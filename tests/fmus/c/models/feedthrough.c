/* Inputs straight to outputs: a continuous Real, a discrete Integer and a Boolean; plus
 * the integral of the Real input (a state), so model exchange has something to integrate. */
#include "model.h"

static void model_start(Model *m) {
    m->r[S_U] = 0; m->r[S_Y] = 0; m->r[S_X] = 0;
    m->i[S_K] = 0; m->i[S_KY] = 0; m->b[S_B] = 0; m->b[S_BY] = 0;
}
static int model_derivatives(Model *m) { m->r[S_DER_X_] = m->r[S_U]; return 0; }
static int model_calculate(Model *m) {
    m->r[S_Y] = m->r[S_U];
    m->i[S_KY] = m->i[S_K];
    m->b[S_BY] = m->b[S_B];
    return model_derivatives(m);
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
