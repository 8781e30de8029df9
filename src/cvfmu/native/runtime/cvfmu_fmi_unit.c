/* The life cycle of a native FMU instance, whatever the FMI version: instantiation,
 * initialization, stepping, terminate and reset (its messages and the state check are in
 * cvfmu_fmi_messages.c, the values in cvfmu_fmi_values.c, the saved states in
 * cvfmu_fmi_states.c, the API in cvfmu_fmi_unit.h).
 *
 * Generic over the variable table of cvfmu_fmu.h: the generated file of a model provides
 * CVFMU_FMU (its variables, defaults and model functions), these files what an FMU does,
 * and cvfmu_sim the integration and the imposition. Statuses as the standards ask: a bad
 * value is refused with Error by the call that received it, with a message naming the
 * variable; a step that fails returns Discard with the state as it was; errors and warnings
 * are logged whatever the debug-logging flag says. No call aborts the host.
 *
 * The instance follows the state machine of co-simulation (in the style of the Modelica
 * Reference-FMUs): each binding checks its instance (NULL: Error, nothing else is touched)
 * and then, once per call, in the masks of cvfmu_fmi_unit.h, whether the call may be made
 * in the instance's state; an illegal call returns Error with a log line naming the call
 * and the state, and changes nothing. A refused argument (a bad value, value reference or
 * time, a step size that is not positive) is Error that changes nothing either: the call
 * had no effect, the run goes on. The error state is entered where the instance cannot go
 * on: an initialization that failed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_fmi_unit.h"

void cvfmu_unit_publish(cvfmu_unit *c)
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

cvfmu_unit *cvfmu_unit_new(const char *name, const char *token, cvfmu_fmi_logger log,
                           void *environment, int logging_on)
{
    const cvfmu_fmu *f = &CVFMU_FMU;
    const cvfmu_model *m = f->model;
    cvfmu_unit probe = {0};
    probe.log = log;
    probe.environment = environment;
    probe.name = (char *)(name ? name : "?");
    probe.fmu = f;
    probe.model = m;
    if (!token || strcmp(token, f->guid) != 0) {
        cvfmu_unit_say(&probe, CVFMU_FMI_ERROR, "GUID %s does not match the FMU's %s",
            token ? token : "(none)", f->guid);
        return NULL;
    }
    cvfmu_unit *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    *c = probe;
    c->name = malloc(strlen(probe.name) + 1);
    c->logging_on = logging_on;
    c->values = zeros((size_t)f->n_values, sizeof(double));
    c->texts = zeros((size_t)f->n_texts, sizeof *c->texts);
    c->on = zeros((size_t)m->ne, sizeof(int));
    c->V = zeros((size_t)m->m, sizeof(double));
    c->y = zeros((size_t)m->nout, sizeof(double));
    if (!c->name || !c->values || !c->texts || !c->on || !c->V || !c->y) {
        cvfmu_unit_say(&probe, CVFMU_FMI_ERROR, "out of memory");
        cvfmu_unit_free(c);
        return NULL;
    }
    strcpy(c->name, probe.name);
    cvfmu_unit_defaults(c);
    c->state = STATE_INSTANTIATED;
    return c;
}

void cvfmu_unit_free(cvfmu_unit *c)
{
    if (!c)
        return;
    cvfmu_sim_free(c->sim);
    free(c->values); free(c->texts); free(c->on); free(c->V); free(c->y); free(c->name);
    free(c);
}

cvfmu_fmi_status cvfmu_unit_setup(cvfmu_unit *c, double start_time)
{
    if (start_time != 0.0) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s starts at t = 0 (got startTime %g)",
            c->model->name, start_time);
        return CVFMU_FMI_ERROR;
    }
    return CVFMU_FMI_OK;
}

cvfmu_fmi_status cvfmu_unit_enter_initialization(cvfmu_unit *c)
{
    c->state = STATE_INITIALIZATION_MODE;
    return CVFMU_FMI_OK;
}

cvfmu_fmi_status cvfmu_unit_exit_initialization(cvfmu_unit *c)
{
    char message[CVFMU_MESSAGE] = "";
    cvfmu_options options = {0};
    cvfmu_unit_options(c, &options);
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
         * call that would need the run is refused naming it, until a reset */
        snprintf(c->refusal, sizeof c->refusal, "%s: %s", c->model->name, message);
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s", c->refusal);
        c->state = STATE_ERROR;
        return CVFMU_FMI_ERROR;
    }
    c->state = STATE_STEP_COMPLETE;
    cvfmu_unit_publish(c);
    return CVFMU_FMI_OK;
}

cvfmu_fmi_status cvfmu_unit_terminate(cvfmu_unit *c)
{
    c->state = STATE_TERMINATED;
    return CVFMU_FMI_OK;
}

cvfmu_fmi_status cvfmu_unit_reset(cvfmu_unit *c)
{
    cvfmu_sim_free(c->sim);
    c->sim = NULL;
    cvfmu_unit_defaults(c);
    c->state = STATE_INSTANTIATED;
    return CVFMU_FMI_OK;
}

/* -- stepping */
cvfmu_fmi_status cvfmu_unit_step(cvfmu_unit *c, double t0, double h, const char *call)
{
    char message[CVFMU_MESSAGE] = "";
    if (!(h > 0) || !isfinite(h)) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: the communication step size must be "
            "positive and finite, got %g", call, h);
        return CVFMU_FMI_ERROR;
    }
    if (!isfinite(t0)) {   /* else the target time t0 + h is NaN: not a refused step */
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: the current communication point must be "
            "finite, got %g", call, t0);
        return CVFMU_FMI_ERROR;
    }
    double t = cvfmu_sim_time(c->sim);   /* a running state has its run */
    if (fabs(t0 - t) > 1e-12 * fmax(1.0, fabs(t))) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s from t = %.9g s, but the FMU is at "
            "t = %.9g s", call, t0, t);
        return CVFMU_FMI_ERROR;
    }
    for (int k = 0; k < c->model->nw; k++)   /* finite: checked where it was set */
        cvfmu_sim_set_input(c->sim, k, c->values[c->fmu->slots.w + k]);
    if (cvfmu_sim_advance_to(c->sim, t0 + h) != CVFMU_OK) {
        snprintf(message, sizeof message, "%s", cvfmu_sim_error(c->sim));
        c->n_refused++;
        cvfmu_unit_say(c, CVFMU_FMI_WARNING, "%s step [%.9g, %.9g] failed; state kept at "
            "t = %.9g s: %s", c->model->name, t0, t0 + h, cvfmu_sim_time(c->sim), message);
        c->state = STATE_STEP_FAILED;
        return CVFMU_FMI_DISCARD;
    }
    c->state = STATE_STEP_COMPLETE;
    for (; c->notes_told < cvfmu_sim_note_count(c->sim); c->notes_told++)
        cvfmu_unit_say(c, CVFMU_FMI_WARNING, "%s: %s", c->model->name,
            cvfmu_sim_note(c->sim, c->notes_told));
    cvfmu_unit_publish(c);
    return CVFMU_FMI_OK;
}
