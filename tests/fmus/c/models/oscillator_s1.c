/* The two-mass oscillator, split force/displacement (Kübler & Schiehlen 2000): subsystem 1 is
 * mass 1 on its wall spring and damper plus the coupling spring and damper. It takes mass 2's
 * position and speed and gives the coupling force on mass 2, with direct feed-through:
 *   F = cc (x1 - x2) + dc (v1 - v2),   m1 x1'' = -c1 x1 - d1 x1' - F. */
#include "model.h"

static void model_start(Model *m) {
    m->r[S_X2] = 0; m->r[S_V2] = 0;
    m->r[S_X1] = 1.0; m->r[S_V1] = 0.0;
    m->r[S_M1] = 1.0; m->r[S_C1] = 39.47841760435743; m->r[S_D1] = 0.0;
    m->r[S_CC] = 157.91367041742973; m->r[S_DC] = 0.0;
}
static double force(Model *m) {
    return m->r[S_CC] * (m->r[S_X1] - m->r[S_X2]) + m->r[S_DC] * (m->r[S_V1] - m->r[S_V2]);
}
static int model_derivatives(Model *m) {
    m->r[S_DER_X1_] = m->r[S_V1];
    m->r[S_DER_V1_] = (-m->r[S_C1] * m->r[S_X1] - m->r[S_D1] * m->r[S_V1] - force(m)) / m->r[S_M1];
    return 0;
}
static int model_calculate(Model *m) {
    m->r[S_F] = force(m);
    return model_derivatives(m);
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
