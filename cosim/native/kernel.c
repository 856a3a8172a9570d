/* cosim's native stepping kernel: one base step of a fixed-step multi-rate master.
 *
 * Python builds, once, a table of slaves (FMI function pointers, value references,
 * typed buffers, source and destination slots, unit conversions) and calls
 * cosim_tick() once per base step. For every due slave, in step order, the kernel
 * gathers and converts its inputs from the signal vectors, sets them, steps it and
 * reads its outputs back into the vectors (Gauss-Seidel), or does all sets, then all
 * steps, then all gets (Jacobi). It never allocates. On a status worse than Warning
 * it stops and reports which slave and which call, and Python raises the error with
 * the FMU's messages.
 */
#include <math.h>
#include <string.h>
#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>

/* must equal cosim.native.ABI: bumped whenever a structure shared with Python changes */
int cosim_native_abi(void) { return 9; }

enum { E_F64 = 0, E_I32 = 1, E_BOOL_I32 = 2, E_BOOL_U8 = 3, E_BOOL_I8 = 4, E_I64 = 5 };
enum { S_REAL = 0, S_INT = 1, S_BOOL = 2 };
enum { W_SET = 0, W_STEP = 1, W_GET = 2 };

typedef int (*io2_t)(void*, const unsigned*, size_t, void*);
typedef int (*io3_t)(void*, const unsigned*, size_t, void*, size_t);
typedef int (*step2_t)(void*, double, double, int);
typedef int (*step3_t)(void*, double, double, bool, bool*, bool*, bool*, double*);

typedef struct {
    void* fn;
    int32_t elem;       /* FMI element type of buf */
    int32_t sig;        /* signal vector: real, int or bool */
    int64_t n;
    const unsigned* vr;
    void* buf;
    const int64_t* idx; /* inputs: source slots; outputs: destination slots */
    const double* a;
    const double* b;
    int32_t identity;
    int32_t nvr;        /* number of value references (FMI 3.0 arrays: fewer than n values) */
    int32_t cache;      /* inputs: skip the set when every value equals the one set last */
    int32_t primed;     /* buf holds what the FMU was last given (0: set next time regardless) */
} group_t;

typedef struct {
    void* comp;
    void* do_step;
    int32_t abi;        /* 2: FMI 1.0/2.0 signatures, 3: FMI 3.0 */
    int32_t decimation;
    int64_t n_in;
    group_t* in;
    int64_t n_out;
    group_t* out;
} slave_t;

typedef struct {
    int32_t index;      /* position in the step order of the failing slave, or -1 */
    int32_t what;       /* W_SET, W_STEP or W_GET */
    int32_t group;
    int32_t status;
    int32_t terminated; /* 1 + order position of a slave that asked to terminate, or 0 */
    int32_t pad;
} result_t;

static double sig_get(const group_t* g, int64_t k, const double* R, const int64_t* I, const uint8_t* B) {
    int64_t s = g->idx[k];
    if (g->sig == S_REAL) return R[s];
    if (g->sig == S_INT) return (double)I[s];
    return (double)B[s];
}

/* Write the group's inputs into buf; return whether any value differs from buf's
 * previous content (bit for bit, so a NaN or a -0.0 counts as a change). */
static int load(const group_t* g, const double* R, const int64_t* I, const uint8_t* B) {
    int changed = 0;
#define PUT(T, v) do { T nv_ = (T)(v); T* p_ = &((T*)g->buf)[k]; \
        if (memcmp(p_, &nv_, sizeof nv_)) { *p_ = nv_; changed = 1; } } while (0)
    for (int64_t k = 0; k < g->n; k++) {
        double x = sig_get(g, k, R, I, B);
        if (!g->identity) x = g->a[k] * x + g->b[k];
        switch (g->elem) {
        case E_F64: PUT(double, x); break;
        case E_I32: PUT(int32_t, llrint(x)); break;
        case E_I64: PUT(int64_t, llrint(x)); break;
        case E_BOOL_I32: PUT(int32_t, x != 0.0); break;
        case E_BOOL_U8: PUT(uint8_t, x != 0.0); break;
        case E_BOOL_I8: PUT(int8_t, x != 0.0); break;
        }
    }
#undef PUT
    return changed;
}

static void store(const group_t* g, double* R, int64_t* I, uint8_t* B) {
    for (int64_t k = 0; k < g->n; k++) {
        int64_t s = g->idx[k];
        double x = 0.0;
        int64_t xi = 0;
        switch (g->elem) {
        case E_F64: x = ((double*)g->buf)[k]; xi = (int64_t)x; break;
        case E_I32: xi = ((int32_t*)g->buf)[k]; x = (double)xi; break;
        case E_I64: xi = ((int64_t*)g->buf)[k]; x = (double)xi; break;
        case E_BOOL_I32: xi = ((int32_t*)g->buf)[k] != 0; x = (double)xi; break;
        case E_BOOL_U8: xi = ((uint8_t*)g->buf)[k] != 0; x = (double)xi; break;
        case E_BOOL_I8: xi = ((int8_t*)g->buf)[k] != 0; x = (double)xi; break;
        }
        if (g->sig == S_REAL) R[s] = x;
        else if (g->sig == S_INT) I[s] = xi;
        else B[s] = (uint8_t)(xi != 0);
    }
}

static int call_io(const slave_t* sl, const group_t* g) {
    if (sl->abi == 3) return ((io3_t)g->fn)(sl->comp, g->vr, (size_t)g->nvr, g->buf, (size_t)g->n);
    return ((io2_t)g->fn)(sl->comp, g->vr, (size_t)g->nvr, g->buf);
}

static int fail(result_t* res, int32_t i, int32_t what, int32_t grp, int st) {
    res->index = i; res->what = what; res->group = grp; res->status = st;
    return 0;
}

static int set_inputs(const slave_t* sl, int32_t i, const double* R, const int64_t* I, const uint8_t* B, result_t* res) {
    for (int64_t j = 0; j < sl->n_in; j++) {
        group_t* g = &sl->in[j];
        int changed = load(g, R, I, B);
        /* an FMU keeps an input's value until it is set again: an unchanged group needs no call */
        if (g->cache && g->primed && !changed) continue;
        g->primed = 1;
        int st = call_io(sl, g);
        if (st > 1) return fail(res, i, W_SET, (int32_t)j, st);
    }
    return 1;
}

static int get_outputs(const slave_t* sl, int32_t i, double* R, int64_t* I, uint8_t* B, result_t* res) {
    for (int64_t j = 0; j < sl->n_out; j++) {
        int st = call_io(sl, &sl->out[j]);
        if (st > 1) return fail(res, i, W_GET, (int32_t)j, st);
        store(&sl->out[j], R, I, B);
    }
    return 1;
}

static int do_step(const slave_t* sl, int32_t i, double t, double h, result_t* res) {
    int st;
    if (sl->abi == 3) {
        bool ev = false, term = false, early = false;
        double last = 0.0;
        st = ((step3_t)sl->do_step)(sl->comp, t, h, true, &ev, &term, &early, &last);
        if (term && !res->terminated) res->terminated = i + 1;
    } else {
        st = ((step2_t)sl->do_step)(sl->comp, t, h, 1);
    }
    if (st > 1) return fail(res, i, W_STEP, 0, st);
    return 1;
}

/* `where` (may be NULL): the slave and the call in progress, for a supervisor that
 * must say which FMU hung or crashed the process: {order position, W_SET|W_STEP|W_GET,
 * calls so far}, {-1, -1, ...} between steps. */
#define AT(i, w) do { if (where) { where[0] = (i); where[1] = (w); where[2]++; } } while (0)

/* One base step from tick: returns 1 on success, 0 on failure (see res). */
int cosim_tick(const slave_t* s, int32_t ns, int64_t tick, double t0, double h0, int32_t jacobi,
               double* R, int64_t* I, uint8_t* B, result_t* res, volatile int32_t* where) {
    double t = t0 + (double)tick * h0;
    res->index = -1; res->terminated = 0; res->status = 0;
    if (!jacobi) {
        for (int32_t i = 0; i < ns; i++) {
            const slave_t* sl = &s[i];
            if (tick % sl->decimation) continue;
            AT(i, W_SET);
            if (!set_inputs(sl, i, R, I, B, res)) return 0;
            AT(i, W_STEP);
            if (!do_step(sl, i, t, sl->decimation * h0, res)) return 0;
            AT(i, W_GET);
            if (!get_outputs(sl, i, R, I, B, res)) return 0;
        }
        AT(-1, -1);
        return 1;
    }
    for (int32_t i = 0; i < ns; i++) {
        AT(i, W_SET);
        if (!(tick % s[i].decimation) && !set_inputs(&s[i], i, R, I, B, res)) return 0;
    }
    for (int32_t i = 0; i < ns; i++) {
        AT(i, W_STEP);
        if (!(tick % s[i].decimation) && !do_step(&s[i], i, t, s[i].decimation * h0, res)) return 0;
    }
    for (int32_t i = 0; i < ns; i++) {
        AT(i, W_GET);
        if (!(tick % s[i].decimation) && !get_outputs(&s[i], i, R, I, B, res)) return 0;
    }
    AT(-1, -1);
    return 1;
}

/* What the master looks at after each step, in one pass: whether any of the n Real signals
 * is NaN or infinite (n = 0: not checked), or any of the m monitored ones (R[idx[k]]) lies
 * outside [lo[k], hi[k]] (a NaN is in no range: the finite check finds it). 0: nothing to
 * look at; 1: Python looks (and names the signal, or counts the range's violation). */
int cosim_scan(const double* R, int64_t n, const int64_t* idx, const double* lo, const double* hi, int64_t m) {
    for (int64_t i = 0; i < n; i++)
        if (!isfinite(R[i])) return 1;
    for (int64_t k = 0; k < m; k++) {
        double x = R[idx[k]];
        if (x < lo[k] || x > hi[k]) return 1;
    }
    return 0;
}

/* The master's loop over many base steps, when nothing in Python needs each one (no hooks,
 * no pacing, observers that only read the recorder's snapshot): what Python's loop does
 * after each step, done here, and the rest left to it. */
typedef struct {
    /* the look after each step (cosim_scan's arguments) */
    int64_t n_checked;
    const int64_t* idx;
    const double* lo;
    const double* hi;
    int64_t m;
    /* the recorder's snapshot: row k of the batch at ticks[k], times[k] and, per signal
     * vector, its n values at snap + k * n (NULL: nothing of that type) */
    int64_t* ticks;
    double* times;
    double* snap_r;
    int64_t n_r;
    int64_t* snap_i;
    int64_t n_i;
    uint8_t* snap_b;
    int64_t n_b;
    /* the stop condition: its vector (-1: none, S_REAL, S_INT, S_BOOL) and slot */
    int32_t stop_sig;
    int32_t pad;
    int64_t stop_slot;
    /* the supervisor's beacon (NULL: none): the ticks done and their time */
    int64_t* beacon_tick;
    double* beacon_time;
} loop_t;

enum { RUN_ALL = 0, RUN_FAILED = 1, RUN_TERMINATED = 2, RUN_LOOK = 3, RUN_STOP = 4 };

/* From tick, at most n base steps (cosim_tick's arguments, then n); returns the steps completed, and in *why why it stopped:
 * RUN_ALL (n done, each recorded), RUN_FAILED (the next step failed: see res; the ones
 * before recorded), RUN_TERMINATED or RUN_STOP (the last step recorded, then a slave asked
 * to terminate or the stop condition held), RUN_LOOK (the look found something after the
 * last step, which is not recorded: Python checks it, then records it). */
int64_t cosim_run(const slave_t* s, int32_t ns, int64_t tick, double t0, double h0, int32_t jacobi, double* R,
                  int64_t* I, uint8_t* B, result_t* res, volatile int32_t* where, int64_t n, const loop_t* L,
                  int32_t* why) {
    for (int64_t k = 0; k < n; k++) {
        if (!cosim_tick(s, ns, tick + k, t0, h0, jacobi, R, I, B, res, where)) {
            *why = RUN_FAILED;
            return k;
        }
        int64_t done = tick + k + 1;
        double t = t0 + (double)done * h0;
        if (L->beacon_tick) {
            *L->beacon_tick = done;
            *L->beacon_time = t;
        }
        if (cosim_scan(R, L->n_checked, L->idx, L->lo, L->hi, L->m)) {
            *why = RUN_LOOK;
            return k + 1;
        }
        if (L->ticks) {
            L->ticks[k] = done;
            L->times[k] = t;
            if (L->n_r) memcpy(L->snap_r + k * L->n_r, R, (size_t)L->n_r * sizeof(double));
            if (L->n_i) memcpy(L->snap_i + k * L->n_i, I, (size_t)L->n_i * sizeof(int64_t));
            if (L->n_b) memcpy(L->snap_b + k * L->n_b, B, (size_t)L->n_b);
        }
        if (res->terminated) {
            *why = RUN_TERMINATED;
            return k + 1;
        }
        if (L->stop_sig >= 0) {
            int hit = L->stop_sig == S_REAL ? R[L->stop_slot] != 0.0
                      : L->stop_sig == S_INT ? I[L->stop_slot] != 0 : B[L->stop_slot] != 0;
            if (hit) {
                *why = RUN_STOP;
                return k + 1;
            }
        }
    }
    *why = RUN_ALL;
    return n;
}
