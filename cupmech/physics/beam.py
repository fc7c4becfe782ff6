"""Closed forms of a cantilever beam under a tip load (the references of the ANCF lip's tests):
small-deflection Euler-Bernoulli, the exact inextensible elastica, and the beam on a uniform
Winkler foundation."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["euler_bernoulli_tip_deflection", "elastica_tip", "winkler_cantilever_tip_deflection"]


def euler_bernoulli_tip_deflection(P: float, L: float, EI: float) -> float:
    """Small-deflection tip deflection of a cantilever under a tip load, ``P L^3/(3 EI)`` [m]."""
    return P * L**3 / (3.0 * EI)


def elastica_tip(P: float, L: float, EI: float):
    """Exact (inextensible elastica) tip displacement of a cantilever under a dead tip load.

    The load ``P`` [N] acts perpendicular to the undeformed beam. With the tip angle ``theta0``,
    ``k^2 = (1 + sin theta0)/2`` and ``sin phi1 = 1/(k sqrt 2)`` the elastica gives
    ``L sqrt(P/EI) = K(k) - F(phi1, k)`` (solved for ``theta0``), the transverse tip deflection
    ``v = sqrt(EI/P) [(K(k) - F(phi1, k)) - 2 (E(k) - E(phi1, k))]`` and the tip coordinate
    along the undeformed axis ``u = sqrt(2 EI sin(theta0)/P)`` (Bisshopp & Drucker, Q. Appl.
    Math. 3, 1945). Returns ``(v, L - u, theta0)`` [m, m, rad].
    """
    from scipy.optimize import brentq
    from scipy.special import ellipeinc, ellipe, ellipk, ellipkinc

    if P <= 0:
        return 0.0, 0.0, 0.0
    a = L * math.sqrt(P / EI)

    def lhs(th0):
        m = (1.0 + math.sin(th0)) / 2.0
        phi1 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
        return ellipk(m) - ellipkinc(phi1, m) - a

    th0 = brentq(lhs, 1e-12, math.pi / 2 - 1e-12, xtol=1e-15, rtol=1e-15)
    m = (1.0 + math.sin(th0)) / 2.0
    phi1 = math.asin(1.0 / math.sqrt(2.0 * m))
    kk = ellipk(m) - ellipkinc(phi1, m)
    ee = ellipe(m) - ellipeinc(phi1, m)
    v = math.sqrt(EI / P) * (kk - 2.0 * ee)
    u = math.sqrt(2.0 * EI * math.sin(th0) / P)
    return float(v), float(L - u), float(th0)


def winkler_cantilever_tip_deflection(P: float, L: float, EI: float, k: float) -> float:
    """Tip deflection [m] of a clamped-free beam on a uniform Winkler foundation ``k`` [N/m^2]
    under a transverse tip load ``P`` [N] (linear theory, Hetenyi 1946).

    Solves ``EI w'''' + k w = 0``, ``w(0) = w'(0) = 0``, ``w''(L) = 0``, ``EI w'''(L) = -P`` in
    the exact basis ``exp(+-beta x) (cos, sin)(beta x)``, ``beta = (k/(4 EI))^(1/4)``.
    """
    if k <= 0:
        return euler_bernoulli_tip_deflection(P, L, EI)
    b = (k / (4.0 * EI)) ** 0.25

    def basis(x):
        """Rows: w, w', w'', w''' of the 4 basis functions at x (scaled to avoid overflow)."""
        out = np.zeros((4, 4))
        for j, (sg, trig) in enumerate(((1, "c"), (1, "s"), (-1, "c"), (-1, "s"))):
            # f = exp(sg b (x - x_s)) * trig(b x), x_s = L for growing, 0 for decaying
            xs = L if sg > 0 else 0.0
            e = math.exp(sg * b * (x - xs))
            c, s = math.cos(b * x), math.sin(b * x)
            # derivatives of exp(sg b x) * (c or s): use complex form exp((sg + i) b x)
            z = complex(sg, 1.0) * b
            for d in range(4):
                val = (z**d) * e * complex(c, s)
                out[d, j] = val.real if trig == "c" else val.imag
        return out

    B0, BL = basis(0.0), basis(L)
    A = np.vstack([B0[0], B0[1], BL[2], EI * BL[3]])
    rhs = np.array([0.0, 0.0, 0.0, -P])
    C = np.linalg.solve(A, rhs)
    return float(BL[0] @ C)
