"""The printing plan of a derived model's functions, decided once for both code printers.

:mod:`.codegen` prints a model as a Python module and :mod:`cvfmu.native.ccode` as C; both
print each function from a :class:`FunctionPlan`, which decides

* the result layout: each returned matrix as ``whole`` (every entry, row-major: a small or
  dense one), ``nonzeros`` (a large sparse one: its nonzeros row-major, the rest zero) or
  ``values`` (a list: the sparse path's nonzeros in the CSR order of their pattern);
* the common subexpressions of all the entries (``sympy.cse``), found in one pass for up to
  :data:`WHOLE` entries and one pass per block of that many beyond, so that the printing
  grows with the model, not with its square;
* the constants: subexpressions and entries of the parameters alone, hoisted out of what
  moves (the Python module computes them once per parameter set; C computes each one first,
  by the same operations as before);
* an effect's forces in a block of their own (off, they are not evaluated).

A back end only spells the plan. The names of the temporaries are its own (a
:class:`Naming`): sympy orders a sum's and a product's terms by their symbols' names, so the
names fix the order of the floating-point operations, and each back end keeps the ones it has
always printed (its numbers stay bit for bit).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import sympy as sm

#: up to this many entries a matrix is printed whole (zeros too) and a function's common
#: subexpressions found in one pass, as small models always were
WHOLE = 256


@dataclass(frozen=True)
class Naming:
    """How a back end names the plan's temporaries. ``temporaries(prefix, hoisted, block)``:
    the prefix of the numbered symbols of one CSE pass (``prefix`` "x" for a function, "e{k}_"
    for effect k; ``hoisted`` the constants hoisted before it; ``block`` the pass's block);
    ``constant(prefix, hoisted)``: the name of a hoisted entry ("c", or "c{k}_" in effect k)."""
    temporaries: Callable[[str, int, int], str]
    constant: Callable[[str, int], str]


@dataclass
class Result:
    """One returned matrix: its label, layout, shape and per entry its place and value."""
    label: str
    layout: str            # "whole", "nonzeros" or "values"
    rows: int
    cols: int
    places: list           # per entry: (row, column); (index, 0) for values
    entries: list          # per entry its expression (reduced, in the plan)


@dataclass
class EffectBlock:
    """Effect k's forces: its constants, its temporaries and the nonzero terms added to f."""
    k: int
    constants: list        # (symbol, expression), of the parameters alone
    temporaries: list      # (symbol, expression)
    terms: list            # (row of f, expression), zero terms left out


@dataclass
class FunctionPlan:
    """One function: computed in this order, each name before its first use."""
    constants: list        # (symbol, expression) of the parameters alone, in order
    temporaries: list      # (symbol, expression): the rest of the common subexpressions
    results: list          # Result
    effects: list          # EffectBlock

    def all_constants(self) -> list:
        """Every constant, the function's then each effect's: the order they are computed in."""
        return self.constants + [c for block in self.effects for c in block.constants]


def layout_of(label: str, mat) -> Result:
    """The layout of one result: a list is values; a large sparse matrix its nonzeros."""
    if isinstance(mat, list):
        return Result(label, "values", len(mat), 1, [(i, 0) for i in range(len(mat))],
                      list(mat))
    if isinstance(mat, sm.SparseMatrix) and mat.rows * mat.cols > WHOLE:
        dok = mat.todok()
        places = sorted(dok)
        return Result(label, "nonzeros", mat.rows, mat.cols, places, [dok[k] for k in places])
    return Result(label, "whole", mat.rows, mat.cols,
                  [(i, j) for i in range(mat.rows) for j in range(mat.cols)], list(mat))


def plan_function(results, parameters, naming: Naming, effects=()) -> FunctionPlan:
    """The plan of one function returning ``results`` ((label, matrix or list) pairs) of the
    ``parameters`` (symbols) and what moves; ``effects`` (k, forces) pairs add to "f"."""
    planner = _Planner(parameters, naming)
    layouts = [layout_of(label, mat) for label, mat in results]
    entries = [e for r in layouts for e in r.entries]
    constants = planner.constants
    temporaries, reduced = planner.cse(entries, "x")
    reduced = planner.hoist(reduced, "c")
    values = iter(reduced)
    for r in layouts:
        r.entries = [next(values) for _ in r.places]
    main = list(constants)
    blocks = []
    for k, forces in effects:
        start = len(constants)
        block, terms = planner.cse(list(forces), f"e{k}_")
        terms = planner.hoist(terms, f"c{k}_")
        blocks.append(EffectBlock(k, constants[start:], block,
                                  [(i, e) for i, e in enumerate(terms) if e != 0]))
    return FunctionPlan(main, temporaries, layouts, blocks)


class _Planner:
    """The constants of one function, hoisted as its CSE passes find them."""

    def __init__(self, parameters, naming: Naming):
        self.naming = naming
        self.constants = []  # (symbol, expression) of the parameters alone, in order
        self.known = set(parameters)

    def cse(self, entries, prefix):
        """(temporaries, reduced entries); the parameter-only temporaries become constants."""
        replacements, reduced = [], []
        hoisted = len(self.constants)
        for b, start in enumerate(range(0, max(len(entries), 1), WHOLE)):
            symbols = sm.numbered_symbols(self.naming.temporaries(prefix, hoisted, b))
            r, e = sm.cse(entries[start:start + WHOLE], symbols=symbols, order="none")
            replacements += r
            reduced += e
        temporaries = []
        for s, e in replacements:
            if e.free_symbols <= self.known:
                self._keep(s, e)
            else:
                temporaries.append((s, e))
        return temporaries, reduced

    def hoist(self, entries, prefix):
        """Entries of the parameters alone become constants too (a constant mass matrix)."""
        out = []
        for e in entries:
            if not e.is_number and not e.is_Symbol and e.free_symbols <= self.known:
                s = sm.Symbol(self.naming.constant(prefix, len(self.constants)))
                self._keep(s, e)
                e = s
            out.append(e)
        return out

    def _keep(self, symbol, expr):
        self.constants.append((symbol, expr))
        self.known.add(symbol)


class ExactFloats:
    """The float spelling both printers share: every digit a double holds (mix in before a
    sympy code printer)."""

    def _print_Float(self, expr):
        return repr(float(expr))
