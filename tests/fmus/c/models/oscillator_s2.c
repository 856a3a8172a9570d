/* The two-mass oscillator, subsystem 2: mass 2 on its wall spring and damper, pushed by the
 * coupling force F:  m2 x2'' = -c2 x2 - d2 x2' + F. Its outputs are its states (no feed-through). */
#include "model.h"

static void model_start(Model *m) { m->r[S_F] = 0; m->r[S_X2] = 0.0; m->r[S_V2] = 0.0;
    m->r[S_M2] = 1.0; m->r[S_C2] = 39.47841760435743; m->r[S_D2] = 0.0;
}
static int model_derivatives(Model *m) {
    m->r[S_DER_X2_] = m->r[S_V2];
    m->r[S_DER_V2_] = (-m->r[S_C2] * m->r[S_X2] - m->r[S_D2] * m->r[S_V2] + m->r[S_F]) / m->r[S_M2];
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
