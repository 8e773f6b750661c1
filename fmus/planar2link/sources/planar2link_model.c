/*
 * planar2link_model.c -- two-link planar arm (horizontal plane, no gravity)
 * with exact port and dissipation energy.
 *
 *   M(q) qdd + C(q, qd) qd + tau_f(qd) = tau + J(q)^T F
 *
 *   M = [[a + 2 b c2, d + b c2],      h = -b s2 (Christoffel symbols)
 *        [d + b c2,   d       ]]      C = [[h qd2, h (qd1 + qd2)],
 *                                          [-h qd1, 0            ]]
 * so that Mdot - 2C is skew-symmetric.  a, b, d [kg m^2] are the usual
 * lumped inertia parameters (Lee & Li, Section VI; PAPER_NOTES item 2).
 *
 * Joint friction, per joint i:
 *   tau_f_i = viscous_i qd_i + coulomb_i tanh(qd_i / v_eps)
 * The Coulomb term is SMOOTHED: for |qd_i| >> v_eps it is coulomb_i sign(qd_i);
 * for |qd_i| << v_eps it acts as a viscous damper of coefficient
 * coulomb_i / v_eps.  There is no stiction: a torque below coulomb_i makes the
 * joint creep at about v_eps.  The smoothing is stiff: with an effective
 * inertia m_eff, RK4 needs a substep h/n_substeps well below
 * 2.8 m_eff v_eps / coulomb_i.  Friction power tau_f . qd is >= 0 for
 * viscous_i, coulomb_i >= 0 (checked), so E_dissipated never decreases.
 *
 * Tip kinematics (link lengths l1, l2):
 *   p = [l1 c1 + l2 c12, l1 s1 + l2 s12],  J = dp/dq,  v = J qd.
 *
 * States (RK4 in Co-Simulation): q_1, q_2, qd_1, qd_2 and the energy integrals
 *   E_dissipated = int tau_f . qd dt,  E_actuator = int tau . qd dt,
 *   E_tip = int F . v dt   [J]
 * so that E_kinetic + E_dissipated - E_actuator - E_tip = E_kinetic(0) holds
 * to the accuracy of the integration.  Power is positive INTO the block.
 *
 * No outputs depend directly on the inputs (all are functions of the states).
 * All data live in the instance's value arrays: no global state, so one
 * FMU can be instantiated any number of times (master and slave robots).
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "cosim_model.h"

/* Real variables: vr = index.  Must match ../modelDescription.xml. */
enum {
    R_TIME,          /* 0  time [s], independent */
    R_A,             /* 1  inertia parameter a [kg.m2], parameter (fixed) */
    R_B,             /* 2  inertia parameter b [kg.m2], parameter (fixed) */
    R_D,             /* 3  inertia parameter d [kg.m2], parameter (fixed) */
    R_L1,            /* 4  length of link 1 [m], parameter (fixed) */
    R_L2,            /* 5  length of link 2 [m], parameter (fixed) */
    R_VISCOUS_1,     /* 6  viscous friction joint 1 [N.m.s/rad], parameter (tunable) */
    R_VISCOUS_2,     /* 7  viscous friction joint 2 [N.m.s/rad], parameter (tunable) */
    R_COULOMB_1,     /* 8  Coulomb friction joint 1 [N.m], parameter (tunable) */
    R_COULOMB_2,     /* 9  Coulomb friction joint 2 [N.m], parameter (tunable) */
    R_V_EPS,         /* 10 Coulomb smoothing velocity [rad/s], parameter (tunable) */
    R_Q0_1,          /* 11 initial q_1 [rad], parameter (fixed) */
    R_Q0_2,          /* 12 initial q_2 [rad], parameter (fixed) */
    R_QD0_1,         /* 13 initial qd_1 [rad/s], parameter (fixed) */
    R_QD0_2,         /* 14 initial qd_2 [rad/s], parameter (fixed) */
    R_TAU_1,         /* 15 actuator torque joint 1 [N.m], input */
    R_TAU_2,         /* 16 actuator torque joint 2 [N.m], input */
    R_F_X,           /* 17 force on the tip, x [N], input */
    R_F_Y,           /* 18 force on the tip, y [N], input */
    R_Q_1,           /* 19 joint angle 1 [rad], output, state */
    R_Q_2,           /* 20 joint angle 2 [rad], output, state */
    R_QD_1,          /* 21 joint velocity 1 [rad/s], output, state */
    R_QD_2,          /* 22 joint velocity 2 [rad/s], output, state */
    R_P_X,           /* 23 tip position x [m], output */
    R_P_Y,           /* 24 tip position y [m], output */
    R_V_X,           /* 25 tip velocity x [m/s], output */
    R_V_Y,           /* 26 tip velocity y [m/s], output */
    R_E_KINETIC,     /* 27 0.5 qd^T M qd [J], output */
    R_E_DISSIPATED,  /* 28 int tau_f . qd dt [J], output, state */
    R_E_ACTUATOR,    /* 29 int tau . qd dt [J], output, state */
    R_E_TIP,         /* 30 int F . v dt [J], output, state */
    R_DER_Q_1,       /* 31 der(q_1) [rad/s] */
    R_DER_Q_2,       /* 32 der(q_2) [rad/s] */
    R_DER_QD_1,      /* 33 der(qd_1) [rad/s2] */
    R_DER_QD_2,      /* 34 der(qd_2) [rad/s2] */
    R_DER_E_DISS,    /* 35 der(E_dissipated) [W] */
    R_DER_E_ACT,     /* 36 der(E_actuator) [W] */
    R_DER_E_TIP,     /* 37 der(E_tip) [W] */
    N_REAL
};

/* Integer variables: vr = 100 + index. */
#define INTEGER_VR0 100
enum { I_N_SUBSTEPS, /* 100 RK4 substeps per communication step, parameter */
       N_INTEGER };

/* No Boolean variables (the range starts at 200 to keep the convention). */
#define BOOLEAN_VR0 200
#define N_BOOLEAN 0

static const unsigned STATES[] = {R_Q_1, R_Q_2, R_QD_1, R_QD_2,
                                  R_E_DISSIPATED, R_E_ACTUATOR, R_E_TIP};
static const unsigned DERIVATIVES[] = {R_DER_Q_1, R_DER_Q_2, R_DER_QD_1, R_DER_QD_2,
                                       R_DER_E_DISS, R_DER_E_ACT, R_DER_E_TIP};

static void set_defaults(cosim_vars *v)
{
    double *r = v->r;
    /* Lee & Li, Section VI, master robot (PAPER_NOTES item 2). */
    r[R_A] = 0.0889;
    r[R_B] = 0.0072;
    r[R_D] = 0.0113;
    r[R_L1] = 0.14;
    r[R_L2] = 0.14;
    r[R_VISCOUS_1] = 0.0;
    r[R_VISCOUS_2] = 0.0;
    r[R_COULOMB_1] = 0.0;
    r[R_COULOMB_2] = 0.0;
    r[R_V_EPS] = 1e-3;
    r[R_Q0_1] = 0.3;
    r[R_Q0_2] = 1.2;
    r[R_QD0_1] = 0.0;
    r[R_QD0_2] = 0.0;
    r[R_TAU_1] = 0.0;
    r[R_TAU_2] = 0.0;
    r[R_F_X] = 0.0;
    r[R_F_Y] = 0.0;
    v->i[I_N_SUBSTEPS] = 10;
}

/* Friction parameters are tunable: checked at initialization and whenever
   the equations are evaluated (a few comparisons: the usual case, all valid,
   is one expression without the table and its loop, which cost more than the
   arm's dynamics). For x >= 0, isfinite(x) is x <= DBL_MAX; NaN fails both. */
static int check_friction(cosim_vars *v)
{
    const double *r = v->r;
    if (r[R_VISCOUS_1] >= 0.0 && r[R_VISCOUS_1] <= DBL_MAX
        && r[R_VISCOUS_2] >= 0.0 && r[R_VISCOUS_2] <= DBL_MAX
        && r[R_COULOMB_1] >= 0.0 && r[R_COULOMB_1] <= DBL_MAX
        && r[R_COULOMB_2] >= 0.0 && r[R_COULOMB_2] <= DBL_MAX
        && r[R_V_EPS] > 0.0 && r[R_V_EPS] <= DBL_MAX)
        return 0;
    static const struct { unsigned vr; const char *name, *unit; } P[] = {
        {R_VISCOUS_1, "viscous_1", "N.m.s/rad"},
        {R_VISCOUS_2, "viscous_2", "N.m.s/rad"},
        {R_COULOMB_1, "coulomb_1", "N.m"},
        {R_COULOMB_2, "coulomb_2", "N.m"},
    };
    size_t j;
    for (j = 0; j < sizeof P / sizeof P[0]; j++) {
        double x = r[P[j].vr];
        if (!(x >= 0.0) || !isfinite(x)) {
            cosim_log_error(v, "planar2link: friction %s (vr %u) must be finite and >= 0 "
                            "(friction may only dissipate), got %g %s",
                            P[j].name, P[j].vr, x, P[j].unit);
            return 1;
        }
    }
    if (!(r[R_V_EPS] > 0.0) || !isfinite(r[R_V_EPS])) {
        cosim_log_error(v, "planar2link: Coulomb smoothing velocity v_eps (vr %u) must be "
                        "finite and > 0, got %g rad/s", (unsigned)R_V_EPS, r[R_V_EPS]);
        return 1;
    }
    return 0;
}

static int initialize(cosim_vars *v)
{
    double *r = v->r;
    double a = r[R_A], b = r[R_B], d = r[R_D];
    /* det M(q) = a d - d^2 - b^2 cos^2 q2 >= a d - d^2 - b^2; with d > 0 the
       2x2 matrix M(q) is then positive definite for every q. */
    double det_min = a * d - d * d - b * b;
    if (!isfinite(a) || !isfinite(b) || !isfinite(d) || !(a > 0.0) || !(d > 0.0)
        || !(det_min > 0.0)) {
        cosim_log_error(v, "planar2link: inertia matrix M(q) = [[a + 2 b cos q2, d + b cos q2], "
                        "[d + b cos q2, d]] is not positive definite for all q: need a > 0, "
                        "d > 0 and a d - d^2 - b^2 > 0, got a = %g, b = %g, d = %g kg.m2 "
                        "(a d - d^2 - b^2 = %g kg2.m4)", a, b, d, det_min);
        return 1;
    }
    if (!(r[R_L1] > 0.0) || !(r[R_L2] > 0.0) || !isfinite(r[R_L1]) || !isfinite(r[R_L2])) {
        cosim_log_error(v, "planar2link: link lengths l1 (vr %u) and l2 (vr %u) must be finite "
                        "and > 0, got %g m and %g m", (unsigned)R_L1, (unsigned)R_L2,
                        r[R_L1], r[R_L2]);
        return 1;
    }
    if (check_friction(v)) return 1;
    r[R_Q_1] = r[R_Q0_1];
    r[R_Q_2] = r[R_Q0_2];
    r[R_QD_1] = r[R_QD0_1];
    r[R_QD_2] = r[R_QD0_2];
    r[R_E_DISSIPATED] = 0.0;
    r[R_E_ACTUATOR] = 0.0;
    r[R_E_TIP] = 0.0;
    return 0;
}

/* sin and cos of q1, q2 and q1 + q2, memoized in the scratch memory v->w
   together with the exact bits of the q they belong to.  An RK4 doStep
   evaluates the equations at the state it ends with three times: the refresh
   of the derivatives and of the outputs after the step, and the first stage of
   the next step (the inputs differ, q does not).  The memo computes the three
   sincos once for the three; the values are those of the calls it saves (the
   same functions of the same arguments, and glibc's sincos gives the bits of
   sin and cos). */
enum { W_VALID, W_Q1, W_Q2, W_S1, W_C1, W_S2, W_C2, W_S12, W_C12, N_WORK };

static int same_bits(double a, double b)
{
    uint64_t x, y;
    memcpy(&x, &a, sizeof x);
    memcpy(&y, &b, sizeof y);
    return x == y;
}

static const double *trig(cosim_vars *v)
{
    double *w = v->w;
    const double *r = v->r;
    double q1 = r[R_Q_1], q2 = r[R_Q_2], q12;
    if (w[W_VALID] != 0.0 && same_bits(w[W_Q1], q1) && same_bits(w[W_Q2], q2)) return w;
    q12 = q1 + q2;
    w[W_S1] = sin(q1);
    w[W_C1] = cos(q1);
    w[W_S2] = sin(q2);
    w[W_C2] = cos(q2);
    w[W_S12] = sin(q12);
    w[W_C12] = cos(q12);
    w[W_Q1] = q1;
    w[W_Q2] = q2;
    w[W_VALID] = 1.0;
    return w;
}

/* The Jacobian J = dp/dq at the current q (row-major j[0..3], from the memo
   `t` of trig()) and, if p is not NULL, the tip position. */
static void kinematics(const double *r, const double *t, double j[4], double *p)
{
    double c1 = t[W_C1], s1 = t[W_S1], c12 = t[W_C12], s12 = t[W_S12];
    double l1 = r[R_L1], l2 = r[R_L2];
    j[0] = -l1 * s1 - l2 * s12;   /* dp_x/dq1 */
    j[1] = -l2 * s12;             /* dp_x/dq2 */
    j[2] = l1 * c1 + l2 * c12;    /* dp_y/dq1 */
    j[3] = l2 * c12;              /* dp_y/dq2 */
    if (p) {
        p[0] = l1 * c1 + l2 * c12;
        p[1] = l1 * s1 + l2 * s12;
    }
}

/* Coulomb friction torque, smoothed: c tanh(w / eps). Without Coulomb friction
   (c = 0, the usual case) tanh is not evaluated: it was 8 % of the arm's
   instructions. The torque is then +0 where c tanh gave +-0, which leaves every
   sum it enters unchanged but for the sign of a zero. */
static double coulomb(double c, double w, double eps)
{
    return c == 0.0 ? 0.0 : c * tanh(w / eps);
}

static int derivatives(cosim_vars *v)
{
    double *r = v->r;
    double w1 = r[R_QD_1], w2 = r[R_QD_2];
    const double *t = trig(v);
    double c2 = t[W_C2], s2 = t[W_S2];
    double b = r[R_B], d = r[R_D];
    double m11 = r[R_A] + 2.0 * b * c2, m12 = d + b * c2, m22 = d;
    double h = -b * s2;
    double cqd1 = h * w2 * w1 + h * (w1 + w2) * w2;   /* (C qd)_1 */
    double cqd2 = -h * w1 * w1;                       /* (C qd)_2 */
    double f1, f2, j[4], vx, vy, rhs1, rhs2, det;
    if (check_friction(v)) return 1;
    f1 = r[R_VISCOUS_1] * w1 + coulomb(r[R_COULOMB_1], w1, r[R_V_EPS]);
    f2 = r[R_VISCOUS_2] * w2 + coulomb(r[R_COULOMB_2], w2, r[R_V_EPS]);
    kinematics(r, t, j, NULL);
    vx = j[0] * w1 + j[1] * w2;
    vy = j[2] * w1 + j[3] * w2;
    /* M qdd = tau + J^T F - C qd - tau_f, solved by Cramer's rule (det > 0). */
    rhs1 = r[R_TAU_1] + j[0] * r[R_F_X] + j[2] * r[R_F_Y] - cqd1 - f1;
    rhs2 = r[R_TAU_2] + j[1] * r[R_F_X] + j[3] * r[R_F_Y] - cqd2 - f2;
    det = m11 * m22 - m12 * m12;
    r[R_DER_Q_1] = w1;
    r[R_DER_Q_2] = w2;
    r[R_DER_QD_1] = (m22 * rhs1 - m12 * rhs2) / det;
    r[R_DER_QD_2] = (m11 * rhs2 - m12 * rhs1) / det;
    r[R_DER_E_DISS] = f1 * w1 + f2 * w2;
    r[R_DER_E_ACT] = r[R_TAU_1] * w1 + r[R_TAU_2] * w2;
    r[R_DER_E_TIP] = r[R_F_X] * vx + r[R_F_Y] * vy;
    return 0;
}

static int outputs(cosim_vars *v)
{
    double *r = v->r;
    double w1 = r[R_QD_1], w2 = r[R_QD_2];
    const double *t = trig(v);
    double c2 = t[W_C2], b = r[R_B], d = r[R_D];
    double m11 = r[R_A] + 2.0 * b * c2, m12 = d + b * c2, m22 = d;
    double j[4], p[2];
    kinematics(r, t, j, p);
    r[R_P_X] = p[0];
    r[R_P_Y] = p[1];
    r[R_V_X] = j[0] * w1 + j[1] * w2;
    r[R_V_Y] = j[2] * w1 + j[3] * w2;
    r[R_E_KINETIC] = 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2);
    return 0;
}

const cosim_model COSIM_MODEL = {
    .name = "planar2link",
    .n_real = N_REAL,
    .n_integer = N_INTEGER,
    .n_boolean = N_BOOLEAN,
    .integer_vr0 = INTEGER_VR0,
    .boolean_vr0 = BOOLEAN_VR0,
    .nx = sizeof STATES / sizeof STATES[0],
    .state_vr = STATES,
    .derivative_vr = DERIVATIVES,
    .n_substeps_vr = INTEGER_VR0 + I_N_SUBSTEPS,
    .set_defaults = set_defaults,
    .initialize = initialize,
    .derivatives = derivatives,
    .outputs = outputs,
    .after_substep = NULL,
    .n_work = N_WORK,
};
