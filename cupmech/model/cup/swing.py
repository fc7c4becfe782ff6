"""The free lip edges' inertial swing (the ANCF lip's first mode, ``model.reduced_lip
.swing``) and a free edge's gap with its swing added."""

from __future__ import annotations

import math

from cupmech.model._jit import njit
from cupmech.model.cup.slots import (S_EDGE0, S_GAP0, S_SW_E0, S_SW_INIT, S_SW_V, _C_H_L, _C_R0,
    _C_R_TIP, _C_SW_NN, _C_SW_NU, _C_SW_UN, _C_SW_UU, _C_SW_W, _C_SW_Z)


@njit
def _lip_swing(cst, s, ox, oy, nx, ny, vx, vy, om, dt):
    """Advance the inertial swing of a cup's two lip edges by ``dt`` [s].

    The massless PRB lip sits where its spring puts it; the ANCF lip has mass and swings when
    its holder is decelerated by an impact (a free edge of a tilted cup can reach the surface
    that way: 0.3-0.5 mm at 1500 m/s^2, the MD-Gripper's neighbouring cup). Each edge's tip
    deviation ``e`` from where the massless lip puts it (side frame: ``u_s`` radial out, ``n``
    axial towards the surface) is one mode of the lip,
    ``e'' + 2 zeta w e' + w^2 (e - C a_l) = 0``, with the ANCF lip's frequency ``w``, damping
    ``zeta`` and static compliance ``C`` [s^2] under a uniform acceleration load ``a_l = -a_P``
    (:func:`cupmech.model.lipfit.swing_from_full`); ``a_P`` is the acceleration of the lip's mid
    point carried rigidly by the holder, ``a_B + alpha x r - om^2 r`` (``r``: from the body's
    centre, ``(ox, oy)`` to the mouth centre plus the mid point's offset; global). The call at
    time t gets the holder's velocity ``(vx, vy, om)`` at t and advances the mode over the step
    ``dt`` that ends at t with that step's mean acceleration (the difference quotient of the
    velocities), exactly for a load held over the step: second order in ``dt``. Gravity on the
    lip (4 um of sag) is left out, as in the lip tables. Edges in contact reset their mode
    (:func:`_swing_reset`): the contact law holds them."""
    w = cst[_C_SW_W]
    if w <= 0.0:
        return
    if s[S_SW_INIT] == 0.0:
        s[S_SW_V], s[S_SW_V + 1], s[S_SW_V + 2] = vx, vy, om
        s[S_SW_INIT] = 1.0
        return
    ax = (vx - s[S_SW_V]) / dt
    ay = (vy - s[S_SW_V + 1]) / dt
    al = (om - s[S_SW_V + 2]) / dt
    s[S_SW_V], s[S_SW_V + 1], s[S_SW_V + 2] = vx, vy, om
    z = cst[_C_SW_Z]
    sig = z * w
    wd = w * math.sqrt(1.0 - z * z)
    ex = math.exp(-sig * dt)
    co = math.cos(wd * dt)
    si = math.sin(wd * dt)
    ux, uy = -ny, nx
    r_m = 0.5 * (cst[_C_R0] + cst[_C_R_TIP])
    h_m = 0.5 * cst[_C_H_L]
    for k in range(2):
        sg = 1.0 if k == 0 else -1.0
        rx = ox + sg * r_m * ux - h_m * nx
        ry = oy + sg * r_m * uy - h_m * ny
        apx = ax - al * ry - om * om * rx
        apy = ay + al * rx - om * om * ry
        lu = -(apx * sg * ux + apy * sg * uy)
        ln = -(apx * nx + apy * ny)
        i = S_SW_E0 + 4 * k
        for m in range(2):
            xs = (cst[_C_SW_UU] * lu + cst[_C_SW_UN] * ln) if m == 0 else (cst[_C_SW_NU] * lu + cst[_C_SW_NN] * ln)
            d0 = s[i + m] - xs
            v0 = s[i + 2 + m]
            s[i + m] = xs + ex * (d0 * co + (v0 + sig * d0) / wd * si)
            s[i + 2 + m] = ex * (v0 * co - (sig * v0 + w * w * d0) / wd * si)


@njit
def _swing_dy(s, k, au, an):
    """Height change [m] of lip edge ``k``'s tip by its swing (``(au, an)``: the heights of the
    side frame's unit vectors)."""
    i = S_SW_E0 + 4 * k
    return au * s[i] + an * s[i + 1]


@njit
def _swing_touch(s, k, au, an, deficit):
    """A swinging edge meets the surface: move it up by ``deficit`` [m] and stop its motion into
    the surface (an inelastic touch)."""
    i = S_SW_E0 + 4 * k
    s[i] += deficit * au
    s[i + 1] += deficit * an
    vn = au * s[i + 2] + an * s[i + 3]
    if vn < 0.0:
        s[i + 2] -= vn * au
        s[i + 3] -= vn * an


@njit
def _swing_reset(s, k):
    i = S_SW_E0 + 4 * k
    s[i] = s[i + 1] = s[i + 2] = s[i + 3] = 0.0


@njit
def _free_edge(s, k, h, au, an, rough):
    """Lip edge ``k`` off the contact law at the height ``h`` [m] of its (rest or steepened) face:
    its swing added, a swing reaching the surface touching it (:func:`_swing_touch`); sets the
    edge's gap and flag and returns whether it is on the surface (within ``rough``)."""
    g = h + _swing_dy(s, k, au, an)
    if g < 0.0:
        _swing_touch(s, k, au, an, -g)
        g = 0.0
    s[S_GAP0 + k] = g
    on = g <= rough
    s[S_EDGE0 + k] = 1.0 if on else 0.0
    return on
