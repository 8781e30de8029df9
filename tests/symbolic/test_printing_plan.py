"""The printing plan both code printers spell (cvfmu.symbolic.printing_plan): what is hoisted,
what moves and each result's layout are decided once; the Python module and the C source
only name and spell them. The C tables initialize cvfmu_model.h's structs field by name."""
import importlib.util
import re

import sympy as sm

from tests.paths import ROOT
from cvfmu.native.ccode import C_NAMES, generate_c
from cvfmu.symbolic.codegen import PYTHON_NAMES
from cvfmu.symbolic.printing_plan import WHOLE, plan_function

HEADER = ROOT / "src" / "cvfmu" / "native" / "runtime" / "cvfmu_model.h"
p0, p1, q0, q1 = sm.symbols("_p0 _p1 _q0 _q1")
PARAMETERS = [p0, p1]
RESULTS = [("M", sm.Matrix([[p0 * p1, 0], [0, p0 * p1 + p0]])),
           ("f", sm.Matrix([q0 * p0 * p1 + sm.sin(q0) * p0, sm.sin(q0) * q1]))]
EFFECTS = [(0, sm.Matrix([p0 * p1 * sm.cos(q1), p1 ** 2]))]


def _symbols(plan):
    pairs = plan.constants + plan.temporaries
    for block in plan.effects:
        pairs += block.constants + block.temporaries
    return [s for s, _ in pairs]


def test_values_of_the_parameters_alone_are_constants_and_the_rest_moves():
    plan = plan_function(RESULTS, PARAMETERS, PYTHON_NAMES, EFFECTS)
    known = set(PARAMETERS) | {s for s, _ in plan.all_constants()}
    assert plan.constants and all(e.free_symbols <= known for _, e in plan.all_constants())
    assert all(not e.free_symbols <= known for _, e in plan.temporaries)
    M, f = plan.results
    assert all(e.is_Symbol or e.is_number for e in M.entries)  # a constant mass matrix
    assert all(q0 in e.free_symbols or q1 in e.free_symbols for e in f.entries)
    block, = plan.effects
    assert [i for i, _ in block.terms] == [0, 1]
    assert block.terms[1][1] in {s for s, _ in block.constants}  # p1**2, hoisted


def test_the_back_ends_name_one_plan():
    """The same constants, temporaries, entries and terms under the Python and the C names."""
    python = plan_function(RESULTS, PARAMETERS, PYTHON_NAMES, EFFECTS)
    c = plan_function(RESULTS, PARAMETERS, C_NAMES, EFFECTS)
    rename = dict(zip(_symbols(python), _symbols(c)))
    assert len(rename) == len(_symbols(c)) > 0
    assert {s.name for s in rename} != {s.name for s in rename.values()}
    for mine, theirs in ((python.constants, c.constants),
                         (python.temporaries, c.temporaries)):
        assert [(s.xreplace(rename), e.xreplace(rename)) for s, e in mine] == theirs
    for a, b in zip(python.results, c.results):
        assert (a.layout, a.places) == (b.layout, b.places)
        assert [e.xreplace(rename) for e in a.entries] == b.entries
    assert [(i, e.xreplace(rename)) for i, e in python.effects[0].terms] == c.effects[0].terms


def test_layouts_and_blocks_of_a_large_function():
    """A list is values, a large sparse matrix its nonzeros row-major; past WHOLE entries the
    common subexpressions are found one block at a time, each back end naming the blocks."""
    big = sm.SparseMatrix(20, 20, {(3, 1): q0 * p0, (0, 2): q1, (3, 0): p1})
    moving = [k * sm.sin(q0 + q1) * q0 for k in range(1, WHOLE + 20)]
    results = [("Mx", moving), ("M", big)]
    python = plan_function(results, PARAMETERS, PYTHON_NAMES)
    c = plan_function(results, PARAMETERS, C_NAMES)
    values, nonzeros = c.results
    assert values.layout == "values" and len(values.entries) == len(moving)
    assert nonzeros.layout == "nonzeros" and nonzeros.places == [(0, 2), (3, 0), (3, 1)]
    assert {re.sub(r"\d+$", "", s.name) for s, _ in c.temporaries} == {"x", "x1_"}
    assert {re.sub(r"\d+$", "", s.name) for s, _ in python.temporaries} == {"_x0_", "_x0b1_"}


def _struct_fields(name):
    """The field names of the struct ``name`` of cvfmu_model.h, in order."""
    text = re.sub(r"/\*.*?\*/", "", HEADER.read_text(), flags=re.S)
    body = re.search(r"typedef struct %s \{(.*?)\} %s;" % (name, name), text, re.S).group(1)
    fields = []
    for declaration in body.split(";"):
        pointer = re.match(r"\s*void \(\*(\w+)\)", declaration)
        if pointer:
            fields.append(pointer.group(1))
        elif declaration.strip():
            names = re.sub(r"^\s*(const\s+)?\w+\s+", "", declaration)
            fields += [n.strip(" *\n") for n in names.split(",")]
    return fields


def _initialized(text, declaration):
    body = re.search(re.escape(declaration) + r" = \{\n(.*?)\n\};", text, re.S).group(1)
    return [re.match(r"\s*\.(\w+) = ", line).group(1) for line in body.splitlines()]


def test_the_c_tables_name_every_field(derivation_cache, monkeypatch):
    """Dense: every field of cvfmu_model up to `sparse` (the structure stays NULL); sparse:
    every field, and every field of each cvfmu_pattern, in the header's order."""
    from cvfmu.symbolic import load_model_file
    from cvfmu.symbolic.cache import derivation

    monkeypatch.setenv("CVFMU_CACHE", str(derivation_cache))
    model_fields = _struct_fields("cvfmu_model")
    pendulum = load_model_file(ROOT / "models" / "benchmarks" / "pendulum.py")
    dense = generate_c(pendulum, derivation(pendulum))
    assert _initialized(dense, "const cvfmu_model CVFMU_MODEL") == \
        model_fields[:model_fields.index("sparse") + 1]
    assert ".sparse = 0," in dense
    spec = importlib.util.spec_from_file_location(
        "nfourbar_maker", ROOT / "models" / "benchmarks" / "nfourbar.py")
    maker = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(maker)
    chain = maker.nfourbar(9)  # 37 speeds: the sparse path
    sparse = generate_c(chain, derivation(chain))
    assert _initialized(sparse, "const cvfmu_model CVFMU_MODEL") == model_fields
    for name in ("metric", "violation"):
        assert _initialized(sparse, f"static const cvfmu_pattern {name}_pattern") == \
            _struct_fields("cvfmu_pattern")
