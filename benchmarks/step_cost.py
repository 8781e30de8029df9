"""Per-step cost breakdown of each mechanism: right-hand side, projection, integrator
bookkeeping, FMU call overhead, as times per accepted step and ratios measured in one run.

    .venv/bin/python -m benchmarks.step_cost [--repeat N]

Machines here are shared and noisy: compare the ratios printed by one run, not absolute
times across runs.
"""
from __future__ import annotations

import argparse

import cvfmu
from cvfmu.mechanisms import mechanism_class
from cvfmu.engine.simulation import Simulation

from benchmarks.timing import repeat

SCENES = {"fourbar": dict(t_end=200.0), "tricycle": dict(t_end=120.0),
          "beam": dict(t_end=1.0, parameters={"n_modes": 6})}


def best_of(fn, times):
    """The least wall time of ``times`` calls (the ratios of one run are read)."""
    return repeat(fn, times).best_wall


def breakdown(name, repeat, t_end, parameters=None):
    cls = mechanism_class(name)
    mech = cls(cls.Parameters(**(parameters or {})))
    sim = Simulation(mech, method="reimpose")
    sim.advance_to(min(t_end, 1e-2 if name == "beam" else 1.0))  # a state in the motion
    t, y = sim.t, sim.y.copy()
    n = 300
    rhs = best_of(lambda: [sim.method.rhs(t, y, sim.w) for _ in range(n)], repeat) / n
    hook = best_of(lambda: [sim.method.post_step(t, y, sim.w) for _ in range(n)], repeat) / n
    diag = best_of(lambda: [sim._post_step(t, y) for _ in range(n)], repeat) / n - hook
    runs = {}
    for method in ("none", "reimpose"):
        runs[method] = best_of(lambda: cvfmu.simulate(name, t_end, method=method,
                                                      parameters=parameters,
                                                      output_interval=t_end,
                                                      outputs=["n_steps"]), repeat)
    r = cvfmu.simulate(name, t_end, method="reimpose", parameters=parameters,
                       output_interval=t_end, outputs=["n_steps", "n_rhs"])
    steps, nrhs = r.info["n_steps"], r.info["n_rhs"]
    per_step = runs["reimpose"] / steps
    bookkeeping = per_step - (nrhs / steps) * rhs - hook
    return {"mechanism": name, "steps": steps, "rhs_per_step": nrhs / steps,
            "rhs_us": rhs * 1e6, "projection_us": hook * 1e6, "diagnostics_us": diag * 1e6,
            "bookkeeping_us": bookkeeping * 1e6, "step_us": per_step * 1e6,
            "reimpose_over_none": runs["reimpose"] / runs["none"]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    print(f"{'mechanism':10} {'steps':>7} {'RHS/step':>8} {'RHS us':>8} {'proj us':>8} "
          f"{'diag us':>8} {'rest us':>8} {'step us':>8} {'reimpose/none':>14}")
    for name, scene in SCENES.items():
        b = breakdown(name, args.repeat, **scene)
        print(f"{b['mechanism']:10} {b['steps']:7d} {b['rhs_per_step']:8.2f} {b['rhs_us']:8.1f} "
              f"{b['projection_us']:8.1f} {b['diagnostics_us']:8.1f} {b['bookkeeping_us']:8.1f} "
              f"{b['step_us']:8.1f} {b['reimpose_over_none']:14.3f}")


if __name__ == "__main__":
    main()
