/* The sparse mass metric (cvfmu_sparse.h): its numeric part, per configuration (the symbolic
 * set-up is cvfmu_sparse_setup.c). */
#include "cvfmu_sparse.h"

#include <math.h>
#include <string.h>

#include "cvfmu_linalg.h"
#include "cvfmu_metric.h"

/* R^T x = b and R x = b in place for one small block (R upper triangular, size x size):
 * inline, since most blocks of a body have one to six coordinates */
static inline void trsv_t(int size, const double *r, double *x)
{
    if (size == 1) {  /* a body's coordinate with its own diagonal mass: most blocks */
        x[0] = x[0] / r[0];
        return;
    }
    for (int i = 0; i < size; ++i) {
        double acc = x[i];
        for (int k = 0; k < i; ++k)
            acc -= r[k * size + i] * x[k];
        x[i] = acc / r[i * size + i];
    }
}

static inline void trsv(int size, const double *r, double *x)
{
    if (size == 1) {
        x[0] = x[0] / r[0];
        return;
    }
    for (int i = size - 1; i >= 0; --i) {
        double acc = x[i];
        for (int k = i + 1; k < size; ++k)
            acc -= r[i * size + k] * x[k];
        x[i] = acc / r[i * size + i];
    }
}

/* A = R^T R in place for one small block (upper triangle read); 0 where A is not positive
 * definite */
static inline int chol(int size, double *a)
{
    for (int j = 0; j < size; ++j) {
        double d = a[j * size + j];
        for (int k = 0; k < j; ++k)
            d -= a[k * size + j] * a[k * size + j];
        if (!(d > 0.0))
            return 0;
        d = sqrt(d);
        a[j * size + j] = d;
        for (int i = j + 1; i < size; ++i) {
            double acc = a[j * size + i];
            for (int k = 0; k < j; ++k)
                acc -= a[k * size + j] * a[k * size + i];
            a[j * size + i] = acc / d;
        }
        for (int i = 0; i < j; ++i)
            a[j * size + i] = 0.0;
    }
    return 1;
}

/* L D L^T of W with the rows whose pivot is <= tol * (W's largest diagonal) left out */
static void factor_W(cvfmu_sparse_metric *sm, int rows, double tol)
{
    const cvfmu_pattern *md = sm->pt;
    const int *order = md->W_order;
    int m = sm->m;
    sm->lost_rank = 0;
    /* the largest diagonal of W: the scale of the rank decision */
    double scale = 0.0;
    for (int k = 0; k < m; ++k) {
        double w = sm->Wx[md->W_colptr[k + 1] - 1];
        if (w > scale)
            scale = w;
    }
    /* L D L^T, up-looking: row k of L from a sparse triangular solve over its reach */
    const int *colptr = md->W_colptr, *wrows = md->W_rows, *reach = sm->reach;
    const int *slot = sm->slot, *Lp = sm->Lp, *Li = sm->Li;
    const double *Wx = sm->Wx;
    double *y = sm->y, *Lx = sm->Lx, *D = sm->D;
    for (int k = 0; k < m; ++k) {
        double diag = 0.0;
        for (int p = colptr[k]; p < colptr[k + 1]; ++p) {
            if (wrows[p] == k)
                diag = Wx[p];
            else
                y[wrows[p]] = Wx[p];
        }
        double d = diag;
        for (int t = sm->reach_p[k]; t < sm->reach_p[k + 1]; ++t) {
            int i = reach[t], end = slot[t];
            double yi = y[i];
            y[i] = 0.0;
            for (int p = Lp[i]; p < end; ++p)
                y[Li[p]] -= Lx[p] * yi;
            double l = sm->dropped[i] ? 0.0 : yi / D[i];
            d -= l * yi;
            Lx[end] = l;
        }
        /* a pivot lost to rounding relative to its row: the row depends on those before */
        int drop = order[k] >= rows || !(d > tol * scale);
        sm->dropped[k] = (char)drop;
        sm->D[k] = drop ? 1.0 : d;
        if (drop && order[k] < rows)
            sm->lost_rank++;
    }
}

cvfmu_status cvfmu_sparse_factor(cvfmu_sparse_metric *sm, int rows, int cluster)
{
    const cvfmu_pattern *md = sm->pt;
    int m = sm->m, nb = md->n_blocks;
    /* M = R^T R per block */
    memset(sm->Rb, 0, sizeof(double) * (size_t)sm->Rb_off[nb]);
    for (int p = 0; p < sm->nnz_M; ++p)
        sm->Rb[sm->M_slot[p]] = sm->Mx[p];
    for (int b = 0; b < nb; ++b)
        if (!chol(cvfmu_block_size(md, b), sm->Rb + sm->Rb_off[b]))
            return CVFMU_ERROR;
    sm->rows = rows;
    sm->lost_rank = 0;
    if (rows == 0)
        return CVFMU_OK;
    /* the rows of B = R^-T G^T */
    memset(sm->Bx, 0, sizeof(double) * (size_t)sm->Bp[rows]);
    for (int p = 0; p < md->G_rowptr[rows]; ++p)
        sm->Bx[sm->G_slot[p]] = sm->Gx[p];
    for (int j = 0; j < rows; ++j) {
        double *x = sm->Bx + sm->Bp[j];
        for (int k = sm->Bseg_p[j]; k < sm->Bseg_p[j + 1]; ++k) {
            int b = sm->Bseg[k], size = cvfmu_block_size(md, b);
            trsv_t(size, sm->Rb + sm->Rb_off[b], x);
            x += size;
        }
    }
    /* W = B B^T on its pattern, rows past `rows` left out */
    const int *order = md->W_order, *Wpair_p = sm->Wpair_p, *Wpair = sm->Wpair;
    const double *Bx = sm->Bx;
    for (int k = 0; k < m; ++k)
        for (int p = md->W_colptr[k]; p < md->W_colptr[k + 1]; ++p) {
            int i = md->W_rows[p];
            double acc = 0.0;
            if (order[i] < rows && order[k] < rows)
                for (int e = Wpair_p[p]; e < Wpair_p[p + 1]; ++e)
                    acc += Bx[Wpair[2 * e]] * Bx[Wpair[2 * e + 1]];
            sm->Wx[p] = acc;
        }
    factor_W(sm, rows, CVFMU_RANK_CUTOFF * CVFMU_RANK_CUTOFF);
    if (sm->lost_rank > 0 && cluster)  /* rows nearly dependent: all of them out at once */
        factor_W(sm, rows, CVFMU_SPARSE_CLUSTER);
    return CVFMU_OK;
}

void cvfmu_sparse_solve(cvfmu_sparse_metric *sm, const double *f, double *out)
{
    const cvfmu_pattern *md = sm->pt;
    double *v = sm->work_n;
    for (int c = 0; c < sm->n; ++c)
        v[sm->pos_of[c]] = f[c];
    for (int b = 0; b < md->n_blocks; ++b) {
        int size = cvfmu_block_size(md, b);
        trsv_t(size, sm->Rb + sm->Rb_off[b], v + md->block_ptr[b]);
        trsv(size, sm->Rb + sm->Rb_off[b], v + md->block_ptr[b]);
    }
    for (int c = 0; c < sm->n; ++c)
        out[c] = v[sm->pos_of[c]];
}

void cvfmu_sparse_correction(cvfmu_sparse_metric *sm, const double *r, double *out)
{
    const cvfmu_pattern *md = sm->pt;
    int m = sm->m, rows = sm->rows;
    const int *order = md->W_order;
    double *x = sm->work_m, *v = sm->work_n;
    memset(v, 0, sizeof(double) * (size_t)sm->n);
    if (rows > 0) {
        for (int k = 0; k < m; ++k)
            x[k] = order[k] < rows ? r[order[k]] : 0.0;
        /* the arrays as locals, each x[j] read once: the stores into x and v cannot move
         * what they hold, which the compiler cannot know */
        const int *Lp = sm->Lp, *Li = sm->Li, *Bp = sm->Bp, *Bcol = sm->Bcol;
        const double *Lx = sm->Lx, *D = sm->D, *Bx = sm->Bx;
        for (int j = 0; j < m; ++j) {  /* L z = x */
            double xj = x[j];
            for (int p = Lp[j]; p < Lp[j + 1]; ++p)
                x[Li[p]] -= Lx[p] * xj;
        }
        for (int j = 0; j < m; ++j)
            x[j] = sm->dropped[j] ? 0.0 : x[j] / D[j];
        for (int j = m - 1; j >= 0; --j) {  /* L^T lambda = z; dropped columns of L are 0 */
            double acc = x[j];
            for (int p = Lp[j]; p < Lp[j + 1]; ++p)
                acc -= Lx[p] * x[Li[p]];
            x[j] = sm->dropped[j] ? 0.0 : acc;
        }
        for (int k = 0; k < m; ++k) {  /* v = B^T lambda, in block order */
            int j = order[k];
            double xk = x[k];
            if (j >= rows || xk == 0.0)
                continue;
            for (int e = Bp[j]; e < Bp[j + 1]; ++e)
                v[Bcol[e]] += Bx[e] * xk;
        }
        for (int b = 0; b < md->n_blocks; ++b)  /* R dx = v */
            trsv(cvfmu_block_size(md, b), sm->Rb + sm->Rb_off[b], v + md->block_ptr[b]);
    }
    for (int c = 0; c < sm->n; ++c)
        out[c] = v[sm->pos_of[c]];
}

void cvfmu_sparse_G_times(const cvfmu_sparse_metric *sm, int rows, const double *x,
                          double *out)
{
    const cvfmu_pattern *md = sm->pt;
    for (int i = 0; i < rows; ++i) {
        double acc = 0.0;
        for (int p = md->G_rowptr[i]; p < md->G_rowptr[i + 1]; ++p)
            acc += sm->Gx[p] * x[md->G_cols[p]];
        out[i] = acc;
    }
}

double cvfmu_sparse_M_form(const cvfmu_sparse_metric *sm, const double *x, const double *y)
{
    const cvfmu_pattern *md = sm->pt;
    double e = 0.0;
    for (int i = 0; i < sm->n; ++i) {
        double acc = 0.0;
        for (int p = md->M_rowptr[i]; p < md->M_rowptr[i + 1]; ++p)
            acc += sm->Mx[p] * y[md->M_cols[p]];
        e += x[i] * acc;
    }
    return e;
}
