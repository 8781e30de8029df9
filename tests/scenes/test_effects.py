"""Only the effects a scene calls for: effects off cost nothing and change nothing, effects on
change the result by what a derivation predicts."""
import math

import numpy as np
import pytest

import cvfmu
from cvfmu.cli import main
from conftest import run_scene as _run_scene
from tests.paths import ROOT

pytestmark = pytest.mark.integration
EFFECTS = ROOT / "scenarios" / "effects"


def run_scene(name, fmus, tmp_path):
    summary, results = _run_scene("effects", name, fmus, tmp_path)
    for variant, v in summary.items():
        assert all(c["passed"] for c in v["checks"]), (variant, v["checks"])
    return summary, results


def test_rigid_beam_matches_its_hand_derived_motion_and_runs_faster(fmus, tmp_path):
    summary, r = run_scene("beam_rigid_vs_elastic", fmus, tmp_path)
    M, g, alpha, F, L, D = 0.036, 9.81, 0.2, 0.36 * 9.81, 1.0, 0.2
    a = (F - M * g * math.sin(alpha)) / M  # x'' = -a along U
    rigid, elastic = r["rigid"], r["six_modes"]
    t_f = math.sqrt(2 * (L - D) / a)
    assert summary["rigid"]["final"]["t_event"] == pytest.approx(t_f, abs=1e-9)
    moving = rigid["time"] < t_f
    np.testing.assert_allclose(rigid["x"][moving], L - 0.5 * a * rigid["time"][moving] ** 2,
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(rigid["q9"], alpha, atol=1e-12)  # slides along U, no turning
    assert np.all(rigid["q1"] == 0.0) and np.any(elastic["q1"] != 0.0)
    assert summary["rigid"]["n_rhs"] < summary["six_modes"]["n_rhs"] / 10
    assert elastic["x"][-1] == pytest.approx(D, abs=1e-8)


@pytest.fixture(scope="module")
def fourbar_effects(fmus, tmp_path_factory):
    return run_scene("fourbar_effects", fmus, tmp_path_factory.mktemp("effects"))


def test_effects_off_cost_nothing_and_change_nothing(fourbar_effects):
    summary, r = fourbar_effects
    # with every effect off the offered 0.5 N.m torque is not assembled: the motion is the
    # paper's free one, the same numbers as the library run without any torque at all
    free = cvfmu.simulate("fourbar", 20.0, project_positions=True, rtol=1e-10, atol=1e-12,
                          output_interval=0.01, parameters={"crank_torque": False})
    for name in ("q1", "u1", "KE"):
        np.testing.assert_array_equal(r["none_named"][name], free[name])
    # gravity is off unless named: it moves the linkage when it is
    assert np.max(np.abs(r["gravity"]["q1"] - r["none_named"]["q1"])) > 1e-2


def test_joint_damping_dissipates_what_the_pin_torques_predict(fourbar_effects):
    summary, r = fourbar_effects
    d = r["joint_damping"]
    c = 1e-3
    # pin rates: O: u1; A-B: u2 - u1; B-C: u3 - u2; C-hat: u3
    power = c * (d["u1"] ** 2 + (d["u2"] - d["u1"]) ** 2 + (d["u3"] - d["u2"]) ** 2
                 + d["u3"] ** 2)
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1])
                                                  * np.diff(d["time"]))])
    loss = d["KE"][0] - d["KE"]
    assert loss[-1] > 0.05 * d["KE"][0]  # a real effect: several per cent of KE over 20 s
    np.testing.assert_allclose(loss, dissipated, rtol=0, atol=1e-5 * loss[-1])


@pytest.mark.parametrize("spec, words", [
    ('["wind"]', ["'wind'", "not an effect", "gravity, joint_damping", "FourBar.fmu"]),
    ('["gravity:3"]', ["'gravity:3'", "malformed", "'gravity'"]),
    ('["gravity", "gravity"]', ["named twice"]),
    ('"gravity"', ["effects", "must be a list"]),
])
def test_bad_effect_spec_gives_one_clear_error(fmus, tmp_path, capsys, spec, words):
    text = (EFFECTS / "fourbar_effects.toml").read_text().replace(
        "effects = []", f"effects = {spec}")
    path = tmp_path / "bad_effects.toml"
    path.write_text(text)
    assert main(["validate", str(path), "--fmus", str(next(iter(fmus.values())).parent)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0], err
    for word in words:
        assert word in err[0], err[0]


def test_beam_elasticity_count_is_checked(fmus, tmp_path, capsys):
    text = (EFFECTS / "beam_rigid_vs_elastic.toml").read_text().replace(
        '"elasticity:6"', '"elasticity:two"')
    path = tmp_path / "bad_beam.toml"
    path.write_text(text)
    assert main(["validate", str(path), "--fmus", str(next(iter(fmus.values())).parent)]) == 1
    err = capsys.readouterr().err
    assert "'elasticity:two'" in err and "'elasticity:<number>'" in err
