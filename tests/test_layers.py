"""The package is laid out by layer: every import (lazy ones inside functions too) goes to
the same layer or one below, and no two modules import each other in a circle. Read from
the source with ast, so a new arrow back up fails here before anyone draws the house."""
import ast
from pathlib import Path

import pytest

from tests.paths import ROOT

PACKAGE = ROOT / "src" / "cvfmu"

#: the layers, lowest first: a module may import from its own layer and the ones below
LAYERS = [
    {"errors", "extras", "version"},
    {"engine"},                      # the matrix method: model interface, methods, integrators
    {"symbolic", "partners"},        # models from sympy; partner blocks
    {"mechanisms"},                  # the built-in mechanisms and the lookup of any by name
    {"api", "fmi"},                  # the public API; the FMU (interface, bindings, build)
    {"native", "scenes"},            # native FMUs; scenes, studies, plots, report
    {"chains"},                      # SSP chains and their engines
    {"cli", "__init__"},
]
RANK = {part: rank for rank, parts in enumerate(LAYERS) for part in parts}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, name: str | None = None) -> set[str]:
    """The cvfmu modules ``path`` (the module ``name``, by default its place in the package)
    imports, as dotted names inside the package."""
    name = module_name(path) if name is None else name
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package.split(".") if package else []
            base = base[:len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:  # "from . import x": x may be a module
                sub = f"{target}.{alias.name}" if target else alias.name
                found.add(sub if _exists(sub) else target)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) \
                else [node.module or ""]
            found |= {n.removeprefix("cvfmu.") for n in names if n.startswith("cvfmu.")}
    return {f for f in found if f and f != name}


def _exists(dotted: str) -> bool:
    base = PACKAGE.joinpath(*dotted.split("."))
    return base.with_suffix(".py").exists() or (base / "__init__.py").exists()


def layer(dotted: str) -> int:
    return RANK[dotted.split(".")[0] or "__init__"]


MODULES = {module_name(p) or "__init__": p for p in PACKAGE.rglob("*.py")}


def test_every_top_level_room_has_a_layer():
    tops = {name.split(".")[0] for name in MODULES}
    assert tops <= set(RANK), f"modules without a layer: {sorted(tops - set(RANK))}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_import_runs_back_up_a_layer(name):
    here = layer(name)
    upward = sorted(t for t in imports(MODULES[name]) if layer(t) > here)
    assert not upward, f"cvfmu.{name} (layer {here}) imports {upward} from a layer above"


def test_no_import_circle():
    graph = {name: {t for t in imports(path) if t in MODULES} for name, path in MODULES.items()}
    state, cycle = {}, []

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycle.extend(stack[stack.index(nxt):] + [nxt] if nxt in stack else [node, nxt])
                return True
            if nxt not in state and visit(nxt, stack + [nxt]):
                return True
        state[node] = "done"
        return False

    for node in sorted(graph):
        if node not in state and visit(node, [node]):
            break
    assert not cycle, f"import circle: {' -> '.join(cycle)}"


def test_the_check_sees_an_arrow_back_up(tmp_path):
    """The check could fail: an engine module that imports the FMU layer is caught."""
    fake = tmp_path / "simulation.py"
    fake.write_text((PACKAGE / "engine" / "simulation.py").read_text()
                    + "\n\ndef lazy():\n    from ..fmi import interface\n")
    found = imports(fake, "engine.simulation")
    assert "fmi.interface" in found
    assert layer("fmi.interface") > layer("engine.simulation")
