/* The variables of a native FMU through FMI 2.0: the table of cvfmu_fmu.h read and
 * written by fmi2Get and fmi2Set, each value checked where it arrives (a refused one is
 * fmi2Error naming the variable, and changes nothing). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_fmi2_instance.h"

/* in the order of enum cvfmu_method; the integrators are the table of cvfmu_tableaux.h */
static const char *METHODS[CVFMU_N_METHODS] = {"none", "reimpose", "baumgarte"};

static const char *method_name(int k)
{
    return k >= 0 && k < CVFMU_N_METHODS ? METHODS[k] : NULL;
}

/* a choice's names: name(0) .. name(count - 1) */
typedef const char *(*name_fn)(int k);

static int choice(const char *value, name_fn name, int count)
{
    for (int i = 0; i < count; i++)
        if (strcmp(value, name(i)) == 0)
            return i;
    return -1;
}

/* -- the variable table */
static const cvfmu_variable *variable(instance *c, fmi2ValueReference vr, int type,
                                      const char *call)
{
    if (vr >= (fmi2ValueReference)c->fmu->n_variables) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError",
                       "%s: value reference %u is not a variable of %s "
            "(0 to %d)", call, vr, c->model->name, c->fmu->n_variables - 1);
        return NULL;
    }
    const cvfmu_variable *v = &c->fmu->variables[vr];
    if (v->type != type) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError",
                       "%s: variable %s (value reference %u) has another "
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
    cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "variable %s cannot be set %s", v->name,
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
    case CVFMU_KIND_MAX_STEPS: return c->max_steps;
    case CVFMU_KIND_MAX_STEPS_PER_SECOND: return c->max_steps_per_second;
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

/* the value's check, as its declaration says (cvfmu.engine.requirements.accepts); 0 with
 * the refusal logged in the words every cvfmu FMU uses (the variable's requirement) */
static int accept_real(instance *c, const cvfmu_variable *v, double x)
{
    int ok = isfinite(x) && (!v->positive || x > 0) && x >= v->minimum && x <= v->maximum;
    if (!ok)
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s `%s` must be %s, got %.15g",
                       v->role, v->name, v->requirement ? v->requirement : "finite", x);
    return ok;
}

/* -- get and set */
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
        const char *name = v->kind == CVFMU_KIND_METHOD ? method_name(c->method)
                         : v->kind == CVFMU_KIND_INTEGRATOR ? cvfmu_integrator_name(c->integrator)
                         : c->outputs;
        value[i] = name ? name : "";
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
        case CVFMU_KIND_MAX_STEPS: c->max_steps = x; break;
        case CVFMU_KIND_MAX_STEPS_PER_SECOND: c->max_steps_per_second = x; break;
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
    for (size_t i = 0; i < n; i++) {
        const cvfmu_variable *v = variable(c, vr[i], CVFMU_TYPE_STRING, "fmi2SetString");
        if (!v || !settable(c, v))
            return fmi2Error;
        const char *x = value[i] ? value[i] : "";
        if (v->kind == CVFMU_KIND_METHOD || v->kind == CVFMU_KIND_INTEGRATOR) {
            name_fn names = v->kind == CVFMU_KIND_METHOD ? method_name : cvfmu_integrator_name;
            int count = v->kind == CVFMU_KIND_METHOD ? CVFMU_N_METHODS
                                                     : cvfmu_integrator_count();
            int k = choice(x, names, count);
            if (k < 0) {
                cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "%s `%s` must be %s, got '%s'",
                               v->role, v->name, v->requirement, x);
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
