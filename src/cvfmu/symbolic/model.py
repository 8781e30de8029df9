"""A symbolic model: a mechanism's equations in sympy, derived once into the matrix form.

Two ways in, one result (:class:`Equations`):

* :meth:`Model.from_system`: a ``sympy.physics.mechanics.System`` (bodies, joints, loads,
  kinematic differential equations, holonomic and nonholonomic constraints). Kane's
  equations of the *unconstrained* system (every speed independent, constraints left out)
  give M and f.
* :meth:`Model.from_equations`: M, f, q' = A u + b and the constraints given directly (the
  DAE test problems print them).

From either: G u = g from dPhi/dt = Phi_q (A u + b) + Phi_t = 0 (G = Phi_q A,
g = -(Phi_q b + Phi_t)) and the velocity constraints (G = d/du, g = -(value at u = 0));
gamma = dg/dt - (dG/dt) u along q' = A u + b, with inputs held constant over a step.
Every model problem is found here, before anything is generated, and raised as one
:class:`ModelError` naming the model, the item and what is expected.
"""
from __future__ import annotations

import dataclasses
import hashlib
import keyword
from typing import Mapping, Sequence

import sympy as sm
import sympy.physics.mechanics as me

from ..engine.simulation import reserved_names
from ..errors import ParameterError
from .declarations import Effect, Input, Output, Parameter, _name

t = me.dynamicsymbols._t

class ModelError(ParameterError):
    """A symbolic model is not well formed; the message names the model and the item."""


@dataclasses.dataclass
class Equations:
    """The matrix form of a model, in plain symbols (see :data:`Model.layout_symbols`)."""

    qdot: sm.Matrix        # (nq,) q' = A u + b
    A: sm.Matrix           # (nq, n)
    M: sm.Matrix           # (n, n)
    f: sm.Matrix           # (n,) without effects
    effect_forces: list    # per effect, (n,) generalized forces added when it is on
    G: sm.Matrix           # (m, n), holonomic rows first
    g: sm.Matrix           # (m,)
    gamma: sm.Matrix       # (m,)
    Phi: sm.Matrix         # (h,)
    Phi_q: sm.Matrix       # (h, nq)
    outputs: list          # expressions, one per Output


class Model:
    """A mechanism described with sympy, ready to be derived and generated.

    Parameters (keywords of both constructors)
    ------------------------------------------
    name : str
        The model name: the FMU is ``<name>.fmu`` (a Python identifier).
    parameters : sequence of Parameter
        Every constant symbol the equations use, with default, unit and range.
    inputs : sequence of Input
        Specified quantities a host sets (a torque, a steering angle).
    outputs : sequence of Output
        Named expressions (a point's coordinate, an energy).
    effects : sequence of Effect
        Named groups of loads a scene switches on; off, they cost nothing.
    start : mapping of coordinate or speed to value
        Start values; the others start at 0.
    dependent_speeds : sequence of speeds, one per constraint row
        The u_k that ``consistent_start`` completes and the violation measures V_k name.
    dependent_coordinates : sequence of coordinates, one per holonomic constraint
        The q that ``consistent_start`` completes from the others by Newton's method.
    units, descriptions : mapping of coordinate or speed to str
        Unit and meaning of each coordinate and speed (shown in the FMU).
    description : str
        One line about the model.
    consistent_start : bool, optional
        Whether the FMU completes the dependent q and u by default (default: where there
        are constraints).
    default_experiment : (start, stop, step)
        The FMU's default experiment [s].
    """

    def __init__(self, name: str, *, q, u, kinematics, M=None, f=None, system=None,
                 holonomic=(), nonholonomic=(), parameters: Sequence[Parameter] = (),
                 inputs: Sequence[Input] = (), outputs: Sequence[Output] = (),
                 effects: Sequence[Effect] = (), start: Mapping | None = None,
                 dependent_speeds=(), dependent_coordinates=(), units: Mapping | None = None,
                 descriptions: Mapping | None = None, description: str = "",
                 consistent_start: bool | None = None,
                 default_experiment: tuple[float, float, float] = (0.0, 10.0, 0.01)):
        self.name = name
        self.q, self.u = list(q), list(u)
        self.kinematics = kinematics  # q' as expressions in u (dynamicsymbols)
        self.M, self.f, self.system = M, f, system
        self.holonomic = sm.Matrix(list(holonomic))
        self.nonholonomic = sm.Matrix(list(nonholonomic))
        self.parameters, self.inputs = list(parameters), list(inputs)
        self.outputs, self.effects = list(outputs), list(effects)
        self.start = dict(start or {})
        self.dependent_speeds = list(dependent_speeds)
        self.dependent_coordinates = list(dependent_coordinates)
        self.units, self.descriptions = dict(units or {}), dict(descriptions or {})
        self.description = description or f"symbolic model {name}"
        self.default_experiment = tuple(float(v) for v in default_experiment)
        n_constraints = len(self.holonomic) + len(self.nonholonomic)
        self.consistent_start = (n_constraints > 0 if consistent_start is None
                                 else consistent_start)
        self._check_declarations()

    # -- the two ways in ----------------------------------------------------------------------
    @classmethod
    def from_system(cls, name: str, system: me.System, **declarations) -> "Model":
        """A model from a sympy.physics.mechanics System (its loads are always on)."""
        q, u = list(system.q), list(system.u)
        _require_dynamicsymbols(name, q, u)
        kinematics = _solve_kinematics(name, sm.Matrix(system.kdes), q)
        return cls(name, q=q, u=u, kinematics=kinematics, system=system,
                   holonomic=list(system.holonomic_constraints),
                   nonholonomic=list(system.nonholonomic_constraints), **declarations)

    @classmethod
    def from_equations(cls, name: str, *, q, u, M, f, qdot=None, holonomic=(),
                       nonholonomic=(), **declarations) -> "Model":
        """A model from explicit expressions: M(q, t) u' = f(q, u, t), q' = qdot (default
        u), holonomic constraints Phi(q, t) = 0 and velocity constraints linear in u."""
        q, u = list(q), list(u)
        _require_dynamicsymbols(name, q, u)
        qdot = sm.Matrix(list(u) if qdot is None else list(qdot))
        M, f = sm.Matrix(M), sm.Matrix(list(f))
        for what, shape, want in (("M", M.shape, (len(u), len(u))), ("f", f.shape, (len(u), 1)),
                                  ("qdot", qdot.shape, (len(q), 1))):
            if shape != want:
                raise ModelError(f"model {name!r}: `{what}` must be {want[0]} x {want[1]} (one "
                                 f"row per {'speed' if what != 'qdot' else 'coordinate'}), "
                                 f"got {shape[0]} x {shape[1]}")
        return cls(name, q=q, u=u, kinematics=dict(zip([s.diff(t) for s in q], qdot)),
                   M=M, f=f, holonomic=holonomic, nonholonomic=nonholonomic, **declarations)

    # -- names and checks ---------------------------------------------------------------------
    def problem(self, text: str) -> ModelError:
        return ModelError(f"model {self.name!r}: {text}")

    @property
    def coordinate_names(self) -> list[str]:
        return [_name(s) for s in self.q]

    @property
    def speed_names(self) -> list[str]:
        return [_name(s) for s in self.u]

    def violation_names(self) -> list[str]:
        """V_k per constraint row, k the 1-based index of its dependent speed (the paper's)."""
        number = _positions(self.u)
        return [f"V{number[s] + 1}" for s in self.dependent_speeds]

    def _check_declarations(self):
        if not _plain_identifier(self.name):
            raise self.problem("the name must be an ASCII Python identifier, not a keyword "
                               "(it names the FMU, its entry class and its model identifier)")
        m = len(self.holonomic) + len(self.nonholonomic)
        if len(self.dependent_speeds) != m:
            raise self.problem(f"`dependent_speeds` must name one speed per constraint row "
                               f"({m}), got {len(self.dependent_speeds)}")
        if len(self.dependent_coordinates) != len(self.holonomic):  # a host may ask for it
            raise self.problem(f"`dependent_coordinates` must name one coordinate per "
                               f"holonomic constraint ({len(self.holonomic)}), got "
                               f"{len(self.dependent_coordinates)}")
        for what, chosen, pool in (("dependent_speeds", self.dependent_speeds, self.u),
                                   ("dependent_coordinates", self.dependent_coordinates, self.q)):
            members = set(pool)
            for s in chosen:
                if s not in members:
                    raise self.problem(f"`{what}` names {_name(s)}, which is not one of "
                                       f"{', '.join(_name(p) for p in pool)}")
        states = set(self.q) | set(self.u)
        for s in self.start:
            if s not in states:
                raise self.problem(f"start value for {_name(s)}, which is neither a "
                                   f"coordinate nor a speed")
        for e in self.effects:
            if self.system is not None and e.forcing is not None:
                raise self.problem(f"effect {e.name!r} gives `forcing`; a model made from a "
                                   f"System takes an effect's `loads`")
            if self.system is None and e.loads:
                raise self.problem(f"effect {e.name!r} gives `loads`; a model made from "
                                   f"explicit equations takes an effect's `forcing` (one "
                                   f"generalized force per speed)")
            if e.forcing is not None and len(list(e.forcing)) != len(self.u):
                raise self.problem(f"effect {e.name!r}: `forcing` must have one entry per "
                                   f"speed ({len(self.u)}), got {len(list(e.forcing))}")
        self._check_names()

    def _check_names(self):
        number = _positions(self.u)
        names = (self.coordinate_names + self.speed_names + [p.name for p in self.parameters]
                 + [i.name for i in self.inputs] + [o.name for o in self.outputs]
                 + [e.name for e in self.effects])
        derived = (self.violation_names() + [f"{s}_0" for s in self.coordinate_names
                                             + self.speed_names]
                   + [f"{g}{number[s] + 1}" for s in self.dependent_speeds
                      for g in ("alpha", "beta")])
        seen, reserved = set(), reserved_names()
        for name in names:
            if not _plain_identifier(name):
                raise self.problem(f"the name {name!r} is not an ASCII identifier or is a "
                                   f"Python keyword (FMI variable names must be identifiers)")
            if name in seen:
                raise self.problem(f"the name {name!r} is used twice")
            if name in reserved:  # the FMU's own names: cvfmu.fmi.interface
                raise self.problem(f"the name {name!r} clashes with the FMU variable "
                                   f"{name!r} that every cvfmu mechanism has")
            if name in derived:
                raise self.problem(f"the name {name!r} clashes with the FMU variable "
                                   f"{name!r} made for this model (start values <q>_0, "
                                   f"violations V<k>, gains alpha<k>/beta<k>)")
            seen.add(name)

    # -- content key ----------------------------------------------------------------------------
    def content_key(self) -> str:
        """A hash of everything the derivation reads: the same model gives the same key."""
        parts = [self.name, self.description, self.q, self.u, sorted(
            (str(k), v) for k, v in self.kinematics.items()), self.M, self.f, self.holonomic,
            self.nonholonomic, [dataclasses.astuple(p) for p in self.parameters],
            [dataclasses.astuple(i) for i in self.inputs],
            [(o.name, o.expression, o.unit, o.description) for o in self.outputs],
            [(e.name, e.description, e.default, e.forcing, [_load_key(ld, self.frame)
                                                             for ld in e.loads])
             for e in self.effects],
            sorted((str(k), v) for k, v in self.start.items()), self.dependent_speeds,
            self.dependent_coordinates, sorted((str(k), v) for k, v in self.units.items()),
            sorted((str(k), v) for k, v in self.descriptions.items()), self.consistent_start]
        if self.system is not None:
            parts.append(_system_key(self.system))
        return hashlib.sha256(_srepr(parts).encode()).hexdigest()

    @property
    def frame(self):
        return None if self.system is None else self.system.frame

    # -- derivation -------------------------------------------------------------------------------
    def derive(self) -> Equations:
        """M, f, effect forces, G, g, gamma, Phi, Phi_q and the outputs, in plain symbols.

        A, M, G and Phi_q are sparse matrices: each row is differentiated in the symbols it
        holds and every product runs over the nonzeros, so a model of hundreds of bodies
        (a few symbols per constraint row) derives in seconds; the nonzeros are the
        structure the printers and the runtimes read."""
        qd = self.kinematics
        qdot = sm.Matrix([qd[s.diff(t)] for s in self.q])
        A = _jacobian(qdot, self.u)
        b = qdot.xreplace({s: 0 for s in self.u})  # exact atoms: no subs search
        if self.system is not None:
            M, f = self._kane(_system_loads(self.system))
            effect_forces = [self._generalized_forces(e.loads) for e in self.effects]
        else:
            M, f = self.M, self.f
            effect_forces = [sm.Matrix(list(e.forcing)) if e.forcing is not None
                             else sm.zeros(len(self.u), 1) for e in self.effects]
        M = sm.SparseMatrix(M)
        Phi = self.holonomic.xreplace(qd)
        Phi_q = _jacobian(Phi, self.q)
        G_h = _product(Phi_q, A)
        held = self.q + [i.symbol for i in self.inputs]  # inputs: constant over a step
        g_h = (-(_product(Phi_q, b) + _explicit_time_derivative(Phi, held)) if len(Phi)
               else sm.zeros(0, 1))
        nh = self.nonholonomic.xreplace(qd)
        G_n = _jacobian(nh, self.u)
        self._check_linear(nh, G_n)
        g_n = -nh.xreplace({s: 0 for s in self.u}) if len(nh) else sm.zeros(0, 1)
        G = G_h.col_join(G_n)
        g = sm.Matrix(g_h).col_join(g_n)
        # (dG/dt) u row by row as the rate of G u with u held: one derivative per row, not
        # one per entry of G
        Gu = _product(G, sm.Matrix(self.u))
        gamma = sm.Matrix([self._rate(g[i]) - self._rate(Gu[i]) for i in range(G.rows)])
        outputs = [sm.sympify(o.expression) for o in self.outputs]
        if self.system is not None:
            outputs = [sm.sympify(e).subs(qd) for e in outputs]
        equations = Equations(qdot, A, M, f, effect_forces, G, g, gamma, Phi, Phi_q, outputs)
        self._check_dependencies(equations)
        return self._to_plain(equations)

    def _check_dependencies(self, eq: Equations) -> None:
        """M, A, G, g and Phi are functions of q and t (and parameters, inputs): never of u."""
        speeds = set(self.u)
        for what, mat in (("the mass matrix M", eq.M), ("the kinematics q' = A u + b (A)", eq.A),
                          ("the constraints' G", eq.G), ("the constraints' g", eq.g),
                          ("the holonomic constraints", eq.Phi)):
            found = set().union(*(e.atoms(sm.Function) for e in _nonzeros(mat))) & speeds \
                if len(mat) else set()
            if found:
                s = sorted(map(_name, found))[0]
                raise self.problem(f"{what} depends on the speed {s}; it may depend on q, t, "
                                   f"parameters and inputs only (q' must be linear in u)")

    def _kane(self, loads):
        """M and f of the unconstrained system: Kane's equations, every speed independent."""
        system = self.system
        kdes = [s.diff(t) - self.kinematics[s.diff(t)] for s in self.q]
        kane = me.KanesMethod(system.frame, q_ind=self.q, u_ind=self.u, kd_eqs=kdes,
                              bodies=list(system.bodies), forcelist=list(loads))
        kane.kanes_equations(list(system.bodies), list(loads))
        return kane.mass_matrix, kane.forcing

    def _generalized_forces(self, loads) -> sm.Matrix:
        """sum over the loads of (partial velocity) . (force): the loads' share of f."""
        frame, qd = self.system.frame, self.kinematics
        total = sm.zeros(len(self.u), 1)
        for load in loads:
            where, vector = (load.location, load.vector) if hasattr(load, "location") \
                else load
            velocity = (where.vel(frame) if isinstance(where, me.Point)
                        else where.ang_vel_in(frame)).subs(qd)
            partials = me.partial_velocity([velocity], self.u, frame)[0]
            total += sm.Matrix([p.dot(vector) for p in partials])
        return total.subs(qd)

    def _rate(self, expr):
        """d/dt along q' = A u + b, explicit time included, the speeds u held (for the rate
        of G u); inputs constant over a step."""
        qd = self.kinematics
        present = expr.atoms(sm.core.function.AppliedUndef)
        rate = sum((_diff(expr, s) * qd[s.diff(t)] for s in self.q if s in present),
                   sm.S.Zero)
        held = self.q + self.u + [i.symbol for i in self.inputs]
        return rate + _explicit_time_derivative(sm.Matrix([expr]), held)[0]

    def _check_linear(self, nh, G_n):
        for (i, j), entry in sorted(G_n.todok().items()):
            for s in self.u:
                d = sm.diff(entry, s)
                if d != 0 and sm.simplify(d) != 0:
                    raise self.problem(f"velocity constraint {i + 1} ({nh[i]} = 0) is not "
                                       f"linear in the speeds: d/d{_name(s)} of its "
                                       f"coefficient of {_name(self.u[j])} is {d}")

    # -- plain symbols ------------------------------------------------------------------------------
    def layout_symbols(self) -> dict:
        """Each model quantity -> the plain symbol the generated code names it by."""
        table = {t: sm.Symbol("_t")}
        table.update({s: sm.Symbol(f"_q{i}") for i, s in enumerate(self.q)})
        table.update({s: sm.Symbol(f"_u{i}") for i, s in enumerate(self.u)})
        table.update({p.symbol: sm.Symbol(f"_p{i}") for i, p in enumerate(self.parameters)})
        table.update({i.symbol: sm.Symbol(f"_w{k}") for k, i in enumerate(self.inputs)})
        table.update({e.on: sm.Symbol(f"_e{k}") for k, e in enumerate(self.effects)})
        return table

    def _to_plain(self, eq: Equations) -> Equations:
        table = self.layout_symbols()
        functions = {k: v for k, v in table.items() if not isinstance(k, sm.Symbol)}
        symbols = {k: v for k, v in table.items() if isinstance(k, sm.Symbol)}
        allowed = set(table.values())

        def plain(expr, what):
            expr = sm.sympify(expr).xreplace(functions).xreplace(symbols)
            if expr.has(sm.Derivative):
                d = next(iter(expr.atoms(sm.Derivative)))
                raise self.problem(f"{what} contains the derivative {d}: write q' through "
                                   f"the kinematics and u' nowhere")
            for f in expr.atoms(sm.core.function.AppliedUndef):
                raise self.problem(f"{what} uses the dynamicsymbol {_name(f)}(t), which is "
                                   f"neither a coordinate, speed nor input of the model")
            unknown = expr.free_symbols - allowed
            if unknown:
                s = sorted(map(str, unknown))[0]
                raise self.problem(f"{what} uses the symbol {s}, which is neither a "
                                   f"coordinate, speed, parameter, input nor time (declare it "
                                   f"as a Parameter or an Input)")
            return expr

        def matrix(mat, what):
            if isinstance(mat, sm.SparseMatrix):  # the nonzeros only
                return sm.SparseMatrix(mat.rows, mat.cols, {
                    k: plain(e, what) for k, e in mat.todok().items()})
            return sm.Matrix(mat.rows, mat.cols, [plain(e, what) for e in mat])

        names = [o.name for o in self.outputs]
        return Equations(
            qdot=matrix(eq.qdot, "the kinematics q'"), A=matrix(eq.A, "the kinematics q'"),
            M=matrix(eq.M, "the mass matrix M"), f=matrix(eq.f, "the forces f"),
            effect_forces=[matrix(fe, f"the loads of effect {e.name!r}")
                           for fe, e in zip(eq.effect_forces, self.effects)],
            G=matrix(eq.G, "the constraints"), g=matrix(eq.g, "the constraints"),
            gamma=matrix(eq.gamma, "the constraints"),
            Phi=matrix(eq.Phi, "the holonomic constraints"),
            Phi_q=matrix(eq.Phi_q, "the holonomic constraints"),
            outputs=[plain(e, f"output {n!r}") for e, n in zip(eq.outputs, names)])

    # -- the layout the generated module carries, as plain data -----------------------------------
    def layout(self) -> dict:
        def signal(s, kind):
            name = _name(s)
            return {"name": name, "unit": self.units.get(s, ""),
                    "description": self.descriptions.get(s, f"{kind} {name}"),
                    "start": float(self.start.get(s, 0.0))}

        speed, coordinate = _positions(self.u), _positions(self.q)
        return {
            "name": self.name, "description": self.description,
            "coordinates": [signal(s, "coordinate") for s in self.q],
            "speeds": [signal(s, "speed") for s in self.u],
            "violations": [{"name": v, "number": speed[s] + 1,
                            "unit": self.units.get(s, ""),
                            "description": f"violation measure of constraint {k + 1} "
                                           f"(dependent speed {_name(s)})"}
                           for k, (v, s) in enumerate(zip(self.violation_names(),
                                                          self.dependent_speeds))],
            "dependent_speeds": [speed[s] for s in self.dependent_speeds],
            "dependent_coordinates": [coordinate[s] for s in self.dependent_coordinates],
            "n_holonomic": len(self.holonomic),
            "consistent_start": self.consistent_start,
            "parameters": [{"name": p.name, "default": float(p.default), "unit": p.unit,
                            "description": p.description or p.name, "positive": p.positive,
                            "minimum": p.minimum, "maximum": p.maximum}
                           for p in self.parameters],
            "inputs": [{"name": i.name, "unit": i.unit, "description": i.description or i.name,
                        "start": float(i.start), "minimum": i.minimum, "maximum": i.maximum}
                       for i in self.inputs],
            "outputs": [{"name": o.name, "unit": o.unit, "description": o.description or o.name}
                        for o in self.outputs],
            "effects": [{"name": e.name, "description": e.description or e.name,
                         "default": bool(e.default)} for e in self.effects],
        }



def _plain_identifier(name: str) -> bool:
    return name.isidentifier() and name.isascii() and not keyword.iskeyword(name)


def _require_dynamicsymbols(name, q, u) -> None:
    """Coordinates and speeds must be functions of time (their q' is what moves them)."""
    for s in list(q) + list(u):
        if not isinstance(getattr(s, "func", None), sm.core.function.UndefinedFunction):
            raise ModelError(f"model {name!r}: {s} must be a dynamicsymbol (a function of time, "
                             f"sympy.physics.mechanics.dynamicsymbols), not a plain symbol")


def _system_loads(system) -> list:
    """The System's loads and those of its actuators (springs, dampers)."""
    return list(system.loads) + [load for actuator in system.actuators
                                 for load in actuator.to_loads()]


def _solve_kinematics(name, kdes: sm.Matrix, q) -> dict:
    """q' as expressions in u from kinematic differential equations linear in q'."""
    qd = [s.diff(t) for s in q]
    if len(kdes) != len(q):
        raise ModelError(f"model {name!r}: {len(kdes)} kinematic differential equations for "
                         f"{len(q)} coordinates; one per coordinate is needed")
    K = kdes.jacobian(qd)
    rest = kdes.subs({d: 0 for d in qd})
    if K.det() == 0:
        raise ModelError(f"model {name!r}: the kinematic differential equations cannot be "
                         f"solved for q' (singular in q')")
    solution = -K.LUsolve(rest)
    return {d: sm.simplify(e) if e.count_ops() < 40 else e for d, e in zip(qd, solution)}


def _nonzeros(mat) -> list:
    return list(mat.todok().values())


def _jacobian(rows: sm.Matrix, symbols) -> sm.SparseMatrix:
    """d rows / d symbols, each row differentiated only in the symbols it holds."""
    index = {s: k for k, s in enumerate(symbols)}
    entries = {}
    for i, expr in enumerate(rows):
        held = (expr.atoms(sm.core.function.AppliedUndef) | expr.free_symbols) & index.keys()
        for s in sorted(held, key=index.get):
            d = _diff(expr, s)
            if d != 0:
                entries[i, index[s]] = d
    return sm.SparseMatrix(len(rows), len(symbols), entries)


def _positions(symbols) -> dict:
    """Each symbol's index (a dictionary: list.index compares sympy objects one by one, which
    costs seconds over the hundreds of coordinates of a large model)."""
    return {s: i for i, s in enumerate(symbols)}


def _diff(expr, s):
    """d expr / d s; a function of time s stands in for a symbol while it is differentiated
    (the same result as sympy's diff, which does that through a much slower search)."""
    if not isinstance(s, sm.core.function.AppliedUndef):
        return sm.diff(expr, s)
    stand_in = sm.Dummy()
    return sm.diff(expr.xreplace({s: stand_in}), stand_in).xreplace({stand_in: s})


def _product(a: sm.SparseMatrix, b) -> sm.SparseMatrix:
    """a b over the nonzeros of a and b (b sparse, or a dense column)."""
    b = sm.SparseMatrix(b)
    by_row = {}
    for (k, j), e in b.todok().items():
        by_row.setdefault(k, []).append((j, e))
    terms = {}
    for (i, k), e in sorted(a.todok().items()):
        for j, f in by_row.get(k, ()):
            terms.setdefault((i, j), []).append(e * f)
    entries = {key: sm.Add(*parts) for key, parts in terms.items()}
    return sm.SparseMatrix(a.rows, b.cols, {k: v for k, v in entries.items() if v != 0})


def _explicit_time_derivative(Phi: sm.Matrix, q) -> sm.Matrix:
    """d/dt of Phi(q(t), t) holding the functions q fixed (the rheonomic part Phi_t)."""
    frozen = {s: sm.Symbol(f"_frozen_{i}") for i, s in enumerate(q)}
    back = {v: k for k, v in frozen.items()}
    return Phi.xreplace(frozen).diff(t).xreplace(back)


def _srepr(obj) -> str:
    if isinstance(obj, (list, tuple)):
        return "[" + ", ".join(_srepr(o) for o in obj) + "]"
    if isinstance(obj, (sm.Basic, sm.MatrixBase)):
        return sm.srepr(obj)
    return repr(obj)


def _vector_key(vector, frame) -> str:
    if vector == 0:
        return "0"
    return sm.srepr(vector.to_matrix(frame))


def _load_key(load, frame) -> str:
    where, vector = (load.location, load.vector) if hasattr(load, "location") else load
    kind = "point" if isinstance(where, me.Point) else "frame"
    motion = where.vel(frame) if kind == "point" else where.ang_vel_in(frame)
    return f"{kind}:{where.name}:{_vector_key(vector, frame)}:{_vector_key(motion, frame)}"


def _system_key(system: me.System) -> str:
    """What Kane's equations of a System read: each body's mass, inertia, velocity and
    angular velocity in the Newtonian frame, and each load."""
    N = system.frame
    parts = [sm.srepr(sm.Matrix(list(system.kdes)))]
    for body in system.bodies:
        parts.append(f"{type(body).__name__}:{body.name}:{sm.srepr(body.mass)}:"
                     f"{_vector_key(body.masscenter.vel(N), N)}")
        if isinstance(body, me.RigidBody):
            parts.append(sm.srepr(body.central_inertia.to_matrix(body.frame)))
            parts.append(_vector_key(body.frame.ang_vel_in(N), N))
            parts.append(sm.srepr(body.frame.dcm(N)))
    parts += [_load_key(load, N) for load in _system_loads(system)]
    return "|".join(parts)
