"""`cvfmu tune`: the pick on a small four-bar scene against a grid computed here with fmpy
alone; an unreachable target; misspelt measures refused by `cvfmu validate`."""
import csv
import json
import math

import fmpy
import numpy as np
import pytest

from cvfmu.cli import main

pytestmark = pytest.mark.integration

SCENE = """
fmu = "{fmu}"
stop_time = 60.0
step = 10.0
outputs = ["q1", "u1", "f1", "KE", "V2", "V3"]
[invariants]
f1 = 0.6
KE = "initial"
[study]
compare = ["q1", "u1"]
reference = {{ integrator = "DOP853", rtol = 1e-10, method = "reimpose" }}
[tune]
targets = [{targets}]
methods = ["none", "reimpose"]
integrators = ["DOP853"]
rtols = [{rtols}]
"""
KE_BOUND, F1_BOUND = 1e-8, 1e-10


def errors(fmu, start: dict) -> tuple[float, float, int]:
    """(max |KE/KE0 - 1|, max |f1 - 0.6|, RHS evaluations) of a 60 s run, from fmpy's
    recorded outputs alone (no cvfmu code in between)."""
    result = fmpy.simulate_fmu(str(fmu), stop_time=60.0, output_interval=10.0,
                               start_values=start, output=["KE", "f1", "n_rhs"])
    return (float(np.max(np.abs(result["KE"] / result["KE"][0] - 1))),
            float(np.max(np.abs(result["f1"] - 0.6))), int(result["n_rhs"][-1]))


def meets(fmu, method, rtol):
    ke, f1, n_rhs = errors(fmu, {"method": method, "integrator": "DOP853", "rtol": rtol,
                                 "atol": rtol * 1e-2})
    return ke <= KE_BOUND and f1 <= F1_BOUND, n_rhs


@pytest.fixture(scope="module")
def tuned(fmus, tmp_path_factory):
    root = tmp_path_factory.mktemp("tune")
    path = root / "small.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], rtols="1e-4, 1e-12",
                                 targets=f'"err_KE <= {KE_BOUND}", "err_f1 <= {F1_BOUND}"'))
    code = main(["tune", str(path), "--cost", "rhs", "--results", str(root / "results"),
                 "--workers", "2"])
    out = root / "results" / "tune" / "small"
    return code, out, json.loads((out / "tune.json").read_text())


def test_the_pick_sits_on_the_boundary_a_grid_finds_and_costs_no_more(fmus, tuned):
    code, out, summary = tuned
    assert code == 0
    fmu = fmus["FourBar"]
    grid = [10.0 ** -x for x in np.arange(4.0, 12.01, 0.5)]  # half-decades, loosest first
    cheapest = math.inf
    for search in summary["searches"]:
        method = search["method"]
        results = [meets(fmu, method, r) for r in grid]
        first = next(k for k, (ok, _) in enumerate(results) if ok)
        assert all(ok for ok, _ in results[first:]), method  # the grid sees one boundary
        # tune's boundary is the grid's, to the grid's spacing: near it the measures do not
        # fall monotonically with rtol (here 3.37e-9 meets, 3.16e-9 misses), so the grid
        # cannot place it closer than its half-decade
        assert abs(math.log10(search["rtol"] / grid[first])) <= 0.5 + 0.1, (method, search)
        assert math.log10(search["looser_rtol"] / search["rtol"]) <= 0.1 + 1e-9
        cheapest = min(cheapest, min(n for ok, n in results if ok))
    pick = summary["pick"]
    assert pick["cost"] <= 1.1 * cheapest
    assert summary["runs"] < 2 * len(grid)  # fewer runs than the grid's
    # the pick's start values, run by fmpy from the JSON file, meet both targets...
    start = json.loads((out / "start_values.json").read_text())
    ke, f1, n_rhs = errors(fmu, start)
    assert ke <= KE_BOUND and f1 <= F1_BOUND and n_rhs == pick["cost"]
    assert pick["proof"]["meets"]
    # ... and the next looser tolerance that was tried misses one
    ke, f1, _ = errors(fmu, {**start, "rtol": pick["looser"]["rtol"],
                             "atol": pick["looser"]["rtol"] * 1e-2})
    assert ke > KE_BOUND or f1 > F1_BOUND
    assert pick["looser"]["misses"]
    assert 'method = "' + pick["method"] + '"' in (out / "pick.toml").read_text()
    with open(out / "candidates.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == summary["runs"]
    assert [r["role"] for r in rows].count("pick") == 1
    assert (out / "tune.png").stat().st_size > 0


def test_an_unreachable_target_is_said_with_the_best_reached(fmus, tmp_path, capsys):
    path = tmp_path / "closure.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], rtols="1e-4, 1e-7",
                                 targets='"err_f1 <= 1e-20"').replace(
        'methods = ["none", "reimpose"]', 'methods = ["reimpose"]'))
    code = main(["tune", str(path), "--cost", "rhs", "--results", str(tmp_path / "r"),
                 "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 1
    assert "out of reach: err_f1 <= 1e-20" in err
    summary = json.loads((tmp_path / "r" / "tune" / "closure" / "tune.json").read_text())
    best = summary["unreachable"]["best"]["err_f1"]
    # the search stops at the range's two ends: the best is the better of them
    ends = {r: errors(fmus["FourBar"], {"method": "reimpose", "integrator": "DOP853",
                                         "rtol": r, "atol": r * 1e-2})[1] for r in (1e-4, 1e-7)}
    assert best["value"] == pytest.approx(min(ends.values()), rel=1e-12)
    assert best["rtol"] == min(ends, key=ends.get)
    assert f"{best['value']:.3g}" in err


def test_misspelt_measures_and_bad_targets_are_refused_by_validate(fmus, tmp_path, capsys):
    path = tmp_path / "typos.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], rtols="1e-12, 1e-4", targets=(
        '"err_KF <= 1e-8", "max_abs_v <= 1e-10", "mescd <= 3", "err_f1 < 1e-3"')))
    assert main(["validate", str(path)]) == 5
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 5 and all(line.startswith(f"{path}: tune: ") for line in lines)
    for words in (["'err_KF <= 1e-8' names no measure", "did you mean 'err_KE'?"],
                  ["'max_abs_v <= 1e-10' names no measure", "did you mean 'max_abs_V'?"],
                  ["'mescd <= 3' must read mescd >= digits"],
                  ["'err_f1 < 1e-3' must read NAME<=VALUE"],
                  ["key `rtols` = [1e-12, 0.0001]", "the loosest first"]):
        assert sum(all(w in line for w in words) for line in lines) == 1, (words, lines)
    # the command line's targets are checked as the table's, before anything runs
    good = tmp_path / "good.toml"
    good.write_text(SCENE.format(fmu=fmus["FourBar"], rtols="1e-4, 1e-12",
                                 targets='"err_KE <= 1e-8"'))
    assert main(["tune", str(good), "--target", "err_KEE<=1e-8", "--results",
                 str(tmp_path / "r")]) == 2
    assert "did you mean 'err_KE'?" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
