/*
 * bouncing_ball_model.c -- a ball under gravity bouncing on the ground h = 0.
 *
 *   h' = v,  v' = -g - d v;   at h = 0 with v < 0:  v := -e v
 *
 * (d >= 0 a linear air drag [1/s], 0 by default: then the flight is a
 * parabola that RK4 integrates exactly, and only locating the events errs;
 * with drag the right-hand side stays smooth, so RK4 keeps its order).
 * A kick at t_kick (a time event, when t_kick >= 0) adds v_kick to v.
 *
 * One event indicator, z = h: the importer locates where it changes sign
 * and calls fmi2NewDiscreteStates there, which applies the bounce and records
 * its time in t_bounce.  A rebound slower than v_min leaves the ball resting
 * on the ground (h = v = 0, derivatives zero, z = 1), so the bounces do not
 * accumulate without end (the Zeno point of an ideal ball).
 *
 * Closed form for tests: the first impact at t1 = (v0 + sqrt(v0^2 + 2 g h0)) / g
 * with speed w1 = sqrt(v0^2 + 2 g h0), then flights of 2 e^k w1 / g.
 */
#include "cosim_model.h"

/* Real variables: vr = index. */
enum {
    R_TIME,      /* 0  time [s] */
    R_H0,        /* 1  initial height [m], parameter */
    R_V0,        /* 2  initial velocity [m/s], parameter */
    R_G,         /* 3  gravity [m/s2], parameter */
    R_E,         /* 4  coefficient of restitution, parameter */
    R_V_MIN,     /* 5  slowest rebound [m/s], parameter */
    R_H,         /* 6  height [m], output, state */
    R_V,         /* 7  velocity [m/s], output, state */
    R_DER_H,     /* 8  der(h) */
    R_DER_V,     /* 9  der(v) */
    R_T_BOUNCE,  /* 10 time of the last bounce [s], output */
    R_DRAG,      /* 11 linear drag d [1/s], parameter */
    R_T_KICK,    /* 12 time of the kick [s] (< 0: none), parameter */
    R_V_KICK,    /* 13 velocity the kick adds [m/s], parameter */
    N_REAL
};

#define INTEGER_VR0 100
enum { I_N_SUBSTEPS, I_N_BOUNCES, N_INTEGER };

#define BOOLEAN_VR0 200
enum { B_RESTING, B_KICKED, N_BOOLEAN };

static const unsigned STATES[] = {R_H, R_V};
static const unsigned DERIVATIVES[] = {R_DER_H, R_DER_V};

static void set_defaults(cosim_vars *v)
{
    double *r = v->r;
    r[R_H0] = 1.0;
    r[R_V0] = 0.0;
    r[R_G] = 9.81;
    r[R_E] = 0.7;
    r[R_V_MIN] = 0.1;
    r[R_T_BOUNCE] = -1.0;
    r[R_DRAG] = 0.0;
    r[R_T_KICK] = -1.0;
    r[R_V_KICK] = 0.0;
    v->i[I_N_SUBSTEPS] = 1;
    v->i[I_N_BOUNCES] = 0;
    v->b[B_RESTING] = 0;
    v->b[B_KICKED] = 0;
}

static int initialize(cosim_vars *v)
{
    double *r = v->r;
    if (!(r[R_G] >= 0.0) || !(r[R_E] >= 0.0 && r[R_E] <= 1.0) || !(r[R_H0] >= 0.0)
        || !(r[R_DRAG] >= 0.0)) {
        cosim_log_error(v, "bouncing_ball: need g >= 0, 0 <= e <= 1, h0 >= 0 and drag >= 0");
        return 1;
    }
    r[R_H] = r[R_H0];
    r[R_V] = r[R_V0];
    r[R_T_BOUNCE] = -1.0;
    v->i[I_N_BOUNCES] = 0;
    v->b[B_RESTING] = 0;
    v->b[B_KICKED] = 0;
    return 0;
}

static int derivatives(cosim_vars *v)
{
    double *r = v->r;
    if (v->b[B_RESTING]) {
        r[R_DER_H] = r[R_DER_V] = 0.0;
        return 0;
    }
    r[R_DER_H] = r[R_V];
    r[R_DER_V] = -r[R_G] - r[R_DRAG] * r[R_V];
    return 0;
}

static int outputs(cosim_vars *v)
{
    (void)v;
    return 0;
}

static int event_indicators(cosim_vars *v, double *z)
{
    z[0] = v->b[B_RESTING] ? 1.0 : v->r[R_H];
    return 0;
}

static double next_event_time(cosim_vars *v)
{
    return (v->r[R_T_KICK] >= 0.0 && !v->b[B_KICKED]) ? v->r[R_T_KICK] : -1.0;
}

static int event(cosim_vars *v, int *states_changed)
{
    double *r = v->r;
    if (r[R_T_KICK] >= 0.0 && !v->b[B_KICKED] && r[R_TIME] >= r[R_T_KICK]) {
        v->b[B_KICKED] = 1;
        v->b[B_RESTING] = 0;
        r[R_V] += r[R_V_KICK];
        *states_changed = 1;
    }
    if (v->b[B_RESTING] || !(r[R_H] <= 0.0 && r[R_V] < 0.0)) return 0;
    r[R_H] = 0.0;
    r[R_V] = -r[R_E] * r[R_V];
    r[R_T_BOUNCE] = r[R_TIME];
    v->i[I_N_BOUNCES]++;
    if (r[R_V] < r[R_V_MIN]) {
        r[R_V] = 0.0;
        v->b[B_RESTING] = 1;
    }
    *states_changed = 1;
    return 0;
}

const cosim_model COSIM_MODEL = {
    .name = "bouncing_ball",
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
    .nz = 1,
    .event_indicators = event_indicators,
    .event = event,
    .next_event_time = next_event_time,
};
