/* A stair: the Integer counter starts at 1 and goes up by one at every whole second,
 * by time events (no states, no event indicators). */
#include <math.h>
#include "model.h"

static void model_start(Model *m) { m->i[S_COUNTER] = 1; }
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) { (void)m; return 0; }
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)changed; (void)terminate;
    double next = (double)m->i[S_COUNTER];
    if (m->time >= next - 1e-10) m->i[S_COUNTER] += 1;
    *next_defined = 1;
    *next_time = (double)m->i[S_COUNTER];
    return 0;
}

#include "skeleton.c"
