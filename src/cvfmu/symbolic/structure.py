"""The nonzero structure of a derivation, known before any number: what the sparse runtimes read.

From the sparse M, G and A of :class:`~cvfmu.symbolic.model.Equations`:

* each pattern in compressed sparse rows (CSR: row pointers, column indices; the values are
  printed in that order);
* M's blocks, the connected components of its graph (one per body in redundant coordinates),
  so that M^-1 is factored block by block and B = R^-T G^T (M = R^T R) keeps the pattern of
  G widened to whole blocks;
* the pattern of W = G M^-1 G^T (rows sharing a block) and a fill-reducing ordering of it
  (SuperLU's minimum degree on W, through scipy), found once per model, so that a runtime
  only refactors W numerically;
* whether the sparse path is the faster one: chosen by the structure, never by a user's flag.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from ..engine.sparse_metric import elimination_tree

#: below this many speeds the dense path wins (a few microseconds a rhs either way)
SPARSE_MIN_SPEEDS = 32
#: above this many coordinates in one block of M the dense path is kept (joint coordinates)
SPARSE_MAX_BLOCK = 24
#: above this share of nonzeros in W's lower triangle the dense path is kept
SPARSE_MAX_DENSITY = 0.25


@dataclasses.dataclass
class MetricPattern:
    """What a sparse mass metric of M (n x n) and G (m x n) reads, known from the patterns."""

    n: int
    m: int
    M: tuple          # (rowptr, cols) of M
    G: tuple          # (rowptr, cols) of G
    blocks: list      # per block of M the coordinates (speeds) it holds, ascending
    order: np.ndarray  # W's fill-reducing ordering: position k holds constraint row order[k]
    W: tuple          # (colptr, rows) of W's upper triangle in that ordering, diagonal last

    @property
    def biggest_block(self) -> int:
        return max((len(b) for b in self.blocks), default=0)

    @property
    def density(self) -> float:
        return len(self.W[1]) / (self.m * (self.m + 1) / 2) if self.m else 1.0


@dataclasses.dataclass
class Structure:
    metric: MetricPattern     # of M and G
    violation: MetricPattern  # of the identity and G_D (the violation V = G_D^-1 (G u - g))
    violation_G: np.ndarray   # per nonzero of G_D (CSR) the index of its value among G's
    A: tuple                  # (rowptr, cols) of A, nq x n
    sparse: bool              # the runtimes take the sparse path


def csr_pattern(mat) -> tuple[np.ndarray, np.ndarray]:
    """(row pointers, column indices) of a sympy matrix's nonzeros, rows in order."""
    keys = sorted(mat.todok())
    rowptr = np.zeros(mat.rows + 1, dtype=int)
    for i, _ in keys:
        rowptr[i + 1] += 1
    return np.cumsum(rowptr), np.array([j for _, j in keys], dtype=int)


def csr_values(mat) -> list:
    """The nonzeros of a sympy matrix in the order of :func:`csr_pattern`."""
    dok = mat.todok()
    return [dok[k] for k in sorted(dok)]


def _boolean(shape, pattern) -> sp.csr_matrix:
    rowptr, cols = pattern
    return sp.csr_matrix((np.ones(len(cols)), cols, rowptr), shape=shape)


def metric_pattern(n: int, m: int, M: tuple, G: tuple) -> MetricPattern:
    Mb = _boolean((n, n), M) + sp.identity(n, format="csr")
    count, label = connected_components(Mb, directed=False)
    blocks = [np.flatnonzero(label == b) for b in range(count)]
    # rows i, j of W couple where they touch a common block of M
    touch = _boolean((m, n), G) @ sp.csr_matrix(
        (np.ones(n), label, np.arange(n + 1)), shape=(n, count))
    W = ((touch @ touch.T) != 0).astype(float).tocsc()
    order = _fill_reducing(W) if m else np.zeros(0, dtype=int)
    upper = sp.triu(W[order][:, order], format="csc")
    upper.sort_indices()
    return MetricPattern(n, m, M, G, blocks, order, (upper.indptr, upper.indices))


def structure(eq, dependent_speeds) -> Structure:
    """The structure of a derivation; ``dependent_speeds`` the columns of G_D."""
    n, m = eq.M.rows, eq.G.rows
    metric = metric_pattern(n, m, csr_pattern(eq.M), csr_pattern(eq.G))
    column = {c: k for k, c in enumerate(dependent_speeds)}
    rowptr, cols = metric.G
    picked = [p for p in range(len(cols)) if cols[p] in column]
    d_rowptr = np.concatenate([[0], np.cumsum([sum(cols[p] in column
                                                  for p in range(rowptr[i], rowptr[i + 1]))
                                              for i in range(m)])]).astype(int)
    d_cols = np.array([column[cols[p]] for p in picked], dtype=int)
    eye = (np.arange(m + 1), np.arange(m))
    violation = metric_pattern(m, m, eye, (d_rowptr, d_cols))
    sparse = (n >= SPARSE_MIN_SPEEDS and metric.biggest_block <= SPARSE_MAX_BLOCK
              and metric.density <= SPARSE_MAX_DENSITY
              and violation.density <= SPARSE_MAX_DENSITY)
    return Structure(metric, violation, np.array(picked, dtype=int), csr_pattern(eq.A), sparse)


def _fill_reducing(W: sp.csc_matrix) -> np.ndarray:
    """A minimum-degree ordering of the symmetric pattern W (SuperLU's MMD on W + W^T, read
    off a factorization of a diagonally dominant matrix of that pattern)."""
    m = W.shape[0]
    dominant = (W + sp.diags(np.asarray(W.sum(axis=1)).ravel() + 1.0)).tocsc()
    lu = splu(dominant, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    order = np.asarray(lu.perm_c)
    # perm_c maps a column to its new position: the ordering is its inverse
    inverse = np.empty(m, dtype=int)
    inverse[order] = np.arange(m)
    return inverse


def factor_size(W_upper: tuple, m: int) -> int:
    """Nonzeros of L (below the diagonal) of the up-looking LDL^T of a pattern (its etree)."""
    return int(elimination_tree(*W_upper, m)[1].sum())
