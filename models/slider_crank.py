"""A slider-crank in the horizontal plane: crank r (m1) pinned at O, rod l (m2), slider m3.

The "bring your own mechanism" example: `cvfmu build models/slider_crank.py` writes
SliderCrank.fmu. The crank turns about O, the slider runs on the x axis (a prismatic joint),
the rod is pinned to the slider; the loop closes through two holonomic constraints.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Effect, Input, Model, Output, Parameter

theta, phi, x = me.dynamicsymbols("theta phi x")      # crank angle, rod angle, slider x
omega, omega_rod, v = me.dynamicsymbols("omega omega_rod v")
r, l, m1, m2, m3 = sm.symbols("r l m1 m2 m3", positive=True)
torque = me.dynamicsymbols("torque")

ground = me.RigidBody("ground")
crank = me.RigidBody("crank", mass=m1)
crank.inertia = (me.inertia(crank.frame, 0, 0, m1 * r**2 / 12), crank.masscenter)
rod = me.RigidBody("rod", mass=m2)
rod.inertia = (me.inertia(rod.frame, 0, 0, m2 * l**2 / 12), rod.masscenter)
slider = me.RigidBody("slider", mass=m3)  # a body with a frame, so the rod can pin to it
slider.inertia = (me.inertia(slider.frame, 0, 0, 0), slider.masscenter)
N = ground.frame

system = me.System.from_newtonian(ground)
track = me.PrismaticJoint("track", ground, slider, x, v, joint_axis=N.x)
system.add_joints(                                      # in the order of q: theta, phi, x
    me.PinJoint("O", ground, crank, theta, omega, joint_axis=N.z,
                child_point=-r / 2 * crank.frame.x),
    me.PinJoint("P", slider, rod, phi, omega_rod, joint_axis=slider.frame.z,
                child_point=l / 2 * rod.frame.x),       # rod.x points from the crank pin to P
    track)
crank_pin = crank.masscenter.locatenew("B", r / 2 * crank.frame.x)
rod_end = rod.masscenter.locatenew("B'", -l / 2 * rod.frame.x)
closure = rod_end.pos_from(crank_pin)
system.add_holonomic_constraints(closure.dot(N.x), closure.dot(N.y))

model = Model.from_system(
    "SliderCrank", system,
    parameters=[Parameter(r, 0.1, "m", "crank length", positive=True),
                Parameter(l, 0.4, "m", "rod length", positive=True),
                Parameter(m1, 1.0, "kg", "crank mass (uniform rod)", positive=True),
                Parameter(m2, 2.0, "kg", "rod mass (uniform rod)", positive=True),
                Parameter(m3, 0.5, "kg", "slider mass", positive=True)],
    inputs=[Input(torque, "N.m", "torque on the crank about z")],
    effects=[Effect("drive", "the input torque acts on the crank", default=True,
                    loads=[me.Torque(crank.frame, torque * N.z)])],
    outputs=[Output("x_slider", x, "m", "slider position"),
             Output("KE", sum(b.kinetic_energy(N) for b in (crank, rod, slider)), "J",
                    "kinetic energy")],
    start={theta: 0.3, omega: 10.0, x: 0.49},
    dependent_coordinates=[phi, x], dependent_speeds=[omega_rod, v],
    units={theta: "rad", phi: "rad", x: "m", omega: "rad/s", omega_rod: "rad/s", v: "m/s"},
    descriptions={theta: "crank angle from +x", phi: "rod angle from +x",
                  x: "slider position", omega: "crank angular speed",
                  omega_rod: "rod angular speed", v: "slider speed"})
