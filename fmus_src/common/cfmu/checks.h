/* The Python twin's checks (fmus_src/common/runtime.py), in C, for every model on the generic
 * FMI layer (cfmu/casadi_model.c and the hand-written ones, cfmu/hand_model.h): parameters
 * and inputs finite and within their declared ranges, a step's Real inputs not NaN. Included
 * after model.h and the model's tables (RANGES, N_REAL_INPUTS, REAL_INPUT_SLOTS,
 * REAL_INPUT_NAMES; casadi_model.h's Range and T_REAL). */
#ifndef COSIM_CFMU_CHECKS_H
#define COSIM_CFMU_CHECKS_H

#include <math.h>
#include <stdio.h>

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

#endif
