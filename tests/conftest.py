"""Shared fixtures: runs that several tests read are made once per session."""
import numpy as np
import pytest

import cvfmu

EPS = np.finfo(float).eps


_RUNS = {}


def run(mechanism, t_end, **options):
    """A :func:`cvfmu.simulate` call made once per session for the same arguments."""
    key = repr((mechanism, t_end, sorted(options.items())))
    if key not in _RUNS:
        _RUNS[key] = cvfmu.simulate(mechanism, t_end, **options)
    return _RUNS[key]


@pytest.fixture(scope="session")
def fourbar_reimpose_1000():
    """The paper's four-bar, 1000 s, reimpose, Kutta-Merson, rtol 1e-8, every step."""
    return run("fourbar", 1000.0, method="reimpose", integrator="kutta_merson", rtol=1e-8)


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """The built-in FMUs built into a fresh folder, by name (FourBar, Tricycle...)."""
    from cvfmu.build import build_all

    built = build_all(tmp_path_factory.mktemp("fmus"))
    return {p.stem: p for p in built}


def run_scene(folder, name, fmus, results):
    """Run scenarios/<folder>/<name>.toml through fmpy: (summary by variant, CSV by variant)."""
    from pathlib import Path

    from cvfmu import runner, scenario

    path = Path(__file__).resolve().parent.parent / "scenarios" / folder / f"{name}.toml"
    s = scenario.load(path, next(iter(fmus.values())).parent)
    summary = runner.run(s, results, progress=False)
    csvs = {v.name: np.genfromtxt(Path(results) / s.name / f"{v.name}.csv", delimiter=",",
                                  names=True) for v in s.variants}
    return {v["variant"]: v for v in summary["variants"]}, csvs
