"""The field's benchmarks as FMUs, each through fmpy against its published reference and an
independent one: Andrews' squeezer and the car axis (the Bari/CWI test set), the Bricard
mechanism (IFToMM A04, a constraint redundant everywhere). The pendulum (A01) and the N
four-bar (A02) are in test_symbolic.py, the benchmark bicycle in test_bicycle.py."""
import importlib.util

import numpy as np
import pytest
from fmpy import simulate_fmu

from tests.references import andrews
from tests.references import caraxis as reference_caraxis
from cvfmu.fmi.build import build_model_fmu
from tests.paths import ROOT

TIGHT = {"integrator": "DOP853", "rtol": 1e-12, "atol": 1e-14}
ANDREWS_Q = ["beta", "Theta", "gamma", "Phi", "delta", "Omega", "epsilon"]

CARAXIS_REFERENCE = reference_caraxis.REFERENCE


def _end(result, names):
    return np.array([result[n][-1] for n in names])


@pytest.mark.integration
@pytest.mark.parametrize("project", [False, True])
def test_andrews_meets_the_test_set_and_a_tighter_reference(model_fmus, project):
    """q(0.03) within the test set's own accuracy (1.5e-9 in positions, 7 digits in speeds)
    and within 1e-10 of the independent numpy reference (DOP853 at rtol 1e-13 on the
    index-1 form, good to about 6e-14); the conserved energy (kinetic + spring - work of the
    torque) holds to the tolerance's level, the constraints to rounding."""
    names = ANDREWS_Q + [f"d{n}" for n in ANDREWS_Q]
    r = simulate_fmu(str(model_fmus["Andrews"]), stop_time=0.03, output_interval=1e-3,
                     output=names + ["energy", "max_residual"],
                     start_values={**TIGHT, "project_positions": project})
    assert r["time"][-1] == pytest.approx(0.03, abs=1e-15)
    q, v = _end(r, ANDREWS_Q), _end(r, names[7:])
    assert np.max(np.abs(q - andrews.TEST_SET_Q)) < andrews.TEST_SET_Q_ACCURACY
    assert np.max(np.abs(v - andrews.TEST_SET_V) / np.abs(andrews.TEST_SET_V)) < 1e-7
    q_ref, v_ref = andrews.reference()
    assert np.max(np.abs(q - q_ref)) < 1e-10
    assert np.max(np.abs(v - v_ref)) < 1e-6   # speeds reach 1.4e3 rad/s: 1e-9 relative
    # the torque does 0.033 N.m * 16 rad = 0.5 J of work; rtol 1e-12 of it, per step
    assert np.max(np.abs(r["energy"] - r["energy"][0])) < 1e-11
    assert r["max_residual"][-1] < 1e-13   # |G u| in m/s at speeds of 1e3 rad/s x 1e-2 m


@pytest.mark.integration
def test_andrews_without_imposition_drifts_where_reimpose_does_not(model_fmus):
    """At a loose tolerance (rtol 1e-6) the drift is visible: `none` leaves |G u - g| at the
    integrator's error, `reimpose` at rounding; the positions are equally accurate (the
    imposition fixes the constraints, not the integrator's error along the motion)."""
    runs = {m: simulate_fmu(str(model_fmus["Andrews"]), stop_time=0.03, output_interval=0.01,
                            output=ANDREWS_Q + ["max_residual"],
                            start_values={"integrator": "DOP853", "rtol": 1e-6, "atol": 1e-8,
                                          "method": m})
            for m in ("none", "reimpose")}
    drift, held = (runs[m]["max_residual"][-1] for m in ("none", "reimpose"))
    assert drift > 1e-7 and held < 1e-13
    errors = {m: np.max(np.abs(_end(r, ANDREWS_Q) - andrews.TEST_SET_Q)) for m, r in runs.items()}
    assert max(errors.values()) < 1e-6 * 15.8          # rtol of |beta| at 0.03 s
    assert errors["reimpose"] < 3 * errors["none"]


@pytest.mark.integration
@pytest.mark.parametrize("method", ["reimpose", "baumgarte"])
def test_the_car_axis_meets_the_21_digit_reference_on_its_moving_constraint(model_fmus,
                                                                            method):
    """The left end's line turns with the road point (xb(t), yb(t)): g(q, t) != 0, so the
    imposition's target moves. At rtol 1e-12 the state at t = 3 meets the test set's 21-digit
    reference to 1e-12 in positions and 1e-10 in speeds, and |G u - g| stays at rounding with
    `reimpose` (Baumgarte holds it to the integrator's error)."""
    names = list(CARAXIS_REFERENCE)
    start = {**TIGHT, "method": method}
    if method == "baumgarte":
        start.update(alpha1=10.0, beta1=10.0, alpha3=10.0, beta3=10.0)
    r = simulate_fmu(str(model_fmus["CarAxis"]), stop_time=3.0, output_interval=0.01,
                     output=names + ["max_residual"], start_values=start)
    error = np.abs(_end(r, names) - np.array(list(CARAXIS_REFERENCE.values())))
    assert np.max(error[:4]) < 1e-12
    assert np.max(error[4:]) < 1e-10
    assert r["max_residual"][-1] < (1e-15 if method == "reimpose" else 1e-11)


@pytest.mark.integration
def test_the_car_axis_reimposes_the_moving_target_at_a_loose_tolerance(model_fmus):
    """At rtol 1e-6 `none` drifts off the moving constraint by the integrator's error;
    `reimpose` holds |G u - g| at rounding, the target g(q, t) included."""
    held, drifted = (simulate_fmu(str(model_fmus["CarAxis"]), stop_time=3.0,
                                  output_interval=0.1, output=["max_residual"],
                                  start_values={"integrator": "DOP853", "rtol": 1e-6,
                                                "atol": 1e-8, "method": m})
                     for m in ("reimpose", "none"))
    assert held["max_residual"][-1] < 1e-15
    assert drifted["max_residual"][-1] > 1e-9


def _bricard_four_rows():
    spec = importlib.util.spec_from_file_location("bricard_maker",
                                                  ROOT / "models" / "benchmarks" / "bricard.py")
    maker = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(maker)
    return maker.bricard(redundant=False)


@pytest.mark.integration
def test_the_bricard_mechanism_moves_with_its_redundant_constraint(model_fmus, tmp_path):
    """Five closure rows of rank four in every configuration (G M^-1 G^T singular
    everywhere): 10 s from rest under gravity with no NaN and no step collapse, the energy
    constant, |G u - g| at rounding, and the same motion as the model with the redundant row
    left out (regular G), which the redundancy must not change."""
    from fmu_host import Host

    names = ["xP3", "yP3", "zP3", "energy"]
    start = {**TIGHT, "rtol": 1e-10, "atol": 1e-12}
    r = simulate_fmu(str(model_fmus["Bricard"]), stop_time=10.0, output_interval=0.05,
                     output=names + ["max_residual", "n_steps"], start_values=start)
    assert r["time"][-1] == pytest.approx(10.0)
    assert np.all(np.isfinite([r[n] for n in names]))
    assert r["n_steps"][-1] < 1000            # about 100 at this tolerance: no collapse
    assert np.ptp(r["yP3"]) > 0.1             # it swings (P3 rises by 0.134 m)
    assert np.max(np.abs(r["energy"] - r["energy"][0])) < 1e-9 * 29.43  # rtol x |m g y|
    assert r["max_residual"][-1] < 1e-14
    regular = build_model_fmu(_bricard_four_rows(), tmp_path)
    other = simulate_fmu(str(regular), stop_time=10.0, output_interval=0.05, output=names,
                         start_values=start)
    for n in ("xP3", "yP3", "zP3"):
        assert np.max(np.abs(r[n] - other[n])) < 1e-8
    # the lost rank is reported once, not at every step
    host = Host(model_fmus["Bricard"], start_values=start)
    for _ in range(20):
        host.step(0.1)
    warned = [m for _, m in host.log if "rank" in m]
    host.close()
    assert len(warned) == 1 and "rank 4 with 5 rows: 1 redundant" in warned[0]


CARAXIS_STUDY = """
fmu = "{fmu}"
stop_time = 3.0
step = 0.5
outputs = ["xl", "yl", "xr", "yr"]
[study]
methods = ["reimpose"]
integrators = ["DOP853"]
rtols = [1e-6, 1e-10]
atol_per_rtol = 1.0
compare = ["xl", "yl", "xr", "yr"]
reference = {{ integrator = "DOP853", rtol = 1e-13, method = "reimpose" }}
[study.published]
{published}
"""


@pytest.mark.integration
def test_a_study_reports_the_test_sets_digits_against_its_published_values(model_fmus,
                                                                          tmp_path):
    """`published` end values give each point the test set's mescd: the digits grow with
    the tolerance (about one per decade of rtol for DOP853 here) and reach 9 at rtol 1e-10;
    a published name that is not an output is refused, naming the key."""
    from cvfmu.scenes import study
    from cvfmu.errors import ScenarioError

    published = "\n".join(f"{k} = {v!r}" for k, v in CARAXIS_REFERENCE.items() if k[0] != "v")
    path = tmp_path / "caraxis_study.toml"
    path.write_text(CARAXIS_STUDY.format(fmu=model_fmus["CarAxis"], published=published))
    rows = sorted(study.run_study(path, tmp_path / "results", workers=1, progress=False),
                  key=lambda r: -r["start_values"]["rtol"])
    digits = [r["mescd"] for r in rows]
    assert digits[1] > digits[0] + 2.5 and digits[1] > 9, digits
    header = (tmp_path / "results" / "study" / "caraxis_study" / "study.csv").read_text()
    assert "mescd" in header.splitlines()[0].split(",")
    path.write_text(CARAXIS_STUDY.format(fmu=model_fmus["CarAxis"], published="vx = 1.0"))
    with pytest.raises(ScenarioError, match=r"key `published` names \['vx'\]"):
        study.load(path)
