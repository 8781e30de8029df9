"""Independent numerical reference for a planar slider-crank (test oracle).

Uses only numpy/scipy; derived by hand, not from the package under test.

Geometry (horizontal plane, no gravity, no friction)
----------------------------------------------------
Crank OB, length r, uniform rod of mass m1, angle theta:  B = r (cos theta, sin theta).
Connecting rod BP, length l, uniform rod of mass m2, unit vector e = (cos phi, sin phi)
pointing FROM B TO P:  P = B + l e = (x, 0).  Slider: point mass m3 at P.

    s(theta)  = sqrt(l^2 - r^2 sin^2 theta)
    phi       = -asin(r sin theta / l)          (cos phi = s / l > 0)
    x         = r cos theta + s
    s'        = ds/dtheta = -r^2 sin theta cos theta / s
    s''       = -(r^2 cos 2theta + s'^2) / s
    k(theta)  = dphi/dtheta = -r cos theta / s,     k' = r sin theta / s + r cos theta s' / s^2
    u(theta)  = dx/dtheta   = -r sin theta + s',    u' = -r cos theta + s''

Kinetic energy  T = 1/2 J(theta) omega^2, rod midpoint G = (B + P)/2:
    v_G / omega = (a/2, b/2),  a = u - r sin theta,  b = r cos theta
    J  = m1 r^2/3 + m2 (a^2 + b^2)/4 + m2 l^2/12 k^2 + m3 u^2
    J' = m1*0     + m2 (a a' + b b')/2 + m2 l^2/6 k k' + 2 m3 u u'
         with a' = u' - r cos theta,  b' = -r sin theta

Equation of motion (1 dof Lagrange):  J theta'' + 1/2 J' theta'^2 = T.
For T = 0: J omega^2 = J0 omega0^2, so  t(theta) = int_{theta0}^{theta} sqrt(J)/(omega0 sqrt(J0)) dtheta.

Lagrange-multiplier check, q = (theta, phi, x), open chain (rod pinned at B, slider on x):
    M = [[m1 r^2/3 + m2 r^2, c cos(theta-phi), 0],
         [c cos(theta-phi),  m2 l^2/3,         0],
         [0,                 0,                m3]],   c = m2 r l / 2
    f = [T - c sin(theta-phi) phi'^2,  c sin(theta-phi) theta'^2,  0]
    Phi = [r cos theta + l cos phi - x,  r sin theta + l sin phi]
    Phi_q = [[-r sin theta, -l sin phi, -1], [r cos theta, l cos phi, 0]]
    gamma = -(Phi_q q')_q q' = [r cos theta theta'^2 + l cos phi phi'^2,
                                r sin theta theta'^2 + l sin phi phi'^2]
    [[M, Phi_q^T], [Phi_q, 0]] [q''; lambda] = [f; gamma]
"""
import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

DEFAULTS = dict(r=0.1, l=0.4, m1=1.0, m2=2.0, m3=0.5)
THETA0, OMEGA0, T_END = 0.3, 10.0, 10.0
RTOL, ATOL = 1e-13, 1e-14
# DOP853 at rtol 1e-13 alone gives ~2e-11 rad phase error at 10 s (theta ~ 81 rad);
# capping the step (default 3 ms, ~1.9x the evaluations) brings it to ~2e-12.
MAX_STEP = 3e-3


def position(theta, r, l):
    """Closed-form (phi, x) for crank angle theta."""
    theta = np.asarray(theta, dtype=float)
    phi = -np.arcsin(r * np.sin(theta) / l)
    x = r * np.cos(theta) + np.sqrt(l**2 - (r * np.sin(theta)) ** 2)
    return phi, x


def _geom(theta, r, l):
    """s, k = dphi/dtheta, u = dx/dtheta and their theta-derivatives k', u'."""
    sn, cs = np.sin(theta), np.cos(theta)
    s = np.sqrt(l**2 - (r * sn) ** 2)
    ds = -r**2 * sn * cs / s
    dds = -(r**2 * np.cos(2 * theta) + ds**2) / s
    k = -r * cs / s
    dk = r * sn / s + r * cs * ds / s**2
    u = -r * sn + ds
    du = -r * cs + dds
    return k, dk, u, du


def rates(theta, omega, r, l):
    """(omega_rod, v) = (dphi/dt, dx/dt)."""
    k, _, u, _ = _geom(np.asarray(theta, dtype=float), r, l)
    return k * omega, u * omega


def inertia(theta, r, l, m1, m2, m3):
    """Reduced inertia J(theta) and dJ/dtheta, both closed form."""
    theta = np.asarray(theta, dtype=float)
    k, dk, u, du = _geom(theta, r, l)
    a, da = u - r * np.sin(theta), du - r * np.cos(theta)
    b, db = r * np.cos(theta), -r * np.sin(theta)
    J = m1 * r**2 / 3 + m2 * (a**2 + b**2) / 4 + m2 * l**2 / 12 * k**2 + m3 * u**2
    dJ = m2 * (a * da + b * db) / 2 + m2 * l**2 / 6 * k * dk + 2 * m3 * u * du
    return J, dJ


def kinetic_energy(theta, omega, r, l, m1, m2, m3):
    return 0.5 * inertia(theta, r, l, m1, m2, m3)[0] * np.asarray(omega) ** 2


def theta_history(t, theta0, omega0, r, l, m1, m2, m3, torque=0.0, max_step=MAX_STEP):
    """(theta(t), omega(t)) from J theta'' + J'/2 theta'^2 = T (DOP853)."""
    t = np.asarray(t, dtype=float)

    def rhs(_, y):
        J, dJ = inertia(y[0], r, l, m1, m2, m3)
        return [y[1], (torque - 0.5 * dJ * y[1] ** 2) / J]

    sol = solve_ivp(rhs, (t[0], t[-1]), [theta0, omega0], method="DOP853",
                    rtol=RTOL, atol=ATOL, max_step=max_step, dense_output=True)
    y = sol.sol(t)
    return y[0], y[1]


def theta_history_energy(t, theta0, omega0, r, l, m1, m2, m3):
    """(theta(t), omega(t)) for T = 0 from energy conservation, quad + brentq."""
    assert omega0 != 0.0
    sqJ = lambda th: np.sqrt(inertia(th, r, l, m1, m2, m3)[0])
    J0 = inertia(theta0, r, l, m1, m2, m3)[0]
    sgn, c = np.sign(omega0), 1.0 / (abs(omega0) * np.sqrt(J0))
    opts = dict(epsabs=1e-15, epsrel=1e-13, limit=200)
    P = quad(sqJ, 0.0, 2 * np.pi, **opts)[0]        # J is 2*pi periodic

    def F(th):                                       # int_0^th sqrt(J), th any real
        n = np.floor(th / (2 * np.pi))
        return n * P + quad(sqJ, 0.0, th - 2 * np.pi * n, **opts)[0]

    F0 = F(theta0)
    tau = lambda th: sgn * c * (F(th) - F0)          # time to reach th (monotone)
    grid = np.linspace(0, 2 * np.pi, 2001)
    w_max = abs(omega0) * np.sqrt(J0 / inertia(grid, r, l, m1, m2, m3)[0].min()) * 1.01
    th, out = theta0, []
    t_prev = 0.0
    for ti in np.asarray(t, dtype=float):
        if ti > t_prev:
            lo, hi = sorted((th, th + sgn * w_max * (ti - t_prev)))
            th = brentq(lambda x: tau(x) - ti, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps,
                        maxiter=200)
        out.append(th)
        t_prev = ti
    theta = np.array(out)
    omega = omega0 * np.sqrt(J0 / inertia(theta, r, l, m1, m2, m3)[0])
    return theta, omega


def x_slider_history(t, theta0, omega0, r, l, m1, m2, m3, torque=0.0, max_step=MAX_STEP):
    theta, _ = theta_history(t, theta0, omega0, r, l, m1, m2, m3, torque, max_step)
    return position(theta, r, l)[1]


def lagrange_multiplier_history(t, theta0, omega0, r, l, m1, m2, m3, torque=0.0,
                                max_step=MAX_STEP):
    """(theta(t), x(t)) from the 3-coordinate index-1 DAE (no stabilisation)."""
    t = np.asarray(t, dtype=float)
    c = m2 * r * l / 2

    def rhs(_, y):
        th, ph, _x, dth, dph, dx = y
        cd, sd = np.cos(th - ph), np.sin(th - ph)
        A = np.zeros((5, 5))
        A[:3, :3] = [[m1 * r**2 / 3 + m2 * r**2, c * cd, 0],
                     [c * cd, m2 * l**2 / 3, 0], [0, 0, m3]]
        Pq = np.array([[-r * np.sin(th), -l * np.sin(ph), -1.0],
                       [r * np.cos(th), l * np.cos(ph), 0.0]])
        A[:3, 3:], A[3:, :3] = Pq.T, Pq
        b = [torque - c * sd * dph**2, c * sd * dth**2, 0.0,
             r * np.cos(th) * dth**2 + l * np.cos(ph) * dph**2,
             r * np.sin(th) * dth**2 + l * np.sin(ph) * dph**2]
        return np.concatenate([y[3:], np.linalg.solve(A, b)[:3]])

    phi0, x0 = position(theta0, r, l)
    dphi0, dx0 = rates(theta0, omega0, r, l)
    sol = solve_ivp(rhs, (t[0], t[-1]), [theta0, phi0, x0, omega0, dphi0, dx0],
                    method="DOP853", rtol=RTOL, atol=ATOL, max_step=max_step,
                    dense_output=True)
    y = sol.sol(t)
    drift = np.hypot(r * np.cos(y[0]) + l * np.cos(y[1]) - y[2],
                     r * np.sin(y[0]) + l * np.sin(y[1]))
    lagrange_multiplier_history.last_drift = drift.max()
    return y[0], y[2]


if __name__ == "__main__":
    p = DEFAULTS
    t = np.linspace(0.0, T_END, 501)
    th_a, w_a = theta_history(t, THETA0, OMEGA0, **p)
    th_b, w_b = theta_history_energy(t, THETA0, OMEGA0, **p)
    th_c, x_c = lagrange_multiplier_history(t, THETA0, OMEGA0, **p)
    x_a = x_slider_history(t, THETA0, OMEGA0, **p)
    E = kinetic_energy(th_a, w_a, **p)
    # sanity: J matches the rod-midpoint formula written in theta', phi'
    phi, _ = position(th_a, p["r"], p["l"])
    wr, v = rates(th_a, w_a, p["r"], p["l"])
    vG2 = (p["r"] * w_a) ** 2 + (p["l"] / 2 * wr) ** 2 + p["r"] * p["l"] * w_a * wr * np.cos(th_a - phi)
    E2 = 0.5 * (p["m1"] * p["r"]**2 / 3 * w_a**2 + p["m2"] * vG2
                + p["m2"] * p["l"]**2 / 12 * wr**2 + p["m3"] * v**2)
    h = 1e-6
    dJ_fd = (inertia(th_a + h, **p)[0] - inertia(th_a - h, **p)[0]) / (2 * h)
    d_ab = np.abs(th_a - th_b).max()
    print(f"theta(10 s) = {th_a[-1]:.15f} rad,  x(10 s) = {x_a[-1]:.15f} m")
    print(f"max |theta_ODE - theta_energy|      = {d_ab:.3e} rad")
    print(f"max |omega_ODE - omega_energy|      = {np.abs(w_a - w_b).max():.3e} rad/s")
    print(f"max |theta_ODE - theta_multiplier|  = {np.abs(th_a - th_c).max():.3e} rad")
    print(f"max |x_ODE - x_multiplier|          = {np.abs(x_a - x_c).max():.3e} m")
    print(f"multiplier constraint drift (max)   = {lagrange_multiplier_history.last_drift:.3e} m")
    print(f"max rel energy drift (ODE)          = {np.abs(E / E[0] - 1).max():.3e}")
    print(f"max |E(J) - E(v_G form)|            = {np.abs(E - E2).max():.3e} J")
    print(f"max |J' - central FD|               = {np.abs(inertia(th_a, **p)[1] - dJ_fd).max():.3e}")
    assert d_ab < 1e-11, d_ab
