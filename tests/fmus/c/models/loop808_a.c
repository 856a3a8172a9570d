/* OMSimulator#808, FMU A: given c, solve a + b + c = 0 and 2a - 3b + 2c = 9 for a and b. */
#include "model.h"

static void model_start(Model *m) { m->r[S_C] = 0; m->r[S_A] = 0; m->r[S_B] = 0; }
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) {
    double c = m->r[S_C];
    m->r[S_B] = -1.8;        /* -5b = 9 */
    m->r[S_A] = 1.8 - c;     /* a = -b - c */
    return 0;
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
