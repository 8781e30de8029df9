"""Work-precision studies: claims tested on a small sweep; resume, regenerate, Dask."""
import json

import numpy as np
import pytest

from cvfmu.scenes import study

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
methods = ["none", "reimpose"]
integrators = ["kutta_merson", "DOP853"]
rtols = [1e-5, 1e-7, 1e-9]
compare = ["q1", "u1"]
reference = {{ integrator = "DOP853", rtol = 1e-13, method = "reimpose", project_positions = true }}
"""


@pytest.fixture(scope="module")
def small_study(fmus, tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    path = root / "fourbar_small.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"]))
    rows = study.run_study(path, root / "results", workers=2, progress=False)
    return path, root, rows


def by(rows, method, integrator):
    return sorted((r for r in rows if r["start_values"]["method"] == method
                   and r["start_values"]["integrator"] == integrator),
                  key=lambda r: -r["start_values"]["rtol"])


def test_tighter_tolerance_costs_more_and_never_worsens_reimpose(small_study):
    _, root, rows = small_study
    assert all(r["status"] == "ok" for r in rows) and len(rows) == 12
    for integrator in ("kutta_merson", "DOP853"):
        series = by(rows, "reimpose", integrator)
        errors = [r["reference_error"] for r in series]
        assert all(b <= 3 * a for a, b in zip(errors, errors[1:])), errors  # beyond noise
        assert errors[-1] < 1e-2 * errors[0]
        work = [r["n_rhs"] for r in series]
        assert work == sorted(work) and work[-1] > work[0]
        assert max(r["max_abs_V"] for r in series) < 1e-12
    for r in by(rows, "none", "kutta_merson"):
        assert r["max_abs_V"] > 1e-12  # the violation the method removes is really there
    out = root / "results" / "study" / "fourbar_small"
    for name in ("study.csv", "study.md", "work_precision.png"):
        assert (out / name).is_file()


def test_every_point_regenerates_from_its_row(small_study):
    _, root, rows = small_study
    row_file = root / "results" / "study" / "fourbar_small" / "runs" / f"{rows[4]['key']}.json"
    row = json.loads(row_file.read_text())
    again = study.run_point(row, root / "results" / "study" / "references")
    for metric in ("n_steps", "n_rhs", "max_abs_V", "max_residual", "reference_error"):
        assert again[metric] == row[metric], metric
    assert again["invariant_errors"] == row["invariant_errors"]


def test_an_interrupted_study_resumes_and_keeps_finished_runs(small_study):
    path, root, rows = small_study
    runs = root / "results" / "study" / "fourbar_small" / "runs"
    kept = {p.name: p.stat().st_mtime_ns for p in runs.glob("*.json")}
    lost = runs / f"{rows[0]['key']}.json"
    lost.unlink()  # as if the study had been stopped before this point
    again = study.run_study(path, root / "results", workers=1, progress=False)
    assert lost.is_file()
    for name, mtime in kept.items():
        if name != lost.name:
            assert (runs / name).stat().st_mtime_ns == mtime  # not run again
    assert [r["n_rhs"] for r in again] == [r["n_rhs"] for r in rows]


def test_reference_is_cached_per_parameters(small_study):
    _, root, rows = small_study
    cache = root / "results" / "study" / "references"
    assert len(list(cache.glob("*.json"))) == 1
    base = study.reference(rows[0], rows[0]["reference"], cache)  # from the cache
    for n, change in enumerate([{"lA": 0.21}, {"u1_0": -0.2}], start=2):
        other = dict(rows[0], start_values={**rows[0]["start_values"], **change})
        ref = study.reference(other, rows[0]["reference"], cache)
        assert len(list(cache.glob("*.json"))) == n  # its own reference, not the stale one
        assert not np.allclose(ref["u1"], base["u1"])
    # a method's own options (tolerance, gains) do not change the reference
    tighter = dict(rows[0], start_values={**rows[0]["start_values"], "rtol": 1e-3})
    np.testing.assert_array_equal(study.reference(tighter, rows[0]["reference"], cache)["u1"],
                                  base["u1"])
    assert len(list(cache.glob("*.json"))) == 3


def test_the_same_study_runs_on_a_dask_cluster(small_study, tmp_path):
    from dask import distributed

    path, _, rows = small_study
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        on_dask = study.run_study(path, tmp_path / "results",
                                  scheduler=cluster.scheduler_address, progress=False)
    assert [r["key"] for r in on_dask] == [r["key"] for r in rows]
    for a, b in zip(on_dask, rows):
        assert (a["n_steps"], a["n_rhs"], a["reference_error"]) == \
            (b["n_steps"], b["n_rhs"], b["reference_error"])


TINY = """
fmu = "{fmu}"
stop_time = 4.0
step = 1.0
outputs = ["q1", "u1", "f1", "KE", "V2", "V3"]
[inputs]
torque = "torque.csv"
[study]
methods = ["reimpose"]
integrators = ["DOP853"]
rtols = [1e-6]
compare = ["q1", "u1"]
reference = {{ integrator = "DOP853", rtol = 1e-11, method = "reimpose", project_positions = true }}
"""


def test_a_rerun_after_the_input_file_or_the_fmu_changed_recomputes(fmus, tmp_path):
    """Study rows and references are keyed by the input files' contents and the FMU's
    GUID: a changed file or a rebuilt FMU gives the numbers of a fresh results folder."""
    import shutil

    from conftest import build_all_in_a_process

    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY.format(fmu=fmus["FourBar"]))
    (tmp_path / "torque.csv").write_text("time,torque\n0,0.0\n4,0.0\n")
    kept = tmp_path / "kept"
    first = study.run_study(scene, kept, workers=1, progress=False)
    (tmp_path / "torque.csv").write_text("time,torque\n0,0.01\n4,0.01\n")
    again = study.run_study(scene, kept, workers=1, progress=False)
    fresh = study.run_study(scene, tmp_path / "fresh", workers=1, progress=False)
    assert again[0]["key"] == fresh[0]["key"] != first[0]["key"]
    for metric in ("n_steps", "n_rhs", "max_abs_V", "reference_error"):
        assert again[0][metric] == fresh[0][metric], metric
    # the same FMU rebuilt (a new GUID): the rows are not taken from the old build's
    build_all_in_a_process(tmp_path / "rebuilt")
    shutil.copyfile(tmp_path / "rebuilt" / "FourBar.fmu", tmp_path / "FourBar.fmu")
    scene.write_text(TINY.format(fmu=tmp_path / "FourBar.fmu"))
    keys_before = {r["key"] for r in again}
    after = study.run_study(scene, kept, workers=1, progress=False)
    assert {r["key"] for r in after}.isdisjoint(keys_before)


def test_a_failed_point_reports_no_accuracy(fmus, tmp_path):
    """A point the FMU refuses (here a row edited to an unknown method) is a failed row whose
    measures are NaN, not the zeros of a run that never moved."""
    path = tmp_path / "refused.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"]))
    s, spec = study.load(path)
    row = study.points(s, spec)[0]
    row["start_values"]["method"] = "warp"
    out = study.run_point(row, tmp_path / "references")
    assert out["status"] == "failed"
    for measure in ("max_abs_V", "max_residual", "reference_error", "mescd"):
        assert np.isnan(out[measure]), measure
    assert all(np.isnan(e) for e in out["invariant_errors"].values())


def test_a_study_naming_a_method_the_fmu_lacks_is_refused_before_it_runs(fmus, tmp_path):
    path = tmp_path / "unknown.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"]).replace(
        'methods = ["none", "reimpose"]', 'methods = ["reimpose", "warp"]'))
    with pytest.raises(study.ScenarioError) as refused:
        study.load(path)
    assert "key `methods` names ['warp']" in str(refused.value)
    assert "none, baumgarte, reimpose, eliminate" in str(refused.value)
