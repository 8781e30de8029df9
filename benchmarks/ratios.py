"""The ratios of issue "what accuracy costs in time", each measured in this one run.

    .venv/bin/cvfmu build && .venv/bin/python -m benchmarks.ratios

1. reimpose against none, CPU per accepted step (the paper: "no impact on run time"; aim 1.10);
2. the FMU driven by fmpy against a direct library call, 0.01 s communication step (aim 1.25);
3. the tricycle's Baumgarte (500, 5) against reimpose, in steps and CPU time;
4. the four-bar's 1000 s run at |KE/KE0 - 1| <= 1e-8 and |f1 - 0.6| <= 1e-12: the cheapest
   method and integrator, and its CPU relative to `none` at the same tolerance.

CPU times are process times of this process (the FMUs run in it). Shared machines are noisy:
read the ratios of one run, not absolute times across runs.
"""
from __future__ import annotations

import itertools
from pathlib import Path

import fmpy
import numpy as np

import cvfmu

from benchmarks.timing import repeat, timed

FMUS = Path(__file__).resolve().parent.parent / "fmus"
SCENES = {"fourbar": ("FourBar", 100.0, {}), "tricycle": ("Tricycle", 120.0,
                                                          {"paper_c31": True}),
          "beam": ("Beam", 0.5, {})}


def cpu(fn):
    """(what fn() returns, its CPU seconds)"""
    out, watch = timed(fn)
    return out, watch.cpu


def per_step_ratio():
    print("1. reimpose / none, CPU per accepted step (Kutta-Merson, rtol 1e-8; best of 3)")
    for name, (_, t_end, params) in SCENES.items():
        per_step = {}
        for method in ("none", "reimpose"):
            runs = repeat(lambda: cvfmu.simulate(name, t_end, method=method, parameters=params,
                                                 output_interval=t_end, outputs=["n_steps"]))
            per_step[method] = runs.best / runs.result.info["n_steps"]  # the same steps each
        print(f"   {name:9} none {per_step['none'] * 1e6:7.1f} us/step  reimpose "
              f"{per_step['reimpose'] * 1e6:7.1f} us/step  ratio "
              f"{per_step['reimpose'] / per_step['none']:.3f}")


def fmu_overhead():
    print("2. FMU through fmpy / direct library call, communication step 0.01 s (best of 3)")
    for name, (model, t_end, params) in SCENES.items():
        t_end = min(t_end, 20.0)
        outputs = ["u1", "n_steps"] if name != "beam" else ["x", "n_steps"]
        lib = repeat(lambda: cvfmu.simulate(name, t_end, parameters=params,
                                            output_interval=0.01, outputs=outputs)).best
        fmu = repeat(lambda: fmpy.simulate_fmu(
            str(FMUS / f"{model}.fmu"), stop_time=t_end, output_interval=0.01,
            start_values={**params, "outputs": " ".join(outputs)}, output=outputs)).best
        print(f"   {name:9} library {lib:6.2f} s  fmpy {fmu:6.2f} s  ratio {fmu / lib:.3f}")


def tricycle_baumgarte():
    print("3. tricycle, Baumgarte (500, 5) / reimpose (printed C31, Kutta-Merson, rtol = atol "
          "= 1e-10)")
    runs = {}
    for method, extra in (("reimpose", {}), ("baumgarte", {"alpha": [500.0, 5.0]})):
        r, t = cpu(lambda: cvfmu.simulate("tricycle", 120.0, method=method, rtol=1e-10,
                                          atol=1e-10, parameters={"paper_c31": True},
                                          output_interval=120.0, outputs=["V2", "n_steps"],
                                          **extra))
        runs[method] = (r.info["n_steps"], t, r["V2"][-1])
    (s_r, c_r, v_r), (s_b, c_b, v_b) = runs["reimpose"], runs["baumgarte"]
    print(f"   steps {s_b} / {s_r} = {s_b / s_r:.0f}x   CPU {c_b:.2f} / {c_r:.3f} s = "
          f"{c_b / c_r:.0f}x   V2(120): {v_b:.2e} against {v_r:.2e}")


def fourbar_cheapest():
    print("4. four-bar 1000 s, |KE/KE0 - 1| <= 1e-8 and |f1 - 0.6| <= 1e-12: who gets there")
    methods = [("reimpose+projection", "reimpose", True), ("reimpose", "reimpose", False),
               ("baumgarte", "baumgarte", False), ("none", "none", False)]
    integrators = ["kutta_merson", "DOP853", "RK45"]
    rtols = [1e-9, 1e-10, 1e-11, 1e-12]
    table = {}
    for (label, method, pp), integrator, rtol in itertools.product(methods, integrators, rtols):
        r, t = cpu(lambda: cvfmu.simulate(
            "fourbar", 1000.0, method=method, integrator=integrator, rtol=rtol, atol=rtol * 1e-2,
            project_positions=pp, alpha=0.2, output_interval=10.0,
            outputs=["KE", "f1", "n_steps"]))
        ke = float(np.max(np.abs(r["KE"] / r["KE"][0] - 1)))
        f1 = float(np.max(np.abs(r["f1"] - 0.6)))
        table[label, integrator, rtol] = (t, ke, f1)
        print(f"   {label:20} {integrator:12} rtol {rtol:.0e}: CPU {t:6.2f} s  "
              f"max|KE/KE0-1| {ke:.1e}  max|f1-0.6| {f1:.1e}"
              + ("  <- meets both" if ke <= 1e-8 and f1 <= 1e-12 else ""))
    ok = {k: v for k, v in table.items() if v[1] <= 1e-8 and v[2] <= 1e-12}
    if not ok:
        print("   no configuration meets both")
        return
    best = min(ok, key=lambda k: ok[k][0])
    none = table["none", best[1], best[2]]
    print(f"   cheapest: {best[0]} with {best[1]} at rtol {best[2]:.0e}: CPU {ok[best][0]:.2f} s,"
          f" {ok[best][0] / none[0]:.2f}x the `none` run at the same tolerance (which reaches "
          f"|KE/KE0-1| {none[1]:.1e}, |f1-0.6| {none[2]:.1e})")


if __name__ == "__main__":
    per_step_ratio()
    fmu_overhead()
    tricycle_baumgarte()
    fourbar_cheapest()
