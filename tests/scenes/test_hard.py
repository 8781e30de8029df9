"""The hard cases of scenarios/hard/, each run through fmpy against the bound it states."""
import math

import numpy as np
import pytest

from cvfmu.scenes import scenario
from conftest import EPS, run_scene as _run_scene
from tests.paths import ROOT

pytestmark = pytest.mark.integration
HARD = ROOT / "scenarios" / "hard"


def run_scene(name, fmus, tmp_path, **changes):
    return _run_scene("hard", name, fmus, tmp_path, **changes)


def assert_checks_pass(summary):
    for name, v in summary.items():
        failed = [c for c in v["checks"] if not c["passed"]]
        assert not failed, (name, failed)
        assert v["checks"], name  # every variant states its bound


# The scene's 10,000 s (about 340 crossings, 2.5 min of one core) is the long original, run by
# make bench (pytest --long); make test holds the same properties over its first 1000 s
# (about 34 crossings): the scene's own checks, the crossings, the eliminate energy error
# against reimpose's, and no step-size collapse (steps at the end within 10.5 times those of
# the first tenth of the run).
@pytest.mark.parametrize("stop, crossings_at_least", [
    pytest.param(10000.0, 300, marks=pytest.mark.long, id="10000s"),
    pytest.param(1000.0, 30, id="1000s")])
def test_toggle_positions_over_10000_s(fmus, tmp_path, stop, crossings_at_least):
    summary, results = run_scene("toggle_10000s", fmus, tmp_path, stop_time=stop)
    assert_checks_pass(summary)
    r = results["reimpose"]
    assert r["time"][-1] == pytest.approx(stop)
    crossings = np.count_nonzero(np.diff(np.sign(np.sin(r["q2"] - r["q3"]))))
    assert crossings > crossings_at_least  # the run really goes through the toggles
    for v in summary.values():
        assert v["status"] == "ok" and np.all(np.isfinite(list(v["final"].values())))
    ke = {k: abs(res["KE"][-1] / res["KE"][0] - 1) for k, res in results.items()}
    assert ke["eliminate"] > 1e3 * ke["reimpose"]  # bounded, but wrong
    for res in results.values():  # no step-size collapse: steps grow like the time
        first = res["n_steps"][np.searchsorted(res["time"], stop / 10)]
        assert res["n_steps"][-1] <= 10.5 * first


def test_parallelogram_through_its_flat_positions(fmus, tmp_path):
    summary, results = run_scene("parallelogram", fmus, tmp_path)
    assert_checks_pass(summary)
    r = results["reimpose_projected"]
    assert r["q1"][-1] - r["q1"][0] == pytest.approx(30.0, rel=1e-9)  # crank turned 4.8 times
    flat = np.count_nonzero(np.diff(np.floor(r["q1"] / math.pi)))
    assert flat >= 9
    assert np.max(np.abs(np.angle(np.exp(1j * (r["q3"] - r["q1"] - math.pi))))) < 1e-9


def test_steering_towards_pi_over_2_is_refused_past_its_limit(fmus, tmp_path):
    summary, results = run_scene("steering", fmus, tmp_path)
    v, r = summary["default"], results["default"]
    assert v["status"] == "failed"
    assert "q4" in v["message"] and "q4_limit = 1.5" in v["message"]
    assert r["time"][-1] == pytest.approx(15.1, abs=1e-9)  # q4 = 1.51 refused, state kept
    assert_checks_pass(summary)
    u = np.max(np.abs(np.column_stack([r["u1"], r["u2"], r["u3"]])), axis=1)
    V = np.max(np.abs(np.column_stack([r["V2"], r["V3"]])), axis=1)
    assert np.all(V[1:] <= 4 * EPS * u[1:])


def test_far_off_the_manifold_lands_in_one_step(fmus, tmp_path):
    summary, results = run_scene("far_off", fmus, tmp_path)
    assert_checks_pass(summary)
    r = results["default"]
    assert r["V2"][0] == pytest.approx(1000 * 0.0988119, rel=1e-6)
    u = max(abs(r["u1"][-1]), abs(r["u2"][-1]), abs(r["u3"][-1]))
    assert abs(r["V2"][-1]) <= 4 * EPS * u and abs(r["V3"][-1]) <= 4 * EPS * u


def test_stiff_baumgarte_is_stable_and_the_explicit_limit_is_reported(fmus, tmp_path):
    summary, results = run_scene("stiff_baumgarte", fmus, tmp_path)
    assert_checks_pass(summary)
    for name, v in summary.items():
        assert v["status"] == "ok"
        explicit = name.startswith("kutta_merson")
        notes = [m for m in v["log"] if "Baumgarte gains" in m]
        assert bool(notes) == explicit, (name, v["log"])
        if explicit:
            alpha = float(name.split("-")[1])
            limit = float(notes[0].split("steps up to about ")[1].split()[0])
            assert limit == pytest.approx(3.548 / (2 * alpha), rel=1e-3)
            assert v["n_steps"] >= 0.95 / limit  # the step count follows the reported limit


@pytest.mark.parametrize("name, reference_step", [("comm_step_tiny", None),
                                                  ("comm_step_huge", 1.0)])
def test_communication_steps_from_1e_5_to_100_s(fmus, tmp_path, name, reference_step):
    import cvfmu

    summary, results = run_scene(name, fmus, tmp_path)
    assert_checks_pass(summary)
    r = results["default"]
    s = scenario.load(HARD / f"{name}.toml", next(iter(fmus.values())).parent)
    ref = cvfmu.simulate("fourbar", s.stop_time, rtol=s.parameters["rtol"],
                         output_interval=reference_step or s.stop_time)
    names = ["q1", "q2", "q3", "u1", "u2", "u3"]
    # over 1000 s and 34 toggles at rtol 1e-8 two step sequences drift apart by ~2e-6 rad
    # (the global error); over 0.02 s at rtol 1e-10 they agree to 1e-9
    np.testing.assert_allclose([r[n][-1] for n in names], [ref[n][-1] for n in names],
                               rtol=0, atol=1e-5 if reference_step else 1e-9)


def test_a_rank_loss_without_position_projection_is_said_once_at_the_first_flat_position(fmus):
    """Parallelogram (lA = lC = 0.3, lB = lD = 0.7 m): G loses a rank where the links are
    collinear, sin q1 = 0. Velocity-only imposition warns once, there; with the position
    projection it has nothing to warn about."""
    from fmu_host import Host

    geometry = {"lA": 0.3, "lC": 0.3, "lB": 0.7, "lD": 0.7, "rho": 2.0, "u1_0": 1.3,
                "integrator": "DOP853", "rtol": 1e-9}
    host = Host(fmus["FourBar"], start_values=geometry)
    q1 = [host.get("q1")[0]]
    for _ in range(3000):  # 30 s: several flat crossings
        host.step(0.01)
        q1.append(host.get("q1")[0])
    warnings = [m for status, m in host.log if "lost 1 of their 2 ranks" in m]
    host.close()
    assert len(warnings) == 1
    t_warned = float(warnings[0].split("at t = ")[1].split()[0])
    s = np.sin(np.array(q1))
    first_flat = 0.01 * (np.flatnonzero(np.sign(s[1:]) != np.sign(s[:-1]))[0] + 1)
    assert abs(t_warned - first_flat) <= 0.02
    assert "project_positions = true" in warnings[0]
    projected = Host(fmus["FourBar"], start_values={**geometry, "project_positions": True})
    for _ in range(300):
        projected.step(0.01)
    assert not [m for _, m in projected.log if "ranks" in m]
    projected.close()
