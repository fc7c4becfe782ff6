"""One reduced cup's contact forces on its carrying body (the lip edges, the holder rims and
stop, the trigger), in named steps on the packed constants and the cup's state row."""

from __future__ import annotations

import math
from collections import namedtuple

from cupmech.model._jit import njit
from cupmech.model.cup.chamber import _cone_volume, _section_volume
from cupmech.model.cup.constants import CupConstants
from cupmech.model.cup.contact import _friction, _lip_tip_contact, _release_contacts, _trigger_gap
from cupmech.model.cup.lips import _free_angle, _free_face_height, _lip_heights, _pressure_length
from cupmech.model.cup.packing import _packed
from cupmech.model.cup.state import CupState
from cupmech.model.cup.swing import _free_edge, _swing_reset
from cupmech.model.cup.table import _interp
from cupmech.model.cup.slots import (S_DELTA, S_DEPTH, S_DP, S_EDGE0, S_EDGE1, S_FN_EDGE0,
    S_FN_EDGE1, S_F_NORMAL, S_F_TRIG, S_GAP0, S_GAP1, S_LIP_A0, S_RIM_A0, S_SEALED, S_TILT,
    S_TIPX0, S_TRIG_A, S_TRIG_ON, S_VOLUME, S_XA0, _C_B_MAX, _C_COS_A0, _C_C_LIP, _C_C_RIM,
    _C_C_STOP, _C_C_TRIG, _C_H_L, _C_K_RIM, _C_K_STOP, _C_K_TRIG, _C_L, _C_P_CENTRE, _C_R0,
    _C_RECESS, _C_RHO, _C_R_TIP, _C_SIN_A0, _C_STOP_D, _C_TIP_OFF, _C_T_LIP, _C_VOL_SECTION,
    _C_V_DEAD, _C_W_P)


#: the cup's placement in the surface frame: mouth centre (Cx, Cy) [m] and the outward cup
#: direction n_c (nx, ny), unit
Pose = namedtuple("Pose", "Cx Cy nx ny")
#: the carrying body's centre of mass: position (x, y) [m], velocity (vx, vy) [m/s] and angular
#: velocity om [rad/s], surface frame
Body = namedtuple("Body", "x y vx vy om")
#: friction coefficient mu [1], stick-spring stiffness kt [N/m] and damping ct [N s/m], the
#: roughness gap rough [m] and the time step dt [s]
Contact = namedtuple("Contact", "mu kt ct rough dt")


@njit
def _rest_heights(cst, s, p):
    """``(t0p, t0m, rbase, drim, qy)``: the rest heights [m] of the two lip edges' outer faces
    (+, -), the holder face's height at the axis and the roots' offset from it, and the trigger
    tip's height. Sets the rest gaps and the cone's volume, depth and the tilt."""
    nx, ny = p.nx, p.ny
    uy = nx
    R_tip, r0, h_l = cst[_C_R_TIP], cst[_C_R0], cst[_C_H_L]
    dtip = R_tip * uy
    # heights of the lips' outer faces at the edge (half a wall below the centre line)
    off = cst[_C_TIP_OFF]
    t0p = p.Cy + dtip - off
    t0m = p.Cy - dtip - off
    drim = r0 * uy
    rbase = p.Cy - h_l * ny
    qy = p.Cy - cst[_C_RECESS] * ny
    s[S_GAP0] = t0p
    s[S_GAP1] = t0m
    # chamber: truncated cone from the root plane to the surface along the axis
    cny = -ny if ny < -1e-6 else 1e-6
    hc = rbase / cny
    if hc > h_l:
        hc = h_l
    elif hc < 0.0:
        hc = 0.0
    s[S_VOLUME] = _cone_volume(cst, hc) + cst[_C_V_DEAD]
    s[S_DEPTH] = h_l - hc + cst[_C_TIP_OFF]
    s[S_TILT] = math.atan2(nx, -ny)
    return t0p, t0m, rbase, drim, qy


@njit
def _all_free(cst, s, p, b_free, t0p, t0m, rough, vol_section):
    """Nothing touches: the edges' gaps from their (rest or steepened) faces, no forces."""
    if vol_section:
        s[S_VOLUME] = _section_volume(cst, p.Cx, p.Cy, p.nx, p.ny, b_free, b_free)
    _release_contacts(s)
    uy = p.nx
    e0 = _free_edge(s, 0, _free_face_height(cst, p.Cy, p.nx, p.ny, 0, b_free, t0p), uy, p.ny, rough)
    e1 = _free_edge(s, 1, _free_face_height(cst, p.Cy, p.nx, p.ny, 1, b_free, t0m), -uy, p.ny, rough)
    s[S_SEALED] = 1.0 if (e0 and e1) else 0.0
    s[S_F_TRIG] = s[S_DELTA] = s[S_F_NORMAL] = 0.0
    s[S_FN_EDGE0] = s[S_FN_EDGE1] = 0.0


@njit
def _tip_angle(cst, py, ey, fy, b_free):
    """Deflection ``b >= b_free`` [rad] (b > 0 flattens, b < 0 steepens) that puts a lip tip on
    the surface, ``py + rho (ey cos b + fy sin b) = 0`` (f = de/dalpha): the root nearest
    ``b_free``, bounded by ``b_max``."""
    rho = cst[_C_RHO]
    chi = math.atan2(fy, ey)
    cc = -py / rho
    if cc > 1.0:
        cc = 1.0
    elif cc < -1.0:
        cc = -1.0
    ac = math.acos(cc)
    lo = b_free - 1e-12
    b1 = (chi - ac + math.pi) % (2.0 * math.pi) - math.pi
    b2 = (chi + ac + math.pi) % (2.0 * math.pi) - math.pi
    if b1 < lo:
        b = b2 if b2 >= lo else b_free
    elif b2 < lo:
        b = b1
    else:
        b = b1 if b1 < b2 else b2
    if b < b_free:
        b = b_free
    if b > cst[_C_B_MAX]:
        b = cst[_C_B_MAX]
    return b


@njit
def _tip_x(cst, p, sg, b):
    """Tangential position [m] of lip side ``sg``'s tip turned by ``b`` [rad] about its PRB pivot."""
    usx = sg * -p.ny
    sa0, ca0 = cst[_C_SIN_A0], cst[_C_COS_A0]
    rx = p.Cx + cst[_C_R0] * usx - cst[_C_H_L] * p.nx
    ex = sa0 * usx + ca0 * p.nx
    px = rx + (cst[_C_L] - cst[_C_RHO]) * ex
    cb, sb = math.cos(b), math.sin(b)
    fx = ca0 * usx - sa0 * p.nx
    return px + cst[_C_RHO] * (ex * cb + fx * sb)


@njit
def _edge_normal_force(cst, tab_d, ey, t0y, ty_free, b_free, dp):
    """``(n0, inset)``: an edge's static normal force [N] from the ANCF lip's characteristic at
    the rest face's penetration ``-t0y`` plus its vacuum share, and how far inside the edge [m]
    that force acts. A steepened (vacuum-pulled) edge short of the surface carries the pressure
    share in proportion to how far it reaches past it."""
    w_p = cst[_C_W_P]
    pen_d = -t0y
    if pen_d >= 0.0:
        l_p = _pressure_length(cst, tab_d, ey, pen_d)
        n_el = _interp(tab_d[0], tab_d[1], pen_d)
        n_p = dp * w_p * l_p
        n0 = n_el + n_p
    else:
        l_p = _pressure_length(cst, tab_d, ey, 0.0)
        ext = t0y - ty_free if b_free < 0.0 else 0.0
        n_p = dp * w_p * l_p * (1.0 - t0y / ext) if ext > 0.0 else 0.0
        n0 = n_p
    # the vacuum share acts on the lip's outer face along the pressure length l_p from the edge
    # inwards: its resultant sits p_centre * l_p inside the edge
    inset = 0.0
    if n_p > 0.0 and n0 > 0.0:
        inset = cst[_C_P_CENTRE] * l_p * (n_p / n0)
    return n0, inset


@njit
def _lip_edge(cst, tab_d, s, k, p, b, c, dp, b_free, reach_p, t0y, F):
    """Lip edge ``k`` (rest face height ``t0y`` [m]): free (a gap) or on the surface (the lip
    law and the tip's friction). Returns ``(b_k, rim, F)``: its deflection [rad] for the section
    volume, whether its holder rim is evaluated (not for a steepened edge out of reach) and the
    resultant ``F = (Fx, Fy, M, Fn)`` with its loads added."""
    sg = 1.0 if k == 0 else -1.0
    ia = S_LIP_A0 + 2 * k
    if t0y >= reach_p:
        s[ia + 1] = 0.0
        _free_edge(s, k, _free_face_height(cst, p.Cy, p.nx, p.ny, k, b_free, t0y), sg * p.nx, p.ny, c.rough)
        return b_free, True, F
    rho = cst[_C_RHO]
    _, ey, fy, py = _lip_heights(cst, p.Cy, p.nx, p.ny, sg)
    ty_free = 0.0
    if b_free < 0.0:
        # free, vacuum-loaded edge: steepened to b_free
        ty_free = py + rho * (ey * math.cos(b_free) + fy * math.sin(b_free))
    if b_free < 0.0 and ty_free >= 0.0:
        # out of reach -> a leak gap
        s[ia + 1] = 0.0
        _free_edge(s, k, ty_free, sg * p.nx, p.ny, c.rough)
        return b_free, False, F
    _swing_reset(s, k)
    s[S_EDGE0 + k] = 1.0
    if t0y > 0.0:
        s[S_GAP0 + k] = 0.0          # a steepened edge on the surface seals
    bk = _tip_angle(cst, py, ey, fy, b_free)
    tx = _tip_x(cst, p, sg, bk)
    t0x = p.Cx + sg * cst[_C_R_TIP] * -p.ny
    vty = b.vy + b.om * (t0x - b.x)
    n0, inset = _edge_normal_force(cst, tab_d, ey, t0y, ty_free, b_free, dp)
    n0 -= cst[_C_C_LIP] * vty
    # (the ANCF lip has no flattening stop: it bends past the holder face with the table's
    # force until the holder rim meets it)
    if s[ia + 1] != 0.0:
        vtx = (tx - s[S_TIPX0 + k]) / c.dt
    else:
        vtx = b.vx - b.om * (0.0 - b.y)
    s[S_TIPX0 + k] = tx
    fn, ft = _lip_tip_contact(s, ia, tx, vtx, n0, c.mu, c.kt, c.ct)
    s[S_FN_EDGE0 + k] = fn
    # the normal force's line of action: the edge, or inside it by the vacuum share's inset
    # (towards the cup axis along the surface)
    xa = tx
    if inset > 0.0:
        xa = tx - inset if tx > p.Cx else tx + inset
    s[S_XA0 + k] = xa
    Fx, Fy, M, Fn = F
    Fx += ft
    Fy += fn
    Fn += fn
    M += (xa - b.x) * fn + b.y * ft
    return bk, True, (Fx, Fy, M, Fn)


@njit
def _holder_rim(cst, s, k, p, b, c, ry, F):
    """Holder rim ``k`` at the lip root (height ``ry`` [m]) on the flattened lip, and the rigid
    holder face's end stop (``model.contact.holder_stop_depth`` below the surface, normal
    only): ``F = (Fx, Fy, M, Fn)`` with their loads added."""
    ir = S_RIM_A0 + 2 * k
    tl = cst[_C_T_LIP]
    if not ry < tl:
        s[ir + 1] = 0.0
        return F
    Fx, Fy, M, Fn = F
    sg = 1.0 if k == 0 else -1.0
    rx = p.Cx + cst[_C_R0] * (sg * -p.ny) - cst[_C_H_L] * p.nx
    rrx, rry = rx - b.x, ry - b.y
    vx = b.vx - b.om * rry
    vy = b.vy + b.om * rrx
    fn = cst[_C_K_RIM] * (tl - ry) - cst[_C_C_RIM] * vy
    if fn < 0.0:
        fn = 0.0
    ft = _friction(s, ir, rx, vx, fn, c.mu, c.kt, c.ct)
    Fx += ft
    Fy += fn
    Fn += fn
    M += rrx * fn - rry * ft
    sd = cst[_C_STOP_D]
    if ry < -sd:
        fs = cst[_C_K_STOP] * (-sd - ry) - cst[_C_C_STOP] * vy
        if fs > 0.0:
            Fy += fs
            Fn += fs
            M += rrx * fs
    return Fx, Fy, M, Fn


@njit
def _trigger_tip(cst, s, p, b, c, qy, F):
    """The trigger cup's tip at the height ``qy`` [m]: its axial spring, friction and the Eq. (1)
    gap; ``F = (Fx, Fy, M, Fn)`` with its loads added."""
    if not qy < 0.0:
        s[S_TRIG_ON] = 0.0
        s[S_F_TRIG] = 0.0
        s[S_DELTA] = 0.0
        return F
    Fx, Fy, M, Fn = F
    qx = p.Cx - cst[_C_RECESS] * p.nx
    rqx, rqy = qx - b.x, qy - b.y
    vx = b.vx - b.om * rqy
    vy = b.vy + b.om * rqx
    fn = -cst[_C_K_TRIG] * qy - cst[_C_C_TRIG] * vy
    if fn < 0.0:
        fn = 0.0
    ft = _friction(s, S_TRIG_A, qx, vx, fn, c.mu, c.kt, c.ct)
    Fx += ft
    Fy += fn
    Fn += fn
    M += rqx * fn - rqy * ft
    s[S_F_TRIG] = fn
    s[S_DELTA] = _trigger_gap(cst, fn)
    return Fx, Fy, M, Fn


@njit
def _evaluate(cst, tab_d, tab_p, s, p, b, c, with_lips):
    """The kernel of :func:`evaluate_cup` on the packed constants, the state row ``s`` and the
    :class:`Pose`, :class:`Body` and :class:`Contact` of the step."""
    t0p, t0m, rbase, drim, qy = _rest_heights(cst, s, p)
    # vacuum-loaded lips: free equilibrium angle b_free <= 0 (steepened) and the largest
    # distance its tip moves from the rest position, the chord 2 rho sin(|b_free| / 2)
    dp = s[S_DP] if with_lips else 0.0
    b_free, _ = _free_angle(cst, tab_d, tab_p, dp)
    reach_p = 2.0 * cst[_C_RHO] * math.sin(-0.5 * b_free) if dp > 0.0 else 0.0
    vol_section = with_lips and cst[_C_VOL_SECTION] != 0.0
    if t0p >= reach_p and t0m >= reach_p and qy >= 0.0 and rbase - abs(drim) >= cst[_C_T_LIP]:
        _all_free(cst, s, p, b_free, t0p, t0m, c.rough, vol_section)
        return 0.0, 0.0, 0.0, 0.0
    F = (0.0, 0.0, 0.0, 0.0)
    s[S_FN_EDGE0] = s[S_FN_EDGE1] = 0.0
    b_side0 = b_side1 = b_free         # the lips' deflections for the section volume
    for k in range(2):
        rim = True
        if with_lips:
            bk, rim, F = _lip_edge(cst, tab_d, s, k, p, b, c, dp, b_free, reach_p, t0p if k == 0 else t0m, F)
            if k == 0:
                b_side0 = bk
            else:
                b_side1 = bk
        if rim:
            F = _holder_rim(cst, s, k, p, b, c, rbase + (1.0 if k == 0 else -1.0) * drim, F)
    F = _trigger_tip(cst, s, p, b, c, qy, F)
    s[S_SEALED] = 1.0 if (s[S_EDGE0] != 0.0 and s[S_EDGE1] != 0.0) else 0.0
    s[S_F_NORMAL] = F[3]
    if vol_section:
        s[S_VOLUME] = _section_volume(cst, p.Cx, p.Cy, p.nx, p.ny, b_side0, b_side1)
    return F


def evaluate_cup(c: CupConstants, st: CupState, Cx, Cy, nx, ny, bx, by, bvx, bvy, bom,
                 mu, kt, ct, cn, rough, dt, with_lips: bool = True):
    """Contact forces of one reduced cup on its carrying body; the surface is the line y = 0.

    Parameters
    ----------
    c, st : CupConstants, CupState
    Cx, Cy : float
        Mouth centre (cup-frame origin) in the surface frame [m] (x tangential, y normal).
    nx, ny : float
        Cup direction n_c (unit) in the surface frame.
    bx, by, bvx, bvy, bom : float
        Position [m], velocity [m/s] and angular velocity [rad/s] of the carrying body's COM.
    mu : float
        Friction coefficient. kt [N/m], ct [N s/m]: stick-spring stiffness and damping.
    cn : float
        Normal contact damping [N s/m] (the lip law, rim and trigger carry their own damping,
        so it is not read). rough: roughness gap [m]. dt: time step [s].
    with_lips : bool
        False when the lips are modelled elsewhere (the ANCF lips of the full model): only the
        trigger and the holder rim are evaluated here.

    Returns
    -------
    (Fx, Fy, M, Fn) : floats
        Resultant force [N] and moment about the body COM [N m] on the body, and the total
        normal contact force [N]. Also updates ``st`` (seal flags, gaps, trigger force, volume).
    """
    cst, td, tp = _packed(c)
    out = _evaluate(cst, td, tp, st.s, Pose(float(Cx), float(Cy), float(nx), float(ny)),
                    Body(float(bx), float(by), float(bvx), float(bvy), float(bom)),
                    Contact(float(mu), float(kt), float(ct), float(rough), float(dt)), bool(with_lips))
    return float(out[0]), float(out[1]), float(out[2]), float(out[3])
