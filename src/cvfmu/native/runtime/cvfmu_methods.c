/* The methods of cvfmu.methods the native runtime has, as a table of operations:
 * none (the second approach as it stands), baumgarte (Eq. 25) and reimpose (the paper's
 * removal-imposition, Eqs. 23-24, with the optional position projection); and Method.rhs,
 * the constrained accelerations every method shares. C99, libm only.
 */
#include <stdio.h>
#include <string.h>

#include "cvfmu_sim_internal.h"
#include "cvfmu_vector.h"

#define POSITION_TOL 1e-14
#define MAX_NEWTON 20

/* -- Method.rhs */

cvfmu_status cvfmu_method_rhs(cvfmu_sim *s, double t, const double *y, double *out)
{
    const cvfmu_model *md = s->model;
    int nq = s->nq, n = s->n, m = s->m;
    const double *q = y, *u = y + nq;
    const cvfmu_metric_ops *path = s->path;
    md->qdot(t, q, u, s->w, s->p, s->qdot);
    path->evaluate_mass(s, t, q);
    md->forces(t, q, u, s->w, s->p, s->on, s->f);
    if (m) {
        path->evaluate_constraints(s, t, q);
        md->gamma(t, q, u, s->w, s->p, s->gamma);
    }
    const double *target = s->method->acceleration_target(s, u, y);
    /* the nearly dependent rows leave the accelerations together (cluster) */
    if (path->factor(s, m, 1) != CVFMU_OK)
        return CVFMU_ERROR;
    /* constrained accelerations (constrained_accelerations) with one refinement pass */
    path->solve(s, s->f, s->accel_free);
    path->G_times(s, s->accel_free, s->accel_residual);
    for (int i = 0; i < m; ++i)
        s->accel_residual[i] = target[i] - s->accel_residual[i];
    path->correction(s, s->accel_residual, s->accel_correction);
    for (int i = 0; i < n; ++i)
        s->accel[i] = s->accel_free[i] + s->accel_correction[i];
    path->G_times(s, s->accel, s->accel_residual);
    for (int i = 0; i < m; ++i)
        s->accel_residual[i] = target[i] - s->accel_residual[i];
    path->correction(s, s->accel_residual, s->accel_correction);
    for (int i = 0; i < nq; ++i)
        out[i] = s->qdot[i];
    for (int i = 0; i < n; ++i)
        out[nq + i] = s->accel[i] + s->accel_correction[i];
    if (s->n_own)
        s->method->own_rate(s, u, out + nq + n);
    return CVFMU_OK;
}

/* -- none */

/* G u' = gamma (Eq. 12) */
static const double *gamma_target(cvfmu_sim *s, const double *u, const double *y)
{
    (void)u;
    (void)y;
    return s->gamma;
}

/* -- baumgarte */

static void baumgarte_configure(cvfmu_sim *s, const cvfmu_options *o)
{
    int integral = 0;
    for (int i = 0; i < s->m; ++i) {
        s->alpha[i] = o->alpha ? o->alpha[i] : 0.0;
        s->beta[i] = o->beta ? o->beta[i] : 0.0;
        if (s->beta[i] != 0.0)
            integral = 1;
    }
    s->n_own = integral ? s->m : 0;  /* the integrals of V, where some beta is nonzero */
}

/* gamma - 2 alpha (G u - g) - beta^2 int V */
static const double *baumgarte_target(cvfmu_sim *s, const double *u, const double *y)
{
    int m = s->m, own = s->nq + s->n;
    s->path->G_times(s, u, s->Gu);
    for (int i = 0; i < m; ++i) {
        s->target[i] = s->gamma[i] - 2.0 * s->alpha[i] * (s->Gu[i] - s->g[i]);
        if (s->n_own)
            s->target[i] = s->target[i] - s->beta[i] * s->beta[i] * y[own + i];
    }
    return s->target;
}

/* (int V)' = G u - g */
static void baumgarte_own_rate(cvfmu_sim *s, const double *u, double *rate)
{
    s->path->G_times(s, u, s->Gu);
    for (int i = 0; i < s->m; ++i)
        rate[i] = s->Gu[i] - s->g[i];
}

/* -- reimpose */

static void reimpose_configure(cvfmu_sim *s, const cvfmu_options *o)
{
    s->project = o->project_positions;
}

static void reimpose_reset(cvfmu_sim *s)
{
    s->energy_change = 0.0;
    s->watch_rank = !s->project && s->nh > 0;
    s->rank_lost_before = -1;
}

static void rank_note(cvfmu_sim *s, double t, int lost, int rows, int first)
{
    char text[CVFMU_NOTE_LEN];
    if (first)
        snprintf(text, sizeof text,
                 "from the first step (t = %.4g s) the constraints have rank %d with %d rows: "
                 "%d redundant (or the start is a singular position); the imposition leaves "
                 "the redundant directions out (the minimum-norm correction in the mass "
                 "metric)", t, rows - lost, rows, lost);
    else
        snprintf(text, sizeof text,
                 "at t = %.4g s the constraints lost %d of their %d ranks (a singular "
                 "position): imposing the speeds alone cannot tell the branches apart there "
                 "and takes kinetic energy out at each such crossing; set project_positions "
                 "= true to hold the positions on Phi(q) = 0", t, lost, rows);
    cvfmu_add_note(s, text);
}

/* Newton with the metric and A frozen at the step's end: q <- q - A M^-1 G_h^T (G_h M^-1
 * G_h^T)^+ Phi, G_h = Phi_q A, to max|Phi| <= tol (Reimpose.project_coordinates) */
static cvfmu_status project_coordinates(cvfmu_sim *s, double t, double *q)
{
    const cvfmu_metric_ops *path = s->path;
    int nh = s->nh;
    path->evaluate_mass(s, t, q);
    path->evaluate_speed_map(s, t, q);
    for (int it = 0; it < MAX_NEWTON; ++it) {
        path->evaluate_holonomic(s, t, q);
        if (cvfmu_max_abs(s->Phi, nh) <= POSITION_TOL)
            return CVFMU_OK;
        path->holonomic_rows(s, t, q);
        if (path->factor(s, nh, 0) != CVFMU_OK)
            return CVFMU_ERROR;
        path->correction(s, s->Phi, s->position_correction);
        path->move_coordinates(s, s->position_correction, q);
    }
    path->evaluate_holonomic(s, t, q);
    double worst = cvfmu_max_abs(s->Phi, nh);
    if (worst <= 100 * POSITION_TOL * path->rounding_scale(s, q))
        return CVFMU_OK;
    cvfmu_set_error(s, "position projection did not converge: max|Phi| = %.3e after %d Newton "
                    "steps", worst, MAX_NEWTON);
    return CVFMU_ERROR;
}

/* u_imposed <- u_imposed - M^-1 G^T (G M^-1 G^T)^+ (G u_from - g) */
static void impose_pass(cvfmu_sim *s, const double *u_from)
{
    int m = s->m, n = s->n;
    s->path->G_times(s, u_from, s->speed_residual);
    for (int i = 0; i < m; ++i)
        s->speed_residual[i] -= s->g[i];
    s->path->correction(s, s->speed_residual, s->speed_correction);
    for (int i = 0; i < n; ++i)
        s->u_imposed[i] = u_from[i] - s->speed_correction[i];
}

/* Reimpose.post_step: u jumps onto G u = g in the kinetic-energy metric (two passes) */
static cvfmu_status reimpose_post_step(cvfmu_sim *s, double t, const double *y, double *out)
{
    int nq = s->nq, n = s->n, m = s->m;
    double *q = s->q_imposed, *u1 = s->u_imposed;
    const double *u = y + nq;
    memcpy(q, y, sizeof(double) * (size_t)nq);
    if (s->project && project_coordinates(s, t, q) != CVFMU_OK)
        return CVFMU_ERROR;
    const cvfmu_metric_ops *path = s->path;
    if (m)
        path->evaluate_constraints(s, t, q);
    path->evaluate_mass(s, t, q);
    /* no more rows left out than must be (a row left out keeps its residual) */
    if (path->factor(s, m, 0) != CVFMU_OK)
        return CVFMU_ERROR;
    impose_pass(s, u);
    impose_pass(s, u1);
    if (s->watch_rank) {
        int first = s->rank_lost_before < 0, lost = path->lost_rank(s);
        if (lost > (first ? 0 : s->rank_lost_before))
            rank_note(s, t, lost, m, first);
        if (first)
            s->rank_lost_before = lost;
        else if (lost > s->rank_lost_before)
            s->watch_rank = 0;
    }
    /* KE(u) - KE(u+) as 1/2 (u - u+)^T M (u + u+): no cancellation of large terms */
    for (int i = 0; i < n; ++i) {
        s->half_jump[i] = 0.5 * (u[i] - u1[i]);
        s->accel[i] = u[i] + u1[i];  /* accel: free between two rhs, a work array here */
    }
    s->energy_change = path->M_form(s, s->half_jump, s->accel);
    memcpy(out, q, sizeof(double) * (size_t)nq);
    memcpy(out + nq, u1, sizeof(double) * (size_t)n);
    for (int i = nq + n; i < s->ny; ++i)
        out[i] = y[i];
    return CVFMU_OK;
}

/* -- the table, in the order of enum cvfmu_method */

static const cvfmu_method_ops METHODS[CVFMU_N_METHODS] = {
    /* name, configure, reset, acceleration_target, own_rate, post_step */
    {"none", NULL, NULL, gamma_target, NULL, NULL},
    {"reimpose", reimpose_configure, reimpose_reset, gamma_target, NULL, reimpose_post_step},
    {"baumgarte", baumgarte_configure, NULL, baumgarte_target, baumgarte_own_rate, NULL},
};

const cvfmu_method_ops *cvfmu_method_of(int method)
{
    return method >= 0 && method < CVFMU_N_METHODS ? &METHODS[method] : NULL;
}
