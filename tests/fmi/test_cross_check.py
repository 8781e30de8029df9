"""The FMI cross-check files (what `cvfmu build --cross-check DIR` writes, made here from the
session's FMUs); fmpy's own checker of vendor repositories validates them and a run by the
rules reproduces the references."""
import math

import fmpy
import numpy as np
import pytest
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file, validate_result

from cvfmu import __version__

MODELS = ["Beam", "FourBar", "PathDriver", "SpeedController", "Tricycle"]


@pytest.fixture(scope="module")
def cross_check_dir(fmus, tmp_path_factory):
    from cvfmu.fmi.cross_check import write_all

    out = tmp_path_factory.mktemp("cross_check")
    write_all(sorted(fmus.values()), out / "xc")
    return out / "xc" / "2.0" / "cs" / "linux64" / "cvfmu" / __version__


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_finds_no_problem_in_the_cross_check_folder(cross_check_dir, model):
    folder = cross_check_dir / model
    assert validate_test_fmu(str(folder)) == []
    assert (folder / "ReadMe.md").read_text().startswith(f"# {model}")


@pytest.mark.parametrize("model", MODELS)
def test_csv_files_follow_the_published_rules(cross_check_dir, model):
    folder = cross_check_dir / model
    md = fmpy.read_model_description(str(folder / f"{model}.fmu"))
    names = {v.name for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    files = [f"{model}_ref.csv"] + ([f"{model}_in.csv"] if inputs else [])
    assert (folder / f"{model}_in.csv").exists() == bool(inputs)
    for name in files:
        path = folder / name
        assert path.stat().st_size < 1e6
        header, *rows = path.read_text().splitlines()
        columns = header.split(",")
        assert all(c.startswith('"') and c.endswith('"') for c in columns)
        columns = [c.strip('"') for c in columns]
        assert columns[0] == "time" and set(columns[1:]) <= names
        if name.endswith("_in.csv"):
            assert columns[1:] == inputs
        else:
            assert 1 <= len(columns) - 1 <= 10
        times = np.array([float(r.split(",")[0]) for r in rows])
        assert np.all(np.diff(times) > 0)


@pytest.mark.parametrize("model", MODELS)
def test_a_run_by_the_rules_reproduces_the_reference(cross_check_dir, model):
    folder = cross_check_dir / model
    opts = read_ref_opt_file(str(folder / f"{model}_ref.opt"))
    reference = read_csv(str(folder / f"{model}_ref.csv"))
    inputs = folder / f"{model}_in.csv"
    result = fmpy.simulate_fmu(str(folder / f"{model}.fmu"), start_time=opts["StartTime"],
                               stop_time=opts["StopTime"], output_interval=opts["StepSize"],
                               input=read_csv(str(inputs)) if inputs.exists() else None,
                               output=list(reference.dtype.names[1:]))
    assert validate_result(result, reference) == 0  # fmpy's cross-check comparison
    assert len(result) == len(reference)
    for name in reference.dtype.names[1:]:
        np.testing.assert_allclose(result[name], reference[name], rtol=1e-12, atol=1e-15)
    assert result["time"][-1] == pytest.approx(opts["StopTime"])


def test_the_beam_reference_ends_at_the_first_point_after_its_end_event(cross_check_dir):
    folder = cross_check_dir / "Beam"
    opts = read_ref_opt_file(str(folder / "Beam_ref.opt"))
    run = fmpy.simulate_fmu(str(folder / "Beam.fmu"), stop_time=1.0, output=["t_event"],
                            output_interval=opts["StepSize"])
    t_event = run["t_event"][-1]
    assert 0 < t_event < opts["StopTime"] <= t_event + opts["StepSize"] + 1e-12
    assert math.isclose(opts["StopTime"] / opts["StepSize"],
                        round(opts["StopTime"] / opts["StepSize"]), abs_tol=1e-9)
