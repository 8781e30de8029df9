/* The FMI 2.0 co-simulation binding of a native cvfmu FMU: each function translates its call
 * and types onto the version-neutral unit (cvfmu_fmi_unit.h), which has the state machine,
 * the values, the saved states and the messages. A function checks its instance (NULL:
 * fmi2Error, nothing else is touched; fmi2FreeInstance(NULL) does nothing), then once
 * whether it may be called in the instance's state (the mask each passes), then its
 * pointer arguments. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "cvfmu_fmi_unit.h"

typedef struct fmi2_instance {
    cvfmu_unit *unit;
    fmi2CallbackFunctions callbacks;
} fmi2_instance;

/* the unit's messages to the host's logger, whose message is a format: a '%' is doubled,
 * so that hosts that cannot read C varargs (fmpy's ctypes logger) see the whole text */
static void log_fmi2(void *environment, const char *name, cvfmu_fmi_status status,
                 const char *category, const char *text)
{
    const fmi2_instance *w = environment;
    char escaped[2 * CVFMU_MESSAGE];
    size_t k = 0;
    for (const char *ch = text; *ch && k + 2 < sizeof escaped; ch++) {
        if (*ch == '%')
            escaped[k++] = '%';
        escaped[k++] = *ch;
    }
    escaped[k] = '\0';
    w->callbacks.logger(w->callbacks.componentEnvironment, name, (fmi2Status)status,
                        category, escaped);
}

/* The head of every function that takes an instance: the instance, then its state. */
#define BEGIN(call, mask)                                                              \
    fmi2_instance *w = component;                                                      \
    if (!w)                                                                            \
        return fmi2Error;                                                              \
    cvfmu_unit *c = w->unit;                                                           \
    if (!cvfmu_unit_allowed(c, mask, call))                                            \
        return fmi2Error
#define NEED(pointer, call) CVFMU_NEED(pointer, call, fmi2Error)

/* -- life cycle */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)location;
    (void)visible;
    if (!functions || !functions->logger)
        return NULL;
    fmi2_instance *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    w->callbacks = *functions;
    if (fmuType != fmi2CoSimulation) {
        char text[CVFMU_MESSAGE];
        snprintf(text, sizeof text, "%s is a co-simulation FMU only", CVFMU_FMU.model->name);
        log_fmi2(w, instanceName ? instanceName : "?", CVFMU_FMI_ERROR, "logStatusError", text);
        free(w);
        return NULL;
    }
    w->unit = cvfmu_unit_new(instanceName, guid, log_fmi2, w, loggingOn);
    if (!w->unit) {
        free(w);
        return NULL;
    }
    return w;
}

void fmi2FreeInstance(fmi2Component component)
{
    fmi2_instance *w = component;
    if (!w)
        return;
    cvfmu_unit_free(w->unit);
    free(w);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[])
{
    BEGIN("fmi2SetDebugLogging", ALIVE);
    (void)n;
    (void)categories;
    c->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN("fmi2SetupExperiment", STATE_INSTANTIATED);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    return (fmi2Status)cvfmu_unit_setup(c, startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    BEGIN("fmi2EnterInitializationMode", STATE_INSTANTIATED);
    return (fmi2Status)cvfmu_unit_enter_initialization(c);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    BEGIN("fmi2ExitInitializationMode", STATE_INITIALIZATION_MODE);
    return (fmi2Status)cvfmu_unit_exit_initialization(c);
}

fmi2Status fmi2Terminate(fmi2Component component)
{
    BEGIN("fmi2Terminate", RUNNING);
    return (fmi2Status)cvfmu_unit_terminate(c);
}

fmi2Status fmi2Reset(fmi2Component component)
{
    BEGIN("fmi2Reset", ALIVE);
    return (fmi2Status)cvfmu_unit_reset(c);
}

/* -- the variables: one head for the eight functions; `each` handles value[i] of the
 * variable v (in the pass `apply`), 0 where it is refused. A getter makes one pass (apply
 * 1); a setter two: every value checked (apply 0), then all kept, so that a call with one
 * refused value changes nothing */
#define GET_ONCE 1
#define CHECK_FIRST 0
#define VALUES(Name, T, type, mask, direction, first_pass, each)                        \
    fmi2Status fmi2##Name(fmi2Component component, const fmi2ValueReference vr[],         \
                          size_t n, direction T value[])                                  \
    {                                                                                     \
        BEGIN("fmi2" #Name, mask);                                                        \
        if (n > 0) {                                                                      \
            NEED(vr, "fmi2" #Name);                                                       \
            NEED(value, "fmi2" #Name);                                                    \
        }                                                                                 \
        for (int apply = first_pass; apply <= 1; apply++)                                 \
            for (size_t i = 0; i < n; i++) {                                              \
                const cvfmu_variable *v = cvfmu_unit_variable(c, vr[i], type,             \
                                                              "fmi2" #Name);              \
                if (!v || !(each))                                                        \
                    return fmi2Error;                                                     \
            }                                                                             \
        return fmi2OK;                                                                    \
    }

VALUES(GetReal, fmi2Real, CVFMU_TYPE_REAL, GETTING, , GET_ONCE,
       (value[i] = cvfmu_unit_number(c, v), 1))
VALUES(GetInteger, fmi2Integer, CVFMU_TYPE_INTEGER, GETTING, , GET_ONCE,
       (value[i] = (fmi2Integer)cvfmu_unit_number(c, v), 1))
VALUES(GetBoolean, fmi2Boolean, CVFMU_TYPE_BOOLEAN, GETTING, , GET_ONCE,
       (value[i] = cvfmu_unit_number(c, v) != 0.0 ? fmi2True : fmi2False, 1))
VALUES(GetString, fmi2String, CVFMU_TYPE_STRING, GETTING, , GET_ONCE,
       (value[i] = cvfmu_unit_text(c, v), 1))
VALUES(SetReal, fmi2Real, CVFMU_TYPE_REAL, SETTING, const, CHECK_FIRST,
       cvfmu_unit_set_number(c, v, value[i], apply))
VALUES(SetInteger, fmi2Integer, CVFMU_TYPE_INTEGER, SETTING, const, CHECK_FIRST,
       cvfmu_unit_set_number(c, v, (double)value[i], apply))
VALUES(SetBoolean, fmi2Boolean, CVFMU_TYPE_BOOLEAN, SETTING, const, CHECK_FIRST,
       cvfmu_unit_set_number(c, v, value[i] ? 1.0 : 0.0, apply))
VALUES(SetString, fmi2String, CVFMU_TYPE_STRING, SETTING, const, CHECK_FIRST,
       cvfmu_unit_set_text(c, v, value[i], apply))

/* -- saved FMU states */
fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    BEGIN("fmi2GetFMUstate", ALIVE);
    NEED(state, "fmi2GetFMUstate");
    return (fmi2Status)cvfmu_unit_get_state(c, state);
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state)
{
    BEGIN("fmi2SetFMUstate", ALIVE);
    NEED(state, "fmi2SetFMUstate");
    return (fmi2Status)cvfmu_unit_set_state(c, state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    BEGIN("fmi2FreeFMUstate", ALIVE);
    cvfmu_unit_free_state(state);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state,
                                      size_t *size)
{
    BEGIN("fmi2SerializedFMUstateSize", ALIVE);
    NEED(state, "fmi2SerializedFMUstateSize");
    NEED(size, "fmi2SerializedFMUstateSize");
    *size = cvfmu_unit_serialized_size(c, state);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size)
{
    BEGIN("fmi2SerializeFMUstate", ALIVE);
    NEED(state, "fmi2SerializeFMUstate");
    NEED(bytes, "fmi2SerializeFMUstate");
    return (fmi2Status)cvfmu_unit_serialize(c, state, (unsigned char *)bytes, size,
                                            "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state)
{
    BEGIN("fmi2DeSerializeFMUstate", ALIVE);
    NEED(bytes, "fmi2DeSerializeFMUstate");
    NEED(state, "fmi2DeSerializeFMUstate");
    return (fmi2Status)cvfmu_unit_deserialize(c, (const unsigned char *)bytes, size, state,
                                              "fmi2DeSerializeFMUstate");
}

/* -- stepping */
fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    BEGIN("fmi2DoStep", RUNNING);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)cvfmu_unit_step(c, currentCommunicationPoint, communicationStepSize,
                                       "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component component)
{
    BEGIN("fmi2CancelStep", NEVER);   /* never legal: no step is left in progress */
    return fmi2Error;
}

/* the asynchronous statuses are not supported: fmi2Discard */
fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN("fmi2GetStatus", STATUS_QUERY);
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN("fmi2GetRealStatus", STATUS_QUERY);
    NEED(value, "fmi2GetRealStatus");
    if (s == fmi2LastSuccessfulTime && c->sim) {
        *value = cvfmu_sim_time(c->sim);
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Integer *value)
{
    BEGIN("fmi2GetIntegerStatus", STATUS_QUERY);
    (void)s; (void)value;
    return fmi2Discard;
}

/* fmi2Terminated: true after a refused step, so that a host following the standard (fmpy)
 * ends the run there and keeps what it has, up to fmi2LastSuccessfulTime; the instance still
 * takes a retried step, as the state machine allows */
fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Boolean *value)
{
    BEGIN("fmi2GetBooleanStatus", STATUS_QUERY);
    NEED(value, "fmi2GetBooleanStatus");
    if (s != fmi2Terminated)
        return fmi2Discard;
    *value = c->state == STATE_STEP_FAILED ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                               fmi2String *value)
{
    BEGIN("fmi2GetStringStatus", STATUS_QUERY);
    (void)s; (void)value;
    return fmi2Discard;
}

/* -- derivatives: not supported */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    BEGIN("fmi2SetRealInputDerivatives", SETTING);
    (void)vr; (void)n; (void)order; (void)value;
    cvfmu_unit_say(c, CVFMU_FMI_ERROR, "input derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[])
{
    BEGIN("fmi2GetRealOutputDerivatives", RUNNING | STATE_TERMINATED | STATE_ERROR);
    (void)vr; (void)n; (void)order; (void)value;
    cvfmu_unit_say(c, CVFMU_FMI_ERROR, "output derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[])
{
    BEGIN("fmi2GetDirectionalDerivative", GETTING);
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    cvfmu_unit_say(c, CVFMU_FMI_ERROR, "directional derivatives are not supported");
    return fmi2Error;
}
