"""Large mechanisms at the cost of their structure: the sparse derivation, the structure the
runtimes read, and the native FMU's sparse path, on IFToMM A02 (the N four-bar).

The oracles: sympy's own dense Jacobians (the derivation), the pattern of A02 counted by hand
(the structure), the one-DOF hand reduction of tests/references/nfourbar.py and the energy
(the FMUs); the sparse native FMU against the Python FMU of the same model (which takes the
sparse path too, engine/sparse_metric.py: the same algorithm) to a stated tolerance.
"""
import importlib.util
import subprocess
import sys
import zipfile

import numpy as np
import pytest
import sympy as sm
from fmpy import simulate_fmu

from conftest import built_once
from tests.references import nfourbar as reference_nfourbar
from cvfmu.symbolic.structure import SPARSE_MIN_SPEEDS, factor_size, structure
from tests.paths import ROOT

MAKER = ROOT / "models" / "benchmarks" / "nfourbar.py"
#: the sizes built as native FMUs: two on the dense path (the hard cases' sizes) and one past
#: SPARSE_MIN_SPEEDS (4 N + 1 = 37 speeds) on the sparse path
SIZES = (2, 5, 9)
RUN = {"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12, "method": "reimpose",
       "project_positions": True}


def nfourbar(N):
    spec = importlib.util.spec_from_file_location("nfourbar_maker", MAKER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.nfourbar(N)


def test_sparse_derivation_equals_the_dense_jacobians():
    """G = Phi_q A and Phi_q as sympy's dense jacobian gives them, entry by entry."""
    model = nfourbar(2)
    eq = model.derive()
    table = model.layout_symbols()
    plain = {k: v for k, v in table.items() if not isinstance(k, sm.Symbol)}
    constants = {k: v for k, v in table.items() if isinstance(k, sm.Symbol)}
    q = sm.Matrix([plain[s] for s in model.q])
    Phi = model.holonomic.xreplace(plain).xreplace(constants)
    dense = Phi.jacobian(q)
    assert isinstance(eq.Phi_q, sm.SparseMatrix) and isinstance(eq.G, sm.SparseMatrix)
    assert eq.Phi_q.shape == dense.shape
    for i in range(dense.rows):
        for j in range(dense.cols):
            assert eq.Phi_q[i, j] == dense[i, j]
            assert eq.G[i, j] == dense[i, j]  # q' = u: A is the identity


def test_nfourbar_structure_counted_by_hand():
    """M is diagonal (4 N + 1 blocks of one speed); each constraint row touches a crank angle
    and two coordinates of its coupler (3 N... 12 N nonzeros in all); W couples the 4 rows of
    a coupler among themselves (10 entries of its upper triangle) and the 2 x 2 rows of two
    couplers at the crank they share: 10 N + 4 (N - 1). The sparse path starts at
    SPARSE_MIN_SPEEDS speeds (N = 9 on it: its FMU's test); the ordering fills no more than
    the chain's natural order."""
    N = 3
    model = nfourbar(N)
    eq = model.derive()
    shape = structure(eq, model.layout()["dependent_speeds"])
    metric = shape.metric
    assert len(metric.blocks) == 4 * N + 1
    assert len(metric.G[1]) == 12 * N
    assert len(metric.W[1]) == 10 * N + 4 * (N - 1)
    assert not shape.sparse
    natural = structure_in_order(metric, np.arange(metric.m))
    assert factor_size(metric.W, metric.m) <= natural


def structure_in_order(metric, order):
    import scipy.sparse as sp

    colptr, rows = metric.W
    m = metric.m
    upper = sp.csc_matrix((np.ones(len(rows)), rows, colptr), shape=(m, m))
    full = upper + upper.T
    back = np.empty(m, dtype=int)
    back[metric.order] = np.arange(m)
    original = full[back][:, back]
    again = sp.triu(original[order][:, order], format="csc")
    again.sort_indices()
    return factor_size((again.indptr, again.indices), m)


@pytest.fixture(scope="session")
def nfourbar_fmus(tmp_path_factory, native_toolchain):
    """NFourBar native FMUs of SIZES (and the Python FMU of the largest), built by the
    command line from a model file each, once per test run (whatever the number of workers),
    with one fresh cache."""
    def build(folder):
        env = {**__import__("os").environ, "CVFMU_CACHE": str(folder / "cache")}
        for N in SIZES:
            model_file = folder / f"nfourbar_{N}.py"
            model_file.write_text(
                "import importlib.util\n"
                f"spec = importlib.util.spec_from_file_location('nfourbar_maker', {str(MAKER)!r})\n"
                "maker = importlib.util.module_from_spec(spec)\n"
                "spec.loader.exec_module(maker)\n"
                f"model = maker.nfourbar({N})\n")
            subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", "--native",
                            str(model_file), "--dest", str(folder / f"N{N}")], check=True,
                           env=env, capture_output=True)
        subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", str(model_file), "--dest",
                        str(folder / "python")], check=True, env=env, capture_output=True)

    folder = built_once(tmp_path_factory, "nfourbar_sparse", build)
    return {**{N: folder / f"N{N}" / "NFourBar.fmu" for N in SIZES},
            "python": folder / "python" / "NFourBar.fmu"}


@pytest.mark.parametrize("N", SIZES)
def test_native_nfourbar_follows_the_reduction(nfourbar_fmus, N):
    """3 s through four flat positions: B0 on the parallelogram branch of the hand reduction
    within 1e-8 m, the energy within 1e-8 J; the largest size on the sparse path (its model
    table says so in the FMU's sources)."""
    fmu = str(nfourbar_fmus[N])
    r = simulate_fmu(fmu, stop_time=3.0, output_interval=0.01, start_values=RUN,
                     output=["xB0", "yB0", "vxB0", "vyB0", "energy"])
    x, y, vx, vy = reference_nfourbar.b0_history(r["time"], N)
    assert np.max(np.hypot(r["xB0"] - x, r["yB0"] - y)) < 1e-8
    assert np.max(np.hypot(r["vxB0"] - vx, r["vyB0"] - vy)) < 1e-7
    assert np.max(np.abs(r["energy"] - r["energy"][0])) < 1e-8
    with zipfile.ZipFile(fmu) as archive:
        source = archive.read("sources/model.c").decode()
    assert (".sparse = 1," in source) == (4 * N + 1 >= SPARSE_MIN_SPEEDS)


def test_python_fmu_on_the_sparse_path_follows_the_reduction(nfourbar_fmus):
    """The Python FMU of the largest size takes the sparse path (its generated module carries
    the structure) and meets the hand reduction as the native one does: 3 s through four flat
    positions, B0 within 1e-8 m, the energy within 1e-8 J."""
    fmu = str(nfourbar_fmus["python"])
    with zipfile.ZipFile(fmu) as archive:
        modules = [archive.read(name).decode() for name in archive.namelist()
                   if name.startswith("resources/NFourBar_") and name.endswith(".py")]
    assert any("\nSTRUCTURE = {" in text for text in modules)
    r = simulate_fmu(fmu, stop_time=3.0, output_interval=0.01, start_values=RUN,
                     output=["xB0", "yB0", "vxB0", "vyB0", "energy"])
    x, y, vx, vy = reference_nfourbar.b0_history(r["time"], SIZES[-1])
    assert np.max(np.hypot(r["xB0"] - x, r["yB0"] - y)) < 1e-8
    assert np.max(np.hypot(r["vxB0"] - vx, r["vyB0"] - vy)) < 1e-7
    assert np.max(np.abs(r["energy"] - r["energy"][0])) < 1e-8


def test_sparse_native_agrees_with_the_python_fmu(nfourbar_fmus):
    """The native FMU's sparse path and the Python FMU's, 1 s through the first flat position:
    both take the same algorithm (the same ordering, pivots and rank decisions), so what is
    left is rounding (SuperLU's supernodal sums against native's up-looking ones, libm against
    Python's math) carried by the error-controlled steps. Measured: B0 1.3e-12 m, its speed
    8e-12 m/s, the energy 3e-10 J (1e-12 of its ~140 J); asserted with a margin of about ten:
    B0 within 1e-11 m, its speed within 1e-10 m/s, the energy within 1e-9 J (was 1e-9 for
    all while the Python FMU took the dense path)."""
    N = SIZES[-1]
    names = ["xB0", "yB0", "vxB0", "vyB0", "energy"]
    native = simulate_fmu(str(nfourbar_fmus[N]), stop_time=1.0, output_interval=0.05,
                          start_values=RUN, output=names)
    python = simulate_fmu(str(nfourbar_fmus["python"]), stop_time=1.0, output_interval=0.05,
                          start_values=RUN, output=names)
    tolerance = {"xB0": 1e-11, "yB0": 1e-11, "vxB0": 1e-10, "vyB0": 1e-10, "energy": 1e-9}
    for name in names:
        assert np.max(np.abs(native[name] - python[name])) < tolerance[name], name


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_sparse_native_consistent_start_and_violation(nfourbar_fmus, runtime):
    """The sparse path completes the dependent speeds from u of the first crank alone (the
    others started at 0) and tracks V = G_D^-1 (G u - g) without a dense solve: the start
    is the benchmark's (B0 at 1 m/s along +x) and V stays at rounding; the native and the
    Python runtime's sparse paths alike."""
    N = SIZES[-1]
    start = {**RUN, **{f"w{i}_0": 0.0 for i in range(1, N + 1)},
             **{f"vx{j}_0": 0.0 for j in range(N)}}
    r = simulate_fmu(str(nfourbar_fmus[N if runtime == "native" else "python"]), stop_time=0.5, output_interval=0.05,
                     start_values=start, output=["vxB0", "max_abs_V", "max_residual"])
    x, y, vx, vy = reference_nfourbar.b0_history(r["time"], N)
    assert np.max(np.abs(r["vxB0"] - vx)) < 1e-8
    assert r["max_abs_V"][-1] < 1e-10
    assert r["max_residual"][-1] < 1e-10


@pytest.mark.parametrize("runtime", ["native", "python"])
def test_sparse_native_says_the_ranks_a_flat_position_takes(nfourbar_fmus, runtime):
    """Without position projection the run meets the first flat position and says once that
    the constraints lost N of their 4 N ranks there, as the dense path does (A02 loses N
    ranks at once), not the one row the imposition had to leave out; the native and the
    Python runtime's sparse paths alike."""
    from fmu_host import Host

    N = SIZES[-1]
    host = Host(str(nfourbar_fmus[N if runtime == "native" else "python"]),
                start_values={k: v for k, v in RUN.items() if k != "project_positions"})
    host.step_until_refused(0.1, 20)
    warnings = [m for _, m in host.log if "ranks" in m]
    host.close()
    assert len(warnings) == 1
    assert f"lost {N} of their {4 * N} ranks" in warnings[0]
