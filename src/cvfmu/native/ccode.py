"""Print a derived model as C99: the functions of ``runtime/cvfmu_model.h``, one per quantity.

The same derivation as the Python generated module (:mod:`cvfmu.symbolic.codegen`), printed
from the same plan (:mod:`cvfmu.symbolic.printing_plan`: CSE in blocks, the parameter-only
constants, the result layout, an effect's forces in an ``if (on[k])`` block of their own) as
C functions of plain arrays; the tables are printed with designated initializers (``.field =
value``), so they read by name against cvfmu_model.h. Both read the one cached derivation
(:func:`cvfmu.symbolic.cache.derivation`); the C file is cached beside the Python module,
under the derivation's key and this printer's version and code.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sm
from sympy.printing.c import C99CodePrinter

from ..symbolic.cache import cache_dir, derivation, derivation_key, printed_key, write_atomically
from ..symbolic.model import Equations, Model
from ..symbolic.printing_plan import ExactFloats, Naming, plan_function
from ..symbolic.structure import csr_values, structure

#: bump when the printed C changes shape: cached C files of other versions are remade
C_PRINTER_VERSION = 3

#: the signature of each function, as in cvfmu_model.h (after the name)
SIGNATURES = {
    "qdot": "double t, const double *q, const double *u, const double *w, const double *p, "
            "double *qd",
    "speed_map": "double t, const double *q, const double *w, const double *p, double *A",
    "mass_matrix": "double t, const double *q, const double *w, const double *p, double *M",
    "forces": "double t, const double *q, const double *u, const double *w, const double *p, "
              "const int *on, double *f",
    "constraints": "double t, const double *q, const double *w, const double *p, double *G, "
                   "double *g",
    "gamma": "double t, const double *q, const double *u, const double *w, const double *p, "
             "double *gamma",
    "holonomic": "double t, const double *q, const double *w, const double *p, double *Phi, "
                 "double *Phi_q",
    "outputs": "double t, const double *q, const double *u, const double *w, const double *p, "
               "const int *on, double *y",
}


class _Printer(ExactFloats, C99CodePrinter):
    def _print_Rational(self, expr):
        return f"({float(expr.p)!r}/{float(expr.q)!r})"

    def _print_Integer(self, expr):
        return f"{float(expr)!r}"

    def _print_Pow(self, expr):
        base, exp = expr.base, expr.exp
        if exp.is_Integer and 1 < int(exp) <= 4:   # x*x: no call, and exact as Python's
            b = self.parenthesize(base, 1000)
            return "(" + "*".join([b] * int(exp)) + ")"
        if exp == -1:
            return f"(1.0/{self.parenthesize(base, 1000)})"
        return super()._print_Pow(expr)


def _plain_names(model: Model) -> dict:
    """The generated code's plain symbols (_q0, _u0, _p0, _w0, _t) -> C array entries."""
    table = {sm.Symbol("_t"): sm.Symbol("t")}
    for prefix, count in (("q", len(model.q)), ("u", len(model.u)),
                          ("p", len(model.parameters)), ("w", len(model.inputs))):
        table.update({sm.Symbol(f"_{prefix}{i}"): sm.Symbol(f"{prefix}[{i}]")
                      for i in range(count)})
    table.update({sm.Symbol(f"_e{k}"): sm.Symbol(f"on[{k}]") for k in range(len(model.effects))})
    return table


#: the nonzeros printed as values in the order of their pattern (symbolic.structure), for the
#: runtime's sparse path
VALUE_SIGNATURES = {
    "mass_values": "double t, const double *q, const double *w, const double *p, double *Mx",
    "constraint_values": "double t, const double *q, const double *w, const double *p, "
                         "double *Gx, double *g",
    "speed_map_values": "double t, const double *q, const double *w, const double *p, "
                        "double *Ax",
    "residual_values": "double t, const double *q, const double *w, const double *p, "
                       "double *Phi",
}


#: the C source's names of the plan's temporaries, as it has always printed them (x0, x1_0,
#: e0_0); a hoisted entry is c0, or c0_3 in effect 0's block
C_NAMES = Naming(
    temporaries=lambda prefix, hoisted, block: prefix if block == 0 else f"{prefix}{block}_",
    constant=lambda prefix, hoisted: f"{prefix}{hoisted}")


class _Emitter:
    def __init__(self, model: Model):
        self.names = _plain_names(model)
        self.parameters = [sm.Symbol(f"_p{i}") for i in range(len(model.parameters))]
        self.printer = _Printer()

    def expr(self, e) -> str:
        return self.printer.doprint(sm.sympify(e).xreplace(self.names))

    def function(self, name, results, effects=(), signature=None) -> str:
        """One function of its plan: the constants first (the runtime's table has no entry
        per parameter set, so they are computed on each call), then the temporaries, then
        each result in its layout (a large sparse matrix cleared first and only its
        nonzeros written); an effect's constants and temporaries in its own block."""
        plan = plan_function(results, self.parameters, C_NAMES, effects)
        # prefixed: libm declares gamma() in some dialects
        lines = [f"static void model_{name}({signature or SIGNATURES[name]})", "{"]
        lines += self._assignments(plan.constants + plan.temporaries, "    ")
        for r in plan.results:
            if r.layout == "nonzeros":
                lines.append(f"    memset({r.label}, 0, sizeof(double) * {r.rows * r.cols});")
            for (i, j), e in zip(r.places, r.entries):
                lines.append(f"    {r.label}[{i * r.cols + j}] = {self.expr(e)};")
        for block in plan.effects:
            body = self._assignments(block.constants + block.temporaries, "        ")
            body += [f"        f[{i}] += {self.expr(e)};" for i, e in block.terms]
            if body:
                lines += [f"    if (on[{block.k}]) {{"] + body + ["    }"]
        lines.append("}")
        return "\n".join(lines)

    def _assignments(self, pairs, indent) -> list[str]:
        return [f"{indent}const double {s} = {self.expr(e)};" for s, e in pairs]


def _int_array(name, values) -> str:
    values = [int(v) for v in values] or [0]
    rows = [", ".join(map(str, values[i:i + 16])) for i in range(0, len(values), 16)]
    return f"static const int {name}[] = {{\n    " + ",\n    ".join(rows) + "\n};"


def _initializer(declaration: str, fields: dict) -> str:
    """A struct of cvfmu_model.h initialized field by field, by name (C99 designated
    initializers): a field left out is zero or NULL."""
    return "\n".join([f"{declaration} = {{"] + [f"    .{k} = {v}," for k, v in fields.items()]
                     + ["};"])


def _pattern_table(name: str, pattern) -> list[str]:
    """The arrays and the cvfmu_pattern of one sparse metric's structure."""
    arrays = {"M_rowptr": pattern.M[0], "M_cols": pattern.M[1], "G_rowptr": pattern.G[0],
              "G_cols": pattern.G[1],
              "block_ptr": np.cumsum([0] + [len(b) for b in pattern.blocks]),
              "block_coords": np.concatenate(pattern.blocks) if pattern.blocks else [],
              "W_order": pattern.order, "W_colptr": pattern.W[0], "W_rows": pattern.W[1]}
    lines = [_int_array(f"{name}_{k}", v) for k, v in arrays.items()]
    fields = {"n": pattern.n, "m": pattern.m}  # in the header's order
    for k in arrays:
        if k == "block_ptr":
            fields["n_blocks"] = len(pattern.blocks)
        fields[k] = f"{name}_{k}"
    lines.append(_initializer(f"static const cvfmu_pattern {name}_pattern", fields))
    return lines


def generate_c(model: Model, eq: Equations | None = None) -> str:
    """The C source of ``model`` from its derivation ``eq`` (default: the cached one):
    its functions and its ``cvfmu_model`` table."""
    eq = derivation(model) if eq is None else eq
    emit = _Emitter(model)
    effects = list(enumerate(eq.effect_forces))
    outputs = sm.Matrix(eq.outputs) if eq.outputs else sm.zeros(0, 1)
    functions = [emit.function("qdot", [("qd", eq.qdot)]),
                 emit.function("speed_map", [("A", eq.A)]),
                 emit.function("mass_matrix", [("M", eq.M)]),
                 emit.function("forces", [("f", eq.f)], effects),
                 emit.function("constraints", [("G", eq.G), ("g", eq.g)]),
                 emit.function("gamma", [("gamma", eq.gamma)]),
                 emit.function("holonomic", [("Phi", eq.Phi), ("Phi_q", eq.Phi_q)]),
                 emit.function("outputs", [("y", outputs)])]
    layout = model.layout()
    shape = structure(eq, layout["dependent_speeds"])
    if shape.sparse:
        functions += [
            emit.function("mass_values", [("Mx", csr_values(eq.M))],
                          signature=VALUE_SIGNATURES["mass_values"]),
            emit.function("constraint_values", [("Gx", csr_values(eq.G)), ("g", eq.g)],
                          signature=VALUE_SIGNATURES["constraint_values"]),
            emit.function("speed_map_values", [("Ax", csr_values(eq.A))],
                          signature=VALUE_SIGNATURES["speed_map_values"]),
            emit.function("residual_values", [("Phi", list(eq.Phi))],
                          signature=VALUE_SIGNATURES["residual_values"])]
    dep_u = layout["dependent_speeds"] or [-1]
    dep_q = layout["dependent_coordinates"] or [-1]
    table = [f"static const int dependent_speeds[] = {{{', '.join(map(str, dep_u))}}};",
             f"static const int dependent_coordinates[] = {{{', '.join(map(str, dep_q))}}};"]
    fields = dict(name=f"\"{model.name}\"", nq=len(model.q), n=len(model.u), m=eq.G.rows,
                  nh=eq.Phi.rows, nw=len(model.inputs), np=len(model.parameters),
                  ne=len(model.effects), nout=len(eq.outputs),
                  dependent_speeds="dependent_speeds",
                  dependent_coordinates="dependent_coordinates")
    fields.update({f: f"model_{f}" for f in SIGNATURES})
    fields["sparse"] = int(shape.sparse)  # the dense path: no structure, the rest NULL
    if shape.sparse:
        for name, pattern in (("metric", shape.metric), ("violation", shape.violation)):
            table += _pattern_table(name, pattern)
        table += [_int_array("violation_G", shape.violation_G),
                  _int_array("A_rowptr", shape.A[0]), _int_array("A_cols", shape.A[1])]
        fields.update(metric_pattern="&metric_pattern", violation_pattern="&violation_pattern",
                      violation_G="violation_G", A_rowptr="A_rowptr", A_cols="A_cols")
        fields.update({f: f"model_{f}" for f in VALUE_SIGNATURES})
    table += ["", _initializer("const cvfmu_model CVFMU_MODEL", fields)]
    header = (f"/* Generated by cvfmu from the symbolic model {model.name!r}: do not edit;\n"
              f" * `cvfmu build --native` writes it again from the model. C99 and libm. */\n"
              f"#include <math.h>\n#include <stddef.h>\n#include <string.h>\n#include \"cvfmu_model.h\"\n\n"
              f"/* every function takes the whole argument list of its kind; unused ones are\n"
              f" * fine (t in a scleronomic model) */\n"
              f"#if defined(__GNUC__)\n#pragma GCC diagnostic ignored \"-Wunused-parameter\"\n"
              f"#pragma GCC diagnostic ignored \"-Wunused-variable\"\n#endif\n")
    if shape.sparse:
        header += QUICK_COMPILE
    return header + "\n\n".join(functions) + "\n\n" + "\n".join(table) + "\n"


#: a large model's straight-line code compiled at -O1 (GCC): its functions are a few per cent
#: of a step on the sparse path, and -O1 compiles them in about 60 % of -O3's time with the
#: same IEEE results (no fast-math at any level, contraction off)
QUICK_COMPILE = ('#if defined(__GNUC__) && !defined(__clang__)\n'
                 '#pragma GCC optimize("O1")\n#endif\n')


SYMBOLIC = Path(__file__).parent.parent / "symbolic"
#: the files whose text keys the cached C file besides this one: the structure and the plan
PRINTED_FROM = [SYMBOLIC / "structure.py", SYMBOLIC / "printing_plan.py"]


def generated_c_path(model: Model) -> Path:
    """The cached C source of ``model``, printed now (from the cached derivation) if it is
    not there yet."""
    key = derivation_key(model)
    c_key = printed_key(key, C_PRINTER_VERSION, [Path(__file__), *PRINTED_FROM])
    path = cache_dir() / f"{model.name}_{c_key[:20]}.c"
    if not path.exists():
        write_atomically(path, generate_c(model, derivation(model, key)))
    return path
