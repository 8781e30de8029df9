/* The symbolic set-up of the sparse mass metric (cvfmu_sparse.h), done once per instance:
 * small pure phases over the pattern, each writing arrays of the sizes its comment states
 * (m rows of G, n speeds, nb blocks of M; nnz(X) the nonzeros of X) and allocating nothing.
 * cvfmu_sparse_alloc measures with them on a scratch block, carves the metric's arrays from
 * one allocation, and fills them.
 */
#include "cvfmu_sparse.h"

#include <string.h>

#include "cvfmu_carve.h"

/* Rb_off (nb + 1): where block b's dense factor starts in Rb. Returns the size of Rb. */
static int block_offsets(const cvfmu_pattern *pt, int *Rb_off)
{
    Rb_off[0] = 0;
    for (int b = 0; b < pt->n_blocks; ++b) {
        int size = cvfmu_block_size(pt, b);
        Rb_off[b + 1] = Rb_off[b] + size * size;
    }
    return Rb_off[pt->n_blocks];
}

/* block_of (n): the block of each speed */
static void speed_blocks(const cvfmu_pattern *pt, int *block_of)
{
    for (int b = 0; b < pt->n_blocks; ++b)
        for (int k = pt->block_ptr[b]; k < pt->block_ptr[b + 1]; ++k)
            block_of[pt->block_coords[k]] = b;
}

/* pos_of (n): the position of each speed in block order */
static void block_order(const cvfmu_pattern *pt, int *pos_of)
{
    for (int k = 0; k < pt->n; ++k)
        pos_of[pt->block_coords[k]] = k;
}

/* M_slot (nnz(M)): where M(i, j) goes in Rb, at row-major (i, j) of its block */
static void mass_slots(const cvfmu_pattern *pt, const int *block_of, const int *pos_of,
                       const int *Rb_off, int *M_slot)
{
    for (int i = 0; i < pt->n; ++i)
        for (int p = pt->M_rowptr[i]; p < pt->M_rowptr[i + 1]; ++p) {
            int j = pt->M_cols[p], b = block_of[i], base = pt->block_ptr[b];
            M_slot[p] = Rb_off[b] + (pos_of[i] - base) * cvfmu_block_size(pt, b)
                        + (pos_of[j] - base);
        }
}

/* the blocks each row of G touches, ascending: row j's at Bseg[Bseg_p[j]..Bseg_p[j + 1]]
 * (Bseg_p: m + 1; Bseg: at most nnz(G)); row j of B holds them whole at Bx + Bp[j]
 * (Bp: m + 1). mark (nb): work. */
static void row_blocks(const cvfmu_pattern *pt, const int *block_of, int *mark, int *Bseg_p,
                       int *Bseg, int *Bp)
{
    for (int b = 0; b < pt->n_blocks; ++b)
        mark[b] = -1;
    Bseg_p[0] = Bp[0] = 0;
    for (int j = 0; j < pt->m; ++j) {
        int start = Bseg_p[j], count = 0, width = 0;
        for (int p = pt->G_rowptr[j]; p < pt->G_rowptr[j + 1]; ++p) {
            int b = block_of[pt->G_cols[p]];
            if (mark[b] == j)
                continue;
            mark[b] = j;
            int k = start + count++;  /* insertion: the row's blocks ascending */
            while (k > start && Bseg[k - 1] > b) {
                Bseg[k] = Bseg[k - 1];
                --k;
            }
            Bseg[k] = b;
        }
        Bseg_p[j + 1] = start + count;
        for (int k = start; k < start + count; ++k)
            width += cvfmu_block_size(pt, Bseg[k]);
        Bp[j + 1] = Bp[j] + width;
    }
}

/* G_slot (nnz(G)): where each nonzero of G goes in Bx */
static void constraint_slots(const cvfmu_pattern *pt, const int *block_of, const int *pos_of,
                             const int *Bseg_p, const int *Bseg, const int *Bp, int *G_slot)
{
    for (int j = 0; j < pt->m; ++j)
        for (int p = pt->G_rowptr[j]; p < pt->G_rowptr[j + 1]; ++p) {
            int c = pt->G_cols[p], b = block_of[c], offset = Bp[j];
            for (int k = Bseg_p[j]; Bseg[k] != b; ++k)
                offset += cvfmu_block_size(pt, Bseg[k]);
            G_slot[p] = offset + pos_of[c] - pt->block_ptr[b];
        }
}

/* Bcol (nnz(B)): the block-order position of each value of B */
static void B_columns(const cvfmu_pattern *pt, const int *Bseg_p, const int *Bseg,
                      const int *Bp, int *Bcol)
{
    for (int j = 0; j < pt->m; ++j) {
        int e = Bp[j];
        for (int k = Bseg_p[j]; k < Bseg_p[j + 1]; ++k)
            for (int c = pt->block_ptr[Bseg[k]]; c < pt->block_ptr[Bseg[k] + 1]; ++c)
                Bcol[e++] = c;
    }
}

/* the terms of each entry of W, value by value: the pairs of positions in B of the blocks
 * both rows touch, so that assembling W is one sum of products per entry. Entry p of W sums
 * Bx[Wpair[2e]] Bx[Wpair[2e + 1]] for e from Wpair_p[p] on (Wpair_p: nnz(W) + 1; Wpair:
 * twice the count). Returns the count of pairs; with Wpair NULL it only counts. */
static int W_pairs(const cvfmu_pattern *pt, const int *Bseg_p, const int *Bseg,
                   const int *Bp, int *Wpair_p, int *Wpair)
{
    int pairs = 0;
    if (Wpair)
        Wpair_p[0] = 0;
    for (int k = 0; k < pt->m; ++k)
        for (int p = pt->W_colptr[k]; p < pt->W_colptr[k + 1]; ++p) {
            int i = pt->W_order[pt->W_rows[p]], j = pt->W_order[k];
            int a = Bseg_p[i], c = Bseg_p[j], x = Bp[i], y = Bp[j];
            while (a < Bseg_p[i + 1] && c < Bseg_p[j + 1]) {
                int ba = Bseg[a], bc = Bseg[c];
                if (ba == bc)
                    for (int l = 0; l < cvfmu_block_size(pt, ba); ++l, ++pairs)
                        if (Wpair) {
                            Wpair[2 * pairs] = x + l;
                            Wpair[2 * pairs + 1] = y + l;
                        }
                if (ba <= bc) {
                    x += cvfmu_block_size(pt, ba);
                    ++a;
                }
                if (bc <= ba) {
                    y += cvfmu_block_size(pt, bc);
                    ++c;
                }
            }
            if (Wpair)
                Wpair_p[p + 1] = pairs;
        }
    return pairs;
}

/* the elimination tree of W's upper triangle (m columns, CSC colptr/rows): parent (m, -1 at
 * a root) and the nonzeros of each column of L below the diagonal, Lnz (m). flag (m): work.
 * Returns nnz(L). (The Python twin: cvfmu.engine.sparse_metric.elimination_tree.) */
static int elimination_tree(int m, const int *colptr, const int *rows, int *flag, int *Lnz,
                            int *parent)
{
    int total = 0;
    for (int k = 0; k < m; ++k) {
        parent[k] = -1;
        Lnz[k] = 0;
    }
    for (int k = 0; k < m; ++k) {
        flag[k] = k;
        for (int p = colptr[k]; p < colptr[k + 1]; ++p)
            for (int i = rows[p]; i < k && flag[i] != k; i = parent[i]) {
                if (parent[i] == -1)
                    parent[i] = k;
                Lnz[i]++;
                total++;
                flag[i] = k;
            }
    }
    return total;
}

/* Lp (m + 1): L's column pointers from the counts Lnz (m) */
static void column_pointers(int m, const int *Lnz, int *Lp)
{
    Lp[0] = 0;
    for (int k = 0; k < m; ++k)
        Lp[k + 1] = Lp[k] + Lnz[k];
}

/* the reach of each row k of L along the tree, in the order of a depth-first walk from W's
 * entries, so that the numeric factorization only follows the list: row k holds the columns
 * reach[reach_p[k]..reach_p[k + 1]] (reach_p: m + 1; reach: nnz(L)), each at Lx[slot[..]]
 * (slot: nnz(L)), and Li (nnz(L)) the row of each value of L. flag, stack, fill (m): work. */
static void row_reach(int m, const int *colptr, const int *rows, const int *parent,
                      const int *Lp, int *flag, int *stack, int *fill, int *reach_p,
                      int *reach, int *slot, int *Li)
{
    int count = 0;
    for (int i = 0; i < m; ++i) {
        flag[i] = -1;
        fill[i] = 0;
    }
    reach_p[0] = 0;
    for (int k = 0; k < m; ++k) {
        int top = m;
        flag[k] = k;
        for (int p = colptr[k]; p < colptr[k + 1]; ++p) {
            int i = rows[p], len = 0;
            if (i == k)
                continue;
            for (; flag[i] != k; i = parent[i]) {
                stack[len++] = i;
                flag[i] = k;
            }
            while (len > 0)
                stack[--top] = stack[--len];
        }
        for (; top < m; ++top) {
            int i = stack[top], end = Lp[i] + fill[i]++;
            reach[count] = i;
            slot[count++] = end;
            Li[end] = k;
        }
        reach_p[k + 1] = count;
    }
}

/* -- the allocations: a scratch block for the set-up, one block for the metric */

typedef struct scratch {
    int *block_of, *mark, *flag, *stack, *Lnz, *parent;  /* n; nb; m; m; m; m */
    /* while measuring: Rb_off (nb + 1) and the row blocks (m + 1; nnz(G); m + 1) */
    int *Rb_off, *Bseg_p, *Bseg, *Bp;
} scratch;

typedef struct sizes {
    int rb, segments, nnz_B, pairs, nnz_L;  /* of Rb, Bseg, B, Wpair / 2, L */
} sizes;

static void scratch_layout(void *target, const void *pattern, cvfmu_carver *c)
{
    scratch *w = target;
    const cvfmu_pattern *pt = pattern;
    int n = pt->n, m = pt->m;
    CVFMU_TAKE(c, w->block_of, n);
    CVFMU_TAKE(c, w->mark, pt->n_blocks);
    CVFMU_TAKE(c, w->flag, m);
    CVFMU_TAKE(c, w->stack, m);
    CVFMU_TAKE(c, w->Lnz, m);
    CVFMU_TAKE(c, w->parent, m);
    CVFMU_TAKE(c, w->Rb_off, pt->n_blocks + 1);
    CVFMU_TAKE(c, w->Bseg_p, m + 1);
    CVFMU_TAKE(c, w->Bseg, pt->G_rowptr[m]);  /* a row touches a block per nonzero at most */
    CVFMU_TAKE(c, w->Bp, m + 1);
}

/* the sizes of the metric's arrays that the pattern does not state; block_of, the
 * elimination tree and the counts of L stay in the scratch for fill */
static sizes measure(const cvfmu_pattern *pt, scratch *w)
{
    sizes z;
    int m = pt->m;
    z.rb = block_offsets(pt, w->Rb_off);
    speed_blocks(pt, w->block_of);
    row_blocks(pt, w->block_of, w->mark, w->Bseg_p, w->Bseg, w->Bp);
    z.segments = w->Bseg_p[m];
    z.nnz_B = w->Bp[m];
    z.pairs = W_pairs(pt, w->Bseg_p, w->Bseg, w->Bp, NULL, NULL);
    z.nnz_L = elimination_tree(m, pt->W_colptr, pt->W_rows, w->flag, w->Lnz, w->parent);
    return z;
}

static void metric_layout(void *target, const void *size_of, cvfmu_carver *c)
{
    cvfmu_sparse_metric *sm = target;
    const sizes *z = size_of;
    int n = sm->n, m = sm->m, nnz_W = sm->pt->W_colptr[m];
    CVFMU_TAKE(c, sm->Mx, sm->nnz_M);
    CVFMU_TAKE(c, sm->Gx, sm->nnz_G);
    CVFMU_TAKE(c, sm->Rb_off, sm->pt->n_blocks + 1);
    CVFMU_TAKE(c, sm->M_slot, sm->nnz_M);
    CVFMU_TAKE(c, sm->Rb, z->rb);
    CVFMU_TAKE(c, sm->pos_of, n);
    CVFMU_TAKE(c, sm->Bp, m + 1);
    CVFMU_TAKE(c, sm->Bseg_p, m + 1);
    CVFMU_TAKE(c, sm->Bseg, z->segments);
    CVFMU_TAKE(c, sm->G_slot, sm->nnz_G);
    CVFMU_TAKE(c, sm->Bx, z->nnz_B);
    CVFMU_TAKE(c, sm->Wx, nnz_W);
    CVFMU_TAKE(c, sm->Wpair_p, nnz_W + 1);
    CVFMU_TAKE(c, sm->Wpair, 2 * (size_t)z->pairs);
    CVFMU_TAKE(c, sm->Lp, m + 1);
    CVFMU_TAKE(c, sm->Li, z->nnz_L);
    CVFMU_TAKE(c, sm->reach_p, m + 1);
    CVFMU_TAKE(c, sm->reach, z->nnz_L);
    CVFMU_TAKE(c, sm->slot, z->nnz_L);
    CVFMU_TAKE(c, sm->Bcol, z->nnz_B);
    CVFMU_TAKE(c, sm->Lx, z->nnz_L);
    CVFMU_TAKE(c, sm->D, m);
    CVFMU_TAKE(c, sm->y, m);
    CVFMU_TAKE(c, sm->work_m, m);
    CVFMU_TAKE(c, sm->work_n, n);
    CVFMU_TAKE(c, sm->dropped, m);
}

/* the phases into the metric's arrays (the tree and the counts of L from measure) */
static void fill(cvfmu_sparse_metric *sm, scratch *w)
{
    const cvfmu_pattern *pt = sm->pt;
    int m = sm->m;
    block_offsets(pt, sm->Rb_off);
    block_order(pt, sm->pos_of);
    mass_slots(pt, w->block_of, sm->pos_of, sm->Rb_off, sm->M_slot);
    row_blocks(pt, w->block_of, w->mark, sm->Bseg_p, sm->Bseg, sm->Bp);
    constraint_slots(pt, w->block_of, sm->pos_of, sm->Bseg_p, sm->Bseg, sm->Bp, sm->G_slot);
    B_columns(pt, sm->Bseg_p, sm->Bseg, sm->Bp, sm->Bcol);
    W_pairs(pt, sm->Bseg_p, sm->Bseg, sm->Bp, sm->Wpair_p, sm->Wpair);
    column_pointers(m, w->Lnz, sm->Lp);
    row_reach(m, pt->W_colptr, pt->W_rows, w->parent, sm->Lp, w->flag, w->stack, w->Lnz,
              sm->reach_p, sm->reach, sm->slot, sm->Li);
}

cvfmu_status cvfmu_sparse_alloc(cvfmu_sparse_metric *sm, const cvfmu_pattern *pt)
{
    scratch w;
    memset(sm, 0, sizeof *sm);
    sm->pt = pt;
    sm->n = pt->n;
    sm->m = pt->m;
    sm->nnz_M = pt->M_rowptr[pt->n];
    sm->nnz_G = pt->G_rowptr[pt->m];
    void *work = cvfmu_alloc_layout(scratch_layout, &w, pt);
    if (!work)
        return CVFMU_ERROR;
    sizes z = measure(pt, &w);
    sm->nnz_B = z.nnz_B;
    sm->nnz_L = z.nnz_L;
    sm->block = cvfmu_alloc_layout(metric_layout, sm, &z);
    if (sm->block)
        fill(sm, &w);
    free(work);
    return sm->block ? CVFMU_OK : CVFMU_ERROR;
}

void cvfmu_sparse_free(cvfmu_sparse_metric *sm)
{
    free(sm->block);
    memset(sm, 0, sizeof *sm);
}
