/* The mass metric of one configuration (cvfmu.methods.MassMetric): the Cholesky factor of M,
 * W = G M^-1 G^T and the impulsive correction M^-1 G^T (G M^-1 G^T)^+ r, by the gain where W
 * is well conditioned and by rank-revealing least squares where it is not (redundant rows,
 * a singular position), never NaN. C99, libm only; nothing allocates after cvfmu_metric_alloc.
 */
#ifndef CVFMU_METRIC_H
#define CVFMU_METRIC_H

#include "cvfmu_sim.h"

/* the rcond below which a direction of the constraints counts as lost (methods.RANK_CUTOFF) */
#define CVFMU_RANK_CUTOFF 1e-4

typedef struct cvfmu_metric {
    int n, max_rows;
    double *R;           /* n x n: M = R^T R (R upper triangular) */
    double *X;           /* n x rows: M^-1 G^T */
    double *W;           /* rows x rows: G M^-1 G^T */
    double *W_chol;      /* rows x rows: its Cholesky factor */
    double *gain_t;      /* rows x n: W^-1 X^T, the gain while it is solved for */
    double *gain;        /* n x rows: M^-1 G^T W^-1 */
    double *B_t;         /* rows x n: (L^-1 G^T)^T, L = R^T, for the least squares */
    double *z;           /* n: the minimum-norm z of B^T z = r */
    double *lstsq_work;
    /* the configuration factored last */
    const double *G;     /* rows x n, the caller's (it must outlive the corrections) */
    int rows;
    int has_gain;        /* W was well conditioned: the gain is used */
    int lost_rank;       /* rows - the rank the last least-squares correction found */
    void *block;         /* the one allocation the arrays above are carved from */
} cvfmu_metric;

/* work arrays for n speeds and up to max_rows constraint rows; CVFMU_ERROR: no memory */
cvfmu_status cvfmu_metric_alloc(cvfmu_metric *metric, int n, int max_rows);
void cvfmu_metric_free(cvfmu_metric *metric);

/* MassMetric(M, G), G (rows x n). CVFMU_ERROR where M is not positive definite. */
cvfmu_status cvfmu_metric_factor(cvfmu_metric *metric, const double *M, const double *G,
                                 int rows);
/* out = M^-1 f */
void cvfmu_metric_solve(const cvfmu_metric *metric, const double *f, double *out);
/* out = M^-1 G^T (G M^-1 G^T)^+ r (rows values in r, n in out) */
void cvfmu_metric_correction(cvfmu_metric *metric, const double *r, double *out);

#endif
