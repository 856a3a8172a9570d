/* A link of a chain (y = u + 1) that misbehaves inside its step from t = fault_time on,
 * as a faulty supplier FMU would: mode 1 returns Error, 2 outputs NaN, 3 segfaults,
 * 4 calls abort(), 5 calls exit(0), 6 hangs. */
#define HAS_STEP
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <unistd.h>
#include "model.h"

static void model_start(Model *m) {
#ifdef CRASH_ON_INSTANTIATE /* a broken binary: it dies as soon as it is instantiated */
    volatile int *p = NULL;
    *p = 1;
#endif
    m->r[S_U] = 0; m->r[S_Y] = 1; m->r[S_FAULT_TIME] = 1.0; m->i[S_MODE] = 0;
}
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) {
    int nan = m->i[S_MODE] == 2 && m->time >= m->r[S_FAULT_TIME] - 1e-9;
    m->r[S_Y] = nan ? NAN : m->r[S_U] + 1.0;
    return 0;
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}
static int model_step(Model *m, double t, double h, int *terminate) {
    (void)terminate;
    if (t >= m->r[S_FAULT_TIME] - 1e-9) {
        switch (m->i[S_MODE]) {
        case 1: model_log(m, "the step failed on purpose"); return 3;
        case 2: m->time = t + h; return model_calculate(m);
        case 3: { volatile int *p = NULL; *p = 42; break; }
        case 4: abort();
        case 5: exit(0);
        case 6: for (;;) pause();
        default: break;
        }
    }
    return model_calculate(m);
}

#include "skeleton.c"
