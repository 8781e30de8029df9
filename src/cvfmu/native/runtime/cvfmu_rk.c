/* The Runge-Kutta engine of cvfmu_rk.h: scipy's RungeKutta._step_impl with the post-step
 * hook of cvfmu.engine.integrators, for any tableau of cvfmu_tableaux.h. C99, libm only.
 *
 * The arithmetic follows scipy expression by expression (stage sums in stage order, the
 * error norm as scipy's common.norm), which keeps the two equal to rounding. Where
 * scipy writes y + dy * h and Kutta-Merson y + h * dy, one expression serves both:
 * a product of two doubles does not depend on its order.
 */
#include "cvfmu_rk.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_tableaux.h"
#include "cvfmu_vector.h"

#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0

/* -- the integrators: indices into CVFMU_TABLEAUX, the one list the C side has */
const cvfmu_tableau *cvfmu_tableau_of(int integrator)
{
    return integrator >= 0 && integrator < CVFMU_N_TABLEAUX ? &CVFMU_TABLEAUX[integrator]
                                                            : NULL;
}

int cvfmu_integrator_count(void)
{
    return CVFMU_N_TABLEAUX;
}

const char *cvfmu_integrator_name(int integrator)
{
    const cvfmu_tableau *tab = cvfmu_tableau_of(integrator);
    return tab ? tab->name : NULL;
}

int cvfmu_integrator_index(const char *name)
{
    for (int k = 0; name && k < CVFMU_N_TABLEAUX; ++k)
        if (strcmp(name, CVFMU_TABLEAUX[k].name) == 0)
            return k;
    return -1;
}

void cvfmu_integrator_names(char *out, size_t size)
{
    size_t k = 0;
    if (size)
        out[0] = '\0';
    for (int i = 0; i < CVFMU_N_TABLEAUX && k < size; ++i) {
        int written = snprintf(out + k, size - k, "%s%s", i ? ", " : "",
                               CVFMU_TABLEAUX[i].name);
        k += written > 0 ? (size_t)written : size;
    }
}

/* the work arrays and their sizes, for alloc and free alike */
static size_t work_arrays(cvfmu_rk *rk, double ***ptr, size_t *count)
{
    size_t ny = (size_t)rk->ny, k = 0;
#define WORK(field, size) (ptr[k] = &rk->field, count[k] = (size), ++k)
    WORK(y, ny);
    WORK(f, ny);
    WORK(K, (size_t)(rk->tableau->stages + 1) * ny);
    WORK(stage_sum, ny);
    WORK(y_stage, ny);
    WORK(y_new, ny);
    WORK(y_hooked, ny);
    WORK(scale, ny);
    WORK(error, ny);
    WORK(error3, ny);
    WORK(scaled, ny);
    WORK(y_trial, ny);
    WORK(f_trial, ny);
#undef WORK
    return k;
}

#define N_WORK 13

cvfmu_status cvfmu_rk_alloc(cvfmu_rk *rk, const cvfmu_tableau *tableau, int ny, double rtol,
                            double atol, cvfmu_rhs_fn rhs, cvfmu_hook_fn post_step,
                            void *context)
{
    double **ptr[N_WORK];
    size_t count[N_WORK];
    memset(rk, 0, sizeof *rk);
    rk->tableau = tableau;
    rk->ny = ny;
    rk->rtol = rtol < 100 * DBL_EPSILON ? 100 * DBL_EPSILON : rtol;
    rk->atol = atol;
    rk->error_exponent = -1.0 / (tableau->error_order + 1);
    rk->rhs = rhs;
    rk->post_step = post_step;
    rk->context = context;
    size_t n = work_arrays(rk, ptr, count);
    cvfmu_status status = CVFMU_OK;
    for (size_t i = 0; i < n; ++i) {
        *ptr[i] = calloc(count[i] ? count[i] : 1, sizeof(double));
        if (!*ptr[i])
            status = CVFMU_ERROR;
    }
    return status;
}

void cvfmu_rk_free(cvfmu_rk *rk)
{
    double **ptr[N_WORK];
    size_t count[N_WORK];
    if (!rk->tableau)
        return;
    size_t n = work_arrays(rk, ptr, count);
    for (size_t i = 0; i < n; ++i) {
        free(*ptr[i]);
        *ptr[i] = NULL;
    }
}

/* scipy's select_initial_step (Hairer, Norsett & Wanner, II.4) */
static cvfmu_status select_initial_step(cvfmu_rk *rk, double *h_out)
{
    int ny = rk->ny;
    double t0 = rk->t, interval = fabs(rk->t_bound - t0);
    if (ny == 0) {
        *h_out = INFINITY;
        return CVFMU_OK;
    }
    if (interval == 0.0) {
        *h_out = 0.0;
        return CVFMU_OK;
    }
    double *scale = rk->scale, *scaled = rk->scaled;
    for (int i = 0; i < ny; ++i)
        scale[i] = rk->atol + fabs(rk->y[i]) * rk->rtol;
    for (int i = 0; i < ny; ++i)
        scaled[i] = rk->y[i] / scale[i];
    double d0 = cvfmu_rms(scaled, ny);
    for (int i = 0; i < ny; ++i)
        scaled[i] = rk->f[i] / scale[i];
    double d1 = cvfmu_rms(scaled, ny);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (interval < h0)
        h0 = interval;
    for (int i = 0; i < ny; ++i)
        rk->y_trial[i] = rk->y[i] + h0 * rk->f[i];
    if (rk->rhs(rk->context, t0 + h0, rk->y_trial, rk->f_trial) != CVFMU_OK)
        return CVFMU_ERROR;
    for (int i = 0; i < ny; ++i)
        scaled[i] = (rk->f_trial[i] - rk->f[i]) / scale[i];
    double d2 = cvfmu_rms(scaled, ny) / h0;
    double h1;
    if (d1 <= 1e-15 && d2 <= 1e-15)
        h1 = fmax(1e-6, h0 * 1e-3);
    else
        h1 = pow(0.01 / (d2 > d1 ? d2 : d1), 1.0 / (rk->tableau->error_order + 1));
    double h = 100 * h0;
    if (h1 < h)
        h = h1;
    if (interval < h)
        h = interval;
    *h_out = h;
    return CVFMU_OK;
}

cvfmu_status cvfmu_rk_start(cvfmu_rk *rk, double t0, const double *y0, double t_bound,
                            double first_step)
{
    rk->t = t0;
    rk->t_bound = t_bound;
    memcpy(rk->y, y0, sizeof(double) * (size_t)rk->ny);
    rk->finished = 0;
    if (rk->rhs(rk->context, rk->t, rk->y, rk->f) != CVFMU_OK)
        return CVFMU_ERROR;
    if (first_step > 0) {
        double room = t_bound - rk->t;
        rk->h_abs = first_step < room ? first_step : room;
        return CVFMU_OK;
    }
    return select_initial_step(rk, &rk->h_abs);
}

/* out = K[:rows]^T a, stage by stage */
static void stage_sum(const cvfmu_rk *rk, int rows, const double *a, double *out)
{
    int ny = rk->ny;
    for (int i = 0; i < ny; ++i) {
        double acc = 0.0;
        for (int j = 0; j < rows; ++j)
            acc += rk->K[j * ny + i] * a[j];
        out[i] = acc;
    }
}

/* norm(h * (K^T E) / scale) (scipy's RungeKutta, Kutta-Merson), or DOP853's
 * _estimate_error_norm where the tableau has a second estimate E3 */
static double error_norm(cvfmu_rk *rk, double h)
{
    const cvfmu_tableau *tab = rk->tableau;
    int ny = rk->ny;
    stage_sum(rk, tab->error_stages, tab->E, rk->error);
    if (!tab->E3) {
        for (int i = 0; i < ny; ++i)
            rk->error[i] = h * rk->error[i] / rk->scale[i];
        return cvfmu_rms(rk->error, ny);
    }
    stage_sum(rk, tab->error_stages, tab->E3, rk->error3);
    for (int i = 0; i < ny; ++i) {
        rk->error[i] = rk->error[i] / rk->scale[i];
        rk->error3[i] = rk->error3[i] / rk->scale[i];
    }
    double n5 = sqrt(cvfmu_dot(rk->error, rk->error, ny));
    double n3 = sqrt(cvfmu_dot(rk->error3, rk->error3, ny));
    double e5n2 = n5 * n5, e3n2 = n3 * n3;
    if (e5n2 == 0 && e3n2 == 0)
        return 0.0;
    double denom = e5n2 + 0.01 * e3n2;
    return fabs(h) * e5n2 / sqrt(denom * ny);
}

cvfmu_status cvfmu_rk_step(cvfmu_rk *rk)
{
    const cvfmu_tableau *tab = rk->tableau;
    int ny = rk->ny, st = tab->stages;
    size_t bytes = sizeof(double) * (size_t)ny;
    double t = rk->t;
    const double *y = rk->y;
    double *last_stage = rk->K + st * ny;
    double min_step = 10 * fabs(nextafter(t, INFINITY) - t);
    double h_abs = rk->h_abs;
    if (h_abs < min_step)
        h_abs = min_step;
    int rejected = 0;
    double t_new, h;
    for (;;) {
        if (h_abs < min_step)
            return CVFMU_STEP_TOO_SMALL;
        t_new = t + h_abs;
        if (t_new - rk->t_bound > 0)
            t_new = rk->t_bound;
        h = t_new - t;
        h_abs = fabs(h);
        memcpy(rk->K, rk->f, bytes);
        for (int k = 1; k < st; ++k) {
            stage_sum(rk, k, tab->A + k * st, rk->stage_sum);
            for (int i = 0; i < ny; ++i)
                rk->y_stage[i] = y[i] + h * rk->stage_sum[i];
            if (rk->rhs(rk->context, t + tab->C[k] * h, rk->y_stage, rk->K + k * ny) != CVFMU_OK)
                return CVFMU_ERROR;
        }
        stage_sum(rk, st, tab->B, rk->stage_sum);
        for (int i = 0; i < ny; ++i)
            rk->y_new[i] = y[i] + h * rk->stage_sum[i];
        if (!tab->hook_before_last_stage
            && rk->rhs(rk->context, t + h, rk->y_new, last_stage) != CVFMU_OK)
            return CVFMU_ERROR;
        for (int i = 0; i < ny; ++i) {
            double a = fabs(y[i]), b = fabs(rk->y_new[i]);
            rk->scale[i] = rk->atol + (a > b || isnan(a) ? a : b) * rk->rtol;
        }
        double en = error_norm(rk, h);
        if (en < 1) {
            double factor = en == 0 ? MAX_FACTOR : SAFETY * pow(en, rk->error_exponent);
            if (factor > MAX_FACTOR)
                factor = MAX_FACTOR;
            if (rejected && factor > 1)
                factor = 1;
            h_abs *= factor;
            break;
        }
        double shrink = SAFETY * pow(en, rk->error_exponent);
        h_abs *= shrink > MIN_FACTOR ? shrink : MIN_FACTOR;
        rejected = 1;
    }
    /* accepted: the hook at the step's end, then f there unless the last stage has it
     * (scipy's order, the state not moved: _move_state re-evaluates f where it moved) */
    int moved = 0, have_f = !tab->hook_before_last_stage;
    if (rk->post_step && rk->post_step(rk->context, t_new, rk->y_new, rk->y_hooked, &moved)
                             != CVFMU_OK)
        return CVFMU_ERROR;
    const double *y_end = moved ? rk->y_hooked : rk->y_new;
    if (have_f && !moved) {
        memcpy(rk->f, last_stage, bytes);
    } else if (rk->rhs(rk->context, t_new, y_end, rk->f) != CVFMU_OK) {
        return CVFMU_ERROR;
    }
    memcpy(rk->y, y_end, bytes);
    rk->t = t_new;
    rk->h_abs = h_abs;
    if (rk->t - rk->t_bound >= 0)
        rk->finished = 1;
    return CVFMU_OK;
}
