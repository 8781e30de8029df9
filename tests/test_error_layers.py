"""One error class per layer, all in cvfmu.errors; the command line reports each without a
traceback. No FMU is built here."""
import inspect

import pytest

import cvfmu
from cvfmu import cli, errors
from cvfmu.chains import engines, ssp
from cvfmu.scenes import runner, study


def test_the_public_error_names_are_the_classes_of_cvfmu_errors():
    for name in ("CvfmuError", "ParameterError", "ScenarioError", "StepFailure"):
        assert getattr(cvfmu, name) is getattr(errors, name)
    assert ssp.ChainError is errors.ChainError
    assert engines.EngineError is errors.EngineError


def test_a_chain_error_is_a_scenario_error_and_every_class_a_cvfmu_error():
    assert issubclass(errors.ChainError, errors.ScenarioError)
    for cls in (errors.ParameterError, errors.StepFailure, errors.ScenarioError,
                errors.ChainError, errors.EngineError):
        assert issubclass(cls, errors.CvfmuError)
    assert study.ScenarioError is errors.ScenarioError


@pytest.mark.parametrize("content, words", [
    (None, "no such file"),
    (b"not a zip", "not a valid SSP archive"),
])
def test_a_bad_ssp_is_a_chain_error_naming_the_file(tmp_path, content, words):
    path = tmp_path / "bad.ssp"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(errors.ChainError) as info:
        ssp.load(path)
    assert info.value.problems == [line for line in str(info.value).splitlines()]
    assert len(info.value.problems) == 1
    assert info.value.problems[0].startswith(f"{path}: {words}")


@pytest.mark.parametrize("command, code", [("validate", 1), ("run", 2)])
def test_the_command_line_reports_a_bad_ssp_without_a_traceback(tmp_path, capsys, command,
                                                                 code):
    path = tmp_path / "bad.ssp"
    path.write_bytes(b"not a zip")
    assert cli.main([command, str(path)]) == code
    err = capsys.readouterr().err
    assert f"{path}: not a valid SSP archive" in err
    assert "Traceback" not in err


def test_a_study_point_and_a_scene_run_through_one_runner_function():
    keywords = inspect.signature(runner.simulate).parameters
    for name in ("fmu", "start_values", "stop_time", "step", "outputs", "inputs",
                 "input_folder", "md"):
        assert name in keywords
    assert "Scenario(" not in inspect.getsource(study)
