/* The violation measure V of Eq. 13 and the residual G u - g
 * (Mechanism.violation_and_residual). */
#include <math.h>
#include <string.h>

#include "cvfmu_linalg.h"
#include "cvfmu_sim_internal.h"
#include "cvfmu_vector.h"

void cvfmu_violation_and_residual(cvfmu_sim *s, double t, const double *q, const double *u,
                                  double *V, double *residual)
{
    if (s->m)
        s->path->violation(s, t, q, u, V, residual);
}

/* V = G_D^T (G_D G_D^T)^-1 r on G's nonzeros: G_D^-1 r, or its minimum-norm value where G_D
 * loses rank */
void cvfmu_violation_sparse(cvfmu_sim *s, double t, const double *q, const double *u,
                            double *V, double *residual)
{
    int m = s->m;
    cvfmu_sparse_metric *sv = &s->sparse_violation;
    s->model->constraint_values(t, q, s->w, s->p, s->sparse_metric.Gx, s->g);
    cvfmu_sparse_G_times(&s->sparse_metric, m, u, residual);
    for (int i = 0; i < m; ++i)
        residual[i] -= s->g[i];
    for (int p = 0; p < sv->nnz_G; ++p)
        sv->Gx[p] = s->sparse_metric.Gx[s->model->violation_G[p]];
    cvfmu_sparse_factor(sv, m, 0);
    cvfmu_sparse_correction(sv, residual, V);
}

/* V = G_D^-1 (G u - g), or its minimum-norm least-squares value where G_D is (nearly)
 * singular */
void cvfmu_violation_dense(cvfmu_sim *s, double t, const double *q, const double *u,
                           double *V, double *residual)
{
    int n = s->n, m = s->m;
    const int *dep = s->model->dependent_speeds;
    s->model->constraints(t, q, s->w, s->p, s->G, s->g);
    cvfmu_matvec(m, n, s->G, u, residual);
    for (int i = 0; i < m; ++i)
        residual[i] -= s->g[i];
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j)
            s->G_dep[i * m + j] = s->G[i * n + dep[j]];
    double gd_max = cvfmu_max_abs(s->G_dep, m * m);
    memcpy(s->G_dep_lu, s->G_dep, sizeof(double) * (size_t)(m * m));
    if (cvfmu_lu_factor(m, s->G_dep_lu, s->G_dep_piv) == 0) {
        memcpy(V, residual, sizeof(double) * (size_t)m);
        cvfmu_lu_solve(m, s->G_dep_lu, s->G_dep_piv, V);
        int finite = 1;
        for (int i = 0; i < m; ++i)
            finite &= isfinite(V[i]) != 0;
        double gain = cvfmu_max_abs(V, m) * gd_max;
        if (finite && gain * CVFMU_RANK_CUTOFF <= cvfmu_max_abs(residual, m))
            return;
    }
    cvfmu_lstsq_minnorm(m, m, s->G_dep, residual, CVFMU_RANK_CUTOFF, V, s->violation_work);
}
