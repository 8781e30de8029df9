"""Figures read at a glance: units on every axis, one legend, exact zeros on a floor, rtol on
every work-precision point, the motion with the inputs the scene applies."""
import re

import numpy as np
import pytest

from cvfmu.scenes import plots, study_figure

UNIT = re.compile(r"\[[^\]]+\]")
UNITS = {"q1": "rad", "x": "m", "u1": "m/s", "V2": "m/s", "V3": "rad/s", "KE": "J",
         "f1": "m", "F": "N", "q4": "rad", "n_steps": "", "max_abs_V": "m/s or rad/s"}


def result(**columns):
    """A run's table as the runner holds it: a structured array with time first."""
    time = np.linspace(0.0, 1.0, 11)
    names = ["time", *columns]
    table = np.zeros(time.size, dtype=[(n, float) for n in names])
    table["time"] = time
    for name, values in columns.items():
        table[name] = values
    return table


def runs():
    t = np.linspace(0.0, 1.0, 11)
    violating = result(V2=1e-3 * (1 + t), V3=1e-4 * np.ones(11), f1=0.6 + 1e-9 * t,
                       KE=1.0 + 1e-7 * t, q1=t, n_steps=np.arange(11.0))
    exact = result(V2=np.zeros(11), V3=np.zeros(11), f1=np.full(11, 0.6),
                   KE=np.ones(11), q1=t, n_steps=np.arange(11.0))
    return {"none": violating, "reimpose": exact}


def visible_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def assert_units_everywhere(fig):
    for ax in visible_axes(fig):
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label:
                assert UNIT.search(label), f"no unit in brackets: {label!r}"
        assert ax.get_ylabel(), "an axis without a label"


def assert_one_legend(fig):
    assert len(fig.legends) == 1
    assert all(ax.get_legend() is None for ax in fig.axes)


def test_violation_figure_has_a_panel_per_unit_and_draws_zeros_on_the_floor():
    fig = plots.violation_figure(runs(), ["V2", "V3"], UNITS, "demo")
    axes = visible_axes(fig)
    assert [ax.get_ylabel() for ax in axes] == ["|V2| [m/s]", "|V3| [rad/s]"]
    assert axes[-1].get_xlabel() == "time [s]"
    assert_units_everywhere(fig)
    assert_one_legend(fig)
    floor = plots.rounding_floor()
    exact = next(line for line in axes[0].get_lines() if line.get_label() == "reimpose")
    np.testing.assert_array_equal(exact.get_ydata(), floor)  # on the floor, not below it
    assert axes[0].get_ylim()[0] < floor
    assert any(t.get_text() == f"floor {floor:.2g} m/s" for t in axes[0].texts)
    assert "exact zeros or rounding" in fig.legends[0].get_title().get_text()
    plots.plt.close(fig)


def test_no_floor_note_where_nothing_lies_on_the_floor():
    violating = {"none": runs()["none"]}
    fig = plots.violation_figure(violating, ["V2", "V3"], UNITS, "demo")
    assert not any(ax.texts for ax in fig.axes)
    assert fig.legends[0].get_title().get_text() == ""
    plots.plt.close(fig)


def test_invariant_errors_relative_without_unit_absolute_with_the_variables():
    fig = plots.invariant_figure(runs(), {"f1": 0.6, "KE": "initial"}, UNITS, "demo")
    f1, ke = visible_axes(fig)
    assert f1.get_ylabel() == "|f1 - 0.6| [m]"
    assert ke.get_ylabel() == "|KE/KE(0) - 1| [-]"
    assert_one_legend(fig)
    # x - target is measured against the target: its floor is eps * 0.6, not eps
    exact = next(line for line in f1.get_lines() if line.get_label() == "reimpose")
    assert np.min(exact.get_ydata()) == pytest.approx(plots.EPS * 0.6, rel=1e-12)
    plots.plt.close(fig)


def test_motion_variables_are_the_coordinates_that_move_not_bookkeeping_or_energy():
    t = np.linspace(0.0, 1.0, 11)
    recorded = dict(u1=t, q1=t, x=t ** 2, V2=t, KE=t, n_steps=t, max_abs_V=t, F=t,
                    f1=np.full(11, 0.6))  # f1: a loop closure the FMU holds still
    picked = plots.motion_variables({"a": result(**recorded)}, UNITS, ["V2"], exclude={"F"})
    assert picked == ["q1", "x"]
    # without coordinates recorded, the speeds
    speeds = {"a": result(u1=t, V2=t, KE=t)}
    assert plots.motion_variables(speeds, UNITS, ["V2"]) == ["u1"]


def test_motion_figure_has_a_panel_per_input_with_its_unit():
    edges = np.linspace(0.0, 1.0, 11)
    inputs = {"F": (edges, np.ones(10)), "q4": (edges, 0.1 * edges[:-1])}
    fig = plots.motion_figure(runs(), ["q1"], inputs, UNITS, "demo")
    labels = [ax.get_ylabel() for ax in visible_axes(fig)]
    assert labels == ["q1 [rad]", "F [N]", "q4 [rad]"]
    assert_units_everywhere(fig)
    assert_one_legend(fig)
    plots.plt.close(fig)


def study_rows():
    rows = []
    for method, violation in (("none", 1e-6), ("reimpose", 0.0)):  # 0: an exact zero
        for integrator, cost in (("DOP853", 1.0), ("Radau", 3.0)):
            for k, rtol in enumerate((1e-5, 1e-7, 1e-9)):
                rows.append({"method": method, "integrator": integrator, "rtol": rtol,
                             "status": "ok", "cpu_time": cost * 10 ** k,
                             "max_abs_V": violation * 10 ** -k,
                             "reference_error": rtol * (2 if method == "none" else 3),
                             "err_KE": rtol / 10, "mescd": -np.log10(rtol)})
    return rows


def test_work_precision_points_carry_their_rtol_and_axes_their_units():
    labels = {"max_abs_V": "largest constraint violation\nmax |V_k| [rad/s]",
              "reference_error": "largest error against the reference\nmax |x - x_ref| [rad]",
              "err_KE": "error of KE\nmax |KE/KE(0) - 1| [-]"}
    fig = study_figure.work_precision_figure(study_rows(), "demo", labels)
    axes = visible_axes(fig)
    assert [ax.get_xlabel() for ax in axes[:3]] == list(labels.values())
    assert axes[3].get_xlabel() == "mixed significant correct digits\nmescd [-]"
    assert axes[3].get_xscale() == "linear" and axes[0].get_xscale() == "log"
    assert all(ax.get_ylabel() == "CPU time [s]" for ax in axes)
    assert_units_everywhere(fig)
    assert_one_legend(fig)
    assert len(fig.legends[0].get_texts()) == 4  # method / integrator, once for the figure
    for ax in axes:
        texts = {t.get_text() for t in ax.texts if t.get_text().startswith("1e")}
        # the loosest and the tightest point of every line at least
        assert {"1e-5", "1e-9"} <= texts
    # reimpose's exact zero violation sits on the floor
    floor = plots.rounding_floor()
    reimpose = [line for line in axes[0].get_lines() if line.get_label().startswith("reimpose")]
    assert all(np.all(line.get_xdata() == floor) for line in reimpose)
    plots.plt.close(fig)


def test_rtol_text_is_short():
    assert plots._rtol_text(1e-08) == "1e-8"
    assert plots._rtol_text(2.5e-07) == "2.5e-7"


STEERED = """
fmu = "{fmu}"
stop_time = 1.0
step = 0.1
outputs = ["u1", "u2", "u3", "V2", "V3"]
[parameters]
steer_input = true
method = "reimpose"
[inputs]
F = 2.0
q4 = {{ time = [0.0, 1.0], values = [0.0, 0.5] }}
[invariants]
u1 = "initial"
"""


@pytest.mark.integration
def test_a_run_writes_its_figures_with_the_fmus_units_and_the_inputs(fmus, tmp_path,
                                                                     monkeypatch):
    from cvfmu.scenes import runner, scenario

    path = tmp_path / "steered.toml"
    path.write_text(STEERED.format(fmu=fmus["Tricycle"]))
    drawn = {}  # file name -> the figure's panels' labels, as it was saved
    save = plots.save

    def keep_labels(fig, where):
        drawn[where.name] = [ax.get_ylabel() for ax in fig.axes if ax.get_visible()]
        assert_units_everywhere(fig)
        assert_one_legend(fig)
        save(fig, where)

    monkeypatch.setattr(plots, "save", keep_labels)
    runner.run(scenario.load(path), tmp_path / "results", progress=False)
    out = tmp_path / "results" / "steered"
    for name in ("violation.png", "invariants.png", "motion.png"):
        assert (out / name).stat().st_size > 0, name
    assert drawn["violation.png"] == ["|V2| [m/s]", "|V3| [rad/s]"]
    assert drawn["invariants.png"] == ["|u1/u1(0) - 1| [-]"]
    # the speeds (no coordinates recorded), then the two inputs with their units
    assert drawn["motion.png"] == ["u1 [m/s]", "u2 [m/s]", "u3 [rad/s]", "F [N]", "q4 [rad]"]


@pytest.mark.integration
def test_units_and_study_labels_come_from_the_model_description(fmus):
    units = plots.variable_units(fmus["Tricycle"])
    assert units["V2"] == "m/s" and units["V3"] == "rad/s" and units["F"] == "N"
    assert units["max_abs_V"] == "m/s or rad/s"
    row = {"fmu": str(fmus["FourBar"]), "compare": ["q1", "u1"],
           "invariants": {"f1": 0.6, "KE": "initial"}}
    labels = study_figure.study_axis_labels(row)
    assert labels["max_abs_V"].endswith("[rad/s]")
    assert labels["reference_error"].endswith("[rad or rad/s]")
    assert labels["err_f1"].endswith("max |f1 - 0.6| [m]")
    assert labels["err_KE"].endswith("max |KE/KE(0) - 1| [-]")


def test_a_chains_signals_carry_their_units_and_one_legend():
    class Recorded:  # what an engine's run gives: time and the signals by name
        time = np.linspace(0.0, 1.0, 5)

        def __getitem__(self, name):
            return np.zeros(5)

    runs = {"fmpy": Recorded(), "libcosim": Recorded()}
    fig = plots.chain_figure(runs, ["plant.u1", "controller.torque"], "chain",
                             units={"plant.u1": "rad/s", "controller.torque": "N.m"})
    assert [ax.get_ylabel() for ax in fig.axes] == ["plant.u1 [rad/s]",
                                                    "controller.torque [N.m]"]
    assert len(fig.legends) == 1 and not any(ax.get_legend() for ax in fig.axes)
    plots.plt.close(fig)


# -- told apart: coinciding runs, each run's settings, energies, paths ----------------------

SETTINGS = {"none": {"method": "none", "integrator": "kutta_merson", "rtol": 1e-8},
            "baumgarte": {"method": "baumgarte", "integrator": "kutta_merson", "rtol": 1e-8},
            "reimpose": {"method": "reimpose", "integrator": "DOP853", "rtol": 1e-10}}


def test_runs_that_coincide_are_named_and_drawn_apart():
    base = runs()
    shifted = base["none"].copy()
    shifted["V2"] *= 1 + 1e-9   # close, but not the same run
    three = {"none": base["none"], "baumgarte": base["none"].copy(),
             "reimpose": base["reimpose"], "nearly": shifted}
    assert plots.coinciding(three) == {"baumgarte": "none"}
    labels = plots.variant_labels(three, SETTINGS)
    assert labels["none"] == "none (none, kutta_merson, rtol 1e-8)"
    assert labels["baumgarte"] == "baumgarte (baumgarte, kutta_merson, rtol 1e-8) = none"
    assert labels["reimpose"] == "reimpose (reimpose, DOP853, rtol 1e-10)"
    assert labels["nearly"] == "nearly"   # no settings known: the name alone
    fig = plots.violation_figure(plots.labelled(three, SETTINGS), ["V2", "V3"], UNITS, "demo")
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels["baumgarte"] in legend and labels["reimpose"] in legend
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    twin, first = lines[labels["baumgarte"]], lines[labels["none"]]
    assert twin.get_linestyle() != first.get_linestyle() and twin.get_marker() == "o"
    assert first.get_marker() in ("None", "", None)
    plots.plt.close(fig)


def test_energies_are_found_by_their_unit():
    assert plots.energy_outputs(runs(), UNITS) == ["KE"]


def test_a_path_is_y_against_x_at_equal_scales_with_its_start_and_end():
    t = np.linspace(0.0, 1.0, 11)
    circle = result(x=np.cos(np.pi * t), y=np.sin(np.pi * t))
    fig = plots.path_figure({"drive": circle}, [("x", "y")], {"x": "m", "y": "m"}, "track")
    ax = visible_axes(fig)[0]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    assert ax.get_aspect() == 1.0   # "equal"
    drawn = [line for line in ax.get_lines() if line.get_label() == "drive"][0]
    assert np.array_equal(drawn.get_xdata(), circle["x"])
    assert np.array_equal(drawn.get_ydata(), circle["y"])
    ends = [(line.get_marker(), line.get_xdata()[0]) for line in ax.get_lines()
            if line.get_label().startswith("_")]
    assert ("o", 1.0) in ends and ("x", -1.0) in ends   # start at (1, 0), end at (-1, 0)
    assert_one_legend(fig)
    plots.plt.close(fig)


def test_a_studys_baumgarte_without_gains_is_said_to_be_none():
    from cvfmu.scenes.study import same_as_another

    gains = {"alpha2": 0.0, "beta2": 0.0, "alpha3": 0.0, "beta3": 0.0}
    assert same_as_another({"method": "baumgarte"}, gains) == "zero gains = none"
    assert same_as_another({"method": "baumgarte", "alpha3": 5.0}, gains) is None
    assert same_as_another({"method": "none"}, gains) is None
    rows = study_rows()
    for r in rows:
        if r["method"] == "none":   # drawn as if it were a zero-gain Baumgarte
            r.update(method="baumgarte", note="zero gains = none")
    fig = study_figure.work_precision_figure(rows, "demo")
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "baumgarte / DOP853 (zero gains = none)" in legend
    assert "reimpose / DOP853" in legend
    plots.plt.close(fig)


TWINS = """
fmu = "{fmu}"
stop_time = 0.5
step = 0.1
outputs = ["q1", "u1", "KE", "V2", "V3"]
[[variants]]
name = "none"
parameters = {{ method = "none" }}
[[variants]]
name = "baumgarte"
parameters = {{ method = "baumgarte" }}
checks = [{{ output = "max_abs_V", max = 1e-30 }}]
[[variants]]
name = "reimpose"
parameters = {{ method = "reimpose", integrator = "DOP853", rtol = 1e-10 }}
"""


@pytest.mark.integration
def test_a_scenes_figures_tell_twins_apart_and_draw_the_energy(fmus, tmp_path, monkeypatch,
                                                               capsys):
    """Baumgarte with the FMU's zero gains runs as none does: its legend says so; the energy
    is drawn though no [[plots]] asks; a missed check is not called ok."""
    from cvfmu.cli import main

    path = tmp_path / "twins.toml"
    path.write_text(TWINS.format(fmu=fmus["FourBar"]))
    legends = {}
    save = plots.save

    def keep_legend(fig, where):
        legends[where.name] = [t.get_text() for t in fig.legends[0].get_texts()]
        save(fig, where)

    monkeypatch.setattr(plots, "save", keep_legend)
    assert main(["run", str(path), "--results", str(tmp_path / "results")]) == 1
    assert legends["violation.png"] == [
        "none (none, kutta_merson, rtol 1e-8)",
        "baumgarte (baumgarte, kutta_merson, rtol 1e-8) = none",
        "reimpose (reimpose, DOP853, rtol 1e-10)"]
    assert "energy.png" in legends
    err = capsys.readouterr().err
    assert "twins/baumgarte: ran to the end; check failed: max_abs_V" in err
    assert "ok; check failed" not in err


@pytest.mark.integration
def test_a_path_plot_needs_x_and_y_of_recorded_outputs(fmus, tmp_path):
    from cvfmu.errors import ScenarioError
    from cvfmu.scenes import scenario

    path = tmp_path / "paths.toml"
    path.write_text(f'fmu = "{fmus["Tricycle"]}"\nstop_time = 1.0\nstep = 0.1\n'
                    'outputs = ["u1", "x", "y"]\n'
                    '[[plots]]\nname = "half"\nx = ["x"]\n'
                    '[[plots]]\nname = "typo"\nx = ["x"]\ny = ["why"]\n'
                    '[[plots]]\nname = "track"\nx = ["x"]\ny = ["y"]\n')
    with pytest.raises(ScenarioError) as refused:
        scenario.load(path)
    problems = refused.value.problems
    assert any("plots[0]: a path needs `x` and `y` naming as many outputs each" in p
               for p in problems), problems
    assert any("plots 'typo'" in p and "'why'" in p for p in problems), problems
    assert len(problems) == 2   # the good path is not a problem
