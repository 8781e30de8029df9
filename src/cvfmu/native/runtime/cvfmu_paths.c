/* The two paths of the mass metric (cvfmu_metric_ops in cvfmu_sim_internal.h): where the
 * model's M, G and A go and which metric reads them. Dense: the matrices of cvfmu_model and
 * the metric of cvfmu_metric.h; sparse: their nonzeros and the metric of cvfmu_sparse.h.
 * Each operation does what its Python twin does, in the same order. C99, libm only.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_carve.h"
#include "cvfmu_sim_internal.h"
#include "cvfmu_vector.h"

static cvfmu_status not_positive_definite(cvfmu_sim *s)
{
    cvfmu_set_error(s, "mass matrix M is not positive definite");
    return CVFMU_ERROR;
}

/* -- dense: M (n x n), G (m x n) and A (nq x n) as row-major matrices */

static cvfmu_status dense_alloc(cvfmu_sim *s)
{
    return cvfmu_metric_alloc(&s->metric, s->n, s->m > s->nh ? s->m : s->nh);
}

static void dense_free(cvfmu_sim *s) { cvfmu_metric_free(&s->metric); }

static void dense_evaluate_mass(cvfmu_sim *s, double t, const double *q)
{
    s->model->mass_matrix(t, q, s->w, s->p, s->M);
}

static void dense_evaluate_constraints(cvfmu_sim *s, double t, const double *q)
{
    s->model->constraints(t, q, s->w, s->p, s->G, s->g);
}

static cvfmu_status dense_factor(cvfmu_sim *s, int rows, int cluster)
{
    (void)cluster;  /* the dense least squares decides the rank once, by rcond */
    if (cvfmu_metric_factor(&s->metric, s->M, s->G, rows) != CVFMU_OK)
        return not_positive_definite(s);
    return CVFMU_OK;
}

static void dense_solve(cvfmu_sim *s, const double *f, double *out)
{
    cvfmu_metric_solve(&s->metric, f, out);
}

static void dense_correction(cvfmu_sim *s, const double *r, double *out)
{
    cvfmu_metric_correction(&s->metric, r, out);
}

static void dense_G_times(cvfmu_sim *s, const double *x, double *out)
{
    cvfmu_matvec(s->m, s->n, s->G, x, out);
}

/* x^T M y as (x^T M) y, the reference's order */
static double dense_M_form(cvfmu_sim *s, const double *x, const double *y)
{
    int n = s->n;
    double e = 0.0;
    for (int j = 0; j < n; ++j) {
        double acc = 0.0;
        for (int i = 0; i < n; ++i)
            acc += x[i] * s->M[i * n + j];
        e += acc * y[j];
    }
    return e;
}

static int dense_lost_rank(cvfmu_sim *s) { return s->metric.lost_rank; }

static void dense_evaluate_speed_map(cvfmu_sim *s, double t, const double *q)
{
    if (s->model->speed_map)
        s->model->speed_map(t, q, s->w, s->p, s->A_map);
}

static void dense_evaluate_holonomic(cvfmu_sim *s, double t, const double *q)
{
    s->model->holonomic(t, q, s->w, s->p, s->Phi, s->Phi_q);
}

/* G_h = Phi_q A (or Phi_q where q' = u) from the Phi_q of evaluate_holonomic */
static void dense_holonomic_rows(cvfmu_sim *s, double t, const double *q)
{
    (void)t;
    (void)q;
    int nq = s->nq, n = s->n, nh = s->nh;
    if (!s->model->speed_map) {
        memcpy(s->G, s->Phi_q, sizeof(double) * (size_t)(nh * n));
        return;
    }
    for (int i = 0; i < nh; ++i)
        for (int j = 0; j < n; ++j) {
            double acc = 0.0;
            for (int k = 0; k < nq; ++k)  /* dgemm: fused, in order */
                acc = fma(s->Phi_q[i * nq + k], s->A_map[k * n + j], acc);
            s->G[i * n + j] = acc;
        }
}

static void dense_move_coordinates(cvfmu_sim *s, const double *dx, double *q)
{
    int nq = s->nq;
    const double *step = dx;
    if (s->model->speed_map) {
        cvfmu_matvec(nq, s->n, s->A_map, dx, s->q_correction);
        step = s->q_correction;
    }
    for (int i = 0; i < nq; ++i)
        q[i] = q[i] - step[i];
}

/* a few coordinates of joint size: Phi's rounding is that of numbers near 1 */
static double dense_rounding_scale(const cvfmu_sim *s, const double *q)
{
    (void)s;
    (void)q;
    return 1.0;
}

static const cvfmu_metric_ops DENSE = {
    "dense", dense_alloc, dense_free, dense_evaluate_mass, dense_evaluate_constraints,
    dense_factor, dense_solve, dense_correction, dense_G_times, dense_M_form,
    dense_lost_rank, dense_evaluate_speed_map, dense_evaluate_holonomic,
    dense_holonomic_rows, dense_move_coordinates, dense_rounding_scale,
    cvfmu_violation_dense, cvfmu_dependent_speeds_dense, cvfmu_mass_eigenvalues_dense,
};

/* -- sparse: the nonzeros of M and G (in sparse_metric) and of A (A_values) */

static void speed_map_layout(void *target, const void *sizes, cvfmu_carver *c)
{
    cvfmu_sim *s = target;
    (void)sizes;
    CVFMU_TAKE(c, s->A_values, s->model->A_rowptr[s->model->nq]);  /* nnz(A) */
}

static cvfmu_status sparse_alloc(cvfmu_sim *s)
{
    const cvfmu_model *md = s->model;
    if (cvfmu_sparse_alloc(&s->sparse_metric, md->metric_pattern) != CVFMU_OK
        || cvfmu_sparse_alloc(&s->sparse_violation, md->violation_pattern) != CVFMU_OK)
        return CVFMU_ERROR;
    if (!cvfmu_alloc_layout(speed_map_layout, s, NULL))
        return CVFMU_ERROR;
    for (int i = 0; i < s->m; ++i)  /* the identity, as the violation's metric */
        s->sparse_violation.Mx[i] = 1.0;
    return CVFMU_OK;
}

static void sparse_free(cvfmu_sim *s)
{
    cvfmu_sparse_free(&s->sparse_metric);
    cvfmu_sparse_free(&s->sparse_violation);
    free(s->A_values);
    s->A_values = NULL;
}

static void sparse_evaluate_mass(cvfmu_sim *s, double t, const double *q)
{
    s->model->mass_values(t, q, s->w, s->p, s->sparse_metric.Mx);
}

static void sparse_evaluate_constraints(cvfmu_sim *s, double t, const double *q)
{
    s->model->constraint_values(t, q, s->w, s->p, s->sparse_metric.Gx, s->g);
}

static cvfmu_status sparse_factor(cvfmu_sim *s, int rows, int cluster)
{
    if (cvfmu_sparse_factor(&s->sparse_metric, rows, cluster) != CVFMU_OK)
        return not_positive_definite(s);
    return CVFMU_OK;
}

static void sparse_solve(cvfmu_sim *s, const double *f, double *out)
{
    cvfmu_sparse_solve(&s->sparse_metric, f, out);
}

static void sparse_correction(cvfmu_sim *s, const double *r, double *out)
{
    cvfmu_sparse_correction(&s->sparse_metric, r, out);
}

static void sparse_G_times(cvfmu_sim *s, const double *x, double *out)
{
    cvfmu_sparse_G_times(&s->sparse_metric, s->m, x, out);
}

static double sparse_M_form(cvfmu_sim *s, const double *x, const double *y)
{
    return cvfmu_sparse_M_form(&s->sparse_metric, x, y);
}

/* the rows an imposition's factorization left out are those it had to; the directions lost
 * are those the accelerations leave out: the nearly dependent rows, together */
static int sparse_lost_rank(cvfmu_sim *s)
{
    cvfmu_sparse_metric *sm = &s->sparse_metric;
    if (sm->lost_rank > 0)
        cvfmu_sparse_factor(sm, sm->rows, 1);
    return sm->lost_rank;
}

static void sparse_evaluate_speed_map(cvfmu_sim *s, double t, const double *q)
{
    s->model->speed_map_values(t, q, s->w, s->p, s->A_values);
}

static void sparse_evaluate_holonomic(cvfmu_sim *s, double t, const double *q)
{
    s->model->residual_values(t, q, s->w, s->p, s->Phi);
}

/* G_h = Phi_q A is the holonomic rows of G (the derivation's) */
static void sparse_holonomic_rows(cvfmu_sim *s, double t, const double *q)
{
    sparse_evaluate_constraints(s, t, q);
}

static void sparse_move_coordinates(cvfmu_sim *s, const double *dx, double *q)
{
    const cvfmu_model *md = s->model;
    for (int i = 0; i < s->nq; ++i) {
        double acc = 0.0;
        for (int p = md->A_rowptr[i]; p < md->A_rowptr[i + 1]; ++p)
            acc = fma(s->A_values[p], dx[md->A_cols[p]], acc);
        q[i] = q[i] - acc;
    }
}

/* Newton stalls at the rounding of Phi, which grows with the coordinates (a chain of tens of
 * metres) and, at a singular position, with the rows left out */
static double sparse_rounding_scale(const cvfmu_sim *s, const double *q)
{
    double size = cvfmu_max_abs(q, s->nq);
    return size > 1.0 ? size : 1.0;
}

static const cvfmu_metric_ops SPARSE = {
    "sparse", sparse_alloc, sparse_free, sparse_evaluate_mass, sparse_evaluate_constraints,
    sparse_factor, sparse_solve, sparse_correction, sparse_G_times, sparse_M_form,
    sparse_lost_rank, sparse_evaluate_speed_map, sparse_evaluate_holonomic,
    sparse_holonomic_rows, sparse_move_coordinates, sparse_rounding_scale,
    cvfmu_violation_sparse, cvfmu_dependent_speeds_sparse, cvfmu_mass_eigenvalues_blocks,
};

const cvfmu_metric_ops *cvfmu_metric_path_of(const cvfmu_model *model)
{
    return model->sparse ? &SPARSE : &DENSE;
}
