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


ANDREWS = """
fmu = "{fmu}"
stop_time = 0.03
step = 0.03
outputs = ["beta", "Theta", "gamma", "Phi", "delta", "Omega", "epsilon"]
[study]
atol_per_rtol = 1.0
compare = ["beta", "Theta", "gamma", "Phi", "delta", "Omega", "epsilon"]
reference = {{ integrator = "DOP853", rtol = 1e-13, method = "reimpose", project_positions = true }}
[tune]
targets = ["reference_error <= 1e-8"]
methods = ["reimpose"]
"""
ANGLES = ["beta", "Theta", "gamma", "Phi", "delta", "Omega", "epsilon"]


def andrews_error(fmu, start) -> float | None:
    """The run to 0.03 s by fmpy alone; None where it fails: the FMU refuses the step (too
    tight for the integrator), and fmpy either raises or, on fmi2Terminated, ends the result
    at the last successful time."""
    try:
        r = fmpy.simulate_fmu(str(fmu), stop_time=0.03, output_interval=0.03,
                              start_values=start, output=ANGLES)
    except Exception:
        return None
    return r if r["time"][-1] == pytest.approx(0.03) else None


def test_a_tightest_rtol_that_fails_steps_back_to_the_first_that_finishes(native_fmu, tmp_path):
    """Native Andrews, RK23: a run at rtol 1e-13 (atol = rtol) cannot finish within the step
    limit; the search steps its tight end back by half-decades to the first rtol whose run
    finishes and brackets the boundary between that and the loosest."""
    fmu = native_fmu("Andrews")
    path = tmp_path / "andrews.toml"
    path.write_text(ANDREWS.format(fmu=fmu))
    assert main(["validate", str(path)]) == 0  # no Radau in the study's defaults for it
    # the space given on the command line (the FMU's choices: the native runtime's)
    code = main(["tune", str(path), "--integrators", "RK23", "--rtols", "1e-4,1e-13",
                 "--cost", "rhs", "--results", str(tmp_path / "r"), "--workers", "1"])
    assert code == 0
    out = tmp_path / "r" / "tune" / "andrews"
    summary = json.loads((out / "tune.json").read_text())
    with open(out / "candidates.csv") as f:
        tried = {float(r["rtol"]): r for r in csv.DictReader(f)}
    ref = fmpy.simulate_fmu(str(fmu), stop_time=0.03, output_interval=0.03, start_values={
        "method": "reimpose", "integrator": "DOP853", "rtol": 1e-13, "atol": 1e-15,
        "project_positions": True}, output=ANGLES)

    def error(rtol):
        r = andrews_error(fmu, {"method": "reimpose", "integrator": "RK23", "rtol": rtol,
                                "atol": rtol})
        return None if r is None else max(float(np.max(np.abs(r[n] - ref[n])))
                                          for n in ANGLES)

    # fmpy alone: from 1e-13 up by half-decades, the runs that fail, then the first that
    # finishes; tune tried exactly these and marked the same ones failed
    half = [float(f"{10.0 ** -x:.3g}") for x in np.arange(13.0, 3.99, -0.5)]
    failing = []
    for rtol in half:
        e = error(rtol)
        if e is not None:
            first = rtol
            break
        failing.append(rtol)
    assert failing, "the case no longer fails at 1e-13: it tests no step-back"
    assert all(tried[r]["status"] == "failed" for r in failing)
    assert tried[first]["status"] == "ok"
    assert min(r for r, row in tried.items() if row["status"] == "ok") == first
    assert error(first) <= 1e-8  # the stepped-back end meets the target: a pick exists
    pick = summary["pick"]
    assert pick["proof"]["meets"] and first <= pick["rtol"] < 1e-4
    assert error(pick["rtol"]) <= 1e-8 < error(pick["looser"]["rtol"])
    assert math.log10(pick["looser"]["rtol"] / pick["rtol"]) <= 0.1 + 1e-9


CHAIN_TARGET = 1e-9


def test_a_chain_component_tuned_against_a_chain_signal(fmus, tmp_path, capsys):
    """The four-bar of the PI chain (0.5 s), tuned for the speed tracking error signal
    controller.error within 1e-9 of the chain with the four-bar at the reference setting;
    the grid and the reference are computed here with the chain's fmpy engine."""
    import xml.etree.ElementTree as ET

    from cvfmu.chains import engines, ssp as chains
    from tests.chains.test_chains import make_chain

    path = make_chain(fmus, tmp_path, "fourbar_pi")
    args = ["tune", str(path), "--component", "fourbar", "--compare", "controller.error",
            "--target", f"reference_error<={CHAIN_TARGET}", "--stop", "0.5",
            "--methods", "reimpose", "--integrators", "RK23", "--rtols", "1e-2,1e-8",
            "--cost", "rhs", "--results", str(tmp_path / "r"), "--workers", "2"]
    assert main(args) == 0
    out = tmp_path / "r" / "tune" / "fourbar_pi-fourbar"
    summary = json.loads((out / "tune.json").read_text())
    assert "right-hand-side evaluations" in capsys.readouterr().out

    def run(start):
        chain = chains.load(path)
        chain.components["fourbar"].bindings.update(start)
        r = engines.run(chain, "fmpy", stop=0.5, also=[("fourbar", "n_rhs")])
        chain.workdir.cleanup()
        assert r.status == "ok"
        return r

    ref = run({"method": "reimpose", "integrator": "DOP853", "rtol": 1e-12, "atol": 1e-14})

    def point(rtol):
        r = run({"method": "reimpose", "integrator": "RK23", "rtol": rtol, "atol": rtol * 1e-2})
        err = float(np.max(np.abs(r["controller.error"] - ref["controller.error"])))
        return err, int(r["fourbar.n_rhs"][-1])

    grid = [10.0 ** -x for x in np.arange(2.0, 8.01, 0.5)]
    results = [point(r) for r in grid]
    first = next(k for k, (e, _) in enumerate(results) if e <= CHAIN_TARGET)
    assert 0 < first and all(e <= CHAIN_TARGET for e, _ in results[first:])
    pick = summary["pick"]
    assert abs(math.log10(pick["rtol"] / grid[first])) <= 0.5 + 0.1
    assert pick["cost"] <= 1.1 * min(n for e, n in results if e <= CHAIN_TARGET)
    err, n_rhs = point(pick["rtol"])
    assert err <= CHAIN_TARGET and n_rhs == pick["cost"] and pick["proof"]["meets"]
    assert point(pick["looser"]["rtol"])[0] > CHAIN_TARGET
    assert summary["runs"] < len(grid)
    # the pick as SSV parameter values a binding can name
    values = {p.get("name"): p[0].get("value") for p in ET.parse(out / "pick.ssv").iter(
        "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}Parameter")}
    assert values["method"] == "reimpose" and float(values["rtol"]) == pick["rtol"]


def test_a_chain_tuning_with_bad_input_is_refused_before_anything_runs(fmus, tmp_path,
                                                                         capsys):
    from tests.chains.test_chains import make_chain

    path = make_chain(fmus, tmp_path, "fourbar_pi")
    results = tmp_path / "r"
    base = ["tune", str(path), "--results", str(results)]
    assert main(base + ["--component", "fourbr", "--target", "max_abs_V<=1e-10"]) == 2
    assert "--component 'fourbr' is not a component of the chain" in capsys.readouterr().err
    assert main(base + ["--component", "controller", "--target", "max_abs_V<=1e-10"]) == 2
    assert "declares no method and integrator choices" in capsys.readouterr().err
    assert main(base + ["--component", "fourbar", "--target", "reference_eror<=1e-8",
                        "--compare", "controller.eror", "--rtols", "1e-8,1e-2"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith(f"{path}: tune: ") for line in lines)
    for words in (["'reference_eror<=1e-8' names no measure", "'reference_error'?"],
                  ["--compare 'controller.eror'", "did you mean 'controller.error'?"],
                  ["key `rtols` = [1e-08, 0.01]", "the loosest first"]):
        assert sum(all(w in line for w in words) for line in lines) == 1, (words, lines)
    assert main(base + ["--component", "fourbar"]) == 2
    assert "no targets" in capsys.readouterr().err
    assert not (results / "tune").exists()


def test_the_space_is_the_fmus_declared_choices(native_fmu, tmp_path, capsys):
    """With no methods or integrators in [tune], the search space is what the FMU's
    modelDescription.xml declares (read here with ElementTree); one it lacks is refused."""
    import xml.etree.ElementTree as ET
    import zipfile

    from cvfmu.scenes import tune

    fmu = native_fmu("Andrews")
    path = tmp_path / "andrews.toml"
    path.write_text(ANDREWS.format(fmu=fmu).replace('methods = ["reimpose"]\n', ""))
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    declared = {c.get("variable"): [x.get("value") for x in c.iter("Choice")]
                for c in root.iter("Choices")}
    assert "Radau" not in declared["integrator"]  # the native runtime's four
    _, _, space = tune.load(path)
    assert space["methods"] == declared["method"]
    assert space["integrators"] == declared["integrator"]
    assert main(["tune", str(path), "--integrators", "DOP853,Radau", "--results",
                 str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "key `integrators` = ['DOP853', 'Radau']" in err
    assert ", ".join(declared["integrator"]) in err
    assert not (tmp_path / "r").exists()
