"""IFToMM A01, the simple pendulum, in Cartesian coordinates: a 1 kg point mass on a massless
1 m link pinned at the origin, gravity 9.81 m/s2 along -y, one holonomic constraint
x^2 + y^2 = L^2. Starts at rest, horizontal, at x = +L (the benchmark's 2000 s run).

Given as explicit equations (the matrix form), not as bodies: M = m I, f = (0, -m g).
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Model, Output, Parameter

x, y, vx, vy = me.dynamicsymbols("x y vx vy")
m, g, L = sm.symbols("m g L", positive=True)

model = Model.from_equations(
    "Pendulum", q=[x, y], u=[vx, vy], M=sm.diag(m, m), f=[0, -m * g],
    holonomic=[x**2 + y**2 - L**2],
    description="IFToMM A01: the simple pendulum in Cartesian coordinates",
    parameters=[Parameter(m, 1.0, "kg", "mass of the bob", positive=True),
                Parameter(g, 9.81, "m/s2", "gravitational acceleration along -y", minimum=0.0),
                Parameter(L, 1.0, "m", "length of the link", positive=True)],
    outputs=[Output("energy", m * (vx**2 + vy**2) / 2 + m * g * y, "J",
                    "kinetic + gravity potential energy")],
    start={x: 1.0, y: 0.0},
    # at the horizontal start the constraint's gradient is along x: x and vx are dependent
    dependent_coordinates=[x], dependent_speeds=[vx],
    units={x: "m", y: "m", vx: "m/s", vy: "m/s"},
    descriptions={x: "x of the bob", y: "y of the bob", vx: "x speed of the bob",
                  vy: "y speed of the bob"},
    default_experiment=(0.0, 2000.0, 0.01))
