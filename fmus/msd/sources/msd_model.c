/*
 * msd_model.c -- mass-spring-damper with exact port and dissipation energy.
 *
 *   m x'' = F - k x - c x'
 *
 * States (RK4 in Co-Simulation): x [m], v [m/s], and the energy integrals
 *   E_dissipated = int c v^2 dt  [J]     E_port = int F v dt  [J]
 * so that E_stored(t) + E_dissipated(t) - E_port(t) = E_stored(0) holds to
 * the accuracy of the integration.  Power is positive INTO the block.
 *
 * Used by fmus/msd (FMI 2.0 CS + ME) and fmus/msd3 (FMI 3.0 CS); the value
 * references below must match both modelDescription.xml files.
 */
#include <math.h>

#include "cosim_model.h"

/* Real variables: vr = index. */
enum {
    R_TIME,          /* 0  time [s], independent */
    R_M,             /* 1  mass m [kg], parameter */
    R_K,             /* 2  spring stiffness k [N/m], parameter */
    R_C,             /* 3  damping c [N.s/m], parameter */
    R_X0,            /* 4  initial position [m], parameter */
    R_V0,            /* 5  initial velocity [m/s], parameter */
    R_F,             /* 6  force on the mass F [N], input */
    R_X,             /* 7  position x [m], output, state */
    R_V,             /* 8  velocity v [m/s], output, state */
    R_A,             /* 9  acceleration a = der(v) [m/s2], output (feedthrough from F) */
    R_E_STORED,      /* 10 0.5 m v^2 + 0.5 k x^2 [J], output */
    R_E_DISSIPATED,  /* 11 int c v^2 dt [J], output, state */
    R_E_PORT,        /* 12 int F v dt [J], output, state */
    R_DER_X,         /* 13 der(x) [m/s] */
    R_DER_V,         /* 14 der(v) [m/s2] */
    R_DER_E_DISS,    /* 15 der(E_dissipated) [W] */
    R_DER_E_PORT,    /* 16 der(E_port) [W] */
    N_REAL
};

/* Integer variables: vr = 100 + index. */
#define INTEGER_VR0 100
enum { I_N_SUBSTEPS, /* 100 RK4 substeps per communication step, parameter */
       I_N_STEPS,    /* 101 number of doSteps taken, output */
       N_INTEGER };

/* Boolean variables: vr = 200 + index. */
#define BOOLEAN_VR0 200
enum { B_CLAMP_TO_REST, /* 200 hold the mass: all derivatives zero, parameter */
       B_MOVING,        /* 201 |v| > 1e-3 m/s, output */
       N_BOOLEAN };

static const unsigned STATES[] = {R_X, R_V, R_E_DISSIPATED, R_E_PORT};
static const unsigned DERIVATIVES[] = {R_DER_X, R_DER_V, R_DER_E_DISS, R_DER_E_PORT};

static void set_defaults(cosim_vars *v)
{
    double *r = v->r;
    r[R_M] = 1.0;
    r[R_K] = 100.0;
    r[R_C] = 0.5;
    r[R_X0] = 0.1;
    r[R_V0] = 0.0;
    r[R_F] = 0.0;
    v->i[I_N_SUBSTEPS] = 10;
    v->i[I_N_STEPS] = 0;
    v->b[B_CLAMP_TO_REST] = 0;
    v->b[B_MOVING] = 0;
}

static int initialize(cosim_vars *v)
{
    double *r = v->r;
    if (!(r[R_M] > 0.0)) {
        cosim_log_error(v, "msd: mass m (vr 1) must be > 0, got %g kg", r[R_M]);
        return 1;
    }
    r[R_X] = r[R_X0];
    r[R_V] = r[R_V0];
    r[R_E_DISSIPATED] = 0.0;
    r[R_E_PORT] = 0.0;
    v->i[I_N_STEPS] = 0;
    return 0;
}

static int derivatives(cosim_vars *v)
{
    double *r = v->r;
    if (v->b[B_CLAMP_TO_REST]) {
        r[R_DER_X] = r[R_DER_V] = r[R_DER_E_DISS] = r[R_DER_E_PORT] = 0.0;
        return 0;
    }
    r[R_DER_X] = r[R_V];
    r[R_DER_V] = (r[R_F] - r[R_K] * r[R_X] - r[R_C] * r[R_V]) / r[R_M];
    r[R_DER_E_DISS] = r[R_C] * r[R_V] * r[R_V];
    r[R_DER_E_PORT] = r[R_F] * r[R_V];
    return 0;
}

static int outputs(cosim_vars *v)
{
    double *r = v->r;
    r[R_A] = r[R_DER_V];
    r[R_E_STORED] = 0.5 * r[R_M] * r[R_V] * r[R_V] + 0.5 * r[R_K] * r[R_X] * r[R_X];
    v->b[B_MOVING] = fabs(r[R_V]) > 1e-3;
    return 0;
}

static int after_substep(cosim_vars *v, double dt, int end_of_step)
{
    (void)dt;
    if (end_of_step) v->i[I_N_STEPS]++;
    return 0;
}

const cosim_model COSIM_MODEL = {
    .name = "msd",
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
    .after_substep = after_substep,
};
