"""Independent closed-form reference for the rolling thin uniform disk.

This module is a test oracle: it does not import the package under test.

Conventions
-----------
* N inertial, N.z up, gravity ``-g N.z``.
* Yaw ``q1`` about N.z (frame Y), lean ``q2`` about Y.x (frame L), spin ``q3``
  about L.y (body frame R).  Disk axis = L.y.
* Geometric contact point C = (x, y, 0); centre P = C + r L.z
  (``q2 = 0`` upright).  With ``L.z = -sin q2 Y.y + cos q2 N.z`` a positive
  ``q2`` tilts the top of the disk toward ``-Y.y``.
* q = (q1, q2, q3, x, y), u = q' (all five).
* Inertia: axial ``m r^2/2``, diametral ``m r^2/4``.
* Rolling without slip (material point at C at rest).  Since
  ``v_P = x' N.x + y' N.y + r (w_L x L.z)`` with ``w_L = q1' N.z + q2' Y.x``,
  the no-slip condition reduces to ``x' N.x + y' N.y - r q3' L.x = 0`` with
  ``L.x = Y.x``, i.e.

      x' = r q3' cos q1 ,   y' = r q3' sin q1 .

Steady turning (q2 = theta, q1' = Omega, q3' = s, all constant)
---------------------------------------------------------------
In L:  N.z = sin(theta) L.y + cos(theta) L.z, so
``w = (s + Omega sin theta) L.y + Omega cos theta L.z``.
Let ``w_a = s + Omega sin(theta)`` (total axial spin).

* No slip: ``v_P = r w_a L.x``; P runs on a horizontal circle at rate Omega.
* Newton:  ``m a_P = F - m g N.z`` with ``a_P = r Omega w_a Y.y``.
* Euler about P: ``dH/dt = Omega N.z x H``,
  ``H = (m r^2/2) w_a L.y + (m r^2/4) Omega cos(theta) L.z``, torque
  ``(-r L.z) x F``.  The L.x component gives

      -(3/2) Omega w_a cos(theta) + (1/4) Omega^2 sin(theta) cos(theta)
            = (g/r) sin(theta)

  which is LINEAR in the spin (a direct formula, no quadratic):

      s = -(5/6) Omega sin(theta) - (2 g / (3 r Omega)) tan(theta)

  (equivalently  w_a = s + Omega sin(theta)
   = sin(theta) (Omega^2 cos(theta)/4 - g/r) / ((3/2) Omega cos(theta))).
  Requires Omega != 0 and cos(theta) != 0; for theta = 0 it gives s = 0.

Circles (centre O of both circles on the vertical axis through
``O = C + (r s/Omega) Y.y``):

* contact point C: signed radius  rho_C = r s / Omega
  = -(5/6) r sin(theta) - (2 g / (3 Omega^2)) tan(theta)  (sign = -sign(theta),
  independent of the sign of Omega),
  radius  R_C = |r s / Omega|, speed |r s|;
* centre P:       signed radius  rho_P = r s / Omega + r sin(theta)
  (= r w_a / Omega), radius  R_P = |r w_a / Omega|, speed |r w_a|.
  (Since s/Omega and sin(theta) have opposite signs, R_P = R_C - r|sin theta|:
  the centre lies inside the contact circle -- the disk leans into the turn.)

Start state (q1 = q3 = x = y = 0):
``u = (Omega, 0, s, r s, 0)``, i.e. ``x'(0) = r s``, ``y'(0) = 0``.

Direction check: theta > 0 leans the top toward -Y.y; the centre of the turn
O = C + (r s/Omega) Y.y lies on the -Y.y side because s/Omega < 0 for
theta > 0.  The disk turns toward its lean.

Stability: the steady turn is an exact equilibrium of the reduced dynamics,
but it is not always linearly stable.  theta=0.3, Omega=2 (r=0.5, g=9.81) is
stable (eigenvalues +-0.172 i); theta=-0.2, Omega=-1.5 is UNSTABLE (real
eigenvalue +2.25 1/s), so a long integration drifts off it from round-off.
"""

import math

import numpy as np


def steady_spin(theta, Omega, r, g):
    """Spin rate q3' = s giving a steady turn (direct, linear formula)."""
    return -(5.0 / 6.0) * Omega * math.sin(theta) - 2.0 * g * math.tan(theta) / (3.0 * r * Omega)


def steady_turn(theta, Omega, r, g):
    """Start state of the steady turn at t = 0 (q1 = q3 = x = y = 0).

    Returns dict with q1..q3, x, y, u1..u5 plus informational keys
    ``s``, ``R_C``, ``R_P`` (radii of circles of contact point and centre),
    ``rho_C``, ``rho_P`` (signed radii along Y.y, see module docstring).
    """
    s = steady_spin(theta, Omega, r, g)
    rho_C = r * s / Omega
    rho_P = rho_C + r * math.sin(theta)
    return {
        "q1": 0.0, "q2": float(theta), "q3": 0.0, "x": 0.0, "y": 0.0,
        "u1": float(Omega), "u2": 0.0, "u3": s, "u4": r * s, "u5": 0.0,
        "s": s, "rho_C": rho_C, "rho_P": rho_P,
        "R_C": abs(rho_C), "R_P": abs(rho_P),
    }


def _centre_velocity(q, u, r):
    q1, q2 = q[0], q[1]
    u1, u2 = u[0], u[1]
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    # P = (x, y, 0) + r (-s2 Y.y + c2 N.z),  Y.y = (-s1, c1, 0)
    # d/dt: r[-c2 u2 Y.y - s2 u1 (-Y.x) - s2 u2 N.z], Y.x = (c1, s1, 0)
    vx = u[3] + r * (c2 * u2 * s1 + s2 * u1 * c1)
    vy = u[4] + r * (-c2 * u2 * c1 + s2 * u1 * s1)
    vz = -r * s2 * u2
    return np.array([vx, vy, vz])


def energy(q, u, m, r, g):
    """Kinetic + potential energy (m g r cos q2); valid for any q, u."""
    q2 = q[1]
    u1, u2, u3 = u[0], u[1], u[2]
    vP = _centre_velocity(q, u, r)
    # angular velocity in L components: w = u2 L.x + (u3 + u1 sin q2) L.y + u1 cos q2 L.z
    wx, wy, wz = u2, u3 + u1 * math.sin(q2), u1 * math.cos(q2)
    Ia, Id = m * r * r / 2.0, m * r * r / 4.0
    T = 0.5 * m * vP.dot(vP) + 0.5 * (Id * wx * wx + Ia * wy * wy + Id * wz * wz)
    return T + m * g * r * math.cos(q2)


def _build_eom():
    """Kane's equations (sympy.physics.mechanics) for the disk, lambdified."""
    import sympy as sm
    import sympy.physics.mechanics as me

    q1, q2, q3, x, y = me.dynamicsymbols("q1 q2 q3 x y")
    u1, u2, u3, u4, u5 = me.dynamicsymbols("u1 u2 u3 u4 u5")
    m, r, g = sm.symbols("m r g", positive=True)
    N = me.ReferenceFrame("N")
    Y = N.orientnew("Y", "Axis", [q1, N.z])
    L = Y.orientnew("L", "Axis", [q2, Y.x])
    R = L.orientnew("R", "Axis", [q3, L.y])
    R.set_ang_vel(N, u1 * N.z + u2 * Y.x + u3 * L.y)
    L.set_ang_vel(N, u1 * N.z + u2 * Y.x)
    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", x * N.x + y * N.y)
    P = C.locatenew("P", r * L.z)
    P.set_vel(N, u4 * N.x + u5 * N.y + r * L.ang_vel_in(N).cross(L.z))
    # material point at C
    vC = P.vel(N) + R.ang_vel_in(N).cross(-r * L.z)
    nh = [vC.dot(N.x), vC.dot(N.y)]
    kd = [q1.diff() - u1, q2.diff() - u2, q3.diff() - u3, x.diff() - u4, y.diff() - u5]
    I = me.inertia(L, m * r**2 / 4, m * r**2 / 2, m * r**2 / 4)
    disk = me.RigidBody("disk", P, R, m, (I, P))
    KM = me.KanesMethod(N, q_ind=[q1, q2, q3, x, y], u_ind=[u1, u2, u3],
                        u_dependent=[u4, u5], kd_eqs=kd, velocity_constraints=nh)
    KM.kanes_equations([disk], [(P, -m * g * N.z)])
    qs = [q1, q2, q3, x, y]
    us = [u1, u2, u3, u4, u5]
    # full mass matrix / forcing of [q', u'] (includes the constraint rows)
    MM = KM.mass_matrix_full
    FF = KM.forcing_full
    f_M = sm.lambdify((qs, us, m, r, g), MM, "numpy")
    f_F = sm.lambdify((qs, us, m, r, g), FF, "numpy")

    def rhs(t, z, mv, rv, gv):
        qv, uv = z[:5], z[5:]
        Mn = np.asarray(f_M(qv, uv, mv, rv, gv), dtype=float)
        Fn = np.asarray(f_F(qv, uv, mv, rv, gv), dtype=float).ravel()
        return np.linalg.solve(Mn, Fn)

    return rhs


def _reduced_eigs(rhs, z0, m, r, g):
    """Eigenvalues of the linearised (q2, u1, u2, u3) dynamics about the turn."""
    idx = [1, 5, 6, 7]

    def f(w):
        z = z0.copy()
        z[idx] = w
        z[8], z[9] = r * z[7] * np.cos(z[0]), r * z[7] * np.sin(z[0])
        return rhs(0.0, z, m, r, g)[idx]

    w0, h = z0[idx], 1e-6
    J = np.column_stack([(f(w0 + h * e) - f(w0 - h * e)) / (2 * h) for e in np.eye(4)])
    return np.linalg.eigvals(J)


def _self_test():
    """Integrate Kane's EOM from the steady start.

    For a linearly stable steady turn the lean must stay at theta within 1e-9
    for 20 s.  A linearly UNSTABLE steady turn (real eigenvalue lam > 0, e.g.
    theta=-0.2, Omega=-1.5, which is too slow) cannot stay there numerically:
    round-off grows like exp(lam t).  For those the lean is checked only up to
    T_ok = ln(1e-9 / 1e-15) / lam (capped at 20 s); energy is checked for 20 s
    in all cases.
    """
    from scipy.integrate import solve_ivp

    rhs = _build_eom()
    m, r, g, T = 1.0, 0.5, 9.81, 20.0
    ok = True
    for theta, Omega in [(0.3, 2.0), (-0.2, -1.5), (-0.2, 4.0), (0.3, -2.0)]:
        st = steady_turn(theta, Omega, r, g)
        z0 = np.array([st[k] for k in ("q1", "q2", "q3", "x", "y", "u1", "u2", "u3", "u4", "u5")])
        acc0 = rhs(0.0, z0, m, r, g)  # steady start must give q2'' = 0
        lam = float(np.max(_reduced_eigs(rhs, z0, m, r, g).real))
        stable = lam < 1e-4
        T_ok = T if stable else min(T, math.log(1e6) / lam)
        sol = solve_ivp(rhs, (0.0, T), z0, args=(m, r, g), method="DOP853",
                        rtol=1e-12, atol=1e-12, dense_output=True)
        ts = np.linspace(0.0, T, 4001)
        Z = sol.sol(ts)
        w = ts <= T_ok
        dev = np.max(np.abs(Z[1, w] - theta))
        dev_all = np.max(np.abs(Z[1] - theta))
        E = np.array([energy(Z[:5, i], Z[5:, i], m, r, g) for i in range(ts.size)])
        dE = np.max(np.abs(E - E[0]))
        # contact point radius about predicted centre O = C0 + rho_C Y.y(0), Y.y(0) = N.y
        dR = np.max(np.abs(np.hypot(Z[3, w], Z[4, w] - st["rho_C"]) - st["R_C"]))
        print(f"theta={theta:+.2f} Omega={Omega:+.2f}: s={st['s']:+.12f} R_C={st['R_C']:.9f} "
              f"R_P={st['R_P']:.9f} x'(0)={st['u4']:+.9f} y'(0)=0 |q2''(0)|={abs(acc0[6]):.1e}")
        print(f"    max Re(eig)={lam:+.4f} ({'stable' if stable else 'UNSTABLE'}); "
              f"max|q2-theta| over [0,{T_ok:.2f}] s = {dev:.3e} (over 20 s: {dev_all:.3e}); "
              f"max|dE| 20 s = {dE:.3e}; max|R_C err| = {dR:.3e}")
        ok &= abs(acc0[6]) < 1e-12 and dev < 1e-9 and dE < 1e-9 and dR < 1e-8
    print("PASS" if ok else "FAIL")
    return ok


if __name__ == "__main__":
    import sys
    sys.exit(0 if _self_test() else 1)
