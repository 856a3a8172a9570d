/* Out-of-process FMUs: the master's proxy and the worker's serve loop, over shared memory.
 *
 * The master sees an isolated FMU through proxy functions with the FMI signatures
 * (cosim_proxy2_get(comp, vr, nvr, buf) ...), so the stepping kernel and the Python
 * loop call them exactly like an FMU's own functions; `comp` is a proxy_t. One round
 * trip per step: sets are copied into the shared block and marked dirty (no message),
 * the step request applies them, steps, and refreshes every output group the master has
 * read before; the gets that follow copy from the block. A get after a set, with no step
 * between (initialization), is a round trip of its own.
 *
 * Waiting: each side spins briefly on the sequence numbers, then sleeps on an eventfd.
 * The master sleeps in poll() on its eventfd and the worker's pidfd, with the step
 * timeout: a worker that dies (signal, exit) or hangs is reported as COSIM_DIED /
 * COSIM_TIMEOUT instead of a status, and the master carries on.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <stddef.h>
#include <poll.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define MAX_GROUPS 256
#define COSIM_DIED 100
#define COSIM_TIMEOUT 101

enum { CMD_NONE = 0, CMD_STEP = 1, CMD_GET = 2, CMD_SETS = 3, CMD_CONTROL = 4, CMD_QUIT = 5 };
enum { FAIL_SET = 0, FAIL_STEP = 1, FAIL_GET = 2 };

typedef struct {
    int32_t elem;   /* bytes per value */
    int32_t nvr;
    int32_t n;      /* values */
    int32_t offset; /* bytes from the start of the block */
} shm_group_t;

typedef struct {
    volatile uint32_t seq_req;
    volatile uint32_t seq_rep;
    volatile uint32_t worker_sleeping;
    volatile uint32_t master_sleeping;
    int32_t cmd;
    int32_t group;
    int32_t status;
    int32_t fail_what;
    int32_t fail_group;
    int32_t terminated;
    double t;
    double h;
    double last_time;
    double busy_since; /* worker: wall time (CLOCK_MONOTONIC) the current call started, 0 idle */
    int32_t n_groups;
    int32_t current;   /* worker: what it is doing: 0 idle, 1 set, 2 step, 3 get, 4 control */
    uint8_t dirty[MAX_GROUPS];
    uint8_t auto_get[MAX_GROUPS];
    shm_group_t groups[MAX_GROUPS];
} shm_t;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void ring(int fd) {
    uint64_t one = 1;
    ssize_t r = write(fd, &one, sizeof one);
    (void)r;
}

static void drain(int fd) {
    uint64_t v;
    ssize_t r = read(fd, &v, sizeof v);
    (void)r;
}

int cosim_isolate_shm_size(void) { return (int)sizeof(shm_t); }
/* where the worker finds the time of the step it serves (the sandbox's reports carry it) */
int cosim_isolate_time_offset(void) { return (int)offsetof(shm_t, t); }
void cosim_sandbox_memory_check(void);

/* ---------------------------------------------------------------------------------------
 * master side
 * ------------------------------------------------------------------------------------- */

typedef struct {
    shm_t *h;
    char *base;
    int req_fd, rep_fd, pid_fd;
    int timeout_ms; /* per call; -1: none */
    int spin_us;
    uint64_t gen, fresh;
    int n_reg;
    const void *reg_vr[MAX_GROUPS];
    int reg_index[MAX_GROUPS];
    int dead; /* 0 alive, COSIM_DIED, COSIM_TIMEOUT */
    int terminated;
    double last_time;
} proxy_t;

proxy_t *cosim_proxy_new(void *block, int req_fd, int rep_fd, int pid_fd, int timeout_ms, int spin_us) {
    proxy_t *p = (proxy_t *)calloc(1, sizeof(proxy_t));
    if (!p) return NULL;
    p->h = (shm_t *)block;
    p->base = (char *)block;
    p->req_fd = req_fd;
    p->rep_fd = rep_fd;
    p->pid_fd = pid_fd;
    p->timeout_ms = timeout_ms;
    p->spin_us = spin_us;
    return p;
}

void cosim_proxy_free(proxy_t *p) { free(p); }

int cosim_proxy_dead(proxy_t *p) { return p ? p->dead : COSIM_DIED; }
int cosim_proxy_terminated(proxy_t *p) { return p->terminated; }
void cosim_proxy_set_timeout(proxy_t *p, int timeout_ms) { p->timeout_ms = timeout_ms; }

/* tell the proxy which group a value-reference array is (its address is the key) */
void cosim_proxy_register(proxy_t *p, const void *vr, int index) {
    if (p->n_reg < MAX_GROUPS) {
        p->reg_vr[p->n_reg] = vr;
        p->reg_index[p->n_reg] = index;
        p->n_reg++;
    }
}

static int lookup(proxy_t *p, const void *vr) {
    for (int k = 0; k < p->n_reg; k++)
        if (p->reg_vr[k] == vr) return p->reg_index[k];
    return -1;
}

/* post a request and wait for the worker's reply: the reply's status, or COSIM_DIED/TIMEOUT */
int cosim_proxy_request(proxy_t *p, int cmd, int group) {
    shm_t *h = p->h;
    if (p->dead) return p->dead;
    h->cmd = cmd;
    h->group = group;
    uint32_t s = h->seq_req + 1;
    __atomic_store_n(&h->seq_req, s, __ATOMIC_SEQ_CST);
    if (__atomic_load_n(&h->worker_sleeping, __ATOMIC_SEQ_CST)) ring(p->req_fd);
    double t0 = now(), spin_end = t0 + 1e-6 * p->spin_us;
    for (unsigned k = 0;; k++) {
        if (__atomic_load_n(&h->seq_rep, __ATOMIC_ACQUIRE) == s) return h->status;
        if ((k & 63) == 63 && now() > spin_end) break;
    }
    for (;;) {
        __atomic_store_n(&h->master_sleeping, 1, __ATOMIC_SEQ_CST);
        if (__atomic_load_n(&h->seq_rep, __ATOMIC_SEQ_CST) == s) {
            __atomic_store_n(&h->master_sleeping, 0, __ATOMIC_SEQ_CST);
            return h->status;
        }
        struct pollfd fds[2] = {{p->rep_fd, POLLIN, 0}, {p->pid_fd, POLLIN, 0}};
        int wait = -1;
        if (p->timeout_ms >= 0) {
            double busy = h->busy_since > 0 ? h->busy_since : t0;
            double left = busy + 1e-3 * p->timeout_ms - now();
            wait = left > 0 ? (int)(1e3 * left) + 1 : 0;
        }
        int r = poll(fds, 2, wait);
        __atomic_store_n(&h->master_sleeping, 0, __ATOMIC_SEQ_CST);
        if (__atomic_load_n(&h->seq_rep, __ATOMIC_SEQ_CST) == s) {
            if (r > 0 && (fds[0].revents & POLLIN)) drain(p->rep_fd);
            return h->status;
        }
        if (r < 0 && errno == EINTR) continue;
        if (r > 0 && (fds[0].revents & POLLIN)) {
            drain(p->rep_fd);
            continue;
        }
        if (r > 0 && (fds[1].revents & (POLLIN | POLLHUP))) {
            p->dead = COSIM_DIED;
            return p->dead;
        }
        if (r == 0 && p->timeout_ms >= 0) {
            double busy = h->busy_since > 0 ? h->busy_since : t0;
            if (now() - busy >= 1e-3 * p->timeout_ms) {
                p->dead = COSIM_TIMEOUT;
                return p->dead;
            }
        }
    }
}

/* the master's pending sets, applied before a control call */
int cosim_proxy_flush(proxy_t *p) {
    shm_t *h = p->h;
    for (int k = 0; k < h->n_groups; k++)
        if (h->dirty[k]) return cosim_proxy_request(p, CMD_SETS, -1);
    return 0;
}

static int proxy_set(proxy_t *p, const void *vr, const void *buf) {
    int g = lookup(p, vr);
    if (g < 0) return 3;
    shm_group_t *sg = &p->h->groups[g];
    memcpy(p->base + sg->offset, buf, (size_t)sg->elem * (size_t)sg->n);
    p->h->dirty[g] = 1;
    p->gen++;
    return 0;
}

static int proxy_get(proxy_t *p, const void *vr, void *buf) {
    int g = lookup(p, vr);
    if (g < 0) return 3;
    shm_t *h = p->h;
    shm_group_t *sg = &h->groups[g];
    if (!(h->auto_get[g] && p->fresh == p->gen)) {
        h->auto_get[g] = 1; /* refreshed after every step from now on */
        int st = cosim_proxy_request(p, CMD_GET, g);
        if (st > 1) return st;
    }
    memcpy(buf, p->base + sg->offset, (size_t)sg->elem * (size_t)sg->n);
    return 0;
}

static int proxy_step(proxy_t *p, double t, double hstep, int noset) {
    shm_t *h = p->h;
    h->t = t;
    h->h = hstep;
    /* a step's "group" carries noSetFMUStatePriorToCurrentPoint (0: the master may roll back) */
    int st = cosim_proxy_request(p, CMD_STEP, noset ? 1 : 0);
    p->gen++;
    if (st <= 1 || (st == 2 && h->terminated)) p->fresh = p->gen;
    p->terminated = h->terminated;
    p->last_time = h->last_time;
    return st;
}

int cosim_proxy2_set(void *c, const void *vr, size_t nvr, const void *buf) {
    (void)nvr;
    return proxy_set((proxy_t *)c, vr, buf);
}
int cosim_proxy3_set(void *c, const void *vr, size_t nvr, const void *buf, size_t n) {
    (void)nvr; (void)n;
    return proxy_set((proxy_t *)c, vr, buf);
}
int cosim_proxy2_get(void *c, const void *vr, size_t nvr, void *buf) {
    (void)nvr;
    return proxy_get((proxy_t *)c, vr, buf);
}
int cosim_proxy3_get(void *c, const void *vr, size_t nvr, void *buf, size_t n) {
    (void)nvr; (void)n;
    return proxy_get((proxy_t *)c, vr, buf);
}
int cosim_proxy2_step(void *c, double t, double h, int noset) {
    return proxy_step((proxy_t *)c, t, h, noset);
}
int cosim_proxy3_step(void *c, double t, double h, int noset, uint8_t *ev, uint8_t *term, uint8_t *early,
                      double *last) {
    proxy_t *p = (proxy_t *)c;
    int st = proxy_step(p, t, h, noset);
    if (ev) *ev = 0;
    if (early) *early = 0;
    if (term) *term = (uint8_t)(p->terminated != 0);
    if (last) *last = p->last_time;
    return st == 2 && p->terminated ? 0 : st;
}

/* ---------------------------------------------------------------------------------------
 * worker side
 * ------------------------------------------------------------------------------------- */

typedef int (*io2_t)(void *, const void *, size_t, void *);
typedef int (*io3_t)(void *, const void *, size_t, void *, size_t);
typedef int (*step2_t)(void *, double, double, int);
typedef int (*step3_t)(void *, double, double, int, uint8_t *, uint8_t *, uint8_t *, double *);
typedef int (*steppy_t)(double, double);
typedef int (*boolstatus2_t)(void *, int, int *);

typedef struct {
    void *get, *set;
    const void *vr;
    void *buf;
    int32_t abi; /* 2: four arguments, 3: five */
    int32_t nvr;
    int32_t n;
    int32_t elem;
} wgroup_t;

typedef struct {
    shm_t *h;
    char *base;
    int req_fd, rep_fd;
    int spin_us;
    void *comp;
    void *do_step;
    int32_t step_abi; /* 2, 3, or 0: a callback (double t, double h) -> status (1000: terminated) */
    void *bool_status;
    wgroup_t g[MAX_GROUPS];
} serve_t;

serve_t *cosim_serve_new(void *block, int req_fd, int rep_fd, int spin_us) {
    serve_t *s = (serve_t *)calloc(1, sizeof(serve_t));
    if (!s) return NULL;
    s->h = (shm_t *)block;
    s->base = (char *)block;
    s->req_fd = req_fd;
    s->rep_fd = rep_fd;
    s->spin_us = spin_us;
    return s;
}

void cosim_serve_free(serve_t *s) { free(s); }

void cosim_serve_slave(serve_t *s, void *comp, void *do_step, int abi, void *bool_status) {
    s->comp = comp;
    s->do_step = do_step;
    s->step_abi = abi;
    s->bool_status = bool_status;
}

void cosim_serve_group(serve_t *s, int k, void *get, void *set, const void *vr, void *buf, int abi, int nvr, int n,
                       int elem, int offset) {
    if (k < 0 || k >= MAX_GROUPS) return;
    shm_group_t *sg = &s->h->groups[k];
    sg->elem = elem;
    sg->nvr = nvr;
    sg->n = n;
    sg->offset = offset;
    if (k + 1 > s->h->n_groups) s->h->n_groups = k + 1;
    wgroup_t *g = &s->g[k];
    g->get = get;
    g->set = set;
    g->vr = vr;
    g->buf = buf;
    g->abi = abi;
    g->nvr = nvr;
    g->n = n;
    g->elem = elem;
}

static int call_io(serve_t *s, wgroup_t *g, int set) {
    void *fn = set ? g->set : g->get;
    if (g->abi == 3) return ((io3_t)fn)(s->comp, g->vr, (size_t)g->nvr, g->buf, (size_t)g->n);
    return ((io2_t)fn)(s->comp, g->vr, (size_t)g->nvr, g->buf);
}

static int apply_sets(serve_t *s) {
    shm_t *h = s->h;
    for (int k = 0; k < h->n_groups; k++) {
        if (!h->dirty[k]) continue;
        h->dirty[k] = 0;
        wgroup_t *g = &s->g[k];
        memcpy(g->buf, s->base + h->groups[k].offset, (size_t)g->elem * (size_t)g->n);
        h->current = 1;
        int st = call_io(s, g, 1);
        if (st > 1) {
            h->fail_what = FAIL_SET;
            h->fail_group = k;
            return st;
        }
    }
    return 0;
}

static int get_group(serve_t *s, int k) {
    shm_t *h = s->h;
    wgroup_t *g = &s->g[k];
    h->current = 3;
    int st = call_io(s, g, 0);
    if (st > 1) {
        h->fail_what = FAIL_GET;
        h->fail_group = k;
        return st;
    }
    memcpy(s->base + h->groups[k].offset, g->buf, (size_t)g->elem * (size_t)g->n);
    return 0;
}

static int do_step(serve_t *s) {
    shm_t *h = s->h;
    int st;
    static unsigned steps;
    if ((++steps & 63) == 0) cosim_sandbox_memory_check(); /* (a no-op outside a sandbox) */
    h->terminated = 0;
    h->current = 2;
    if (s->step_abi == 3) {
        uint8_t ev = 0, term = 0, early = 0;
        double last = 0;
        st = ((step3_t)s->do_step)(s->comp, h->t, h->h, h->group != 0, &ev, &term, &early, &last);
        h->terminated = term;
        h->last_time = term ? last : h->t + h->h;
    } else if (s->step_abi == 2) {
        st = ((step2_t)s->do_step)(s->comp, h->t, h->h, h->group != 0);
        if (st == 2 && s->bool_status) {
            int value = 0;
            if (((boolstatus2_t)s->bool_status)(s->comp, 3 /* fmi2Terminated */, &value) == 0 && value)
                h->terminated = 1;
        }
        h->last_time = h->t + h->h;
    } else {
        st = ((steppy_t)s->do_step)(h->t, h->h);
        if (st == 1000) {
            h->terminated = 1;
            st = 0;
        }
        h->last_time = h->t + h->h;
    }
    if (st > 1 && !(st == 2 && h->terminated)) {
        h->fail_what = FAIL_STEP;
        h->fail_group = -1;
    }
    return st;
}

static void reply(serve_t *s, int status) {
    shm_t *h = s->h;
    h->status = status;
    h->current = 0;
    h->busy_since = 0;
    __atomic_store_n(&h->seq_rep, h->seq_req, __ATOMIC_SEQ_CST);
    if (__atomic_load_n(&h->master_sleeping, __ATOMIC_SEQ_CST)) ring(s->rep_fd);
}

/* serve requests until one needs Python: returns CMD_CONTROL or CMD_QUIT (or -1 on a
 * broken doorbell); the caller answers the control request, then calls this again */
int cosim_serve(serve_t *s) {
    shm_t *h = s->h;
    uint32_t done = h->seq_rep;
    for (;;) {
        /* wait for a request */
        double spin_end = now() + 1e-6 * s->spin_us;
        uint32_t seq;
        for (unsigned k = 0;; k++) {
            seq = __atomic_load_n(&h->seq_req, __ATOMIC_ACQUIRE);
            if (seq != done) break;
            if ((k & 63) == 63 && now() > spin_end) {
                __atomic_store_n(&h->worker_sleeping, 1, __ATOMIC_SEQ_CST);
                seq = __atomic_load_n(&h->seq_req, __ATOMIC_SEQ_CST);
                if (seq == done) {
                    struct pollfd fd = {s->req_fd, POLLIN, 0};
                    int r = poll(&fd, 1, 1000);
                    if (r > 0) drain(s->req_fd);
                    if (r < 0 && errno != EINTR) {
                        __atomic_store_n(&h->worker_sleeping, 0, __ATOMIC_SEQ_CST);
                        return -1;
                    }
                }
                __atomic_store_n(&h->worker_sleeping, 0, __ATOMIC_SEQ_CST);
                spin_end = now() + 1e-6 * s->spin_us;
                k = 0;
            }
        }
        h->busy_since = now();
        int cmd = h->cmd, st = 0;
        if (cmd == CMD_CONTROL || cmd == CMD_QUIT) {
            h->current = 4;
            return cmd; /* replied by cosim_serve_reply after Python has answered */
        }
        if (cmd == CMD_SETS) {
            st = apply_sets(s);
        } else if (cmd == CMD_GET) {
            st = apply_sets(s);
            if (st <= 1) {
                int gs = get_group(s, h->group);
                if (gs > st) st = gs;
            }
        } else if (cmd == CMD_STEP) {
            st = apply_sets(s);
            if (st <= 1) {
                int ss = do_step(s);
                if (ss > st) st = ss;
                if (ss <= 1 || h->terminated) {
                    for (int k = 0; k < h->n_groups && st <= 1; k++)
                        if (h->auto_get[k]) {
                            int gs = get_group(s, k);
                            if (gs > st) st = gs;
                        }
                }
            }
        }
        done = seq;
        reply(s, st);
    }
}

void cosim_serve_reply(serve_t *s, int status) { reply(s, status); }
