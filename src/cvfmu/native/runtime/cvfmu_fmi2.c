/* The FMI 2.0 co-simulation interface of a native cvfmu FMU: the life cycle, the state
 * check and the stepping (the variables' get and set are in cvfmu_fmi2_values.c, the saved
 * FMU states in cvfmu_fmi2_states.c, what they share in cvfmu_fmi2_instance.h).
 *
 * Generic over the variable table of cvfmu_fmu.h: the generated file of a model provides
 * CVFMU_FMU (its variables, defaults and model functions), these files the FMI calls, and
 * cvfmu_sim the integration and the imposition. Statuses as the standard asks: a bad value
 * is refused with fmi2Error by the call that received it, with a message naming the
 * variable; a step that fails returns fmi2Discard with the state as it was; errors and
 * warnings are logged whatever the debug-logging flag says. No call aborts the host.
 *
 * The instance follows the state machine of FMI 2.0 co-simulation (in the style of the
 * Modelica Reference-FMUs): every function checks its instance (NULL: fmi2Error, nothing
 * else is touched; fmi2FreeInstance(NULL) does nothing) and then, in the masks of
 * cvfmu_fmi2_instance.h, whether it may be called in the instance's state; an illegal call
 * returns fmi2Error with a log line naming the function and the state, and changes
 * nothing. A refused argument (a bad
 * value, value reference or time, a step size that is not positive) is fmi2Error that
 * changes nothing either: the call had no effect, the run goes on. The error state is
 * entered where the instance cannot go on: an initialization that failed.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_fmi2_instance.h"

static const struct { state_t state; const char *name; } STATE_NAMES[] = {
    {STATE_INSTANTIATED, "instantiated"}, {STATE_INITIALIZATION_MODE, "initialization mode"},
    {STATE_STEP_COMPLETE, "step complete"}, {STATE_STEP_FAILED, "step failed"},
    {STATE_TERMINATED, "terminated"}, {STATE_ERROR, "error"}, {STATE_FATAL, "fatal"},
};
#define N_STATES ((int)(sizeof STATE_NAMES / sizeof STATE_NAMES[0]))

/* -- logging and the state check */
void cvfmu_fmi2_say(instance *c, fmi2Status status, const char *category, const char *fmt,
                    ...)
{
    char text[MESSAGE], escaped[2 * MESSAGE];
    va_list args;
    size_t k = 0;
    if (status == fmi2OK && !c->logging_on)
        return;   /* errors and warnings always; information only when asked */
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    /* the text itself is the logger's format: hosts that cannot read C varargs (fmpy's
     * ctypes logger) then see the whole message; a '%' in it is doubled */
    for (const char *ch = text; *ch && k + 2 < sizeof escaped; ch++) {
        if (*ch == '%')
            escaped[k++] = '%';
        escaped[k++] = *ch;
    }
    escaped[k] = '\0';
    if (c->callbacks.logger)
        c->callbacks.logger(c->callbacks.componentEnvironment, c->name, status, category,
                            escaped);
}

static const char *state_name(state_t state)
{
    for (int k = 0; k < N_STATES; k++)
        if (STATE_NAMES[k].state == state)
            return STATE_NAMES[k].name;
    return "?";
}

/* 1 if `function` may be called in the instance's state, else 0 with the reason logged */
int cvfmu_fmi2_allowed(instance *c, int mask, const char *function)
{
    char where[256] = "";
    if (c->state & mask)
        return 1;
    for (int k = 0; k < N_STATES; k++)
        if (STATE_NAMES[k].state & mask) {
            strncat(where, where[0] ? ", " : " (legal in ", sizeof where - strlen(where) - 1);
            strncat(where, STATE_NAMES[k].name, sizeof where - strlen(where) - 1);
        }
    strncat(where, where[0] ? ")" : " (legal in no state of this FMU: no step is ever in "
            "progress)", sizeof where - strlen(where) - 1);
    if (c->state == STATE_ERROR && c->refusal[0])
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: illegal call in state %s%s; the "
            "initialization failed: %s", function, state_name(c->state), where, c->refusal);
    else
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s: illegal call in state %s%s", function,
            state_name(c->state), where);
    return 0;
}

void cvfmu_fmi2_publish(instance *c)
{
    if (c->sim) {
        cvfmu_sim_violation(c->sim, c->V, NULL);
        cvfmu_sim_outputs(c->sim, c->y);
    }
}

/* -- life cycle */
static void *zeros(size_t count, size_t size)
{
    return calloc(count ? count : 1, size);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)location;
    (void)visible;
    if (!functions || !functions->logger)
        return NULL;
    const cvfmu_fmu *f = &CVFMU_FMU;
    const cvfmu_model *m = f->model;
    instance probe = {0};
    probe.callbacks = *functions;
    probe.name = (char *)(instanceName ? instanceName : "?");
    probe.fmu = f;
    probe.model = m;
    if (fmuType != fmi2CoSimulation) {
        cvfmu_fmi2_say(&probe, fmi2Error, "logStatusError",
                       "%s is a co-simulation FMU only", m->name);
        return NULL;
    }
    if (!guid || strcmp(guid, f->guid) != 0) {
        cvfmu_fmi2_say(&probe, fmi2Error, "logStatusError", "GUID %s does not match the FMU's %s",
            guid ? guid : "(none)", f->guid);
        return NULL;
    }
    instance *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    *c = probe;
    c->name = malloc(strlen(probe.name) + 1);
    c->logging_on = loggingOn;
    c->values = zeros((size_t)f->n_values, sizeof(double));
    c->texts = zeros((size_t)f->n_texts, sizeof *c->texts);
    c->on = zeros((size_t)m->ne, sizeof(int));
    c->V = zeros((size_t)m->m, sizeof(double));
    c->y = zeros((size_t)m->nout, sizeof(double));
    if (!c->name || !c->values || !c->texts || !c->on || !c->V || !c->y) {
        cvfmu_fmi2_say(&probe, fmi2Error, "logStatusError", "out of memory");
        fmi2FreeInstance(c);
        return NULL;
    }
    strcpy(c->name, probe.name);
    cvfmu_fmi2_defaults(c);
    c->state = STATE_INSTANTIATED;
    return c;
}

void fmi2FreeInstance(fmi2Component component)
{
    instance *c = component;
    if (!c)
        return;
    cvfmu_sim_free(c->sim);
    free(c->values); free(c->texts); free(c->on); free(c->V); free(c->y); free(c->name);
    free(c);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[])
{
    BEGIN(fmi2SetDebugLogging);
    (void)n;
    (void)categories;
    c->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN(fmi2SetupExperiment);
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (startTime != 0.0) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s starts at t = 0 (got startTime %g)",
            c->model->name, startTime);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    BEGIN(fmi2EnterInitializationMode);
    c->state = STATE_INITIALIZATION_MODE;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    BEGIN(fmi2ExitInitializationMode);
    char message[MESSAGE] = "";
    cvfmu_options options = {0};
    cvfmu_fmi2_options(c, &options);
    const cvfmu_slots *at = &c->fmu->slots;
    const double *v = c->values;
    for (int k = 0; k < c->model->ne; k++)
        c->on[k] = v[at->on + k] != 0.0;
    c->notes_told = 0;
    c->sim = cvfmu_sim_new(c->model, &options, message, sizeof message);
    if (c->sim && cvfmu_sim_init(c->sim, v + at->p, c->on, v + at->q0, v + at->u0, v + at->w,
                                 v[at->consistent_start] != 0.0, 0.0) != CVFMU_OK) {
        snprintf(message, sizeof message, "%s", cvfmu_sim_error(c->sim));
        cvfmu_sim_free(c->sim);
        c->sim = NULL;
    }
    if (!c->sim) {
        /* the reason is logged now; the instance is in the error state, where every later
         * call that would need the run is refused naming it, until fmi2Reset */
        snprintf(c->refusal, sizeof c->refusal, "%s: %s", c->model->name, message);
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s", c->refusal);
        c->state = STATE_ERROR;
        return fmi2Error;
    }
    c->state = STATE_STEP_COMPLETE;
    cvfmu_fmi2_publish(c);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component component)
{
    BEGIN(fmi2Terminate);
    c->state = STATE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component component)
{
    BEGIN(fmi2Reset);
    cvfmu_sim_free(c->sim);
    c->sim = NULL;
    cvfmu_fmi2_defaults(c);
    c->state = STATE_INSTANTIATED;
    return fmi2OK;
}

/* -- stepping */
fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    BEGIN(fmi2DoStep);
    char message[MESSAGE] = "";
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!(communicationStepSize > 0) || !isfinite(communicationStepSize)) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError",
                       "fmi2DoStep: the communication step size must be "
            "positive and finite, got %g", communicationStepSize);
        return fmi2Error;
    }
    double t = cvfmu_sim_time(c->sim);   /* a running state has its run */
    if (fabs(currentCommunicationPoint - t) > 1e-12 * fmax(1.0, fabs(t))) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError",
                       "fmi2DoStep from t = %.9g s, but the FMU is at "
            "t = %.9g s", currentCommunicationPoint, t);
        return fmi2Error;
    }
    for (int k = 0; k < c->model->nw; k++)   /* finite: checked where it was set */
        cvfmu_sim_set_input(c->sim, k, c->values[c->fmu->slots.w + k]);
    if (cvfmu_sim_advance_to(c->sim, currentCommunicationPoint + communicationStepSize)
        != CVFMU_OK) {
        snprintf(message, sizeof message, "%s", cvfmu_sim_error(c->sim));
        c->n_refused++;
        cvfmu_fmi2_say(c, fmi2Warning, "logStatusWarning",
                       "%s step [%.9g, %.9g] failed; state kept at "
            "t = %.9g s: %s", c->model->name, currentCommunicationPoint,
            currentCommunicationPoint + communicationStepSize, cvfmu_sim_time(c->sim), message);
        c->state = STATE_STEP_FAILED;
        return fmi2Discard;
    }
    c->state = STATE_STEP_COMPLETE;
    for (; c->notes_told < cvfmu_sim_note_count(c->sim); c->notes_told++)
        cvfmu_fmi2_say(c, fmi2Warning, "logStatusWarning", "%s: %s", c->model->name,
            cvfmu_sim_note(c->sim, c->notes_told));
    cvfmu_fmi2_publish(c);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component component)
{
    BEGIN(fmi2CancelStep);   /* never legal: no step is left in progress */
    return fmi2Error;
}

/* the asynchronous statuses are not supported: fmi2Discard, as before (fmpy asks for
 * fmi2Terminated after a discarded step and stops on this answer) */
fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN(fmi2GetStatus);
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN(fmi2GetRealStatus);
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
    BEGIN(fmi2GetIntegerStatus);
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Boolean *value)
{
    BEGIN(fmi2GetBooleanStatus);
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                               fmi2String *value)
{
    BEGIN(fmi2GetStringStatus);
    (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    BEGIN(fmi2SetRealInputDerivatives);
    (void)vr; (void)n; (void)order; (void)value;
    cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "input derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[])
{
    BEGIN(fmi2GetRealOutputDerivatives);
    (void)vr; (void)n; (void)order; (void)value;
    cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "output derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[])
{
    BEGIN(fmi2GetDirectionalDerivative);
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "directional derivatives are not supported");
    return fmi2Error;
}
