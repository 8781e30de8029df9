"""What a study measures of each run: the columns of study.csv, declared once (:class:`TableRow`).

A target of a tuning (:mod:`.targets`) names one of these measures; docs/studies.md documents
every column (tests/test_docs.py holds the two to each other).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Mapping


def _measure(kind: str):
    """A measured column: ``cost`` (what a run costs) or ``accuracy`` (how far it is off);
    NaN where a run measured nothing (it failed, or did not get that far)."""
    return dataclasses.field(default=math.nan, metadata={"measure": kind})


@dataclasses.dataclass
class TableRow:
    """One line of study.csv: the point (method, integrator, tolerance), its status and note,
    what it measured, each invariant's error (a column ``err_<name>`` each) and the key that
    names its row file."""
    method: str
    integrator: str
    rtol: float
    status: str = ""
    note: str = ""
    cpu_time: float = _measure("cost")
    n_steps: float = _measure("cost")
    n_rhs: float = _measure("cost")
    max_abs_V: float = _measure("accuracy")
    max_residual: float = _measure("accuracy")
    reference_error: float = _measure("accuracy")
    mescd: float = _measure("accuracy")
    invariant_errors: dict[str, float] = dataclasses.field(default_factory=dict)
    key: str = ""

    @classmethod
    def of(cls, finished: Mapping) -> TableRow:
        """The line of a finished row (:func:`.study.run_point`); a measure it lacks is NaN."""
        start = finished["start_values"]
        return cls(method=start["method"], integrator=start["integrator"], rtol=start["rtol"],
                   status=finished.get("status", ""), note=finished.get("note", ""),
                   **{m: finished.get(m, math.nan) for m in METRICS},
                   invariant_errors=dict(finished.get("invariant_errors", {})),
                   key=finished["key"])

    def columns(self) -> dict:
        """The line as study.csv's columns, in their order (the invariants' errors where the
        field ``invariant_errors`` stands)."""
        out = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name == "invariant_errors":
                out.update({f"err_{name}": err for name, err in value.items()})
            else:
                out[field.name] = value
        return out


#: the measured columns, and those of them that say how accurate a run is
METRICS = tuple(f.name for f in dataclasses.fields(TableRow) if "measure" in f.metadata)
ACCURACY_MEASURES = tuple(f.name for f in dataclasses.fields(TableRow)
                          if f.metadata.get("measure") == "accuracy")


def measure_names(s) -> list[str]:
    """The measures a study computes of each run of the scene ``s`` (the columns of
    study.csv a target may name): the accuracy measures and each invariant's error."""
    names = list(ACCURACY_MEASURES) + [f"err_{name}" for name in s.invariants]
    if isinstance(s.study, dict) and s.study.get("energy_balance"):
        names.append("err_energy_balance")
    return names
