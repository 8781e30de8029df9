"""Co-simulation chains as SSP archives: pack them, read them, check them against the FMUs.

A chain's source is a folder ``scenarios/chains/<name>/`` holding ``SystemStructure.ssd``;
:func:`pack` zips it with the FMUs its components name (``resources/<Model>.fmu``) into
``<name>.ssp``, the archive every engine reads. :func:`load` parses the archive with fmpy's
SSD reader (schema-validated), reads each FMU's model description and checks every
connection and parameter binding; each problem is one line naming the ``.ssp``, the
connection or binding, and what is wrong (:class:`ChainError`).

Conventions the engines rely on (see the engine table of the guide's hosts page):

* parameter bindings are inline ``ssv:ParameterSet`` elements on the components, all with one name
  (ecos applies a parameter set only when it is named at initialization);
* the communication step is the ``osp:FixedStepAlgorithm baseStepSize`` annotation of the
  DefaultExperiment (libcosim reads it from there); ``--step`` overrides it;
* every input of every FMU is connected or bound: an input left at its start value by
  accident is an error, not a silent constant.
"""
from __future__ import annotations

import dataclasses
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import fmpy
from fmpy.ssp.ssd import read_ssd

from ..errors import ChainError

SSD = "SystemStructure.ssd"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
SSV_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String",
             "Enumeration": "Integer"}


@dataclasses.dataclass
class Component:
    name: str
    source: str                      # path inside the archive
    fmu: Path                        # the extracted FMU file
    model: object                    # fmpy's ModelDescription
    variables: dict                  # name -> fmpy ModelVariable
    bindings: dict                   # variable name -> value (Python type of its FMI type)
    binding_sets: set                # names of the parameter sets bound to it


@dataclasses.dataclass
class Connection:
    start: tuple[str, str]           # (element, variable)
    end: tuple[str, str]

    def __str__(self):
        return f"{'.'.join(self.start)} -> {'.'.join(self.end)}"


@dataclasses.dataclass
class Chain:
    path: Path
    name: str
    components: dict[str, Component]
    connections: list[Connection]
    start_time: float
    stop_time: float
    step: float | None
    workdir: tempfile.TemporaryDirectory

    @property
    def parameter_set(self) -> str | None:
        """The one name the bindings share (None if there are no bindings)."""
        names = set().union(*(c.binding_sets for c in self.components.values()))
        return next(iter(names)) if names else None

    def recorded(self) -> list[tuple[str, str]]:
        """(element, variable) of every Real output, in component and model order."""
        return [(c.name, v.name) for c in self.components.values()
                for v in c.model.modelVariables if v.causality == "output" and v.type == "Real"]


def pack(source: Path, fmu_dir: Path, dest: Path | None = None) -> Path:
    """Zip ``source/SystemStructure.ssd`` with the FMUs it names (taken from ``fmu_dir``)."""
    source, fmu_dir = Path(source), Path(fmu_dir)
    ssd = source / SSD
    if not ssd.is_file():
        raise FileNotFoundError(f"{source}: no {SSD}")
    dest = Path(dest) if dest else source.with_suffix(".ssp")
    root = ElementTree.parse(ssd).getroot()
    sources = sorted({c.get("source") for c in root.iter(f"{{{NS['ssd']}}}Component")})
    tmp = dest.with_suffix(".ssp.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(ssd, SSD)
        for name in sources:
            fmu = fmu_dir / Path(name).name
            if not fmu.is_file():
                tmp.unlink()
                raise FileNotFoundError(f"{ssd}: component source {name!r} needs {fmu}, "
                                        f"which does not exist (run `cvfmu build` first)")
            archive.write(fmu, name)
    tmp.replace(dest)
    return dest


def pack_all(chains_dir: Path, fmu_dir: Path) -> list[Path]:
    """Pack every chain folder ``chains_dir/*/SystemStructure.ssd``."""
    return [pack(ssd.parent, fmu_dir) for ssd in sorted(Path(chains_dir).glob(f"*/{SSD}"))]


def load(path: Path) -> Chain:
    """Read and check an ``.ssp``; raises :class:`ChainError` listing every problem.

    Three steps: :func:`_read` turns the archive into plain data (:class:`_Read`),
    :func:`_problems` finds every problem in it, :func:`_build` makes the :class:`Chain`
    of an archive without problems.
    """
    path = Path(path)
    read = _read(path)
    problems = _problems(path, read)
    if problems:
        read.workdir.cleanup()
        raise ChainError(problems)
    return _build(path, read)


# reading: the archive into plain data, nothing judged yet -----------------------------------

@dataclasses.dataclass
class _Parameter:
    """One value a parameter binding gives, as the SSD spells it."""
    name: str
    type: str                        # the SSV type: Real, Integer, Boolean, String, Enumeration
    value: str


@dataclasses.dataclass
class _Element:
    """One component of the SSD with the FMU its source names (if the archive has it)."""
    name: str
    source: str                      # path inside the archive
    fmu: Path                        # where it is extracted
    model: object | None             # fmpy's ModelDescription; None: no such file
    variables: dict                  # name -> fmpy ModelVariable
    parameter_sets: set              # names of the parameter sets bound to it
    parameters: list[_Parameter]     # every value of those sets, in SSD order


@dataclasses.dataclass
class _Read:
    """An ``.ssp`` as read: its SSD's system and experiment, the FMUs extracted."""
    name: str | None
    elements: list[_Element]
    connections: list[Connection]
    declared: dict[tuple[str, str], str]   # (element, connector) -> type the SSD declares
    experiment: tuple[float, float | None, float | None]  # start, stop, step
    workdir: tempfile.TemporaryDirectory   # the extracted archive


def _read(path: Path) -> _Read:
    """The archive at ``path`` read and extracted; ChainError if it is no SSP archive."""
    if not path.is_file():
        raise ChainError([f"{path}: no such file"])
    try:
        ssd = read_ssd(str(path))
        with zipfile.ZipFile(path) as archive:
            root = ElementTree.fromstring(archive.read(SSD))
    except Exception as exc:  # schema or XML errors, a zip without SystemStructure.ssd
        raise ChainError([f"{path}: not a valid SSP archive: {exc}"]) from None
    workdir = tempfile.TemporaryDirectory(prefix="cvfmu_chain_")
    fmpy.extract(str(path), workdir.name)
    elements = [_read_element(element, Path(workdir.name)) for element in ssd.system.elements]
    connections = [Connection((c.startElement, c.startConnector), (c.endElement, c.endConnector))
                   for c in ssd.system.connections]
    return _Read(ssd.name, elements, connections, _connector_types(root), _experiment(root),
                 workdir)


def _read_element(element, unzipped: Path) -> _Element:
    """One of fmpy's SSD components as plain data, with its FMU's model description."""
    fmu = unzipped / element.source
    model = fmpy.read_model_description(str(fmu)) if fmu.is_file() else None
    variables = {v.name: v for v in model.modelVariables} if model is not None else {}
    sets = [s for binding in element.parameterBindings for s in binding.parameterValues]
    return _Element(element.name, element.source, fmu, model, variables,
                    {s.name for s in sets},
                    [_Parameter(p.name, p.type, p.value) for s in sets for p in s.parameters])


def _connector_types(root) -> dict[tuple[str, str], str]:
    """(element, connector) -> the type the SSD declares for it (Real, Integer...)."""
    types = {}
    for comp in root.iter(f"{{{NS['ssd']}}}Component"):
        for conn in comp.iterfind("ssd:Connectors/ssd:Connector", NS):
            for child in conn:
                tag = child.tag.split("}")[1]
                if tag in SSV_TYPES:
                    types[(comp.get("name"), conn.get("name"))] = SSV_TYPES[tag]
    return types


def _experiment(root) -> tuple[float, float | None, float | None]:
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is None:
        return 0.0, None, None
    step = exp.find(".//osp:FixedStepAlgorithm", NS)
    stop = exp.get("stopTime")
    return (float(exp.get("startTime", 0.0)), float(stop) if stop is not None else None,
            float(step.get("baseStepSize")) if step is not None else None)


# checking: every problem, one line each naming the .ssp, the item and what is wrong ---------

def _problems(path: Path, read: _Read) -> list[str]:
    """Every problem of a read ``.ssp``, in SSD order: components and their bindings, then
    connections, then inputs nothing feeds, then the parameter sets' names.

    A component whose FMU is refused is not checked on, nor are its connections; an input
    meant to be fed by a broken connection is not reported again as unconnected.
    """
    problems, accepted, refused, bound = [], {}, set(), {}
    for element in read.elements:
        refusal = _fmu_problem(path, element)
        if refusal:
            problems.append(refusal)
            refused.add(element.name)
            continue
        accepted[element.name] = element
        found = [_binding_problem(path, element, p) for p in element.parameters]
        problems += [f for f in found if f]
        bound[element.name] = {p.name for p, f in zip(element.parameters, found) if not f}
    found, fed, broken_ends = _connection_problems(path, read, accepted, refused)
    problems += found
    for element in accepted.values():
        if element.name not in broken_ends:  # else its inputs' connection is reported: once
            problems += _unfed_inputs(path, element, fed, bound[element.name])
    problems += _parameter_set_problems(path, accepted.values())
    return problems


def _fmu_problem(path: Path, element: _Element) -> str | None:
    """Why a component's FMU cannot be part of a chain, or None."""
    where = f"{path}: component {element.name}"
    if element.model is None:
        return f"{where}: source {element.source!r} is not in the archive"
    if element.model.fmiVersion != "2.0":
        return (f"{where}: {element.source} is an FMI {element.model.fmiVersion} FMU; chains "
                f"take FMI 2.0 FMUs (libcosim crashed on FMI 3.0 ones here)")
    return None


def _binding_problem(path: Path, element: _Element, p: _Parameter) -> str | None:
    """What is wrong with one value a binding gives a component, or None."""
    where = f"{path}: binding {element.name}.{p.name} = {p.value!r}"
    v = element.variables.get(p.name)
    if v is None:
        return f"{where}: {element.name} ({Path(element.source).name}) has no variable {p.name!r}"
    if v.causality not in ("parameter", "input"):
        return f"{where}: {p.name!r} is an {v.causality}; only parameters and inputs take values"
    if SSV_TYPES.get(p.type) != v.type:
        return f"{where}: type mismatch, the binding is {p.type} but {p.name!r} is {v.type}"
    try:
        _python_value(p.type, p.value)
    except ValueError as exc:
        return f"{where}: {exc}"
    return None


def _connection_problems(path: Path, read: _Read, accepted: dict, refused: set
                         ) -> tuple[list[str], dict, set]:
    """(problems, the input each sound connection feeds -> it, the components a broken
    connection was meant to feed) of every connection not touching a refused component."""
    problems, fed, broken_ends = [], {}, set()
    for conn in read.connections:
        if {conn.start[0], conn.end[0]} & refused:
            continue
        problem = _connection_problem(path, conn, accepted, read.declared, fed)
        if problem:
            problems.append(problem)
            broken_ends.add(conn.end[0])
        else:
            fed[conn.end] = conn
    return problems, fed, broken_ends


def _connection_problem(path: Path, conn: Connection, accepted: dict, declared: dict,
                        fed: dict) -> str | None:
    """What is wrong with one connection (given the connections ``fed`` accepted before
    it), or None."""
    where = f"{path}: connection {conn}"
    for end, role in ((conn.start, "output"), (conn.end, "input")):
        problem = _end_problem(where, end, role, accepted, declared)
        if problem:
            return problem
    start, end = (accepted[e].variables[n] for e, n in (conn.start, conn.end))
    if start.type != end.type:
        return (f"{where}: type mismatch, {'.'.join(conn.start)} is {start.type} but "
                f"{'.'.join(conn.end)} is {end.type}")
    if conn.end in fed:
        return f"{where}: {'.'.join(conn.end)} is already fed by {fed[conn.end]}"
    return None


def _end_problem(where: str, end: tuple[str, str], role: str, accepted: dict,
                 declared: dict) -> str | None:
    """What is wrong with one end of a connection (``role``: the causality it needs)."""
    element, name = end
    comp = accepted.get(element)
    if comp is None:
        return f"{where}: no component {element!r} (components: {', '.join(accepted)})"
    v = comp.variables.get(name)
    if v is None:
        return f"{where}: {element} ({Path(comp.source).name}) has no variable {name!r}"
    if v.causality != role:
        rule = "starts at an output" if role == "output" else "ends at an input"
        return f"{where}: {element}.{name} is an {v.causality}, a connection {rule}"
    if declared.get(end, v.type) != v.type:
        return (f"{where}: type mismatch, the SSD declares {element}.{name} {declared[end]} "
                f"but the FMU has {v.type}")
    return None


def _unfed_inputs(path: Path, element: _Element, fed: dict, bound: set) -> list[str]:
    """One line per input of a component that no connection feeds and no binding sets."""
    return [f"{path}: input {element.name}.{v.name} is not connected (and no binding gives it "
            f"a value); connect it or bind it"
            for v in element.model.modelVariables
            if v.causality == "input" and (element.name, v.name) not in fed
            and v.name not in bound]


def _parameter_set_problems(path: Path, elements) -> list[str]:
    """The bindings must name one parameter set (ecos applies only one)."""
    names = set().union(*(e.parameter_sets for e in elements))
    if len(names) <= 1:
        return []
    return [f"{path}: the parameter bindings name {len(names)} parameter sets "
            f"({', '.join(sorted(names))}); give them one name, since ecos applies only the "
            f"one set named at initialization"]


def _python_value(ssv_type: str, text: str):
    if ssv_type == "Real":
        return float(text)
    if ssv_type in ("Integer", "Enumeration"):
        return int(text)
    if ssv_type == "Boolean":
        if text not in ("true", "false", "1", "0"):
            raise ValueError(f"a Boolean is true or false, got {text!r}")
        return text in ("true", "1")
    return text


# building: the Chain of an archive without problems -----------------------------------------

def _build(path: Path, read: _Read) -> Chain:
    """The :class:`Chain` of a read ``.ssp`` that :func:`_problems` found nothing wrong with."""
    start, stop, step = read.experiment
    components = {e.name: _component(e) for e in read.elements}
    return Chain(path, read.name or path.stem, components, read.connections, start,
                 stop if stop is not None else start + 1.0, step, read.workdir)


def _component(element: _Element) -> Component:
    bindings = {p.name: _python_value(p.type, p.value) for p in element.parameters}
    return Component(element.name, element.source, element.fmu, element.model,
                     element.variables, bindings, element.parameter_sets)
