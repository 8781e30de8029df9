"""Co-simulation chains in three engines: the four-bar under a PI controller, the tricycle
under a lane-change driver (scenarios/chains/). Figures come from the partners' designs
(settling time ln(100) kp/ki, the lateral error's closed-form law, the first torque kp e +
ki e h), not from earlier runs."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cvfmu.chains import ssp as chains, engines
from cvfmu.partners import PathDriver, SpeedController
from tests.paths import ROOT

SOURCES = ROOT / "scenarios" / "chains"
EPS = np.finfo(float).eps
ENGINES = engines.ENGINES
_RUNS = {}


def make_chain(fmus, folder, name, edit=None):
    """Pack scenarios/chains/<name> (its SSD edited by ``edit`` text pairs) with the FMUs."""
    text = (SOURCES / name / chains.SSD).read_text()
    for old, new in edit or ():
        assert old in text, old
        text = text.replace(old, new)
    source = Path(folder) / name
    source.mkdir(parents=True, exist_ok=True)
    (source / chains.SSD).write_text(text)
    return chains.pack(source, next(iter(fmus.values())).parent)


def run(fmus, tmp_path_factory, name, engine, edit=()):
    key = (name, engine, tuple(edit))
    if key not in _RUNS:
        folder = tmp_path_factory.mktemp(name)
        result = engines.run(chains.load(make_chain(fmus, folder, name, edit)), engine)
        assert result.status == "ok", result.status
        _RUNS[key] = result
    return _RUNS[key]


@pytest.mark.parametrize("engine", ENGINES)
def test_pi_chain_holds_the_target_speed_and_the_constraints(fmus, tmp_path_factory, engine):
    r = run(fmus, tmp_path_factory, "fourbar_pi", engine)
    controller = SpeedController(SpeedController.Parameters(target=1.0, kp=2.0, ki=10.0))
    settled = r.time >= controller.settling_time()
    u1 = r["fourbar.u1"]
    assert np.max(np.abs(u1[settled] - 1.0)) <= 0.01 * 1.0
    assert np.max(np.abs(u1[:5] - 1.0)) > 0.5  # it did start far from the target
    assert r["fourbar.max_abs_V"][-1] <= 1e-12
    # the crank went round (Grashof lengths), more than a turn: about target x 10 s
    assert r["fourbar.q1"][-1] - 1.0 == pytest.approx(1.0 * 10.0, rel=0.1)


@pytest.mark.parametrize("name", ["fourbar_pi", "tricycle_lane", "tricycle_circle"])
def test_the_engines_agree(fmus, tmp_path_factory, name):
    results = [run(fmus, tmp_path_factory, name, e) for e in ENGINES]
    for other in results[1:]:
        np.testing.assert_array_equal(other.time, results[0].time)
        for key, values in results[0].values.items():
            scale = max(1.0, float(np.max(np.abs(values))))
            assert np.max(np.abs(other[key] - values)) <= 1e-6 * scale, (other.engine, key)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_binding_in_the_ssp_changes_the_result(fmus, tmp_path_factory, engine):
    """The first torque is kp e + ki e h with e = target - u1_0 = 1 (hand value), so it shows
    the bound kp; the lengths bound for the four-bar show in its closure f1 = lA cos q1 +..."""
    h = 0.005
    base = run(fmus, tmp_path_factory, "fourbar_pi", engine)
    soft = run(fmus, tmp_path_factory, "fourbar_pi", engine,
               edit=[('name="kp"><ssv:Real value="2.0"', 'name="kp"><ssv:Real value="1.0"')])
    assert base["controller.torque"][0] == pytest.approx(2.0 + 10.0 * h, rel=1e-14)
    assert soft["controller.torque"][0] == pytest.approx(1.0 + 10.0 * h, rel=1e-14)
    assert np.max(np.abs(soft["fourbar.u1"] - base["fourbar.u1"])) > 1e-3
    assert base["fourbar.f1"][-1] == pytest.approx(0.4, abs=1e-9)  # lD bound to 0.4 (not 0.6)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_tricycle_follows_the_lane_change_the_driver_predicts(fmus, tmp_path_factory,
                                                                  engine):
    r = run(fmus, tmp_path_factory, "tricycle_lane", engine)
    driver = PathDriver(PathDriver.Parameters(L=1.0, lane_y=1.0, v_target=5.0, omega=1.0,
                                              zeta=0.9))
    h = 0.01
    # lateral_error after step k was measured at its start, t_k - h; it starts at -lane_y
    predicted = driver.predicted_error(r.time - h, e0=-1.0)
    error = r["driver.lateral_error"]
    assert np.max(np.abs(error - predicted)) <= 0.01 * 1.0  # the design's law, to 1 % of the lane
    assert abs(error[-1]) <= 1e-3 and abs(r["tricycle.y"][-1] - 1.0) <= 1e-3
    speed = np.abs(r["tricycle.u1"])
    assert np.max(np.abs(speed - 5.0)) <= 0.01 * 5.0
    assert r["tricycle.max_abs_V"][-1] <= 10 * EPS * np.max(speed)  # V at rounding level


CIRCLE = dict(L=1.0, lane_y=1.0, radius=10.0, v_target=5.0, omega=1.0, zeta=0.9)


def circle_start():
    """e(0), e'(0) by hand: the rear axle starts at (-L/2, 0), the centre is at (0, 11)."""
    e0 = 10.0 - math.hypot(0.5, 11.0)
    chi0 = 0.0 - math.atan2(-11.0, -0.5) - math.pi / 2
    return e0, 5.0 * math.sin(chi0)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_tricycle_follows_the_circle_the_driver_predicts(fmus, tmp_path_factory, engine):
    r = run(fmus, tmp_path_factory, "tricycle_circle", engine)
    driver = PathDriver(PathDriver.Parameters(**CIRCLE))
    predicted = driver.predicted_error(r.time - 0.01, *circle_start())
    error = r["driver.lateral_error"]
    assert np.max(np.abs(error - predicted)) <= 0.02 * 1.0  # 2 % of the 1 m start offset
    x, y, psi = r["tricycle.x"], r["tricycle.y"], r["tricycle.heading"]
    radius = np.hypot(x - 0.5 * np.cos(psi), y - 0.5 * np.sin(psi) - 11.0)
    assert abs(radius[-1] - 10.0) <= 1e-3
    assert r["driver.q4"][-1] == pytest.approx(math.atan(1.0 / 10.0), abs=1e-5)  # kinematic
    assert r["tricycle.max_abs_V"][-1] <= 10 * EPS * np.max(np.abs(r["tricycle.u1"]))


@pytest.mark.parametrize("name", ["tricycle_lane", "tricycle_circle"])
def test_the_gap_to_the_design_law_is_the_sampling_and_halves_with_the_step(fmus, tmp_path,
                                                                           name):
    """The driver's law is continuous; the chain holds its steering over a step and delivers
    it one step late, so the lateral error departs from the law by O(h)."""
    chain = chains.load(make_chain(fmus, tmp_path, name))
    params = CIRCLE if name == "tricycle_circle" else {**CIRCLE, "radius": 0.0}
    start = circle_start() if name == "tricycle_circle" else (-1.0, 0.0)
    driver = PathDriver(PathDriver.Parameters(**params))
    gaps = []
    for h in (0.01, 0.005):
        r = engines.run(chain, "fmpy", step=h, stop=10.0)
        gaps.append(np.max(np.abs(r["driver.lateral_error"]
                                  - driver.predicted_error(r.time - h, *start))))
    assert 1.6 <= gaps[0] / gaps[1] <= 2.5, gaps


BAD = {
    "missing variable": ([('endConnector="speed"', 'endConnector="sped"')],
                         "connection fourbar.u1 -> controller.sped", "has no variable 'sped'"),
    "type mismatch": ([('startConnector="u1" endElement="controller"',
                        'startConnector="n_steps" endElement="controller"')],
                      "connection fourbar.n_steps -> controller.speed", "type mismatch"),
    "unconnected input": ([('<ssd:Connection startElement="controller" startConnector="torque" '
                            'endElement="fourbar" endConnector="torque"/>', '')],
                          "input fourbar.torque", "is not connected"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_chain_input_is_one_line_naming_the_ssp_and_the_connection(fmus, tmp_path, case):
    edit, item, problem = BAD[case]
    ssp = make_chain(fmus, tmp_path, "fourbar_pi", edit)
    for command in ("validate", "run"):
        results = ["--results", str(tmp_path / "results")] if command == "run" else []
        out = subprocess.run([sys.executable, "-m", "cvfmu.cli", command, str(ssp), *results],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode != 0
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1, out.stderr
        assert str(ssp) in lines[0] and item in lines[0] and problem in lines[0]
    assert not (tmp_path / "results" / "chains").exists()  # nothing ran


def test_cli_runs_a_chain_in_every_engine_and_compares_them(fmus, tmp_path):
    ssp = make_chain(fmus, tmp_path, "tricycle_lane")
    out = subprocess.run([sys.executable, "-m", "cvfmu.cli", "run", str(ssp), "--engine",
                          "all", "--stop", "2", "--results", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    for engine in ENGINES:
        csv = np.genfromtxt(tmp_path / "chains" / "tricycle_lane" / f"{engine}.csv",
                            delimiter=",", names=True)
        assert len(csv) == 200 and csv["time"][-1] == pytest.approx(2.0)
    gaps = [float(line.rsplit(" ", 1)[1]) for line in out.stdout.splitlines()
            if "differ by at most" in line]
    assert len(gaps) == 3 and max(gaps) <= 1e-6


STEER_LIMIT = [('<ssv:Parameter name="track_position">',
                '<ssv:Parameter name="q4_limit"><ssv:Real value="0.02"/></ssv:Parameter>\n'
                '                  <ssv:Parameter name="track_position">')]


@pytest.mark.parametrize("engine", ENGINES)
def test_a_refused_step_ends_the_run_in_every_engine_and_names_the_fmu(fmus, tmp_path,
                                                                       engine):
    """The driver's first steering command (0.04 rad) exceeds a bound q4_limit of 0.02 rad:
    the tricycle refuses the step from t = 0.01 s; ecos, which does not stop on a discarded
    step, is stopped through the FMU's n_refused output."""
    chain = chains.load(make_chain(fmus, tmp_path, "tricycle_lane", STEER_LIMIT))
    result = engines.run(chain, engine)
    assert result.status != "ok"
    assert "tricycle" in result.status and "t = 0.01 s" in result.status
    if engine == "fmpy":  # cvfmu's master also passes on what the FMU logged
        assert "q4_limit = 0.02" in result.status
    np.testing.assert_allclose(result.time, [0.01])  # what was recorded is kept


def test_cli_keeps_what_was_recorded_when_a_step_fails(fmus, tmp_path):
    ssp = make_chain(fmus, tmp_path, "tricycle_lane", STEER_LIMIT)
    out = subprocess.run([sys.executable, "-m", "cvfmu.cli", "run", str(ssp), "--engine",
                          "fmpy", "--results", str(tmp_path)],
                         capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 1
    assert "tricycle.doStep at t = 0.01 s failed" in out.stderr
    csv = np.genfromtxt(tmp_path / "chains" / "tricycle_lane" / "fmpy.csv", delimiter=",",
                        names=True)
    assert csv["time"] == pytest.approx(0.01)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_bad_parameter_in_a_chain_is_named_in_every_engine_without_a_crash(fmus, tmp_path,
                                                                             capfd, engine):
    """A negative length bound in the .ssp: the FMU's Error line reaches standard error in
    each engine's process (their own logs may show nothing), and the run ends at the first
    step with a message naming the FMU."""
    chain = chains.load(make_chain(fmus, tmp_path, "fourbar_pi", [(
        '<ssv:Parameter name="lA"><ssv:Real value="0.1"/>',
        '<ssv:Parameter name="lA"><ssv:Real value="-0.1"/>')]))
    result = engines.run(chain, engine)
    assert result.status != "ok" and "fourbar" in result.status.lower()
    assert "parameter `lA` must be positive [m], got -0.1" in capfd.readouterr().err
