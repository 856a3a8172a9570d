/* OMSimulator#808, FMU B: c = sqrt(5 - a^2 - b^2); no real c (a negative radicand) is an error. */
#include "model.h"
#include <math.h>

static void model_start(Model *m) { m->r[S_A] = 0; m->r[S_B] = 0; m->r[S_C] = 1; }
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) {
    double a = m->r[S_A], b = m->r[S_B], r = 5.0 - a * a - b * b;
    if (r < 0) {
        model_error(m, "a^2 + b^2 > 5: no real c");
        return 1;
    }
    m->r[S_C] = sqrt(r);
    return 0;
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
