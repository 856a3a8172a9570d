/* The types of the tables that fmus_src/common/casadi_fmu.py writes for casadi_model.c. */
#ifndef COSIM_CFMU_CASADI_MODEL_H
#define COSIM_CFMU_CASADI_MODEL_H

#include <math.h>
#include <stdint.h>

#define T_REAL 0
#define T_INT 1
#define T_BOOL 2

/* a parameter or input and its declared range */
typedef struct {
    signed char type;
    short slot;
    double lo, hi;
    const char *causality;
    const char *name;
} Range;

#endif
