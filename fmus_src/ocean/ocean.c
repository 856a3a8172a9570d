/* ocean: the hadal ocean at the vehicle, a C FMU on cosim's generic FMI layer (skeleton.c).
 *
 * The same model as components/ocean.py (its Python twin, fmus_src/ocean/ocean.py), number
 * for number:
 *
 * - at initialization, the depth tables: sea pressure integrated hydrostatically,
 *   dp/dz = rho(SA, T, p) g(lat, p), on a 2 m grid, four fixed-point passes from Saunders
 *   (1981); Absolute Salinity, in-situ density, sound speed and gravity from TEOS-10's exact
 *   Gibbs function, by the GSW C library that the Python gsw package binds (its sources
 *   compiled into this FMU by build.py); numpy's interpolation rule (np.interp) for the
 *   knots and the cumulative sum in its order;
 * - a step, the properties interpolated at the depth (bisection, then the same formula), the
 *   current (a surface-intensified profile, the M2 tide) and the Gauss-Markov turbulence
 *   driven by cosim's shared generator (noise.h = components/noise.py).
 *
 * The FMU state holds the turbulence, the generator and the parameters the tables are made
 * from; the tables themselves (~300 kB) are not in it: they are remade from those parameters
 * when a restored state is not theirs. No Python, no files, libc and libm only.
 *
 * ocean_tables.h (written by build.py from ocean.py's variables and components.ocean's
 * defaults) gives the slots (R_*, I_*, B_*), the start values, the ranges and the knots.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "casadi_model.h" /* Range, T_REAL */
#include "noise.h"
#include "ocean_tables.h" /* written by build.py (fmus_src/common/c_model.py) */

/* the GSW C library's functions used here (gswteos-10.h, which brings complex.h's I along) */
double gsw_sa_from_sp(double sp, double p, double lon, double lat);
double gsw_rho_t_exact(double sa, double t, double p);
double gsw_sound_speed_t_exact(double sa, double t, double p);
double gsw_grav(double lat, double p);

#define PI 3.141592653589793 /* math.pi */

/* Python's max(a, b) and min(a, b): the first unless the second is greater (less) */
#define PYMAX(a, b) ((b) > (a) ? (b) : (a))
#define PYMIN(a, b) ((b) < (a) ? (b) : (a))
#define RADIANS(x) ((x) * (PI / 180.0)) /* math.radians */
#define MAX_POINTS OCEAN_MAX_POINTS /* the grid's length at 11 000 m, and a margin */

enum { C_P, C_RHO, C_T, C_S, C_C, C_G, N_COLS };

/* what the tables are made from */
typedef struct {
    double latitude, longitude, seafloor;
} Key;

typedef struct {
    /* the FMU state: the turbulence and its generator, the parameters fixed at initialization */
    double w[3];
    CosimNoise noise;
    double seeded;
    Key key;
    double sigma, tau, decay, tide_amplitude, tide_direction, tide_phase;
    /* not the FMU state: the tables, of the parameters `made` (remade when they are not key's) */
    Key made;
    int n, valid;
    double z[MAX_POINTS], col[N_COLS][MAX_POINTS], scratch[3][MAX_POINTS];
} OceanData;

#define MODEL_DATA OceanData
#define MODEL_DATA_STATE_BYTES offsetof(OceanData, made)
#include "model.h"
#include "hand_model.h" /* start values, checks */

/* np.interp(x, xp, fp) for one x: numpy's rule (binary search, the knot itself on a knot,
 * slope * (x - xp[j]) + fp[j] between knots, the end values outside) */
static double np_interp(double x, const double *xp, const double *fp, int n) {
    if (isnan(x)) return x;
    if (x < xp[0]) return fp[0];
    if (x > xp[n - 1]) return fp[n - 1];
    if (x == xp[n - 1]) return fp[n - 1];
    int lo = 0, hi = n - 1; /* xp[lo] <= x < xp[hi] */
    while (hi - lo > 1) {
        int mid = lo + (hi - lo) / 2;
        if (x >= xp[mid]) lo = mid;
        else hi = mid;
    }
    if (xp[lo] == x) return fp[lo];
    double slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo]);
    return slope * (x - xp[lo]) + fp[lo];
}

/* components.ocean.saunders_pressure: sea pressure (Pa) at a depth (m) */
static double saunders_pressure(double depth, double latitude) {
    double c1 = 5.92e-3 + 5.25e-3 * pow(sin(RADIANS(latitude)), 2.0);
    double p_dbar = ((1 - c1) - sqrt(pow(1 - c1, 2.0) - 8.84e-6 * depth)) / 4.42e-6;
    return p_dbar * 1e4;
}

/* components.ocean.temperature_profile: the knots, then an adiabatic rise below the last */
static void temperature_profile(const double *z, const double *press, int n, double *t) {
    double z_min = TEMP_Z[N_TEMP_KNOTS - 1], t_min = TEMP_V[N_TEMP_KNOTS - 1];
    int below = 0;
    for (int i = 0; i < n; i++) {
        t[i] = np_interp(z[i], TEMP_Z, TEMP_V, N_TEMP_KNOTS);
        below |= z[i] > z_min;
    }
    if (!below) return;
    double p_min = np_interp(z_min, z, press, n);
    for (int i = 0; i < n; i++)
        if (z[i] > z_min) t[i] = t_min + OCEAN_ADIABATIC_GRADIENT * (press[i] - p_min) / 1e6;
}

/* components.ocean.Ocean.__post_init__: the depth tables of d->key */
static void make_tables(OceanData *d) {
    const Key *k = &d->key;
    double z_max = PYMIN(OCEAN_MAX_DEPTH, k->seafloor + 200.0);
    int n = (int)ceil((z_max + OCEAN_GRID_STEP - 0.0) / OCEAN_GRID_STEP); /* np.arange's length */
    if (n > MAX_POINTS) n = MAX_POINTS;
    double *z = d->z, *sp = d->col[C_S], *press = d->col[C_P];
    double *dbar = d->scratch[0], *sa = d->scratch[1], *t = d->col[C_T], *f = d->scratch[2];
    for (int i = 0; i < n; i++) {
        z[i] = 0.0 + i * OCEAN_GRID_STEP;
        sp[i] = np_interp(z[i], SAL_Z, SAL_V, N_SAL_KNOTS);
        press[i] = saunders_pressure(z[i], k->latitude);
    }
    for (int pass = 0; pass < 4; pass++) { /* fixed point: p -> (SA, T, rho, g) -> p */
        for (int i = 0; i < n; i++) dbar[i] = press[i] / 1e4;
        temperature_profile(z, press, n, t);
        for (int i = 0; i < n; i++) {
            sa[i] = gsw_sa_from_sp(sp[i], dbar[i], k->longitude, k->latitude);
            f[i] = gsw_rho_t_exact(sa[i], t[i], dbar[i]) * gsw_grav(k->latitude, dbar[i]);
        }
        press[0] = 0.0; /* then np.cumsum of the trapezoids, in its order */
        for (int i = 1; i < n; i++) {
            double x = 0.5 * (f[i] + f[i - 1]) * (z[i] - z[i - 1]);
            press[i] = i == 1 ? x : press[i - 1] + x;
        }
    }
    for (int i = 0; i < n; i++) dbar[i] = press[i] / 1e4;
    temperature_profile(z, press, n, t);
    for (int i = 0; i < n; i++) {
        sa[i] = gsw_sa_from_sp(sp[i], dbar[i], k->longitude, k->latitude);
        d->col[C_RHO][i] = gsw_rho_t_exact(sa[i], t[i], dbar[i]);
        d->col[C_C][i] = gsw_sound_speed_t_exact(sa[i], t[i], dbar[i]);
        d->col[C_G][i] = gsw_grav(k->latitude, dbar[i]);
    }
    d->n = n;
    d->made = d->key;
    d->valid = 1;
}

static void ensure_tables(OceanData *d) {
    if (!d->valid || memcmp(&d->made, &d->key, sizeof d->key) != 0) make_tables(d);
}

/* Ocean.properties (the depth checked by the caller): the six columns at the depth */
static void properties(const OceanData *d, double depth, double *out) {
    const double *z = d->z;
    int n = d->n;
    double x = PYMIN(PYMAX(depth, 0.0), z[n - 1]);
    /* bisect.bisect_right: the first i with z[i] > x (the grid is uniform: start there) */
    int i = (int)floor(x / OCEAN_GRID_STEP) + 1;
    if (i < 1) i = 1;
    if (i > n) i = n;
    while (i > 1 && z[i - 1] > x) i--;
    while (i < n && z[i] <= x) i++;
    for (int c = 0; c < N_COLS; c++) {
        const double *col = d->col[c];
        if (i >= n) {
            out[c] = col[n - 1];
        } else {
            double z0 = z[i - 1], dz = x - z0, span = z[i] - z0;
            out[c] = (col[i] - col[i - 1]) / span * dz + col[i - 1];
        }
    }
}

static int check_depth(Model *m, double depth) {
    char msg[256];
    if (depth > OCEAN_MAX_DEPTH) {
        snprintf(msg, sizeof msg, "depth %.1f m is beyond the model's validity (%g m)", depth, OCEAN_MAX_DEPTH);
        model_error(m, msg);
        return 1;
    }
    return 0;
}

/* OceanFmu._publish: the outputs at the vehicle's depth, time t */
static void publish(Model *m, double t) {
    OceanData *d = &m->data;
    double z = m->r[R_ETA_Z], v[N_COLS];
    properties(d, z, v);
    m->r[R_P] = v[C_P];
    m->r[R_RHO] = v[C_RHO];
    m->r[R_T] = v[C_T];
    m->r[R_S] = v[C_S];
    m->r[R_C] = v[C_C];
    m->r[R_G] = v[C_G];
    m->r[R_P_ABS] = v[C_P] + 101325.0;
    m->b[B_EXTRAPOLATED] = v[C_P] / 1e4 > OCEAN_GIBBS_FIT_LIMIT_DBAR;
    /* Ocean.current: the profile and the tide (the tunable profile read as it is now) */
    double near_bottom = PYMIN(PYMAX(d->key.seafloor - z, 0.0), 1.0);
    double depth = PYMAX(z, 0.0);
    double deep = m->r[R_CURRENT_DEEP], surface = m->r[R_CURRENT_SURFACE];
    double speed = deep + (surface - deep) * exp(-depth / d->decay);
    double a = RADIANS(m->r[R_CURRENT_DIRECTION]), b = RADIANS(d->tide_direction);
    double tide = d->tide_amplitude * cos(2 * PI * t / OCEAN_M2_PERIOD + RADIANS(d->tide_phase));
    double north = speed * cos(a) + tide * cos(b), east = speed * sin(a) + tide * sin(b);
    m->r[R_CURRENT_N] = north + d->w[0];
    m->r[R_CURRENT_E] = east + d->w[1];
    m->r[R_CURRENT_D] = (0.0 + d->w[2]) * near_bottom;
    m->r[R_ALTITUDE] = d->key.seafloor - z;
    m->r[R_SEAFLOOR] = d->key.seafloor;
}

/* OceanFmu.initialize: the tables, a fresh turbulence from the seed, the outputs at t = 0 */
static int model_calculate(Model *m) {
    OceanData *d = &m->data;
    if (m->initialized) return 0; /* stepping: the outputs change only in a step */
    if (check_values(m) || check_depth(m, m->r[R_ETA_Z])) return 1;
    d->key.latitude = m->r[R_LATITUDE];
    d->key.longitude = m->r[R_LONGITUDE];
    d->key.seafloor = m->r[R_SEAFLOOR_DEPTH];
    d->sigma = m->r[R_TURBULENCE_SIGMA];
    d->tau = m->r[R_TURBULENCE_TAU];
    d->decay = m->r[R_CURRENT_DECAY_DEPTH];
    d->tide_amplitude = m->r[R_TIDE_AMPLITUDE];
    d->tide_direction = m->r[R_TIDE_DIRECTION];
    d->tide_phase = m->r[R_TIDE_PHASE];
    ensure_tables(d);
    d->seeded = (double)m->i[I_SEED];
    cosim_noise_seed(&d->noise, (int64_t)m->i[I_SEED], 0);
    double n0 = cosim_noise_normal(&d->noise), n1 = cosim_noise_normal(&d->noise);
    double n2 = cosim_noise_normal(&d->noise);
    d->w[0] = d->sigma * n0;
    d->w[1] = d->sigma * n1;
    d->w[2] = d->sigma * n2 * 0.3;
    publish(m, 0.0);
    return 0;
}

/* OceanFmu.step: the turbulence a step on (Ocean.step_turbulence), the outputs at t + h */
static int model_step(Model *m, double t, double h, int *terminate) {
    OceanData *d = &m->data;
    (void)terminate;
    if (check_inputs(m, t)) return 3; /* Error */
    if (check_depth(m, m->r[R_ETA_Z])) return 3;
    ensure_tables(d); /* a state restored into an instance made with other parameters */
    if ((double)m->i[I_SEED] != d->seeded) { /* a seed set while stepping: stream 1 of it */
        d->seeded = (double)m->i[I_SEED];
        cosim_noise_seed(&d->noise, (int64_t)m->i[I_SEED], 1);
    }
    if (d->sigma <= 0) {
        d->w[0] = d->w[1] = d->w[2] = 0.0;
    } else {
        double phi = exp(-h / d->tau);
        double q = d->sigma * sqrt(1 - phi * phi);
        double n0 = cosim_noise_normal(&d->noise), n1 = cosim_noise_normal(&d->noise);
        double n2 = cosim_noise_normal(&d->noise);
        d->w[0] = d->w[0] * phi + q * n0;
        d->w[1] = d->w[1] * phi + q * n1;
        d->w[2] = d->w[2] * phi + q * n2 * 0.3;
    }
    publish(m, t + h);
    return 0;
}

#include "skeleton.c"
