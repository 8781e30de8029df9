"""Integrators: the paper's Kutta-Merson pair and scipy's solvers, with a post-step hook.

Every solver here is a scipy ``OdeSolver`` whose ``_step_impl`` calls ``post_step(t, y)``
after each accepted step. When the hook moves the state (a velocity jump), the solver's
cached data that depend on y are refreshed, so the next step starts from the new state:

* Runge-Kutta (Kutta-Merson, RK45, DOP853, RK23) and Radau reuse f(t, y) as the first stage
  (or for their Jacobian): f is re-evaluated at the new y.
* BDF keeps backward differences D with D[0] = y: D[0] is moved, which shifts the whole
  interpolating polynomial by the jump.
* LSODA keeps a Nordsieck array whose first column is y, which scipy's public API does not
  reach: LSODA integrates a shifted state instead, and the jump moves the shift (see
  :class:`_HookedLSODA`).

LSODA is driven through scipy's public API only. The others still build on scipy's private
``integrate/_ivp`` internals (the Runge-Kutta base class and its step-control constants, the
cached f and h_abs, BDF's differences D); tests/engine/test_integrators.py fails where they change.
"""
from __future__ import annotations

import functools

import numpy as np
from scipy.integrate import (BDF, DOP853, LSODA, RK23, RK45, DenseOutput, OdeSolver,
                             Radau)
from scipy.integrate._ivp.rk import MAX_FACTOR, MIN_FACTOR, SAFETY, RungeKutta  # private:
# the base of scipy's RK23/RK45 and its step-size controller constants, see tests

from .model import registered
from .options import Option

#: the options every integrator reads (tolerances, unitless: relative and in y's units)
INTEGRATOR_OPTIONS = (
    Option("rtol", float, 1e-8, "relative tolerance of the integrator", "1", positive=True),
    Option("atol", float, 1e-10, "absolute tolerance of the integrator", "1", positive=True),
)


def norm(x: np.ndarray) -> float:
    """The RMS norm scipy's step control uses (``integrate/_ivp/common.norm``)."""
    return float(np.linalg.norm(x) / x.size ** 0.5)


class KuttaMerson(RungeKutta):
    """Kutta-Merson's five-stage RK4(3) pair, the paper's "Cutta-Merson" integrator.

    Coefficients from Hairer, Norsett & Wanner, *Solving ODEs I*, Sec. II.4, Table 4.1
    (Merson 1957). The 4th-order solution is propagated (local extrapolation); the error
    estimate is Merson's (h/30)(2k1 - 9k3 + 8k4 - k5), E = B_hat - B in scipy's sign.
    The dense output is the cubic Hermite interpolant on y, f at both ends.
    """

    order = 4
    error_estimator_order = 3
    n_stages = 5
    C = np.array([0.0, 1 / 3, 1 / 3, 1 / 2, 1.0])
    A = np.array([
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 3, 0.0, 0.0, 0.0, 0.0],
        [1 / 6, 1 / 6, 0.0, 0.0, 0.0],
        [1 / 8, 0.0, 3 / 8, 0.0, 0.0],
        [1 / 2, 0.0, -3 / 2, 2.0, 0.0],
    ])
    B = np.array([1 / 6, 0.0, 0.0, 2 / 3, 1 / 6])
    B_hat = np.array([1 / 10, 0.0, 3 / 10, 2 / 5, 1 / 5])  # the 3rd-order companion
    E = np.append(B_hat - B, 0.0)
    # Cubic Hermite: y(t0 + x h) = y0 + h K^T P [x, x^2, x^3], K = [k1..k5, f_new].
    P = np.zeros((6, 3))
    P[0] = [1.0, -2.0, 1.0]
    P[5] = [0.0, -1.0, 1.0]
    P[:5, 1] += 3 * B
    P[:5, 2] -= 2 * B


class _PostStep:
    """Mixin: call ``post_step`` after every accepted step and refresh cached data."""

    post_step = None

    def _step_impl(self):
        success, message = super()._step_impl()
        if success and self.post_step is not None:
            y_new = self.post_step(self.t, self.y)
            if y_new is not None:
                self._move_state(np.asarray(y_new, dtype=float))
        return success, message

    def _move_state(self, y):
        self.y = y
        self.f = self.fun(self.t, y)

    @property
    def step_size(self) -> float:
        return float(self.h_abs)


class _HookedBDF(_PostStep, BDF):
    def _move_state(self, y):
        self.D[0] = y
        self.y = y


class _HookedLSODA(OdeSolver):
    """scipy's LSODA through its public interface, with the post-step hook.

    Two things LSODA keeps cannot be set through scipy's public API: its history (a
    Nordsieck array whose first column is y) and its critical time (the bound it never steps
    past). Restarting LSODA instead, after every imposition or at every new bound, would hold
    it at low order. So:

    * LSODA integrates the shifted state z = y - c, z' = f(t, z + c), and a jump of the hook
      moves the shift c, not z: y = z + c jumps, LSODA's history of z is kept. This is what
      moving the first Nordsieck column does (the next predictor starts from the moved y, the
      scaled derivatives are kept); only LSODA's error weights read |z| for |y|, and c is of
      the size of the corrections.
    * LSODA runs without a bound; a step that passes this solver's bound ends at the bound
      with LSODA's interpolant there (ODEPACK's own output mode), the hook applied as after a
      step, and LSODA continues from where it got. So the bound can move (:func:`retarget`)
      without a restart; the price is one step past the last bound.

    A changed right-hand side (:meth:`_move_state`: the inputs changed) restarts LSODA from
    (t, y): the history it would keep was made with the old inputs. ``step_size`` is the last
    step taken.
    """

    def __init__(self, fun, t0, y0, t_bound, *, rtol, atol, first_step=None, max_step=np.inf):
        super().__init__(fun, t0, y0, t_bound, vectorized=False)
        self.post_step = None
        self._options = {"rtol": rtol, "atol": atol, "max_step": max_step}
        self._restart(first_step)

    def _restart(self, first_step=None):
        self._shift = np.zeros(self.n)  # c: y = z + c
        self._lsoda = LSODA(lambda t, z: self.fun(t, z + self._shift), self.t, self.y,
                            np.inf, first_step=first_step, **self._options)

    def _step_impl(self):
        lsoda = self._lsoda
        if not lsoda.t > self.t:  # LSODA is not ahead of this solver: one step of it
            message = lsoda.step()
            if lsoda.status == "failed":
                return False, message
        self._step_shift = self._shift.copy()  # y = z + c over the step, up to its end
        if lsoda.t <= self.t_bound:
            self.t, self.y = lsoda.t, lsoda.y + self._shift
        else:
            self.t, self.y = self.t_bound, lsoda.dense_output()(self.t_bound) + self._shift
        if self.post_step is not None:
            y_new = self.post_step(self.t, self.y)
            if y_new is not None:
                y_new = np.asarray(y_new, dtype=float)
                self._shift = self._shift + (y_new - self.y)
                self.y = y_new
        return True, None

    def _move_state(self, y):
        self.y = y
        self._restart()

    def _dense_output_impl(self):
        return _Shifted(self.t_old, self.t, self._lsoda.dense_output(), self._step_shift)


class _Shifted(DenseOutput):
    """LSODA's interpolant of z over the last step, plus the shift c: y = z + c."""

    def __init__(self, t_old, t, z, shift):
        super().__init__(t_old, t)
        self.z, self.shift = z, shift

    def _call_impl(self, t):
        z = self.z(t)
        return z + (self.shift if z.ndim == 1 else self.shift[:, None])


class _ImposeBeforeLastStage(_PostStep):
    """Runge-Kutta step that applies ``post_step`` before f(t + h, y_new) is evaluated.

    For a pair whose error estimate does not use f(t + h, y_new) (E[-1] = 0, as in
    Kutta-Merson) that evaluation only seeds the next step, so it is made once, at the
    imposed state: the method costs no extra right-hand side per step. The adaptive
    control is scipy's: the same safety factor, bounds and error norm.
    """

    def _step_impl(self):
        t, y = self.t, self.y
        min_step = 10 * np.abs(np.nextafter(t, np.inf) - t)
        h_abs = min(max(self.h_abs, min_step), self.max_step)
        K, A, B, C = self.K, self.A, self.B, self.C
        stages = self.n_stages
        rejected = False
        while True:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP
            t_new = min(t + h_abs, self.t_bound)
            h = t_new - t
            h_abs = abs(h)
            K[0] = self.f
            for s in range(1, stages):
                K[s] = self.fun(t + C[s] * h, y + h * (K[:s].T @ A[s, :s]))
            y_new = y + h * (K[:stages].T @ B)
            scale = self.atol + np.maximum(np.abs(y), np.abs(y_new)) * self.rtol
            error_norm = norm(h * (K[:stages].T @ self.E[:stages]) / scale)
            if error_norm < 1:
                factor = MAX_FACTOR if error_norm == 0 else min(
                    MAX_FACTOR, SAFETY * error_norm ** self.error_exponent)
                h_abs *= min(1.0, factor) if rejected else factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * error_norm ** self.error_exponent)
            rejected = True
        if self.post_step is not None:
            moved = self.post_step(t_new, y_new)
            y_new = y_new if moved is None else np.asarray(moved, dtype=float)
        K[stages] = self.fun(t_new, y_new)
        self.h_previous, self.y_old = h, y
        self.t, self.y, self.f, self.h_abs = t_new, y_new, K[stages], h_abs
        return True, None


INTEGRATORS = {
    "kutta_merson": type("HookedKuttaMerson", (_ImposeBeforeLastStage, KuttaMerson), {}),
    "RK45": type("HookedRK45", (_PostStep, RK45), {}),
    "DOP853": type("HookedDOP853", (_PostStep, DOP853), {}),
    "RK23": type("HookedRK23", (_PostStep, RK23), {}),
    "Radau": type("HookedRadau", (_PostStep, Radau), {}),
    "BDF": _HookedBDF,
    "LSODA": _HookedLSODA,
}


def make_solver(name: str, fun, t0: float, y0: np.ndarray, t_bound: float, *, rtol: float,
                atol: float, first_step: float | None = None, post_step=None):
    """A hooked solver of the named family, ready to ``step()`` from t0 towards t_bound."""
    options = {"rtol": rtol, "atol": atol}
    if first_step is not None and first_step > 0:
        options["first_step"] = min(first_step, t_bound - t0)
    solver = registered(INTEGRATORS, "integrator", name)(fun, t0, y0, t_bound, **options)
    solver.post_step = post_step
    return solver


def retarget(solver, t_bound: float) -> None:
    """Let a solver that reached its bound continue to a later one, keeping its history."""
    solver.t_bound = t_bound
    solver.status = "running"


#: the explicit Runge-Kutta pairs, from the registry: scipy's RungeKutta subclasses
EXPLICIT = tuple(name for name, cls in INTEGRATORS.items() if issubclass(cls, RungeKutta))


@functools.lru_cache(maxsize=None)  # a property of the tableau: computed once per process
def real_stability_limit(name: str) -> float:
    """The largest s with |R(-x)| <= 1 on (0, s] for an explicit Runge-Kutta integrator,
    R(z) = 1 + z b^T (I - z A)^-1 1 its stability function (from its tableau); inf for the
    implicit ones. A decaying mode exp(-k t) then limits the step to about s / k."""
    if name not in EXPLICIT:
        return np.inf
    cls = INTEGRATORS[name]
    A = np.zeros((cls.n_stages, cls.n_stages))
    A[:, :min(cls.n_stages, cls.A.shape[1])] = cls.A[:cls.n_stages, :cls.n_stages]
    B = cls.B
    ones = np.ones(cls.n_stages)

    def amplification(x):
        z = -x
        return abs(1 + z * B @ np.linalg.solve(np.eye(cls.n_stages) - z * A, ones))

    grid = np.linspace(1e-3, 10.0, 10001)
    beyond = next(x for x in grid if amplification(x) > 1 + 1e-12)
    lo, hi = beyond - 1e-3, beyond
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if amplification(mid) <= 1 + 1e-12 else (lo, mid)
    return lo
