/* The contract between a model and cosim's generic C FMU skeleton (skeleton.c).
 *
 * One model file is compiled into an FMI 2.0 or an FMI 3.0 FMU (-DFMI_VERSION=2|3) with
 * model exchange, co-simulation or both. The model defines, before including
 * "skeleton.c":
 *
 *   MODEL_IDENTIFIER      the FMU's model identifier (a C identifier, unquoted)
 *   INSTANTIATION_TOKEN   the GUID / instantiation token, a string literal
 *   N_REAL, N_INT, N_BOOL number of Float64, Int32 and Boolean value slots
 *   N_STATES, N_INDICATORS continuous states and event indicators (may be 0)
 *   STATE_SLOTS, DER_SLOTS brace lists of the real slots of each state and its derivative
 *   NOMINALS              optional brace list of the states' nominal values
 *
 * and these functions (static; Model is the struct below):
 *
 *   void model_start(Model *m);                  start values of every slot
 *   int  model_calculate(Model *m);              outputs from states and inputs (0 = ok)
 *   int  model_derivatives(Model *m);            the derivatives' slots from the states
 *   void model_indicators(Model *m, double *z);  the event indicators
 *   int  model_event(Model *m, int *states_changed, int *terminate,
 *                    int *next_defined, double *next_time);   discrete update at an event
 *
 * A co-simulation FMU integrates the model with fixed-step RK4 (CS_SUBSTEP, default
 * 1e-3 s), locating state events by bisection and stopping at time events, unless the
 * model defines HAS_STEP and int model_step(Model *m, double t, double h), its own
 * discrete step.
 *
 * Value references: Float64 slot k has value reference VR_REAL + k, Int32 slot k has
 * VR_INT + k, Boolean slot k has VR_BOOL + k (unique across types, as FMI 3.0 asks);
 * 3000 is the independent variable (time).
 * An FMI 3.0 array variable is a run of slots under one value reference: the model
 * defines ARRAYS as a brace list of {vr, length} pairs (Float64 only).
 *
 * A model may keep its own per-instance memory: define MODEL_DATA as a struct type before
 * including this header and it becomes the member ``data`` of Model. ``initialized`` is 0
 * until the master leaves initialization mode (and again after a reset).
 * model_log reports a warning, model_error an error, through the master's logger.
 *
 * The skeleton enforces the FMI state machine strictly (a call in the wrong state is an
 * error, as the Modelica Association's Reference FMUs do), so a master that gets the
 * order wrong is caught by cosim's own tests.
 */
#ifndef COSIM_CFMU_MODEL_H
#define COSIM_CFMU_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifndef VR_REAL
#define VR_REAL 0
#endif
#ifndef VR_INT
#define VR_INT 1000
#endif
#ifndef VR_BOOL
#define VR_BOOL 2000
#endif

typedef struct Model {
    double time;
    double r[N_REAL > 0 ? N_REAL : 1];
    int32_t i[N_INT > 0 ? N_INT : 1];
    bool b[N_BOOL > 0 ? N_BOOL : 1];
    const char *resources;  /* the FMU's resources folder, with a trailing '/' */
    void *instance;         /* the skeleton's instance, for model_log */
    int initialized;        /* set by the skeleton on leaving initialization mode */
#ifdef MODEL_DATA
    MODEL_DATA data;        /* the model's own per-instance memory (a type the model defines) */
#endif
} Model;

static void model_log(Model *m, const char *message);
static void model_error(Model *m, const char *message);

#endif
