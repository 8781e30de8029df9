/* The FMI 3.0 co-simulation interface of a native cvfmu FMU.
 *
 * One state machine, one set of value checks and one saved-state format serve both FMI
 * versions: this room translates the FMI 3.0 calls onto the FMI 2.0 machinery of
 * cvfmu_fmi2*.c, which in an FMI 3.0 FMU is compiled under other names (cvfmu2_fmi2..., see
 * cvfmu_fmi2_instance.h) and not exported. What FMI 3.0 adds is done here: the variables'
 * arrays and the independent variable time (the table of cvfmu_fmi3.h), the instantiation
 * token, fmi3EnterInitializationMode's experiment, fmi3DoStep's outputs, the log callback
 * without varargs (the machinery's messages reach it with the FMI 3.0 names of the calls).
 *
 * Statuses are the machinery's: fmi3Error from the call that got a bad value (naming the
 * variable; the call changes nothing further), fmi3Discard from a refused step with the
 * state kept at lastSuccessfulTime (the step may be retried, as in FMI 2.0). The functions
 * of model exchange, scheduled execution, event mode, clocks and derivatives return
 * fmi3Error with a log line: this FMU is co-simulation only, without event mode.
 */
#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "cvfmu_fmi2_instance.h"
#include "cvfmu_fmi3.h"

typedef struct fmi3_instance {
    instance *inner;   /* the FMI 2.0 machinery's instance */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
} fmi3_instance;

/* -- messages: the machinery's, with the FMI 3.0 names of its calls */
static const struct { const char *fmi2, *fmi3; } RENAMED[] = {
    {"fmi2GetReal", "fmi3GetFloat64"}, {"fmi2SetReal", "fmi3SetFloat64"},
    {"fmi2GetInteger", "fmi3GetInt32"}, {"fmi2SetInteger", "fmi3SetInt32"},
    {"fmi2SetupExperiment", "fmi3EnterInitializationMode"},
    {"fmi2GetFMUstate", "fmi3GetFMUState"}, {"fmi2SetFMUstate", "fmi3SetFMUState"},
    {"fmi2FreeFMUstate", "fmi3FreeFMUState"},
    {"fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize"},
    {"fmi2SerializeFMUstate", "fmi3SerializeFMUState"},
    {"fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"},
};
#define N_RENAMED (sizeof RENAMED / sizeof RENAMED[0])

/* `in` with every fmi2 name replaced by its FMI 3.0 one (fmi2X is fmi3X unless renamed) */
static void translate(const char *in, char *out, size_t room)
{
    size_t k = 0;
    while (*in && k + 1 < room) {
        if (strncmp(in, "fmi2", 4) != 0) {
            out[k++] = *in++;
            continue;
        }
        size_t length = 4;
        while (isalnum((unsigned char)in[length]))
            length++;
        const char *name = NULL;
        for (size_t i = 0; i < N_RENAMED; i++)
            if (strlen(RENAMED[i].fmi2) == length && strncmp(in, RENAMED[i].fmi2, length) == 0)
                name = RENAMED[i].fmi3;
        char renamed[128];
        if (!name) {
            snprintf(renamed, sizeof renamed, "fmi3%.*s", (int)(length - 4), in + 4);
            name = renamed;
        }
        for (; *name && k + 1 < room; name++)
            out[k++] = *name;
        in += length;
    }
    out[k] = '\0';
}

/* the machinery's logger: its message is a format (a '%' doubled), FMI 3.0's is text */
static void relay(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status,
                  fmi2String category, fmi2String message, ...)
{
    fmi3_instance *w = environment;
    char text[2 * MESSAGE], renamed[2 * MESSAGE];
    va_list args;
    (void)name;
    if (!w || !w->log)
        return;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    translate(text, renamed, sizeof renamed);
    w->log(w->environment, (fmi3Status)status, category, renamed);
}

/* The head of every FMI 3.0 function that takes an instance. */
#define BEGIN3                                                                          \
    fmi3_instance *w = handle;                                                          \
    if (!w || !w->inner)                                                                \
        return fmi3Error;                                                               \
    instance *c = w->inner

/* -- life cycle */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance handle, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    BEGIN3;
    return (fmi3Status)fmi2SetDebugLogging(c, loggingOn, nCategories, categories);
}

static void refuse_type(fmi3String name, fmi3InstanceEnvironment environment,
                        fmi3LogMessageCallback log, const char *kind)
{
    char text[MESSAGE];
    snprintf(text, sizeof text, "%s: %s is a co-simulation FMU only (no %s)",
             name ? name : "?", CVFMU_FMU.model->name, kind);
    if (log)
        log(environment, fmi3Error, "logStatusError", text);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    refuse_type(instanceName, instanceEnvironment, logMessage, "model exchange");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName,
    fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    refuse_type(instanceName, instanceEnvironment, logMessage, "scheduled execution");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName,
    fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    /* no intermediate updates and no early return: every step runs to its end */
    (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (eventModeUsed) {
        refuse_type(instanceName, instanceEnvironment, logMessage, "event mode");
        return NULL;
    }
    fmi3_instance *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    w->environment = instanceEnvironment;
    w->log = logMessage;
    fmi2CallbackFunctions callbacks = {relay, calloc, free, NULL, w};
    w->inner = fmi2Instantiate(instanceName, fmi2CoSimulation, instantiationToken,
                               resourcePath, &callbacks, visible, loggingOn);
    if (!w->inner) {
        free(w);
        return NULL;
    }
    return w;
}

void fmi3FreeInstance(fmi3Instance handle)
{
    fmi3_instance *w = handle;
    if (!w)
        return;
    fmi2FreeInstance(w->inner);
    free(w);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance handle, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    BEGIN3;
    fmi2Status status = fmi2SetupExperiment(c, toleranceDefined, tolerance, startTime,
                                            stopTimeDefined, stopTime);
    if (status > fmi2Warning)
        return (fmi3Status)status;
    return (fmi3Status)fmi2EnterInitializationMode(c);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance handle)
{
    BEGIN3;
    return (fmi3Status)fmi2ExitInitializationMode(c);
}

fmi3Status fmi3Terminate(fmi3Instance handle)
{
    BEGIN3;
    return (fmi3Status)fmi2Terminate(c);
}

fmi3Status fmi3Reset(fmi3Instance handle)
{
    BEGIN3;
    return (fmi3Status)fmi2Reset(c);
}

fmi3Status fmi3DoStep(fmi3Instance handle, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    BEGIN3;
    fmi2Status status = fmi2DoStep(c, currentCommunicationPoint, communicationStepSize,
                                   noSetFMUStatePriorToCurrentPoint);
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

/* -- the variables: FMI 3.0 value references onto the rows of the FMI 2.0 table */
static const cvfmu_fmi3_variable *variable3(instance *c, fmi3ValueReference vr, int type,
                                            const char *call)
{
    if (vr >= (fmi3ValueReference)CVFMU_FMI3.n_variables) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: value reference %u is not a "
                       "variable of %s (0 to %d)", call, vr, c->model->name,
                       CVFMU_FMI3.n_variables - 1);
        return NULL;
    }
    const cvfmu_fmi3_variable *v = &CVFMU_FMI3.variables[vr];
    if (v->type != type) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: variable %s (value reference %u) "
                       "has another type", call, v->name, vr);
        return NULL;
    }
    return v;
}

/* the variables' element count, 0 with the reason logged where a reference is refused */
static int elements(instance *c, const fmi3ValueReference vr[], size_t nvr, const void *values,
                    size_t nValues, int type, const char *call)
{
    size_t total = 0;
    if (nvr > 0 && (!vr || !values)) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: the value references and the "
                       "values must not be NULL", call);
        return 0;
    }
    for (size_t i = 0; i < nvr; i++) {
        const cvfmu_fmi3_variable *v = variable3(c, vr[i], type, call);
        if (!v)
            return 0;
        total += v->is_time ? 1u : (size_t)v->count;
    }
    if (total != nValues) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: %zu values given for the %zu "
                       "elements of the %zu variables", call, nValues, total, nvr);
        return 0;
    }
    return 1;
}

/* get (set = 0) or set (set = 1) the values of variables of one type, element by element
 * through the machinery, which checks the state and every value */
static fmi3Status transfer(instance *c, const fmi3ValueReference vr[], size_t nvr, void *values,
                           size_t nValues, int type, int set, const char *call)
{
    if (!cvfmu_fmi2_allowed(c, set ? MASK_fmi2SetReal : MASK_fmi2GetReal, call)
        || !elements(c, vr, nvr, values, nValues, type, call))
        return fmi3Error;
    size_t k = 0;
    for (size_t i = 0; i < nvr; i++) {
        const cvfmu_fmi3_variable *v = &CVFMU_FMI3.variables[vr[i]];
        if (v->is_time) {
            if (set) {
                cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: variable %s is the "
                               "independent variable; it cannot be set", call, v->name);
                return fmi3Error;
            }
            ((fmi3Float64 *)values)[k++] = c->sim ? cvfmu_sim_time(c->sim) : 0.0;
            continue;
        }
        for (int j = 0; j < v->count; j++, k++) {
            fmi2ValueReference row = (fmi2ValueReference)CVFMU_FMI3.rows[v->first + j];
            fmi2Status status = fmi2OK;
            if (type == CVFMU_TYPE_REAL) {
                fmi3Float64 *x = (fmi3Float64 *)values + k;
                status = set ? fmi2SetReal(c, &row, 1, x) : fmi2GetReal(c, &row, 1, x);
            } else if (type == CVFMU_TYPE_INTEGER) {
                fmi3Int32 *x = (fmi3Int32 *)values + k;
                fmi2Integer y = set ? *x : 0;
                status = set ? fmi2SetInteger(c, &row, 1, &y) : fmi2GetInteger(c, &row, 1, &y);
                if (!set)
                    *x = y;
            } else if (type == CVFMU_TYPE_BOOLEAN) {
                fmi3Boolean *x = (fmi3Boolean *)values + k;
                fmi2Boolean y = set ? (*x ? fmi2True : fmi2False) : fmi2False;
                status = set ? fmi2SetBoolean(c, &row, 1, &y) : fmi2GetBoolean(c, &row, 1, &y);
                if (!set)
                    *x = y ? fmi3True : fmi3False;
            } else {
                fmi3String *x = (fmi3String *)values + k;
                status = set ? fmi2SetString(c, &row, 1, x) : fmi2GetString(c, &row, 1, x);
            }
            if (status > fmi2Warning)
                return (fmi3Status)status;
        }
    }
    return fmi3OK;
}

#define GETTER(Name, T, type)                                                             \
    fmi3Status fmi3Get##Name(fmi3Instance handle, const fmi3ValueReference vr[],           \
                             size_t nvr, T values[], size_t nValues)                       \
    {                                                                                      \
        BEGIN3;                                                                            \
        return transfer(c, vr, nvr, values, nValues, type, 0, "fmi3Get" #Name);            \
    }
#define SETTER(Name, T, type)                                                             \
    fmi3Status fmi3Set##Name(fmi3Instance handle, const fmi3ValueReference vr[],           \
                             size_t nvr, const T values[], size_t nValues)                 \
    {                                                                                      \
        BEGIN3;                                                                            \
        return transfer(c, vr, nvr, (void *)values, nValues, type, 1, "fmi3Set" #Name);    \
    }
GETTER(Float64, fmi3Float64, CVFMU_TYPE_REAL)
GETTER(Int32, fmi3Int32, CVFMU_TYPE_INTEGER)
GETTER(Boolean, fmi3Boolean, CVFMU_TYPE_BOOLEAN)
GETTER(String, fmi3String, CVFMU_TYPE_STRING)
SETTER(Float64, fmi3Float64, CVFMU_TYPE_REAL)
SETTER(Int32, fmi3Int32, CVFMU_TYPE_INTEGER)
SETTER(Boolean, fmi3Boolean, CVFMU_TYPE_BOOLEAN)
SETTER(String, fmi3String, CVFMU_TYPE_STRING)

/* the types this FMU has no variable of: any value reference is refused */
static fmi3Status no_variables(fmi3Instance handle, size_t nvr, const fmi3ValueReference vr[],
                               const char *call)
{
    BEGIN3;
    if (nvr == 0)
        return fmi3OK;
    cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: %s has no variable of this type "
                   "(value reference %u)", call, c->model->name, vr ? vr[0] : 0u);
    return fmi3Error;
}

#define NO_VARIABLES(Name, T)                                                             \
    fmi3Status fmi3Get##Name(fmi3Instance handle, const fmi3ValueReference vr[],           \
                             size_t nvr, T values[], size_t nValues)                       \
    {                                                                                      \
        (void)values; (void)nValues;                                                       \
        return no_variables(handle, nvr, vr, "fmi3Get" #Name);                             \
    }                                                                                      \
    fmi3Status fmi3Set##Name(fmi3Instance handle, const fmi3ValueReference vr[],           \
                             size_t nvr, const T values[], size_t nValues)                 \
    {                                                                                      \
        (void)values; (void)nValues;                                                       \
        return no_variables(handle, nvr, vr, "fmi3Set" #Name);                             \
    }
NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance handle, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(handle, nvr, vr, "fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance handle, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; (void)values; (void)nValues;
    return no_variables(handle, nvr, vr, "fmi3SetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance handle, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[])
{
    (void)values;
    return no_variables(handle, nvr, vr, "fmi3GetClock");
}

fmi3Status fmi3SetClock(fmi3Instance handle, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[])
{
    (void)values;
    return no_variables(handle, nvr, vr, "fmi3SetClock");
}

/* -- saved FMU states: the machinery's, blob layout included (cvfmu_fmi2_states.c) */
fmi3Status fmi3GetFMUState(fmi3Instance handle, fmi3FMUState *state)
{
    BEGIN3;
    return (fmi3Status)fmi2GetFMUstate(c, (fmi2FMUstate *)state);
}

fmi3Status fmi3SetFMUState(fmi3Instance handle, fmi3FMUState state)
{
    BEGIN3;
    return (fmi3Status)fmi2SetFMUstate(c, state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance handle, fmi3FMUState *state)
{
    BEGIN3;
    return (fmi3Status)fmi2FreeFMUstate(c, (fmi2FMUstate *)state);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance handle, fmi3FMUState state, size_t *size)
{
    BEGIN3;
    return (fmi3Status)fmi2SerializedFMUstateSize(c, state, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance handle, fmi3FMUState state,
                                 fmi3Byte serializedState[], size_t size)
{
    BEGIN3;
    return (fmi3Status)fmi2SerializeFMUstate(c, state, (fmi2Byte *)serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance handle, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *state)
{
    BEGIN3;
    return (fmi3Status)fmi2DeSerializeFMUstate(c, (const fmi2Byte *)serializedState, size,
                                               (fmi2FMUstate *)state);
}

/* -- what a co-simulation FMU without event mode does not offer: fmi3Error, logged */
static fmi3Status unsupported(fmi3Instance handle, const char *call)
{
    BEGIN3;
    cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s is not supported: %s is a "
                   "co-simulation FMU without event mode, clocks or derivatives", call,
                   c->model->name);
    return fmi3Error;
}

fmi3Status fmi3EnterEventMode(fmi3Instance handle)
{ return unsupported(handle, "fmi3EnterEventMode"); }
fmi3Status fmi3EnterStepMode(fmi3Instance handle)
{ return unsupported(handle, "fmi3EnterStepMode"); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance handle)
{ return unsupported(handle, "fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance handle)
{ return unsupported(handle, "fmi3ExitConfigurationMode"); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance handle)
{ return unsupported(handle, "fmi3EvaluateDiscreteStates"); }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance handle)
{ return unsupported(handle, "fmi3EnterContinuousTimeMode"); }

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance handle,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    return unsupported(handle, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance handle, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return unsupported(handle, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance handle, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return unsupported(handle, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance handle, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return unsupported(handle, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance handle, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    return unsupported(handle, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance handle, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    return unsupported(handle, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance handle, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[])
{
    (void)vr; (void)nvr; (void)shifts;
    return unsupported(handle, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance handle, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(handle, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance handle, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[])
{
    (void)vr; (void)nvr; (void)intervals;
    return unsupported(handle, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance handle, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(handle, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance handle, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[])
{
    (void)vr; (void)nvr; (void)shifts;
    return unsupported(handle, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance handle, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(handle, "fmi3SetShiftFraction");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance handle, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined; (void)nextEventTime;
    return unsupported(handle, "fmi3UpdateDiscreteStates");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance handle,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return unsupported(handle, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance handle, fmi3Float64 time)
{
    (void)time;
    return unsupported(handle, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance handle, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    return unsupported(handle, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance handle, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    (void)derivatives; (void)nContinuousStates;
    return unsupported(handle, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance handle, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    (void)eventIndicators; (void)nEventIndicators;
    return unsupported(handle, "fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance handle, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates; (void)nContinuousStates;
    return unsupported(handle, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance handle, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    (void)nominals; (void)nContinuousStates;
    return unsupported(handle, "fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance handle, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return unsupported(handle, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance handle, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return unsupported(handle, "fmi3GetNumberOfContinuousStates");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance handle, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    return unsupported(handle, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance handle, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    return unsupported(handle, "fmi3ActivateModelPartition");
}
