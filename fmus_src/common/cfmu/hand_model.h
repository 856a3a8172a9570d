/* What every hand-written C model on the generic FMI layer shares (fmus_src/common/c_model.py):
 * the start values, the Python twin's checks of parameters and inputs, and the model.h
 * functions a discrete-step model has no use for. Included after model.h and the model's
 * tables header (R_START, I_START, B_START, RANGES, REAL_INPUT_SLOTS, REAL_INPUT_NAMES). */
#ifndef COSIM_CFMU_HAND_MODEL_H
#define COSIM_CFMU_HAND_MODEL_H

#include <math.h>
#include <stdio.h>
#include <string.h>

static double slot_value(const Model *m, int type, int slot) {
    if (type == T_REAL) return m->r[slot];
    if (type == T_INT) return (double)m->i[slot];
    return m->b[slot] ? 1.0 : 0.0;
}

/* the parameters and inputs finite and within their declared ranges (the Python twin's check,
 * fmus_src/common/runtime.py): 1, and the error logged, when one is not */
static int check_values(Model *m) {
    char msg[512];
    for (size_t k = 0; k < sizeof RANGES / sizeof RANGES[0]; k++) {
        const Range *r = &RANGES[k];
        if (r->slot < 0) continue;
        double v = slot_value(m, r->type, r->slot);
        if (!isfinite(v)) {
            snprintf(msg, sizeof msg, "%s '%s' is %g; it must be finite", r->causality, r->name, v);
            model_error(m, msg);
            return 1;
        }
        if (v < r->lo || v > r->hi) {
            snprintf(msg, sizeof msg, "%s '%s' = %.17g is outside its range [%.17g, %.17g]", r->causality,
                     r->name, v, r->lo, r->hi);
            model_error(m, msg);
            return 1;
        }
    }
    return 0;
}

/* a step's inputs: 1, and the error logged, when a Real input is not finite */
static int check_inputs(Model *m, double t) {
    char msg[256];
    for (int k = 0; k < N_REAL_INPUTS; k++) {
        double v = m->r[REAL_INPUT_SLOTS[k]];
        if (!isfinite(v)) {
            snprintf(msg, sizeof msg, "input '%s' is %g at t = %g s", REAL_INPUT_NAMES[k], v, t);
            model_error(m, msg);
            return 1;
        }
    }
    return 0;
}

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
