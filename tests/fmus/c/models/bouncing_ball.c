/* A bouncing ball (as the Modelica Association's Reference FMU): height h, speed v,
 * gravity g, coefficient of restitution e; the ball stops once a bounce is slower than
 * v_min. One event indicator (the height); the event reflects the speed. */
#include <float.h>
#include "model.h"

static void model_start(Model *m) {
    m->r[S_H] = 1.0;
    m->r[S_V] = 0.0;
    m->r[S_G] = -9.81;
    m->r[S_E] = 0.7;
    m->r[S_V_MIN] = 0.1;
}

static int model_derivatives(Model *m) {
    m->r[S_DER_H_] = m->r[S_V];
    m->r[S_DER_V_] = m->r[S_G];
    return 0;
}

static int model_calculate(Model *m) {
    model_derivatives(m);
    m->r[S_Z] = (m->r[S_H] == 0 && m->r[S_V] == 0) ? 1 : m->r[S_H];
    return 0;
}

static void model_indicators(Model *m, double *z) { z[0] = (m->r[S_H] == 0 && m->r[S_V] == 0) ? 1 : m->r[S_H]; }

static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)terminate; (void)next_time;
    *next_defined = 0;
    if (m->r[S_H] <= 0 && m->r[S_V] < 0) {
        m->r[S_H] = DBL_MIN;
        m->r[S_V] = -m->r[S_E] * m->r[S_V];
        if (m->r[S_V] < m->r[S_V_MIN]) {
            m->r[S_V] = 0;
            m->r[S_G] = 0;
        }
        *changed = 1;
    }
    return 0;
}

#include "skeleton.c"
