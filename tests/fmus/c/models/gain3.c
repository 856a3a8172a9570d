/* FMI 3.0 arrays: y = A u with u a 2-vector input, A a 2x2 parameter (row-major), and the
 * sum of y as a scalar output. Co-simulation; each step only computes. */
#define HAS_STEP
#include "model.h"

static void model_start(Model *m) {
    m->r[S_U] = 0; m->r[S_U + 1] = 0;
    m->r[S_A] = 1; m->r[S_A + 1] = 2; m->r[S_A + 2] = 3; m->r[S_A + 3] = 4;
}
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) {
    const double *A = &m->r[S_A], *u = &m->r[S_U];
    m->r[S_Y] = A[0] * u[0] + A[1] * u[1];
    m->r[S_Y + 1] = A[2] * u[0] + A[3] * u[1];
    m->r[S_TOTAL] = m->r[S_Y] + m->r[S_Y + 1];
    return 0;
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}
static int model_step(Model *m, double t, double h, int *terminate) {
    (void)t; (void)h; (void)terminate;
    return model_calculate(m);
}

#include "skeleton.c"
