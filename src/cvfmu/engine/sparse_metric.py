"""The mass metric of a mechanism with many bodies, at the cost of its structure: the Python
runtime's sparse path, with the algorithm of the native one (native/runtime/cvfmu_sparse.c).

M = R^T R block by block (M's blocks: one per body in redundant coordinates), the rows of
B^T = G R^-1 (G's rows widened to whole blocks), W = G M^-1 G^T on its pattern in the
fill-reducing ordering found at build time, and W = L D L^T in that ordering, where a row
whose pivot d_k <= tol * max_j W_jj is left out (dropped: the factorization of W without it),
tol = RANK_CUTOFF^2; in the accelerations (``cluster``), where a row was lost, a second
factorization at CLUSTER so that nearly dependent rows leave together. The correction
M^-1 G_S^T W_SS^-1 r_S over the kept rows S is the minimum-norm correction in the mass metric
that meets them exactly; where r is consistent it meets every row (the dense pseudo-inverse's
answer).

The structure (patterns, blocks, ordering) is data the build computed
(:mod:`cvfmu.symbolic.structure`) and the generated module carries; nothing here looks at
numbers to find it. Index arrays derived from it are made once per model
(:class:`MetricStructure`); a factorization is then a handful of vectorized numpy operations
and one sparse LU. scipy.sparse's matrices are not used per call: their overhead (10-50 us an
operation at these sizes) would cost more than the arithmetic.

W's factor: scipy has no sparse LDL^T. SuperLU (:func:`scipy.sparse.linalg.splu`) factors W
as given (``permc_spec="NATURAL"``), without pivoting (``diag_pivot_thresh=0``,
``SymmetricMode``): W = L U with U = D L^T, so D is U's diagonal. SuperLU postorders the
column elimination tree, which leaves the build's ordering as it is (it is SuperLU's own
postordered one): checked once per model and after every factorization. A row to drop is
replaced by the identity and W refactored; a drop changes only the pivots of the row's
ancestors in the elimination tree, so one factorization settles every row up to the first
such ancestor that is itself to be dropped (removing rows only raises later pivots:
d_k = W_kk - w_k^T W_S^-1 w_k). A well-conditioned W takes one factorization.
"""
from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..errors import StepFailure
from .rank import RANK_CUTOFF

#: where a pivot is lost, the pivots below this share of W's largest diagonal are left out too
#: (accelerations): the directions a singular position takes away leave together, in one jump
#: of the accelerations, not one by one (native: CVFMU_SPARSE_CLUSTER)
CLUSTER = 1e-6


def elimination_tree(colptr, rows, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The elimination tree of the L D L^T of a symmetric m x m pattern given by its upper
    triangle (CSC: ``colptr``, ``rows``): the parent of each row (-1 at a root) and the
    nonzeros of each column of L below the diagonal (their sum is nnz(L)). The native twin is
    elimination_tree in native/runtime/cvfmu_sparse_setup.c (QDLDL's etree)."""
    colptr, rows = np.asarray(colptr).tolist(), np.asarray(rows).tolist()
    parent, flag, counts = [-1] * m, [-1] * m, [0] * m
    for k in range(m):
        flag[k] = k
        for i in rows[colptr[k]:colptr[k + 1]]:
            while i < k and flag[i] != k:  # up the tree from i to the first node seen at k
                if parent[i] == -1:
                    parent[i] = k
                counts[i] += 1
                flag[i] = k
                i = parent[i]
    return np.array(parent, dtype=np.intp), np.array(counts, dtype=np.intp)


class Pattern:
    """The CSR pattern (row pointers, column indices) of a rows x cols matrix."""

    def __init__(self, shape, rowptr, cols):
        self.shape = (int(shape[0]), int(shape[1]))
        self.rowptr = np.asarray(rowptr, dtype=np.intp)
        self.cols = np.asarray(cols, dtype=np.intp)
        if len(self.rowptr) != self.shape[0] + 1 or self.rowptr[-1] != len(self.cols):
            raise ValueError(f"a CSR pattern of {self.shape[0]} rows needs {self.shape[0] + 1} "
                             f"row pointers ending at its {len(self.cols)} nonzeros")
        self.row_of = np.repeat(np.arange(self.shape[0]), np.diff(self.rowptr))


class SparseMatrix:
    """A matrix as the generated code of a large model returns it: its nonzeros in the CSR
    order of a fixed :class:`Pattern`; ``metric``: the :class:`MetricStructure` whose M or G
    it is (None for A and Phi_q). Supports ``M @ x`` and ``x @ M`` for vectors x."""

    __array_ufunc__ = None  # ndarray @ SparseMatrix calls __rmatmul__, not numpy's

    def __init__(self, values, pattern: Pattern, metric: "MetricStructure | None" = None):
        self.values = np.asarray(values, dtype=float)
        self.pattern = pattern
        self.metric = metric

    @property
    def shape(self):
        return self.pattern.shape

    def __matmul__(self, x):
        p = self.pattern
        return np.bincount(p.row_of, self.values * x[p.cols], minlength=p.shape[0])

    def __rmatmul__(self, x):
        p = self.pattern
        return np.bincount(p.cols, self.values * x[p.row_of], minlength=p.shape[1])

    def tocsr(self) -> sp.csr_matrix:
        p = self.pattern
        return sp.csr_matrix((self.values, p.cols, p.rowptr), shape=p.shape)

    def toarray(self) -> np.ndarray:
        return self.tocsr().toarray()


#: W factored as given and without pivoting: its L U is its L D L^T
NO_PIVOTING = dict(permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})


class MetricStructure:
    """What a sparse mass metric of M (n x n) and G (m x n) reads, from the build's data
    (:func:`cvfmu.symbolic.codegen.structure_data`: patterns, blocks, W's ordering and its
    upper triangle in that ordering, diagonal last), with the index arrays made from it."""

    def __init__(self, data: dict):
        n, m = int(data["n"]), int(data["m"])
        self.n, self.m = n, m
        self.M = Pattern((n, n), *data["M"])
        self.G = Pattern((m, n), *data["G"])
        self.order = np.asarray(data["order"], dtype=np.intp)
        colptr, rows = (np.asarray(a, dtype=np.intp) for a in data["W"])
        blocks = [np.asarray(b, dtype=np.intp) for b in data["blocks"]]
        if sorted(np.concatenate(blocks).tolist() if blocks else []) != list(range(n)) or \
                sorted(self.order.tolist()) != list(range(m)):
            raise ValueError("a metric structure needs blocks covering the speeds once and an "
                             "ordering of the constraint rows")
        self._blocks(blocks)
        self._rows_of_B()
        self._entries_of_W(colptr, rows)
        self.parent = elimination_tree(colptr, rows, m)[0]
        self._check_ordering()

    # -- made once ------------------------------------------------------------------------------
    def _blocks(self, blocks):
        """Blocks grouped by size: per size s the speeds (count, s) and where each entry of
        the dense blocks sits among M's nonzeros (count, s, s; nnz(M) for a zero)."""
        slot = {(i, j): k for i in range(self.n) for k, j in zip(
            range(self.M.rowptr[i], self.M.rowptr[i + 1]),
            self.M.cols[self.M.rowptr[i]:self.M.rowptr[i + 1]])}
        zero = len(self.M.cols)
        self.groups = []
        for s in sorted({len(b) for b in blocks}):
            coords = np.array([b for b in blocks if len(b) == s], dtype=np.intp)
            take = np.array([[[slot.get((i, j), zero) for j in b] for i in b] for b in coords],
                            dtype=np.intp)
            self.groups.append((s, coords, take))
        self.group_of = {}
        for g, (s, coords, _) in enumerate(self.groups):
            for k, b in enumerate(coords):
                for c in b:
                    self.group_of[int(c)] = (g, k)

    def _rows_of_B(self):
        """B^T = G R^-1 row by row, each row's blocks whole: per group the segments (row j,
        block) with where their entries of G sit (count, s; nnz(G) for a zero); the flat
        values of B^T are the groups' segments in turn, at (B_row, B_col)."""
        G, zero = self.G, len(self.G.cols)
        found = [dict() for _ in self.groups]  # (row, block) -> [slots]
        for j in range(self.m):
            for p in range(G.rowptr[j], G.rowptr[j + 1]):
                g, k = self.group_of[int(G.cols[p])]
                s, coords, _ = self.groups[g]
                seg = found[g].setdefault((j, k), [zero] * s)
                seg[int(np.flatnonzero(coords[k] == G.cols[p])[0])] = p
        self.segments, B_row, B_col, self.B_at = [], [], [], {}
        offset = 0
        for g, (s, coords, _) in enumerate(self.groups):
            keys = sorted(found[g])
            rows = np.array([j for j, _ in keys], dtype=np.intp)
            block = np.array([k for _, k in keys], dtype=np.intp)
            take = np.array([found[g][key] for key in keys], dtype=np.intp).reshape(-1, s)
            self.segments.append((block, take))
            for e, (j, k) in enumerate(keys):
                self.B_at[(j, g, k)] = offset + e * s
            B_row.append(np.repeat(rows, s))
            B_col.append(coords[block].ravel())
            offset += len(keys) * s
        self.B_row = np.concatenate(B_row) if B_row else np.zeros(0, dtype=np.intp)
        self.B_col = np.concatenate(B_col) if B_col else np.zeros(0, dtype=np.intp)
        self.blocks_of_row = [[] for _ in range(self.m)]
        for (j, g, k) in self.B_at:
            self.blocks_of_row[j].append((g, k))

    def _entries_of_W(self, colptr, rows):
        """W's upper triangle (in the ordering) as sums of products of B^T's values: entry e
        is the sum of B[I] * B[J] over the pairs with E == e; and the full symmetric W in
        CSC for SuperLU, each entry's value taken from the upper one."""
        m, order = self.m, self.order
        self.W_colptr, self.W_rows = colptr, rows
        I, J, E = [], [], []
        for k in range(m):
            for e in range(colptr[k], colptr[k + 1]):
                a, b = order[rows[e]], order[k]
                shared = set(self.blocks_of_row[a]) & set(self.blocks_of_row[b])
                for g, blk in shared:
                    s = self.groups[g][0]
                    I.append(self.B_at[(a, g, blk)] + np.arange(s))
                    J.append(self.B_at[(b, g, blk)] + np.arange(s))
                    E.append(np.full(s, e))
        cat = (lambda parts: np.concatenate(parts) if parts else np.zeros(0, dtype=np.intp))
        self.W_I, self.W_J, self.W_E = cat(I), cat(J), cat(E)
        self.W_diag = colptr[1:] - 1  # the diagonal is last in each column
        if m and not np.array_equal(rows[self.W_diag], np.arange(m)):
            raise ValueError("W's pattern needs its diagonal last in each column")
        # the later of an entry's two rows (in G's order): entries past `rows` are left out
        self.W_last_row = np.maximum(order[rows], np.repeat(order, np.diff(colptr)))
        upper = sp.csc_matrix((np.arange(1.0, len(rows) + 1), rows, colptr), shape=(m, m))
        full = (upper + sp.triu(upper, 1, format="csc").T).tocsc()
        full.sort_indices()
        self.full_indptr, self.full_indices = full.indptr, full.indices
        self.full_from_upper = full.data.astype(np.intp) - 1
        self.full_col = np.repeat(np.arange(m), np.diff(full.indptr))
        self.full_diag = np.flatnonzero(self.full_indices == self.full_col)

    def _check_ordering(self):
        """SuperLU keeps the build's ordering (it is SuperLU's own, postordered): checked on a
        diagonally dominant matrix of W's pattern."""
        if not self.m:
            return
        values = np.full(len(self.W_rows), -1.0)
        values[self.W_diag] = 2.0 * np.diff(self.W_colptr) + 2.0 * self.m
        lu = self.splu(values[self.full_from_upper])
        if not (np.array_equal(lu.perm_c, np.arange(self.m))
                and np.array_equal(lu.perm_r, np.arange(self.m))):
            raise ValueError("SuperLU reorders W's pattern: the metric structure's ordering "
                             "is not the one cvfmu.symbolic.structure computes")

    def splu(self, data, size=None):
        """SuperLU of the symmetric W whose full CSC values are ``data`` (of its leading
        ``size`` rows and columns, if given)."""
        W = sp.csc_matrix((data, self.full_indices, self.full_indptr), shape=(self.m, self.m))
        if size is not None:
            W = W[:size, :size].tocsc()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sp.SparseEfficiencyWarning)
            return splu(W, **NO_PIVOTING)


class SparseMassMetric:
    """The kinetic-energy metric of sparse M and G (:class:`SparseMatrix` of one
    :class:`MetricStructure`) over G's first ``rows`` rows (all by default): ``solve`` (M^-1 f)
    and ``correction`` (M^-1 G_S^T W_SS^-1 r_S over the kept rows S), as
    :class:`cvfmu.engine.methods.MassMetric` has them; ``lost_rank``: rows left out."""

    def __init__(self, M: SparseMatrix, G: SparseMatrix, rows: int | None = None,
                 cluster: bool = False):
        st = G.metric
        if st is None or M.metric is not st or M.pattern is not st.M or G.pattern is not st.G:
            raise ValueError("a sparse mass metric needs M and G of one metric structure")
        self.st = st
        self.rows = st.m if rows is None else int(rows)
        self._factor_blocks(M.values)
        self.lost_rank = 0
        self.dropped = np.zeros(st.m, dtype=bool)
        if self.rows:
            self._assemble_W(G.values)
            self._factor_W(RANK_CUTOFF ** 2)
            if self.lost_rank and cluster:  # rows nearly dependent: all of them out at once
                self._factor_W(CLUSTER)

    # -- M = R^T R per block (numpy: M_b = L L^T, R = L^T) --------------------------------------
    def _factor_blocks(self, Mx):
        Mx = np.append(Mx, 0.0)
        self.factors = []  # per group: sqrt of the 1 x 1 blocks, or the inverses of L
        for s, _, take in self.st.groups:
            blocks = Mx[take]
            if s == 1:
                d = blocks[:, 0, 0]
                if not np.all(d > 0.0):
                    raise StepFailure("mass matrix M is not positive definite")
                self.factors.append(np.sqrt(d))
                continue
            try:
                L = np.linalg.cholesky(blocks)
            except np.linalg.LinAlgError:
                raise StepFailure("mass matrix M is not positive definite") from None
            self.factors.append(np.linalg.inv(L))

    def _blockwise(self, x, transpose):
        """L^-1 x (or L^-T x) over all blocks of a vector x of n speeds."""
        out = np.empty(self.st.n)
        for (s, coords, _), factor in zip(self.st.groups, self.factors):
            if s == 1:
                out[coords[:, 0]] = x[coords[:, 0]] / factor
            else:
                out[coords] = np.einsum("kji,kj->ki" if transpose else "kij,kj->ki", factor,
                                        x[coords])
        return out

    # -- B and W ----------------------------------------------------------------------------
    def _assemble_W(self, Gx):
        st = self.st
        Gx = np.append(Gx, 0.0)
        parts = []
        for g, ((s, _, _), (block, take)) in enumerate(zip(st.groups, st.segments)):
            x, factor = Gx[take], self.factors[g]
            parts.append((x / factor[block][:, None]) if s == 1 else
                         np.einsum("kij,kj->ki", factor[block], x))
        self.B = np.concatenate([p.ravel() for p in parts]) if parts else np.zeros(0)
        W = np.bincount(st.W_E, self.B[st.W_I] * self.B[st.W_J], minlength=len(st.W_rows))
        W[st.W_last_row >= self.rows] = 0.0  # rows past `rows` left out
        self.W = W

    def _factor_W(self, tol):
        """L D L^T of W with the rows whose pivot is <= tol * (W's largest diagonal) left out
        (and the rows past `rows`); sets ``lu`` (SuperLU of W with the dropped rows replaced
        by the identity), ``dropped`` (by position in the ordering) and ``lost_rank``."""
        st = self.st
        scale = self.W[st.W_diag].max()
        dropped = st.order >= self.rows
        while True:
            lu, d, valid = self._lu(dropped)
            bad = np.flatnonzero(~dropped[:valid] & ~(d[:valid] > tol * scale))
            if valid < st.m:  # an exactly zero pivot, where SuperLU left the diagonal
                bad = np.append(bad, valid)
            changed = np.zeros(st.m, dtype=bool)  # pivots a drop of this round moves
            newly = False
            for k in bad:
                if changed[k]:
                    break  # its pivot is moved by a drop before it: refactor first
                dropped[k] = newly = True
                i = st.parent[k]
                while i >= 0 and not changed[i]:
                    changed[i] = True
                    i = st.parent[i]
            if not newly:
                break
        self.lu, self.dropped = lu, dropped
        self.lost_rank = int(np.count_nonzero(dropped & (st.order < self.rows)))

    def _lu(self, dropped):
        """(SuperLU of W with the dropped rows replaced by the identity, its pivots, the
        number of leading rows it factored without leaving the diagonal)."""
        st = self.st
        data = self.W[st.full_from_upper]
        data[dropped[st.full_indices] | dropped[st.full_col]] = 0.0
        data[st.full_diag[dropped]] = 1.0
        try:
            lu = st.splu(data)
        except RuntimeError:  # exactly singular: the leading rows that factor, by bisection
            lu, low, high = None, 0, st.m - 1
            while low < high:
                mid = (low + high + 1) // 2
                try:
                    trial = st.splu(data, mid)
                except RuntimeError:
                    high = mid - 1
                    continue
                if np.array_equal(trial.perm_r, np.arange(mid)):
                    low = mid
                else:
                    high = mid - 1
            d = np.zeros(st.m)
            if low:
                d[:low] = st.splu(data, low).U.diagonal()
            return lu, d, low
        d = lu.U.diagonal()
        if not np.array_equal(lu.perm_c, np.arange(st.m)):  # checked once per model
            raise StepFailure("SuperLU reordered W's columns: the sparse metric's ordering "
                              "is lost")
        off = np.flatnonzero(lu.perm_r != np.arange(st.m))
        return lu, d, int(off[0]) if len(off) else st.m

    # -- what the methods use -----------------------------------------------------------------
    def solve(self, f: np.ndarray) -> np.ndarray:
        """M^-1 f"""
        return self._blockwise(self._blockwise(f, False), True)

    def correction(self, r: np.ndarray) -> np.ndarray:
        """M^-1 G_S^T W_SS^-1 r_S (r: the first ``rows`` rows' values)."""
        st = self.st
        if not self.rows:
            return np.zeros(st.n)
        kept = ~self.dropped
        x = np.zeros(st.m)
        x[kept] = np.asarray(r, dtype=float)[st.order[kept]]
        lam = self.lu.solve(x)
        lam[self.dropped] = 0.0
        by_row = np.empty(st.m)
        by_row[st.order] = lam
        v = np.bincount(st.B_col, self.B * by_row[st.B_row], minlength=st.n)
        return self._blockwise(v, True)

    def lost_directions(self) -> int:
        """The rows lost where the accelerations leave them (all nearly dependent rows,
        together), which is what a rank note counts."""
        if self.lost_rank:
            self._factor_W(CLUSTER)
        return self.lost_rank


class SparseStructure:
    """The whole structure of a generated module's ``STRUCTURE``: the metric of M and G, the
    one of the violation measure (identity and G_D) with where G_D's values sit among G's,
    and the patterns of A and Phi_q."""

    def __init__(self, data: dict):
        self.metric = MetricStructure(data["metric"])
        self.violation = MetricStructure(data["violation"])
        self.violation_G = np.asarray(data["violation_G"], dtype=np.intp)
        self.A = Pattern(data["shape_A"], *data["A"])
        self.Phi_q = Pattern(data["shape_Phi_q"], *data["Phi_q"])
        m = self.violation.m
        self.identity = SparseMatrix(np.ones(m), self.violation.M, self.violation)

    def dependent_solve(self, G: SparseMatrix, r: np.ndarray) -> tuple[np.ndarray, int]:
        """(G_D^-1 r, or its minimum-norm value over the rows kept where G_D loses rank; the
        rows lost): the metric of the identity and G_D (native: the sparse violation)."""
        G_D = SparseMatrix(G.values[self.violation_G], self.violation.G, self.violation)
        metric = SparseMassMetric(self.identity, G_D)
        return metric.correction(r), metric.lost_rank

    def block_eigenvalues(self, M: SparseMatrix) -> np.ndarray:
        """The eigenvalues of M, ascending, block by block."""
        Mx = np.append(M.values, 0.0)
        eig = [np.linalg.eigvalsh(Mx[take]).ravel() for _, _, take in self.metric.groups]
        return np.sort(np.concatenate(eig)) if eig else np.zeros(0)
