"""Andrews' squeezing mechanism (the Bari/CWI test set problem `andrews`): seven rigid bodies
in a plane driven by a constant torque on the crank, with a stiff spring; 0 to 0.03 s, in which
the crank turns about 2.5 times.

Given as the test set prints it (../shared/benchmarks/andrews.md): M(q) q'' = f(q, q') with the
six loop-closure constraints g(q) = 0; the multipliers' sign convention does not matter here,
the constraints are imposed by the method. The coordinates carry the test set's names.
"""
import sympy as sm
import sympy.physics.mechanics as me

from cvfmu.symbolic import Model, Output, Parameter

names = "beta Theta gamma Phi delta Omega epsilon"
q = list(me.dynamicsymbols(names))
u = list(me.dynamicsymbols(" ".join(f"d{n}" for n in names.split())))
be, Th, ga, Ph, de, Om, ep = q
dbe, dTh, dga, dPh, dde, dOm, dep = u

# parameters: (symbol name, value, unit, meaning) in the test set's order
DATA = [("m1", 0.04325, "kg"), ("m2", 0.00365, "kg"), ("m3", 0.02373, "kg"),
        ("m4", 0.00706, "kg"), ("m5", 0.07050, "kg"), ("m6", 0.00706, "kg"),
        ("m7", 0.05498, "kg"),
        ("I1", 2.194e-6, "kg.m2"), ("I2", 4.410e-7, "kg.m2"), ("I3", 5.255e-6, "kg.m2"),
        ("I4", 5.667e-7, "kg.m2"), ("I5", 1.169e-5, "kg.m2"), ("I6", 5.667e-7, "kg.m2"),
        ("I7", 1.912e-5, "kg.m2"),
        ("xa", -0.06934, "m"), ("ya", -0.00227, "m"), ("xb", -0.03635, "m"),
        ("yb", 0.03273, "m"), ("xc", 0.014, "m"), ("yc", 0.072, "m"),
        ("d", 28e-3, "m"), ("da", 115e-4, "m"), ("e", 2e-2, "m"), ("ea", 1421e-5, "m"),
        ("rr", 7e-3, "m"), ("ra", 92e-5, "m"), ("l0", 7785e-5, "m"), ("ss", 35e-3, "m"),
        ("sa", 1874e-5, "m"), ("sb", 1043e-5, "m"), ("sc", 18e-3, "m"), ("sd", 2e-2, "m"),
        ("ta", 2308e-5, "m"), ("tb", 916e-5, "m"), ("u_", 4e-2, "m"), ("ua", 1228e-5, "m"),
        ("ub", 449e-5, "m"), ("zf", 2e-2, "m"), ("zt", 4e-2, "m"), ("fa", 1421e-5, "m"),
        ("c0", 4530.0, "N/m"), ("mom", 33e-3, "N.m")]
# `u` names a length in the test set; here it is `u_` (u is the speeds)
P = {name: sm.Symbol(name, real=True) for name, _, _ in DATA}
(m1, m2, m3, m4, m5, m6, m7, I1, I2, I3, I4, I5, I6, I7, xa, ya, xb, yb, xc, yc, d, da, e, ea,
 rr, ra, l0, ss, sa, sb, sc, sd, ta, tb, uu, ua, ub, zf, zt, fa, c0, mom) = P.values()
MEANING = {"m": "mass of body", "I": "moment of inertia of body", "c0": "spring stiffness",
           "mom": "driving torque on the crank (beta)", "l0": "spring rest length"}

sbe, cbe, sTh, cTh = sm.sin(be), sm.cos(be), sm.sin(Th), sm.cos(Th)
sga, cga, sPh, cPh = sm.sin(ga), sm.cos(ga), sm.sin(Ph), sm.cos(Ph)
sde, cde, sOm, cOm, sep, cep = sm.sin(de), sm.cos(de), sm.sin(Om), sm.cos(Om), sm.sin(ep), \
    sm.cos(ep)
sbeTh, cbeTh = sm.sin(be + Th), sm.cos(be + Th)
sPhde, cPhde = sm.sin(Ph + de), sm.cos(Ph + de)
sOmep, cOmep = sm.sin(Om + ep), sm.cos(Om + ep)

M = sm.zeros(7, 7)
M[0, 0] = m1 * ra**2 + m2 * (rr**2 - 2 * da * rr * cTh + da**2) + I1 + I2
M[1, 0] = M[0, 1] = m2 * (da**2 - da * rr * cTh) + I2
M[1, 1] = m2 * da**2 + I2
M[2, 2] = m3 * (sa**2 + sb**2) + I3
M[3, 3] = m4 * (e - ea)**2 + I4
M[4, 3] = M[3, 4] = m4 * ((e - ea)**2 + zt * (e - ea) * sPh) + I4
M[4, 4] = m4 * (zt**2 + 2 * zt * (e - ea) * sPh + (e - ea)**2) + m5 * (ta**2 + tb**2) + I4 + I5
M[5, 5] = m6 * (zf - fa)**2 + I6
M[6, 5] = M[5, 6] = m6 * ((zf - fa)**2 - uu * (zf - fa) * sOm) + I6
M[6, 6] = m6 * ((zf - fa)**2 - 2 * uu * (zf - fa) * sOm + uu**2) + m7 * (ua**2 + ub**2) + I6 + I7

# the spring from point D on body 3 to the fixed point C
xd = sd * cga + sc * sga + xb
yd = sd * sga - sc * cga + yb
length = sm.sqrt((xd - xc)**2 + (yd - yc)**2)
F = -c0 * (length - l0) / length
Fx, Fy = F * (xd - xc), F * (yd - yc)
f = [mom - m2 * da * rr * dTh * (dTh + 2 * dbe) * sTh,
     m2 * da * rr * dbe**2 * sTh,
     Fx * (sc * cga - sd * sga) + Fy * (sd * cga + sc * sga),
     m4 * zt * (e - ea) * dde**2 * cPh,
     -m4 * zt * (e - ea) * dPh * (dPh + 2 * dde) * cPh,
     -m6 * uu * (zf - fa) * dep**2 * cOm,
     m6 * uu * (zf - fa) * dOm * (dOm + 2 * dep) * cOm]

closure = [rr * cbe - d * cbeTh - ss * sga - xb,
           rr * sbe - d * sbeTh + ss * cga - yb,
           rr * cbe - d * cbeTh - e * sPhde - zt * cde - xa,
           rr * sbe - d * sbeTh + e * cPhde - zt * sde - ya,
           rr * cbe - d * cbeTh - zf * cOmep - uu * sep - xa,
           rr * sbe - d * sbeTh - zf * sOmep + uu * cep - ya]

kinetic = (sm.Matrix(u).T * M * sm.Matrix(u))[0] / 2
# the constant torque's work is mom * beta: KE + spring energy - mom beta is conserved
energy = kinetic + c0 * (length - l0)**2 / 2 - mom * be

# the test set's consistent initial values (30 digits; speeds 0)
START = dict(zip(q, [sm.Float("-0.0617138900142764496358948458001", 30), 0,
                     sm.Float("0.455279819163070380255912382449", 30),
                     sm.Float("0.222668390165885884674473185609", 30),
                     sm.Float("0.487364979543842550225598953530", 30),
                     sm.Float("-0.222668390165885884674473185609", 30),
                     sm.Float("1.23054744454982119249735015568", 30)]))


def _meaning(name):
    kind = name.rstrip("0123456789")
    if kind in ("m", "I") and name != kind:
        return f"{MEANING[kind]} {name[len(kind):]}"
    return MEANING.get(name, f"the test set's length {name.rstrip('_')}")


model = Model.from_equations(
    "Andrews", q=q, u=u, M=M, f=f, holonomic=closure,
    description="Andrews' squeezing mechanism (Bari/CWI test set `andrews`)",
    parameters=[Parameter(P[name], value, unit, _meaning(name), positive=name not in (
        "xa", "ya", "xb", "yb", "xc", "yc"), minimum=None)
        for name, value, unit in DATA],
    outputs=[Output("energy", energy, "J",
                    "kinetic + spring energy - work of the driving torque (conserved)"),
             Output("spring_length", length, "m", "length of the spring C-D")],
    start={s: float(v) for s, v in START.items()},
    # beta, the crank driven by the torque, is the independent coordinate
    dependent_coordinates=q[1:], dependent_speeds=u[1:],
    units={**{s: "rad" for s in q}, **{s: "rad/s" for s in u}},
    descriptions={**{s: f"angle {s.name} of the test set" for s in q},
                  **{s: f"rate of {s.name[1:]}" for s in u}},
    default_experiment=(0.0, 0.03, 1e-4))
