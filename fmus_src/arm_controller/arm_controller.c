/* arm_controller: the study's manipulator control (section 3.1), a C FMU on cosim's generic
 * FMI layer (skeleton.c).
 *
 * The same model as components.arm_control.ArmController in the FMU of arm_controller.py (its
 * Python twin), number for number: geometric IK (eqs. 1-3, the branch theta3 = -acos), a
 * rest-to-rest quintic at the speed limit, eq. 4's acceleration feed-forward with PD on the
 * setpoint it integrates (or on the measured joints), the anti-windup lead limit, the brake
 * at the goal, and the resting step skipped (a fixed point). numpy's element rules are
 * written out (np.clip: min(max(x, lo), hi); np.maximum/np.minimum).
 *
 * The FMU state holds the setpoints, the trajectory, the target, the mode and the last
 * inputs. No Python, no files, libc and libm only.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "casadi_model.h"           /* Range, T_REAL */
#include "arm_controller_tables.h" /* written by build.py (fmus_src/common/c_model.py) */

#define PYMAX(a, b) ((b) > (a) ? (b) : (a)) /* Python's max(a, b) */
#define PYMIN(a, b) ((b) < (a) ? (b) : (a)) /* Python's min(a, b) */
#define NPMAX(a, b) ((a) >= (b) || isnan(a) ? (a) : (b)) /* np.maximum */
#define NPMIN(a, b) ((a) <= (b) || isnan(a) ? (a) : (b)) /* np.minimum */
#define CLIPMAX(a, b) ((a) > (b) ? (a) : (b))             /* np.clip's halves */
#define CLIPMIN(a, b) ((a) < (b) ? (a) : (b))
#define MAX_LEAD 0.2         /* ArmController.max_lead, rad */
#define BRAKE_TOLERANCE 1e-4 /* ArmController.brake_tolerance */
#define N_INPUTS 10          /* target.x/y/z, mode, q[1..3], qd[1..3] */

typedef struct {
    /* parameters fixed at initialization */
    double l1, l2, tool, base[3], q_min[3], q_max[3], kp[3], kv[3], max_speed, min_duration;
    int feed_forward, measured;
    /* ArmController */
    double q_des[3], qd_des[3], q_goal[3];
    int has_trajectory;
    double q0[3], q1[3], duration, t_traj;
    int has_target;
    double target[3];
    int reachable;
    /* the adapter: the mode of the last step (if any), resting, and the inputs it saw */
    int has_mode, mode, resting, has_inputs;
    double inputs[N_INPUTS];
} ArmData;

#define MODEL_DATA ArmData
#include "model.h"
#include "hand_model.h" /* start values, checks */

/* the joints' variables are runs of three slots (the declarations' order) */
#define RUN(a) _Static_assert(a##_2_ == a##_1_ + 1 && a##_3_ == a##_1_ + 2, #a " is not a run of slots")
RUN(R_Q);
RUN(R_QD);
RUN(R_Q_DES);
RUN(R_QD_DES);
RUN(R_QDD_CMD);
RUN(R_Q_MIN);
RUN(R_Q_MAX);
RUN(R_KP);
RUN(R_KV);

/* components.arm_control.ik: joint angles for a point of the arm base frame, reachable? */
static int ik(const ArmData *d, const double *target, double *q) {
    double x = target[0], y = target[1], z = target[2];
    double l2 = sqrt(d->l2 * d->l2 + d->tool * d->tool);
    double delta = atan2(d->tool, d->l2);
    double c3 = (x * x + y * y + z * z - pow(d->l1, 2.0) - pow(l2, 2.0)) / (2 * d->l1 * l2);
    int reachable = -1.0 <= c3 && c3 <= 1.0;
    double t3 = -acos(PYMIN(1.0, PYMAX(-1.0, c3)));
    double t1 = atan2(y, x);
    double t2 = atan2(z, sqrt(x * x + y * y)) - atan2(l2 * sin(t3), d->l1 + l2 * cos(t3));
    q[0] = t1, q[1] = t2, q[2] = t3 - delta;
    int within = 1;
    for (int j = 0; j < 3; j++) within &= d->q_min[j] - 1e-12 <= q[j] && q[j] <= d->q_max[j] + 1e-12;
    return reachable && within;
}

/* ArmController.plan: a quintic from the setpoint to the goal at the speed limit */
static void plan(ArmData *d, const double *goal) {
    double delta = 0.0;
    for (int j = 0; j < 3; j++) {
        double a = fabs(goal[j] - d->q_des[j]);
        delta = j == 0 ? a : NPMAX(delta, a);
    }
    double duration = PYMAX(d->min_duration, 1.875 * delta / d->max_speed);
    double g[3] = {goal[0], goal[1], goal[2]};
    memcpy(d->q0, d->q_des, sizeof d->q0);
    memcpy(d->q1, g, sizeof d->q1);
    d->duration = duration;
    d->has_trajectory = 1;
    d->t_traj = 0.0;
    memcpy(d->q_goal, g, sizeof d->q_goal);
}

/* ArmController.set_target (a vehicle-frame point) */
static void set_target(ArmData *d, const double *t) {
    if (d->has_target && t[0] == d->target[0] && t[1] == d->target[1] && t[2] == d->target[2]) return;
    memcpy(d->target, t, sizeof d->target);
    d->has_target = 1;
    double base[3] = {t[0] - d->base[0], t[1] - d->base[1], t[2] - d->base[2]}, q[3];
    d->reachable = ik(d, base, q);
    if (d->reachable) plan(d, q);
}

static int done(const ArmData *d) { return !d->has_trajectory || d->t_traj >= d->duration; }

/* Quintic.at: the reference at t seconds from the trajectory's start */
static void quintic(const ArmData *d, double t, double *q, double *qd, double *qdd) {
    if (d->duration <= 0) {
        for (int j = 0; j < 3; j++) q[j] = d->q1[j], qd[j] = 0.0, qdd[j] = 0.0;
        return;
    }
    double s = PYMIN(PYMAX(t / d->duration, 0.0), 1.0);
    double p = 10 * pow(s, 3.0) - 15 * pow(s, 4.0) + 6 * pow(s, 5.0);
    double v = (30 * pow(s, 2.0) - 60 * pow(s, 3.0) + 30 * pow(s, 4.0)) / d->duration;
    double a = (60 * s - 180 * pow(s, 2.0) + 120 * pow(s, 3.0)) / pow(d->duration, 2.0);
    if (t >= d->duration) v = 0.0, a = 0.0;
    for (int j = 0; j < 3; j++) {
        double dq = d->q1[j] - d->q0[j];
        q[j] = d->q0[j] + dq * p, qd[j] = dq * v, qdd[j] = dq * a;
    }
}

/* ArmController.step: eq. 4 against the measured joints, integrated; the commanded acceleration */
static void control(ArmData *d, const double *q, const double *qd, double dt, double *qdd) {
    if (done(d)) { /* braked: at rest at the goal */
        double eq = 0.0, ev = 0.0;
        for (int j = 0; j < 3; j++) {
            double a = fabs(d->q_goal[j] - q[j]), b = fabs(qd[j]);
            eq = j == 0 ? a : NPMAX(eq, a);
            ev = j == 0 ? b : NPMAX(ev, b);
        }
        if (eq < BRAKE_TOLERANCE && ev < BRAKE_TOLERANCE) {
            memcpy(d->q_des, d->q_goal, sizeof d->q_des);
            for (int j = 0; j < 3; j++) d->qd_des[j] = 0.0, qdd[j] = 0.0;
            if (d->has_trajectory) d->t_traj = PYMAX(d->t_traj, d->duration);
            return;
        }
    }
    double qt[3], qdt[3], qddt[3];
    if (!d->has_trajectory) {
        for (int j = 0; j < 3; j++) qt[j] = d->q_goal[j], qdt[j] = 0.0, qddt[j] = 0.0;
    } else {
        quintic(d, d->t_traj, qt, qdt, qddt);
        d->t_traj += dt;
    }
    for (int j = 0; j < 3; j++) {
        double ff = d->feed_forward ? qddt[j] : 0.0;
        double qf = d->measured ? q[j] : d->q_des[j], qdf = d->measured ? qd[j] : d->qd_des[j];
        qdd[j] = ff + d->kv[j] * (qdt[j] - qdf) + d->kp[j] * (qt[j] - qf); /* eq. 4 */
    }
    for (int j = 0; j < 3; j++) {
        d->qd_des[j] = d->qd_des[j] + qdd[j] * dt;
        double next = d->q_des[j] + d->qd_des[j] * dt;
        double lo = NPMAX(q[j] - MAX_LEAD, d->q_min[j]), hi = NPMIN(q[j] + MAX_LEAD, d->q_max[j]);
        d->q_des[j] = CLIPMIN(CLIPMAX(next, lo), hi);
        if (d->q_des[j] != next) d->qd_des[j] = 0.0;
    }
}

static void publish(Model *m, const double *qdd) {
    ArmData *d = &m->data;
    for (int j = 0; j < 3; j++) {
        m->r[R_Q_DES_1_ + j] = d->q_des[j];
        m->r[R_QD_DES_1_ + j] = d->qd_des[j];
        m->r[R_QDD_CMD_1_ + j] = qdd[j];
    }
    m->b[B_REACHABLE] = d->reachable;
    m->b[B_DONE] = done(d);
}

/* ArmControllerFmu.initialize: the controller made afresh, at rest at the measured joints */
static int model_calculate(Model *m) {
    ArmData *d = &m->data;
    const double *r = m->r;
    if (m->initialized) return 0; /* stepping: the outputs change only in a step */
    if (check_values(m)) return 1;
    d->l1 = r[R_L1], d->l2 = r[R_L2], d->tool = r[R_TOOL];
    d->base[0] = r[R_BASE_X], d->base[1] = r[R_BASE_Y], d->base[2] = r[R_BASE_Z];
    for (int j = 0; j < 3; j++) {
        d->q_min[j] = r[R_Q_MIN_1_ + j], d->q_max[j] = r[R_Q_MAX_1_ + j];
        d->kp[j] = r[R_KP_1_ + j], d->kv[j] = r[R_KV_1_ + j];
        d->q_des[j] = r[R_Q_1_ + j], d->qd_des[j] = 0.0, d->q_goal[j] = r[R_Q_1_ + j];
    }
    d->max_speed = r[R_MAX_SPEED], d->min_duration = r[R_MIN_DURATION];
    d->feed_forward = m->b[B_FEED_FORWARD], d->measured = m->b[B_MEASURED_FEEDBACK];
    d->has_trajectory = 0, d->has_target = 0, d->reachable = 1;
    d->has_mode = 0, d->mode = 0, d->resting = 0, d->has_inputs = 0;
    double zero[3] = {0.0, 0.0, 0.0};
    publish(m, zero);
    return 0;
}

/* ArmControllerFmu.step */
static int model_step(Model *m, double t, double h, int *terminate) {
    ArmData *d = &m->data;
    const double *r = m->r;
    (void)terminate;
    if (check_inputs(m, t)) return 3; /* Error */
    m->r[R_T_DES] = t + h;
    double in[N_INPUTS] = {r[R_TARGET_X], r[R_TARGET_Y], r[R_TARGET_Z], (double)m->i[I_MODE],
                           r[R_Q_1_], r[R_Q_2_], r[R_Q_3_], r[R_QD_1_], r[R_QD_2_], r[R_QD_3_]};
    if (d->resting && d->has_inputs) { /* at rest and the same inputs: a fixed point */
        int same = 1;
        for (int k = 0; k < N_INPUTS; k++) same &= in[k] == d->inputs[k];
        if (same) return 0;
    }
    double before_q[3], before_qd[3];
    memcpy(before_q, d->q_des, sizeof before_q);
    memcpy(before_qd, d->qd_des, sizeof before_qd);
    int mode = m->i[I_MODE];
    if (mode == 1) {
        set_target(d, in);
    } else if (!d->has_mode || mode != d->mode) {
        d->has_target = 0;
        d->reachable = 1;
        if (mode == 2) {
            double stow[3] = {r[R_Q_STOW_1_], r[R_Q_STOW_2_], r[R_Q_STOW_3_]};
            plan(d, stow);
        } else {
            double here[3];
            memcpy(here, d->q_des, sizeof here);
            plan(d, here);
        }
    }
    d->mode = mode, d->has_mode = 1;
    int n = m->i[I_SUBSTEPS] > 1 ? m->i[I_SUBSTEPS] : 1;
    double qdd[3] = {0.0, 0.0, 0.0};
    for (int k = 0; k < n; k++) control(d, in + 4, in + 7, h / n, qdd); /* the measurement held */
    int same = 1;
    for (int j = 0; j < 3; j++) same &= before_q[j] == d->q_des[j] && before_qd[j] == d->qd_des[j];
    d->resting = done(d) && same;
    memcpy(d->inputs, in, sizeof d->inputs);
    d->has_inputs = 1;
    publish(m, qdd);
    return 0;
}

#include "skeleton.c"
