"""Chamber geometry of the reduced cup: the truncated cone, the section volume of the
pseudo-rigid lips (the full model's ANCF chamber on the PRB lip, revolved by Pappus) and the
mouth's leak area from the edge gaps."""

from __future__ import annotations

from typing import TYPE_CHECKING

import math

from cupmech.model._jit import njit
from cupmech.model.cup.packing import _packed
from cupmech.model.cup.slots import (S_GAP0, _C_COS_A0, _C_H_L, _C_L, _C_MOUTH, _C_R0, _C_RHO,
    _C_R_TIP, _C_SIN_A0, _C_TIP_OFF, _C_V_DEAD)

if TYPE_CHECKING:
    from cupmech.model.cup.constants import CupConstants
    from cupmech.model.cup.state import CupState


@njit
def _cone_volume(cst, h):
    r0, r1 = cst[_C_R0], cst[_C_R_TIP]
    return math.pi * h / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)


@njit
def _pappus_edge(ax0, ay0, nx, ny, x0, y0, x1, y1):
    """One edge's term of pi * integral of r dA over a polygon (times 6 / pi), r the distance
    from the axis through (ax0, ay0) along (nx, ny) (the kernel of
    :func:`cupmech.model.lip._volumes`)."""
    dxi, dyi = x0 - ax0, y0 - ay0
    dxj, dyj = x1 - ax0, y1 - ay0
    ri = abs(dxi * ny - dyi * nx)
    rj = abs(dxj * ny - dyj * nx)
    return (ri + rj) * (ri * (dxj * nx + dyj * ny) - rj * (dxi * nx + dyi * ny))


#: samples of a lip side's centre line in the section volume
_N_SEC = 8


@njit
def _bezier(u, x0, y0, x1, y1, x2, y2):
    """Point at ``u`` in [0, 1] of the quadratic Bezier with control points 0, 1, 2."""
    w0, w1, w2 = (1.0 - u) * (1.0 - u), 2.0 * u * (1.0 - u), u * u
    return w0 * x0 + w1 * x1 + w2 * x2, w0 * y0 + w1 * y1 + w2 * y2


@njit
def _seal_parameter(ry, pvy, ty, off):
    """Bezier parameter ``u`` in [0, 1] where a lip's outer face first reaches the surface, or 1
    (closed at the edge) when it does not touch.

    The lip's centre line is the quadratic Bezier root -> tip with the PRB pivot as control
    point (clamped along the undeformed lip at the root, along the pivot-tip link at the tip);
    its outer-face gap ``g(u) = A u^2 + B u + G0`` is quadratic in ``u``: the seal line is its
    first root in [0, 1] (it moves continuously with the lip)."""
    qa = ry - 2.0 * pvy + ty
    qb = 2.0 * (pvy - ry)
    g0 = ry - off
    u_end = -1.0
    if g0 <= 0.0:
        u_end = 0.0
    elif abs(qa) < 1e-12:
        if qb < 0.0 and -g0 / qb <= 1.0:
            u_end = -g0 / qb
    else:
        disc = qb * qb - 4.0 * qa * g0
        if disc >= 0.0:
            sq = math.sqrt(disc)
            u1, u2 = (-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)
            if u1 > u2:
                u1, u2 = u2, u1
            if 0.0 <= u1 <= 1.0:
                u_end = u1
            elif 0.0 <= u2 <= 1.0:
                u_end = u2
    if u_end < 0.0:
        # not touching: closed at the edge (the ANCF read-out closes at the lowest sample,
        # which jumps between root and edge when a lip lies parallel to the surface, as the
        # high side of a cup tilted by the lip's cone angle complement does)
        u_end = 1.0
    return u_end


@njit
def _side_volume(cst, a0x, a0y, nx, ny, s_hit, sg, b):
    """Chamber volume [m^3] of lip side ``sg`` (+1 / -1) at the deflection ``b`` [rad]: the
    half-section to the seal line revolved by half a turn, capped at the mouth closure plus the
    cylinder under the mouth (:func:`_section_volume`; root plane centre ``(a0x, a0y)``, the axis
    meeting the surface at ``s_hit`` along it, or <= 0)."""
    ux, uy = -ny, nx
    r0, rho, off = cst[_C_R0], cst[_C_RHO], cst[_C_TIP_OFF]
    sa0, ca0 = cst[_C_SIN_A0], cst[_C_COS_A0]
    Lp = cst[_C_L] - rho
    cap_h = off + cst[_C_L]
    usx, usy = sg * ux, sg * uy
    ex, ey = sa0 * usx + ca0 * nx, sa0 * usy + ca0 * ny
    fx, fy = ca0 * usx - sa0 * nx, ca0 * usy - sa0 * ny
    rx, ry = a0x + r0 * usx, a0y + r0 * usy
    pvx, pvy = rx + Lp * ex, ry + Lp * ey
    cb, sb = math.cos(b), math.sin(b)
    tx, ty = pvx + rho * (ex * cb + fx * sb), pvy + rho * (ey * cb + fy * sb)
    u_end = _seal_parameter(ry, pvy, ty, off)
    # cap: the whole lip closed on the axis at the mouth plus the cylinder under the mouth
    zt = (tx - a0x) * nx + (ty - a0y) * ny
    mx, my = a0x + zt * nx, a0y + zt * ny
    r_e = abs((tx - a0x) * ny - (ty - a0y) * nx)
    acc_cap = _pappus_edge(a0x, a0y, nx, ny, a0x, a0y, rx, ry)
    acc = acc_cap
    lx, ly = rx, ry
    kx, ky = rx, ry
    for i in range(1, _N_SEC + 1):
        qx, qy = _bezier(i / _N_SEC, rx, ry, pvx, pvy, tx, ty)
        acc_cap += _pappus_edge(a0x, a0y, nx, ny, lx, ly, qx, qy)
        lx, ly = qx, qy
        # the chamber's lip: the same number of samples up to u_end
        qx, qy = _bezier(u_end * i / _N_SEC, rx, ry, pvx, pvy, tx, ty)
        acc += _pappus_edge(a0x, a0y, nx, ny, kx, ky, qx, qy)
        kx, ky = qx, qy
    acc_cap += _pappus_edge(a0x, a0y, nx, ny, tx, ty, mx, my) + _pappus_edge(a0x, a0y, nx, ny, mx, my, a0x, a0y)
    cap = math.pi * abs(acc_cap) / 6.0 + 0.5 * math.pi * r_e * r_e * cap_h
    xsx, xsy = kx, ky
    if s_hit > 0.0:
        hx, hy = a0x + s_hit * nx, a0y + s_hit * ny
        acc += _pappus_edge(a0x, a0y, nx, ny, xsx, xsy, xsx, 0.0)
        acc += _pappus_edge(a0x, a0y, nx, ny, xsx, 0.0, hx, hy)
        acc += _pappus_edge(a0x, a0y, nx, ny, hx, hy, a0x, a0y)
    else:
        z = (xsx - a0x) * nx + (xsy - a0y) * ny
        hx, hy = a0x + z * nx, a0y + z * ny
        acc += _pappus_edge(a0x, a0y, nx, ny, xsx, xsy, hx, hy)
        acc += _pappus_edge(a0x, a0y, nx, ny, hx, hy, a0x, a0y)
    v = math.pi * abs(acc) / 6.0
    return v if v < cap else cap


@njit
def _section_volume(cst, Cx, Cy, nx, ny, b0, b1):
    """Chamber volume [m^3] of a reduced cup from its pseudo-rigid lip sections, defined as the
    full model's (:func:`cupmech.model.lip._chamber_half_volumes`): per side the half-section
    bounded by the holder face (axis to root), the lip centre line (the quadratic Bezier from
    the root to the tip at the deflection ``b0`` / ``b1`` [rad] with the PRB pivot as control
    point) to where its outer face first reaches the surface y = 0 (found exactly on the
    quadratic; a lip not touching is closed at its edge, where the full model takes its lowest
    sample), the surface to the axis and the axis, revolved by half a
    turn (Pappus); capped at the mouth closure plus a cylinder of height t/2 + L under the
    mouth; plus the trigger-cup interior. Mouth centre (Cx, Cy), outward axis (nx, ny)."""
    h_l = cst[_C_H_L]
    a0x, a0y = Cx - h_l * nx, Cy - h_l * ny
    s_hit = -a0y / ny if abs(ny) > 0.1 else -1.0
    vol = cst[_C_V_DEAD]
    vol += _side_volume(cst, a0x, a0y, nx, ny, s_hit, 1.0, b0)
    vol += _side_volume(cst, a0x, a0y, nx, ny, s_hit, -1.0, b1)
    return vol


@njit
def _leak_area(cst, s, rough):
    g = 0.0
    for k in range(2):
        ge = s[S_GAP0 + k] - rough
        if ge > 0.0:
            g += ge
    a = math.pi * cst[_C_R_TIP] * g
    return a if a < cst[_C_MOUTH] else cst[_C_MOUTH]


def leak_area(c: CupConstants, st: CupState, rough: float) -> float:
    """Leak area [m^2] of the mouth from the two edge gaps: ``pi R_tip (g_+ + g_-)``, capped."""
    return float(_leak_area(_packed(c)[0], st.s, float(rough)))
