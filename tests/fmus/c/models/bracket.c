/* Modelica-style names with brackets (FMI 2.0 scalars u[1], outputs[1]...): outputs = 2 u,
 * and an outputs1 that a glob reading of 'outputs[1]' would wrongly match. */
#define HAS_STEP
#include "model.h"

static void model_start(Model *m) { m->r[S_U_1_] = 0; m->r[S_U_2_] = 0; m->r[S_OUTPUTS1] = -1; }
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) {
    m->r[S_OUTPUTS_1_] = 2 * m->r[S_U_1_];
    m->r[S_OUTPUTS_2_] = 2 * m->r[S_U_2_];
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
