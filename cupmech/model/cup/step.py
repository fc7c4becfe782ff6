"""The cup contacts of one impact step over all cups of the model (kernels of the reduced
and full models' pre-step): the bodies' predicted states, each cup's contacts or its release out of
reach, the pneumatic inputs, and the chamber suction on the bodies."""

from __future__ import annotations

import math

from cupmech.model._jit import njit
from cupmech.model.cup.chamber import _leak_area, _section_volume
from cupmech.model.cup.contact import _release_contacts
from cupmech.model.cup.evaluate import Body, Contact, Pose, _evaluate
from cupmech.model.cup.lips import _free_angle
from cupmech.model.cup.swing import _lip_swing
from cupmech.model.cup.slots import (B_C, B_FX, B_FY, B_I0, B_M, B_OM, B_RTH, B_RX, B_RY, B_S,
    B_TH, B_VX, B_VY, B_X, B_Y, G_BODY, G_CX, G_CY, G_NX, G_NY, P_CN, P_H, P_KT, P_LAG, P_MU,
    P_REACH, P_REACH_VAC, P_REST_V, P_ROUGH, P_WITH_LIPS, S_CX, S_CY, S_DELTA, S_DP, S_EDGE0,
    S_EDGE1, S_EXT, S_EXT_FN, S_EXT_GAP0, S_EXT_GAP1, S_EXT_VOLUME, S_F_NORMAL, S_F_TRIG, S_GAP0,
    S_GAP1, S_LIP_ON0, S_LIP_ON1, S_SEALED, S_VOLUME, _C_MOUTH, _C_VOL_SECTION, _C_V_DEAD)


@njit
def _bodies_at_step_end(q, v, B, lag):
    """Fill the body rows ``B`` from the ODE2 coordinates ``q`` and velocities ``v``, positions
    predicted to ``q + lag v`` (reference coordinates added), loads reset; False when a body
    state is not finite."""
    for i in range(B.shape[0]):
        b = B[i]
        i0 = int(b[B_I0])
        vx, vy, om = v[i0], v[i0 + 1], v[i0 + 2]
        x = b[B_RX] + q[i0] + lag * vx
        y = b[B_RY] + q[i0 + 1] + lag * vy
        th = b[B_RTH] + q[i0 + 2] + lag * om
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th) and math.isfinite(vx + vy + om)):
            return False
        b[B_X], b[B_Y], b[B_TH], b[B_VX], b[B_VY], b[B_OM] = x, y, th, vx, vy, om
        b[B_FX] = b[B_FY] = b[B_M] = 0.0
        b[B_C] = math.cos(th)
        b[B_S] = math.sin(th)
    return True


@njit
def _far_cup(cst, tab_d, tab_p, s, p, rest_v, with_lips):
    """A cup out of reach: its contacts released, its gaps the mouth's height; returns its
    chamber volume [m^3]."""
    if (s[S_F_NORMAL] != 0.0 or s[S_EDGE0] != 0.0 or s[S_EDGE1] != 0.0 or s[S_LIP_ON0] != 0.0
            or s[S_LIP_ON1] != 0.0):
        _release_contacts(s)
        s[S_EDGE0] = s[S_EDGE1] = s[S_SEALED] = 0.0
        s[S_F_TRIG] = s[S_DELTA] = s[S_F_NORMAL] = 0.0
    s[S_GAP0] = s[S_GAP1] = p.Cy
    v_far = rest_v
    if with_lips and cst[_C_VOL_SECTION] != 0.0:
        # the section volume is the mouth cap here for an aligned cup, but a tilted cup's air
        # column can be shorter: the same formula on both sides of the reach
        bf = _free_angle(cst, tab_d, tab_p, s[S_DP])[0]
        v_far = _section_volume(cst, p.Cx, p.Cy, p.nx, p.ny, bf, bf)
    s[S_VOLUME] = v_far
    return v_far


@njit
def _lip_readout(cst, s, rough, fn):
    """The full model's ANCF lips (``S_EXT*``) as the cup's edges, seal, volume and normal force;
    returns ``fn`` [N] with the lips' force added."""
    if s[S_EXT] == 0.0:
        # lips not built or far: rigid lips in the air, nothing touches them
        s[S_EDGE0] = s[S_EDGE1] = s[S_SEALED] = 0.0
        return fn
    gp, gm = s[S_EXT_GAP0], s[S_EXT_GAP1]
    s[S_GAP0], s[S_GAP1] = gp, gm
    s[S_EDGE0] = 1.0 if gp <= rough else 0.0
    s[S_EDGE1] = 1.0 if gm <= rough else 0.0
    s[S_SEALED] = 1.0 if (gp <= rough and gm <= rough) else 0.0
    vd = cst[_C_V_DEAD]
    s[S_VOLUME] = s[S_EXT_VOLUME] if s[S_EXT_VOLUME] > vd else vd
    s[S_F_NORMAL] += s[S_EXT_FN]
    return fn + s[S_EXT_FN]


@njit
def cups_step(q, v, B, G, S, cst, tab_d, tab_p, prm, vols, gaps, leaks):
    """The cup contacts of one impact step (the reduced model's pre-step, kernel).

    Updates the body rows ``B`` from the ODE2 coordinates ``q`` and velocities ``v`` (reference
    coordinates added; positions predicted to the end of the step, ``q + prm[P_LAG] v`` with
    ``prm[P_LAG] = theta h``: the loads computed here enter the integrator's equilibrium at
    ``t + h``, so evaluating them at the start state would lag them one step), evaluates every
    cup of ``G``/``S`` whose mouth centre is within reach (``prm[P_REACH]``, under a vacuum
    ``prm[P_REACH_VAC]``) with :func:`~cupmech.model.cup.evaluate.evaluate_cup`'s kernel,
    accumulates the contact loads on the bodies (``B_FX``, ``B_FY``, ``B_M``, reset here) and
    fills the pneumatic inputs ``vols``, ``gaps`` and ``leaks``. With ``prm[P_WITH_LIPS] = 0``
    (full model) the lips are read from each row's ANCF read-out (``S_EXT*``).

    Returns ``(status, fn_tot, any_edge)``: status 1 when a body state is not finite (nothing
    else is evaluated), else 0; the total normal contact force [N]; whether a lip edge is on
    the surface.
    """
    if not _bodies_at_step_end(q, v, B, prm[P_LAG]):
        return 1, 0.0, False
    rough, h = prm[P_ROUGH], prm[P_H]
    con = Contact(prm[P_MU], prm[P_KT], prm[P_CN], rough, h)
    with_lips = prm[P_WITH_LIPS] != 0.0
    reach, reach_vac, rest_v = prm[P_REACH], prm[P_REACH_VAC], prm[P_REST_V]
    mouth = cst[_C_MOUTH]
    fn_tot = 0.0
    any_edge = False
    for j in range(G.shape[0]):
        g = G[j]
        s = S[j]
        b = B[int(g[G_BODY])]
        c, sn = b[B_C], b[B_S]
        Cx = b[B_X] + c * g[G_CX] - sn * g[G_CY]
        Cy = b[B_Y] + sn * g[G_CX] + c * g[G_CY]
        s[S_CX], s[S_CY] = Cx, Cy
        p = Pose(Cx, Cy, c * g[G_NX] - sn * g[G_NY], sn * g[G_NX] + c * g[G_NY])
        if with_lips:
            _lip_swing(cst, s, c * g[G_CX] - sn * g[G_CY], sn * g[G_CX] + c * g[G_CY], p.nx, p.ny,
                       b[B_VX], b[B_VY], b[B_OM], h)
        # a cup whose mouth centre is farther than this cannot touch: the mouth radius and the
        # lip's outer face plus 1 mm, and under a vacuum the largest extension of a lip pulled
        # straight along the axis (L - h_l, as the vacuum can pull the ANCF lip)
        if Cy > (reach if s[S_DP] == 0.0 else reach_vac):
            vols[j] = _far_cup(cst, tab_d, tab_p, s, p, rest_v, with_lips)
            gaps[j] = 0.0
            leaks[j] = mouth
            continue
        body = Body(b[B_X], b[B_Y], b[B_VX], b[B_VY], b[B_OM])
        fx, fy, mz, fn = _evaluate(cst, tab_d, tab_p, s, p, body, con, with_lips)
        if not with_lips:
            fn = _lip_readout(cst, s, rough, fn)
        if fn != 0.0:
            b[B_FX] += fx
            b[B_FY] += fy
            b[B_M] += mz
            fn_tot += fn
        if s[S_EDGE0] != 0.0 or s[S_EDGE1] != 0.0:
            any_edge = True
        vols[j] = s[S_VOLUME]
        gaps[j] = s[S_DELTA]
        leaks[j] = _leak_area(cst, s, rough)
    return 0, fn_tot, any_edge


@njit
def suction(B, G, S, cst, gauge):
    """Suction of the chamber gauges ``gauge`` [Pa] on the cups' bodies (kernel, after
    :func:`cups_step` and the pneumatic step).

    The vacuum ``-gauge`` loads the lips from the next step on (``S_DP``, explicit coupling);
    the suction ``gauge * mouth area`` acts along the surface normal at the mouth centre."""
    area = cst[_C_MOUTH]
    for j in range(G.shape[0]):
        gp = gauge[j]
        s = S[j]
        s[S_DP] = -gp if gp < 0.0 else 0.0
        if gp < 0.0:
            b = B[int(G[j, G_BODY])]
            f = gp * area
            b[B_FY] += f
            b[B_M] += (s[S_CX] - b[B_X]) * f
