/*
 * wall_model.c -- a one-sided wall with Kelvin-Voigt or Hunt-Crossley contact,
 * the same equations as the native block cosim/blocks/contact.py (class Wall).
 *
 * The wall is the half-plane behind the line through `point` with unit normal
 * n = normal / |normal| pointing into free space.  With the tip at p moving
 * at v:
 *
 *   delta     = -((p - point) . n)        penetration [m] (< 0: a gap)
 *   delta_dot = -(v . n)                  its rate [m/s]
 *
 * and, for delta > 0 (no force at all for delta <= 0),
 *
 *   law 0, Kelvin-Voigt:   elastic = k delta,    f = elastic + c delta_dot
 *   law 1, Hunt-Crossley:  elastic = k delta^e,  f = elastic (1 + c delta_dot)  (c in s/m)
 *
 * f is clipped at 0 (the wall pushes, it never pulls); the force on the robot
 * is F = f n.  E_stored = elastic delta / (e + 1) (e = 1 for Kelvin-Voigt),
 * i.e. k delta^(e+1) / (e+1).
 *
 * E_dissipated integrates (f - elastic) delta_dot, the power that does not go
 * into the spring, >= 0 for both laws, clipping included.  It is NOT a
 * continuous state: like the native block's update, it is accumulated with
 * the inputs held over the step, by the rectangle rule
 *     E_dissipated += (f - elastic) delta_dot dt
 * in after_substep: once per doStep of length h with n_substeps = 1 (the
 * default; bit-identical to the native Wall), n_substeps times with h / n
 * otherwise; in Model Exchange once per completed integrator step, with dt
 * the time since the previous one and the inputs as last set.  The FMU has no
 * continuous states, so the RK4 of the core only evaluates the (empty)
 * derivatives.
 *
 * The expressions below are written in the same order as the Python ones so
 * that, compiled with -ffp-contract=off, every output equals the native
 * block's to the bit.
 */
#include <math.h>

#include "cosim_model.h"

/* Real variables: vr = index.  Must match ../modelDescription.xml. */
enum {
    R_TIME,          /* 0  time [s], independent */
    R_POINT_X,       /* 1  a point on the wall surface, x [m], parameter (tunable) */
    R_POINT_Y,       /* 2  ... y [m], parameter (tunable) */
    R_NORMAL_X,      /* 3  direction from the wall into free space, x, parameter (tunable) */
    R_NORMAL_Y,      /* 4  ... y; normalised here, must not be zero */
    R_STIFFNESS,     /* 5  k [N/m] (Hunt-Crossley: N/m^e), parameter (tunable) */
    R_DAMPING,       /* 6  c [N.s/m] (Hunt-Crossley: lambda), parameter (tunable) */
    R_EXPONENT,      /* 7  e of Hunt-Crossley, parameter (tunable) */
    R_P_X,           /* 8  tip position x [m], input */
    R_P_Y,           /* 9  tip position y [m], input */
    R_V_X,           /* 10 tip velocity x [m/s], input */
    R_V_Y,           /* 11 tip velocity y [m/s], input */
    R_F_X,           /* 12 contact force on the robot x [N], output */
    R_F_Y,           /* 13 contact force on the robot y [N], output */
    R_E_STORED,      /* 14 k delta^(e+1) / (e+1) [J], output */
    R_E_DISSIPATED,  /* 15 sum of (f - elastic) delta_dot dt [J], output (accumulated) */
    R_PENETRATION,   /* 16 delta [m], output */
    N_REAL
};

/* Integer variables: vr = 100 + index. */
#define INTEGER_VR0 100
enum { I_N_SUBSTEPS, /* 100 accumulations of E_dissipated per doStep, parameter */
       I_LAW,        /* 101 0: Kelvin-Voigt, 1: Hunt-Crossley, parameter (fixed) */
       N_INTEGER };

/* No Boolean variables (the range starts at 200 to keep the convention). */
#define BOOLEAN_VR0 200
#define N_BOOLEAN 0

enum { LAW_KELVIN_VOIGT = 0, LAW_HUNT_CROSSLEY = 1 };

static void set_defaults(cosim_vars *v)
{
    double *r = v->r;
    /* The wall of diagrams/environments/wall_kelvin_voigt.yaml. */
    r[R_POINT_X] = 0.0;
    r[R_POINT_Y] = 0.485;
    r[R_NORMAL_X] = 0.0;
    r[R_NORMAL_Y] = -1.0;
    r[R_STIFFNESS] = 3.3e4;
    r[R_DAMPING] = 50.0;
    r[R_EXPONENT] = 1.5;
    r[R_P_X] = 0.0;
    r[R_P_Y] = 0.0;
    r[R_V_X] = 0.0;
    r[R_V_Y] = 0.0;
    v->i[I_N_SUBSTEPS] = 1;
    v->i[I_LAW] = LAW_KELVIN_VOIGT;
}

/* The checks of the native Wall.configure; parameters are tunable, so they
   are re-checked whenever the equations are evaluated (a few comparisons). */
static int check_parameters(cosim_vars *v)
{
    const double *r = v->r;
    static const struct { unsigned vr; const char *name, *unit; } P[] = {
        {R_POINT_X, "point_x", "m"}, {R_POINT_Y, "point_y", "m"},
        {R_NORMAL_X, "normal_x", ""}, {R_NORMAL_Y, "normal_y", ""},
        {R_STIFFNESS, "stiffness", "N/m"}, {R_DAMPING, "damping", "N.s/m"},
        {R_EXPONENT, "exponent", ""},
    };
    size_t j;
    int32_t law = v->i[I_LAW];
    for (j = 0; j < sizeof P / sizeof P[0]; j++) {
        if (!isfinite(r[P[j].vr])) {
            cosim_log_error(v, "wall: parameter %s (vr %u) must be finite, got %g %s",
                            P[j].name, P[j].vr, r[P[j].vr], P[j].unit);
            return 1;
        }
    }
    if (r[R_NORMAL_X] == 0.0 && r[R_NORMAL_Y] == 0.0) {
        cosim_log_error(v, "wall: the normal (normal_x vr %u, normal_y vr %u) must not be zero: "
                        "it is the direction from the wall into free space, got (%g, %g)",
                        (unsigned)R_NORMAL_X, (unsigned)R_NORMAL_Y, r[R_NORMAL_X], r[R_NORMAL_Y]);
        return 1;
    }
    if (!(r[R_STIFFNESS] >= 0.0) || !(r[R_DAMPING] >= 0.0)) {
        cosim_log_error(v, "wall: stiffness (vr %u) and damping (vr %u) must be >= 0, got %g "
                        "and %g", (unsigned)R_STIFFNESS, (unsigned)R_DAMPING,
                        r[R_STIFFNESS], r[R_DAMPING]);
        return 1;
    }
    if (!(r[R_EXPONENT] >= 1.0)) {
        cosim_log_error(v, "wall: exponent (vr %u) must be >= 1, got %g",
                        (unsigned)R_EXPONENT, r[R_EXPONENT]);
        return 1;
    }
    if (law != LAW_KELVIN_VOIGT && law != LAW_HUNT_CROSSLEY) {
        cosim_log_error(v, "wall: law (vr %u) must be 0 (Kelvin-Voigt) or 1 (Hunt-Crossley), "
                        "got %ld", (unsigned)(INTEGER_VR0 + I_LAW), (long)law);
        return 1;
    }
    return 0;
}

typedef struct {
    double n[2];     /* unit normal */
    double delta;    /* penetration [m] */
    double rate;     /* its rate [m/s] */
    double force;    /* normal force f >= 0 [N] */
    double elastic;  /* elastic part of f [N] */
} contact_state;

/* Wall._contact of the native block, operation for operation. */
static int contact(cosim_vars *v, contact_state *c)
{
    const double *r = v->r;
    double norm, k, d, e, force;
    if (check_parameters(v)) return 1;
    /* np.linalg.norm of a 2-vector: sqrt(x . x). */
    norm = sqrt(r[R_NORMAL_X] * r[R_NORMAL_X] + r[R_NORMAL_Y] * r[R_NORMAL_Y]);
    c->n[0] = r[R_NORMAL_X] / norm;
    c->n[1] = r[R_NORMAL_Y] / norm;
    c->delta = -((r[R_P_X] - r[R_POINT_X]) * c->n[0] + (r[R_P_Y] - r[R_POINT_Y]) * c->n[1]);
    c->rate = -(r[R_V_X] * c->n[0] + r[R_V_Y] * c->n[1]);
    if (c->delta <= 0.0) {
        c->force = 0.0;
        c->elastic = 0.0;
        return 0;
    }
    d = c->delta;
    k = r[R_STIFFNESS];
    e = r[R_EXPONENT];
    if (v->i[I_LAW] == LAW_KELVIN_VOIGT) {
        c->elastic = k * d;
        force = c->elastic + r[R_DAMPING] * c->rate;
    } else {
        c->elastic = k * pow(d, e);
        force = c->elastic * (1.0 + r[R_DAMPING] * c->rate);
    }
    /* Python's max(force, 0.0): force unless 0.0 > force. */
    c->force = (0.0 > force) ? 0.0 : force;
    return 0;
}

static int initialize(cosim_vars *v)
{
    if (check_parameters(v)) return 1;
    v->r[R_E_DISSIPATED] = 0.0;
    return 0;
}

static int derivatives(cosim_vars *v)
{
    (void)v; /* no continuous states */
    return 0;
}

static int outputs(cosim_vars *v)
{
    double *r = v->r;
    contact_state c;
    if (contact(v, &c)) return 1;
    r[R_F_X] = c.force * c.n[0];
    r[R_F_Y] = c.force * c.n[1];
    if (c.delta > 0.0) {
        double e = v->i[I_LAW] == LAW_KELVIN_VOIGT ? 1.0 : r[R_EXPONENT];
        r[R_E_STORED] = c.elastic * c.delta / (e + 1.0);
    } else {
        r[R_E_STORED] = 0.0;
    }
    r[R_PENETRATION] = c.delta;
    return 0;
}

/* Wall.update of the native block: the rectangle rule with the held inputs. */
static int after_substep(cosim_vars *v, double dt, int end_of_step)
{
    contact_state c;
    (void)end_of_step;
    if (contact(v, &c)) return 1;
    v->r[R_E_DISSIPATED] += (c.force - c.elastic) * c.rate * dt;
    return 0;
}

const cosim_model COSIM_MODEL = {
    .name = "wall",
    .n_real = N_REAL,
    .n_integer = N_INTEGER,
    .n_boolean = N_BOOLEAN,
    .integer_vr0 = INTEGER_VR0,
    .boolean_vr0 = BOOLEAN_VR0,
    .nx = 0,
    .state_vr = NULL,
    .derivative_vr = NULL,
    .n_substeps_vr = INTEGER_VR0 + I_N_SUBSTEPS,
    .set_defaults = set_defaults,
    .initialize = initialize,
    .derivatives = derivatives,
    .outputs = outputs,
    .after_substep = after_substep,
};
