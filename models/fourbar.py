"""The paper's four-bar linkage (Fig. 5) through sympy.physics.mechanics: an oracle for the
hand-written `cvfmu.mechanisms.fourbar` and the other way round.

Uniform links A, B, C (lengths lA, lB, lC, mass rho per length) with absolute angles q1, q2,
q3 from n1. As in the hand-written model the unconstrained system is the open chain O-A-B-C:
A on a pin joint at O, B and C oriented directly (a pin joint would measure their angles
from the link before); the loop closes where C's free end meets the pin D = lD n1.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Effect, Input, Model, Output, Parameter

q1, q2, q3 = me.dynamicsymbols("q1 q2 q3")
u1, u2, u3 = me.dynamicsymbols("u1 u2 u3")
lA, lB, lC, lD, rho, g, c = sm.symbols("lA lB lC lD rho g c_joint", positive=True)
torque = me.dynamicsymbols("torque")

ground = me.RigidBody("ground")
N = ground.frame
links = {}
for name, length in (("A", lA), ("B", lB), ("C", lC)):
    body = me.RigidBody(name, mass=rho * length)
    body.inertia = (me.inertia(body.frame, 0, 0, rho * length**3 / 12), body.masscenter)
    links[name] = body
A, B, C = links.values()

system = me.System.from_newtonian(ground)
system.add_joints(me.PinJoint("O", ground, A, q1, u1, joint_axis=N.z,
                              child_point=-lA / 2 * A.frame.x))
joint = A.masscenter.locatenew("AB", lA / 2 * A.frame.x)
joint.v2pt_theory(A.masscenter, N, A.frame)
for body, length, q, u in ((B, lB, q2, u2), (C, lC, q3, u3)):  # the chain O-A-B-C, C free
    body.frame.orient_axis(N, N.z, q)
    body.frame.set_ang_vel(N, u * N.z)
    body.masscenter.set_pos(joint, length / 2 * body.frame.x)
    body.masscenter.v2pt_theory(joint, N, body.frame)
    joint = body.masscenter.locatenew(f"{body.name}_end", length / 2 * body.frame.x)
    joint.v2pt_theory(body.masscenter, N, body.frame)
    system.add_coordinates(q)
    system.add_speeds(u)
    system.add_kdes(q.diff() - u)
    system.add_bodies(body)
gap = joint.pos_from(ground.masscenter) - lD * N.x           # C's free end at the pin D
system.add_holonomic_constraints(gap.dot(N.x), gap.dot(N.y))

gravity = Effect("gravity", "the plane is vertical, g along -n2",
                 loads=[me.Force(b.masscenter, -b.mass * g * N.y) for b in links.values()])
pins = [(None, A, u1), (A, B, u2 - u1), (B, C, u3 - u2), (C, None, -u3)]
damping = []
for parent, child, w in pins:  # a viscous torque c w at each pin, w its relative rate
    if child is not None:
        damping.append(me.Torque(child.frame, -c * w * N.z))
    if parent is not None:
        damping.append(me.Torque(parent.frame, c * w * N.z))
height = sum(b.mass * g * b.masscenter.pos_from(ground.masscenter).dot(N.y)
             for b in links.values())
KE = sum(b.kinetic_energy(N) for b in links.values())

model = Model.from_system(
    "FourBarSym", system,
    description="the paper's four-bar linkage, derived with sympy.physics.mechanics",
    parameters=[Parameter(lA, 0.2, "m", "length of the crank A", positive=True),
                Parameter(lB, 0.4, "m", "length of the coupler B", positive=True),
                Parameter(lC, 0.2, "m", "length of the rocker C", positive=True),
                Parameter(lD, 0.6, "m", "length of the frame D", positive=True),
                Parameter(rho, 5.0, "kg/m", "mass per unit length of the links", positive=True),
                Parameter(g, 9.81, "m/s2", "gravitational acceleration (with gravity)",
                          minimum=0.0),
                Parameter(c, 1e-3, "N.m.s/rad", "viscous damping at each pin (with "
                          "joint_damping)", minimum=0.0)],
    inputs=[Input(torque, "N.m", "torque on the crank A about n3")],
    effects=[gravity,
             Effect("joint_damping", "viscous torques at the pins", loads=damping),
             Effect("crank_torque", "the input torque acts on A", default=True,
                    loads=[me.Torque(A.frame, torque * N.z)])],
    outputs=[Output("f1", lA * sm.cos(q1) + lB * sm.cos(q2) + lC * sm.cos(q3), "m",
                    "lA cos q1 + lB cos q2 + lC cos q3 (equals lD)"),
             Output("KE", KE, "J", "kinetic energy"),
             Output("energy", KE + gravity.on * height, "J",
                    "kinetic + gravity potential energy")],
    start={q1: sm.pi / 3, q3: -sm.pi / 3, u1: -0.1, u2: 0.05, u3: -0.1},
    dependent_coordinates=[q2, q3], dependent_speeds=[u2, u3],
    units={q1: "rad", q2: "rad", q3: "rad", u1: "rad/s", u2: "rad/s", u3: "rad/s"},
    descriptions={q1: "angle of the crank A", q2: "angle of the coupler B",
                  q3: "angle of the rocker C", u1: "angular speed of A",
                  u2: "angular speed of B", u3: "angular speed of C"},
    default_experiment=(0.0, 100.0, 0.1))
