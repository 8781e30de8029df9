/* What the rooms of the native FMU's FMI 2.0 binding share: the instance, its states and
 * the table of which call is legal in which state (cvfmu_fmi2.c has the life cycle, the
 * state check and the stepping; cvfmu_fmi2_values.c the variables' get and set;
 * cvfmu_fmi2_states.c the saved FMU states). */
#ifndef CVFMU_FMI2_INSTANCE_H
#define CVFMU_FMI2_INSTANCE_H

#include <stddef.h>

#include "fmi2Functions.h"
#include "cvfmu_fmi_version.h"   /* generated per FMU: CVFMU_FMI_VERSION, 2 or 3 */
#include "cvfmu_fmu.h"
#include "cvfmu_sim.h"

#if CVFMU_FMI_VERSION == 3
/* In an FMI 3.0 FMU this FMI 2.0 machinery (state machine, value checks, saved states) serves
 * the FMI 3.0 binding (cvfmu_fmi3.c) from inside: its functions are renamed cvfmu2_fmi2...,
 * so the library exports only the FMI 3.0 API. The header above declared the public names;
 * the renamed ones are declared here from the standard's function types. */
#undef fmi2FullName
#define fmi2FullName(name) cvfmu2_##name
fmi2InstantiateTYPE fmi2Instantiate;
fmi2FreeInstanceTYPE fmi2FreeInstance;
fmi2GetTypesPlatformTYPE fmi2GetTypesPlatform;
fmi2GetVersionTYPE fmi2GetVersion;
fmi2SetDebugLoggingTYPE fmi2SetDebugLogging;
fmi2SetupExperimentTYPE fmi2SetupExperiment;
fmi2EnterInitializationModeTYPE fmi2EnterInitializationMode;
fmi2ExitInitializationModeTYPE fmi2ExitInitializationMode;
fmi2TerminateTYPE fmi2Terminate;
fmi2ResetTYPE fmi2Reset;
fmi2GetRealTYPE fmi2GetReal;
fmi2GetIntegerTYPE fmi2GetInteger;
fmi2GetBooleanTYPE fmi2GetBoolean;
fmi2GetStringTYPE fmi2GetString;
fmi2SetRealTYPE fmi2SetReal;
fmi2SetIntegerTYPE fmi2SetInteger;
fmi2SetBooleanTYPE fmi2SetBoolean;
fmi2SetStringTYPE fmi2SetString;
fmi2GetFMUstateTYPE fmi2GetFMUstate;
fmi2SetFMUstateTYPE fmi2SetFMUstate;
fmi2FreeFMUstateTYPE fmi2FreeFMUstate;
fmi2SerializedFMUstateSizeTYPE fmi2SerializedFMUstateSize;
fmi2SerializeFMUstateTYPE fmi2SerializeFMUstate;
fmi2DeSerializeFMUstateTYPE fmi2DeSerializeFMUstate;
fmi2GetDirectionalDerivativeTYPE fmi2GetDirectionalDerivative;
fmi2SetRealInputDerivativesTYPE fmi2SetRealInputDerivatives;
fmi2GetRealOutputDerivativesTYPE fmi2GetRealOutputDerivatives;
fmi2DoStepTYPE fmi2DoStep;
fmi2CancelStepTYPE fmi2CancelStep;
fmi2GetStatusTYPE fmi2GetStatus;
fmi2GetRealStatusTYPE fmi2GetRealStatus;
fmi2GetIntegerStatusTYPE fmi2GetIntegerStatus;
fmi2GetBooleanStatusTYPE fmi2GetBooleanStatus;
fmi2GetStringStatusTYPE fmi2GetStringStatus;
#endif

#define MESSAGE 1024

/* -- the state machine */
/* The states of FMI 2.0 co-simulation an instance can be in, as bits of a mask. There is no
 * step in progress (fmi2DoStep returns only when it is done) and no step canceled. */
typedef enum {
    STATE_INSTANTIATED = 1 << 0,
    STATE_INITIALIZATION_MODE = 1 << 1,
    STATE_STEP_COMPLETE = 1 << 2,
    STATE_STEP_FAILED = 1 << 3,   /* the last fmi2DoStep returned fmi2Discard */
    STATE_TERMINATED = 1 << 4,
    STATE_ERROR = 1 << 5,         /* the initialization failed; fmi2Reset starts again */
    STATE_FATAL = 1 << 6          /* no call of this FMU corrupts it: kept for the table */
} state_t;

/* Which call is legal in which state (the FMI 2.0 standard's table for co-simulation), with
 * one documented extension: in "step failed" the calls of "step complete" stay legal (inputs,
 * fmi2DoStep). A refused step leaves the state exactly as it was before the call, so a host
 * may set other inputs and try again from the same communication point, as the Python FMU
 * allows (and ecos does). */
#define RUNNING (STATE_STEP_COMPLETE | STATE_STEP_FAILED)
#define ALIVE (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | RUNNING | STATE_TERMINATED \
               | STATE_ERROR)
#define SETTING (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE | RUNNING)
#define BEFORE_RUN (STATE_INSTANTIATED | STATE_INITIALIZATION_MODE)
#define GETTING (STATE_INITIALIZATION_MODE | RUNNING | STATE_TERMINATED | STATE_ERROR)

#define MASK_fmi2SetDebugLogging              ALIVE
#define MASK_fmi2SetupExperiment              STATE_INSTANTIATED
#define MASK_fmi2EnterInitializationMode      STATE_INSTANTIATED
#define MASK_fmi2ExitInitializationMode       STATE_INITIALIZATION_MODE
#define MASK_fmi2Terminate                    RUNNING
#define MASK_fmi2Reset                        ALIVE
#define MASK_fmi2GetReal                      GETTING
#define MASK_fmi2GetInteger                   GETTING
#define MASK_fmi2GetBoolean                   GETTING
#define MASK_fmi2GetString                    GETTING
#define MASK_fmi2SetReal                      SETTING
#define MASK_fmi2SetInteger                   SETTING
#define MASK_fmi2SetBoolean                   SETTING
#define MASK_fmi2SetString                    SETTING
#define MASK_fmi2GetFMUstate                  ALIVE
#define MASK_fmi2SetFMUstate                  ALIVE
#define MASK_fmi2FreeFMUstate                 ALIVE
#define MASK_fmi2SerializedFMUstateSize       ALIVE
#define MASK_fmi2SerializeFMUstate            ALIVE
#define MASK_fmi2DeSerializeFMUstate          ALIVE
#define MASK_fmi2GetDirectionalDerivative     GETTING
#define MASK_fmi2SetRealInputDerivatives      SETTING
#define MASK_fmi2GetRealOutputDerivatives     (RUNNING | STATE_TERMINATED | STATE_ERROR)
#define MASK_fmi2DoStep                       RUNNING
#define MASK_fmi2CancelStep                   0   /* only while a step is in progress */
#define MASK_fmi2GetStatus                    (RUNNING | STATE_TERMINATED)
#define MASK_fmi2GetRealStatus                (RUNNING | STATE_TERMINATED)
#define MASK_fmi2GetIntegerStatus             (RUNNING | STATE_TERMINATED)
#define MASK_fmi2GetBooleanStatus             (RUNNING | STATE_TERMINATED)
#define MASK_fmi2GetStringStatus              (RUNNING | STATE_TERMINATED)

typedef struct instance {
    char *name;
    fmi2CallbackFunctions callbacks;
    int logging_on;
    state_t state;
    const cvfmu_fmu *fmu;
    const cvfmu_model *model;
    /* the settable values (cvfmu_fmu.h: the slots of the table's rows) and the texts */
    double *values;                  /* n_values */
    char (*texts)[CVFMU_TEXT_LEN];   /* n_texts */
    /* the run */
    cvfmu_sim *sim;
    char refusal[MESSAGE];  /* why every step is refused (a failed initialization) */
    int notes_told;         /* the run's notes logged so far */
    int n_refused;
    double *V, *y;          /* m, nout: outputs published after each step */
    int *on;                /* ne: the effects' switches as the run takes them */
} instance;

/* the message to the host's logger (errors and warnings always, information when asked) */
void cvfmu_fmi2_say(instance *c, fmi2Status status, const char *category, const char *fmt,
                    ...);
/* 1 if `function` may be called in the instance's state, else 0 with the reason logged */
int cvfmu_fmi2_allowed(instance *c, int mask, const char *function);
/* V and the model's outputs of the run, published after each step */
void cvfmu_fmi2_publish(instance *c);
/* every settable value at its default */
void cvfmu_fmi2_defaults(instance *c);
/* the simulation's options, read from the settable values */
void cvfmu_fmi2_options(instance *c, cvfmu_options *options);

/* The head of every FMI function that takes an instance: the instance, then its state. */
#define BEGIN(function)                                                                \
    instance *c = component;                                                           \
    if (!c)                                                                            \
        return fmi2Error;                                                              \
    if (!cvfmu_fmi2_allowed(c, MASK_##function, #function))                            \
        return fmi2Error

/* a pointer argument the call needs; NULL is refused with fmi2Error and a log line */
#define NEED(pointer, function)                                                        \
    do {                                                                               \
        if (!(pointer)) {                                                              \
            cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: argument %s must not " \
                           "be NULL", function, #pointer);                             \
            return fmi2Error;                                                          \
        }                                                                              \
    } while (0)

#endif
