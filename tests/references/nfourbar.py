"""IFToMM A02 on its parallelogram branch, reduced by hand, independent of cvfmu.

On the branch every crank turns alike (angle a from +x) and every coupler translates with the
crank tips, so with N + 1 cranks (m L^2 / 3 about the pin) and N couplers (mass m, speed L a')

    T = 1/2 J a'^2,   J = (N + 1) m L^2 / 3 + N m L^2,
    V = c sin a,      c = (N + 1) m g L / 2 + N m g L,

and Lagrange's equation is J a'' = -c cos a. The start of the benchmark: a = pi/2, a' = -1.
The tip B0 of the first crank is at L (cos a, sin a).
"""
import numpy as np
from scipy.integrate import solve_ivp


def b0_history(t, N, m=1.0, L=1.0, g=9.81):
    """(xB0, yB0, vxB0, vyB0) at the times t (sorted, from 0)."""
    J = (N + 1) * m * L**2 / 3 + N * m * L**2
    c = (N + 1) * m * g * L / 2 + N * m * g * L
    sol = solve_ivp(lambda _, s: [s[1], -c / J * np.cos(s[0])], (0.0, float(t[-1])),
                    [np.pi / 2, -1.0], method="DOP853", rtol=1e-13, atol=1e-14, t_eval=t)
    a, w = sol.y
    return L * np.cos(a), L * np.sin(a), -L * np.sin(a) * w, L * np.cos(a) * w
