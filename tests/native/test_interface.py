"""One interface table, printed many times: every built FMU's model description, its
documentation page and the guide's tables agree with the table they come from
(cvfmu.fmi.interface), for Python FMI 2.0 and 3.0 and native FMUs alike; an option declared by
a method appears in all of them without being named anywhere else."""
import dataclasses
import re
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

from cvfmu.engine.integrators import INTEGRATORS
from cvfmu.engine.methods import METHODS, Baumgarte, method_options
from cvfmu.engine.options import Option
from cvfmu.engine.simulation import all_options
from cvfmu.fmi import annotation, interface
from cvfmu.mechanisms import MECHANISMS
from cvfmu.partners import PARTNERS
from tests.paths import ROOT

DOCS = ROOT / "docs"
FMI2_TYPES = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}


def description_of(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return (ElementTree.fromstring(archive.read("modelDescription.xml")),
                archive.read("documentation/index.html").decode())


def table_of(name):
    kind = {"FourBar": "fourbar", "Tricycle": "tricycle", "Beam": "beam"}
    if name in kind:
        return interface.of_mechanism(MECHANISMS[kind[name]])
    return interface.of_partner(PARTNERS[{"SpeedController": "speed_controller",
                                          "PathDriver": "path_driver"}[name]])


def assert_fmi2_agrees(root, page, table):
    elements = list(root.find("ModelVariables"))
    assert [e.get("name") for e in elements] == [v.name for v in table.variables]
    for index, (element, v) in enumerate(zip(elements, table.variables)):
        assert int(element.get("valueReference")) == index
        assert element.get("causality") == v.causality
        assert element.get("description") == v.description
        number = element.find(FMI2_TYPES[v.kind])
        assert number is not None, v.name
        assert (number.get("unit") or "") == (v.unit if v.kind is float else "")
        for attribute, bound in (("min", v.minimum), ("max", v.maximum)):
            assert number.get(attribute) == (None if bound is None else repr(v.kind(bound)))
        if v.causality != "output":
            start = number.get("start")
            expected = {True: "true", False: "false"}.get(v.default) if v.kind is bool \
                else v.default
            assert type(v.default)(start) == expected if v.kind is not bool \
                else start == expected
        assert f"<td>{v.name}</td>" in page, f"{v.name} missing from the page"
    declared = annotation.read_root(root)
    assert declared["choices"] == {k: list(c) for k, c in table.choices().items()}
    assert declared["effects"] == table.effects
    assert declared["violations"] == [s.name for s in table.violations]
    for option, choices in table.choices().items():
        listed = re.search(rf'<ul class="choices" id="choices-{option}">(.*?)</ul>', page,
                           re.S).group(1)
        assert re.findall(r"<code>([^<]+)</code>", listed) == list(choices)


@pytest.mark.parametrize("name", ["FourBar", "Tricycle", "Beam", "SpeedController",
                                  "PathDriver"])
def test_every_python_fmi2_fmu_agrees_with_its_table(fmus, name):
    root, page = description_of(fmus[name])
    assert_fmi2_agrees(root, page, table_of(name))


@pytest.mark.parametrize("name", ["FourBar", "Beam"])
def test_every_fmi3_fmu_carries_its_tables_ranges_and_choices(fmus3, name):
    root, page = description_of(fmus3[name])
    table = table_of(name)
    scalars = {e.get("name"): e for e in root.find("ModelVariables")}
    for v in table.variables:
        if v.group is not None and v.causality == "parameter":  # FMI 3.0: the array q_0, u_0
            assert f"{v.group}_0" in scalars
            continue
        assert v.name in scalars, v.name
        for attribute, bound in (("min", v.minimum), ("max", v.maximum)):
            assert scalars[v.name].get(attribute) == (
                None if bound is None else repr(v.kind(bound))), v.name
    assert annotation.read_root(root)["choices"] == {k: list(c)
                                                    for k, c in table.choices().items()}


def test_the_native_description_and_c_table_agree_with_the_native_table(tmp_path, monkeypatch,
                                                                       native_toolchain):
    """The native build prints its description and its C table from the same table (the
    Python one with the native runtime's choices), and makes no Python FMU on the way."""
    from cvfmu.fmi import build as python_build
    from cvfmu.native import build as native_build
    from cvfmu.symbolic import compile_model, load_model_file

    made = []
    monkeypatch.setattr(python_build, "build_unit", lambda *a, **k: made.append(a))
    monkeypatch.setenv("CVFMU_CACHE", str(tmp_path / "cache"))
    fmu = native_build.build_native_fmu(Path("models/fourbar.py").resolve(), tmp_path,
                                        name="FourBar")
    assert made == []  # no template Python FMU
    model = load_model_file(Path("models/fourbar.py").resolve())
    model.name = "FourBar"
    table = native_build.native_interface(interface.of_mechanism(compile_model(model)[0]))
    root, page = description_of(fmu)
    assert_fmi2_agrees(root, page, table)
    assert table.choices() == {"method": native_build.NATIVE_METHODS,
                               "integrator": native_build.NATIVE_INTEGRATORS}
    with zipfile.ZipFile(fmu) as archive:
        c_table = archive.read("sources/fmu_table.c").decode()
    assert re.findall(r'^    \{"(\w+)", ', c_table, re.M) == [v.name for v in table.variables]


def test_the_guides_fmu_table_names_every_choice_and_option():
    """docs/fmus.md's table of the built-in FMUs' variables: the method and integrator
    choices as declared, and every option the FMU has (per constraint as alpha2 ...)."""
    text = (DOCS / "fmus.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| method parameters"))
    assert f"(`{' '.join(METHODS)}`)" in row
    assert f"(`{' '.join(INTEGRATORS)}`)" in row
    scalars = [v.name for v in interface.option_rows()]
    for name in scalars:
        assert f"`{name}`" in row, name
    for _, option in method_options().values():
        if option.per_constraint:
            assert f"{option.name}2" in row


def test_cvfmu_options_and_its_docstring_come_from_the_declarations():
    import cvfmu

    names = [f.name for f in dataclasses.fields(cvfmu.Options)]
    assert names == [o.name for o in all_options()]
    for o in all_options():
        assert f"{o.name} :" in cvfmu.Options.__doc__
        assert getattr(cvfmu.Options(), o.name) == o.default


def test_an_option_declared_by_one_method_reaches_the_api_and_the_fmu(monkeypatch):
    """Adding an option to one method is one declaration in that method: the list of
    options (from which cvfmu.Options is made at import), its check and the FMU's table
    follow (the throwaway option ``gamma_limit``, added to baumgarte here only)."""
    import cvfmu
    from cvfmu.engine import simulation

    extra = Option("gamma_limit", float, 1.0, "a throwaway option of baumgarte", "1/s",
                   positive=True)
    monkeypatch.setattr(Baumgarte, "options", Baumgarte.options + (extra,))
    names = [o.name for o in simulation.all_options()]
    assert "gamma_limit" in names
    rows = interface.of_mechanism(MECHANISMS["fourbar"]).variables
    row = next(v for v in rows if v.name == "gamma_limit")
    assert (row.unit, row.minimum, row.positive, row.meaning) == ("1/s", 0.0, True,
                                                                  ("option", "gamma_limit"))
    assert extra.check(2.0) == 2.0
    with pytest.raises(cvfmu.ParameterError, match="option `gamma_limit` must be positive, got -1"):
        extra.check(-1.0)
