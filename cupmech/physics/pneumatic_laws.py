r"""Orifice and pump laws of the vacuum line (paper Sec. II-A/C, IV-A): closed forms over NumPy.

Pump curve
    A displacement (diaphragm) pump draws the volume flow, at the line's state,

    .. math:: Q(p_L) = Q_0\,\mathrm{clip}\!\left(1 - \frac{p_a - p_L}{\Delta p_{max}}, 0, 1\right),

    falling linearly from the free flow ``Q_0 = pump.free_flow`` at zero vacuum to zero at the
    shut-off vacuum ``Delta p_max = pump.max_vacuum`` (no back-flow through the pump's valves).
    The mass flow out of the line is ``rho_L Q = p_L Q / (R T)``. A sealed system therefore
    pumps down to ``p_L = p_a - Delta p_max``: the paper's measured -61.5 kPa (Sec. IV-A; pump
    nominal 60 kPa) is the *calibration target* of ``max_vacuum``, not a prediction.

Orifices (compressible, isentropic nozzle with discharge coefficient)
    .. math::

       \dot m = C_d A p_u \sqrt{\frac{2\gamma}{(\gamma-1) R T}
                \left(x^{2/\gamma} - x^{(\gamma+1)/\gamma}\right)},\qquad x = p_d/p_u,

    for ``x > x_c = (2/(gamma+1))^(gamma/(gamma-1)) = 0.528`` and the choked value
    ``C_d A p_u sqrt(gamma/(R T) (2/(gamma+1))^((gamma+1)/(gamma-1)))`` below it (e.g. Anderson,
    *Modern Compressible Flow*, Sec. 5.4; ISO 6358 with b = 0.528). The flow is signed (from
    the higher to the lower pressure). Because ``d mdot / d p`` is unbounded as ``x -> 1``, the
    curve is replaced for ``1 - x < eps_lin = 1e-3`` (|Delta p| < 100 Pa at 1 atm) by its chord
    through the origin, linear in ``Delta p`` (a laminar-like blend; continuous, finite slope).

    The trigger gap ``delta`` opens the area ``min(side_opening_area, 2 pi r_h max(delta, 0))``
    (:func:`trigger_area`).

The network's step kernels (:mod:`cupmech.model.pneumatics.kernels`) evaluate the same orifice
law per scalar; they read the flow function's break points below (``_XC``, ``_XL``, ``_PSI_C``,
``_PSI_L``, ``_C``, ``_E1``, ``_E2``, ``_EPS_LIN``) as compile-time constants, which is why this
module is part of the kernels' cache key (:data:`cupmech.model._jit.KERNEL_MODULES`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "R_AIR", "GAMMA_AIR", "CRITICAL_RATIO", "orifice_mass_flow", "orifice_mass_flow_derivatives",
    "pump_volume_flow", "trigger_area",
]

R_AIR = 287.05          #: specific gas constant of dry air [J/(kg K)]
GAMMA_AIR = 1.4         #: ratio of specific heats of air [1]
CRITICAL_RATIO = (2.0 / (GAMMA_AIR + 1.0)) ** (GAMMA_AIR / (GAMMA_AIR - 1.0))  #: 0.5283
_EPS_LIN = 1e-3         #: 1 - x below which the orifice curve is linear in the pressure drop


def _psi(x, gamma):
    """Flow function psi(x) (dimensionless) and d psi/dx for 0 < x <= 1 (x = p_d/p_u)."""
    xc = (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))
    c = 2.0 * gamma / (gamma - 1.0)
    psi_c = math.sqrt(gamma * (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (gamma - 1.0)))
    x = np.asarray(x, dtype=float)
    x_lin = 1.0 - _EPS_LIN
    psi_lin = math.sqrt(c * (x_lin ** (2.0 / gamma) - x_lin ** ((gamma + 1.0) / gamma)))
    xs = np.clip(x, xc, x_lin)
    a = xs ** (2.0 / gamma)
    b = xs ** ((gamma + 1.0) / gamma)
    root = np.sqrt(np.maximum(c * (a - b), 1e-300))
    dpsi_sub = c * ((2.0 / gamma) * a / xs - ((gamma + 1.0) / gamma) * b / xs) / (2.0 * root)
    psi = np.where(x <= xc, psi_c, np.where(x >= x_lin, psi_lin * (1.0 - x) / _EPS_LIN, root))
    dpsi = np.where(x <= xc, 0.0, np.where(x >= x_lin, -psi_lin / _EPS_LIN, dpsi_sub))
    return psi, dpsi


_G = GAMMA_AIR
_XC = CRITICAL_RATIO
_C = 2.0 * _G / (_G - 1.0)
_E1, _E2 = 2.0 / _G, (_G + 1.0) / _G
_PSI_C = math.sqrt(_G * (2.0 / (_G + 1.0)) ** ((_G + 1.0) / (_G - 1.0)))
_XL = 1.0 - _EPS_LIN
_PSI_L = math.sqrt(_C * (_XL**_E1 - _XL**_E2))


def orifice_mass_flow(p_up, p_dn, area, cd, temperature, *, gamma: float = GAMMA_AIR, R: float = R_AIR):
    """Signed mass flow [kg/s] through an orifice from ``p_up`` to ``p_dn`` [Pa].

    Positive when ``p_up > p_dn``; the formula is applied with the roles swapped otherwise.
    ``area`` [m^2], ``cd`` discharge coefficient [1], ``temperature`` of the upstream gas [K].
    See the module docstring for the formula (choked below x = 0.528, linear blend for
    ``1 - x < 1e-3``).
    """
    return orifice_mass_flow_derivatives(p_up, p_dn, area, cd, temperature, gamma=gamma, R=R)[0]


def orifice_mass_flow_derivatives(p_up, p_dn, area, cd, temperature, *, gamma: float = GAMMA_AIR,
                                  R: float = R_AIR):
    """``(mdot, d mdot/d p_up, d mdot/d p_dn)`` of :func:`orifice_mass_flow` [kg/s, kg/(s Pa)]."""
    p1 = np.asarray(p_up, dtype=float)
    p2 = np.asarray(p_dn, dtype=float)
    fwd = p1 >= p2
    hi = np.where(fwd, p1, p2)
    lo = np.where(fwd, p2, p1)
    hi_safe = np.maximum(hi, 1e-300)
    x = lo / hi_safe
    psi, dpsi = _psi(x, gamma)
    g = np.asarray(cd, dtype=float) * np.asarray(area, dtype=float) / math.sqrt(R * temperature)
    m = g * hi * psi
    dm_dhi = g * (psi - x * dpsi)        # d(hi psi(lo/hi))/d hi
    dm_dlo = g * dpsi                    # d(hi psi(lo/hi))/d lo
    sign = np.where(fwd, 1.0, -1.0)
    mdot = sign * m
    d_up = np.where(fwd, dm_dhi, -dm_dlo)
    d_dn = np.where(fwd, dm_dlo, -dm_dhi)
    if np.ndim(mdot) == 0:
        return float(mdot), float(d_up), float(d_dn)
    return mdot, d_up, d_dn


def pump_volume_flow(p_line, free_flow: float, max_vacuum: float, ambient_pressure: float):
    """Pump suction volume flow [m^3/s] at line pressure ``p_line`` [Pa] (linear pump curve)."""
    vac = ambient_pressure - np.asarray(p_line, dtype=float)
    q = free_flow * np.clip(1.0 - vac / max_vacuum, 0.0, 1.0)
    return float(q) if np.ndim(q) == 0 else q


def trigger_area(gap, r_h: float, side_opening_area: float):
    """Trigger flow area [m^2] = ``min(side_opening_area, 2 pi r_h max(gap, 0))``."""
    g = np.maximum(np.asarray(gap, dtype=float), 0.0)
    a = np.minimum(side_opening_area, 2.0 * math.pi * r_h * g)
    return float(a) if np.ndim(a) == 0 else a
