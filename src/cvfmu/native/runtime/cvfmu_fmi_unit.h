/* One instance of a native FMU, whatever the FMI version: the life cycle with its state
 * machine, the values by reference, the saved states and the messages. The FMI 2.0 and the
 * FMI 3.0 binding (cvfmu_fmi2.c, cvfmu_fmi3.c) translate their standard's calls and types
 * onto these functions and nothing else; each passes the name of the call it serves, which
 * the messages name. cvfmu_fmi_unit.c has the life cycle and the stepping,
 * cvfmu_fmi_messages.c the messages and the state check, cvfmu_fmi_values.c the values (the
 * table of cvfmu_fmu.h), cvfmu_fmi_states.c the saved states and their serialized form. */
#ifndef CVFMU_FMI_UNIT_H
#define CVFMU_FMI_UNIT_H

#include <stddef.h>

#include "cvfmu_fmu.h"
#include "cvfmu_sim.h"

/* the statuses, numbered as both standards number theirs */
typedef enum {
    CVFMU_FMI_OK, CVFMU_FMI_WARNING, CVFMU_FMI_DISCARD, CVFMU_FMI_ERROR, CVFMU_FMI_FATAL
} cvfmu_fmi_status;

/* the host's logger as the binding hands it on: `text` is the whole message */
typedef void (*cvfmu_fmi_logger)(void *environment, const char *instance_name,
                                 cvfmu_fmi_status status, const char *category,
                                 const char *text);

#define CVFMU_MESSAGE 1024

/* -- the state machine */
/* The states of co-simulation an instance can be in, as bits of a mask. There is no step
 * in progress (a step returns only when it is done) and no step canceled. */
typedef enum {
    STATE_INSTANTIATED = 1 << 0,
    STATE_INITIALIZATION_MODE = 1 << 1,
    STATE_STEP_COMPLETE = 1 << 2,
    STATE_STEP_FAILED = 1 << 3,   /* the last step was refused (Discard) */
    STATE_TERMINATED = 1 << 4,
    STATE_ERROR = 1 << 5,         /* the initialization failed; a reset starts again */
    STATE_FATAL = 1 << 6          /* no call of this FMU corrupts it: kept for the table */
} cvfmu_fmi_state;

/* Which call is legal in which state (the FMI 2.0 standard's table for co-simulation, which
 * FMI 3.0's without event mode equals), with one documented extension: in "step failed" the
 * calls of "step complete" stay legal (inputs, the step). A refused step leaves the state
 * exactly as it was before the call, so a host may set other inputs and try again from the
 * same communication point, as the Python FMU allows (and ecos does). */
#define RUNNING (STATE_STEP_COMPLETE | STATE_STEP_FAILED)
#define ALIVE (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | RUNNING | STATE_TERMINATED \
               | STATE_ERROR)
#define SETTING (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | RUNNING)
#define BEFORE_RUN (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE)
#define GETTING (STATE_INITIALIZATION_MODE | RUNNING | STATE_TERMINATED | STATE_ERROR)
#define STATUS_QUERY (RUNNING | STATE_TERMINATED)
#define NEVER 0   /* a step in progress: never, here */

typedef struct cvfmu_unit {
    char *name;
    cvfmu_fmi_logger log;
    void *environment;        /* the binding's, handed to `log` */
    int logging_on;
    cvfmu_fmi_state state;
    const cvfmu_fmu *fmu;
    const cvfmu_model *model;
    /* the settable values (cvfmu_fmu.h: the slots of the table's rows) and the texts */
    double *values;                  /* n_values */
    char (*texts)[CVFMU_TEXT_LEN];   /* n_texts */
    /* the run */
    cvfmu_sim *sim;
    char refusal[CVFMU_MESSAGE];  /* why every step is refused (a failed initialization) */
    int notes_told;               /* the run's notes logged so far */
    int n_refused;
    double *V, *y;          /* m, nout: outputs published after each step */
    int *on;                /* ne: the effects' switches as the run takes them */
} cvfmu_unit;

/* -- life cycle (cvfmu_fmi_unit.c) */
/* a new instance, if `token` is the FMU's GUID (else NULL, logged) */
cvfmu_unit *cvfmu_unit_new(const char *name, const char *token, cvfmu_fmi_logger log,
                           void *environment, int logging_on);
void cvfmu_unit_free(cvfmu_unit *c);
/* -- messages and the state check (cvfmu_fmi_messages.c) */
/* the message to the host's logger (errors and warnings always, information when asked) */
void cvfmu_unit_say(cvfmu_unit *c, cvfmu_fmi_status status, const char *fmt, ...);
/* 1 if `call` may be made in the instance's state (`mask`), else 0 with the reason logged */
int cvfmu_unit_allowed(cvfmu_unit *c, int mask, const char *call);
cvfmu_fmi_status cvfmu_unit_setup(cvfmu_unit *c, double start_time);
cvfmu_fmi_status cvfmu_unit_enter_initialization(cvfmu_unit *c);
cvfmu_fmi_status cvfmu_unit_exit_initialization(cvfmu_unit *c);
cvfmu_fmi_status cvfmu_unit_terminate(cvfmu_unit *c);
cvfmu_fmi_status cvfmu_unit_reset(cvfmu_unit *c);
/* the communication step [t, t + h]: Discard with the state kept where it is refused */
cvfmu_fmi_status cvfmu_unit_step(cvfmu_unit *c, double t, double h, const char *call);
/* V and the model's outputs of the run, published after each step */
void cvfmu_unit_publish(cvfmu_unit *c);

/* -- values (cvfmu_fmi_values.c) */
/* every settable value at its default */
void cvfmu_unit_defaults(cvfmu_unit *c);
/* the simulation's options, read from the settable values */
void cvfmu_unit_options(cvfmu_unit *c, cvfmu_options *options);
/* the row `vr` of the table if it has `type`, else NULL with the refusal logged */
const cvfmu_variable *cvfmu_unit_variable(cvfmu_unit *c, size_t vr, int type,
                                          const char *call);
/* a number variable's value (a boolean 0 or 1); a string variable's text */
double cvfmu_unit_number(cvfmu_unit *c, const cvfmu_variable *v);
const char *cvfmu_unit_text(cvfmu_unit *c, const cvfmu_variable *v);
/* `x` into `v`, if it may be set now and is what its declaration asks; else 0, logged.
 * With `apply` 0 the value is only checked: a setter checks its whole call first (a call
 * is kept whole or not at all), then applies it with `apply` 1, which cannot fail then */
int cvfmu_unit_set_number(cvfmu_unit *c, const cvfmu_variable *v, double x, int apply);
int cvfmu_unit_set_text(cvfmu_unit *c, const cvfmu_variable *v, const char *x, int apply);

/* -- saved states (cvfmu_fmi_states.c): `*state` made (or reused), restored, freed */
cvfmu_fmi_status cvfmu_unit_get_state(cvfmu_unit *c, void **state);
cvfmu_fmi_status cvfmu_unit_set_state(cvfmu_unit *c, void *state);
void cvfmu_unit_free_state(void **state);
size_t cvfmu_unit_serialized_size(const cvfmu_unit *c, const void *state);
cvfmu_fmi_status cvfmu_unit_serialize(cvfmu_unit *c, const void *state, unsigned char *bytes,
                                      size_t size, const char *call);
cvfmu_fmi_status cvfmu_unit_deserialize(cvfmu_unit *c, const unsigned char *bytes,
                                        size_t size, void **state, const char *call);

/* a pointer argument the call needs; NULL is refused with Error and a log line (`c` the
 * unit, `error` the binding's Error status) */
#define CVFMU_NEED(pointer, call, error)                                               \
    do {                                                                               \
        if (!(pointer)) {                                                              \
            cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: argument %s must not be NULL",     \
                           call, #pointer);                                            \
            return error;                                                              \
        }                                                                              \
    } while (0)

#endif
