"""The rolling disk (3-D, nonholonomic): a thin uniform disk rolling without slip on the
horizontal plane, sympy's classic example.

Yaw q1 about n3 (frame Y), lean q2 about Y.x (frame L), spin q3 about L.y (the disk's
axis, frame R); the geometric contact point C = (x, y) on the plane and the centre
P = C + r L.z. The unconstrained system is the disk free to slide on the plane; rolling
without slip (the disk's material point at C at rest) adds two velocity constraints.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Effect, Model, Output, Parameter

q1, q2, q3, x, y = me.dynamicsymbols("q1 q2 q3 x y")
u1, u2, u3, u4, u5 = me.dynamicsymbols("u1 u2 u3 u4 u5")
m, r, g = sm.symbols("m r g", positive=True)

ground = me.RigidBody("ground")
N, O = ground.frame, ground.masscenter
disk = me.RigidBody("disk", mass=m)
Y = N.orientnew("Y", "Axis", (q1, N.z))
L = Y.orientnew("L", "Axis", (q2, Y.x))
R = disk.frame
R.orient_axis(L, L.y, q3)
L.set_ang_vel(N, u1 * N.z + u2 * Y.x)
R.set_ang_vel(N, u1 * N.z + u2 * Y.x + u3 * L.y)
disk.inertia = (me.inertia(L, m * r**2 / 4, m * r**2 / 2, m * r**2 / 4), disk.masscenter)
C = O.locatenew("C", x * N.x + y * N.y)
C.set_vel(N, u4 * N.x + u5 * N.y)
disk.masscenter.set_pos(C, r * L.z)
disk.masscenter.v2pt_theory(C, N, L)          # C slides; L turns with the lean and yaw
contact = disk.masscenter.locatenew("D", -r * L.z)
contact.v2pt_theory(disk.masscenter, N, R)    # the disk's material point at C

system = me.System.from_newtonian(ground)
system.add_coordinates(q1, q2, q3, x, y)
system.add_speeds(u1, u2, u3, u4, u5)
system.add_kdes(*[q.diff() - u for q, u in zip((q1, q2, q3, x, y), (u1, u2, u3, u4, u5))])
system.add_bodies(disk)
system.add_nonholonomic_constraints(contact.vel(N).dot(N.x), contact.vel(N).dot(N.y))

gravity = Effect("gravity", "gravity g along -n3", default=True,
                 loads=[me.Force(disk.masscenter, -m * g * N.z)])
KE = disk.kinetic_energy(N)
model = Model.from_system(
    "RollingDisk", system, description="a thin uniform disk rolling without slip",
    parameters=[Parameter(m, 1.0, "kg", "mass of the disk", positive=True),
                Parameter(r, 0.5, "m", "radius of the disk", positive=True),
                Parameter(g, 9.81, "m/s2", "gravitational acceleration", minimum=0.0)],
    effects=[gravity],
    outputs=[Output("lean", q2, "rad", "lean angle from upright"),
             Output("KE", KE, "J", "kinetic energy"),
             Output("energy", KE + gravity.on * m * g * r * sm.cos(q2), "J",
                    "kinetic + gravity potential energy")],
    start={q2: 0.3, u1: 2.0, u3: -2.5},       # near a steady turn; u4, u5 by rolling
    dependent_speeds=[u4, u5],
    units={q1: "rad", q2: "rad", q3: "rad", x: "m", y: "m", u1: "rad/s", u2: "rad/s",
           u3: "rad/s", u4: "m/s", u5: "m/s"},
    descriptions={q1: "yaw about n3", q2: "lean about the yawed x axis",
                  q3: "spin about the disk's axis", x: "contact point x", y: "contact point y",
                  u1: "yaw rate", u2: "lean rate", u3: "spin rate",
                  u4: "contact point x rate", u5: "contact point y rate"},
    default_experiment=(0.0, 20.0, 0.01))
