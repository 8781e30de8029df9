/* The FMI 2.0 co-simulation interface of a native cvfmu FMU.
 *
 * Generic over the variable table of cvfmu_fmu.h: the generated file of a model provides
 * CVFMU_FMU (its variables, defaults and model functions), this file the FMI calls, and
 * cvfmu_sim the integration and the imposition. Statuses as the standard asks: a bad value
 * is refused with fmi2Error by the call that received it, with a message naming the
 * variable; a step that fails returns fmi2Discard with the state as it was; errors and
 * warnings are logged whatever the debug-logging flag says. No call aborts the host.
 *
 * The instance follows the state machine of FMI 2.0 co-simulation (in the style of the
 * Modelica Reference-FMUs): every function checks its instance (NULL: fmi2Error, nothing
 * else is touched; fmi2FreeInstance(NULL) does nothing) and then, in STATE_TABLE, whether
 * it may be called in the instance's state; an illegal call returns fmi2Error with a log
 * line naming the function and the state, and changes nothing. A refused argument (a bad
 * value, value reference or time, a step size that is not positive) is fmi2Error that
 * changes nothing either: the call had no effect, the run goes on. The error state is
 * entered where the instance cannot go on: an initialization that failed.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "cvfmu_fmu.h"
#include "cvfmu_sim.h"

#define MESSAGE 1024

/* in the order of enum cvfmu_method and enum cvfmu_integrator */
static const char *METHODS[CVFMU_N_METHODS] = {"none", "reimpose", "baumgarte"};
static const char *INTEGRATORS[CVFMU_N_INTEGRATORS] = {"kutta_merson", "RK45", "DOP853"};

/* -- the state machine ------------------------------------------------------------------------- */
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

static const struct { state_t state; const char *name; } STATE_NAMES[] = {
    {STATE_INSTANTIATED, "instantiated"}, {STATE_INITIALIZATION_MODE, "initialization mode"},
    {STATE_STEP_COMPLETE, "step complete"}, {STATE_STEP_FAILED, "step failed"},
    {STATE_TERMINATED, "terminated"}, {STATE_ERROR, "error"}, {STATE_FATAL, "fatal"},
};
#define N_STATES ((int)(sizeof STATE_NAMES / sizeof STATE_NAMES[0]))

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
    /* settable values */
    double *p;           /* np */
    int *on;             /* ne */
    int method, integrator, project_positions, consistent_start;
    double rtol, atol;
    char outputs[256];
    double *alpha, *beta;   /* m */
    double *q0, *u0;        /* nq, n */
    double *w;              /* nw */
    /* the run */
    cvfmu_sim *sim;
    char refusal[MESSAGE];  /* why every step is refused (a failed initialization) */
    int notes_told;         /* the run's notes logged so far */
    int n_refused;
    double *V, *y;          /* m, nout: outputs published after each step */
} instance;

/* -- logging and the state check --------------------------------------------------------- */
static void say(instance *c, fmi2Status status, const char *category, const char *fmt, ...)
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
static int allowed(instance *c, int mask, const char *function)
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
        say(c, fmi2Error, "logStatusError", "%s: illegal call in state %s%s; the "
            "initialization failed: %s", function, state_name(c->state), where, c->refusal);
    else
        say(c, fmi2Error, "logStatusError", "%s: illegal call in state %s%s", function,
            state_name(c->state), where);
    return 0;
}

/* The head of every FMI function that takes an instance: the instance, then its state. */
#define BEGIN(function)                                   \
    instance *c = component;                              \
    if (!c)                                               \
        return fmi2Error;                                 \
    if (!allowed(c, MASK_##function, #function))          \
        return fmi2Error

/* a pointer argument the call needs; NULL is refused with fmi2Error and a log line */
#define NEED(pointer, function)                                                        \
    do {                                                                               \
        if (!(pointer)) {                                                              \
            say(c, fmi2Error, "logStatusError", "%s: argument %s must not be NULL",    \
                function, #pointer);                                                   \
            return fmi2Error;                                                          \
        }                                                                              \
    } while (0)

static int choice(const char *value, const char **names, int count)
{
    for (int i = 0; i < count; i++)
        if (strcmp(value, names[i]) == 0)
            return i;
    return -1;
}

static void choices_text(char *out, size_t size, const char **names, int count)
{
    out[0] = '\0';
    for (int i = 0; i < count; i++) {
        strncat(out, names[i], size - strlen(out) - 1);
        if (i + 1 < count)
            strncat(out, ", ", size - strlen(out) - 1);
    }
}

/* -- the variable table ------------------------------------------------------------------------ */
static const cvfmu_variable *variable(instance *c, fmi2ValueReference vr, int type,
                                      const char *call)
{
    if (vr >= (fmi2ValueReference)c->fmu->n_variables) {
        say(c, fmi2Error, "logStatusError", "%s: value reference %u is not a variable of %s "
            "(0 to %d)", call, vr, c->model->name, c->fmu->n_variables - 1);
        return NULL;
    }
    const cvfmu_variable *v = &c->fmu->variables[vr];
    if (v->type != type) {
        say(c, fmi2Error, "logStatusError", "%s: variable %s (value reference %u) has another "
            "type", call, v->name, vr);
        return NULL;
    }
    return v;
}

static int is_parameter(int kind)
{
    return kind <= CVFMU_KIND_CONSISTENT_START;
}

/* a parameter is fixed once the run is set up; inputs may change between steps */
static int settable(instance *c, const cvfmu_variable *v)
{
    if (v->kind == CVFMU_KIND_INPUT)
        return 1;
    if (is_parameter(v->kind) && (c->state & BEFORE_RUN))
        return 1;
    say(c, fmi2Error, "logStatusError", "variable %s cannot be set %s", v->name,
        is_parameter(v->kind) ? "after initialization (a fixed parameter)"
                              : "(an output of the FMU)");
    return 0;
}

static double real_value(instance *c, const cvfmu_variable *v)
{
    cvfmu_sim *s = c->sim;
    cvfmu_counters n = {0};
    if (s)
        cvfmu_sim_counters(s, &n);
    switch (v->kind) {
    case CVFMU_KIND_PARAMETER: return c->p[v->index];
    case CVFMU_KIND_RTOL: return c->rtol;
    case CVFMU_KIND_ATOL: return c->atol;
    case CVFMU_KIND_ALPHA: return c->alpha[v->index];
    case CVFMU_KIND_BETA: return c->beta[v->index];
    case CVFMU_KIND_Q0: return c->q0[v->index];
    case CVFMU_KIND_U0: return c->u0[v->index];
    case CVFMU_KIND_INPUT: return c->w[v->index];
    case CVFMU_KIND_Q: return s ? cvfmu_sim_q(s)[v->index] : c->q0[v->index];
    case CVFMU_KIND_U: return s ? cvfmu_sim_u(s)[v->index] : c->u0[v->index];
    case CVFMU_KIND_V: return s ? c->V[v->index] : 0.0;
    case CVFMU_KIND_OUTPUT: return s ? c->y[v->index] : 0.0;
    case CVFMU_KIND_MAX_ABS_V: return n.max_abs_V;
    case CVFMU_KIND_MAX_RESIDUAL: return n.max_residual;
    case CVFMU_KIND_PROJECTION_ENERGY: return n.projection_energy;
    default: return 0.0;
    }
}

static int integer_value(instance *c, const cvfmu_variable *v)
{
    cvfmu_counters n = {0};
    if (c->sim)
        cvfmu_sim_counters(c->sim, &n);
    switch (v->kind) {
    case CVFMU_KIND_N_STEPS: return (int)n.n_steps;
    case CVFMU_KIND_N_RHS: return (int)n.n_rhs;
    case CVFMU_KIND_N_REFUSED: return c->n_refused;
    default: return 0;
    }
}

static int boolean_value(instance *c, const cvfmu_variable *v)
{
    switch (v->kind) {
    case CVFMU_KIND_EFFECT: return c->on[v->index];
    case CVFMU_KIND_PROJECT_POSITIONS: return c->project_positions;
    case CVFMU_KIND_CONSISTENT_START: return c->consistent_start;
    default: return 0;
    }
}

/* the value's check; 0 with the reason logged where it is refused */
static int accept_real(instance *c, const cvfmu_variable *v, double x)
{
    if (!isfinite(x)) {
        say(c, fmi2Error, "logStatusError", "variable %s must be finite, got %g", v->name, x);
        return 0;
    }
    if (v->positive && !(x > 0)) {
        say(c, fmi2Error, "logStatusError", "variable %s must be positive, got %g", v->name, x);
        return 0;
    }
    if (x < v->minimum || x > v->maximum) {
        say(c, fmi2Error, "logStatusError", "variable %s must lie in [%g, %g], got %g",
            v->name, v->minimum, v->maximum, x);
        return 0;
    }
    if ((v->kind == CVFMU_KIND_RTOL || v->kind == CVFMU_KIND_ATOL) && !(x > 0)) {
        say(c, fmi2Error, "logStatusError", "variable %s must be a positive tolerance, got %g",
            v->name, x);
        return 0;
    }
    return 1;
}

static void publish(instance *c)
{
    if (c->sim) {
        cvfmu_sim_violation(c->sim, c->V, NULL);
        cvfmu_sim_outputs(c->sim, c->y);
    }
}

/* -- life cycle ---------------------------------------------------------------------------------- */
static void *zeros(size_t count, size_t size)
{
    return calloc(count ? count : 1, size);
}

static void defaults(instance *c)
{
    const cvfmu_fmu *f = c->fmu;
    const cvfmu_model *m = c->model;
    memcpy(c->p, f->parameter_defaults, sizeof(double) * (size_t)m->np);
    for (int k = 0; k < m->ne; k++)
        c->on[k] = f->effect_defaults[k];
    memcpy(c->q0, f->q_start, sizeof(double) * (size_t)m->nq);
    memcpy(c->u0, f->u_start, sizeof(double) * (size_t)m->n);
    memcpy(c->w, f->input_start, sizeof(double) * (size_t)m->nw);
    for (int k = 0; k < m->m; k++)
        c->alpha[k] = c->beta[k] = 0.0;
    c->method = CVFMU_METHOD_REIMPOSE;   /* as the Python FMU */
    c->integrator = CVFMU_KUTTA_MERSON;
    c->project_positions = 0;
    c->consistent_start = f->consistent_start;
    c->rtol = 1e-8;
    c->atol = 1e-10;
    c->outputs[0] = '\0';
    c->refusal[0] = '\0';
    c->n_refused = 0;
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
        say(&probe, fmi2Error, "logStatusError", "%s is a co-simulation FMU only", m->name);
        return NULL;
    }
    if (!guid || strcmp(guid, f->guid) != 0) {
        say(&probe, fmi2Error, "logStatusError", "GUID %s does not match the FMU's %s",
            guid ? guid : "(none)", f->guid);
        return NULL;
    }
    instance *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    *c = probe;
    c->name = malloc(strlen(probe.name) + 1);
    c->logging_on = loggingOn;
    c->p = zeros((size_t)m->np, sizeof(double));
    c->on = zeros((size_t)m->ne, sizeof(int));
    c->alpha = zeros((size_t)m->m, sizeof(double));
    c->beta = zeros((size_t)m->m, sizeof(double));
    c->q0 = zeros((size_t)m->nq, sizeof(double));
    c->u0 = zeros((size_t)m->n, sizeof(double));
    c->w = zeros((size_t)m->nw, sizeof(double));
    c->V = zeros((size_t)m->m, sizeof(double));
    c->y = zeros((size_t)m->nout, sizeof(double));
    if (!c->name || !c->p || !c->on || !c->alpha || !c->beta || !c->q0 || !c->u0 || !c->w
        || !c->V || !c->y) {
        say(&probe, fmi2Error, "logStatusError", "out of memory");
        fmi2FreeInstance(c);
        return NULL;
    }
    strcpy(c->name, probe.name);
    defaults(c);
    c->state = STATE_INSTANTIATED;
    return c;
}

void fmi2FreeInstance(fmi2Component component)
{
    instance *c = component;
    if (!c)
        return;
    cvfmu_sim_free(c->sim);
    free(c->p); free(c->on); free(c->alpha); free(c->beta); free(c->q0); free(c->u0);
    free(c->w); free(c->V); free(c->y); free(c->name);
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
        say(c, fmi2Error, "logStatusError", "%s starts at t = 0 (got startTime %g)",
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
    options.method = c->method;
    options.integrator = c->integrator;
    options.project_positions = c->project_positions;
    options.rtol = c->rtol;
    options.atol = c->atol;
    options.alpha = c->alpha;
    options.beta = c->beta;
    options.track_diagnostics = 1;
    options.coordinate_names = c->fmu->coordinate_names;
    options.speed_names = c->fmu->speed_names;
    c->notes_told = 0;
    c->sim = cvfmu_sim_new(c->model, &options, message, sizeof message);
    if (c->sim && cvfmu_sim_init(c->sim, c->p, c->on, c->q0, c->u0, c->w, c->consistent_start,
                                 0.0) != 0) {
        snprintf(message, sizeof message, "%s", cvfmu_sim_error(c->sim));
        cvfmu_sim_free(c->sim);
        c->sim = NULL;
    }
    if (!c->sim) {
        /* the reason is logged now; the instance is in the error state, where every later
         * call that would need the run is refused naming it, until fmi2Reset */
        snprintf(c->refusal, sizeof c->refusal, "%s: %s", c->model->name, message);
        say(c, fmi2Error, "logStatusError", "%s", c->refusal);
        c->state = STATE_ERROR;
        return fmi2Error;
    }
    c->state = STATE_STEP_COMPLETE;
    publish(c);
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
    defaults(c);
    c->state = STATE_INSTANTIATED;
    return fmi2OK;
}

/* -- get and set ----------------------------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[])
{
    BEGIN(fmi2GetReal);
    if (n > 0) {
        NEED(vr, "fmi2GetReal");
        NEED(value, "fmi2GetReal");
    }
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_REAL, "fmi2GetReal");
        if (!v)
            return fmi2Error;
        value[i] = real_value(c, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[])
{
    BEGIN(fmi2GetInteger);
    if (n > 0) {
        NEED(vr, "fmi2GetInteger");
        NEED(value, "fmi2GetInteger");
    }
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_INTEGER, "fmi2GetInteger");
        if (!v)
            return fmi2Error;
        value[i] = integer_value(c, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[])
{
    BEGIN(fmi2GetBoolean);
    if (n > 0) {
        NEED(vr, "fmi2GetBoolean");
        NEED(value, "fmi2GetBoolean");
    }
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_BOOLEAN, "fmi2GetBoolean");
        if (!v)
            return fmi2Error;
        value[i] = boolean_value(c, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[])
{
    BEGIN(fmi2GetString);
    if (n > 0) {
        NEED(vr, "fmi2GetString");
        NEED(value, "fmi2GetString");
    }
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_STRING, "fmi2GetString");
        if (!v)
            return fmi2Error;
        value[i] = v->kind == CVFMU_KIND_METHOD ? METHODS[c->method]
                 : v->kind == CVFMU_KIND_INTEGRATOR ? INTEGRATORS[c->integrator] : c->outputs;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[])
{
    BEGIN(fmi2SetReal);
    if (n > 0) {
        NEED(vr, "fmi2SetReal");
        NEED(value, "fmi2SetReal");
    }
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_REAL, "fmi2SetReal");
        if (!v || !settable(c, v) || !accept_real(c, v, value[i]))
            return fmi2Error;
        double x = value[i];
        switch (v->kind) {
        case CVFMU_KIND_PARAMETER: c->p[v->index] = x; break;
        case CVFMU_KIND_RTOL: c->rtol = x; break;
        case CVFMU_KIND_ATOL: c->atol = x; break;
        case CVFMU_KIND_ALPHA: c->alpha[v->index] = x; break;
        case CVFMU_KIND_BETA: c->beta[v->index] = x; break;
        case CVFMU_KIND_Q0: c->q0[v->index] = x; break;
        case CVFMU_KIND_U0: c->u0[v->index] = x; break;
        case CVFMU_KIND_INPUT: c->w[v->index] = x; break;
        default: break;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component component, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[])
{
    BEGIN(fmi2SetInteger);
    if (n > 0) {
        NEED(vr, "fmi2SetInteger");
        NEED(value, "fmi2SetInteger");
    }
    (void)value;
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_INTEGER, "fmi2SetInteger");
        if (!v || !settable(c, v))
            return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component component, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[])
{
    BEGIN(fmi2SetBoolean);
    if (n > 0) {
        NEED(vr, "fmi2SetBoolean");
        NEED(value, "fmi2SetBoolean");
    }
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_BOOLEAN, "fmi2SetBoolean");
        if (!v || !settable(c, v))
            return fmi2Error;
        int x = value[i] ? 1 : 0;
        switch (v->kind) {
        case CVFMU_KIND_EFFECT: c->on[v->index] = x; break;
        case CVFMU_KIND_PROJECT_POSITIONS: c->project_positions = x; break;
        case CVFMU_KIND_CONSISTENT_START: c->consistent_start = x; break;
        default: break;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[])
{
    BEGIN(fmi2SetString);
    if (n > 0) {
        NEED(vr, "fmi2SetString");
        NEED(value, "fmi2SetString");
    }
    char allowed[256];
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_STRING, "fmi2SetString");
        if (!v || !settable(c, v))
            return fmi2Error;
        const char *x = value[i] ? value[i] : "";
        if (v->kind == CVFMU_KIND_METHOD || v->kind == CVFMU_KIND_INTEGRATOR) {
            const char **names = v->kind == CVFMU_KIND_METHOD ? METHODS : INTEGRATORS;
            int count = v->kind == CVFMU_KIND_METHOD ? CVFMU_N_METHODS : CVFMU_N_INTEGRATORS;
            int k = choice(x, names, count);
            if (k < 0) {
                choices_text(allowed, sizeof allowed, names, count);
                say(c, fmi2Error, "logStatusError", "variable %s must be one of %s (in a "
                    "native FMU), got '%s'", v->name, allowed, x);
                return fmi2Error;
            }
            if (v->kind == CVFMU_KIND_METHOD)
                c->method = k;
            else
                c->integrator = k;
        } else {
            /* the Python FMU computes only the outputs named here; the native one computes
             * all of them (they cost nothing next to a step), so the list is kept as text */
            snprintf(c->outputs, sizeof c->outputs, "%s", x);
        }
    }
    return fmi2OK;
}

/* -- stepping --------------------------------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    BEGIN(fmi2DoStep);
    char message[MESSAGE] = "";
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!(communicationStepSize > 0) || !isfinite(communicationStepSize)) {
        say(c, fmi2Error, "logStatusError", "fmi2DoStep: the communication step size must be "
            "positive and finite, got %g", communicationStepSize);
        return fmi2Error;
    }
    double t = cvfmu_sim_time(c->sim);   /* a running state has its run */
    if (fabs(currentCommunicationPoint - t) > 1e-12 * fmax(1.0, fabs(t))) {
        say(c, fmi2Error, "logStatusError", "fmi2DoStep from t = %.9g s, but the FMU is at "
            "t = %.9g s", currentCommunicationPoint, t);
        return fmi2Error;
    }
    for (int k = 0; k < c->model->nw; k++)
        cvfmu_sim_set_input(c->sim, k, c->w[k]);   /* finite: checked where it was set */
    if (cvfmu_sim_advance_to(c->sim, currentCommunicationPoint + communicationStepSize) != 0) {
        snprintf(message, sizeof message, "%s", cvfmu_sim_error(c->sim));
        c->n_refused++;
        say(c, fmi2Warning, "logStatusWarning", "%s step [%.9g, %.9g] failed; state kept at "
            "t = %.9g s: %s", c->model->name, currentCommunicationPoint,
            currentCommunicationPoint + communicationStepSize, cvfmu_sim_time(c->sim), message);
        c->state = STATE_STEP_FAILED;
        return fmi2Discard;
    }
    c->state = STATE_STEP_COMPLETE;
    for (; c->notes_told < cvfmu_sim_note_count(c->sim); c->notes_told++)
        say(c, fmi2Warning, "logStatusWarning", "%s: %s", c->model->name,
            cvfmu_sim_note(c->sim, c->notes_told));
    publish(c);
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
    say(c, fmi2Error, "logStatusError", "input derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[])
{
    BEGIN(fmi2GetRealOutputDerivatives);
    (void)vr; (void)n; (void)order; (void)value;
    say(c, fmi2Error, "logStatusError", "output derivatives are not supported");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[])
{
    BEGIN(fmi2GetDirectionalDerivative);
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    say(c, fmi2Error, "logStatusError", "directional derivatives are not supported");
    return fmi2Error;
}

/* -- saved states: the settable values and the run, as one flat array of doubles ------------------- */
typedef struct saved {
    size_t size;
    double *data;
} saved;

static size_t values_size(const cvfmu_model *m)
{
    /* p, on, alpha, beta, q0, u0, w, and 8 scalars */
    return (size_t)(m->np + m->ne + 2 * m->m + m->nq + m->n + m->nw) + 8;
}

static size_t state_size(instance *c)
{
    return values_size(c->model) + (c->sim ? cvfmu_sim_state_size(c->sim) : 0);
}

static void pack(instance *c, double *d)
{
    const cvfmu_model *m = c->model;
    size_t k = 0;
    for (int i = 0; i < m->np; i++) d[k++] = c->p[i];
    for (int i = 0; i < m->ne; i++) d[k++] = c->on[i];
    for (int i = 0; i < m->m; i++) d[k++] = c->alpha[i];
    for (int i = 0; i < m->m; i++) d[k++] = c->beta[i];
    for (int i = 0; i < m->nq; i++) d[k++] = c->q0[i];
    for (int i = 0; i < m->n; i++) d[k++] = c->u0[i];
    for (int i = 0; i < m->nw; i++) d[k++] = c->w[i];
    d[k++] = c->method; d[k++] = c->integrator; d[k++] = c->project_positions;
    d[k++] = c->consistent_start; d[k++] = c->rtol; d[k++] = c->atol; d[k++] = c->n_refused;
    d[k++] = c->sim != NULL;
    if (c->sim)
        cvfmu_sim_get_state(c->sim, d + k);
}

/* the saved values and run into the instance; a state that cannot be restored changes
 * nothing (it is refused before anything is written) */
static fmi2Status unpack(instance *c, const double *d, size_t size)
{
    const cvfmu_model *m = c->model;
    size_t k = 0, head = values_size(m);
    if (size < head) {
        say(c, fmi2Error, "logStatusError", "the saved state does not belong to this FMU "
            "(%zu values)", size);
        return fmi2Error;
    }
    int has_run = d[head - 1] != 0.0;
    if (has_run && !c->sim) {
        say(c, fmi2Error, "logStatusError", "a saved state of a running FMU cannot be set "
            "before initialization");
        return fmi2Error;
    }
    if (has_run && cvfmu_sim_set_state(c->sim, d + head, size - head) != CVFMU_OK) {
        say(c, fmi2Error, "logStatusError", "saved state not restored: %s",
            cvfmu_sim_error(c->sim));
        return fmi2Error;
    }
    for (int i = 0; i < m->np; i++) c->p[i] = d[k++];
    for (int i = 0; i < m->ne; i++) c->on[i] = (int)d[k++];
    for (int i = 0; i < m->m; i++) c->alpha[i] = d[k++];
    for (int i = 0; i < m->m; i++) c->beta[i] = d[k++];
    for (int i = 0; i < m->nq; i++) c->q0[i] = d[k++];
    for (int i = 0; i < m->n; i++) c->u0[i] = d[k++];
    for (int i = 0; i < m->nw; i++) c->w[i] = d[k++];
    c->method = (int)d[k++]; c->integrator = (int)d[k++]; c->project_positions = (int)d[k++];
    c->consistent_start = (int)d[k++]; c->rtol = d[k++]; c->atol = d[k++];
    c->n_refused = (int)d[k++];
    if (has_run) {
        publish(c);
        /* the run is back where it was saved: a running instance, whatever its state */
        c->state = STATE_STEP_COMPLETE;
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    BEGIN(fmi2GetFMUstate);
    NEED(state, "fmi2GetFMUstate");
    saved *s = *state ? *state : calloc(1, sizeof *s);
    size_t size = state_size(c);
    if (!s)
        return fmi2Error;
    if (s->size != size) {
        free(s->data);
        s->data = malloc(sizeof(double) * size);
        s->size = size;
    }
    if (!s->data)
        return fmi2Error;
    pack(c, s->data);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state)
{
    BEGIN(fmi2SetFMUstate);
    NEED(state, "fmi2SetFMUstate");
    saved *s = state;
    return unpack(c, s->data, s->size);
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    BEGIN(fmi2FreeFMUstate);
    if (state && *state) {
        saved *s = *state;
        free(s->data);
        free(s);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state,
                                      size_t *size)
{
    BEGIN(fmi2SerializedFMUstateSize);
    NEED(state, "fmi2SerializedFMUstateSize");
    NEED(size, "fmi2SerializedFMUstateSize");
    *size = sizeof(size_t) + sizeof(double) * ((saved *)state)->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size)
{
    BEGIN(fmi2SerializeFMUstate);
    NEED(state, "fmi2SerializeFMUstate");
    NEED(bytes, "fmi2SerializeFMUstate");
    saved *s = state;
    size_t need = sizeof(size_t) + sizeof(double) * s->size;
    if (size < need) {
        say(c, fmi2Error, "logStatusError", "serialization buffer too small");
        return fmi2Error;
    }
    memcpy(bytes, &s->size, sizeof(size_t));
    memcpy(bytes + sizeof(size_t), s->data, sizeof(double) * s->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state)
{
    BEGIN(fmi2DeSerializeFMUstate);
    NEED(bytes, "fmi2DeSerializeFMUstate");
    NEED(state, "fmi2DeSerializeFMUstate");
    saved *s = calloc(1, sizeof *s);
    if (!s || size < sizeof(size_t))
        goto bad;
    memcpy(&s->size, bytes, sizeof(size_t));
    if (size != sizeof(size_t) + sizeof(double) * s->size)
        goto bad;
    s->data = malloc(sizeof(double) * s->size);
    if (!s->data)
        goto bad;
    memcpy(s->data, bytes + sizeof(size_t), sizeof(double) * s->size);
    *state = s;
    return fmi2OK;
bad:
    free(s);
    say(c, fmi2Error, "logStatusError", "not a serialized state of this FMU");
    return fmi2Error;
}
