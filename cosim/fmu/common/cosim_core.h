/*
 * cosim_core.h -- FMI-version independent part of our FMUs: instance
 * memory, value reference checks, the RK4 co-simulation step, Model
 * Exchange state access, FMU state snapshots and logging.
 *
 * fmi2_cosim.c and fmi3_cosim.c are thin layers over these functions, so
 * FMI 2 and FMI 3 builds of one model give bit-identical results.
 * Status codes have the numeric values of fmi2Status and fmi3Status.
 */
#ifndef COSIM_CORE_H
#define COSIM_CORE_H

#include "cosim_model.h"

typedef enum {
    COSIM_OK = 0, COSIM_WARNING = 1, COSIM_DISCARD = 2, COSIM_ERROR = 3, COSIM_FATAL = 4
} cosim_status;

typedef enum { COSIM_REAL, COSIM_INTEGER, COSIM_BOOLEAN } cosim_type;

typedef enum {
    MODE_INSTANTIATED, /* after instantiate / reset: start values only */
    MODE_INIT,         /* initialization mode */
    MODE_RUN,          /* step mode (CS) or continuous-time / event mode (ME) */
    MODE_TERMINATED
} cosim_mode;

typedef struct cosim_instance {
    cosim_vars vars;          /* the model's view; points into `values` */
    const cosim_model *model;
    char *name;
    int is_cs;                /* 1: Co-Simulation, 0: Model Exchange */
    int logging_on;           /* debug (OK-status) messages enabled */
    cosim_mode mode;
    int dirty;                /* inputs/states changed since last refresh */
    unsigned char *values;    /* [t_prev, r, i, b] in one block: the FMU state */
    size_t values_size;       /* bytes */
    double *work;             /* 2 * nx doubles for RK4: x0 and the weighted sum of k */
    void *env;                /* FMI instance environment */
    void (*logger)(void);     /* FMI logger callback, cast back by the layer */
} cosim_instance;

/* Implemented by the FMI layer: forward one formatted message to its logger. */
void cosim_emit(const cosim_instance *inst, cosim_status status,
                const char *category, const char *message);

void cosim_log(const cosim_instance *inst, cosim_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

cosim_instance *cosim_new(const char *name, int is_cs, int logging_on,
                          void *env, void (*logger)(void));
void cosim_free(cosim_instance *inst);
void cosim_reset(cosim_instance *inst);

/* Index into r/i/b for `vr` of `type`, or -1 after logging an error naming vr.
   `setting` != 0 also rejects the independent variable (Real vr 0, time). */
long cosim_index(const cosim_instance *inst, cosim_type type, unsigned vr,
                 int setting, const char *func);
/* Log an error for a variable type this model does not have (String ...). */
cosim_status cosim_no_such_type(const cosim_instance *inst, const char *func,
                                const unsigned vr[], size_t nvr);
/* Mark values changed (call after every set). */
void cosim_touch(cosim_instance *inst);
/* Bring derivatives and outputs up to date (no-op unless something changed). */
cosim_status cosim_refresh(cosim_instance *inst, const char *func);

cosim_status cosim_enter_init(cosim_instance *inst, double start_time);
cosim_status cosim_exit_init(cosim_instance *inst);

/* Co-Simulation: integrate from t to t + h with RK4 (n_substeps substeps). */
cosim_status cosim_do_step(cosim_instance *inst, double t, double h);

/* Model Exchange. */
cosim_status cosim_set_time(cosim_instance *inst, double t);
cosim_status cosim_set_states(cosim_instance *inst, const double x[], size_t nx);
cosim_status cosim_get_states(cosim_instance *inst, double x[], size_t nx);
cosim_status cosim_get_derivatives(cosim_instance *inst, double dx[], size_t nx);
cosim_status cosim_completed_step(cosim_instance *inst);

/* FMU state snapshots (opaque pointers) and their serialization. */
cosim_status cosim_state_get(cosim_instance *inst, void **state);
cosim_status cosim_state_set(cosim_instance *inst, const void *state);
cosim_status cosim_state_free(cosim_instance *inst, void **state);
size_t cosim_state_serialized_size(const cosim_instance *inst);
cosim_status cosim_state_serialize(cosim_instance *inst, const void *state,
                                   unsigned char *buf, size_t size);
cosim_status cosim_state_deserialize(cosim_instance *inst, const unsigned char *buf,
                                     size_t size, void **state);

#endif /* COSIM_CORE_H */
