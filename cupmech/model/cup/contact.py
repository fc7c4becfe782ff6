"""Point contacts of the reduced cup with the surface: Coulomb friction through a
tangential stick spring (Cundall-Strack spring-slider), the lip tip's contact under the lip law's
normal force, and the trigger's gap of Eq. (1)."""

from __future__ import annotations

from cupmech.model._jit import njit
from cupmech.model.cup.slots import (S_LIP_ON0, S_LIP_ON1, S_RIM_ON0, S_RIM_ON1, S_TRIG_ON,
    _C_EQ_HC, _C_EQ_K, _C_EQ_RH, _C_EQ_RS, _C_EQ_R_, _C_EQ_r)


@njit
def _friction(s, ia, x, vx, fn, mu, kt, ct):
    """Coulomb friction through a tangential stick spring, anchor ``s[ia]``, flag ``s[ia + 1]``:
    the tangential force [N] on the body at tangential position ``x`` with normal force ``fn``."""
    if s[ia + 1] == 0.0:
        s[ia] = x
        s[ia + 1] = 1.0
    f = -kt * (x - s[ia]) - ct * vx
    lim = mu * fn
    if f > lim or f < -lim:
        f = lim if f > 0 else -lim
        # slip: move the anchor so the spring carries exactly the sliding force
        s[ia] = x + f / kt
    return f


@njit
def _lip_tip_contact(s, ia, x, vx, n0, mu, kt, ct):
    """``(N, F_t)`` of a lip tip on the surface at ``x`` [m] moving at ``vx`` [m/s] along it, with
    the normal force ``n0`` [N] of the lip law (the ANCF table holds the friction of the
    spreading lip, so friction does not feed back into the normal force). Friction is Coulomb
    with the contact's stick spring (anchor ``s[ia]``, flag ``s[ia + 1]``): the trial stick
    force ``-kt (x - anchor) - ct vx`` sticks if it is inside the cone ``mu N``; otherwise the
    tip slides with ``F_t = sigma mu N``.
    """
    if n0 <= 0.0:
        s[ia + 1] = 0.0
        return 0.0, 0.0
    if s[ia + 1] == 0.0:
        s[ia] = x
        s[ia + 1] = 1.0
    f = -kt * (x - s[ia]) - ct * vx
    n = n0
    lim = mu * n
    if -lim <= f <= lim:
        return n, f
    sg = 1.0 if f > 0.0 else -1.0
    f = sg * mu * n
    s[ia] = x + f / kt
    return n, f


@njit
def _release_contacts(s):
    s[S_LIP_ON0] = s[S_LIP_ON1] = s[S_TRIG_ON] = s[S_RIM_ON0] = s[S_RIM_ON1] = 0.0


@njit
def _trigger_gap(cst, force):
    d = force * (cst[_C_EQ_R_] - cst[_C_EQ_r]) * cst[_C_EQ_HC] / cst[_C_EQ_K] - (cst[_C_EQ_RH] - cst[_C_EQ_RS])
    return d if d > 0.0 else 0.0
