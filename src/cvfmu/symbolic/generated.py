"""A mechanism whose equations are generated code: what a symbolic model becomes.

:mod:`cvfmu.symbolic` derives a model once and prints it as a module of plain functions
(numpy and math only) with its layout as data (``LAYOUT``). This module turns such a module
into a :class:`~cvfmu.engine.model.Mechanism` class; it never imports sympy, so an FMU that
carries a generated module runs wherever numpy and scipy do.

A module of a large model (one with ``STRUCTURE``: the sparse path) becomes a
:class:`SparseGeneratedMechanism`, which hands the engine M, G, A and Phi_q as
:class:`~cvfmu.engine.sparse_metric.SparseMatrix` over that structure.
"""
from __future__ import annotations

import dataclasses
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import root

from ..engine import requirements
from ..engine.methods import as_dense
from ..engine.model import Mechanism, Signal, parameter, switch
from ..engine.sparse_metric import SparseMatrix, SparseStructure
from ..errors import ParameterError

#: the functions of a generated module, each with a ``<name>_constants(p)``
FUNCTIONS = ("qdot", "speed_map", "mass_matrix", "forces", "constraints", "gamma",
             "holonomic", "outputs", "dynamics")


def load_generated(path) -> type:
    """The mechanism class of the generated module at ``path``, loaded under a module name
    unique to its contents: the file is named by its content key, so two versions of one
    model live side by side in one process, and a module already loaded is not read again
    (pythonfmu runs an entry script again at every instantiation, when the folder the
    first instance was unpacked to may be gone)."""
    path = Path(path)
    module_name = f"_cvfmu_generated_{path.stem}"
    module = sys.modules.get(module_name)
    if module is None:
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[module_name] = module
    return mechanism_class_from_module(module)


_CLASSES: dict[str, type] = {}


def mechanism_class_from_module(module) -> type:
    """A Mechanism subclass (with its parameter dataclass) for a generated module."""
    key = module.__name__
    if key not in _CLASSES:
        _CLASSES[key] = _make_class(module)
    return _CLASSES[key]


def _make_class(module) -> type:
    layout = module.LAYOUT
    fields = [(p["name"], float, parameter(p["default"], p["unit"], p["description"],
                                           positive=p["positive"], minimum=p["minimum"],
                                           maximum=p["maximum"]))
              for p in layout["parameters"]]
    fields += [(e["name"], bool, switch(e["default"], f"effect {e['name']}: "
                                        f"{e['description']}", effect=e["name"]))
               for e in layout["effects"]]
    params = dataclasses.make_dataclass(f"{layout['name']}Parameters", fields)
    params.__doc__ = f"Parameters and effects of the symbolic model {layout['name']}."

    def signals(key):
        return tuple(Signal(s["name"], s["unit"], s["description"], s.get("start", 0.0),
                            s.get("number"), s.get("minimum"), s.get("maximum"))
                     for s in layout[key])

    sparse = getattr(module, "STRUCTURE", None)
    extra = {} if sparse is None else {"structure": SparseStructure(sparse)}
    return type(layout["name"], (GeneratedMechanism if sparse is None
                                 else SparseGeneratedMechanism,), {
        **extra, "__doc__": layout["description"], "name": layout["name"], "Parameters": params,
        "code": module, "layout": layout, "inputs": signals("inputs"),
        "coordinates": signals("coordinates"), "speeds": signals("speeds"),
        "violations": signals("violations"), "extra_outputs": signals("outputs"),
        "dependent": tuple(layout["dependent_speeds"]),
        "consistent_start_default": layout["consistent_start"]})


class GeneratedMechanism(Mechanism):
    """A mechanism whose M, f, G, g, gamma, Phi come from a generated module (:attr:`code`)."""

    code = None
    layout: dict = {}

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        values = tuple(float(getattr(p, d["name"])) for d in self.layout["parameters"])
        self.on = tuple(bool(getattr(p, e["name"])) for e in self.layout["effects"])
        code = self.code
        self.k = {name: getattr(code, f"{name}_constants")(values) for name in FUNCTIONS}
        self.n_holonomic = self.layout["n_holonomic"]

    # -- physics: each a call of the generated code ---------------------------------------------
    def mass_matrix(self, t, q, w):
        return self.code.mass_matrix(t, q, w, self.k["mass_matrix"])

    def forces(self, t, q, u, w):
        return self.code.forces(t, q, u, w, self.on, self.k["forces"])

    def qdot(self, t, q, u, w):
        return self.code.qdot(t, q, u, w, self.k["qdot"])

    def speed_map(self, t, q, w):
        return self.code.speed_map(t, q, w, self.k["speed_map"])

    def constraints(self, t, q, w):
        return self.code.constraints(t, q, w, self.k["constraints"])

    def gamma(self, t, q, u, w):
        return self.code.gamma(t, q, u, w, self.k["gamma"])

    def dynamics(self, t, q, u, w):
        return self.code.dynamics(t, q, u, w, self.on, self.k["dynamics"])

    def holonomic(self, t, q, w):
        if not self.n_holonomic:
            return None
        return self.code.holonomic(t, q, w, self.k["holonomic"])

    def outputs(self, t, q, u, w, wanted=None):
        values = self.code.outputs(t, q, u, w, self.on, self.k["outputs"])
        return {s.name: float(v) for s, v in zip(self.extra_outputs, values)
                if wanted is None or s.name in wanted}

    # -- inputs --------------------------------------------------------------------------------
    def active_inputs(self):
        rules = self.layout["input_effects"]
        return tuple(s for s, needs in zip(self.inputs, rules)
                     if needs is None or any(self.on[k] for k in needs))

    def effects_reading(self, name):
        needs = self.layout["input_effects"][[s.name for s in self.inputs].index(name)]
        return [self.layout["effects"][k]["name"] for k in needs or ()]

    def check_inputs(self, w):
        super().check_inputs(w)
        for spec, value in zip(self.layout["inputs"], w):
            declared = dict(unit=spec["unit"], minimum=spec["minimum"], maximum=spec["maximum"])
            if not requirements.accepts(float, value, **declared):
                raise ParameterError(requirements.refusal(
                    "input", spec["name"], requirements.requirement(float, **declared), value))

    # -- start -----------------------------------------------------------------------------------
    def consistent_start(self, q, u, w):
        """Close the holonomic constraints in the dependent coordinates (Newton's method from
        the given values), then solve the constraint rows for the dependent speeds."""
        q, u = np.array(q, dtype=float), np.array(u, dtype=float)
        dep_q = list(self.layout["dependent_coordinates"])
        names = [self.coordinates[i].name for i in dep_q]
        if self.n_holonomic and dep_q:
            def closure(x):
                trial = q.copy()
                trial[dep_q] = x
                return self.holonomic(0.0, trial, w)[0]

            def jacobian(x):
                trial = q.copy()
                trial[dep_q] = x
                return as_dense(self.holonomic(0.0, trial, w)[1])[:, dep_q]

            sol = root(closure, q[dep_q], jac=jacobian, tol=1e-14)
            residual = float(np.max(np.abs(closure(sol.x))))
            if not residual <= 1e-10:
                fixed = ", ".join(f"{s.name} = {v:.6g}" for i, (s, v) in
                                  enumerate(zip(self.coordinates, q)) if i not in dep_q)
                raise ParameterError(
                    f"the holonomic constraints cannot be closed in "
                    f"{', '.join(names)} with {fixed} (largest |Phi| = {residual:.3g} after "
                    f"Newton's method); change the start values or the parameters")
            q[dep_q] = sol.x
        if self.dependent:
            u = self._dependent_speeds(q, u, w)
        return q, u

    def _dependent_speeds(self, q, u, w):
        """u with u_D = G_D^-1 (g - G_I u_I)."""
        dep_u = list(self.dependent)
        G, g = self.constraints(0.0, q, w)
        ind = [i for i in range(len(u)) if i not in dep_u]
        G_D = G[:, dep_u]
        if not np.linalg.matrix_rank(G_D) == len(dep_u):
            raise self._singular_dependent()
        u[dep_u] = np.linalg.solve(G_D, g - G[:, ind] @ u[ind])
        return u

    def _singular_dependent(self) -> ParameterError:
        return ParameterError(
            f"the constraints cannot be solved for the dependent speeds "
            f"{', '.join(self.speeds[i].name for i in self.dependent)} at the start (their "
            f"columns of G are singular there); start elsewhere or choose other "
            f"dependent speeds")

    def check_start(self, q, w) -> None:
        """Raise ParameterError if M is not positive definite at q (a singular model)."""
        M = self.mass_matrix(0.0, q, w)
        if not np.all(np.isfinite(M)) or not np.allclose(M, M.T, rtol=1e-10, atol=1e-14 *
                                                         max(1.0, float(np.abs(M).max()))):
            raise ParameterError("the mass matrix at the start is not finite and symmetric")
        self._check_eigenvalues(np.linalg.eigvalsh(M))

    @staticmethod
    def _check_eigenvalues(eig) -> None:
        if not eig.min() > 1e-12 * max(eig.max(), math.ulp(1.0)):
            raise ParameterError(f"the mass matrix is singular at the start "
                                 f"(eigenvalues {', '.join(f'{e:.3g}' for e in eig)}); every "
                                 f"speed needs inertia (a massless body or a speed that moves "
                                 f"nothing?)")


class SparseGeneratedMechanism(GeneratedMechanism):
    """A generated mechanism on the sparse path: its module returns M, G, A and Phi_q as
    nonzeros, handed on as SparseMatrix over :attr:`structure`; the violation measure, the
    start's dependent speeds and the start's check of M read that structure too."""

    structure: SparseStructure = None

    def _M(self, values):
        return SparseMatrix(values, self.structure.metric.M, self.structure.metric)

    def _G(self, values):
        return SparseMatrix(values, self.structure.metric.G, self.structure.metric)

    def mass_matrix(self, t, q, w):
        return self._M(super().mass_matrix(t, q, w))

    def constraints(self, t, q, w):
        G, g = super().constraints(t, q, w)
        return self._G(G), g

    def speed_map(self, t, q, w):
        return SparseMatrix(super().speed_map(t, q, w), self.structure.A)

    def holonomic(self, t, q, w):
        if not self.n_holonomic:
            return None
        Phi, Phi_q = super().holonomic(t, q, w)
        return Phi, SparseMatrix(Phi_q, self.structure.Phi_q)

    def dynamics(self, t, q, u, w):
        qd, M, f, G, gamma = super().dynamics(t, q, u, w)
        return qd, self._M(M), f, self._G(G), gamma

    def violation_and_residual(self, t, q, u, w):
        """V = G_D^-1 (G u - g) through the sparse metric of (identity, G_D): G_D^-1 r, or
        its minimum-norm value over the rows kept where G_D loses rank (native's rule)."""
        G, g = self.constraints(t, q, w)
        residual = G @ u - g
        return self.structure.dependent_solve(G, residual)[0], residual

    def _dependent_speeds(self, q, u, w):
        """u_D = G_D^-1 (g - G_I u_I) = u_D + G_D^-1 (g - G u), where G_D keeps its rank (no
        pivot of G_D G_D^T below RANK_CUTOFF^2 of the largest)."""
        G, g = self.constraints(0.0, q, w)
        step, lost = self.structure.dependent_solve(G, g - G @ u)
        if lost:
            raise self._singular_dependent()
        u = u.copy()
        u[list(self.dependent)] += step
        return u

    def check_start(self, q, w) -> None:
        """As the dense check, with M's eigenvalues found block by block."""
        M = self.mass_matrix(0.0, q, w)
        csr = M.tocsr()
        atol = 1e-14 * max(1.0, float(np.abs(M.values).max(initial=0.0)))
        # np.allclose(M, M.T, rtol=1e-10, atol) of the dense check, on the nonzeros
        if not np.all(np.isfinite(M.values)) or \
                (abs(csr - csr.T) - 1e-10 * abs(csr.T)).max() > atol:
            raise ParameterError("the mass matrix at the start is not finite and symmetric")
        self._check_eigenvalues(self.structure.block_eigenvalues(M))
