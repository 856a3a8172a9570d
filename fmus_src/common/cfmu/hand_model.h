/* What every hand-written C model on the generic FMI layer shares (fmus_src/common/c_model.py):
 * the start values, the Python twin's checks of parameters and inputs (checks.h), and the
 * model.h functions a discrete-step model has no use for. Included after model.h and the model's
 * tables header (R_START, I_START, B_START, RANGES, REAL_INPUT_SLOTS, REAL_INPUT_NAMES). */
#ifndef COSIM_CFMU_HAND_MODEL_H
#define COSIM_CFMU_HAND_MODEL_H

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "checks.h"

/* the start values of every slot; the model's memory zeroed */
static void model_start(Model *m) {
    memset(&m->data, 0, sizeof m->data);
    memcpy(m->r, R_START, sizeof R_START);
    memcpy(m->i, I_START, sizeof I_START);
    for (int k = 0; k < N_BOOL; k++) m->b[k] = B_START[k] != 0;
}

static int model_derivatives(Model *m) { (void)m; return 0; }
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#endif
