"""Lip laws of the reduced (pseudo-rigid) lip: the ANCF table's static edge force and
vacuum share (by the lip's angle with the seal-first table), the free lip's equilibrium under the
vacuum (PRB spring and hoop stiffness, or the table's free reach) and the heights of its outer
face."""

from __future__ import annotations

from typing import TYPE_CHECKING

import math

from cupmech.model._jit import njit
from cupmech.model.cup.packing import _packed
from cupmech.model.cup.table import _interp
from cupmech.model.cup.slots import (_C_ALPHA0, _C_B_MIN, _C_COS_A0, _C_HAS_TDP, _C_H_L, _C_K_B,
    _C_K_H, _C_L, _C_LB_B0, _C_LB_DB, _C_LB_N, _C_LB_ROW, _C_R0, _C_RHO, _C_SIN_A0, _C_TIP_OFF,
    _C_W_P)

if TYPE_CHECKING:
    from cupmech.model.cup.constants import CupConstants


def lip_normal_force(c: CupConstants, depth: float) -> float:
    """Static normal force [N] of one lip edge of an aligned cup pressed by ``depth`` [m], no
    vacuum: the lip table's."""
    if depth <= 0.0:
        return 0.0
    return _interp(c.tab_d, c.tab_n, depth)


@njit
def _free_lip_angle(cst, m_p):
    if m_p <= 0.0:
        return 0.0
    a0, sa0, Kb, Kh = cst[_C_ALPHA0], cst[_C_SIN_A0], cst[_C_K_B], cst[_C_K_H]
    lo, hi = cst[_C_B_MIN], 0.0
    if Kb * lo + Kh * (math.sin(a0 + lo) - sa0) * math.cos(a0 + lo) + m_p >= 0.0:
        return lo
    b = -m_p / (Kb + Kh * cst[_C_COS_A0] * cst[_C_COS_A0])
    if b < lo:
        b = 0.5 * lo
    for _ in range(30):
        a = a0 + b
        sa, ca = math.sin(a), math.cos(a)
        f = Kb * b + Kh * (sa - sa0) * ca + m_p
        if f > 0.0:
            hi = b
        else:
            lo = b
        d = Kb + Kh * (ca * ca - (sa - sa0) * sa)
        bn = b - f / d if d > 0.0 else 0.5 * (lo + hi)
        if not (lo < bn < hi):
            bn = 0.5 * (lo + hi)
        if abs(bn - b) < 1e-10:
            return bn
        b = bn
    return b


def free_lip_angle(c: CupConstants, m_p: float) -> float:
    """Deflection ``b`` [rad] (<= 0: steepened) of a free lip edge loaded by the pressure moment
    ``m_p`` [N m] about its PRB pivot: ``K_b b + K_h (sin a - sin a0) cos a + m_p = 0`` with
    ``a = a0 + b``, bounded by the cup axis (``a >= 0``). The left side increases with ``b`` on
    ``[-a0, 0]``, so a bracketed Newton iteration converges."""
    return float(_free_lip_angle(_packed(c)[0], float(m_p)))


@njit
def _pressure_length(cst, tab_d, ey, d):
    """Pressure length [m] of a lip edge at the penetration ``d`` [m] of its rest face whose lip
    meets the surface at ``beta = asin(-ey)``: the aligned cup's ``pressure_length_m``, for a lip
    steeper than the aligned cup's scaled by the seal-first table's ratio (its rows by angle,
    :func:`_by_angle`) to the aligned angle's row; unscaled without the seal-first table."""
    nb = int(cst[_C_LB_N])
    la = _interp(tab_d[0], tab_d[2], d)
    if nb == 0:
        return la
    ey_a = -cst[_C_COS_A0]
    if ey >= ey_a:
        return la
    ref = _by_angle(tab_d, int(cst[_C_LB_ROW]), nb, cst[_C_LB_B0], cst[_C_LB_DB], ey_a, d)
    if ref <= 0.0:
        return la
    return la * _by_angle(tab_d, int(cst[_C_LB_ROW]), nb, cst[_C_LB_B0], cst[_C_LB_DB], ey, d) / ref


@njit
def _free_angle(cst, tab_d, tab_p, dp):
    """``(b_free, m_p)``: the free equilibrium angle [rad] (<= 0, steepened) of a lip edge under
    the chamber vacuum ``dp`` [Pa] and the pressure moment [N m] about the PRB pivot (0 with
    the ANCF reach table)."""
    if dp <= 0.0:
        return 0.0, 0.0
    rho, a0, b_min = cst[_C_RHO], cst[_C_ALPHA0], cst[_C_B_MIN]
    if cst[_C_HAS_TDP] != 0.0:
        # the ANCF lip's free axial reach under the vacuum (table), as a PRB steepening
        np_ = tab_p.shape[1]
        e = _interp(tab_p[0], tab_p[1], dp) if dp < tab_p[0, np_ - 1] else tab_p[1, np_ - 1]
        ca = cst[_C_COS_A0] + e / rho
        b_free = (math.acos(ca) if ca < 1.0 else 0.0) - a0
        if b_free < b_min:
            b_free = b_min
        return b_free, 0.0
    # without a reach table: the pressure moment about the PRB pivot whose tip share at rest is
    # the table's dp w l(0)
    m_p = dp * cst[_C_W_P] * (tab_d[2, 0] * rho * cst[_C_SIN_A0])
    return _free_lip_angle(cst, m_p), m_p


@njit
def _by_angle(tab_d, r0, nb, b0, db, ey, d):
    """Rows ``r0 .. r0 + nb - 1`` of ``tab_d`` (a quantity over the depths at the lip angles
    ``b0 + i db``) at the depth ``d`` [m] and the angle ``beta = asin(-ey)`` at which the lip
    meets the surface: linear between the angles, clamped at their ends."""
    x = (math.asin(min(max(-ey, -1.0), 1.0)) - b0) / db
    if x <= 0.0:
        return _interp(tab_d[0], tab_d[r0], d)
    if x >= nb - 1:
        return _interp(tab_d[0], tab_d[r0 + nb - 1], d)
    i = int(x)
    f = x - i
    return (1.0 - f) * _interp(tab_d[0], tab_d[r0 + i], d) + f * _interp(tab_d[0], tab_d[r0 + i + 1], d)


@njit
def _lip_heights(cst, Cy, nx, ny, sg):
    """Heights of lip side ``sg`` (+1 / -1) of a cup with mouth centre height ``Cy`` and outward
    axis (nx, ny): ``(ry, ey, fy, py)`` = the root's height [m], the height components of the
    undeformed lip's direction e and of its normal f = de/dalpha [1], and the height [m] of the
    outer face at the PRB pivot. The lip tip's outer face at deflection b stands at
    ``py + rho (ey cos b + fy sin b)``."""
    usy = sg * nx                      # u = (-ny, nx): its height component is nx
    sa0, ca0 = cst[_C_SIN_A0], cst[_C_COS_A0]
    ry = Cy - cst[_C_H_L] * ny + cst[_C_R0] * usy
    ey = sa0 * usy + ca0 * ny
    fy = ca0 * usy - sa0 * ny
    py = ry + (cst[_C_L] - cst[_C_RHO]) * ey - cst[_C_TIP_OFF]
    return ry, ey, fy, py


@njit
def _steep_face_height(cst, Cy, nx, ny, k, b):
    """Height [m] above the surface y = 0 of the outer face at lip edge ``k``'s tip when the
    lip is turned by ``b`` [rad] about its PRB pivot (``b < 0``: steepened by the vacuum, the
    free equilibrium of :func:`_free_angle`); ``b = 0`` gives the rest face height."""
    _, ey, fy, py = _lip_heights(cst, Cy, nx, ny, 1.0 if k == 0 else -1.0)
    return py + cst[_C_RHO] * (ey * math.cos(b) + fy * math.sin(b))


@njit
def _free_face_height(cst, Cy, nx, ny, k, b_free, h_rest):
    """Leak height [m] of a free lip edge ``k`` whose rest face stands ``h_rest`` above the
    surface: with a vacuum-steepened lip (``b_free < 0``) its steepened face's
    (:func:`_steep_face_height`, as the ANCF lip's lowest point), else ``h_rest``."""
    if b_free < 0.0:
        return _steep_face_height(cst, Cy, nx, ny, k, b_free)
    return h_rest
