"""An independent reference for Andrews' squeezing mechanism at t = 0.03 s, tighter than the
test set's, and the test set's own published values.

Written from the printed problem (../shared/benchmarks/andrews.md) with numpy only, not through
sympy or cvfmu: every constraint is a sum of terms c * cos(a . q) or c * sin(a . q) plus a
constant, so its Jacobian and the velocity-squared term of its second derivative follow term by
term. The index-1 form [[M, G^T], [G, 0]] [q''; lambda] = [f; -(d/dt G) q'] is integrated with
scipy's DOP853 at rtol 1e-13. Against scipy's Radau at the same tolerance (25 s, so not in the
tests) it agreed to 6.0e-14 rad in q and 4.2e-11 rad/s in q'; against the test set's values to
1.43e-9 in q (their stated accuracy: about 1.5e-9), so the test set is the looser of the two.
"""
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp

P = dict(m1=0.04325, m2=0.00365, m3=0.02373, m4=0.00706, m5=0.07050, m6=0.00706, m7=0.05498,
         I1=2.194e-6, I2=4.410e-7, I3=5.255e-6, I4=5.667e-7, I5=1.169e-5, I6=5.667e-7,
         I7=1.912e-5, xa=-0.06934, ya=-0.00227, xb=-0.03635, yb=0.03273, xc=0.014, yc=0.072,
         d=28e-3, da=115e-4, e=2e-2, ea=1421e-5, rr=7e-3, ra=92e-5, l0=7785e-5, ss=35e-3,
         sa=1874e-5, sb=1043e-5, sc=18e-3, sd=2e-2, ta=2308e-5, tb=916e-5, u=4e-2,
         ua=1228e-5, ub=449e-5, zf=2e-2, zt=4e-2, fa=1421e-5, c0=4530.0, mom=33e-3)

Q0 = np.array([-0.0617138900142764496358948458001, 0.0, 0.455279819163070380255912382449,
               0.222668390165885884674473185609, 0.487364979543842550225598953530,
               -0.222668390165885884674473185609, 1.23054744454982119249735015568])
T_END = 0.03

#: the test set's reference at 0.03 s (PSIDE, rtol = atol = 1e-14): q, then q'
TEST_SET_Q = np.array([0.1581077119629904e+2, -0.1575637105984298e+2, 0.4082224013073101e-1,
                       -0.5347301163226948e+0, 0.5244099658805304e+0, 0.5347301163226948e+0,
                       0.1048080741042263e+1])
TEST_SET_V = np.array([0.1139920302151208e+4, -0.1424379294994111e+4, 0.1103291221937134e+2,
                       0.1929337464421385e+2, 0.5735699284790808e+0, -0.1929337464421385e+2,
                       0.3231791658026955e+0])
#: its stated accuracy: positions to about 1.5e-9 absolute, speeds to 7 digits
TEST_SET_Q_ACCURACY = 1.5e-9


def _terms():
    """Each constraint as (constant, [(coefficient, 'cos' or 'sin', a)]) with a . q the angle."""
    p = P
    e = np.eye(7)
    be, Th, ga, Ph, de, Om, ep = e
    crank_x = [(p["rr"], "cos", be), (-p["d"], "cos", be + Th)]
    crank_y = [(p["rr"], "sin", be), (-p["d"], "sin", be + Th)]
    return [(-p["xb"], crank_x + [(-p["ss"], "sin", ga)]),
            (-p["yb"], crank_y + [(p["ss"], "cos", ga)]),
            (-p["xa"], crank_x + [(-p["e"], "sin", Ph + de), (-p["zt"], "cos", de)]),
            (-p["ya"], crank_y + [(p["e"], "cos", Ph + de), (-p["zt"], "sin", de)]),
            (-p["xa"], crank_x + [(-p["zf"], "cos", Om + ep), (-p["u"], "sin", ep)]),
            (-p["ya"], crank_y + [(-p["zf"], "sin", Om + ep), (p["u"], "cos", ep)])]


TERMS = _terms()


def closure(q):
    return np.array([c + sum(k * (np.cos(a @ q) if f == "cos" else np.sin(a @ q))
                             for k, f, a in terms) for c, terms in TERMS])


def jacobian_and_curvature(q, v):
    """G = dg/dq and (d/dt G) v, the part of g'' quadratic in the speeds."""
    G, curvature = np.zeros((6, 7)), np.zeros(6)
    for i, (_, terms) in enumerate(TERMS):
        for k, f, a in terms:
            s, c = np.sin(a @ q), np.cos(a @ q)
            rate = a @ v
            if f == "cos":   # d/dt cos = -sin * rate; second derivative -cos * rate^2
                G[i] -= k * s * a
                curvature[i] -= k * c * rate**2
            else:
                G[i] += k * c * a
                curvature[i] -= k * s * rate**2
    return G, curvature


def mass_and_forces(q, v):
    p = P
    be, Th, ga, Ph, de, Om, ep = q
    dbe, dTh, dga, dPh, dde, dOm, dep = v
    M = np.zeros((7, 7))
    M[0, 0] = (p["m1"] * p["ra"]**2 + p["m2"] * (p["rr"]**2 - 2 * p["da"] * p["rr"] * np.cos(Th)
                                                + p["da"]**2) + p["I1"] + p["I2"])
    M[1, 0] = M[0, 1] = p["m2"] * (p["da"]**2 - p["da"] * p["rr"] * np.cos(Th)) + p["I2"]
    M[1, 1] = p["m2"] * p["da"]**2 + p["I2"]
    M[2, 2] = p["m3"] * (p["sa"]**2 + p["sb"]**2) + p["I3"]
    h = p["e"] - p["ea"]
    M[3, 3] = p["m4"] * h**2 + p["I4"]
    M[4, 3] = M[3, 4] = p["m4"] * (h**2 + p["zt"] * h * np.sin(Ph)) + p["I4"]
    M[4, 4] = (p["m4"] * (p["zt"]**2 + 2 * p["zt"] * h * np.sin(Ph) + h**2)
               + p["m5"] * (p["ta"]**2 + p["tb"]**2) + p["I4"] + p["I5"])
    z = p["zf"] - p["fa"]
    M[5, 5] = p["m6"] * z**2 + p["I6"]
    M[6, 5] = M[5, 6] = p["m6"] * (z**2 - p["u"] * z * np.sin(Om)) + p["I6"]
    M[6, 6] = (p["m6"] * (z**2 - 2 * p["u"] * z * np.sin(Om) + p["u"]**2)
               + p["m7"] * (p["ua"]**2 + p["ub"]**2) + p["I6"] + p["I7"])
    xd = p["sd"] * np.cos(ga) + p["sc"] * np.sin(ga) + p["xb"]
    yd = p["sd"] * np.sin(ga) - p["sc"] * np.cos(ga) + p["yb"]
    L = np.hypot(xd - p["xc"], yd - p["yc"])
    F = -p["c0"] * (L - p["l0"]) / L
    Fx, Fy = F * (xd - p["xc"]), F * (yd - p["yc"])
    f = np.array([
        p["mom"] - p["m2"] * p["da"] * p["rr"] * dTh * (dTh + 2 * dbe) * np.sin(Th),
        p["m2"] * p["da"] * p["rr"] * dbe**2 * np.sin(Th),
        Fx * (p["sc"] * np.cos(ga) - p["sd"] * np.sin(ga))
        + Fy * (p["sd"] * np.cos(ga) + p["sc"] * np.sin(ga)),
        p["m4"] * p["zt"] * h * dde**2 * np.cos(Ph),
        -p["m4"] * p["zt"] * h * dPh * (dPh + 2 * dde) * np.cos(Ph),
        -p["m6"] * p["u"] * z * dep**2 * np.cos(Om),
        p["m6"] * p["u"] * z * dOm * (dOm + 2 * dep) * np.cos(Om)])
    return M, f


def _rhs(t, y):
    q, v = y[:7], y[7:]
    M, f = mass_and_forces(q, v)
    G, curvature = jacobian_and_curvature(q, v)
    K = np.block([[M, G.T], [G, np.zeros((6, 6))]])
    a = np.linalg.solve(K, np.concatenate([f, -curvature]))[:7]
    return np.concatenate([v, a])


@lru_cache(maxsize=None)
def reference(method: str = "DOP853"):
    """(q, q') at 0.03 s by scipy's `method` at rtol 1e-13 from the test set's start."""
    sol = solve_ivp(_rhs, (0.0, T_END), np.concatenate([Q0, np.zeros(7)]), method=method,
                    rtol=1e-13, atol=1e-15)
    assert sol.success, sol.message
    return sol.y[:7, -1], sol.y[7:, -1]
