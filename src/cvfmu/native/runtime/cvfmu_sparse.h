/* The mass metric of a model with many bodies, at the cost of its structure (the sparse path
 * of cvfmu_metric.h, chosen when the model is printed: cvfmu_model.sparse).
 *
 * M = R^T R block by block (M's blocks: one per body in redundant coordinates), the rows of
 * B = R^-T G^T with the pattern of G widened to whole blocks, W = B^T B = G M^-1 G^T in the
 * fill-reducing ordering the pattern carries, and W = L D L^T by an up-looking sparse
 * factorization whose symbolic part (the elimination tree and the pattern of L) is done once,
 * at allocation, and whose numeric part is repeated per configuration.
 *
 * Rank: a pivot d_k <= CVFMU_RANK_CUTOFF^2 max_j W_jj (the dense path's rule, an eigenvalue
 * of W below CVFMU_RANK_CUTOFF^2 of the largest, read off the pivots, which bound the
 * eigenvalues from above) marks row k as dependent: it is
 * left out (its column of L is zero, its multiplier zero), which is the factorization of W
 * without that row. The correction M^-1 G_S^T W_SS^-1 r_S over the kept rows S is then the
 * minimum-norm correction in the mass metric that meets the kept rows exactly; where r lies
 * in the range of W (dependent rows consistent with the kept ones) it meets every row and is
 * the pseudo-inverse answer of the dense path. C99, libm; nothing allocates after alloc.
 */
#ifndef CVFMU_SPARSE_H
#define CVFMU_SPARSE_H

#include "cvfmu_model.h"
#include "cvfmu_sim.h"

typedef struct cvfmu_sparse_metric {
    const cvfmu_pattern *pt;
    int n, m, nnz_M, nnz_G, nnz_B, nnz_L;
    double *Mx, *Gx;         /* the nonzeros of M and G (in the CSR order of the pattern) */
    /* M's blocks, factored in place: R of block b at Rb + Rb_off[b] (dense, size^2) */
    int *Rb_off, *M_slot;    /* n_blocks + 1; nnz(M): where each nonzero of M goes in Rb */
    double *Rb;
    int *pos_of;             /* n: a speed's position in block order */
    /* B: row j holds the blocks row j of G touches, whole, in block order */
    int *Bp;                 /* m + 1: row j's values at Bx + Bp[j] */
    int *Bseg_p, *Bseg;      /* m + 1; the blocks of each row, ascending */
    int *G_slot;             /* nnz(G): where each nonzero of G goes in Bx */
    double *Bx;
    /* W (the table's upper-triangle pattern, in its ordering) and its factor */
    double *Wx;
    int *Wpair_p, *Wpair;    /* nnz(W) + 1; entry p of W is the sum of
                              * Bx[Wpair[2e]] Bx[Wpair[2e + 1]], e from Wpair_p[p] on */
    int *Lp, *Li;            /* L's columns (m + 1; nnz(L)), below the diagonal */
    /* the symbolic factorization, done once: row k of L holds the columns reach[reach_p[k]..]
     * in the order the up-looking solve visits them, each at Lx[slot[..]] */
    int *reach_p, *reach, *slot;
    int *Bcol;               /* nnz(B): the block-order position of each value of B */
    double *Lx, *D, *y;
    char *dropped;
    double *work_m, *work_n;
    void *block;             /* the one allocation every array above is carved from */
    int rows;                /* the constraint rows factored last (the first rows of G) */
    int lost_rank;           /* rows the last factorization left out */
} cvfmu_sparse_metric;

/* the symbolic set-up for a pattern (cvfmu_sparse_setup.c), its arrays in one allocation;
 * CVFMU_ERROR: no memory. cvfmu_sparse_free releases it (a zeroed metric too). */
cvfmu_status cvfmu_sparse_alloc(cvfmu_sparse_metric *sm, const cvfmu_pattern *pattern);
void cvfmu_sparse_free(cvfmu_sparse_metric *sm);

/* the size of block b of M */
static inline int cvfmu_block_size(const cvfmu_pattern *pt, int b)
{
    return pt->block_ptr[b + 1] - pt->block_ptr[b];
}

/* where some pivot is lost, the pivots below this share of W's largest diagonal are left out
 * too (with `cluster`): the directions a singular position takes away leave together, in
 * one jump of the accelerations, not one by one (each a jump an integrator must resolve) */
#define CVFMU_SPARSE_CLUSTER 1e-6

/* factor the metric of the nonzeros in sm->Mx and sm->Gx, for the first `rows` rows of G
 * (the holonomic ones, for the position projection). CVFMU_ERROR where M is not positive
 * definite. */
cvfmu_status cvfmu_sparse_factor(cvfmu_sparse_metric *sm, int rows, int cluster);
/* out = M^-1 f */
void cvfmu_sparse_solve(cvfmu_sparse_metric *sm, const double *f, double *out);
/* out = M^-1 G_S^T W_SS^-1 r_S (rows values in r, n in out) */
void cvfmu_sparse_correction(cvfmu_sparse_metric *sm, const double *r, double *out);
/* out = G x over the first `rows` rows */
void cvfmu_sparse_G_times(const cvfmu_sparse_metric *sm, int rows, const double *x,
                          double *out);
/* x^T M y */
double cvfmu_sparse_M_form(const cvfmu_sparse_metric *sm, const double *x, const double *y);

#endif
