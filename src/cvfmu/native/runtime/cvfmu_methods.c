/* The methods of cvfmu.methods the native runtime has, as a table of operations:
 * none (the second approach as it stands), baumgarte (Eq. 25) and reimpose (the paper's
 * removal-imposition, Eqs. 23-24, with the optional position projection); and Method.rhs,
 * the constrained accelerations every method shares. C99, libm only.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cvfmu_sim_internal.h"
#include "cvfmu_vector.h"

#define POSITION_TOL 1e-14
#define MAX_NEWTON 20

cvfmu_status cvfmu_metric_of(cvfmu_sim *s, const double *M, const double *G, int rows)
{
    if (cvfmu_metric_factor(&s->metric, M, G, rows) == CVFMU_OK)
        return CVFMU_OK;
    cvfmu_set_error(s, "mass matrix M is not positive definite");
    return CVFMU_ERROR;
}

/* -- the two paths: dense (M, G, metric) or sparse (their nonzeros, sparse_metric) */

static void evaluate_mass(cvfmu_sim *s, double t, const double *q)
{
    if (s->sparse)
        s->model->mass_values(t, q, s->w, s->p, s->sparse_metric.Mx);
    else
        s->model->mass_matrix(t, q, s->w, s->p, s->M);
}

/* G and g at q (G's nonzeros on the sparse path) */
static void evaluate_constraints(cvfmu_sim *s, double t, const double *q)
{
    if (s->sparse)
        s->model->constraint_values(t, q, s->w, s->p, s->sparse_metric.Gx, s->g);
    else
        s->model->constraints(t, q, s->w, s->p, s->G, s->g);
}

/* out = G x (m rows) */
static void G_times(cvfmu_sim *s, const double *x, double *out)
{
    if (s->sparse)
        cvfmu_sparse_G_times(&s->sparse_metric, s->m, x, out);
    else
        cvfmu_matvec(s->m, s->n, s->G, x, out);
}

/* the metric of the evaluated M and the first `rows` rows of G (dense: of G_dense); on the
 * sparse path the accelerations (`cluster`) leave all nearly dependent rows out together,
 * the impositions no more rows than they must (a row left out keeps its residual) */
static cvfmu_status factor(cvfmu_sim *s, const double *G_dense, int rows, int cluster)
{
    if (!s->sparse)
        return cvfmu_metric_of(s, s->M, G_dense, rows);
    if (cvfmu_sparse_factor(&s->sparse_metric, rows, cluster) == CVFMU_OK)
        return CVFMU_OK;
    cvfmu_set_error(s, "mass matrix M is not positive definite");
    return CVFMU_ERROR;
}

static void correction(cvfmu_sim *s, const double *r, double *out)
{
    if (s->sparse)
        cvfmu_sparse_correction(&s->sparse_metric, r, out);
    else
        cvfmu_metric_correction(&s->metric, r, out);
}

static void solve(cvfmu_sim *s, const double *f, double *out)
{
    if (s->sparse)
        cvfmu_sparse_solve(&s->sparse_metric, f, out);
    else
        cvfmu_metric_solve(&s->metric, f, out);
}

static int lost_rank(const cvfmu_sim *s)
{
    return s->sparse ? s->sparse_metric.lost_rank : s->metric.lost_rank;
}

/* -- Method.rhs */

cvfmu_status cvfmu_method_rhs(cvfmu_sim *s, double t, const double *y, double *out)
{
    const cvfmu_model *md = s->model;
    int nq = s->nq, n = s->n, m = s->m;
    const double *q = y, *u = y + nq;
    md->qdot(t, q, u, s->w, s->p, s->qdot);
    evaluate_mass(s, t, q);
    md->forces(t, q, u, s->w, s->p, s->on, s->f);
    if (m) {
        evaluate_constraints(s, t, q);
        md->gamma(t, q, u, s->w, s->p, s->gamma);
    }
    const double *target = s->method->acceleration_target(s, u, y);
    if (factor(s, s->G, m, 1) != CVFMU_OK)
        return CVFMU_ERROR;
    /* constrained accelerations (constrained_accelerations) with one refinement pass */
    solve(s, s->f, s->accel_free);
    G_times(s, s->accel_free, s->accel_residual);
    for (int i = 0; i < m; ++i)
        s->accel_residual[i] = target[i] - s->accel_residual[i];
    correction(s, s->accel_residual, s->accel_correction);
    for (int i = 0; i < n; ++i)
        s->accel[i] = s->accel_free[i] + s->accel_correction[i];
    G_times(s, s->accel, s->accel_residual);
    for (int i = 0; i < m; ++i)
        s->accel_residual[i] = target[i] - s->accel_residual[i];
    correction(s, s->accel_residual, s->accel_correction);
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
    G_times(s, u, s->Gu);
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
    G_times(s, u, s->Gu);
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

/* Newton with the metric frozen at the step's end: q <- q - A M^-1 G_h^T (G_h M^-1
 * G_h^T)^+ Phi, G_h = Phi_q A, to max|Phi| <= tol (Reimpose.project_coordinates) */
static cvfmu_status project_coordinates_sparse(cvfmu_sim *s, double t, double *q);

static cvfmu_status project_coordinates(cvfmu_sim *s, double t, double *q)
{
    if (s->sparse)
        return project_coordinates_sparse(s, t, q);
    const cvfmu_model *md = s->model;
    int nq = s->nq, n = s->n, nh = s->nh;
    md->mass_matrix(t, q, s->w, s->p, s->M);
    int have_A = md->speed_map != NULL;
    if (have_A)
        md->speed_map(t, q, s->w, s->p, s->A_map);
    for (int it = 0; it < MAX_NEWTON; ++it) {
        md->holonomic(t, q, s->w, s->p, s->Phi, s->Phi_q);
        if (cvfmu_max_abs(s->Phi, nh) <= POSITION_TOL)
            return CVFMU_OK;
        const double *G_h = s->Phi_q;
        if (have_A) {
            for (int i = 0; i < nh; ++i)
                for (int j = 0; j < n; ++j) {
                    double acc = 0.0;
                    for (int k = 0; k < nq; ++k)  /* dgemm: fused, in order */
                        acc = fma(s->Phi_q[i * nq + k], s->A_map[k * n + j], acc);
                    s->G_holo[i * n + j] = acc;
                }
            G_h = s->G_holo;
        }
        if (cvfmu_metric_of(s, s->M, G_h, nh) != CVFMU_OK)
            return CVFMU_ERROR;
        cvfmu_metric_correction(&s->metric, s->Phi, s->position_correction);
        if (have_A) {
            cvfmu_matvec(nq, n, s->A_map, s->position_correction, s->q_correction);
            for (int i = 0; i < nq; ++i)
                q[i] = q[i] - s->q_correction[i];
        } else {
            for (int i = 0; i < nq; ++i)
                q[i] = q[i] - s->position_correction[i];
        }
    }
    md->holonomic(t, q, s->w, s->p, s->Phi, s->Phi_q);
    double worst = cvfmu_max_abs(s->Phi, nh);
    if (worst <= 100 * POSITION_TOL)
        return CVFMU_OK;
    cvfmu_set_error(s, "position projection did not converge: max|Phi| = %.3e after %d Newton "
                    "steps", worst, MAX_NEWTON);
    return CVFMU_ERROR;
}

/* the same Newton on the sparse path: G_h = Phi_q A is the holonomic rows of G (the
 * derivation's), here at each iterate, with M and A frozen at the step's end */
static cvfmu_status project_coordinates_sparse(cvfmu_sim *s, double t, double *q)
{
    const cvfmu_model *md = s->model;
    cvfmu_sparse_metric *sm = &s->sparse_metric;
    int nq = s->nq, nh = s->nh;
    md->mass_values(t, q, s->w, s->p, sm->Mx);
    md->speed_map_values(t, q, s->w, s->p, s->A_values);
    for (int it = 0; it < MAX_NEWTON; ++it) {
        md->residual_values(t, q, s->w, s->p, s->Phi);
        if (cvfmu_max_abs(s->Phi, nh) <= POSITION_TOL)
            return CVFMU_OK;
        md->constraint_values(t, q, s->w, s->p, sm->Gx, s->g);
        if (factor(s, NULL, nh, 0) != CVFMU_OK)
            return CVFMU_ERROR;
        cvfmu_sparse_correction(sm, s->Phi, s->position_correction);
        for (int i = 0; i < nq; ++i) {  /* q -= A dx */
            double acc = 0.0;
            for (int p = md->A_rowptr[i]; p < md->A_rowptr[i + 1]; ++p)
                acc = fma(s->A_values[p], s->position_correction[md->A_cols[p]], acc);
            q[i] = q[i] - acc;
        }
    }
    md->residual_values(t, q, s->w, s->p, s->Phi);
    double worst = cvfmu_max_abs(s->Phi, nh);
    /* Newton stalls at the rounding of Phi, which grows with the coordinates (a chain of
     * tens of metres) and, at a singular position, with the rows left out */
    double size = cvfmu_max_abs(q, nq);
    if (worst <= 100 * POSITION_TOL * (size > 1.0 ? size : 1.0))
        return CVFMU_OK;
    cvfmu_set_error(s, "position projection did not converge: max|Phi| = %.3e after %d Newton "
                    "steps", worst, MAX_NEWTON);
    return CVFMU_ERROR;
}

/* u_imposed <- u_imposed - M^-1 G^T (G M^-1 G^T)^+ (G u_from - g) */
static void impose_pass(cvfmu_sim *s, const double *u_from)
{
    int m = s->m, n = s->n;
    G_times(s, u_from, s->speed_residual);
    for (int i = 0; i < m; ++i)
        s->speed_residual[i] -= s->g[i];
    correction(s, s->speed_residual, s->speed_correction);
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
    if (m)
        evaluate_constraints(s, t, q);
    evaluate_mass(s, t, q);
    if (factor(s, s->G, m, 0) != CVFMU_OK)
        return CVFMU_ERROR;
    impose_pass(s, u);
    impose_pass(s, u1);
    if (s->watch_rank) {
        int first = s->rank_lost_before < 0, lost = lost_rank(s);
        if (s->sparse && lost > 0) {  /* the directions lost are those the accelerations
                                        * leave out: the rows nearly dependent, together */
            cvfmu_sparse_factor(&s->sparse_metric, m, 1);
            lost = lost_rank(s);
        }
        if (lost > (first ? 0 : s->rank_lost_before))
            rank_note(s, t, lost, m, first);
        if (first)
            s->rank_lost_before = lost;
        else if (lost > s->rank_lost_before)
            s->watch_rank = 0;
    }
    /* KE(u) - KE(u+) as 1/2 (u - u+)^T M (u + u+): no cancellation of large terms */
    for (int i = 0; i < n; ++i)
        s->half_jump[i] = 0.5 * (u[i] - u1[i]);
    double e = 0.0;
    for (int i = 0; s->sparse && i < n; ++i)
        s->accel[i] = u[i] + u1[i];  /* accel: free between two rhs, a work array here */
    if (s->sparse)
        e = cvfmu_sparse_M_form(&s->sparse_metric, s->half_jump, s->accel);
    for (int j = 0; !s->sparse && j < n; ++j) {
        double acc = 0.0;
        for (int i = 0; i < n; ++i)
            acc += s->half_jump[i] * s->M[i * n + j];
        e += acc * (u[j] + u1[j]);
    }
    s->energy_change = e;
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
