"""Meijaard et al. (2007), Appendix A: the canonical matrices in closed form.

An independent check of ``bicycle.linear``, which linearizes the nonlinear
model instead.  Written from the paper's formulas (A1)-(A27).
"""

from __future__ import annotations

import math

import numpy as np


def canonical_matrices(p: dict[str, float]) -> tuple[np.ndarray, ...]:
    """(M, C1, K0, K2) from Meijaard's parameters (a mapping with Table 1's names; ``lam``)."""
    w, c, lam, rR, rF = p["w"], p["c"], p["lam"], p["rR"], p["rF"]
    mR, mB, mH, mF = p["mR"], p["mB"], p["mH"], p["mF"]
    xB, zB, xH, zH = p["xB"], p["zB"], p["xH"], p["zH"]
    sl, cl = math.sin(lam), math.cos(lam)
    m_t = mR + mB + mH + mF
    x_t = (xB * mB + xH * mH + w * mF) / m_t
    z_t = (-rR * mR + zB * mB + zH * mH - rF * mF) / m_t
    i_txx = (p["IRxx"] + p["IBxx"] + p["IHxx"] + p["IFxx"]
             + mR * rR**2 + mB * zB**2 + mH * zH**2 + mF * rF**2)
    i_txz = p["IBxz"] + p["IHxz"] - mB * xB * zB - mH * xH * zH + mF * w * rF
    i_tzz = (p["IRxx"] + p["IBzz"] + p["IHzz"] + p["IFxx"]
             + mB * xB**2 + mH * xH**2 + mF * w**2)
    m_a = mH + mF
    x_a = (xH * mH + w * mF) / m_a
    z_a = (zH * mH - rF * mF) / m_a
    i_axx = p["IHxx"] + p["IFxx"] + mH * (zH - z_a) ** 2 + mF * (rF + z_a) ** 2
    i_axz = p["IHxz"] - mH * (xH - x_a) * (zH - z_a) + mF * (w - x_a) * (rF + z_a)
    i_azz = p["IHzz"] + p["IFxx"] + mH * (xH - x_a) ** 2 + mF * (w - x_a) ** 2
    u_a = (x_a - w - c) * cl - z_a * sl
    i_all = m_a * u_a**2 + i_axx * sl**2 + 2 * i_axz * sl * cl + i_azz * cl**2
    i_alx = -m_a * u_a * z_a + i_axx * sl + i_axz * cl
    i_alz = m_a * u_a * x_a + i_axz * sl + i_azz * cl
    mu = c / w * cl
    s_r, s_f = p["IRyy"] / rR, p["IFyy"] / rF
    s_t = s_r + s_f
    s_a = m_a * u_a + mu * m_t * x_t
    mass = np.array([[i_txx, i_alx + mu * i_txz],
                     [i_alx + mu * i_txz, i_all + 2 * mu * i_alz + mu**2 * i_tzz]])
    k0 = np.array([[m_t * z_t, -s_a], [-s_a, -s_a * sl]])
    k2 = np.array([[0.0, (s_t - m_t * z_t) * cl / w], [0.0, (s_a + s_f * sl) * cl / w]])
    c1 = np.array([[0.0, mu * s_t + s_f * cl + i_txz * cl / w - mu * m_t * z_t],
                   [-(mu * s_t + s_f * cl), i_alz * cl / w + mu * (s_a + i_tzz * cl / w)]])
    return mass, c1, k0, k2
