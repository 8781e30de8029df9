/* The mass metric (cvfmu_metric.h), in the operation order of cvfmu.methods.MassMetric. */
#include "cvfmu_metric.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_carve.h"
#include "cvfmu_linalg.h"
#include "cvfmu_vector.h"

/* every work array, for n speeds and up to max_rows rows */
static void metric_layout(void *target, const void *sizes, cvfmu_carver *c)
{
    cvfmu_metric *mt = target;
    size_t n = (size_t)mt->n, rows = (size_t)mt->max_rows;
    (void)sizes;
    CVFMU_TAKE(c, mt->R, n * n);
    CVFMU_TAKE(c, mt->X, n * rows);
    CVFMU_TAKE(c, mt->W, rows * rows);
    CVFMU_TAKE(c, mt->W_chol, rows * rows);
    CVFMU_TAKE(c, mt->gain_t, rows * n);
    CVFMU_TAKE(c, mt->gain, n * rows);
    CVFMU_TAKE(c, mt->B_t, rows * n);
    CVFMU_TAKE(c, mt->z, n);
    CVFMU_TAKE(c, mt->lstsq_work, n * rows + rows * rows + rows);  /* lstsq_minnorm(rows, n) */
}

cvfmu_status cvfmu_metric_alloc(cvfmu_metric *mt, int n, int max_rows)
{
    memset(mt, 0, sizeof *mt);
    mt->n = n;
    mt->max_rows = max_rows;
    mt->block = cvfmu_alloc_layout(metric_layout, mt, NULL);
    return mt->block ? CVFMU_OK : CVFMU_ERROR;
}

void cvfmu_metric_free(cvfmu_metric *mt)
{
    free(mt->block);
    memset(mt, 0, sizeof *mt);
}

cvfmu_status cvfmu_metric_factor(cvfmu_metric *mt, const double *M, const double *G, int rows)
{
    int n = mt->n;
    memcpy(mt->R, M, sizeof(double) * (size_t)(n * n));
    if (cvfmu_chol_upper(n, mt->R) != 0)
        return CVFMU_ERROR;
    mt->G = G;
    mt->rows = rows;
    mt->has_gain = 0;
    mt->lost_rank = 0;
    if (rows == 0)
        return CVFMU_OK;
    for (int k = 0; k < n; ++k)  /* X = M^-1 G^T */
        for (int j = 0; j < rows; ++j)
            mt->X[k * rows + j] = G[j * n + k];
    cvfmu_chol_solve(n, mt->R, rows, mt->X);
    for (int i = 0; i < rows; ++i)
        for (int j = 0; j < rows; ++j) {
            double acc = 0.0;
            for (int k = 0; k < n; ++k)  /* numpy's matmul (dgemm): fused, in order */
                acc = fma(G[i * n + k], mt->X[k * rows + j], acc);
            mt->W[i * rows + j] = acc;
        }
    memcpy(mt->W_chol, mt->W, sizeof(double) * (size_t)(rows * rows));
    if (cvfmu_chol_upper(rows, mt->W_chol) != 0)
        return CVFMU_OK;
    double dmin = INFINITY, dmax = -INFINITY;
    for (int i = 0; i < rows; ++i) {
        double d = mt->W_chol[i * rows + i];
        d = d * d;
        if (d < dmin)
            dmin = d;
        if (d > dmax)
            dmax = d;
    }
    if (!(dmin > CVFMU_RANK_CUTOFF * CVFMU_RANK_CUTOFF * dmax))
        return CVFMU_OK;
    /* gain = (W^-1 X^T)^T, solved for the n columns of X^T */
    for (int i = 0; i < rows; ++i)
        for (int k = 0; k < n; ++k)
            mt->gain_t[i * n + k] = mt->X[k * rows + i];
    cvfmu_chol_solve(rows, mt->W_chol, n, mt->gain_t);
    for (int k = 0; k < n; ++k)
        for (int i = 0; i < rows; ++i)
            mt->gain[k * rows + i] = mt->gain_t[i * n + k];
    mt->has_gain = 1;
    return CVFMU_OK;
}

void cvfmu_metric_solve(const cvfmu_metric *mt, const double *f, double *out)
{
    memcpy(out, f, sizeof(double) * (size_t)mt->n);
    cvfmu_chol_solve(mt->n, mt->R, 1, out);
}

/* the gain where W is well conditioned, else the minimum-norm z of B^T z = r with
 * B = L^-1 G^T (rcond CVFMU_RANK_CUTOFF), out = L^-T z */
void cvfmu_metric_correction(cvfmu_metric *mt, const double *r, double *out)
{
    int n = mt->n, rows = mt->rows;
    if (mt->has_gain) {
        cvfmu_matvec(n, rows, mt->gain, r, out);
        return;
    }
    if (rows == 0) {
        for (int i = 0; i < n; ++i)
            out[i] = 0.0;
        return;
    }
    for (int j = 0; j < rows; ++j) {  /* row j of B^T: L^-1 applied to row j of G */
        memcpy(mt->B_t + j * n, mt->G + j * n, sizeof(double) * (size_t)n);
        cvfmu_trsv_upper_t(n, mt->R, mt->B_t + j * n);
    }
    int rank = cvfmu_lstsq_minnorm(rows, n, mt->B_t, r, CVFMU_RANK_CUTOFF, mt->z,
                                   mt->lstsq_work);
    mt->lost_rank = rows - rank;
    memcpy(out, mt->z, sizeof(double) * (size_t)n);
    cvfmu_trsv_upper(n, mt->R, out);
}
