"""Print a derived model as C99: the functions of ``runtime/cvfmu_model.h``, one per quantity.

The same derivation as the Python generated module (:mod:`cvfmu.symbolic.codegen`), printed
as C functions of plain arrays with common subexpressions eliminated per function
(``sympy.cse``); an effect's forces sit in an ``if (on[k])`` block of their own. Both read
the one cached derivation (:func:`cvfmu.symbolic.cache.derivation`); the C file is cached
beside the Python module, under the derivation's key and this printer's version and code.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sm
from sympy.printing.c import C99CodePrinter

from ..symbolic.cache import cache_dir, derivation, derivation_key, printed_key, write_atomically
from ..symbolic.model import Equations, Model
from ..symbolic.structure import csr_values, structure

#: bump when the printed C changes shape: cached C files of other versions are remade
C_PRINTER_VERSION = 2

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


class _Printer(C99CodePrinter):
    def _print_Float(self, expr):  # every digit a double holds
        return repr(float(expr))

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


class _Emitter:
    def __init__(self, model: Model):
        self.names = _plain_names(model)
        self.printer = _Printer()

    def expr(self, e) -> str:
        return self.printer.doprint(sm.sympify(e).xreplace(self.names))

    def function(self, name, results, effects=(), signature=None) -> str:
        """``results``: (array name, matrix) pairs written row-major; a large sparse matrix
        is cleared first and only its nonzeros written. (name, list) pairs are values."""
        written = [_written(label, mat) for label, mat in results]
        entries = [e for _, _, pairs in written for _, e in pairs]
        # prefixed: libm declares gamma() in some dialects
        lines = [f"static void model_{name}({signature or SIGNATURES[name]})", "{"]
        replacements, reduced = cse_blocks(entries, "x")
        lines += [f"    const double {s} = {self.expr(e)};" for s, e in replacements]
        values = iter(reduced)
        for label, size, pairs in written:
            if size is not None:
                lines.append(f"    memset({label}, 0, sizeof(double) * {size});")
            for k, _ in pairs:
                lines.append(f"    {label}[{k}] = {self.expr(next(values))};")
        for k, forces in effects:
            block, terms = sm.cse(list(forces), symbols=sm.numbered_symbols(f"e{k}_"),
                                  order="none")
            body = [f"        const double {s} = {self.expr(e)};" for s, e in block]
            body += [f"        f[{i}] += {self.expr(e)};" for i, e in enumerate(terms)
                     if e != 0]
            if body:
                lines += [f"    if (on[{k}]) {{"] + body + ["    }"]
        lines.append("}")
        return "\n".join(lines)


#: up to this many entries a matrix is printed whole (zeros too) and its function's common
#: subexpressions found in one pass, as small models always were; beyond, one pass per block
#: of this many entries, so that the printing grows with the model, not with its square
WHOLE = 256


def _written(label, mat):
    """(label, the size to clear or None, [(flat index, expression)]) of one result."""
    if isinstance(mat, list):  # values, in order
        return label, None, list(enumerate(mat))
    size = mat.rows * mat.cols
    if size <= WHOLE or not isinstance(mat, sm.SparseMatrix):
        return label, None, [(k, e) for k, e in enumerate(mat)]
    dok = mat.todok()
    return label, size, [(i * mat.cols + j, dok[i, j]) for i, j in sorted(dok)]


def cse_blocks(entries, prefix):
    """sympy.cse over blocks of WHOLE entries (one block, named as before, for small
    functions): (replacements, reduced entries)."""
    if not entries:
        return [], []
    replacements, reduced = [], []
    for b, start in enumerate(range(0, len(entries), WHOLE)):
        names = sm.numbered_symbols(prefix if b == 0 else f"{prefix}{b}_")
        r, e = sm.cse(entries[start:start + WHOLE], symbols=names, order="none")
        replacements += r
        reduced += e
    return replacements, reduced


def _int_array(name, values) -> str:
    values = [int(v) for v in values] or [0]
    rows = [", ".join(map(str, values[i:i + 16])) for i in range(0, len(values), 16)]
    return f"static const int {name}[] = {{\n    " + ",\n    ".join(rows) + "\n};"


def _pattern_table(name: str, pattern) -> list[str]:
    """The arrays and the cvfmu_pattern of one sparse metric's structure."""
    arrays = {"M_rowptr": pattern.M[0], "M_cols": pattern.M[1], "G_rowptr": pattern.G[0],
              "G_cols": pattern.G[1],
              "block_ptr": np.cumsum([0] + [len(b) for b in pattern.blocks]),
              "block_coords": np.concatenate(pattern.blocks) if pattern.blocks else [],
              "W_order": pattern.order, "W_colptr": pattern.W[0], "W_rows": pattern.W[1]}
    lines = [_int_array(f"{name}_{k}", v) for k, v in arrays.items()]
    field = {k: f"{name}_{k}" for k in arrays}
    lines.append(
        f"static const cvfmu_pattern {name}_pattern = {{{pattern.n}, {pattern.m}, "
        f"{field['M_rowptr']}, {field['M_cols']}, {field['G_rowptr']}, {field['G_cols']}, "
        f"{len(pattern.blocks)}, {field['block_ptr']}, {field['block_coords']}, "
        f"{field['W_order']}, {field['W_colptr']}, {field['W_rows']}}};")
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
    counts = dict(nq=len(model.q), n=len(model.u), m=eq.G.rows, nh=eq.Phi.rows,
                  nw=len(model.inputs), np=len(model.parameters), ne=len(model.effects),
                  nout=len(eq.outputs))
    table = [f"static const int dependent_speeds[] = {{{', '.join(map(str, dep_u))}}};",
             f"static const int dependent_coordinates[] = {{{', '.join(map(str, dep_q))}}};"]
    if shape.sparse:
        for name, pattern in (("metric", shape.metric), ("violation", shape.violation)):
            table += _pattern_table(name, pattern)
        table += [_int_array("violation_G", shape.violation_G),
                  _int_array("A_rowptr", shape.A[0]), _int_array("A_cols", shape.A[1])]
        sparse_fields = ["    1,  /* sparse */",
                         "    &metric_pattern, &violation_pattern, violation_G, A_rowptr, A_cols,",
                         "    " + ", ".join(f"model_{f}" for f in VALUE_SIGNATURES)]
    else:
        sparse_fields = ["    0,  /* sparse: the dense path, no structure */",
                         "    " + ", ".join(["NULL"] * (5 + len(VALUE_SIGNATURES)))]
    table += ["", "const cvfmu_model CVFMU_MODEL = {", f"    \"{model.name}\","]
    table += [f"    {v},  /* {k} */" for k, v in counts.items()]
    table += ["    dependent_speeds, dependent_coordinates,",
              "    " + ", ".join(f"model_{f}" for f in SIGNATURES) + ","]
    table += sparse_fields + ["};"]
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


STRUCTURE_FILE = Path(__file__).parent.parent / "symbolic" / "structure.py"


def generated_c_path(model: Model) -> Path:
    """The cached C source of ``model``, printed now (from the cached derivation) if it is
    not there yet."""
    key = derivation_key(model)
    c_key = printed_key(key, C_PRINTER_VERSION, [Path(__file__), STRUCTURE_FILE])
    path = cache_dir() / f"{model.name}_{c_key[:20]}.c"
    if not path.exists():
        write_atomically(path, generate_c(model, derivation(model, key)))
    return path
