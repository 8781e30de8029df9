"""What a co-simulation engine costs: the four-bar + PI chain in each engine against the same
closed loop stepped directly through the library (no FMI), all measured in this one run.

    .venv/bin/cvfmu build && .venv/bin/python -m benchmarks.chain_overhead

The direct loop does what the engines do (Jacobi: the mechanism and the controller step
from the same time with the previous step's values), so both give the same numbers and the
ratio is the price of FMI, pythonfmu and the engine. CPU times are process times of this
process (the FMUs run in it); read the ratios of one run.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cvfmu.chains import ssp as chains, engines
from cvfmu.mechanisms import mechanism_class
from cvfmu.partners import SpeedController
from cvfmu.engine.simulation import Simulation, make_parameters

from benchmarks.timing import timed

SSP = Path(__file__).resolve().parent.parent / "scenarios" / "chains" / "fourbar_pi.ssp"


def direct_loop(h=0.005, stop=10.0):
    """The chain of fourbar_pi.ssp without FMI: its bindings written out."""
    cls = mechanism_class("fourbar")
    mech = cls(make_parameters(cls.Parameters, dict(lA=0.1, lB=0.4, lC=0.3, lD=0.4,
                                                    joint_damping=True, c_joint=0.01)))
    sim = Simulation(mech, method="reimpose", integrator="kutta_merson", rtol=1e-8, atol=1e-10,
                     start={"q1": 1.0, "q2": 0.5, "q3": 2.0, "u1": 0.0},
                     consistent_start=True)
    controller = SpeedController(SpeedController.Parameters(target=1.0, kp=2.0, ki=10.0))
    torque, speed, u1 = 0.0, sim.outputs()["u1"], []
    for k in range(round(stop / h)):
        sim.set_input("torque", torque)
        sim.advance_to((k + 1) * h)
        controller.input_values["speed"] = speed
        controller.step(h)
        torque, speed = controller.output_values["torque"], sim.outputs()["u1"]
        u1.append(speed)
    return np.array(u1)


def main():
    chain = chains.load(SSP)
    u1, watch = timed(direct_loop)
    direct = watch.cpu
    print(f"direct library loop: {len(u1)} steps, CPU {direct:.2f} s")
    for engine in engines.ENGINES:
        result = engines.run(chain, engine)
        gap = float(np.max(np.abs(result["fourbar.u1"] - u1)))
        print(f"{engine:9s}: CPU {result.cpu_time:.2f} s = {result.cpu_time / direct:.2f} x "
              f"direct; u1 differs from the direct loop by at most {gap:.2g}")


if __name__ == "__main__":
    main()
