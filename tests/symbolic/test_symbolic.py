"""Symbolic models: derived once, equal to the hand-written mechanisms, built into FMUs that
meet independent references through fmpy, with every bad model refused before a build."""
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
import sympy as sm
import sympy.physics.mechanics as me
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

import cvfmu
from tests.references import rolling_disk as disk_reference
from tests.references import slider_crank as crank_reference
from cvfmu.mechanisms import FourBar, Tricycle
from cvfmu.engine.simulation import make_parameters
from cvfmu.symbolic import Model, ModelError, Output, Parameter, compile_model, load_model_file
from cvfmu.symbolic.cache import generated_path
from tests.paths import ROOT

MODELS = ROOT / "models"
CRANK = dict(theta0=0.3, omega0=10.0, r=0.1, l=0.4, m1=1.0, m2=2.0, m3=0.5)
TIGHT = {"integrator": "DOP853", "rtol": 1e-12, "atol": 1e-14}


def _env(cache):
    import os

    return {**os.environ, "CVFMU_CACHE": str(cache)}


# -- the generated equations against the hand-written ones ------------------------------------
def test_fourbar_rederived_equals_the_hand_written_one_at_20_states():
    cls, _ = compile_model(MODELS / "fourbar.py")
    on = dict(gravity=True, joint_damping=True, crank_torque=True)
    hand, generated = (c(make_parameters(c.Parameters, on)) for c in (FourBar, cls))
    rng = np.random.default_rng(20)
    for _ in range(20):
        q, u, torque = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3), rng.normal()
        w = (torque,)
        for a, b in ((hand.mass_matrix(0, q, w), generated.mass_matrix(0, q, w)),
                     (hand.forces(0, q, u, w), generated.forces(0, q, u, w)),
                     (hand.constraints(0, q, w)[0], generated.constraints(0, q, w)[0]),
                     (hand.constraints(0, q, w)[1], generated.constraints(0, q, w)[1]),
                     (hand.gamma(0, q, u, w), generated.gamma(0, q, u, w)),
                     (hand.holonomic(0, q, w)[0], generated.holonomic(0, q, w)[0]),
                     (hand.holonomic(0, q, w)[1], generated.holonomic(0, q, w)[1])):
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)
        mine = generated.outputs(0, q, u, w)
        for name, value in hand.outputs(0, q, u, w).items():
            assert mine[name] == pytest.approx(value, abs=1e-12)


def test_tricycle_rederived_equals_the_hand_written_one_at_20_states():
    """The no-slip rows are other multiples of the same constraints: compared in the
    paper's form G_D^-1 [G g] = [-C I | D], which is what the imposition sees."""
    cls, _ = compile_model(MODELS / "tricycle.py")
    hand = Tricycle(make_parameters(Tricycle.Parameters, {"track_position": True}))
    generated = cls()
    rng = np.random.default_rng(21)

    def paper_form(G, g):
        return np.linalg.solve(G[:, [1, 2]], np.column_stack([G, g]))

    for _ in range(20):
        q, u = rng.uniform(-3, 3, 3), 5 * rng.normal(size=3)
        w = (rng.normal(), rng.uniform(-1.4, 1.4))  # F, q4
        for a, b in ((hand.mass_matrix(0, q, w), generated.mass_matrix(0, q, w)),
                     (hand.forces(0, q, u, w), generated.forces(0, q, u, w)),
                     (hand.qdot(0, q, u, w), generated.qdot(0, q, u, w)),
                     (paper_form(*hand.constraints(0, q, w)),
                      paper_form(*generated.constraints(0, q, w))),
                     (hand.gamma(0, q, u, w), generated.gamma(0, q, u, w))):
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)


# -- FMUs --------------------------------------------------------------------------------------
@pytest.mark.integration
def test_slider_crank_fmu_meets_an_independent_reference(model_fmus):
    path = str(model_fmus["SliderCrank"])
    assert validate_fmu(path) == []
    r = simulate_fmu(path, stop_time=10.0, output_interval=0.05,
                     start_values={**TIGHT, "project_positions": True},
                     output=["x_slider", "theta", "max_residual"])
    x_ref = crank_reference.x_slider_history(r["time"], **CRANK)
    assert np.max(np.abs(r["x_slider"] - x_ref)) < 1e-9
    assert r["max_residual"][-1] < 1e-13


@pytest.mark.integration
def test_a_model_file_outside_the_repository_builds_the_same_fmu(tmp_path, model_fmus):
    outside = tmp_path / "elsewhere" / "my_crank.py"
    outside.parent.mkdir()
    shutil.copyfile(MODELS / "slider_crank.py", outside)
    subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", str(outside), "--dest",
                    str(tmp_path / "out")], check=True, cwd=tmp_path,
                   env=_env(tmp_path / "cache"))
    fmu = tmp_path / "out" / "SliderCrank.fmu"
    assert validate_fmu(str(fmu)) == []
    b = simulate_fmu(str(model_fmus["SliderCrank"]), stop_time=2.0, output_interval=0.1,
                     output=["x_slider"])
    assert _x_slider_in_a_process_of_its_own(fmu) == b["x_slider"].tolist()


def _x_slider_in_a_process_of_its_own(fmu) -> list[float]:
    """x_slider of a 2 s fmpy run in a process of its own, so that the comparison does not
    depend on what this process has loaded."""
    script = ("import sys, fmpy; r = fmpy.simulate_fmu(sys.argv[1], stop_time=2.0, "
              "output_interval=0.1, output=['x_slider']); print(repr(r['x_slider'].tolist()))")
    run = subprocess.run([sys.executable, "-c", script, str(fmu)], check=True,
                         capture_output=True, text=True)
    return eval(run.stdout)


@pytest.mark.integration
def test_a_model_file_builds_an_fmi3_fmu_with_the_same_motion(tmp_path, model_fmus):
    subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", str(MODELS / "slider_crank.py"),
                    "--fmi", "3", "--dest", str(tmp_path)], check=True,
                   env=_env(tmp_path / "cache"))
    fmu = tmp_path / "SliderCrank.fmu"
    assert validate_fmu(str(fmu)) == []
    assert read_model_description(str(fmu)).fmiVersion == "3.0"
    fmi2 = simulate_fmu(str(model_fmus["SliderCrank"]), stop_time=2.0, output_interval=0.1,
                        output=["x_slider"])
    np.testing.assert_allclose(_x_slider_in_a_process_of_its_own(fmu), fmi2["x_slider"],
                               rtol=0, atol=1e-12)


@pytest.mark.integration
@pytest.mark.parametrize("symbolic, built_in, start, stop", [
    ("FourBarSym", "FourBar", {}, 100.0),
    # coasting (F = 0) for 100 s, then the paper's drive F = 10 N for 1 s
    ("TricycleSym", "Tricycle", {"track_position": True, "F": 0.0}, 100.0),
    ("TricycleSym", "Tricycle", {"track_position": True}, 1.0)])
def test_rederived_fmus_run_like_the_built_in_ones(model_fmus, fmus, symbolic, built_in, start,
                                                   stop):
    """Outputs equal to 1e-10 relative to the largest value of each (the tricycle's speed
    reaches 1e3 m/s under the paper's drive)."""
    names = ["u1", "u2", "u3"] + (["q1", "q2", "q3"] if built_in == "FourBar"
                                  else ["x", "y", "heading"])
    inputs = {k: v for k, v in start.items() if k == "F"}
    runs = [simulate_fmu(str(path), stop_time=stop, output_interval=stop / 100, output=names,
                         start_values={**TIGHT, **extra})
            for path, extra in ((model_fmus[symbolic], inputs), (fmus[built_in], start))]
    for name in names:
        scale = max(1.0, np.max(np.abs(runs[1][name])))
        np.testing.assert_allclose(runs[0][name], runs[1][name], rtol=0, atol=1e-10 * scale,
                                   err_msg=name)


@pytest.mark.integration
def test_rolling_disk_holds_its_steady_turn_and_its_energy(model_fmus):
    theta, Omega, r, g = 0.3, 2.0, 0.5, 9.81
    turn = disk_reference.steady_turn(theta, Omega, r, g)
    start = {f"{k}_0": turn[k] for k in ("q2", "u1", "u3")}
    path = str(model_fmus["RollingDisk"])
    run = simulate_fmu(path, stop_time=20.0, output_interval=0.1,
                       start_values={**TIGHT, **start}, output=["lean", "u4", "u5"])
    assert np.max(np.abs(run["lean"] - theta)) < 1e-8
    assert run["u4"][0] == pytest.approx(turn["u4"], abs=1e-12)  # completed by rolling
    long = simulate_fmu(path, stop_time=100.0, output_interval=1.0,
                        start_values={**TIGHT, **start},
                        output=["energy", "max_residual", "max_abs_V"])
    energy0 = disk_reference.energy([0, theta, 0, 0, 0], [turn[f"u{i}"] for i in range(1, 6)],
                                    1.0, r, g)
    assert long["energy"][0] == pytest.approx(energy0, rel=1e-14)
    assert np.max(np.abs(long["energy"] - energy0)) < 1e-10
    assert long["max_residual"][-1] < 1e-14


@pytest.mark.integration
def test_effects_of_a_symbolic_model_switch_like_the_built_in_ones(model_fmus, fmus):
    """Gravity and joint damping on the re-derived four-bar: the same motion as the built-in
    one's, and with gravity alone the energy (kinetic + potential) is held."""
    on = {"gravity": True, "joint_damping": True, **TIGHT}
    a, b = (simulate_fmu(str(p), stop_time=5.0, output_interval=0.1, start_values=on,
                         output=["q1", "energy"])
            for p in (model_fmus["FourBarSym"], fmus["FourBar"]))
    np.testing.assert_allclose(a["q1"], b["q1"], rtol=0, atol=1e-10)
    assert a["energy"][-1] < a["energy"][0]  # damping takes energy out
    held = simulate_fmu(str(model_fmus["FourBarSym"]), stop_time=5.0, output_interval=0.1,
                        start_values={"gravity": True, **TIGHT}, output=["energy"])
    assert np.max(np.abs(held["energy"] / held["energy"][0] - 1)) < 1e-9
    md = read_model_description(str(model_fmus["FourBarSym"]))
    assert {"gravity", "joint_damping", "crank_torque"} <= {v.name for v in md.modelVariables}


@pytest.mark.integration
def test_a_scenario_runs_a_model_fmu(model_fmus, tmp_path):
    from conftest import run_scene

    variants, csvs = run_scene("models", "slider_crank", model_fmus, tmp_path)
    assert all(v["status"] == "ok" for v in variants.values())
    assert all(c["passed"] for v in variants.values() for c in v.get("checks", []))


# -- derivation once, then the cache ------------------------------------------------------------
def test_an_unchanged_model_is_not_derived_again_and_a_changed_one_is(tmp_path, monkeypatch):
    monkeypatch.setenv("CVFMU_CACHE", str(tmp_path))
    model = load_model_file(MODELS / "slider_crank.py")
    first, derived = generated_path(model)
    assert derived
    again, derived = generated_path(load_model_file(MODELS / "slider_crank.py"))
    assert (again, derived) == (first, False)
    changed = _pendulum(length_default=2.0)
    other, derived = generated_path(changed)
    assert derived and other != first
    assert generated_path(_pendulum(length_default=2.0)) == (other, False)
    assert generated_path(_pendulum(length_default=3.0))[0] != other


def test_explicit_equations_give_the_pendulum_its_closed_form_period():
    """A Cartesian pendulum (x, y, one holonomic constraint) from explicit M and f: the
    small-amplitude period 2 pi sqrt(l/g) within the amplitude correction (1 + a^2/16)."""
    model = _pendulum(length_default=1.0)
    a = 0.05
    r = cvfmu.simulate(model, 2 * np.pi * 2, integrator="DOP853", rtol=1e-11, atol=1e-13,
                       start={"x": np.sin(a), "y": -np.cos(a)}, project_positions=True,
                       output_interval=1e-3)
    t, x = r["time"], r["x"]
    down = np.flatnonzero((x[:-1] > 0) & (x[1:] <= 0))
    crossings = t[down] + x[down] / (x[down] - x[down + 1]) * (t[down + 1] - t[down])
    period = 2 * np.pi / np.sqrt(9.81) * (1 + a * a / 16)
    assert crossings[1] - crossings[0] == pytest.approx(period, rel=1e-5)
    assert r.info["max_residual"] < 1e-13


def _pendulum(length_default):
    x, y, vx, vy = me.dynamicsymbols("x y vx vy")
    m, g, length = sm.symbols("m g length", positive=True)
    return Model.from_equations(
        "Pendulum2D", q=[x, y], u=[vx, vy], M=sm.diag(m, m), f=[0, -m * g],
        holonomic=[x**2 + y**2 - length**2],
        parameters=[Parameter(m, 1.0, "kg", positive=True), Parameter(g, 9.81, "m/s2"),
                    Parameter(length, length_default, "m", positive=True)],
        outputs=[Output("height", y, "m")], start={x: 0.0, y: -length_default},
        dependent_coordinates=[y], dependent_speeds=[vy])


# -- bad models: one clear error each, before anything is built ---------------------------------
@pytest.mark.parametrize("case, expected", [
    ("nonlinear", "is not linear in the speeds"),
    ("unknown_symbol", "uses the symbol k, which is neither"),
    ("unknown_function", r"uses the dynamicsymbol z\(t\), which is neither"),
    ("singular_mass", "mass matrix is singular at the start"),
    ("cannot_close", "cannot be closed in y"),
    ("clash", "clashes with the FMU variable 'n_steps'"),
])
def test_bad_models_are_refused_with_one_clear_error(case, expected, tmp_path, monkeypatch):
    monkeypatch.setenv("CVFMU_CACHE", str(tmp_path))
    x, y, vx, vy = me.dynamicsymbols("x y vx vy")
    z = me.dynamicsymbols("z")
    m, g, k = sm.symbols("m g k", positive=True)
    spec = dict(q=[x, y], u=[vx, vy], M=sm.diag(m, m), f=[0, -m * g], nonholonomic=[vx - vy],
                parameters=[Parameter(m, 1.0, "kg", positive=True), Parameter(g, 9.81)],
                dependent_speeds=[vy])
    if case == "nonlinear":
        spec["nonholonomic"] = [vx * vy - 1]
    elif case == "unknown_symbol":
        spec["f"] = [0, -m * g - k * vy]
    elif case == "unknown_function":
        spec["f"] = [0, -m * g * z]
    elif case == "singular_mass":
        spec["M"] = sm.diag(m, 0)
    elif case == "cannot_close":
        spec.update(nonholonomic=[], holonomic=[x**2 + y**2 + 1], dependent_coordinates=[y])
    with pytest.raises(ModelError, match=expected) as info:
        if case == "clash":
            spec["outputs"] = [Output("n_steps", x)]
        compile_model(Model.from_equations("Bad", **spec))
    assert "'Bad'" in str(info.value)


def test_a_model_file_without_a_model_is_refused(tmp_path):
    path = tmp_path / "empty.py"
    path.write_text("x = 1\n")
    result = subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", str(path), "--dest",
                             str(tmp_path)], capture_output=True, text=True)
    assert result.returncode == 2
    assert f"{path}: a model file must define `model = " in result.stderr
    assert not list(tmp_path.glob("*.fmu"))


@pytest.mark.integration
def test_the_iftomm_pendulum_meets_its_closed_form_and_holds_its_energy(model_fmus):
    """IFToMM A01 through fmpy for 100 s (42 periods; the benchmark's 2000 s is a scene of
    `make bench`): the position within the high-precision class (1e-3) of the elliptic-function
    closed form, the energy to the tolerance's level."""
    from tests.references import pendulum as reference_pendulum

    r = simulate_fmu(str(model_fmus["Pendulum"]), stop_time=100.0, output_interval=0.1,
                     start_values={"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12},
                     output=["x", "y", "energy", "max_residual"])
    x, y = reference_pendulum.position(r["time"])
    assert np.max(np.hypot(r["x"] - x, r["y"] - y)) < 1e-3
    assert r["energy"][0] == pytest.approx(0.0, abs=1e-15)  # at rest at the pivot's height
    # a tolerance-proportional error: at most rtol of the energy scale m g L per period
    periods = 100.0 / reference_pendulum.period()
    assert np.max(np.abs(r["energy"])) < 1e-10 * periods * 9.81
    assert r["max_residual"][-1] < 1e-12


@pytest.mark.parametrize("case, expected", [
    ("plain_symbols", "must be a dynamicsymbol"),
    ("mass_shape", "`M` must be 2 x 2"),
    ("forcing_shape", "`forcing` must have one entry per speed (2), got 1"),
    ("mass_of_u", "the mass matrix M depends on the speed vx"),
    ("loads_for_equations", "takes an effect's `forcing`"),
    ("keyword_name", "is not an ASCII identifier or is a Python keyword"),
    ("dependent_coordinates", "`dependent_coordinates` must name one coordinate per"),
])
def test_more_bad_models_are_refused_before_anything_is_built(case, expected, tmp_path,
                                                              monkeypatch):
    from cvfmu.symbolic import Effect

    monkeypatch.setenv("CVFMU_CACHE", str(tmp_path))
    x, y, vx, vy = me.dynamicsymbols("x y vx vy")
    m, g, lam = sm.symbols("m g lambda", positive=True)
    spec = dict(q=[x, y], u=[vx, vy], M=sm.diag(m, m), f=[0, -m * g],
                holonomic=[x**2 + y**2 - 1], dependent_coordinates=[y], dependent_speeds=[vy],
                parameters=[Parameter(m, 1.0, "kg", positive=True), Parameter(g, 9.81)],
                start={y: -1.0})
    if case == "plain_symbols":
        spec["q"] = list(sm.symbols("a b"))
    elif case == "mass_shape":
        spec["M"] = sm.diag(m, m, m)
    elif case == "forcing_shape":
        spec["effects"] = [Effect("push", forcing=[1])]
    elif case == "mass_of_u":
        spec["M"] = sm.diag(m * (1 + vx**2), m)
    elif case == "loads_for_equations":
        spec["effects"] = [Effect("push", loads=[(me.Point("P"), me.ReferenceFrame("N").x)])]
    elif case == "keyword_name":
        spec["parameters"] = spec["parameters"] + [Parameter(lam, 1.0)]
    elif case == "dependent_coordinates":
        spec.update(dependent_coordinates=[], consistent_start=False)
    with pytest.raises(ModelError, match=re.escape(expected)):
        compile_model(Model.from_equations("Bad", **spec))


def test_an_exception_in_generated_code_refuses_the_step_and_keeps_the_state():
    """acos leaves its domain during the motion: math raises ValueError, which must become a
    refused step with the state as it was, never an exception out of an FMI call."""
    from cvfmu.fmi.core import MechanismCore

    x, v = me.dynamicsymbols("x v")
    model = Model.from_equations("Escapes", q=[x], u=[v], M=sm.Matrix([[1]]),
                                 f=[sm.acos(x)], start={x: 0.0, v: 1.0})
    log = []
    core = MechanismCore(model, "Escapes", lambda level, message: log.append((level, message)))
    core.exit_initialization_mode()
    ok = [core.do_step(0.1 * k, 0.1) for k in range(20)]  # x passes 1 within 2 s
    assert ok[0] and False in ok
    first_refused = ok.index(False)
    assert core.sim.t == pytest.approx(0.1 * first_refused)  # the state before that step
    assert any(level == "warning" and "ValueError: math domain error" in message
               for level, message in log)
    assert core.values["n_refused"] >= 1


@pytest.mark.integration
def test_the_n_four_bar_stays_on_its_branch_through_every_flat_position(tmp_path):
    """IFToMM A02 with N = 2 built as an FMU from the benchmark's model maker: 20 s through
    every flat position (G loses N ranks at once there). With position projection B0 follows
    the hand reduction of the parallelogram branch; the speeds alone cannot choose the branch:
    the run leaves it (or fails) and the FMU warns once, naming the N ranks lost."""
    from tests.references import nfourbar as reference_nfourbar

    maker = MODELS / "benchmarks" / "nfourbar.py"
    model_file = tmp_path / "nfourbar_2.py"
    model_file.write_text(
        "import importlib.util\n"
        f"spec = importlib.util.spec_from_file_location('nfourbar_maker', {str(maker)!r})\n"
        "maker = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(maker)\n"
        "model = maker.nfourbar(2)\n")
    subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", str(model_file), "--dest",
                    str(tmp_path)], check=True, env=_env(tmp_path / "cache"))
    path = str(tmp_path / "NFourBar.fmu")
    names = ["xB0", "yB0", "vxB0", "vyB0", "energy"]
    held = simulate_fmu(path, stop_time=20.0, output_interval=0.1, output=names,
                        start_values={**TIGHT, "rtol": 1e-10, "project_positions": True})
    x, y, vx, vy = reference_nfourbar.b0_history(held["time"], N=2)
    assert np.max(np.hypot(held["xB0"] - x, held["yB0"] - y)) < 1e-6
    assert np.max(np.hypot(held["vxB0"] - vx, held["vyB0"] - vy)) < 1e-6
    assert np.max(np.abs(held["energy"] - held["energy"][0])) < 1e-8
    from fmu_host import Host

    host = Host(path, start_values={**TIGHT, "rtol": 1e-10})
    host.step_until_refused(0.1, 200)
    warnings = [m for _, m in host.log if "lost 2 of their 8 ranks" in m]
    host.close()
    assert len(warnings) == 1
