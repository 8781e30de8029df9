"""The benchmark bicycle (the Whipple model of the benchmark bicycle paper, Proc. R. Soc. A 463
(2007)): rear wheel R, rear frame B (with the rider), front frame H (fork and handlebar) and
front wheel F, knife-edge wheels rolling without slip on flat ground.

Frames: x forward, y left, z up (the paper's x forward, y right, z down turned half a turn
about x, so lean and steer keep the paper's signs and its products of inertia I_xz change
sign). Yaw q3 about N.z (frame Y), lean q4 about Y.x (frame L), pitch q5 of the rear frame
about L.y (frame B: the paper's axes at q5 = 0), steer q6 about the steer axis, rear wheel
angle q7 about L.y measured from L, front wheel angle q8 about H.y. The rear contact
(q1, q2) slides on the ground in the unconstrained system; the rolling constraints are its
two no-slip rows, the front wheel's two no-slip rows and the front contact's height (a
holonomic constraint that closes in the pitch q5). u7 is the rear wheel's rolling speed
(its spin relative to L times r_R): on the constraints it is the forward speed of the rear
contact, so a start value u7_0 = v starts the bicycle at speed v.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Model, Output, Parameter

q1, q2, q3, q4, q5, q6, q7, q8 = me.dynamicsymbols("q1:9")
u1, u2, u3, u4, u5, u6, u7, u8 = me.dynamicsymbols("u1:9")

w, c, lam, g = sm.symbols("w c steer_tilt g")
r_R, m_R, I_Rxx, I_Ryy = sm.symbols("r_R m_R I_Rxx I_Ryy")
x_B, z_B, m_B, I_Bxx, I_Byy, I_Bzz, I_Bxz = sm.symbols("x_B z_B m_B I_Bxx I_Byy I_Bzz I_Bxz")
x_H, z_H, m_H, I_Hxx, I_Hyy, I_Hzz, I_Hxz = sm.symbols("x_H z_H m_H I_Hxx I_Hyy I_Hzz I_Hxz")
r_F, m_F, I_Fxx, I_Fyy = sm.symbols("r_F m_F I_Fxx I_Fyy")

ground = me.RigidBody("ground")
N = ground.frame
Y = N.orientnew("Y", "Axis", (q3, N.z))
L = Y.orientnew("L", "Axis", (q4, Y.x))
B = L.orientnew("B", "Axis", (q5, L.y))
# the steer axis (pointing down, the paper's sense of steer) is the x axis of A, fixed in B;
# H turns about it and is then turned back so that its axes are B's at zero steer
A = B.orientnew("A", "Axis", (sm.pi / 2 - lam, B.y))
As = A.orientnew("As", "Axis", (q6, A.x))
H = As.orientnew("H", "Axis", (lam - sm.pi / 2, As.y))
WR = L.orientnew("WR", "Axis", (q7, L.y))
WF = H.orientnew("WF", "Axis", (q8, H.y))
# angular velocities given in the speeds (compact, and the same as the orientations imply)
Y.set_ang_vel(N, u3 * N.z)
L.set_ang_vel(Y, u4 * Y.x)
B.set_ang_vel(L, u5 * L.y)
A.set_ang_vel(B, 0)
As.set_ang_vel(A, u6 * A.x)
H.set_ang_vel(As, 0)
WR.set_ang_vel(L, u7 / r_R * L.y)
WF.set_ang_vel(H, u8 * H.y)

# points: rear contact -> rear wheel centre -> rear frame; the steer axis meets the ground
# at x = w + c in the reference configuration, a point fixed in B and H
O = ground.masscenter
CR = O.locatenew("CR", q1 * N.x + q2 * N.y)
CR.set_vel(N, u1 * N.x + u2 * N.y)
PR = CR.locatenew("PR", r_R * L.z)
PR.v2pt_theory(CR, N, L)
GB = PR.locatenew("GB", x_B * B.x - (z_B + r_R) * B.z)
GB.v2pt_theory(PR, N, B)
S = PR.locatenew("S", (w + c) * B.x - r_R * B.z)
S.v2pt_theory(PR, N, B)
GH = S.locatenew("GH", (x_H - w - c) * H.x - z_H * H.z)
GH.v2pt_theory(S, N, H)
PF = S.locatenew("PF", -c * H.x + r_F * H.z)
PF.v2pt_theory(S, N, H)

# the front contact: from the wheel centre by r_F along the wheel plane's steepest descent,
# -(N.z - s H.y)/sqrt(1 - s^2) with s = N.z . H.y
s = H.y.dot(N.z)
root = sm.sqrt(1 - s**2)
down = -(N.z - s * H.y) / root
rear_slip = me.cross(WR.ang_vel_in(N), -r_R * L.z) + PR.vel(N)
front_slip = me.cross(WF.ang_vel_in(N), r_F * down) + PF.vel(N)

rear_wheel = me.RigidBody("rear_wheel", PR, WR, m_R, (me.inertia(L, I_Rxx, I_Ryy, I_Rxx), PR))
rear_frame = me.RigidBody("rear_frame", GB, B, m_B,
                          (me.inertia(B, I_Bxx, I_Byy, I_Bzz, 0, 0, -I_Bxz), GB))
front_frame = me.RigidBody("front_frame", GH, H, m_H,
                           (me.inertia(H, I_Hxx, I_Hyy, I_Hzz, 0, 0, -I_Hxz), GH))
front_wheel = me.RigidBody("front_wheel", PF, WF, m_F, (me.inertia(H, I_Fxx, I_Fyy, I_Fxx), PF))
bodies = (rear_wheel, rear_frame, front_frame, front_wheel)

system = me.System.from_newtonian(ground)
system.add_coordinates(q1, q2, q3, q4, q5, q6, q7, q8)
system.add_speeds(u1, u2, u3, u4, u5, u6, u7, u8)
system.add_kdes(q1.diff() - u1, q2.diff() - u2, q3.diff() - u3, q4.diff() - u4,
                q5.diff() - u5, q6.diff() - u6, q7.diff() - u7 / r_R, q8.diff() - u8)
system.add_bodies(*bodies)
system.add_loads(*[me.Force(b.masscenter, -b.mass * g * N.z) for b in bodies])
# the front contact's height above the ground: r_R cos q4 + (PF - PR).z - r_F sqrt(1 - s^2)
system.add_holonomic_constraints(r_R * sm.cos(q4) + PF.pos_from(PR).dot(N.z) - r_F * root)
system.add_nonholonomic_constraints(rear_slip.dot(Y.x), rear_slip.dot(Y.y),
                                    front_slip.dot(Y.x), front_slip.dot(Y.y))

KE = sum(b.kinetic_energy(N) for b in bodies)
height = sum(b.mass * b.masscenter.pos_from(O).dot(N.z) for b in bodies)
speed = CR.vel(N).dot(Y.x)

model = Model.from_system(
    "Bicycle", system,
    description="the Whipple benchmark bicycle (Proc. R. Soc. A 463, 2007), rolling without "
                "slip",
    parameters=[
        Parameter(w, 1.02, "m", "wheelbase", positive=True),
        Parameter(c, 0.08, "m", "trail"),
        Parameter(lam, float(sm.pi / 10), "rad", "steer axis tilt from the vertical"),
        Parameter(g, 9.81, "m/s2", "gravitational acceleration", minimum=0.0),
        Parameter(r_R, 0.3, "m", "rear wheel radius", positive=True),
        Parameter(m_R, 2.0, "kg", "rear wheel mass", positive=True),
        Parameter(I_Rxx, 0.0603, "kg.m2", "rear wheel moment of inertia about a diameter",
                  positive=True),
        Parameter(I_Ryy, 0.12, "kg.m2", "rear wheel moment of inertia about its axle",
                  positive=True),
        Parameter(x_B, 0.3, "m", "rear body mass centre, forward of the rear contact"),
        Parameter(z_B, -0.9, "m", "rear body mass centre, below the ground (the paper's z)"),
        Parameter(m_B, 85.0, "kg", "rear body mass (frame and rider)", positive=True),
        Parameter(I_Bxx, 9.2, "kg.m2", "rear body inertia I_xx (paper's axes)", positive=True),
        Parameter(I_Byy, 11.0, "kg.m2", "rear body inertia I_yy", positive=True),
        Parameter(I_Bzz, 2.8, "kg.m2", "rear body inertia I_zz", positive=True),
        Parameter(I_Bxz, 2.4, "kg.m2", "rear body inertia I_xz (paper's axes)"),
        Parameter(x_H, 0.9, "m", "front frame mass centre, forward of the rear contact"),
        Parameter(z_H, -0.7, "m", "front frame mass centre, below the ground (the paper's z)"),
        Parameter(m_H, 4.0, "kg", "front frame mass (fork and handlebar)", positive=True),
        Parameter(I_Hxx, 0.05892, "kg.m2", "front frame inertia I_xx (paper's axes)",
                  positive=True),
        Parameter(I_Hyy, 0.06, "kg.m2", "front frame inertia I_yy", positive=True),
        Parameter(I_Hzz, 0.00708, "kg.m2", "front frame inertia I_zz", positive=True),
        Parameter(I_Hxz, -0.00756, "kg.m2", "front frame inertia I_xz (paper's axes)"),
        Parameter(r_F, 0.35, "m", "front wheel radius", positive=True),
        Parameter(m_F, 3.0, "kg", "front wheel mass", positive=True),
        Parameter(I_Fxx, 0.1405, "kg.m2", "front wheel moment of inertia about a diameter",
                  positive=True),
        Parameter(I_Fyy, 0.28, "kg.m2", "front wheel moment of inertia about its axle",
                  positive=True)],
    outputs=[Output("roll", q4, "rad", "lean (roll) angle, positive to the right"),
             Output("steer", q6, "rad", "steer angle, positive to the right"),
             Output("roll_rate", u4, "rad/s", "lean rate"),
             Output("steer_rate", u6, "rad/s", "steer rate"),
             Output("pitch", q5, "rad", "pitch of the rear frame (nose down positive)"),
             Output("speed", speed, "m/s", "forward speed of the rear contact point"),
             Output("KE", KE, "J", "kinetic energy"),
             Output("energy", KE + g * height, "J", "kinetic + gravity potential energy")],
    # upright straight running at 4.6 m/s with a lean-rate kick (an IFToMM manoeuvre); the
    # contact speeds, yaw and pitch rates and the front wheel's rate follow from rolling
    start={u4: 0.5, u7: 4.6},
    dependent_coordinates=[q5],
    dependent_speeds=[u5, u1, u2, u8, u3],
    units={q1: "m", q2: "m", **{q: "rad" for q in (q3, q4, q5, q6, q7, q8)},
           u1: "m/s", u2: "m/s", u7: "m/s",
           **{u: "rad/s" for u in (u3, u4, u5, u6, u8)}},
    descriptions={q1: "rear contact x", q2: "rear contact y", q3: "yaw", q4: "lean (roll)",
                  q5: "pitch of the rear frame", q6: "steer", q7: "rear wheel angle",
                  q8: "front wheel angle", u1: "rear contact x rate",
                  u2: "rear contact y rate", u3: "yaw rate", u4: "lean rate",
                  u5: "pitch rate", u6: "steer rate",
                  u7: "rear wheel rolling speed (spin relative to the leaned frame times r_R)",
                  u8: "front wheel spin rate relative to the front frame"},
    default_experiment=(0.0, 20.0, 0.01))
