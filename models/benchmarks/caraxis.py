"""The car axis (the Bari/CWI test set problem `caraxis`): two point masses at the wheel ends
of an axle of length L, each on a spring of rest length L0; the left end stays on the line
through the origin perpendicular to the road point (xb(t), yb(t)), which moves as the car runs
over a bumpy road. 0 to 3 s.

The first constraint is rheonomic: its velocity form G u = g has g(q, t) != 0, so the target of
the imposition moves with time. Given as the test set prints it (../shared/benchmarks/caraxis.md):
every coordinate carries the mass k = M eps^2 / 2.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Model, Output, Parameter

t = me.dynamicsymbols._t
xl, yl, xr, yr = q = me.dynamicsymbols("xl yl xr yr")
vxl, vyl, vxr, vyr = u = me.dynamicsymbols("vxl vyl vxr vyr")
eps, M, L, L0, r, w, g = sm.symbols("eps M L L0 r w g", positive=True)

k = M * eps**2 / 2
yb = r * sm.sin(w * t)                      # the road point under the right wheel
xb = sm.sqrt(L**2 - yb**2)
left = sm.sqrt(xl**2 + yl**2)
right = sm.sqrt((xr - xb)**2 + (yr - yb)**2)
forces = [(L0 - left) * xl / left, (L0 - left) * yl / left - k * g,
          (L0 - right) * (xr - xb) / right, (L0 - right) * (yr - yb) / right - k * g]
kinetic = k * (vxl**2 + vyl**2 + vxr**2 + vyr**2) / 2
springs = ((left - L0)**2 + (right - L0)**2) / 2

model = Model.from_equations(
    "CarAxis", q=q, u=u, M=sm.eye(4) * k, f=forces,
    holonomic=[xb * xl + yb * yl,                       # rheonomic: xb, yb move with t
               (xl - xr)**2 + (yl - yr)**2 - L**2],     # the axle's length
    description="the car axis (Bari/CWI test set `caraxis`), a rheonomic constraint",
    parameters=[Parameter(eps, 1e-2, "1", "the test set's small parameter epsilon",
                          positive=True),
                Parameter(M, 10.0, "kg", "the test set's mass scale (each coordinate "
                          "carries k = M eps^2 / 2)", positive=True),
                Parameter(L, 1.0, "m", "axle length", positive=True),
                Parameter(L0, 0.5, "m", "spring rest length", positive=True),
                Parameter(r, 0.1, "m", "amplitude of the road's bumps", minimum=0.0),
                Parameter(w, 10.0, "rad/s", "angular frequency of the road's bumps",
                          minimum=0.0),
                Parameter(g, 1.0, "m/s2", "gravitational acceleration", minimum=0.0)],
    outputs=[Output("energy", kinetic + springs + k * g * (yl + yr), "J",
                    "kinetic + spring + gravity energy (the moving constraint does work: "
                    "not conserved)"),
             Output("yb", yb, "m", "height of the road point")],
    start={xl: 0.0, yl: 0.5, xr: 1.0, yr: 0.5, vxl: -0.5, vyl: 0.0, vxr: -0.5, vyr: 0.0},
    # at the start the first constraint's gradient is along xl, the axle's along xr
    dependent_coordinates=[xl, xr], dependent_speeds=[vxl, vxr],
    units={**{s: "m" for s in q}, **{s: "m/s" for s in u}},
    descriptions={xl: "x of the left wheel end", yl: "y of the left wheel end",
                  xr: "x of the right wheel end", yr: "y of the right wheel end",
                  vxl: "x speed of the left end", vyl: "y speed of the left end",
                  vxr: "x speed of the right end", vyr: "y speed of the right end"},
    default_experiment=(0.0, 3.0, 1e-3))
