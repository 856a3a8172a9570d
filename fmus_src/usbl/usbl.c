/* usbl: the support ship's acoustic position fixes of the vehicle, a C FMU on cosim's generic
 * FMI layer (skeleton.c).
 *
 * The same model as components.sensors.Usbl (its Python twin, fmus_src/usbl/usbl.py), number
 * for number: the ship pings when no reply is pending; the fix (the position at the ping,
 * with an error of accuracy x slant range, at least the floor) arrives one acoustic round
 * trip later (2 R / c, at least the ping interval), unless the vehicle is beyond the rated
 * range or the ping is lost (a uniform draw against the dropout). The draws come from
 * cosim's shared generator (noise.h = components/noise.py) only when the Python model draws,
 * so the two draw the same numbers from the same seed.
 *
 * The FMU state holds the pending fix, the next ping, the generator and the parameters fixed
 * at initialization. No Python, no files, libc and libm only.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "casadi_model.h" /* Range, T_REAL */
#include "noise.h"
#include "usbl_tables.h"  /* written by build.py (fmus_src/common/c_model.py) */

#define PYMAX(a, b) ((b) > (a) ? (b) : (a)) /* Python's max(a, b) */

typedef struct {
    double ship[3], accuracy, floor, sound_speed, min_interval, max_range, dropout;
    int pending;                       /* a fix is on its way */
    double arrival, fix_n, fix_e, fix_s; /* when it arrives, and what it says */
    double next_ping;
    CosimNoise noise;
    double seeded;
} UsblData;

#define MODEL_DATA UsblData
#include "model.h"
#include "hand_model.h" /* start values, checks */

static double slant(const UsblData *d, const double *pos) {
    double dx = pos[0] - d->ship[0], dy = pos[1] - d->ship[1], dz = pos[2] - d->ship[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

/* UsblFmu.initialize: the model made afresh from the parameters */
static int model_calculate(Model *m) {
    UsblData *d = &m->data;
    if (m->initialized) return 0; /* stepping: the outputs change only in a step */
    if (check_values(m)) return 1;
    d->ship[0] = m->r[R_SHIP_X];
    d->ship[1] = m->r[R_SHIP_Y];
    d->ship[2] = m->r[R_SHIP_Z];
    d->accuracy = m->r[R_ACCURACY];
    d->floor = m->r[R_FLOOR];
    d->sound_speed = m->r[R_SOUND_SPEED];
    d->min_interval = m->r[R_MIN_INTERVAL];
    d->max_range = m->r[R_MAX_RANGE];
    d->dropout = m->r[R_DROPOUT];
    d->pending = 0;
    d->next_ping = 0.0;
    d->seeded = (double)m->i[I_SEED];
    cosim_noise_seed(&d->noise, (int64_t)m->i[I_SEED], 0);
    m->b[B_FIX_VALID] = false;
    m->b[B_IN_RANGE] = true;
    return 0;
}

/* UsblFmu.step and Usbl.step: a fix that arrives by t + h, a ping when none is pending */
static int model_step(Model *m, double t, double h, int *terminate) {
    UsblData *d = &m->data;
    (void)terminate;
    if (check_inputs(m, t)) return 3; /* Error */
    if ((double)m->i[I_SEED] != d->seeded) { /* a seed set while stepping: stream 1 of it */
        d->seeded = (double)m->i[I_SEED];
        cosim_noise_seed(&d->noise, (int64_t)m->i[I_SEED], 1);
    }
    if (!m->b[B_ENABLE]) {
        m->b[B_FIX_VALID] = false;
        return 0;
    }
    double now = t + h, pos[3] = {m->r[R_ETA_X], m->r[R_ETA_Y], m->r[R_ETA_Z]};
    int fix = 0;
    double fn = 0.0, fe = 0.0, fs = 0.0;
    if (d->pending && now >= d->arrival) {
        fix = 1;
        fn = d->fix_n, fe = d->fix_e, fs = d->fix_s;
        d->pending = 0;
    }
    if (!d->pending && now >= d->next_ping) {
        double r = slant(d, pos);
        double arrival = now + PYMAX(d->min_interval, 2.0 * r / d->sound_speed);
        d->next_ping = arrival;
        m->b[B_IN_RANGE] = r <= d->max_range;
        int lost = d->dropout > 0 && cosim_noise_uniform(&d->noise) < d->dropout;
        if (m->b[B_IN_RANGE] && !lost) {
            double s = PYMAX(d->floor, d->accuracy * r);
            double n = pos[0] + s * cosim_noise_normal(&d->noise);
            double e = pos[1] + s * cosim_noise_normal(&d->noise);
            d->pending = 1;
            d->arrival = arrival, d->fix_n = n, d->fix_e = e, d->fix_s = s;
        }
    }
    m->b[B_FIX_VALID] = fix;
    if (fix) {
        m->r[R_FIX_N] = fn;
        m->r[R_FIX_E] = fe;
        m->r[R_FIX_SIGMA] = fs;
    }
    return 0;
}

#include "skeleton.c"
