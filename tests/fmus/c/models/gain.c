/* A driven gain with direct feed-through: y = k*u + n*u^3 + b + c*sin(w*t).
 * Rings of these are algebraic loops; `n` makes one nonlinear. With `late` = 1 its output is
 * computed in a step only (as many exported FMUs do): in Initialization Mode it reads b. */
#include "model.h"
#include <math.h>

static void model_start(Model *m) {
    m->r[S_U] = 0; m->r[S_Y] = 0;
    m->r[S_K] = 0.5; m->r[S_N] = 0; m->r[S_B] = 1; m->r[S_C] = 0; m->r[S_W] = 1;
    m->i[S_LATE] = 0;
}
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) {
    double u = m->r[S_U];
    if (m->i[S_LATE] && !m->initialized) { /* no output before the first step */
        m->r[S_Y] = m->r[S_B];
        return 0;
    }
    m->r[S_Y] = m->r[S_K] * u + m->r[S_N] * u * u * u + m->r[S_B] + m->r[S_C] * sin(m->r[S_W] * m->time);
    return 0;
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
