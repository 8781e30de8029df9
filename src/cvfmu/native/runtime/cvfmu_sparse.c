/* The sparse mass metric (cvfmu_sparse.h). */
#include "cvfmu_sparse.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_linalg.h"
#include "cvfmu_metric.h"

static void *zeroed(size_t count, size_t size)
{
    return calloc(count ? count : 1, size);
}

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

/* the size of block b */
static inline int block_size(const cvfmu_pattern *md, int b)
{
    return md->block_ptr[b + 1] - md->block_ptr[b];
}

cvfmu_status cvfmu_sparse_alloc(cvfmu_sparse_metric *sm, const cvfmu_pattern *md)
{
    memset(sm, 0, sizeof *sm);
    sm->pt = md;
    int n = md->n, m = md->m, nb = md->n_blocks;
    sm->n = n;
    sm->m = m;
    sm->nnz_M = md->M_rowptr[n];
    sm->nnz_G = md->G_rowptr[m];
    int *block_of = zeroed((size_t)n, sizeof(int));
    sm->pos_of = zeroed((size_t)n, sizeof(int));
    sm->Rb_off = zeroed((size_t)nb + 1, sizeof(int));
    sm->M_slot = zeroed((size_t)sm->nnz_M, sizeof(int));
    sm->Bp = zeroed((size_t)m + 1, sizeof(int));
    sm->Bseg_p = zeroed((size_t)m + 1, sizeof(int));
    sm->G_slot = zeroed((size_t)sm->nnz_G, sizeof(int));
    sm->flag = zeroed((size_t)(m > nb ? m : nb), sizeof(int));
    if (!block_of || !sm->pos_of || !sm->Rb_off || !sm->M_slot || !sm->Bp || !sm->Bseg_p
        || !sm->G_slot || !sm->flag) {
        free(block_of);
        return CVFMU_ERROR;
    }
    for (int b = 0; b < nb; ++b) {
        int size = block_size(md, b);
        sm->Rb_off[b + 1] = sm->Rb_off[b] + size * size;
        for (int k = md->block_ptr[b]; k < md->block_ptr[b + 1]; ++k) {
            block_of[md->block_coords[k]] = b;
            sm->pos_of[md->block_coords[k]] = k;
        }
    }
    for (int i = 0; i < n; ++i)  /* M(i, j) at row-major (i, j) of its block */
        for (int p = md->M_rowptr[i]; p < md->M_rowptr[i + 1]; ++p) {
            int j = md->M_cols[p], b = block_of[i], base = md->block_ptr[b];
            sm->M_slot[p] = sm->Rb_off[b] + (sm->pos_of[i] - base) * block_size(md, b)
                            + (sm->pos_of[j] - base);
        }
    /* the blocks of each row of G: a bucket per row, marked by flag */
    for (int b = 0; b < nb; ++b)
        sm->flag[b] = -1;
    int segments = 0;
    for (int j = 0; j < m; ++j)
        for (int p = md->G_rowptr[j]; p < md->G_rowptr[j + 1]; ++p) {
            int b = block_of[md->G_cols[p]];
            if (sm->flag[b] != j) {
                sm->flag[b] = j;
                ++segments;
            }
        }
    sm->Bseg = zeroed((size_t)segments, sizeof(int));
    if (!sm->Bseg) {
        free(block_of);
        return CVFMU_ERROR;
    }
    for (int b = 0; b < nb; ++b)
        sm->flag[b] = -1;
    for (int j = 0; j < m; ++j) {
        int start = sm->Bseg_p[j], count = 0;
        for (int p = md->G_rowptr[j]; p < md->G_rowptr[j + 1]; ++p) {
            int b = block_of[md->G_cols[p]];
            if (sm->flag[b] != j) {
                sm->flag[b] = j;
                /* insertion: the row's blocks ascending */
                int k = start + count++;
                while (k > start && sm->Bseg[k - 1] > b) {
                    sm->Bseg[k] = sm->Bseg[k - 1];
                    --k;
                }
                sm->Bseg[k] = b;
            }
        }
        sm->Bseg_p[j + 1] = start + count;
        int width = 0;
        for (int k = start; k < start + count; ++k)
            width += block_size(md, sm->Bseg[k]);
        sm->Bp[j + 1] = sm->Bp[j] + width;
        for (int p = md->G_rowptr[j]; p < md->G_rowptr[j + 1]; ++p) {
            int c = md->G_cols[p], b = block_of[c], offset = sm->Bp[j];
            for (int k = start; sm->Bseg[k] != b; ++k)
                offset += block_size(md, sm->Bseg[k]);
            sm->G_slot[p] = offset + sm->pos_of[c] - md->block_ptr[b];
        }
    }
    free(block_of);
    sm->nnz_B = sm->Bp[m];
    /* the symbolic factorization of W: elimination tree and column counts of L */
    sm->parent = zeroed((size_t)m, sizeof(int));
    sm->Lnz = zeroed((size_t)m, sizeof(int));
    sm->Lp = zeroed((size_t)m + 1, sizeof(int));
    if (!sm->parent || !sm->Lnz || !sm->Lp)
        return CVFMU_ERROR;
    for (int k = 0; k < m; ++k) {
        sm->parent[k] = -1;
        sm->flag[k] = k;
        for (int p = md->W_colptr[k]; p < md->W_colptr[k + 1]; ++p)
            for (int i = md->W_rows[p]; i < k && sm->flag[i] != k; i = sm->parent[i]) {
                if (sm->parent[i] == -1)
                    sm->parent[i] = k;
                sm->Lnz[i]++;
                sm->flag[i] = k;
            }
    }
    for (int k = 0; k < m; ++k)
        sm->Lp[k + 1] = sm->Lp[k] + sm->Lnz[k];
    sm->nnz_L = sm->Lp[m];
    double **values[] = {&sm->Mx, &sm->Gx, &sm->Rb, &sm->Bx, &sm->Wx, &sm->Lx, &sm->D,
                         &sm->y, &sm->work_m, &sm->work_n};
    size_t counts[] = {(size_t)sm->nnz_M, (size_t)sm->nnz_G, (size_t)sm->Rb_off[nb], (size_t)sm->nnz_B,
                       (size_t)md->W_colptr[m], (size_t)sm->nnz_L, (size_t)m, (size_t)m,
                       (size_t)m, (size_t)n};
    cvfmu_status status = CVFMU_OK;
    for (size_t i = 0; i < sizeof values / sizeof values[0]; ++i)
        if (!(*values[i] = zeroed(counts[i], sizeof(double))))
            status = CVFMU_ERROR;
    /* the terms of each entry of W, value by value: the pairs of positions in B of the
     * blocks both rows touch, so that assembling W is one sum of products per entry
     * (counted in the first pass, written in the second) */
    int nnz_W = md->W_colptr[m], pairs = 0;
    sm->Wpair_p = zeroed((size_t)nnz_W + 1, sizeof(int));
    for (int pass = 0; pass < 2 && sm->Wpair_p; ++pass) {
        pairs = 0;
        for (int k = 0; k < m; ++k)
            for (int p = md->W_colptr[k]; p < md->W_colptr[k + 1]; ++p) {
                int i = md->W_order[md->W_rows[p]], j = md->W_order[k];
                int a = sm->Bseg_p[i], c = sm->Bseg_p[j], x = sm->Bp[i], y = sm->Bp[j];
                while (a < sm->Bseg_p[i + 1] && c < sm->Bseg_p[j + 1]) {
                    int ba = sm->Bseg[a], bc = sm->Bseg[c];
                    if (ba == bc)
                        for (int l = 0; l < block_size(md, ba); ++l, ++pairs)
                            if (pass) {
                                sm->Wpair[2 * pairs] = x + l;
                                sm->Wpair[2 * pairs + 1] = y + l;
                            }
                    if (ba <= bc) {
                        x += block_size(md, ba);
                        ++a;
                    }
                    if (bc <= ba) {
                        y += block_size(md, bc);
                        ++c;
                    }
                }
                if (pass)
                    sm->Wpair_p[p + 1] = pairs;
            }
        if (!pass && !(sm->Wpair = zeroed(2 * (size_t)pairs, sizeof(int))))
            status = CVFMU_ERROR;
        if (!pass && status != CVFMU_OK)
            break;
    }
    if (!sm->Wpair_p)
        status = CVFMU_ERROR;
    sm->Li = zeroed((size_t)sm->nnz_L, sizeof(int));
    sm->stack = zeroed((size_t)m, sizeof(int));
    sm->dropped = zeroed((size_t)m, sizeof(char));
    sm->reach_p = zeroed((size_t)m + 1, sizeof(int));
    sm->reach = zeroed((size_t)sm->nnz_L, sizeof(int));
    sm->slot = zeroed((size_t)sm->nnz_L, sizeof(int));
    sm->Bcol = zeroed((size_t)sm->nnz_B, sizeof(int));
    if (status != CVFMU_OK || !sm->Li || !sm->stack || !sm->dropped || !sm->reach_p
        || !sm->reach || !sm->slot || !sm->Bcol)
        return CVFMU_ERROR;
    for (int j = 0; j < m; ++j) {
        int e = sm->Bp[j];
        for (int k = sm->Bseg_p[j]; k < sm->Bseg_p[j + 1]; ++k)
            for (int c = md->block_ptr[sm->Bseg[k]]; c < md->block_ptr[sm->Bseg[k] + 1]; ++c)
                sm->Bcol[e++] = c;
    }
    /* the reach of each row of L along the elimination tree, in the order of a depth-first
     * walk from W's entries (the numeric factorization then only follows the list) */
    int count = 0;
    for (int i = 0; i < m; ++i) {
        sm->flag[i] = -1;
        sm->Lnz[i] = 0;
    }
    for (int k = 0; k < m; ++k) {
        int top = m;
        sm->flag[k] = k;
        for (int p = md->W_colptr[k]; p < md->W_colptr[k + 1]; ++p) {
            int i = md->W_rows[p], len = 0;
            if (i == k)
                continue;
            for (; sm->flag[i] != k; i = sm->parent[i]) {
                sm->stack[len++] = i;
                sm->flag[i] = k;
            }
            while (len > 0)
                sm->stack[--top] = sm->stack[--len];
        }
        for (; top < m; ++top) {
            int i = sm->stack[top], end = sm->Lp[i] + sm->Lnz[i]++;
            sm->reach[count] = i;
            sm->slot[count++] = end;
            sm->Li[end] = k;
        }
        sm->reach_p[k + 1] = count;
    }
    /* the tree, the column counts and the walk's work arrays served the set-up only: the
     * factorization reads the reach */
    void *scratch[] = {sm->parent, sm->Lnz, sm->flag, sm->stack};
    for (size_t i = 0; i < sizeof scratch / sizeof scratch[0]; ++i)
        free(scratch[i]);
    sm->parent = sm->Lnz = sm->flag = sm->stack = NULL;
    return status;
}

void cvfmu_sparse_free(cvfmu_sparse_metric *sm)
{
    void *all[] = {sm->Mx, sm->Gx, sm->Rb, sm->Bx, sm->Wx, sm->Lx, sm->D, sm->y,
                   sm->work_m, sm->work_n, sm->Rb_off, sm->M_slot, sm->pos_of, sm->Bp,
                   sm->Bseg_p, sm->Bseg, sm->G_slot, sm->parent, sm->Lp, sm->Lnz, sm->Li,
                   sm->flag, sm->stack, sm->dropped, sm->reach_p, sm->reach, sm->slot,
                   sm->Bcol, sm->Wpair_p, sm->Wpair};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; ++i)
        free(all[i]);
    memset(sm, 0, sizeof *sm);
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
        if (!chol(block_size(md, b), sm->Rb + sm->Rb_off[b]))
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
            int b = sm->Bseg[k], size = block_size(md, b);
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
        int size = block_size(md, b);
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
            trsv(block_size(md, b), sm->Rb + sm->Rb_off[b], v + md->block_ptr[b]);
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
