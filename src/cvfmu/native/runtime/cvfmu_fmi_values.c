/* The variables of a native FMU, whatever the FMI version: the table of cvfmu_fmu.h read
 * and written for the bindings' get and set, each value checked where it arrives (a refused
 * one is Error naming the variable, and changes nothing: a setter checks every value of its
 * call before it keeps any, so a call is applied whole or not at all). Every row says where its value
 * lives (a slot of the settable values, a text, the run's q, u, V, outputs or counters),
 * so nothing here names a variable: a new option or output is a new row of the table. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cvfmu_fmi_unit.h"

/* -- the settable values */
void cvfmu_unit_defaults(cvfmu_unit *c)
{
    const cvfmu_fmu *f = c->fmu;
    memcpy(c->values, f->defaults, sizeof(double) * (size_t)f->n_values);
    for (int k = 0; k < f->n_texts; k++)
        c->texts[k][0] = '\0';
    c->refusal[0] = '\0';
    c->n_refused = 0;
}

void cvfmu_unit_options(cvfmu_unit *c, cvfmu_options *o)
{
    const cvfmu_slots *at = &c->fmu->slots;
    const double *v = c->values;
    o->method = (int)v[at->method];
    o->integrator = (int)v[at->integrator];
    o->project_positions = v[at->project_positions] != 0.0;
    o->rtol = v[at->rtol];
    o->atol = v[at->atol];
    o->max_steps = v[at->max_steps];
    o->max_steps_per_second = v[at->max_steps_per_second];
    o->alpha = v + at->alpha;
    o->beta = v + at->beta;
    o->track_diagnostics = 1;
    o->coordinate_names = c->fmu->coordinate_names;
    o->speed_names = c->fmu->speed_names;
}

/* -- the variable table */
const cvfmu_variable *cvfmu_unit_variable(cvfmu_unit *c, size_t vr, int type,
                                          const char *call)
{
    if (vr >= (size_t)c->fmu->n_variables) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: value reference %u is not a variable of %s "
            "(0 to %d)", call, (unsigned)vr, c->model->name, c->fmu->n_variables - 1);
        return NULL;
    }
    const cvfmu_variable *v = &c->fmu->variables[vr];
    if (v->type != type) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: variable %s (value reference %u) has another "
            "type", call, v->name, (unsigned)vr);
        return NULL;
    }
    return v;
}

/* a parameter is fixed once the run is set up; inputs may change between steps */
static int settable(cvfmu_unit *c, const cvfmu_variable *v)
{
    if (v->setting == CVFMU_SETTING_ANY_TIME
        || (v->setting == CVFMU_SETTING_BEFORE_RUN && (c->state & BEFORE_RUN)))
        return 1;
    cvfmu_unit_say(c, CVFMU_FMI_ERROR, "variable %s cannot be set %s", v->name,
        v->setting == CVFMU_SETTING_BEFORE_RUN ? "after initialization (a fixed parameter)"
                                               : "(an output of the FMU)");
    return 0;
}

/* before the run, q and u are what the run starts from */
double cvfmu_unit_number(cvfmu_unit *c, const cvfmu_variable *v)
{
    cvfmu_sim *s = c->sim;
    const cvfmu_slots *at = &c->fmu->slots;
    cvfmu_counters n = {0};
    switch (v->place) {
    case CVFMU_PLACE_VALUE: return c->values[v->index];
    case CVFMU_PLACE_COORDINATE: return s ? cvfmu_sim_q(s)[v->index]
                                          : c->values[(size_t)at->q0 + v->index];
    case CVFMU_PLACE_SPEED: return s ? cvfmu_sim_u(s)[v->index]
                                     : c->values[(size_t)at->u0 + v->index];
    case CVFMU_PLACE_VIOLATION: return s ? c->V[v->index] : 0.0;
    case CVFMU_PLACE_OUTPUT: return s ? c->y[v->index] : 0.0;
    case CVFMU_PLACE_REFUSALS: return c->n_refused;
    case CVFMU_PLACE_COUNTER:
        if (s)
            cvfmu_sim_counters(s, &n);
        if (v->type == CVFMU_TYPE_REAL)
            return *(const double *)((const char *)&n + v->index);
        return (double)*(const long *)((const char *)&n + v->index);
    default: return 0.0;
    }
}

const char *cvfmu_unit_text(cvfmu_unit *c, const cvfmu_variable *v)
{
    if (v->place == CVFMU_PLACE_TEXT)
        return c->texts[v->index];
    int k = (int)cvfmu_unit_number(c, v);
    return v->choices && k >= 0 && k < v->n_choices ? v->choices[k] : "";
}

/* `x` into a number variable (only checked where `apply` is 0), if it may be set now and
 * is what its declaration asks (cvfmu.engine.requirements.accepts); else 0 with the
 * refusal logged in the words every cvfmu FMU uses */
int cvfmu_unit_set_number(cvfmu_unit *c, const cvfmu_variable *v, double x, int apply)
{
    if (!settable(c, v))
        return 0;
    int ok = isfinite(x) && (!v->positive || x > 0) && x >= v->minimum && x <= v->maximum;
    if (!ok) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s `%s` must be %s, got %.15g",
                       v->role, v->name, v->requirement ? v->requirement : "finite", x);
        return 0;
    }
    if (apply)
        c->values[v->index] = x;
    return 1;
}

/* a choice is kept as its index; a text as it is (the Python FMU computes only the outputs
 * named in its list; the native one computes all of them, they cost nothing next to a
 * step, and keeps the list to give it back) */
int cvfmu_unit_set_text(cvfmu_unit *c, const cvfmu_variable *v, const char *x, int apply)
{
    if (!settable(c, v))
        return 0;
    x = x ? x : "";
    if (v->place == CVFMU_PLACE_TEXT) {
        if (apply)
            snprintf(c->texts[v->index], CVFMU_TEXT_LEN, "%s", x);
        return 1;
    }
    for (int k = 0; k < v->n_choices; k++)
        if (strcmp(x, v->choices[k]) == 0) {
            if (apply)
                c->values[v->index] = k;
            return 1;
        }
    cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s `%s` must be %s, got '%s'", v->role,
                   v->name, v->requirement, x);
    return 0;
}

