"""The simple pendulum's closed form (IFToMM A01), an oracle independent of cvfmu.

From rest at the angle theta0 from the downward vertical, with k = sin(theta0 / 2),
m = k^2 and w = sqrt(g / L), energy conservation gives (a standard result)

    sin(theta(t) / 2) = k sn(K(m) - w t | m),

sn Jacobi's elliptic sine and K the complete elliptic integral of the first kind; at t = 0,
sn(K) = 1 and theta = theta0. The period is 4 K(m) / w. The bob is at x = L sin theta,
y = -L cos theta.
"""
import numpy as np
from scipy.special import ellipj, ellipk


def position(t, theta0=np.pi / 2, L=1.0, g=9.81):
    k = np.sin(theta0 / 2)
    m = k * k
    sn, _, _, _ = ellipj(ellipk(m) - np.sqrt(g / L) * np.asarray(t, dtype=float), m)
    theta = 2 * np.arcsin(k * sn)
    return L * np.sin(theta), -L * np.cos(theta)


def period(theta0=np.pi / 2, L=1.0, g=9.81):
    return 4 * ellipk(np.sin(theta0 / 2) ** 2) / np.sqrt(g / L)
