"""IFToMM A04, the Bricard mechanism: five rods (1 m, 1 kg, square section 0.1 m) and the ground
close a loop through the points P0 .. P5 = (0,0,0), (1,0,0), (1,-1,0), (1,-1,1), (0,-1,1),
(0,0,1) with six revolute joints, axes y, z, x, y, z, x at those points in order; gravity
9.81 m/s2 along -y. Grübler's count gives no freedom, yet it moves with one: one constraint is
redundant in every configuration, so G M^-1 G^T is singular everywhere.

As bodies and joints: rod k (k = 1..5) runs from P(k-1) to Pk and turns in a pin joint at
P(k-1); the sixth joint, at P5, closes the loop as five holonomic constraints (the rod's end
at P5, its x axis along the ground's), of which only four are independent.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Model, Output, Parameter

q = me.dynamicsymbols("q1:6")      # the angles of joints 1..5 (0 in the drawn configuration)
u = me.dynamicsymbols("u1:6")
m, L, a, g = sm.symbols("m L a g", positive=True)

ground = me.RigidBody("ground")
N = ground.frame
axial, transverse = m * 2 * a**2 / 12, m * (L**2 + a**2) / 12
rods = []
# each rod: its axis in the drawn configuration, as (axis name, sign of the direction P(k-1) -> Pk)
RODS = [("x", 1), ("y", -1), ("z", 1), ("x", -1), ("y", 1)]
for k, (axis, _) in enumerate(RODS, start=1):
    rod = me.RigidBody(f"rod{k}", mass=m)
    moments = [axial if name == axis else transverse for name in "xyz"]
    rod.inertia = (me.inertia(rod.frame, *moments), rod.masscenter)
    rods.append(rod)


def along(body, k):
    """The unit vector from P(k-1) to Pk, fixed in rod k."""
    axis, sign = RODS[k - 1]
    return sign * getattr(body.frame, axis)


JOINT_AXES = "yzxyz"   # the sixth, x, is the closure
joints = []
for k, (parent, child) in enumerate(zip([ground] + rods[:-1], rods), start=1):
    at = 0 * N.x if k == 1 else L / 2 * along(parent, k - 1)   # P(k-1) on the parent
    joints.append(me.PinJoint(f"J{k}", parent, child, q[k - 1], u[k - 1], parent_point=at,
                              child_point=-L / 2 * along(child, k),
                              joint_axis=getattr(parent.frame, JOINT_AXES[k - 1])))
gravity = [me.Force(rod.masscenter, -m * g * N.y) for rod in rods]

O = ground.masscenter
end = rods[-1].masscenter.locatenew("P5'", L / 2 * along(rods[-1], 5)).pos_from(O)
CLOSURE = [end.dot(N.x), end.dot(N.y), end.dot(N.z) - L,
           rods[-1].frame.x.dot(N.y), rods[-1].frame.x.dot(N.z)]

joint3 = rods[2].masscenter.locatenew("P2'", -L / 2 * along(rods[2], 3)).pos_from(O)
kinetic = sum(rod.kinetic_energy(N) for rod in rods)
height = sum(m * g * rod.masscenter.pos_from(O).dot(N.y) for rod in rods)



def bricard(redundant: bool = True) -> Model:
    """The benchmark with all five closure rows, or (``redundant=False``) with the last one
    left out: four independent rows that admit the same motion, a cross-check of the
    redundant case and not the benchmark itself."""
    rows = CLOSURE if redundant else CLOSURE[:4]
    chosen = me.System.from_newtonian(ground)
    chosen.add_joints(*joints)
    chosen.add_loads(*gravity)
    chosen.add_holonomic_constraints(*rows)
    if redundant:
        # the drawn configuration at rest is consistent; with a redundant row no choice of
        # five dependent speeds is solvable, so the start is not completed (every speed is
        # "dependent" only to name the five violation measures)
        dependent = dict(consistent_start=False, dependent_coordinates=list(q),
                         dependent_speeds=list(u))
    else:
        dependent = dict(dependent_coordinates=list(q[1:]), dependent_speeds=list(u[1:]))
    return Model.from_system(
        "Bricard" if redundant else "BricardFourRows", chosen,
        description="IFToMM A04: the Bricard mechanism, one constraint redundant everywhere"
        if redundant else "the Bricard mechanism with its redundant closure row left out",
        parameters=[Parameter(m, 1.0, "kg", "mass of each rod", positive=True),
                    Parameter(L, 1.0, "m", "length of each rod", positive=True),
                    Parameter(a, 0.1, "m", "side of each rod's square section",
                              positive=True),
                    Parameter(g, 9.81, "m/s2", "gravitational acceleration along -y",
                              minimum=0.0)],
        outputs=[Output("xP3", joint3.dot(N.x), "m",
                        "x of the third joint (drawn at (1, -1, 0))"),
                 Output("yP3", joint3.dot(N.y), "m", "y of the third joint"),
                 Output("zP3", joint3.dot(N.z), "m", "z of the third joint"),
                 Output("energy", kinetic + height, "J", "kinetic + gravity potential energy")],
        units={**{s: "rad" for s in q}, **{s: "rad/s" for s in u}},
        descriptions={**{s: f"angle of joint {k}" for k, s in enumerate(q, 1)},
                      **{s: f"rate of joint {k}" for k, s in enumerate(u, 1)}},
        default_experiment=(0.0, 10.0, 0.01), **dependent)


model = bricard()
