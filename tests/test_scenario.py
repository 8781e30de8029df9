"""Scenario files: validation messages, runs through fmpy, written results."""
import json

import pytest

from cvfmu.cli import main

pytestmark = pytest.mark.integration

GOOD = """
fmu = "{fmu}"
stop_time = 5.0
step = 0.5
outputs = ["f1", "KE", "V2", "V3"]
[parameters]
rtol = 1e-8
[[variants]]
name = "none"
parameters = {{ method = "none" }}
[[variants]]
name = "reimpose"
parameters = {{ method = "reimpose" }}
checks = [{{ output = "max_abs_V", max = 1e-12 }}]
[[variants]]
name = "broken"
parameters = {{ lA = -1.0 }}
[[checks]]
output = "KE"
target = "initial"
relative = true
tolerance = 1e-5
[invariants]
f1 = 0.6
KE = "initial"
"""


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_run_writes_csv_summary_plots_and_keeps_going_after_a_failed_variant(fmus, tmp_path,
                                                                            capsys):
    scenario = write(tmp_path, "small.toml", GOOD.format(fmu=fmus["FourBar"]))
    results = tmp_path / "results"
    assert main(["run", "--quiet", str(scenario), "--results", str(results)]) == 0
    out = results / "small"
    for name in ("none.csv", "reimpose.csv", "summary.json", "violation.png", "invariants.png"):
        assert (out / name).is_file(), name
    header = (out / "reimpose.csv").read_text().splitlines()[0]
    assert header.startswith("time,") and "max_abs_V" in header
    summary = {v["variant"]: v for v in json.loads((out / "summary.json").read_text())["variants"]}
    assert summary["reimpose"]["status"] == "ok"
    assert all(c["passed"] for c in summary["reimpose"]["checks"])
    assert summary["reimpose"]["final"]["time"] == 5.0
    assert summary["reimpose"]["n_steps"] > 0 and summary["reimpose"]["cpu_time"] > 0
    assert summary["broken"]["status"] == "failed" and "lA" in summary["broken"]["message"]
    assert "broken: failed" in capsys.readouterr().out
    # a later, invalid scenario does not touch what is already written
    bad = write(tmp_path, "bad.toml", GOOD.format(fmu=fmus["FourBar"]).replace(
        "stop_time = 5.0", "stop_time = -5.0"))
    assert main(["run", str(bad), "--results", str(results)]) == 2
    assert (out / "reimpose.csv").is_file()


@pytest.mark.parametrize("change, words", [
    (("step = 0.5", "step = 0.5\ncolour = 'red'"), ["colour", "unknown key", "expected one of"]),
    (("stop_time = 5.0", "stop_time = 'long'"), ["stop_time", "'long'", "must be a number"]),
    (("stop_time = 5.0", "stop_time = -5.0"), ["stop_time", "-5.0", "positive"]),
    (("rtol = 1e-8", "rtol = 'tight'"), ["rtol", "'tight'", "number", "Real parameter"]),
    (('"f1", "KE"', '"f1", "KE", "speed"'), ["speed", "not an output", "f1"]),
    (("[parameters]", "[inputs]\nforce = 1.0\n[parameters]"), ["force", "not an input", "torque"]),
])
def test_bad_scenario_stops_with_one_line_naming_file_key_value(fmus, tmp_path, capsys, change,
                                                                words):
    text = GOOD.format(fmu=fmus["FourBar"]).replace(*change)
    path = write(tmp_path, "bad.toml", text)
    assert main(["run", str(path), "--results", str(tmp_path / "r")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert str(path) in lines[0]
    for word in words:
        assert word in lines[0], lines[0]
    assert not (tmp_path / "r").exists()


def test_missing_fmu_file_is_named(tmp_path, capsys):
    path = write(tmp_path, "nofmu.toml", GOOD.format(fmu="NoSuch"))
    assert main(["validate", str(path), "--fmus", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "fmu" in err and "NoSuch" in err and "cvfmu build" in err


def test_paper_scenarios_validate(fmus, capsys):
    from pathlib import Path

    scenarios = sorted((Path(__file__).parent.parent / "scenarios" / "paper").glob("*.toml"))
    assert scenarios
    fmu_dir = str(next(iter(fmus.values())).parent)
    assert main(["validate", *map(str, scenarios), "--fmus", fmu_dir]) == 0
