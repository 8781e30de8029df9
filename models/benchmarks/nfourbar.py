"""IFToMM A02, the N four-bar mechanism: N + 1 vertical cranks (1 m, 1 kg uniform rods) pinned
to the ground at x = 0, 1, ..., N and N horizontal couplers (the same rods) joining the tips of
neighbouring cranks; gravity 9.81 m/s2 along -y. One degree of freedom; wherever the cranks are
horizontal the mechanism is flat and the constraint Jacobian loses N ranks at once.

Explicit equations: crank i turns about its pin (angle a_i from +x), coupler j is a free body
(centre x_j, y_j, angle p_j); each coupler's ends are pinned to the tips of cranks j and j + 1
(four holonomic constraints per coupler). `nfourbar(N)` makes the model for any N; the file's
`model` is the benchmark's N = 40.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Model, Output, Parameter

N_DEFAULT = 40


def nfourbar(N: int = N_DEFAULT) -> Model:
    m, L, g = sm.symbols("m L g", positive=True)
    a = me.dynamicsymbols(f"a0:{N + 1}")                  # crank angles
    w = me.dynamicsymbols(f"w0:{N + 1}")                  # crank rates
    x, y, p = (me.dynamicsymbols(f"{s}0:{N}") for s in ("x", "y", "p"))  # couplers
    vx, vy, wp = (me.dynamicsymbols(f"{s}0:{N}") for s in ("vx", "vy", "wp"))
    q = list(a) + [c for j in range(N) for c in (x[j], y[j], p[j])]
    u = list(w) + [c for j in range(N) for c in (vx[j], vy[j], wp[j])]
    crank_inertia = m * L**2 / 3                          # about its pin
    masses = [crank_inertia] * (N + 1) + [m, m, m * L**2 / 12] * N
    forces = [-m * g * L / 2 * sm.cos(ai) for ai in a] + [0, -m * g, 0] * N
    tip = [(i * L + L * sm.cos(a[i]), L * sm.sin(a[i])) for i in range(N + 1)]
    holonomic = []
    for j in range(N):  # the coupler's ends at the tips of cranks j and j + 1
        for side, i in ((-1, j), (1, j + 1)):
            holonomic += [x[j] + side * L / 2 * sm.cos(p[j]) - tip[i][0],
                          y[j] + side * L / 2 * sm.sin(p[j]) - tip[i][1]]
    start = {ai: sm.pi / 2 for ai in a}                   # cranks vertical
    start.update({w[i]: -1.0 for i in range(N + 1)})      # tip B0 at 1 m/s along +x
    start.update({x[j]: (j + sm.Rational(1, 2)) * 1.0 for j in range(N)})
    start.update({y[j]: 1.0 for j in range(N)})
    start.update({vx[j]: 1.0 for j in range(N)})
    height = (sum(m * g * L / 2 * sm.sin(ai) for ai in a) + sum(m * g * yj for yj in y))
    kinetic = sum(mi * ui**2 for mi, ui in zip(masses, u)) / 2
    return Model.from_equations(
        "NFourBar", q=q, u=u, M=sm.diag(*masses), f=forces, holonomic=holonomic,
        description=f"IFToMM A02: the N four-bar mechanism, N = {N}",
        parameters=[Parameter(m, 1.0, "kg", "mass of each rod", positive=True),
                    Parameter(L, 1.0, "m", "length of each rod", positive=True),
                    Parameter(g, 9.81, "m/s2", "gravitational acceleration", minimum=0.0)],
        outputs=[Output("xB0", tip[0][0], "m", "x of the tip B0 of the first crank"),
                 Output("yB0", tip[0][1], "m", "y of B0"),
                 Output("vxB0", -L * sm.sin(a[0]) * w[0], "m/s", "x speed of B0"),
                 Output("vyB0", L * sm.cos(a[0]) * w[0], "m/s", "y speed of B0"),
                 Output("energy", kinetic + height, "J", "kinetic + gravity potential energy")],
        start=start,
        # the first crank's angle is the one independent coordinate
        dependent_coordinates=q[1:], dependent_speeds=u[1:],
        units={**{s: "rad" for s in [*a, *p]}, **{s: "m" for s in [*x, *y]},
               **{s: "rad/s" for s in [*w, *wp]}, **{s: "m/s" for s in [*vx, *vy]}},
        default_experiment=(0.0, 20.0, 0.01))


model = nfourbar()
