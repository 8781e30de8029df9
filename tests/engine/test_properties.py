"""Property-based: random mechanism parameters and random consistent states. After every
accepted step the paper's method holds the constraints at the rounding level, and (g = 0)
the imposition never raises the kinetic energy."""
import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from cvfmu.mechanisms import Beam, FourBar, Tricycle
from cvfmu.engine.rank import RANK_CUTOFF
from cvfmu.engine.simulation import Simulation
from conftest import EPS

# derandomized: CI sees the same examples every run (derandomize=False explores new ones)
# (the four-bar's assume()s keep only closable, non-degenerate linkages, about half of what is
# drawn; hypothesis once judged that too much filtering in a full run: it is the test's design)
SETTINGS = settings(max_examples=20, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def watch(sim):
    """Check every accepted step: no kinetic energy gained, and the residual at rounding
    level where G has full rank. Near a rank loss (a parallelogram's flat position, which
    hypothesis does find) the vanishing direction is left free on purpose (RANK_CUTOFF), and
    there the residual is only held to the solver's tolerance."""
    worst = {"residual": 0.0, "near_rank_loss": 0.0, "gain": 0.0}
    method = sim.method

    def check(s):
        q, u = method.split(s.t, s.y, s.w)
        G, g = s.mech.constraints(s.t, q, s.w)
        M = s.mech.mass_matrix(s.t, q, s.w)
        scale = np.max(np.abs(G), initial=1.0) * np.max(np.abs(u), initial=1.0)
        residual = np.max(np.abs(G @ u - g), initial=0.0) / scale
        sigma = np.linalg.svd(np.linalg.solve(np.linalg.cholesky(M), G.T), compute_uv=False)
        full_rank = sigma.size == 0 or sigma.min() > 10 * RANK_CUTOFF * sigma.max()
        key = "residual" if full_rank else "near_rank_loss"
        worst[key] = max(worst[key], residual)
        KE = 0.5 * u @ M @ u
        worst["gain"] = max(worst["gain"], -method.energy_change / max(KE, 1e-300))
    return worst, check


@SETTINGS
@given(lengths=st.tuples(*[st.floats(0.1, 1.0)] * 3), q1=st.floats(-math.pi, math.pi),
       q2=st.floats(-math.pi, math.pi), branch=st.booleans(), rho=st.floats(0.5, 10.0),
       u1=st.floats(-2.0, 2.0).filter(lambda x: abs(x) > 1e-3), gravity=st.booleans(),
       damping=st.booleans())
def test_fourbar_reimpose_holds_constraints_and_never_adds_energy(lengths, q1, q2, branch, rho,
                                                                  u1, gravity, damping):
    lA, lB, lC = lengths
    s3 = -(lA * math.sin(q1) + lB * math.sin(q2)) / lC
    assume(abs(s3) < 0.99)
    q3 = math.asin(s3) if branch else math.pi - math.asin(s3)
    lD = lA * math.cos(q1) + lB * math.cos(q2) + lC * math.cos(q3)
    assume(lD > 0.05)
    fb = FourBar(FourBar.Parameters(lA, lB, lC, lD, rho, gravity=gravity,
                                    joint_damping=damping))
    G = fb.constraints(0.0, np.array([q1, q2, q3]), (0.0,))[0]
    assume(abs(np.linalg.det(G[:, 1:])) > 1e-3 * lB * lC)  # C exists at the start
    sim = Simulation(fb, start={"q1": q1, "q2": q2, "q3": q3, "u1": u1})
    worst, check = watch(sim)
    sim.advance_to(0.5, on_step=check)
    assert sim.n_steps > 0
    assert worst["residual"] <= 16 * EPS
    assert worst["near_rank_loss"] <= 1e-8  # the solver's tolerance
    assert worst["gain"] <= 16 * EPS


@SETTINGS
@given(mA=st.floats(1e-3, 10.0), IA=st.floats(1e-3, 10.0), L=st.floats(0.1, 5.0),
       q4=st.floats(-1.4, 1.4), paper=st.booleans(),
       u=st.tuples(*[st.floats(-100.0, 100.0)] * 3))
def test_tricycle_reimpose_lands_on_the_constraints_from_anywhere(mA, IA, L, q4, paper, u):
    tri = Tricycle(Tricycle.Parameters(mA=mA, IA=IA, L=L, paper_c31=paper))
    sim = Simulation(tri, start=dict(zip(("u1", "u2", "u3"), u)))
    sim.set_input("q4", q4)
    worst, check = watch(sim)
    sim.advance_to(0.5, on_step=check)
    c21, c31 = tri.coefficients(sim.w)
    assert worst["residual"] <= 8 * EPS * (1 + abs(c21) + abs(c31))
    assert worst["gain"] <= 16 * EPS


@settings(max_examples=4, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(n_modes=st.integers(0, 3), EJ=st.floats(0.5, 3.0), M=st.floats(0.01, 0.1),
       D=st.floats(0.15, 0.4), alpha=st.floats(-0.3, 0.3))
def test_beam_reimpose_holds_constraints_and_never_adds_energy(n_modes, EJ, M, D, alpha):
    beam = Beam(Beam.Parameters(n_modes=n_modes, EJ=EJ, M=M, D=D, alpha=alpha))
    sim = Simulation(beam)
    worst, check = watch(sim)
    sim.advance_to(0.005, on_step=check)
    assert worst["residual"] <= 64 * EPS
    assert worst["gain"] <= 64 * EPS
