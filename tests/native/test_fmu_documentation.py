"""Self-describing FMUs: every FMU kind cvfmu builds carries documentation/index.html written
from its final model description (every variable with its unit and range, the choices of
method and integrator), one unit per quantity, the same ranges and base units in FMI 3.0 as
in FMI 2.0, and model descriptions that fmpy and an independent checker both find clean."""
import shutil
import zipfile
from html.parser import HTMLParser
from xml.etree import ElementTree

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from cvfmu.fmi.interface import BASE_UNITS
from cvfmu.fmi.documentation import ENTRY, index_html
from cvfmu.engine.integrators import INTEGRATORS
from cvfmu.engine.methods import METHODS
from cvfmu.native.build import NATIVE_INTEGRATORS, NATIVE_METHODS, compiler

HAVE_TOOLS = bool(compiler() and shutil.which("cmake"))
VOID = {"meta", "br", "hr", "img", "link", "input", "col", "area", "base", "wbr", "source"}


class Page(HTMLParser):
    """What a reader of index.html finds: the variable rows by name, the listed choices, and
    whether every element is closed where it was opened."""

    def __init__(self, text):
        super().__init__()
        self.rows, self.choices, self.open, self.problems = {}, {}, [], []
        self.headers, self.assets = [], []
        self._row = self._cell = self._list = self._header = None
        self._item = False
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.assets += [v for k, v in attrs.items() if k in ("src", "href")]
        if tag in ("script", "link", "img", "iframe"):
            self.assets.append(tag)
        if tag not in VOID:
            self.open.append(tag)
        if tag == "table":
            self.headers.append([])
        if tag == "tr" and attrs.get("id", "").startswith("var-"):
            self._row = []
        elif tag == "td" and self._row is not None:
            self._cell = []
        elif tag == "th" and self._row is None:
            self._header = []
        elif tag == "ul" and attrs.get("id", "").startswith("choices-"):
            self._list = self.choices.setdefault(attrs["id"].removeprefix("choices-"), [])
        elif tag == "li" and self._list is not None:
            self._list.append("")
            self._item = True

    def handle_endtag(self, tag):
        if not self.open or self.open[-1] != tag:
            self.problems.append(f"</{tag}> closes {self.open[-1:] or 'nothing'}")
        else:
            self.open.pop()
        if tag == "td" and self._cell is not None:
            self._row.append("".join(self._cell))
            self._cell = None
        elif tag == "th" and self._header is not None:
            self.headers[-1].append("".join(self._header))
            self._header = None
        elif tag == "tr" and self._row is not None:
            self.rows[self._row[0]] = self._row
            self._row = None
        elif tag == "li":
            self._item = False
        elif tag == "ul":
            self._list = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._header is not None:
            self._header.append(data)
        if self._item:
            self._list[-1] += data


def _page(fmu) -> tuple[Page, str]:
    with zipfile.ZipFile(fmu) as archive:
        text = archive.read(ENTRY).decode("utf-8")
    return Page(text), text


@pytest.fixture(scope="module")
def every_kind(fmus, fmus3, model_fmus, native_fourbar):
    """One FMU of each kind cvfmu builds, and the partner blocks, by a label."""
    return {"FMI 2.0 FourBar": fmus["FourBar"], "FMI 2.0 Beam": fmus["Beam"],
            "FMI 2.0 PathDriver": fmus["PathDriver"], "FMI 3.0 FourBar": fmus3["FourBar"],
            "FMI 3.0 Beam": fmus3["Beam"], "FMI 3.0 SpeedController": fmus3["SpeedController"],
            "symbolic FourBarSym": model_fmus["FourBarSym"], "native FourBar": native_fourbar}


KINDS = ["FMI 2.0 FourBar", "FMI 2.0 Beam", "FMI 2.0 PathDriver", "FMI 3.0 FourBar",
         "FMI 3.0 Beam", "FMI 3.0 SpeedController", "symbolic FourBarSym", "native FourBar"]


@pytest.mark.integration
@pytest.mark.parametrize("kind", KINDS)
def test_index_html_lists_every_variable_with_its_unit_and_range(every_kind, kind):
    page, text = _page(every_kind[kind])
    md = read_model_description(str(every_kind[kind]))
    assert text.startswith("<!DOCTYPE html>") and page.problems == [] and page.open == []
    assert page.assets == [], "the page must be self-contained"
    assert md.modelName in text and md.fmiVersion in text and md.generationTool in text
    columns = ["name", "causality", "variability", "type", "start", "unit", "min", "max",
               "description"]
    assert columns in page.headers
    for v in md.modelVariables:
        row = dict(zip(columns, page.rows[v.name]))
        assert (row["causality"], row["unit"]) == (v.causality, v.unit or ""), v.name
        assert row["type"].startswith(v.type), v.name
        for end in ("min", "max"):
            declared = getattr(v, end)
            assert (float(row[end]) if row[end] else None) == (
                None if declared is None else float(declared)), (v.name, end)
        assert row["description"] == (v.description or ""), v.name
    if md.defaultExperiment is not None:
        assert f"<td>{md.defaultExperiment.stopTime}</td>" in text


@pytest.mark.integration
@pytest.mark.parametrize("kind", ["FMI 2.0 FourBar", "FMI 3.0 FourBar", "symbolic FourBarSym",
                                  "native FourBar"])
def test_index_html_lists_the_choices_of_method_and_integrator(every_kind, kind):
    page, text = _page(every_kind[kind])
    native = kind.startswith("native")
    assert page.choices["method"] == [m + (" (default)" if m == "reimpose" else "")
                                      for m in (NATIVE_METHODS if native else METHODS)]
    assert page.choices["integrator"] == [i + (" (default)" if i == "kutta_merson" else "")
                                          for i in (NATIVE_INTEGRATORS if native else INTEGRATORS)]
    assert "kinetic-energy metric" in text and "V2" in text and "crank_torque" in text
    assert ("C sources are in sources/" in text) == native and ("fourbar.py" in text) == (
        native or kind.startswith("symbolic"))


@pytest.mark.integration
@pytest.mark.parametrize("kind", KINDS)
def test_fmpy_finds_no_problem_and_still_runs_the_fmu(every_kind, kind):
    fmu = every_kind[kind]
    assert validate_fmu(str(fmu)) == []
    stop = 10 * float(read_model_description(str(fmu)).defaultExperiment.stepSize)
    result = simulate_fmu(str(fmu), stop_time=stop)  # the default experiment's step
    assert result["time"][-1] == pytest.approx(stop)


@pytest.mark.integration
@pytest.mark.parametrize("kind", KINDS)
def test_an_independent_checker_finds_no_problem(every_kind, kind, caplog):
    """fmu_manipulation_toolbox's checks: the official XSD schemas of its own copy, read by
    xmlschema (not fmpy's copy through lxml), and the FMI rules no schema expresses."""
    operations = pytest.importorskip("fmu_manipulation_toolbox.operations", reason=(
        "the independent checker is the package fmu-manipulation-toolbox"))
    from fmu_manipulation_toolbox.checker import OperationGenericCheck, OperationSemanticCheck

    schema, semantic = OperationGenericCheck(), OperationSemanticCheck()
    with caplog.at_level("ERROR", logger="fmu_manipulation_toolbox"):
        with operations.FMU(str(every_kind[kind])) as fmu:
            fmu.apply_operation(schema)
            fmu.apply_operation(semantic)
    assert [r.getMessage() for r in caplog.records if r.levelname == "ERROR"] == []
    assert schema.compliant_with_version in ("2.0", "3.0") and semantic.errors == []


@pytest.mark.integration
def test_one_unit_per_quantity_kinetic_energy_in_joules(fmus, fmus3, native_fourbar):
    """KE is "J" like every energy; the native FourBar, a drop-in replacement for the
    built-in one, now declares the same unit for every variable."""
    units = {v.name: v.unit for v in read_model_description(str(fmus["FourBar"])).modelVariables}
    assert units["KE"] == units["energy"] == units["projection_energy"] == "J"
    assert {v.name: v.unit for v in read_model_description(str(native_fourbar)).modelVariables
            } == units
    fmi3 = read_model_description(str(fmus3["FourBar"]))
    assert {v.name: v.unit for v in fmi3.modelVariables}["KE"] == "J"


@pytest.mark.integration
@pytest.mark.parametrize("name", ["FourBar", "Beam", "PathDriver", "SpeedController"])
def test_fmi3_declares_the_fmi2_ranges_base_units_and_default_experiment(fmus, fmus3, name):
    two, three = (read_model_description(str(f[name])) for f in (fmus, fmus3))
    ranges = {v.name: (v.min, v.max) for v in two.modelVariables if v.min or v.max}
    assert ranges and {v.name: (v.min, v.max) for v in three.modelVariables
                       if v.min or v.max} == ranges
    base = {u.name: repr(u.baseUnit) for u in two.unitDefinitions}
    assert {u.name: repr(u.baseUnit) for u in three.unitDefinitions if u.name in base} == base
    e2, e3 = two.defaultExperiment, three.defaultExperiment
    assert (e3.startTime, e3.stopTime, e3.stepSize) == (e2.startTime, e2.stopTime, e2.stepSize)


def test_every_unit_of_the_built_in_fmus_has_its_base_units():
    from cvfmu.fmi.build import BUILT_IN
    from cvfmu.fmi.core import MechanismCore, PartnerCore

    for name, (kind, target, _) in BUILT_IN.items():
        core = (MechanismCore if kind == "mechanism" else PartnerCore)(target, name,
                                                                       lambda *_: None)
        assert {u for u in core.units.values() if u} <= set(BASE_UNITS), name


def test_every_text_is_escaped_and_the_page_needs_no_model_file():
    root = ElementTree.fromstring(
        '<fmiModelDescription fmiVersion="2.0" modelName="A&lt;b&gt;" guid="{1}" '
        'description="&lt;script&gt;alert(1)&lt;/script&gt; &amp; more">'
        '<CoSimulation modelIdentifier="A"/><ModelVariables>'
        '<ScalarVariable name="x&quot;y" valueReference="0" causality="output" '
        'description="a &lt;b&gt;"><Real unit="m&lt;"/></ScalarVariable>'
        '</ModelVariables><ModelStructure/></fmiModelDescription>')
    text = index_html(root)
    assert "<script>" not in text and "&lt;script&gt;" in text and "&amp; more" in text
    page = Page(text)
    assert page.problems == [] and page.rows['x"y'][5] == "m<"
    assert "None declared" in text and "The method" not in text  # no method: a partner
