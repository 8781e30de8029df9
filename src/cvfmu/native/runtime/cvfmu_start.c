/* The start of a run: the consistent start (Mechanism.consistent_start: the dependent
 * coordinates closed on Phi(q) = 0, the dependent speeds solved from G u = g) and the check
 * of the mass matrix there (GeneratedMechanism.check_start). */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cvfmu_linalg.h"
#include "cvfmu_sim_internal.h"
#include "cvfmu_vector.h"

/* "name, name, ..." of the indices idx (count) into names */
static void name_list(const char *const *names, char kind, const int *idx, int count,
                      char *out, size_t len)
{
    char nm[128];
    size_t a = 0;
    out[0] = '\0';
    for (int j = 0; j < count && a < len; ++j) {
        cvfmu_name_of(names, kind, idx[j], nm, sizeof nm);
        a += (size_t)snprintf(out + a, len - a, "%s%s", j ? ", " : "", nm);
    }
}

/* Newton's method on Phi(q) = 0 in the dependent coordinates, from the given q, damped (the
 * step halved until |Phi| falls): from a far guess a full step can overshoot the assembly it
 * should close (the Python start uses MINPACK's hybrid method, which is as robust; both then
 * polish to rounding) */
static cvfmu_status close_coordinates(cvfmu_sim *s, double *q)
{
    const cvfmu_model *md = s->model;
    int nq = s->nq, nh = s->nh;
    const int *dq = md->dependent_coordinates;
    double *trial = s->newton_q, *cand = s->newton_candidate, *best = s->newton_best;
    double *J = s->newton_J, *dx = s->newton_dx;
    memcpy(trial, q, sizeof(double) * (size_t)nq);
    md->holonomic(0.0, trial, s->w, s->p, s->Phi, s->Phi_q);
    double res = cvfmu_max_abs(s->Phi, nh), best_res = res, merit = cvfmu_norm2(s->Phi, nh);
    memcpy(best, trial, sizeof(double) * (size_t)nq);
    for (int it = 0; it < 100 && res > 0.0; ++it) {
        for (int i = 0; i < nh; ++i)
            for (int j = 0; j < nh; ++j)
                J[i * nh + j] = s->Phi_q[i * nq + dq[j]];
        if (cvfmu_lu_factor(nh, J, s->newton_piv) != 0)
            break;
        memcpy(dx, s->Phi, sizeof(double) * (size_t)nh);
        cvfmu_lu_solve(nh, J, s->newton_piv, dx);
        double lambda = 1.0, cand_merit = merit;
        for (int k = 0; k < 40; ++k, lambda *= 0.5) {
            memcpy(cand, trial, sizeof(double) * (size_t)nq);
            for (int j = 0; j < nh; ++j)
                cand[dq[j]] -= lambda * dx[j];
            md->holonomic(0.0, cand, s->w, s->p, s->Phi, s->Phi_q);
            cand_merit = cvfmu_norm2(s->Phi, nh);
            if (cand_merit < (1.0 - 0.25 * lambda) * merit || merit <= 1e-15)
                break;
        }
        memcpy(trial, cand, sizeof(double) * (size_t)nq);
        merit = cand_merit;
        res = cvfmu_max_abs(s->Phi, nh);
        if (!(res < best_res)) {
            if (best_res <= 1e-14 || it > 60)  /* converged to rounding, or stuck */
                break;
            continue;
        }
        best_res = res;
        memcpy(best, trial, sizeof(double) * (size_t)nq);
    }
    if (!(best_res <= 1e-10)) {
        char names[512], fixed[512] = "", nm[128];
        size_t b = 0;
        name_list(s->qnames, 'q', dq, nh, names, sizeof names);
        int first = 1;
        for (int i = 0; i < nq && b < sizeof fixed; ++i) {
            int dep = 0;
            for (int j = 0; j < nh; ++j)
                dep |= dq[j] == i;
            if (dep)
                continue;
            cvfmu_name_of(s->qnames, 'q', i, nm, sizeof nm);
            b += (size_t)snprintf(fixed + b, sizeof fixed - b, "%s%s = %.6g",
                                  first ? "" : ", ", nm, q[i]);
            first = 0;
        }
        cvfmu_set_error(s, "the holonomic constraints cannot be closed in %s with %s (largest "
                        "|Phi| = %.3g after Newton's method); change the start values or the "
                        "parameters", names, fixed, best_res);
        return CVFMU_ERROR;
    }
    for (int j = 0; j < nh; ++j)
        q[dq[j]] = best[dq[j]];
    return CVFMU_OK;
}

static cvfmu_status dependent_speeds_singular(cvfmu_sim *s)
{
    char names[512];
    name_list(s->unames, 'u', s->model->dependent_speeds, s->m, names, sizeof names);
    cvfmu_set_error(s, "the constraints cannot be solved for the dependent speeds %s at the "
                    "start (their columns of G are singular there); start elsewhere or "
                    "choose other dependent speeds", names);
    return CVFMU_ERROR;
}

/* the sparse path: u_D = G_D^-1 (g - G_I u_I) = G_D^-1 (g - G u) + u_D through the sparse
 * metric of (identity, G_D), whose factorization also says whether G_D has full rank (no
 * pivot of G_D G_D^T below CVFMU_RANK_CUTOFF^2 of the largest: a rank test on G_D's
 * conditioning, where the dense path asks numpy's matrix_rank) */
cvfmu_status cvfmu_dependent_speeds_sparse(cvfmu_sim *s, const double *q, double *u)
{
    const cvfmu_model *md = s->model;
    int m = s->m;
    cvfmu_sparse_metric *sv = &s->sparse_violation;
    md->constraint_values(0.0, q, s->w, s->p, s->sparse_metric.Gx, s->g);
    for (int p = 0; p < sv->nnz_G; ++p)
        sv->Gx[p] = s->sparse_metric.Gx[md->violation_G[p]];
    cvfmu_sparse_factor(sv, m, 0);
    if (sv->lost_rank)
        return CVFMU_ERROR;
    cvfmu_sparse_G_times(&s->sparse_metric, m, u, s->u_dep);
    for (int i = 0; i < m; ++i)
        s->speed_residual[i] = s->g[i] - s->u_dep[i];
    cvfmu_sparse_correction(sv, s->speed_residual, s->u_dep);
    for (int j = 0; j < m; ++j)
        u[md->dependent_speeds[j]] += s->u_dep[j];
    return CVFMU_OK;
}

/* u_D = G_D^-1 (g - G_I u_I), where G_D has full rank (numpy's matrix_rank) */
cvfmu_status cvfmu_dependent_speeds_dense(cvfmu_sim *s, const double *q, double *u)
{
    const cvfmu_model *md = s->model;
    int n = s->n, m = s->m;
    const int *du = md->dependent_speeds;
    md->constraints(0.0, q, s->w, s->p, s->G, s->g);
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j)
            s->G_dep[i * m + j] = s->G[i * n + du[j]];
    /* numpy's matrix_rank: singular values above max(s) * m * eps */
    double *sv = s->G_dep_singular;
    cvfmu_singular_values(m, m, s->G_dep, sv, s->singular_work);
    double tol = sv[0] * m * DBL_EPSILON;
    int rank = 0;
    for (int j = 0; j < m; ++j)
        rank += sv[j] > tol;
    if (rank != m)
        return CVFMU_ERROR;
    double *u_dep = s->u_dep;
    for (int i = 0; i < m; ++i) {
        double acc = 0.0;
        for (int k = 0; k < n; ++k) {
            int dep = 0;
            for (int j = 0; j < m; ++j)
                dep |= du[j] == k;
            if (!dep)
                acc += s->G[i * n + k] * u[k];
        }
        u_dep[i] = s->g[i] - acc;
    }
    memcpy(s->G_dep_lu, s->G_dep, sizeof(double) * (size_t)(m * m));
    cvfmu_lu_factor(m, s->G_dep_lu, s->G_dep_piv);
    cvfmu_lu_solve(m, s->G_dep_lu, s->G_dep_piv, u_dep);
    for (int j = 0; j < m; ++j)
        u[du[j]] = u_dep[j];
    return CVFMU_OK;
}

cvfmu_status cvfmu_consistent_start(cvfmu_sim *s, double *q, double *u)
{
    const cvfmu_model *md = s->model;
    if (s->nh && md->dependent_coordinates && close_coordinates(s, q) != CVFMU_OK)
        return CVFMU_ERROR;
    if (s->m && md->dependent_speeds && s->path->dependent_speeds(s, q, u) != CVFMU_OK)
        return dependent_speeds_singular(s);
    return CVFMU_OK;
}

void cvfmu_mass_eigenvalues_dense(cvfmu_sim *s, const double *M, double *eig)
{
    cvfmu_sym_eigenvalues(s->n, M, eig, s->eigen_work);
}

/* M's blocks one by one, then sorted ascending; the whole M where a block is not much
 * smaller than M */
void cvfmu_mass_eigenvalues_blocks(cvfmu_sim *s, const double *M, double *eig)
{
    const cvfmu_pattern *pt = s->model->metric_pattern;
    int n = s->n, biggest = 0;
    for (int b = 0; b < pt->n_blocks; ++b)
        if (pt->block_ptr[b + 1] - pt->block_ptr[b] > biggest)
            biggest = pt->block_ptr[b + 1] - pt->block_ptr[b];
    if (2 * biggest * biggest > n * n) {
        cvfmu_sym_eigenvalues(n, M, eig, s->eigen_work);
        return;
    }
    int filled = 0;
    for (int b = 0; b < pt->n_blocks; ++b) {
        int first = pt->block_ptr[b], size = pt->block_ptr[b + 1] - first;
        double *block = s->eigen_work + n * n - size * size;  /* past what eig uses */
        for (int i = 0; i < size; ++i)
            for (int j = 0; j < size; ++j)
                block[i * size + j] = M[pt->block_coords[first + i] * n
                                        + pt->block_coords[first + j]];
        cvfmu_sym_eigenvalues(size, block, eig + filled, s->eigen_work);
        filled += size;
    }
    for (int i = 1; i < n; ++i)  /* insertion sort: blocks are small, n once */
        for (int k = i; k > 0 && eig[k - 1] > eig[k]; --k) {
            double tmp = eig[k];
            eig[k] = eig[k - 1];
            eig[k - 1] = tmp;
        }
}

cvfmu_status cvfmu_check_start(cvfmu_sim *s, const double *q)
{
    int n = s->n;
    double *M = s->M;
    s->model->mass_matrix(0.0, q, s->w, s->p, M);
    double big = cvfmu_max_abs(M, n * n);
    int ok = 1;
    for (int i = 0; i < n * n; ++i)
        ok &= isfinite(M[i]) != 0;
    double atol = 1e-14 * (big > 1.0 ? big : 1.0);
    for (int i = 0; ok && i < n; ++i)
        for (int j = 0; j < n; ++j)
            if (!(fabs(M[i * n + j] - M[j * n + i]) <= atol + 1e-10 * fabs(M[j * n + i])))
                ok = 0;
    if (!ok) {
        cvfmu_set_error(s, "the mass matrix at the start is not finite and symmetric");
        return CVFMU_ERROR;
    }
    double *eig = s->mass_eigenvalues;
    s->path->mass_eigenvalues(s, M, eig);
    double top = n ? eig[n - 1] : 0.0;
    if (!(n == 0 || eig[0] > 1e-12 * (top > DBL_EPSILON ? top : DBL_EPSILON))) {
        char list[CVFMU_ERROR_LEN / 2] = "";
        size_t a = 0;
        for (int i = 0; i < n && a < sizeof list; ++i)
            a += (size_t)snprintf(list + a, sizeof list - a, "%s%.3g", i ? ", " : "", eig[i]);
        cvfmu_set_error(s, "the mass matrix is singular at the start (eigenvalues %s); every "
                        "speed needs inertia (a massless body or a speed that moves nothing?)",
                        list);
        return CVFMU_ERROR;
    }
    return CVFMU_OK;
}
