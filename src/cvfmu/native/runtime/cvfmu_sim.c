/* The life cycle of one simulation (cvfmu.simulation.Simulation): the start, advance_to,
 * the inputs, the queries; with Simulation._rhs and _post_step, which the Runge-Kutta
 * engine calls back. C99, libm only.
 */
#include "cvfmu_sim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cvfmu_sim_internal.h"
#include "cvfmu_vector.h"

/* -- what the engine calls back */

/* Simulation._rhs: the method's f(t, y), counted */
cvfmu_status cvfmu_sim_rhs(void *sim, double t, const double *y, double *ydot)
{
    cvfmu_sim *s = sim;
    s->counters.n_rhs++;
    return cvfmu_method_rhs(s, t, y, ydot);
}

/* Simulation._post_step: the method's hook, then the diagnostics. *moved says whether the
 * hook gave a new state (out), which makes the integrator re-evaluate f there. */
cvfmu_status cvfmu_sim_post_step(void *sim, double t, const double *y, double *out,
                                 int *moved)
{
    cvfmu_sim *s = sim;
    const double *y_new = y;
    *moved = 0;
    if (s->method->post_step) {
        if (s->method->post_step(s, t, y, out) != CVFMU_OK)
            return CVFMU_ERROR;
        y_new = out;
        *moved = 1;
        s->counters.projection_energy += s->energy_change;
    }
    if (s->track && s->m) {
        cvfmu_violation_and_residual(s, t, y_new, y_new + s->nq, s->V_track,
                                     s->residual_track);
        double v = cvfmu_max_abs(s->V_track, s->m), r = cvfmu_max_abs(s->residual_track, s->m);
        if (v > s->counters.max_abs_V || isnan(v))
            s->counters.max_abs_V = v;
        if (r > s->counters.max_residual || isnan(r))
            s->counters.max_residual = r;
    }
    return CVFMU_OK;
}

/* -- the start */

cvfmu_status cvfmu_sim_init(cvfmu_sim *s, const double *p, const int *on, const double *q0,
                            const double *u0, const double *w0, int consistent, double t0)
{
    int nq = s->nq, n = s->n;
    s->err_msg[0] = '\0';
    s->initialized = 0;
    for (int i = 0; i < s->np; ++i)
        s->p[i] = p[i];
    for (int i = 0; i < s->ne; ++i)
        s->on[i] = on ? on[i] : 1;
    for (int i = 0; i < s->nw; ++i) {
        s->w[i] = w0 ? w0[i] : 0.0;
        if (!isfinite(s->w[i])) {
            char num[64];
            cvfmu_python_float_repr(s->w[i], num, sizeof num);
            cvfmu_set_error(s, "input %d must be finite, got %s", i, num);
            return CVFMU_ERROR;
        }
    }
    for (int i = 0; i < nq; ++i)
        s->y[i] = q0[i];
    for (int i = 0; i < n; ++i)
        s->y[nq + i] = u0[i];
    for (int i = nq + n; i < s->ny; ++i)
        s->y[i] = 0.0;
    for (int i = 0; i < nq + n; ++i)
        if (!isfinite(s->y[i])) {
            char nm[128], num[64];
            if (i < nq)
                cvfmu_name_of(s->qnames, 'q', i, nm, sizeof nm);
            else
                cvfmu_name_of(s->unames, 'u', i - nq, nm, sizeof nm);
            cvfmu_python_float_repr(s->y[i], num, sizeof num);
            cvfmu_set_error(s, "start value `%s` must be a finite number, got %s", nm, num);
            return CVFMU_ERROR;
        }
    s->consistent = consistent;
    if (consistent && cvfmu_consistent_start(s, s->y, s->y + nq) != CVFMU_OK)
        return CVFMU_ERROR;
    if (cvfmu_check_start(s, s->y) != CVFMU_OK)
        return CVFMU_ERROR;
    s->t = t0;
    s->counters = (cvfmu_counters){0};
    s->has_solver = 0;
    s->inputs_changed = 0;
    if (s->method->reset)
        s->method->reset(s);
    s->n_notes = 0;
    s->initialized = 1;
    return CVFMU_OK;
}

/* -- advance_to */

/* what an input change asks before the next step (Simulation.advance_to): the consistent
 * start again before the first step, the method's imposition after it */
static cvfmu_status take_new_inputs(cvfmu_sim *s)
{
    size_t bytes = sizeof(double) * (size_t)s->ny;
    /* Simulation._complete_start: inputs set after initialization, before the first step,
     * belong to the start */
    if (s->counters.n_steps == 0 && s->consistent) {
        if (cvfmu_consistent_start(s, s->y, s->y + s->nq) != CVFMU_OK)
            return CVFMU_ERROR;
        if (s->has_solver)
            memcpy(s->rk.y, s->y, bytes);
    }
    /* Simulation._impose_now: an input the constraints depend on (a steering angle) moved
     * the manifold at this instant; imposing here keeps the motion from depending on where
     * the integrator's first step ends; inputs set before the first step are the start's */
    if (s->counters.n_steps > 0 && s->method->post_step) {
        if (s->method->post_step(s, s->t, s->y, s->y_imposed) != CVFMU_OK)
            return CVFMU_ERROR;
        memcpy(s->y, s->y_imposed, bytes);
        if (s->has_solver)
            memcpy(s->rk.y, s->y, bytes);
        s->counters.projection_energy += s->energy_change;
    }
    return CVFMU_OK;
}

/* Simulation._solver_towards: a new integrator from (t, y) with the last step size, or the
 * one there is retargeted (its history kept; f again where the inputs changed) */
static cvfmu_status solver_towards(cvfmu_sim *s, double t_target)
{
    if (!s->has_solver) {
        if (cvfmu_rk_start(&s->rk, s->t, s->y, t_target, s->counters.h) != CVFMU_OK)
            return CVFMU_ERROR;
        s->has_solver = 1;
        return CVFMU_OK;
    }
    s->rk.t_bound = t_target;
    s->rk.finished = 0;
    if (s->inputs_changed)  /* the cached f(t, y) used the old inputs */
        return cvfmu_sim_rhs(s, s->rk.t, s->rk.y, s->rk.f);
    return CVFMU_OK;
}

/* the most accepted steps of one advance over `interval` seconds (step_bound of
 * cvfmu.engine.simulation): max_steps or max_steps_per_second * interval, whichever is more,
 * rounded down, at most 1e15 */
static double step_bound(const cvfmu_sim *s, double interval)
{
    double per_time = s->max_steps_per_second * interval;
    double bound = floor(s->max_steps > per_time ? s->max_steps : per_time);
    return bound < 1e15 ? bound : 1e15;
}

/* the integrator's steps to its bound, each counted and checked (Simulation._step); at most
 * step_bound of them (the refusal's text is work_bound_message's) */
static cvfmu_status integrate(cvfmu_sim *s, double interval)
{
    double bound = step_bound(s, interval), taken = 0.0;
    while (!s->rk.finished) {
        if (taken >= bound) {
            char steps[64], per_second[64];
            cvfmu_python_float_repr(s->max_steps, steps, sizeof steps);
            cvfmu_python_float_repr(s->max_steps_per_second, per_second, sizeof per_second);
            cvfmu_set_error(s, "step to t = %.9g s refused: %.9g integration steps did not "
                            "reach it (max_steps = %s, max_steps_per_second = %s over %.9g s); "
                            "at t = %.9g s with step size %.9g s: a stiff or runaway input, or "
                            "Baumgarte gains past the explicit integrator's limit",
                            s->rk.t_bound, bound, steps, per_second, interval, s->rk.t,
                            s->rk.h_abs);
            return CVFMU_ERROR;
        }
        taken += 1.0;
        if (s->rk.t == s->rk.t_bound) {
            s->rk.finished = 1;  /* OdeSolver.step's corner case: a step all the same */
        } else {
            cvfmu_status status = cvfmu_rk_step(&s->rk);
            if (status == CVFMU_STEP_TOO_SMALL)
                cvfmu_set_error(s, "%s failed at t = %.9g s: Required step size is less "
                                "than spacing between numbers.", s->tableau->name, s->rk.t);
            if (status != CVFMU_OK)
                return CVFMU_ERROR;
        }
        for (int i = 0; i < s->ny; ++i)
            if (!isfinite(s->rk.y[i])) {
                cvfmu_set_error(s, "non-finite state at t = %.9g s", s->rk.t);
                return CVFMU_ERROR;
            }
        s->counters.n_steps++;
        s->t = s->rk.t;
        memcpy(s->y, s->rk.y, sizeof(double) * (size_t)s->ny);
    }
    return CVFMU_OK;
}

cvfmu_status cvfmu_sim_advance_to(cvfmu_sim *s, double t_target)
{
    char a[64], b[64];
    if (!s->initialized) {
        cvfmu_set_error(s, "the simulation is not initialized");
        return CVFMU_ERROR;
    }
    if (!(t_target > s->t)) {
        if (t_target == s->t)
            return CVFMU_OK;
        cvfmu_python_float_repr(t_target, a, sizeof a);
        cvfmu_python_float_repr(s->t, b, sizeof b);
        cvfmu_set_error(s, "target time %s lies before the current time %s", a, b);
        return CVFMU_ERROR;
    }
    size_t size = cvfmu_sim_state_size(s);
    double interval = t_target - s->t;  /* the bound on the steps is taken for it */
    cvfmu_sim_get_state(s, s->saved);
    int inputs_changed = s->inputs_changed;  /* kept through a failure: the retry needs it */
    cvfmu_status status = s->inputs_changed ? take_new_inputs(s) : CVFMU_OK;
    if (status == CVFMU_OK)
        status = solver_towards(s, t_target);
    s->inputs_changed = 0;
    if (status == CVFMU_OK)
        status = integrate(s, interval);
    if (status != CVFMU_OK) {
        char why[CVFMU_ERROR_LEN];
        memcpy(why, s->err_msg, CVFMU_ERROR_LEN);
        cvfmu_sim_set_state(s, s->saved, size);
        s->inputs_changed = inputs_changed;
        memcpy(s->err_msg, why, CVFMU_ERROR_LEN);
        return CVFMU_ERROR;
    }
    s->t = s->rk.t;
    memcpy(s->y, s->rk.y, sizeof(double) * (size_t)s->ny);
    s->counters.h = s->rk.h_abs;
    return CVFMU_OK;
}

/* -- inputs and queries */

cvfmu_status cvfmu_sim_set_input(cvfmu_sim *s, int k, double value)
{
    char num[64];
    if (k < 0 || k >= s->nw) {
        cvfmu_set_error(s, "unknown input %d for %s; it has %d inputs", k,
                        s->model->name ? s->model->name : "", s->nw);
        return CVFMU_ERROR;
    }
    if (!isfinite(value)) {
        cvfmu_python_float_repr(value, num, sizeof num);
        cvfmu_set_error(s, "input %d must be finite, got %s", k, num);
        return CVFMU_ERROR;
    }
    if (value != s->w[k]) {
        s->w[k] = value;
        s->inputs_changed = 1;
    }
    return CVFMU_OK;
}

const char *cvfmu_sim_error(const cvfmu_sim *s) { return s->err_msg; }
double cvfmu_sim_time(const cvfmu_sim *s) { return s->t; }
const double *cvfmu_sim_q(const cvfmu_sim *s) { return s->y; }
const double *cvfmu_sim_u(const cvfmu_sim *s) { return s->y + s->nq; }
const double *cvfmu_sim_inputs(const cvfmu_sim *s) { return s->w; }

void cvfmu_sim_violation(cvfmu_sim *s, double *V, double *residual)
{
    double *r = residual ? residual : s->residual_query;
    cvfmu_violation_and_residual(s, s->t, s->y, s->y + s->nq, V, r);
}

void cvfmu_sim_outputs(cvfmu_sim *s, double *y)
{
    if (s->nout && s->model->outputs)
        s->model->outputs(s->t, s->y, s->y + s->nq, s->w, s->p, s->on, y);
}

void cvfmu_sim_counters(const cvfmu_sim *s, cvfmu_counters *c)
{
    *c = s->counters;
}

int cvfmu_sim_note_count(const cvfmu_sim *s) { return s->n_notes; }

const char *cvfmu_sim_note(const cvfmu_sim *s, int k)
{
    return (k >= 0 && k < s->n_notes) ? s->notes[k] : "";
}
