/* Counts time and asks the master to end the simulation at t_end (a time event in model
 * exchange; terminateSimulation / fmi2Terminated in co-simulation). */
#include "model.h"

static void model_start(Model *m) { m->r[S_X] = 0; m->r[S_T_END] = 0.5; }
static int model_derivatives(Model *m) { m->r[S_DER_X_] = 1.0; return 0; }
static int model_calculate(Model *m) { return model_derivatives(m); }
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)changed;
    if (m->time >= m->r[S_T_END] - 1e-10) {
        *terminate = 1;
        *next_defined = 0;
        return 0;
    }
    *next_defined = 1;
    *next_time = m->r[S_T_END];
    return 0;
}

#include "skeleton.c"
