"""The native runtime (src/cvfmu/native/runtime, C99) against the Python reference.

A hand-written C model of the Cartesian pendulum (tests/native_harness/pendulum_model.c)
is compiled with the runtime into a shared library and driven through ctypes; every
integrator x method is advanced in communication steps of 0.1 s for 10 s next to
cvfmu.Simulation of models/benchmarks/pendulum.py. q and u must agree to 1e-12 relative
(to max(1, |x|)) at every communication point, and the step and right-hand-side counts
exactly (the same accepted and rejected steps, the same extra evaluations).
"""
import math
import shutil
import sys

import numpy as np
import pytest

import cvfmu
from cvfmu.errors import ParameterError
from cvfmu.symbolic import compile_model
from tests.paths import ROOT, TESTS

HARNESS = TESTS / "native_harness"
sys.path.insert(0, str(HARNESS))
import native  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None,
                                reason="gcc not found: the native runtime cannot be built")

P = [1.0, 9.81, 1.0]  # m, g, L: the model's defaults
RTOL, ATOL = 1e-9, 1e-11
METHODS = {"none": {}, "reimpose": {}, "reimpose+project": {"project_positions": True},
           "baumgarte": {"alpha": 10.0, "beta": 10.0}}


@pytest.fixture(scope="module")
def pendulum_lib(tmp_path_factory):
    path = native.build(HARNESS / "pendulum_model.c", tmp_path_factory.mktemp("native"))
    return native.Library(path, "pendulum_model")


@pytest.fixture(scope="module")
def pendulum_cls():
    return compile_model(ROOT / "models" / "benchmarks"
                         / "pendulum.py")[0]


def _pair(lib, cls, integrator, method, start=None, **extra):
    options = dict(METHODS[method], **extra)
    name = method.split("+")[0]
    py = cvfmu.Simulation(cls(), method=name, integrator=integrator, rtol=RTOL, atol=ATOL,
                          start=start, **options)
    q0 = np.array([s.start for s in py.mech.coordinates], dtype=float)
    u0 = np.array([s.start for s in py.mech.speeds], dtype=float)
    for key, value in (start or {}).items():
        names = [s.name for s in py.mech.coordinates]
        if key in names:
            q0[names.index(key)] = value
        else:
            u0[[s.name for s in py.mech.speeds].index(key)] = value
    nat = native.NativeSimulation(lib, p=P, q0=q0, u0=u0, method=name, integrator=integrator,
                                  rtol=RTOL, atol=ATOL, consistent_start=True,
                                  coordinate_names=["x", "y"], speed_names=["vx", "vy"],
                                  **options)
    return py, nat


def _relative(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def _compare(py, nat, t):
    q, u = py.method.split(py.t, py.y, py.w)
    assert nat.t == py.t
    assert _relative(nat.q, q) <= 1e-12, (t, nat.q, q)
    assert _relative(nat.u, u) <= 1e-12, (t, nat.u, u)
    c = nat.counters()
    assert (c["n_steps"], c["n_rhs"]) == (py.n_steps, py.n_rhs), t
    return c


@pytest.mark.parametrize("method", list(METHODS))
@pytest.mark.parametrize("integrator", ["kutta_merson", "RK45", "DOP853", "RK23"])
def test_pendulum_matches_python(pendulum_lib, pendulum_cls, integrator, method):
    py, nat = _pair(pendulum_lib, pendulum_cls, integrator, method)
    assert _relative(nat.q, py.y[:2]) == 0.0 and _relative(nat.u, py.y[2:4]) == 0.0
    for k in range(1, 101):
        t = 0.1 * k
        py.advance_to(t)
        nat.advance_to(t)
        c = _compare(py, nat, t)
    # the diagnostics are rounding-level numbers: equal in size, not in digits
    assert c["max_abs_V"] <= 100 * max(py.max_abs_V, 1e-15)
    assert abs(c["projection_energy"] - py.projection_energy) <= 1e-12
    out = nat.outputs()
    # energy = m g y + KE: its terms are of size m g L, so 1e-12 of that
    assert abs(out[0] - py.outputs()["energy"]) <= 1e-12 * P[0] * P[1] * P[2]
    V, _ = nat.violation()
    assert abs(V[0] - py.outputs()["V1"]) <= 1e-12 * max(1.0, abs(py.outputs()["V1"])) + 1e-14


def test_consistent_start_and_state_round_trip(pendulum_lib, pendulum_cls):
    """A start off the constraint (x closed by Newton, vx solved), an FMU-style state save
    and restore (the integrator restarts from the saved step size, as Python's set_state)."""
    start = {"y": -0.6, "vy": 0.5}
    py, nat = _pair(pendulum_lib, pendulum_cls, "DOP853", "reimpose", start=start)
    assert _relative(nat.q, py.y[:2]) <= 1e-15 and _relative(nat.u, py.y[2:4]) <= 1e-15
    for k in range(1, 11):
        py.advance_to(0.1 * k)
        nat.advance_to(0.1 * k)
    saved_py, saved_nat = py.get_state(), nat.get_state()
    for k in range(11, 21):
        py.advance_to(0.1 * k)
        nat.advance_to(0.1 * k)
    py.set_state(saved_py)
    nat.set_state(saved_nat)
    for k in range(11, 31):
        py.advance_to(0.1 * k)
        nat.advance_to(0.1 * k)
        _compare(py, nat, 0.1 * k)


def test_failures_keep_the_state(pendulum_lib, pendulum_cls):
    py, nat = _pair(pendulum_lib, pendulum_cls, "kutta_merson", "reimpose")
    nat.advance_to(0.5)
    before = nat.get_state()
    with pytest.raises(native.NativeError, match=r"target time 0\.25 lies before the "
                                                 r"current time 0\.5"):
        nat.advance_to(0.25)
    assert np.array_equal(nat.get_state(), before)
    with pytest.raises(ParameterError, match=r"target time 0\.25 lies before the current "
                                             r"time 0\.5"):
        py.advance_to(0.5)
        py.advance_to(0.25)


def test_bad_options_and_start_are_refused(pendulum_lib):
    with pytest.raises(native.NativeError, match="option `rtol` must be positive, got -1"):
        native.NativeSimulation(pendulum_lib, p=P, q0=[1, 0], u0=[0, 0], rtol=-1.0)
    with pytest.raises(native.NativeError, match="`project_positions` works with method "
                                                 "'reimpose' only, got method 'none'"):
        native.NativeSimulation(pendulum_lib, p=P, q0=[1, 0], u0=[0, 0], method="none",
                                project_positions=True)
    # |y| > L: the constraint cannot close in x (the same text as the Python model's)
    with pytest.raises(native.NativeError, match=r"the holonomic constraints cannot be closed "
                                                 r"in x with y = 2 \(largest \|Phi\| = "):
        native.NativeSimulation(pendulum_lib, p=P, q0=[1, 2.0], u0=[0, 0],
                                coordinate_names=["x", "y"], speed_names=["vx", "vy"])
    with pytest.raises(native.NativeError, match="the mass matrix is singular at the start "
                                                 r"\(eigenvalues 0, 0\)"):
        native.NativeSimulation(pendulum_lib, p=[0.0, 9.81, 1.0], q0=[1, 0], u0=[0, 0])


def test_the_integrators_are_declared_once(pendulum_lib):
    """cvfmu.native.build.NATIVE_INTEGRATORS is the one list: the C table (cvfmu_tableaux.h,
    what print_tableaux.py prints from it now) has those names in that order, and the
    runtime's index, name and refusal come from that table."""
    import contextlib
    import io

    import print_tableaux
    from cvfmu.engine.integrators import INTEGRATORS
    from cvfmu.native.build import NATIVE_INTEGRATORS

    header = native.RUNTIME / "cvfmu_tableaux.h"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        print_tableaux.main()
    assert printed.getvalue() == header.read_text(), \
        "cvfmu_tableaux.h is stale: run tests/native_harness/print_tableaux.py"
    assert pendulum_lib.integrators() == NATIVE_INTEGRATORS
    assert set(NATIVE_INTEGRATORS) <= set(INTEGRATORS)
    lib = pendulum_lib.lib
    for k, name in enumerate(NATIVE_INTEGRATORS):
        assert lib.cvfmu_integrator_index(name.encode()) == k == native.INTEGRATORS[name]
    assert lib.cvfmu_integrator_index(b"Radau") == -1
    assert lib.cvfmu_integrator_name(len(NATIVE_INTEGRATORS)) is None
    native.INTEGRATORS["beyond"] = len(NATIVE_INTEGRATORS)
    try:
        with pytest.raises(native.NativeError) as refused:
            native.NativeSimulation(pendulum_lib, p=P, q0=[1, 0], u0=[0, 0],
                                    integrator="beyond")
    finally:
        del native.INTEGRATORS["beyond"]
    assert str(refused.value) == (f"option `integrator` must be one of "
                                  f"{', '.join(NATIVE_INTEGRATORS)}, got {len(NATIVE_INTEGRATORS)}")


def test_instances_are_independent(pendulum_lib):
    """No globals: two simulations stepped in turn give what each gives alone."""
    a = native.NativeSimulation(pendulum_lib, p=P, q0=[1, 0], u0=[0, 0], integrator="RK45")
    b = native.NativeSimulation(pendulum_lib, p=[2.0, 3.0, 1.5], q0=[1.5, 0], u0=[0, 0],
                                integrator="DOP853", method="none")
    alone = native.NativeSimulation(pendulum_lib, p=P, q0=[1, 0], u0=[0, 0], integrator="RK45")
    for k in range(1, 11):
        a.advance_to(0.1 * k)
        b.advance_to(0.1 * k)
        alone.advance_to(0.1 * k)
    assert np.array_equal(a.q, alone.q) and np.array_equal(a.u, alone.u)
    assert a.counters() == alone.counters()
    assert math.isclose(b.q[0] ** 2 + b.q[1] ** 2, 1.5 ** 2, rel_tol=1e-6)


def test_linear_algebra_against_numpy(pendulum_lib):
    """The runtime's dense kernels: Cholesky (bit-equal to scipy's dpotrf/dpotrs on 1 x 1 and
    2 x 2, where they have one rounding order), the minimum-norm least squares with rcond
    (rank-deficient too), singular values and symmetric eigenvalues."""
    import ctypes
    from scipy.linalg.lapack import dpotrf, dpotrs

    lib = pendulum_lib.lib
    D = ctypes.POINTER(ctypes.c_double)
    lib.cvfmu_lstsq_minnorm.restype = ctypes.c_int
    lib.cvfmu_lstsq_minnorm.argtypes = [ctypes.c_int, ctypes.c_int, D, D, ctypes.c_double, D, D]
    lib.cvfmu_chol_upper.argtypes = [ctypes.c_int, D]
    lib.cvfmu_chol_solve.argtypes = [ctypes.c_int, D, ctypes.c_int, D]
    lib.cvfmu_sym_eigenvalues.argtypes = [ctypes.c_int, D, D, D]
    ptr = lambda a: a.ctypes.data_as(D)  # noqa: E731
    rng = np.random.default_rng(7)
    for n in (1, 2):
        for _ in range(50):
            A = rng.standard_normal((n, n))
            M = A @ A.T + n * np.eye(n)
            b = rng.standard_normal(n)
            R = M.copy()
            assert lib.cvfmu_chol_upper(n, ptr(R)) == 0
            ref = dpotrf(M, lower=0, clean=1)[0]
            assert np.array_equal(R, ref)
            x = b.copy()
            lib.cvfmu_chol_solve(n, ptr(R), 1, ptr(x))
            assert np.array_equal(x, dpotrs(ref, b, lower=0)[0])
    for rows, cols, rank in ((2, 3, 2), (3, 3, 2), (3, 5, 1), (4, 2, 2)):
        for _ in range(20):
            A = rng.standard_normal((rows, rank)) @ rng.standard_normal((rank, cols))
            b = rng.standard_normal(rows)
            x = np.zeros(cols)
            work = np.zeros(cols * rows + rows * rows + rows)
            got = lib.cvfmu_lstsq_minnorm(rows, cols, ptr(A), ptr(b), 1e-4, ptr(x), ptr(work))
            ref, _, ref_rank, _ = np.linalg.lstsq(A, b, rcond=1e-4)
            assert got == ref_rank == rank
            assert np.allclose(x, ref, rtol=1e-10, atol=1e-12)
    for n in (1, 3, 5):
        A = rng.standard_normal((n, n))
        S = A + A.T
        eig, work = np.zeros(n), np.zeros(n * n)
        assert lib.cvfmu_sym_eigenvalues(n, ptr(S), ptr(eig), ptr(work)) == 0
        assert np.allclose(eig, np.linalg.eigvalsh(S), rtol=1e-12, atol=1e-12)
