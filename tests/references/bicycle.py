"""The benchmark bicycle's lean and steer equations linearized about upright straight running,
from the closed forms of the benchmark bicycle paper (Proc. R. Soc. A 463 (2007), appendix A):

    M q'' + v C1 q' + (g K0 + v^2 K2) q = 0,   q = (lean phi, steer delta),

written here from the parameters alone (nothing of cvfmu), with the eigenvalues of the state
matrix of x = (phi, delta, phi', delta') against the forward speed v, and the weave and
capsize speeds where the upright motion gains and loses its stability.
"""
import math

import numpy as np
from scipy.optimize import brentq

#: the benchmark's parameters (SI; the paper's axes: x forward, y right, z down)
PARAMETERS = dict(
    w=1.02, c=0.08, steer_tilt=math.pi / 10, g=9.81,
    r_R=0.3, m_R=2.0, I_Rxx=0.0603, I_Ryy=0.12,
    x_B=0.3, z_B=-0.9, m_B=85.0, I_Bxx=9.2, I_Byy=11.0, I_Bzz=2.8, I_Bxz=2.4,
    x_H=0.9, z_H=-0.7, m_H=4.0, I_Hxx=0.05892, I_Hyy=0.06, I_Hzz=0.00708, I_Hxz=-0.00756,
    r_F=0.35, m_F=3.0, I_Fxx=0.1405, I_Fyy=0.28)

#: the paper's published figures (its table 2 and section 5)
PAPER_EIGENVALUES_5 = dict(castering=-14.07838969279, weave_real=-0.77534188219,
                           weave_imag=4.46486771378, capsize=-0.32286642900)
PAPER_WEAVE_SPEED = 4.292  # m/s, as quoted to three decimals
PAPER_CAPSIZE_SPEED = 6.024


def matrices(p=None):
    """(M, C1, K0, K2), each 2 x 2, from the parameters (defaults: the benchmark)."""
    p = {**PARAMETERS, **(p or {})}
    w, c, lam = p["w"], p["c"], p["steer_tilt"]
    rR, mR, rF, mF = p["r_R"], p["m_R"], p["r_F"], p["m_F"]
    xB, zB, mB, xH, zH, mH = p["x_B"], p["z_B"], p["m_B"], p["x_H"], p["z_H"], p["m_H"]
    sl, cl = math.sin(lam), math.cos(lam)
    # the whole bicycle: mass, mass centre and inertia about the rear contact (axisymmetric
    # wheels: I_zz = I_xx)
    mT = mR + mB + mH + mF
    xT = (xB * mB + xH * mH + w * mF) / mT
    zT = (-rR * mR + zB * mB + zH * mH - rF * mF) / mT
    ITxx = (p["I_Rxx"] + p["I_Bxx"] + p["I_Hxx"] + p["I_Fxx"] + mR * rR**2 + mB * zB**2
            + mH * zH**2 + mF * rF**2)
    ITxz = p["I_Bxz"] + p["I_Hxz"] - mB * xB * zB - mH * xH * zH + mF * w * rF
    ITzz = (p["I_Rxx"] + p["I_Bzz"] + p["I_Hzz"] + p["I_Fxx"] + mB * xB**2 + mH * xH**2
            + mF * w**2)
    # the front assembly (front frame and front wheel) about its own mass centre
    mA = mH + mF
    xA = (xH * mH + w * mF) / mA
    zA = (zH * mH - rF * mF) / mA
    IAxx = p["I_Hxx"] + p["I_Fxx"] + mH * (zH - zA)**2 + mF * (rF + zA)**2
    IAxz = p["I_Hxz"] - mH * (xH - xA) * (zH - zA) + mF * (w - xA) * (rF + zA)
    IAzz = p["I_Hzz"] + p["I_Fxx"] + mH * (xH - xA)**2 + mF * (w - xA)**2
    # its mass centre's distance ahead of the steer axis, and its inertia about that axis
    uA = (xA - w - c) * cl - zA * sl
    IAll = mA * uA**2 + IAxx * sl**2 + 2 * IAxz * sl * cl + IAzz * cl**2
    IAlx = -mA * uA * zA + IAxx * sl + IAxz * cl
    IAlz = mA * uA * xA + IAxz * sl + IAzz * cl
    mu = c / w * cl                                  # the trail ratio
    SR, SF = p["I_Ryy"] / rR, p["I_Fyy"] / rF        # the wheels' gyrostatic coefficients
    ST = SR + SF
    SA = mA * uA + mu * mT * xT                      # the static moment about the steer axis
    M = np.array([[ITxx, IAlx + mu * ITxz],
                  [IAlx + mu * ITxz, IAll + 2 * mu * IAlz + mu**2 * ITzz]])
    K0 = np.array([[mT * zT, -SA], [-SA, -SA * sl]])
    K2 = np.array([[0.0, (ST - mT * zT) / w * cl], [0.0, (SA + SF * sl) / w * cl]])
    C1 = np.array([[0.0, mu * ST + SF * cl + ITxz / w * cl - mu * mT * zT],
                   [-(mu * ST + SF * cl), IAlz / w * cl + mu * (SA + ITzz / w * cl)]])
    return M, C1, K0, K2


def state_matrix(v, p=None):
    """The 4 x 4 matrix of x' = A x, x = (phi, delta, phi', delta'), at forward speed v."""
    g = {**PARAMETERS, **(p or {})}["g"]
    M, C1, K0, K2 = matrices(p)
    Minv = np.linalg.inv(M)
    return np.block([[np.zeros((2, 2)), np.eye(2)],
                     [-Minv @ (g * K0 + v**2 * K2), -Minv @ (v * C1)]])


def eigenvalues(v, p=None):
    """The four eigenvalues at speed v, sorted by real part."""
    lam = np.linalg.eigvals(state_matrix(v, p))
    return lam[np.lexsort((lam.imag, lam.real))]


def modes(v, p=None) -> dict:
    """The named modes between the weave speed's neighbourhood and well above the capsize
    speed (about 1 to 10 m/s, where the weave is an oscillatory pair): castering (the most
    negative real eigenvalue), weave (the complex pair) and capsize (the other real one)."""
    lam = eigenvalues(v, p)
    pair = lam[np.abs(lam.imag) > 1e-9]
    real = np.sort(lam[np.abs(lam.imag) <= 1e-9].real)
    if len(pair) != 2 or len(real) != 2:
        raise ValueError(f"at v = {v} m/s the weave is not an oscillatory pair: {lam}")
    return dict(castering=real[0], capsize=real[1], weave_real=pair[0].real,
                weave_imag=abs(pair[0].imag))


def weave_speed(p=None, bracket=(3.0, 5.0)) -> float:
    """The speed where the weave pair's real part crosses zero (stable above)."""
    return brentq(lambda v: modes(v, p)["weave_real"], *bracket, xtol=1e-14, rtol=1e-15)


def capsize_speed(p=None, bracket=(5.0, 8.0)) -> float:
    """The speed where the capsize eigenvalue crosses zero (unstable above)."""
    return brentq(lambda v: modes(v, p)["capsize"], *bracket, xtol=1e-14, rtol=1e-15)


def _turn(axis, angle):
    """The rotation matrix of angle about the unit vector axis (Rodrigues' formula)."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def front_contact_height(pitch, roll, steer, p=None):
    """Height of the front wheel's lowest point above the ground for a rear frame pitched
    nose down by ``pitch`` about the rear axle, leaned by ``roll`` and steered by ``steer``
    (the paper's axes, z down: the height is minus the point's z)."""
    p = {**PARAMETERS, **(p or {})}
    w, c, lam, rR, rF = p["w"], p["c"], p["steer_tilt"], p["r_R"], p["r_F"]
    lean = _turn((1, 0, 0), roll)
    frame = lean @ _turn((0, 1, 0), -pitch)          # about y (right) by -pitch: nose down
    axis = np.array([math.sin(lam), 0.0, math.cos(lam)])  # the steer axis, pointing down
    fork = frame @ _turn(axis, steer)
    centre_R = lean @ np.array([0.0, 0.0, -rR])
    # the steer axis meets the ground at x = w + c in the reference configuration
    steer_point = centre_R + frame @ np.array([w + c, 0.0, rR])
    centre_F = steer_point + fork @ np.array([-c, 0.0, -rF])
    axle = fork @ np.array([0.0, 1.0, 0.0])
    down = np.array([0.0, 0.0, 1.0]) - axle[2] * axle
    contact = centre_F + rF * down / np.linalg.norm(down)
    return -contact[2]


def pitch(roll, steer, p=None) -> float:
    """The pitch (nose down) at which the front wheel touches the ground."""
    return brentq(front_contact_height, -0.5, 0.5, args=(roll, steer, p), xtol=1e-15,
                  rtol=4 * np.finfo(float).eps)


if __name__ == "__main__":
    for name, mat in zip(("M", "C1", "K0", "K2"), matrices()):
        print(name, mat.tolist())
    print("v = 5 m/s:", modes(5.0))
    print("weave speed", weave_speed(), "capsize speed", capsize_speed())
    print("pitch at roll 0.3, steer 0.5:", pitch(0.3, 0.5))
