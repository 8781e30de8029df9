"""The user's guide (docs/): it builds without a warning, its examples run, its quick start works
as written, and its tables of keys and columns name what the code reads and writes."""
import doctest
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.paths import ROOT

DOCS = ROOT / "docs"
PAGES_WITH_EXAMPLES = sorted(p.name for p in DOCS.glob("*.md") if ">>>" in p.read_text())
DOCTEST_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def sphinx_build(source: Path, out: Path) -> subprocess.CompletedProcess:
    pytest.importorskip("sphinx", reason="the guide needs cvfmu[docs] (make test installs it)")
    pytest.importorskip("myst_parser", reason="the guide needs cvfmu[docs] (make test installs it)")
    return subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                           "html", str(source), str(out)], capture_output=True, text=True)


def test_the_guide_builds_without_a_warning_and_holds_the_api_reference(tmp_path):
    built = sphinx_build(DOCS, tmp_path / "html")
    assert built.returncode == 0, built.stderr
    assert built.stderr == ""
    api = (tmp_path / "html" / "api.html").read_text()
    for name in ("cvfmu.simulate", "cvfmu.Simulation", "cvfmu.symbolic.Model",
                 "cvfmu.scenes.scenario.load", "cvfmu.scenes.study.run_study"):
        assert f'id="{name}"' in api, f"{name} missing from the API reference"


def test_a_warning_fails_the_guide_build(tmp_path):
    """The build that `make docs` and the test above run treats a warning as an error: the
    guide's own configuration over one page that names a page that is not there (the whole
    guide built again would cost its seconds for the same warning)."""
    source = tmp_path / "docs"
    source.mkdir()
    shutil.copyfile(DOCS / "conf.py", source / "conf.py")
    (source / "index.md").write_text("# cvfmu\n\n```{toctree}\nno_such_page\n```\n")
    built = sphinx_build(source, tmp_path / "html")
    assert built.returncode != 0
    assert "no_such_page" in built.stderr


@pytest.fixture
def top_folder(fmus, tmp_path, monkeypatch):
    """A folder laid out as the top of a checkout (fmus/ built, scenarios/, models/), as the
    guide's examples assume."""
    (tmp_path / "fmus").symlink_to(next(iter(fmus.values())).parent)
    for folder in ("scenarios", "models"):
        (tmp_path / folder).symlink_to(ROOT / folder)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("page", PAGES_WITH_EXAMPLES)
def test_every_example_of_the_guide_runs(page, top_folder):
    failed, attempted = doctest.testfile(str(DOCS / page), module_relative=False,
                                         optionflags=DOCTEST_FLAGS)
    assert attempted > 0
    assert failed == 0, f"{failed} of {attempted} examples of docs/{page} failed (above)"


def test_the_docstring_examples_run():
    import cvfmu.api

    failed, attempted = doctest.testmod(cvfmu.api, optionflags=DOCTEST_FLAGS)
    assert attempted > 0
    assert failed == 0


def quick_start_commands() -> list[str]:
    text = (DOCS / "quickstart.md").read_text()
    blocks = re.findall(r"```console\n(.*?)```", text, flags=re.S)
    return [line[2:] for block in blocks for line in block.splitlines()
            if line.startswith("$ ")]


@pytest.mark.integration
def test_the_quick_start_runs_as_written(tmp_path):
    """Its commands, literally, in a fresh folder with the quick start's scene; then what the
    page says was written is there and says what the page says."""
    shutil.copytree(ROOT / "scenarios" / "quickstart", tmp_path / "scenarios" / "quickstart")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    commands = quick_start_commands()
    assert commands[0] == "cvfmu build" and any(c.startswith("cvfmu study") for c in commands)
    for command in commands:
        done = subprocess.run(command, shell=True, cwd=tmp_path, env=env, capture_output=True,
                              text=True)
        assert done.returncode == 0, f"{command}:\n{done.stdout}\n{done.stderr}"
    scene = tmp_path / "results" / "fourbar_torque"
    for name in ("none.csv", "reimpose.csv", "summary.json", "violation.png",
                 "invariants.png", "motion.png"):
        assert (scene / name).is_file(), name
    study = tmp_path / "results" / "study" / "fourbar_torque"
    for name in ("study.csv", "study.md", "work_precision.png"):
        assert (study / name).is_file(), name
    # what step 3 says of the violation: `none` creeps up from rounding, `reimpose` stays at it
    summary = {v["variant"]: v for v in json.loads((scene / "summary.json").read_text())
               ["variants"]}
    assert 1e-13 < summary["none"]["max_abs_V"] < 1e-9
    assert summary["reimpose"]["max_abs_V"] < 1e-15
    # the torque recorded is the CSV's pulse as held over each step
    run = np.genfromtxt(scene / "reimpose.csv", delimiter=",", names=True)
    assert run["torque"].min() == pytest.approx(-2e-4, abs=1e-12)
    assert run["torque"][run["time"] <= 2.0].max() == 0.0


def documented_names(page: str, heading: str) -> set[str]:
    """The backquoted names in the first column of the table under a heading of a page."""
    text = (DOCS / page).read_text()
    section = text.split(f"## {heading}\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    return {name.strip("[]") for row in rows for name in
            re.findall(r"`([^`]+)`", row.split("|")[1])}


def test_the_guide_names_every_key_a_scenario_may_have():
    """The scene's keys and those of its [[variants]], [[checks]] and [[plots]] tables: the
    guide documents every key of the schema, and the schema has every key documented."""
    from cvfmu.scenes import schema

    assert documented_names("scenarios.md", "Every key") == set(schema.SCENE.names)
    for heading, table in schema.DOCUMENTED.items():
        assert documented_names("scenarios.md", heading) == set(table.names), heading


def test_the_guide_names_every_study_key_and_column():
    from cvfmu.scenes import study

    assert documented_names("studies.md", "The `[study]` keys") == set(study.DEFAULTS)
    columns = documented_names("studies.md", "`study.csv`, column by column")
    rows = study.table_rows([{"start_values": {"method": "none", "integrator": "DOP853",
                                               "rtol": 1e-6},
                              "status": "ok", "key": "k", "invariant_errors": {"f1": 0.0}}])
    written = {re.sub(r"^err_f1$", "err_<invariant>", c) for c in rows[0]}
    assert written <= columns
    assert columns - written == {"err_energy_balance"}  # written only with an energy balance


def test_the_guide_names_every_tune_key():
    from cvfmu.scenes import schema

    assert documented_names("tuning.md", "The `[tune]` keys") == set(schema.TUNE.names) \
        == set(schema.TUNE.defaults)


#: the keywords of Model.__init__ that the two constructors fill in themselves (from `q`, `u`,
#: `M`, `f`, `qdot` and the constraints they take, or from the System); every other keyword
#: of __init__ is a declaration both constructors pass on
FILLED_BY_THE_CONSTRUCTORS = {"name", "q", "u", "kinematics", "M", "f", "system", "holonomic",
                              "nonholonomic"}


def keyword_table() -> dict[str, dict[str, str]]:
    """docs/models.md's "Every keyword" table: owner -> keyword -> the default cell, where
    the owner is `from_equations`, `from_system` ("both" is the two) or a declaration."""
    text = (DOCS / "models.md").read_text()
    section = text.split("## Every keyword\n", 1)[1].split("\n## ", 1)[0]
    table: dict[str, dict[str, str]] = {}
    for row in section.splitlines():
        if not row.startswith("| `"):
            continue
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        keyword, owner, default = cells[0].strip("`"), cells[1].strip("`"), cells[3]
        for o in (["from_equations", "from_system"] if owner == "both" else [owner]):
            assert keyword not in table.get(o, {}), f"{keyword} of {o} listed twice"
            table.setdefault(o, {})[keyword] = default
    return table


def test_the_guide_lists_every_keyword_of_the_models_and_declarations_with_its_default():
    import ast
    import dataclasses
    import inspect

    from cvfmu.symbolic import Effect, Input, Model, Output, Parameter

    def keywords(function) -> dict:
        return {p.name: p.default for p in inspect.signature(function).parameters.values()
                if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)}

    init = keywords(Model.__init__)
    init.pop("self")
    declarations = {k: v for k, v in init.items() if k not in FILLED_BY_THE_CONSTRUCTORS}
    wanted = {"from_equations": {**keywords(Model.from_equations), **declarations},
              "from_system": {**keywords(Model.from_system), **declarations}}
    for cls in (Parameter, Input, Output, Effect):
        wanted[cls.__name__] = {f.name: f.default for f in dataclasses.fields(cls)}
    table = keyword_table()
    assert set(table) == set(wanted)
    for owner, expected in wanted.items():
        assert set(table[owner]) == set(expected), owner
        for keyword, default in expected.items():
            cell = table[owner][keyword]
            if default in (inspect.Parameter.empty, dataclasses.MISSING):
                assert cell == "required", f"{owner} {keyword}: {cell}"
            else:
                assert cell.startswith("`") and ast.literal_eval(cell.strip("`")) == default, \
                    f"{owner} {keyword}: the guide says {cell}, the code {default!r}"
