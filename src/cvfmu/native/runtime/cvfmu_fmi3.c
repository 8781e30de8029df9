/* The FMI 3.0 co-simulation binding of a native cvfmu FMU: each function translates its call
 * and types onto the version-neutral unit (cvfmu_fmi_unit.h), which has the state machine,
 * the values, the saved states and the messages, as the FMI 2.0 binding does. What FMI 3.0
 * adds is done here: the variables' arrays and the independent variable time (the table of
 * cvfmu_fmi3.h, each array got or set in one call), the instantiation token,
 * fmi3EnterInitializationMode's experiment, fmi3DoStep's outputs, the log callback without
 * varargs. What it refuses (model exchange, event mode, clocks, derivatives, the types this
 * FMU has no variable of) is in cvfmu_fmi3_refused.c.
 *
 * Statuses are the unit's: fmi3Error from the call that got a bad value (naming the
 * variable; the call changes nothing further), fmi3Discard from a refused step with the
 * state kept at lastSuccessfulTime (the step may be retried, as in FMI 2.0). A function
 * checks its instance (NULL: fmi3Error), then once whether it may be called in the
 * instance's state. */
#include <stdio.h>
#include <stdlib.h>

#include "fmi3Functions.h"
#include "cvfmu_fmi3.h"

/* the unit's messages to the host's log callback, which takes the text as it is */
static void log_fmi3(void *environment, const char *name, cvfmu_fmi_status status,
                     const char *category, const char *text)
{
    const fmi3_instance *w = environment;
    (void)name;
    if (w && w->log)
        w->log(w->environment, (fmi3Status)status, category, text);
}

cvfmu_unit *cvfmu_fmi3_unit(fmi3Instance instance)
{
    const fmi3_instance *w = instance;
    return w ? w->unit : NULL;
}

/* The head of every function that takes an instance: the instance, then its state. */
#define BEGIN(call, mask)                                                              \
    cvfmu_unit *c = cvfmu_fmi3_unit(instance);                                         \
    if (!c)                                                                            \
        return fmi3Error;                                                              \
    if (!cvfmu_unit_allowed(c, mask, call))                                            \
        return fmi3Error
#define NEED(pointer, call) CVFMU_NEED(pointer, call, fmi3Error)

/* -- life cycle */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    BEGIN("fmi3SetDebugLogging", ALIVE);
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn;
    return fmi3OK;
}

/* the log line of an instantiation refused before there is an instance */
void cvfmu_fmi3_refuse_type(fmi3String name, fmi3InstanceEnvironment environment,
                            fmi3LogMessageCallback log, const char *kind)
{
    char text[CVFMU_MESSAGE];
    snprintf(text, sizeof text, "%s: %s is a co-simulation FMU only (no %s)",
             name ? name : "?", CVFMU_FMU.model->name, kind);
    if (log)
        log(environment, fmi3Error, "logStatusError", text);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName,
    fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    /* no intermediate updates and no early return: every step runs to its end */
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (eventModeUsed) {
        cvfmu_fmi3_refuse_type(instanceName, instanceEnvironment, logMessage, "event mode");
        return NULL;
    }
    fmi3_instance *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    w->environment = instanceEnvironment;
    w->log = logMessage;
    w->unit = cvfmu_unit_new(instanceName, instantiationToken, log_fmi3, w, loggingOn);
    if (!w->unit) {
        free(w);
        return NULL;
    }
    return w;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    fmi3_instance *w = instance;
    if (!w)
        return;
    cvfmu_unit_free(w->unit);
    free(w);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    BEGIN("fmi3EnterInitializationMode", STATE_INSTANTIATED);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    cvfmu_fmi_status status = cvfmu_unit_setup(c, startTime);
    if (status > CVFMU_FMI_WARNING)
        return (fmi3Status)status;
    return (fmi3Status)cvfmu_unit_enter_initialization(c);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    BEGIN("fmi3ExitInitializationMode", STATE_INITIALIZATION_MODE);
    return (fmi3Status)cvfmu_unit_exit_initialization(c);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    BEGIN("fmi3Terminate", RUNNING);
    return (fmi3Status)cvfmu_unit_terminate(c);
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    BEGIN("fmi3Reset", ALIVE);
    return (fmi3Status)cvfmu_unit_reset(c);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    BEGIN("fmi3DoStep", RUNNING);
    (void)noSetFMUStatePriorToCurrentPoint;
    cvfmu_fmi_status status = cvfmu_unit_step(c, currentCommunicationPoint,
                                              communicationStepSize, "fmi3DoStep");
    /* a refused step keeps the state where it was: the host may retry, nothing terminates */
    if (eventHandlingNeeded)
        *eventHandlingNeeded = fmi3False;
    if (terminateSimulation)
        *terminateSimulation = fmi3False;
    if (earlyReturn)
        *earlyReturn = fmi3False;
    if (lastSuccessfulTime && c->sim)
        *lastSuccessfulTime = cvfmu_sim_time(c->sim);
    return (fmi3Status)status;
}

/* -- the variables: FMI 3.0 value references onto the rows of the table of cvfmu_fmu.h */
static const cvfmu_fmi3_variable *variable3(cvfmu_unit *c, fmi3ValueReference vr, int type,
                                            const char *call)
{
    if (vr >= (fmi3ValueReference)CVFMU_FMI3.n_variables) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: value reference %u is not a variable of %s "
                       "(0 to %d)", call, vr, c->model->name, CVFMU_FMI3.n_variables - 1);
        return NULL;
    }
    const cvfmu_fmi3_variable *v = &CVFMU_FMI3.variables[vr];
    if (v->type != type) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: variable %s (value reference %u) has another "
                       "type", call, v->name, vr);
        return NULL;
    }
    return v;
}

/* 1 if the references are variables of `type` whose elements are the `nValues` values;
 * else 0 with the reason logged */
static int elements(cvfmu_unit *c, const fmi3ValueReference vr[], size_t nvr,
                    const void *values, size_t nValues, int type, const char *call)
{
    size_t total = 0;
    if (nvr > 0 && (!vr || !values)) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: the value references and the values must "
                       "not be NULL", call);
        return 0;
    }
    for (size_t i = 0; i < nvr; i++) {
        const cvfmu_fmi3_variable *v = variable3(c, vr[i], type, call);
        if (!v)
            return 0;
        total += v->is_time ? 1u : (size_t)v->count;
    }
    if (total != nValues) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: %zu values given for the %zu elements of the "
                       "%zu variables", call, nValues, total, nvr);
        return 0;
    }
    return 1;
}

static int refuse_time(cvfmu_unit *c, const cvfmu_fmi3_variable *x, const char *call)
{
    cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: variable %s is the independent variable; it "
                   "cannot be set", call, x->name);
    return 0;
}

/* One head for the eight functions of the types this FMU has: the state checked once, the
 * references once, then each element in turn (`each` handles values[k] of the scalar row
 * v, `at_time` values[k] of the independent variable x, in the pass `apply`; 0 where it is
 * refused). A getter makes one pass (apply 1); a setter two: every element checked
 * (apply 0), then all kept, so that a call with one refused value changes nothing. */
#define GET_ONCE 1
#define CHECK_FIRST 0
#define VALUES(Name, T, type, mask, direction, first_pass, each, at_time)               \
    fmi3Status fmi3##Name(fmi3Instance instance, const fmi3ValueReference vr[],           \
                          size_t nvr, direction T values[], size_t nValues)               \
    {                                                                                     \
        BEGIN("fmi3" #Name, mask);                                                        \
        if (!elements(c, vr, nvr, values, nValues, type, "fmi3" #Name))                   \
            return fmi3Error;                                                             \
        for (int apply = first_pass; apply <= 1; apply++) {                               \
            size_t k = 0;                                                                 \
            for (size_t i = 0; i < nvr; i++) {                                            \
                const cvfmu_fmi3_variable *x = &CVFMU_FMI3.variables[vr[i]];              \
                if (x->is_time && !(at_time))                                             \
                    return fmi3Error;                                                     \
                k += x->is_time;                                                          \
                for (int j = 0; !x->is_time && j < x->count; j++, k++) {                  \
                    const cvfmu_variable *v =                                             \
                        &CVFMU_FMU.variables[CVFMU_FMI3.rows[x->first + j]];              \
                    if (!(each))                                                          \
                        return fmi3Error;                                                 \
                }                                                                         \
            }                                                                             \
        }                                                                                 \
        return fmi3OK;                                                                    \
    }

/* the time is a Float64: no other type's call reaches `at_time` */
VALUES(GetFloat64, fmi3Float64, CVFMU_TYPE_REAL, GETTING, , GET_ONCE,
       (values[k] = cvfmu_unit_number(c, v), 1),
       (values[k] = c->sim ? cvfmu_sim_time(c->sim) : 0.0, 1))
VALUES(GetInt32, fmi3Int32, CVFMU_TYPE_INTEGER, GETTING, , GET_ONCE,
       (values[k] = (fmi3Int32)cvfmu_unit_number(c, v), 1), 0)
VALUES(GetBoolean, fmi3Boolean, CVFMU_TYPE_BOOLEAN, GETTING, , GET_ONCE,
       (values[k] = cvfmu_unit_number(c, v) != 0.0 ? fmi3True : fmi3False, 1), 0)
VALUES(GetString, fmi3String, CVFMU_TYPE_STRING, GETTING, , GET_ONCE,
       (values[k] = cvfmu_unit_text(c, v), 1), 0)
VALUES(SetFloat64, fmi3Float64, CVFMU_TYPE_REAL, SETTING, const, CHECK_FIRST,
       cvfmu_unit_set_number(c, v, values[k], apply), refuse_time(c, x, "fmi3SetFloat64"))
VALUES(SetInt32, fmi3Int32, CVFMU_TYPE_INTEGER, SETTING, const, CHECK_FIRST,
       cvfmu_unit_set_number(c, v, (double)values[k], apply), 0)
VALUES(SetBoolean, fmi3Boolean, CVFMU_TYPE_BOOLEAN, SETTING, const, CHECK_FIRST,
       cvfmu_unit_set_number(c, v, values[k] ? 1.0 : 0.0, apply), 0)
VALUES(SetString, fmi3String, CVFMU_TYPE_STRING, SETTING, const, CHECK_FIRST,
       cvfmu_unit_set_text(c, v, values[k], apply), 0)

/* -- saved FMU states: the unit's, blob layout included (cvfmu_fmi_states.c) */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state)
{
    BEGIN("fmi3GetFMUState", ALIVE);
    NEED(state, "fmi3GetFMUState");
    return (fmi3Status)cvfmu_unit_get_state(c, state);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state)
{
    BEGIN("fmi3SetFMUState", ALIVE);
    NEED(state, "fmi3SetFMUState");
    return (fmi3Status)cvfmu_unit_set_state(c, state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state)
{
    BEGIN("fmi3FreeFMUState", ALIVE);
    cvfmu_unit_free_state(state);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size)
{
    BEGIN("fmi3SerializedFMUStateSize", ALIVE);
    NEED(state, "fmi3SerializedFMUStateSize");
    NEED(size, "fmi3SerializedFMUStateSize");
    *size = cvfmu_unit_serialized_size(c, state);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state,
                                 fmi3Byte serializedState[], size_t size)
{
    BEGIN("fmi3SerializeFMUState", ALIVE);
    NEED(state, "fmi3SerializeFMUState");
    NEED(serializedState, "fmi3SerializeFMUState");
    return (fmi3Status)cvfmu_unit_serialize(c, state, serializedState, size,
                                            "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *state)
{
    BEGIN("fmi3DeserializeFMUState", ALIVE);
    NEED(serializedState, "fmi3DeserializeFMUState");
    NEED(state, "fmi3DeserializeFMUState");
    return (fmi3Status)cvfmu_unit_deserialize(c, serializedState, size, state,
                                              "fmi3DeserializeFMUState");
}
