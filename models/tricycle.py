"""The paper's tricycle (Fig. 5) through sympy.physics.mechanics: body A on three massless
wheels, the front wheel steered by the input q4, no side slip at the rear axle and at the
front wheel (nonholonomic). An oracle for the hand-written `cvfmu.mechanisms.tricycle`.

Speeds as in the paper: v^{A*} = u1 a1 + u2 a2, w^A = u3 n3; the position (x, y) of A* and
the heading of a1 follow from q' = A(q) u.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Effect, Input, Model, Output, Parameter

x, y, heading = me.dynamicsymbols("x y heading")
u1, u2, u3 = me.dynamicsymbols("u1 u2 u3")
F, q4 = me.dynamicsymbols("F q4")
mA, IA, L = sm.symbols("mA IA L", positive=True)

ground = me.RigidBody("ground")
N, O = ground.frame, ground.masscenter
body = me.RigidBody("A", mass=mA)
body.inertia = (me.inertia(body.frame, 0, 0, IA), body.masscenter)
a = body.frame
a.orient_axis(N, N.z, heading)
a.set_ang_vel(N, u3 * N.z)
body.masscenter.set_pos(O, x * N.x + y * N.y)
body.masscenter.set_vel(N, u1 * a.x + u2 * a.y)
rear = body.masscenter.locatenew("rear", -L / 2 * a.x)      # A-bar
front = body.masscenter.locatenew("front", L / 2 * a.x)     # A-hat
for point in (rear, front):
    point.v2pt_theory(body.masscenter, N, a)
wheel = a.orientnew("D", "Axis", (q4, a.z))                 # the front wheel's frame

system = me.System.from_newtonian(ground)
system.add_coordinates(x, y, heading)
system.add_speeds(u1, u2, u3)
velocity = body.masscenter.vel(N).express(N)
system.add_kdes(x.diff() - velocity.dot(N.x), y.diff() - velocity.dot(N.y),
                heading.diff() - u3)
system.add_bodies(body)
system.add_nonholonomic_constraints(rear.vel(N).dot(a.y), front.vel(N).dot(wheel.y))

model = Model.from_system(
    "TricycleSym", system,
    description="the paper's tricycle, derived with sympy.physics.mechanics",
    parameters=[Parameter(mA, 0.01, "kg", "mass of the body A", positive=True),
                Parameter(IA, 0.25, "kg.m2", "central moment of inertia of A about n3",
                          positive=True),
                Parameter(L, 1.0, "m", "distance from the rear axle to the front wheel",
                          positive=True)],
    inputs=[Input(F, "N", "drive force F . a1 at A-bar", start=10.0),
            Input(q4, "rad", "steering angle of the front wheel", start=0.1984,
                  minimum=-1.5, maximum=1.5)],
    effects=[Effect("drive_force", "the input F drives A", default=True,
                    loads=[me.Force(rear, F * a.x)])],
    outputs=[Output("KE", body.kinetic_energy(N), "J", "kinetic energy")],
    start={u1: 59.70, u2: 6.1, u3: 6.1},
    dependent_speeds=[u2, u3], consistent_start=False,
    units={x: "m", y: "m", heading: "rad", u1: "m/s", u2: "m/s", u3: "rad/s"},
    descriptions={x: "n1 coordinate of A* in N", y: "n2 coordinate of A* in N",
                  heading: "angle from n1 to a1", u1: "v^A* . a1", u2: "v^A* . a2",
                  u3: "w^A . n3"},
    default_experiment=(0.0, 1.0, 0.01))
