"""The Python runtime's sparse path (engine/sparse_metric.py), against its oracles: the dense
MassMetric on random block-diagonal M and sparse G (the same correction where W is well
conditioned; at a rank-deficient G the kept rows met exactly by the minimum-norm correction in
the mass metric of those rows, the same rank lost), and the printed modules of small models,
which must not change (the dense path stays as it was, byte for byte). The FMU-level tests of
the sparse path (A02 with N = 9) are in test_native_sparse.py, beside the native ones.
"""
import hashlib
import re

import numpy as np
import pytest
import scipy.sparse as sp

from cvfmu.engine.methods import MassMetric, mass_metric
from cvfmu.engine.sparse_metric import MetricStructure, SparseMassMetric, SparseMatrix
from cvfmu.symbolic.codegen import metric_data
from cvfmu.symbolic.structure import metric_pattern
from tests.paths import ROOT


def random_metric(seed, sizes=(1, 1, 3, 2, 1, 6, 3, 3, 1, 2) * 3, m=28, per_row=4):
    """A random well-conditioned block-diagonal M (blocks of ``sizes``, speeds shuffled) and
    a sparse G of m rows with ``per_row`` nonzeros each, dense."""
    rng = np.random.default_rng(seed)
    n = sum(sizes)
    M, k = np.zeros((n, n)), 0
    for s in sizes:
        X = rng.normal(size=(s, s))
        M[k:k + s, k:k + s] = X @ X.T + s * np.eye(s)
        k += s
    shuffle = rng.permutation(n)
    M = M[shuffle][:, shuffle]
    G = np.zeros((m, n))
    for i in range(m):
        G[i, rng.choice(n, per_row, replace=False)] = rng.normal(size=per_row)
    return rng, M, G


def sparse_pair(M, G, pattern_of_G=None):
    """M and G as the generated code hands them: nonzeros over the structure the build finds
    (``pattern_of_G``: G's pattern, where some of its values are zero)."""
    def csr(D, pattern=None):
        c = sp.csr_matrix(pattern if pattern is not None else D)
        c.sort_indices()
        values = np.asarray(D[c.nonzero()]).ravel() if pattern is not None else c.data
        return (c.indptr, c.indices), values

    (Mp, Mx), (Gp, Gx) = csr(M), csr(G, pattern_of_G)
    st = MetricStructure(metric_data(metric_pattern(M.shape[0], G.shape[0], Mp, Gp)))
    return SparseMatrix(Mx, st.M, st), SparseMatrix(Gx, st.G, st)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_sparse_metric_equals_the_dense_one_where_W_is_well_conditioned(seed):
    """M^-1 f and the correction M^-1 G^T W^-1 r as the dense MassMetric gives them, to
    rounding (1e-12 of their size: both are backward stable, W's condition is modest)."""
    rng, M, G = random_metric(seed)
    Ms, Gs = sparse_pair(M, G)
    sparse, dense = mass_metric(Ms, Gs, cluster=True), MassMetric(M, G)
    assert isinstance(sparse, SparseMassMetric)
    f, r = rng.normal(size=M.shape[0]), rng.normal(size=G.shape[0])
    for a, b in ((sparse.solve(f), dense.solve(f)), (sparse.correction(r), dense.correction(r))):
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))
    assert sparse.lost_rank == dense.lost_rank == 0
    assert np.max(np.abs(Gs @ sparse.correction(r) - r)) < 1e-12 * np.max(np.abs(r)) * 10


def kept_rows_answer(M, G, kept, r):
    """The minimum-norm correction in the mass metric that meets the rows ``kept`` of G
    exactly: the dense metric of those rows alone (full rank)."""
    return MassMetric(M, G[kept]).correction(r[kept])


@pytest.mark.parametrize("exact", [False, True])
def test_sparse_metric_at_a_rank_deficient_G(exact):
    """One row a multiple of another (to rounding), or an exactly zero row over a nonzero
    pattern (W's pivot exactly 0: SuperLU refuses and the leading rows are found by
    bisection): one row left out, as the dense metric counts it; the kept rows met exactly,
    by the minimum-norm correction of those rows in the mass metric; a consistent r is met in
    every row, as the dense pseudo-inverse meets it."""
    rng, M, G = random_metric(4)
    pattern = G != 0
    if exact:
        G[5] = 0.0
    else:
        G[5] = 2.0 * G[3]
        pattern[5] = G[5] != 0
    Ms, Gs = sparse_pair(M, G, pattern)
    sparse, dense = mass_metric(Ms, Gs), MassMetric(M, G)
    r = rng.normal(size=G.shape[0])
    if exact:
        r[5] = 0.0  # a zero row meets only a zero residual
    dx = sparse.correction(r)
    dense.correction(r)
    assert sparse.lost_rank == dense.lost_rank == 1
    lost = sparse.st.order[sparse.dropped]
    assert list(lost) == ([5] if exact else [lost[0]]) and lost[0] in (3, 5)
    kept = np.setdiff1d(np.arange(G.shape[0]), lost)
    assert np.max(np.abs(G[kept] @ dx - r[kept])) < 1e-12
    answer = kept_rows_answer(M, G, kept, r)
    assert np.max(np.abs(dx - answer)) <= 1e-12 * np.max(np.abs(answer))
    consistent = G @ rng.normal(size=M.shape[0])
    assert np.max(np.abs(sparse.correction(consistent) - dense.correction(consistent))) < 1e-12


def test_rows_past_those_asked_for_are_left_out_uncounted():
    """The metric of G's first rows (the position projection's holonomic rows): the same as
    the dense metric of those rows, nothing counted as lost."""
    rng, M, G = random_metric(5)
    Ms, Gs = sparse_pair(M, G)
    rows = 20
    sparse = SparseMassMetric(Ms, Gs, rows=rows)
    r = rng.normal(size=rows)
    answer = MassMetric(M, G[:rows]).correction(r)
    assert sparse.lost_rank == 0
    assert np.max(np.abs(sparse.correction(r) - answer)) <= 1e-12 * np.max(np.abs(answer))


def test_a_sparse_M_that_is_not_positive_definite_fails_the_step():
    from cvfmu.errors import StepFailure

    _, M, G = random_metric(6)
    M[0, 0] = -1.0
    Ms, Gs = sparse_pair(M, G)
    with pytest.raises(StepFailure, match="not positive definite"):
        mass_metric(Ms, Gs)


#: sha256 of the printed module (content key "KEY", GENERATOR_VERSION masked) of small models
#: as main printed them before the sparse path existed: the dense path prints byte for byte
#: as before. Change only with a change meant for small models' modules.
SMALL_MODULES = {
    "fourbar.py": "215cc0d408cc12fc2ad4491f81297ace377f683a8f8b70880072faf69e2ed13c",
    "slider_crank.py": "d122c40315b2756bf57a0deae5b6b1b867100cf3c0af64960db285c85ddfef02",
    "tricycle.py": "a2e6ac73d8fdc03bea6f17ebe307924300f07b8ef04ff3636fd0962c8dd468a1",
    "benchmarks/andrews.py": "1079feaeaf1e13c46cfcb2aec65ffb1bec61246f2f2e38b1dddb204bb1001fe1",
}


@pytest.mark.parametrize("name", SMALL_MODULES)
def test_small_models_print_as_before(name, derivation_cache, monkeypatch):
    from cvfmu.symbolic import load_model_file
    from cvfmu.symbolic.cache import derivation
    from cvfmu.symbolic.codegen import generate

    monkeypatch.setenv("CVFMU_CACHE", str(derivation_cache))
    model = load_model_file(ROOT / "models" / name)
    text = generate(model, "KEY", derivation(model))
    assert "STRUCTURE" not in text
    text = re.sub(r"GENERATOR_VERSION = \d+", "GENERATOR_VERSION = ?", text)
    assert hashlib.sha256(text.encode()).hexdigest() == SMALL_MODULES[name]
