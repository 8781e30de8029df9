"""The benchmark bicycle (models/benchmarks/bicycle.py) as an FMU: its front contact closes like
an independent geometric calculation, its lean and steer eigenvalues measured from small
perturbations of the nonlinear FMU meet the closed-form linearization of the benchmark bicycle
paper (Proc. R. Soc. A 463 (2007)), its self-stable speed range is bracketed where the paper
puts it, and an IFToMM manoeuvre holds its energy."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import built_once
from tests.references import bicycle as ref
from tests.paths import ROOT

LEAN_STEER = ["roll", "steer", "roll_rate", "steer_rate"]
PERTURBED = ["q4_0", "q6_0", "u4_0", "u6_0"]  # the start values of those four states
TIGHT = {"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-14, "method": "reimpose"}
EPS_X = 1e-5     # perturbation of each lean/steer state [rad, rad/s]
HORIZON = 0.4    # [s]: the weave's phase omega T stays below pi up to 6.3 m/s (log's branch)


@pytest.fixture(scope="module")
def bicycle_fmu(tmp_path_factory):
    """Bicycle.fmu built from the model file with a fresh cache (a first derivation), once
    per test run."""
    def build(folder):  # by the command line, as a user builds it
        subprocess.run([sys.executable, "-m", "cvfmu.cli", "build",
                        str(ROOT / "models" / "benchmarks" / "bicycle.py"), "--dest",
                        str(folder / "fmu")], check=True, capture_output=True,
                       env={**os.environ, "CVFMU_CACHE": str(folder / "cache")})

    return str(built_once(tmp_path_factory, "bicycle", build) / "fmu" / "Bicycle.fmu")


def _final_state(fmu, v, start):
    r = simulate_fmu(fmu, stop_time=HORIZON, output_interval=HORIZON,
                     start_values={**TIGHT, "u7_0": v, "u4_0": 0.0, **start},
                     output=LEAN_STEER)
    return np.array([r[name][-1] for name in LEAN_STEER])


def measured_modes(fmu, v) -> dict:
    """Castering, weave and capsize of the FMU at speed v, from Phi(T) of the four one-sided
    perturbations (the bicycle's mirror symmetry makes the lean/steer response odd in the
    perturbation, so the one-sided difference is already second-order accurate)."""
    upright = _final_state(fmu, v, {})
    Phi = np.column_stack([(_final_state(fmu, v, {name: EPS_X}) - upright) / EPS_X
                           for name in PERTURBED])
    lam = np.log(np.linalg.eigvals(Phi).astype(complex)) / HORIZON
    pair = lam[np.abs(lam.imag) > 1e-6]
    real = np.sort(lam[np.abs(lam.imag) <= 1e-6].real)
    assert len(pair) == 2 and len(real) == 2, lam
    return dict(castering=real[0], capsize=real[1], weave_real=pair[0].real,
                weave_imag=abs(pair[0].imag))


# -- the reference against the paper ------------------------------------------------------------
def test_the_closed_form_linearization_gives_the_papers_eigenvalues_at_5_m_s():
    """The paper prints them to 11 decimals: agreement to 1e-10 validates the matrices."""
    mine = ref.modes(5.0)
    for name, value in ref.PAPER_EIGENVALUES_5.items():
        assert mine[name] == pytest.approx(value, abs=1e-10), name


def test_the_closed_form_linearization_gives_the_papers_weave_and_capsize_speeds():
    assert ref.weave_speed() == pytest.approx(ref.PAPER_WEAVE_SPEED, abs=5e-4)
    assert ref.capsize_speed() == pytest.approx(ref.PAPER_CAPSIZE_SPEED, abs=5e-4)
    # stable (every real part negative) inside the range, unstable just outside it
    for v, stable in ((4.2, False), (4.4, True), (6.0, True), (6.1, False)):
        assert (ref.eigenvalues(v).real.max() < 0) == stable, v


# -- the FMU ------------------------------------------------------------------------------------
@pytest.mark.integration
@pytest.mark.parametrize("roll, steer", [(0.3, 0.5), (0.3, -0.5), (-0.2, 0.8)])
def test_the_start_closes_the_front_contact_like_the_geometry(bicycle_fmu, roll, steer):
    """consistent_start finds the pitch that puts the front wheel on the ground: the same as
    an independent calculation in the paper's axes (rotation matrices, z down), to rounding;
    a steer of either sign checks the sense of the steer angle."""
    r = simulate_fmu(bicycle_fmu, stop_time=0.01, output_interval=0.01,
                     start_values={"q4_0": roll, "q6_0": steer, "u4_0": 0.0, "u7_0": 3.0},
                     output=["pitch", "roll", "steer", "speed"])
    assert r["pitch"][0] == pytest.approx(ref.pitch(roll, steer), abs=1e-14)
    assert (r["roll"][0], r["steer"][0], r["speed"][0]) == pytest.approx((roll, steer, 3.0),
                                                                        abs=1e-14)


@pytest.mark.integration
def test_small_perturbations_of_the_fmu_give_the_linearized_eigenvalues_at_5_m_s(bicycle_fmu):
    """Phi(T) from perturbations of 1e-5: the cubic terms err by ~(1e-5)^2 relative, the
    integrator (rtol 1e-10, atol 1e-14 on states of 1e-5) by ~1e-9 in Phi's entries, which
    the log divides by mu (9e-4 for castering at T = 0.4 s) and T: < 1e-6 relative for each
    mode (measured: about 1e-8 for castering, 1e-9 for the others)."""
    measured, linear = measured_modes(bicycle_fmu, 5.0), ref.modes(5.0)
    for name in linear:
        assert measured[name] == pytest.approx(linear[name], rel=1e-6), name
        assert measured[name] == pytest.approx(ref.PAPER_EIGENVALUES_5[name], rel=1e-6), name


@pytest.mark.integration
@pytest.mark.parametrize("v, mode, sign", [(4.0, "weave_real", +1), (4.6, "weave_real", -1),
                                           (5.8, "capsize", -1), (6.3, "capsize", +1)])
def test_the_fmu_is_self_stable_between_the_weave_and_capsize_speeds(bicycle_fmu, v, mode,
                                                                      sign):
    """The weave pair turns stable between 4.0 and 4.6 m/s, the capsize mode unstable
    between 5.8 and 6.3 m/s, as measured on the FMU; every mode as the reference's there."""
    measured, linear = measured_modes(bicycle_fmu, v), ref.modes(v)
    assert np.sign(measured[mode]) == sign
    for name in linear:
        assert measured[name] == pytest.approx(linear[name], rel=1e-6), name
    assert 4.0 < ref.weave_speed() < 4.6 and 5.8 < ref.capsize_speed() < 6.3


@pytest.mark.integration
def test_an_iftomm_manoeuvre_holds_energy_and_the_constraints(bicycle_fmu):
    """4.6 m/s with a lean-rate kick of 0.5 rad/s, 20 s, reimpose: the energy (no dissipation
    in the model) is held to 1e-8 relative, a bound for DOP853's errors at rtol 1e-10 over
    the run's ~400 steps; G u - g stays at rounding (speeds up to 13 rad/s have an ulp of
    1.8e-15)."""
    r = simulate_fmu(bicycle_fmu, stop_time=20.0, output_interval=0.05,
                     start_values={**TIGHT, "atol": 1e-12, "u7_0": 4.6, "u4_0": 0.5},
                     output=["energy", "roll", "speed", "max_residual"])
    assert np.max(np.abs(r["energy"] / r["energy"][0] - 1)) < 1e-8
    assert r["max_residual"][-1] < 1e-14
    # the kick is survived: the weave decays at this speed, the bicycle stays upright
    assert np.max(np.abs(r["roll"])) < 0.2 and abs(r["roll"][-1]) < 0.05


@pytest.mark.integration
def test_the_three_iftomm_manoeuvres_of_the_scene(bicycle_fmu, tmp_path):
    """scenarios/benchmarks/bicycle.toml: every variant passes its energy and residual checks,
    and each moves as the linearization says: at 4 m/s (below the weave speed) the weave grows,
    at 4.6 m/s everything decays, at 8 m/s (above the capsize speed) the bicycle leans over
    slowly, without oscillating."""
    from conftest import run_scene

    variants, csvs = run_scene("benchmarks", "bicycle", {"Bicycle": Path(bicycle_fmu)},
                               tmp_path)
    assert all(v["status"] == "ok" for v in variants.values())
    assert all(c["passed"] for v in variants.values() for c in v["checks"])
    slow, kick, fast = (csvs[name] for name in ("v4_kick0.05", "v4.6_kick0.5", "v8_kick0.05"))
    early, late = slow["time"] <= 1.0, slow["time"] >= 15.0
    assert np.max(np.abs(slow["roll"][late])) > 10 * np.max(np.abs(slow["roll"][early]))
    assert abs(kick["roll"][-1]) < 1e-3
    half = np.searchsorted(fast["time"], 10.0)
    assert np.all(np.diff(fast["roll"][half:]) > 0) and fast["roll"][-1] > fast["roll"][half]
