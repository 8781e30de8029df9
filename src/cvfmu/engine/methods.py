"""Constraint-violation methods in matrix form: none, baumgarte, reimpose, eliminate.

All four share the *second approach* of the paper (except ``eliminate``, the first):
the speeds are integrated with accelerations from

    [M  G^T] [ u'] = [f    ]
    [G   0 ] [-l ]   [gamma]

written here without the saddle-point matrix as u' = a0 + M^-1 G^T (G M^-1 G^T)^+ (gamma - G a0),
a0 = M^-1 f. The same kinetic-energy-metric correction is the paper's removal-imposition
(Eqs. 23-24): u+ = u - M^-1 G^T (G M^-1 G^T)^+ (G u - g). With G = [-C I] it is Eq. (30);
the G form needs no C, so it survives the four-bar's toggle positions, and the
pseudo-inverse (a rank-revealing least-squares solve) keeps it defined where G itself
loses rank.

A large model's M and G come as :class:`~.sparse_metric.SparseMatrix` (their nonzeros over
the structure found at build time); :func:`mass_metric` then takes the sparse metric of
:mod:`.sparse_metric`, the native runtime's algorithm, and the methods below read the same.

A method object owns the layout of the integrated state y = [q, speeds, extra] and gives
the integrator its right-hand side ``rhs(t, y, w)`` and its ``post_step(t, y, w)`` hook, w
the input values held over the step.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs

from ..errors import ParameterError, StepFailure
from .model import Mechanism, registered
from .options import Option
from .rank import RANK_CUTOFF, WELL_CONDITIONED
from .sparse_metric import SparseMassMetric, SparseMatrix


class MassMetric:
    """The kinetic-energy metric at one configuration: solves with M and the correction

        dx = M^-1 G^T (G M^-1 G^T)^+ r.

    Fast path: W = G M^-1 G^T is factored once (Cholesky, m x m). Where W is singular or
    badly conditioned (G losing rank: redundant constraints, a bifurcation) the correction
    is the minimum-norm solution z of B^T z = r, B = L^-1 G^T (M = L L^T), by an SVD-based
    least-squares solve that stays defined and finite; then dx = L^-T z.
    """

    def __init__(self, M: np.ndarray, G: np.ndarray):
        # LAPACK's Cholesky directly: these matrices are tiny, and numpy's wrappers cost
        # more than the factorizations themselves
        self.M, self.G = M, G
        self.chol, info = dpotrf(M, lower=0, clean=1)
        if info != 0:
            raise StepFailure("mass matrix M is not positive definite")
        MinvGt = dpotrs(self.chol, G.T, lower=0)[0]
        W = G @ MinvGt
        self.gain = None  # M^-1 G^T W^-1 (n, m), where W is well conditioned
        self.lost_rank = 0  # constraint directions left free by the last correction
        if W.size:
            chol_W, info = dpotrf(W, lower=0, clean=1)  # also proves W positive definite
            d = np.diag(chol_W) ** 2
            if info == 0 and d.min() > WELL_CONDITIONED * d.max():
                self.gain = dpotrs(chol_W, MinvGt.T, lower=0)[0].T

    def solve(self, f: np.ndarray) -> np.ndarray:
        return dpotrs(self.chol, f, lower=0)[0]

    def correction(self, r: np.ndarray) -> np.ndarray:
        if self.gain is not None:
            return self.gain @ r
        L = self.chol.T  # M = L L^T
        B = np.linalg.solve(L, self.G.T)
        z, _, rank, _ = np.linalg.lstsq(B.T, r, rcond=RANK_CUTOFF)
        self.lost_rank = self.G.shape[0] - int(rank)
        return np.linalg.solve(L.T, z)

    def lost_directions(self) -> int:
        """The constraint directions the last correction left free (what a rank note
        counts)."""
        return self.lost_rank


def mass_metric(M, G, rows: int | None = None, cluster: bool = False):
    """The metric of M and G: :class:`MassMetric` of dense ones, or the sparse path's
    :class:`~.sparse_metric.SparseMassMetric` of a large model's, over G's first ``rows``
    rows, with ``cluster`` (the accelerations) leaving nearly dependent rows out together.
    The dense path reads neither: its G is the rows wanted, its pseudo-inverse decides."""
    if isinstance(M, SparseMatrix):
        return SparseMassMetric(M, G, rows, cluster)
    return MassMetric(M, G)


def as_dense(X):
    """A matrix as a numpy array (a sparse path's matrix made whole, for what needs one)."""
    return X.toarray() if isinstance(X, SparseMatrix) else X


def constrained_accelerations(M: np.ndarray, f: np.ndarray, G: np.ndarray,
                              gamma: np.ndarray) -> np.ndarray:
    """u' solving M u' = f + G^T l, G u' = gamma (Kane's Eqs. 8 + 12).

    The constraint forces can cancel most of M^-1 f (the tricycle's gyroscopic terms grow
    like u^2), which leaves a rounding error of eps |M^-1 f| in G u' - gamma. One step of
    iterative refinement on that residual brings it down to eps |u'|, so that the
    violation of the second approach stays constant, as Eq. (12) says it must.
    """
    metric = mass_metric(M, G, cluster=True)
    a0 = metric.solve(f)
    udot = a0 + metric.correction(gamma - G @ a0)
    return udot + metric.correction(gamma - G @ udot)


def impose(M: np.ndarray, G: np.ndarray, g: np.ndarray, u: np.ndarray,
           metric: MassMetric | None = None) -> np.ndarray:
    """Remove the old constraints, impose G u = g impulsively: Eqs. (23)-(24) in G form.

    A second, refining pass takes the residual of the first to the rounding level of
    G u itself.
    """
    metric = mass_metric(M, G) if metric is None else metric
    u = u - metric.correction(G @ u - g)
    return u - metric.correction(G @ u - g)


class Method:
    """A way to integrate one mechanism; subclasses differ in state, rhs and hook.

    State layout: y = [q (nq), speeds (n_speeds), own states of the method (n_own),
    the mechanism's quadratures (n_quad)].
    """

    name = ""
    #: the options this method reads (:class:`~cvfmu.engine.options.Option`), handed to its
    #: constructor as keywords
    options: tuple[Option, ...] = ()

    def __init__(self, mechanism: Mechanism):
        self.notes = []
        self.mech = mechanism
        self.nq = len(mechanism.coordinates)
        self.n = len(mechanism.speeds)
        self.m = len(mechanism.violations)
        self.n_quad = len(mechanism.quadratures)

    # layout --------------------------------------------------------------------------------
    @property
    def n_speeds(self) -> int:
        return self.n

    @property
    def n_own(self) -> int:
        return 0

    @property
    def size(self) -> int:
        return self.nq + self.n_speeds + self.n_own + self.n_quad

    def initial_state(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.concatenate([q, u, np.zeros(self.n_own + self.n_quad)])

    def quadratures(self, y: np.ndarray) -> np.ndarray:
        return y[self.size - self.n_quad:]

    def split(self, t: float, y: np.ndarray, w: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(q, u) with all n speeds, from the integrated state."""
        return y[:self.nq], y[self.nq:self.nq + self.n]

    # integration ---------------------------------------------------------------------------
    def rhs(self, t: float, y: np.ndarray, w: tuple) -> np.ndarray:
        q, u = self.split(t, y, w)
        qdot, M, f, G, gamma = self.mech.dynamics(t, q, u, w)
        target = self.acceleration_target(t, q, u, y, gamma, w)
        udot = constrained_accelerations(M, f, G, target)
        return np.concatenate([qdot, udot, self.own_rate(t, q, u, w),
                               self.quadrature_rates(t, q, u, w)])

    def acceleration_target(self, t, q, u, y, gamma, w) -> np.ndarray:
        return gamma

    def own_rate(self, t, q, u, w) -> np.ndarray:
        return np.zeros(0)

    def quadrature_rates(self, t, q, u, w) -> np.ndarray:
        return self.mech.quadrature_rates(t, q, u, w) if self.n_quad else np.zeros(0)

    def step_limit(self, integrator: str, stability_limit: float) -> tuple[float, str | None]:
        """(the largest stable step of an explicit integrator with this method, a note):
        no limit but the integrator's own, except where a method adds fast dynamics."""
        return math.inf, None

    post_step: Callable[[float, np.ndarray, tuple], np.ndarray | None] | None = None
    notes: list  # warnings for the user, in the order they arose (set per instance)
    energy_change = 0.0  # kinetic energy the last post_step removed [J]; only reimpose's moves


class NoSuppression(Method):
    """The second approach as it stands: Eqs. (8), (10), (12), violations left to drift."""

    name = "none"


class Baumgarte(Method):
    """Eq. (25): G u' = gamma - 2 alpha V - beta^2 int V dt, per constraint row.

    V is the G-form residual G u - g (for the tricycle the same as Eq. 13). The integrals
    of V are extra states, present only where some beta is nonzero.
    """

    name = "baumgarte"
    options = (Option("alpha", float, 0.0, "Baumgarte gain alpha", "1/s", per_constraint=True),
               Option("beta", float, 0.0, "Baumgarte gain beta", "1/s", per_constraint=True))

    def __init__(self, mechanism: Mechanism, alpha=0.0, beta=0.0):
        super().__init__(mechanism)
        self.alpha = gains("alpha", alpha, self.m)
        self.beta = gains("beta", beta, self.m)
        self._integral = bool(np.any(self.beta != 0.0))

    @property
    def n_own(self) -> int:
        return self.m if self._integral else 0

    def acceleration_target(self, t, q, u, y, gamma, w):
        G, g = self.mech.constraints(t, q, w)
        target = gamma - 2.0 * self.alpha * (G @ u - g)
        if self._integral:
            target = target - self.beta ** 2 * y[self.nq + self.n:self.nq + self.n + self.m]
        return target

    def step_limit(self, integrator, stability_limit):
        """V' = -2 alpha V - beta^2 int V decays at the rates of s^2 + 2 alpha s + beta^2 = 0;
        the fastest, k, limits an explicit step to about (its real stability limit) / k."""
        a, b = np.abs(self.alpha), np.abs(self.beta)
        rates = np.where(a * a >= b * b, a + np.sqrt(np.maximum(a * a - b * b, 0.0)), b)
        k = float(np.max(rates, initial=0.0))
        limit = stability_limit / k if k > 0 else math.inf
        if not math.isfinite(limit):
            return limit, None
        return limit, (f"Baumgarte gains make the violation decay at {k:.3g} 1/s: the explicit "
                       f"integrator {integrator} is stable only for steps up to about "
                       f"{limit:.4g} s, so it needs at least {1 / limit:.4g} steps per second "
                       f"of simulated time (Radau and BDF have no such limit)")

    def own_rate(self, t, q, u, w):
        if not self._integral:
            return np.zeros(0)
        G, g = self.mech.constraints(t, q, w)
        return G @ u - g


class Reimpose(Method):
    """The paper's new method: after every accepted step, u jumps onto G u = g (Eqs. 23-24).

    With ``project_positions`` the coordinates are first projected onto Phi(q) = 0 in the
    mass metric (Newton's method), then the speeds onto the constraints at the new q.
    """

    name = "reimpose"
    options = (Option("project_positions", bool, False,
                      "also project q onto Phi(q) = 0 (holonomic only)", exclusive=True),)

    def __init__(self, mechanism: Mechanism, project_positions: bool = False,
                 position_tol: float = 1e-14, max_newton: int = 20):
        super().__init__(mechanism)
        if project_positions and mechanism.holonomic(0.0, np.zeros(self.nq),
                                                     mechanism.input_start()) is None:
            raise ParameterError(f"`project_positions` needs holonomic constraints; "
                                 f"mechanism {mechanism.name!r} has none")
        self.project_positions = project_positions
        self.position_tol = position_tol
        self.max_newton = max_newton
        self.watch_rank = (not project_positions and mechanism.holonomic(
            0.0, np.zeros(self.nq), mechanism.input_start()) is not None)
        self.rank_lost_before = None  # ranks lost at the first step (None: not stepped yet)

    @staticmethod
    def _rank_note(t, lost, rows, first):
        if first:
            return (f"from the first step (t = {t:.4g} s) the constraints have rank "
                    f"{rows - lost} with {rows} rows: {lost} redundant (or the start is a "
                    f"singular position); the imposition leaves the redundant directions "
                    f"out (the minimum-norm correction in the mass metric)")
        return (f"at t = {t:.4g} s the constraints lost {lost} of their {rows} ranks (a "
                f"singular position): imposing the speeds alone cannot tell the branches "
                f"apart there and takes kinetic energy out at each such crossing; set "
                f"project_positions = true to hold the positions on Phi(q) = 0")

    def post_step(self, t: float, y: np.ndarray, w: tuple) -> np.ndarray:
        mech = self.mech
        q, u = self.split(t, y, w)
        if self.project_positions:
            q = self.project_coordinates(t, q, w)
        G, g = mech.constraints(t, q, w)
        M = mech.mass_matrix(t, q, w)
        metric = mass_metric(M, G)
        u_new = impose(M, G, g, u, metric)
        if self.watch_rank:
            first = self.rank_lost_before is None
            lost = metric.lost_directions()
            if lost > (0 if first else self.rank_lost_before):
                self.notes.append(self._rank_note(t, lost, G.shape[0], first))
            if first:  # rows redundant from the start: said, and watched beyond them
                self.rank_lost_before = lost
            elif lost > self.rank_lost_before:
                self.watch_rank = False  # a singular position: said once a run
        # KE(u) - KE(u+) as 1/2 (u - u+)^T M (u + u+): no cancellation of two large terms
        self.energy_change = 0.5 * (u - u_new) @ M @ (u + u_new)
        return np.concatenate([q, u_new, y[self.nq + self.n:]])

    def project_coordinates(self, t: float, q: np.ndarray, w: tuple) -> np.ndarray:
        """q+ = q - A M^-1 G_h^T (G_h M^-1 G_h^T)^+ Phi with G_h = Phi_q A, iterated to
        |Phi| <= tol: the position step is the image of a speed-space step in the mass
        metric (with q' = u simply M^-1 Phi_q^T ...)."""
        mech = self.mech
        M = mech.mass_matrix(t, q, w)  # metric frozen at the step's end
        A = mech.speed_map(t, q, w)
        sparse = isinstance(M, SparseMatrix)
        for _ in range(self.max_newton):
            Phi, Phi_q = mech.holonomic(t, q, w)
            if np.max(np.abs(Phi)) <= self.position_tol:
                return q
            if sparse:  # G_h = Phi_q A: the first rows of G (the derivation's), at this q
                dx = mass_metric(M, mech.constraints(t, q, w)[0], rows=len(Phi)).correction(Phi)
                q = q - (dx if A is None else A @ dx)
            elif A is None:
                q = q - MassMetric(M, Phi_q).correction(Phi)
            else:
                q = q - A @ MassMetric(M, Phi_q @ A).correction(Phi)
        Phi, _ = mech.holonomic(t, q, w)
        # Newton stalls at the rounding of Phi, which on the sparse path (a chain of tens of
        # metres) grows with the coordinates, as the native runtime allows
        size = max(1.0, float(np.max(np.abs(q)))) if sparse else 1.0
        if np.max(np.abs(Phi)) <= 100 * self.position_tol * size:
            return q
        raise StepFailure(f"position projection did not converge: max|Phi| = "
                          f"{np.max(np.abs(Phi)):.3e} after {self.max_newton} Newton steps")


class Eliminate(Method):
    """The paper's first approach: only the independent speeds u_I are integrated.

    u_D = G_D^-1 (g - G_I u_I) (Eq. 11 with C = -G_D^-1 G_I, D = G_D^-1 g), and Kane's
    constrained equations (8): (T^T M T) u_I' = T^T (f - M s), where T = du/du_I and
    s = [0; G_D^-1 gamma] collects the terms of u' that do not depend on u_I'.
    Undefined where G_D is singular (the four-bar's toggle positions): there the step
    fails with a message saying so.
    """

    name = "eliminate"
    # G_D counts as singular when |det G_D| / prod |columns| (1 for orthogonal columns,
    # 0 for dependent ones: Hadamard's ratio) falls below this
    singular_ratio = 1e-10

    def __init__(self, mechanism: Mechanism):
        super().__init__(mechanism)
        self.ind = list(mechanism.independent)
        self.dep = list(mechanism.dependent)

    @property
    def n_speeds(self) -> int:
        return self.n - self.m

    def initial_state(self, q, u):
        return np.concatenate([q, u[self.ind], np.zeros(self.n_quad)])

    def _dependent_solve(self, t, q, w, rhs):
        """G_D^-1 rhs, or a StepFailure where G_D is singular (C does not exist)."""
        G, g = self.mech.constraints(t, q, w)
        G = as_dense(G)  # the first approach has no sparse path
        G_D = G[:, self.dep]
        ratio = abs(np.linalg.det(G_D)) / np.prod(np.linalg.norm(G_D, axis=0))
        if not ratio > self.singular_ratio:
            raise StepFailure(f"eliminate: the dependent-speed block G_D is singular at "
                              f"t = {t:.6g} s (Hadamard ratio {ratio:.3g}); the first "
                              f"approach is undefined here, use method 'reimpose'")
        return G, g, np.linalg.solve(G_D, rhs(G, g))

    def split(self, t, y, w):
        q = y[:self.nq]
        u_I = y[self.nq:self.nq + self.n_speeds]
        G, g, u_D = self._dependent_solve(t, q, w, lambda G, g: g - G[:, self.ind] @ u_I)
        u = np.empty(self.n)
        u[self.ind], u[self.dep] = u_I, u_D
        return q, u

    def rhs(self, t, y, w):
        mech = self.mech
        q, u = self.split(t, y, w)
        p = len(self.ind)
        gamma = mech.gamma(t, q, u, w)
        # one solve gives C = -G_D^-1 G_I and the gamma part of u_D'
        _, _, X = self._dependent_solve(
            t, q, w, lambda G, g: np.column_stack([G[:, self.ind], gamma]))
        T = np.zeros((self.n, p))
        T[self.ind, range(p)] = 1.0
        T[self.dep] = -X[:, :p]
        shift = np.zeros(self.n)
        shift[self.dep] = X[:, p]
        M = as_dense(mech.mass_matrix(t, q, w))
        uidot = np.linalg.solve(T.T @ M @ T, T.T @ (mech.forces(t, q, u, w) - M @ shift))
        return np.concatenate([mech.qdot(t, q, u, w), uidot,
                               self.quadrature_rates(t, q, u, w)])


def gains(name: str, values, m: int) -> np.ndarray:
    """A per-constraint option's values: one number for all m constraints, or m numbers."""
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.size == 1:
        arr = np.full(m, float(arr[0]))
    if arr.shape != (m,):
        raise ParameterError(f"`{name}` must have one gain per constraint ({m}), got {values!r}")
    for a in arr:
        if not math.isfinite(a):
            raise ParameterError(f"`{name}` must be finite, got {values!r}")
    return arr


def make_method(name: str, mechanism: Mechanism, **options) -> Method:
    """The method object for ``name`` (one of :data:`METHODS`) with the options of any
    method (:func:`method_options`): it takes its own; another method's exclusive option,
    when set, is refused."""
    cls = registered(METHODS, "method", name)
    owners = method_options()
    for option_name, value in options.items():
        owner, option = owners[option_name]
        if option.exclusive and owner != name and value != option.default:
            raise ParameterError(f"`{option_name}` works with method {owner!r} only, "
                                 f"got method {name!r}")
    return cls(mechanism, **{o.name: options[o.name] for o in cls.options if o.name in options})


#: the methods by name
METHODS = {cls.name: cls for cls in (NoSuppression, Baumgarte, Reimpose, Eliminate)}


def method_options() -> dict[str, tuple[str, Option]]:
    """Every method's options: option name -> (the method that declares it, the option)."""
    return {o.name: (cls.name, o) for cls in METHODS.values() for o in cls.options}
