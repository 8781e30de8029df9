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

from ..errors import CvfmuError

SSD = "SystemStructure.ssd"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
SSV_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String",
             "Enumeration": "Integer"}


class ChainError(CvfmuError, ValueError):
    """A chain has one or more problems; each line names the .ssp and the item."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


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


def load(path: Path) -> Chain:
    """Read and check an ``.ssp``; raises :class:`ChainError` listing every problem."""
    path = Path(path)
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
    problems = []
    components, refused = {}, set()  # refused: components already reported, not checked on
    for element in ssd.system.elements:
        fmu = Path(workdir.name) / element.source
        if not fmu.is_file():
            problems.append(f"{path}: component {element.name}: source {element.source!r} "
                            f"is not in the archive")
            refused.add(element.name)
            continue
        model = fmpy.read_model_description(str(fmu))
        if model.fmiVersion != "2.0":
            problems.append(f"{path}: component {element.name}: {element.source} is an FMI "
                            f"{model.fmiVersion} FMU; chains take FMI 2.0 FMUs (libcosim "
                            f"crashed on FMI 3.0 ones here)")
            refused.add(element.name)
            continue
        variables = {v.name: v for v in model.modelVariables}
        bindings, sets = {}, set()
        for binding in element.parameterBindings:
            for parameter_set in binding.parameterValues:
                sets.add(parameter_set.name)
                for p in parameter_set.parameters:
                    where = f"{path}: binding {element.name}.{p.name} = {p.value!r}"
                    v = variables.get(p.name)
                    if v is None:
                        problems.append(f"{where}: {element.name} ({Path(element.source).name})"
                                        f" has no variable {p.name!r}")
                        continue
                    if v.causality not in ("parameter", "input"):
                        problems.append(f"{where}: {p.name!r} is an {v.causality}; only "
                                        f"parameters and inputs take values")
                        continue
                    if SSV_TYPES.get(p.type) != v.type:
                        problems.append(f"{where}: type mismatch, the binding is {p.type} but "
                                        f"{p.name!r} is {v.type}")
                        continue
                    try:
                        bindings[p.name] = _python_value(p.type, p.value)
                    except ValueError as exc:
                        problems.append(f"{where}: {exc}")
        components[element.name] = Component(element.name, element.source, fmu, model,
                                              variables, bindings, sets)
    declared = _connector_types(root)
    connections, fed, broken_ends = [], {}, set()
    for c in ssd.system.connections:
        conn = Connection((c.startElement, c.startConnector), (c.endElement, c.endConnector))
        where = f"{path}: connection {conn}"
        ends = []
        problems_before = len(problems)
        if {conn.start[0], conn.end[0]} & refused:
            continue
        for (element, name), role in ((conn.start, "output"), (conn.end, "input")):
            comp = components.get(element)
            if comp is None:
                problems.append(f"{where}: no component {element!r} (components: "
                                f"{', '.join(components)})")
                break
            v = comp.variables.get(name)
            if v is None:
                problems.append(f"{where}: {element} ({Path(comp.source).name}) has no "
                                f"variable {name!r}")
                break
            if v.causality != role:
                rule = "starts at an output" if role == "output" else "ends at an input"
                problems.append(f"{where}: {element}.{name} is an {v.causality}, a connection "
                                f"{rule}")
                break
            if declared.get((element, name), v.type) != v.type:
                problems.append(f"{where}: type mismatch, the SSD declares {element}.{name} "
                                f"{declared[(element, name)]} but the FMU has {v.type}")
                break
            ends.append(v)
        else:
            if ends[0].type != ends[1].type:
                problems.append(f"{where}: type mismatch, {'.'.join(conn.start)} is "
                                f"{ends[0].type} but {'.'.join(conn.end)} is {ends[1].type}")
            elif conn.end in fed:
                problems.append(f"{where}: {'.'.join(conn.end)} is already fed by {fed[conn.end]}")
            else:
                fed[conn.end] = conn
                connections.append(conn)
        if len(problems) > problems_before:
            broken_ends.add(conn.end[0])
    for comp in components.values():
        if comp.name in broken_ends:
            continue  # its inputs were meant to be fed by a broken connection: said once
        for v in comp.model.modelVariables:
            if v.causality == "input" and (comp.name, v.name) not in fed \
                    and v.name not in comp.bindings:
                problems.append(f"{path}: input {comp.name}.{v.name} is not connected (and no "
                                f"binding gives it a value); connect it or bind it")
    set_names = set().union(*(c.binding_sets for c in components.values())) if components \
        else set()
    if len(set_names) > 1:
        problems.append(f"{path}: the parameter bindings name {len(set_names)} parameter sets "
                        f"({', '.join(sorted(set_names))}); give them one name, since ecos "
                        f"applies only the one set named at initialization")
    start, stop, step = _experiment(root)
    if problems:
        workdir.cleanup()
        raise ChainError(problems)
    return Chain(path, ssd.name or path.stem, components, connections, start,
                 stop if stop is not None else start + 1.0, step, workdir)
