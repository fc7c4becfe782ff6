r"""The ANCF lips' loads of the full impact model in one compiled pass per Newton residual.

Each ANCF lip side of :func:`cupmech.model.lip.add_ancf_lip` carries, besides its cables and
clamp, three kinds of load: the hoop (Winkler) foundation, 2 springs per element between the
holder and the cable; the active-set penalty/Coulomb contact with the surface at the contact
points; the chamber vacuum's follower pressure and the lip's weight, constant over a step. As
Exudyn items (``ObjectConnectorLinearSpringDamper``, ``ObjectConnectorCartesianSpringDamper``
with a symbolic user function, ``LoadForceVector``, ``LoadMassProportional``) the twelve lip
sides of an MD-Gripper impact are ~600 items that cost 85 % of each residual (measured 500 of
570 us) and, through their numerical Jacobians (the symbolic contact law and the foundation
springs have no analytic one), 80 % of each Jacobian.

:class:`LipLoads` evaluates the same laws for all lips of a system in compiled kernels and hands
them to Exudyn as the ``forceVector`` of one ``ObjectGenericODE2`` on the holders' and lips'
nodes, set before every Newton residual (``MainSystem.SetPreNewtonResidualUserFunction``, which
Exudyn provides for loads that depend on the Newton iterate), with their analytic Jacobian as
the object's ``jacobianUserFunction`` (without it Exudyn differentiates the object numerically,
one residual per coordinate; ``SetSystemJacobianUserFunction`` would add the same terms but
leave that differentiation in place). The residual is the same function of the state as with
the Exudyn items (``tests/test_lip_beam.py`` compares both term by term), so the converged
steps are the same to the Newton tolerance; only the Newton path differs (an exact instead of a
finite-difference Jacobian).

Laws (as the Exudyn items; see :mod:`cupmech.model.lip`)
    * foundation spring ``g`` of a lip: holder point ``x_0 = x_b + R p_g`` (``p_g`` in the
      holder frame), cable point ``x_1 = S_g q_e`` (cubic Hermite weights ``S_g`` of its element
      ``e``), axis ``a = R e_r``; ``u = a.(x_1 - x_0)``, ``w = a.(v_1 - v_0)`` with the holder
      point's velocity ``v_0 = v_b + omega perp(R p_g)``; force ``F = k u + c w`` pulls the cable
      point by ``-a F`` and the holder point by ``+a F`` (``LinearSpringDamper``, axis in
      marker 0);
    * contact point ``k``: ``x = S_k q``, with the frozen state (contact ``a``, slip ``s``,
      anchor ``x_a``) ``F_n = a (k_c p + d_c p_dot)``, stick ``F_t = -(k_t (x_t - x_a) + d_t
      v_t)``, slip ``F_t = -s mu F_n`` (:func:`cupmech.model.lip_contact.active_set_contact_force`), on
      a plane fixed or moving at constant velocity;
    * pressure and weight: nodal forces set once per step (``set_pressure``), and the
      mass-proportional weight ``int rho A S^T g dx`` of each element.

Everything is float64 arrays indexed by lip (``L``), node (``n = elements + 1``), foundation
point (``ng``) and contact point (``nc``); the kernels run as Python without Numba.
"""

from __future__ import annotations

import math

import numpy as np

from cupmech.errors import CupmechInputError
from cupmech.model._jit import njit

__all__ = ["LipLoads", "element_weight_integrals"]

#: contact-law vector entries: normal penalty [N/m], damping [N s/m], mu [1], stick spring
#: [N/m], stick damper [N s/m], contact offset [m]
(W_K, W_D, W_MU, W_KT, W_DT, W_OFF) = range(6)
#: plane vector entries: point (x, y) at t = 0 [m], unit normal (x, y), velocity (x, y) [m/s]
(P_X, P_Y, P_NX, P_NY, P_VX, P_VY) = range(6)


def element_weight_integrals(h: float) -> np.ndarray:
    """``int_0^h S_i dx`` of the four Hermite weights (exact): the element's mass-proportional
    load per unit mass per length and acceleration, ``(h/2, h^2/12, h/2, -h^2/12)``."""
    return np.array([0.5 * h, h * h / 12.0, 0.5 * h, -h * h / 12.0])


# ============================================================================= kernels: points
# A point of a lip (foundation spring, contact point, chamber sample) is ``(element e, Hermite
# weights w)``; a lip's nodes are gathered once per pass into X (positions, slopes) and V (rates).
@njit
def _gather(q, v, idx, ref, l, X, V):
    """Node coordinates ``X`` (n, 4) and rates ``V`` of lip ``l`` from the system state."""
    for i in range(idx.shape[1]):
        for c in range(4):
            j = idx[l, i, c]
            X[i, c] = ref[l, i, c] + q[j]
            V[i, c] = v[j]


@njit
def _point(X, e, w):
    """``(x, y)`` of the point with weights ``w`` on element ``e`` (of ``X``: positions; of
    ``V``: velocities)."""
    return (w[0] * X[e, 0] + w[1] * X[e, 2] + w[2] * X[e + 1, 0] + w[3] * X[e + 1, 2],
            w[0] * X[e, 1] + w[1] * X[e, 3] + w[2] * X[e + 1, 1] + w[3] * X[e + 1, 3])


@njit
def _spread(G, e, w, fx, fy):
    """Add the generalized forces of a point force ``(fx, fy)`` at ``(e, w)`` to ``G`` (n, 4)."""
    for a in range(2):
        for b in range(2):
            wk = w[2 * a + b]
            G[e + a, 2 * b] += wk * fx
            G[e + a, 2 * b + 1] += wk * fy


@njit
def _holder(q, v, bidx, bref, l):
    """Holder pose and rate of lip ``l``: ``(x, y, theta, vx, vy, omega)``."""
    return (bref[l, 0] + q[bidx[l, 0]], bref[l, 1] + q[bidx[l, 1]], bref[l, 2] + q[bidx[l, 2]],
            v[bidx[l, 0]], v[bidx[l, 1]], v[bidx[l, 2]])


@njit
def _scatter(F, lidx, lbidx, l, G, qb):
    """Add lip ``l``'s generalized forces ``G`` (n, 4) and holder forces ``qb`` (3,) to ``F``."""
    for i in range(G.shape[0]):
        for c in range(4):
            F[lidx[l, i, c]] += G[i, c]
    for c in range(3):
        F[lbidx[l, c]] += qb[c]


# ============================================================================= kernels: laws
@njit
def _spring(X, V, e, w, hb, cs, sn, p, ax, ay, k, c):
    """One foundation spring: ``(F, rpx, rpy, dx, dy, dvx, dvy)``, its force [N] along the axis
    ``(ax, ay)``, the holder point's arm ``R p`` and the cable point's position and velocity
    relative to the holder point (holder ``hb``, ``cs, sn`` of its angle)."""
    x1, y1 = _point(X, e, w)
    vx1, vy1 = _point(V, e, w)
    rpx, rpy = cs * p[0] - sn * p[1], sn * p[0] + cs * p[1]
    dx, dy = x1 - hb[0] - rpx, y1 - hb[1] - rpy
    dvx, dvy = vx1 - hb[3] + hb[5] * rpy, vy1 - hb[4] - hb[5] * rpx
    return k * (ax * dx + ay * dy) + c * (ax * dvx + ay * dvy), rpx, rpy, dx, dy, dvx, dvy


@njit
def _contact_law(x, y, vx, vy, pl, t, law, a, sg, anc):
    """Active-set contact force ``(fn, ft)`` [N] of a point at ``(x, y)`` moving at ``(vx, vy)``."""
    nx, ny = pl[P_NX], pl[P_NY]
    rx, ry = x - (pl[P_X] + pl[P_VX] * t), y - (pl[P_Y] + pl[P_VY] * t)
    wx, wy = vx - pl[P_VX], vy - pl[P_VY]
    fn = a * (law[W_K] * (law[W_OFF] - (nx * rx + ny * ry)) - law[W_D] * (nx * wx + ny * wy))
    xt, vt = -ny * rx + nx * ry, -ny * wx + nx * wy
    stick = a * (1.0 - abs(sg))
    return fn, -stick * (law[W_KT] * (xt - anc) + law[W_DT] * vt) - sg * law[W_MU] * fn


@njit
def _foundation(X, V, G, hb, fnd_el, fnd_w, fnd_k, fnd_c, p, er, qb):
    """Lip's foundation springs into ``G`` (cable) and ``qb`` (holder)."""
    cs, sn = math.cos(hb[2]), math.sin(hb[2])
    ax, ay = cs * er[0] - sn * er[1], sn * er[0] + cs * er[1]
    for g in range(fnd_el.shape[0]):
        f, rpx, rpy, _, _, _, _ = _spring(X, V, fnd_el[g], fnd_w[g], hb, cs, sn, p[g], ax, ay, fnd_k[g], fnd_c[g])
        _spread(G, fnd_el[g], fnd_w[g], -ax * f, -ay * f)
        qb[0] += ax * f
        qb[1] += ay * f
        qb[2] += (-rpy * ax + rpx * ay) * f


@njit
def _contact(X, V, G, con_el, con_w, pl, t, law, flags, slip, anchor):
    """Lip's contact forces (points in contact) into ``G``; rows of the states for this lip."""
    nx, ny = pl[P_NX], pl[P_NY]
    for k in range(con_el.shape[0]):
        if flags[k] == 0.0:
            continue
        e, w = con_el[k], con_w[k]
        x, y = _point(X, e, w)
        vx, vy = _point(V, e, w)
        fn, ft = _contact_law(x, y, vx, vy, pl, t, law, flags[k], slip[k], anchor[k])
        _spread(G, e, w, nx * fn - ny * ft, ny * fn + nx * ft)


@njit
def lip_forces(q, v, t, idx, ref, bidx, bref, lidx, lbidx, fnd_el, fnd_w, fnd_k, fnd_c, fnd_p, fnd_e,
               con_el, con_w, pl, law, flags, slip, anchor, f_grav, f_press, cab_first, ca, cb, beam, F):
    """Generalized forces ``F`` (the ``ObjectGenericODE2``'s local vector) of all lips at the
    state ``q``, ``v`` (system ODE2 coordinates and velocities) and time ``t`` [s]: the
    step's constant nodal loads (weight ``f_grav`` (L, n, 4), pressure ``f_press`` (L, n, 2)),
    the foundation, the contact and the cable elements from ``cab_first`` on."""
    F[:] = 0.0
    n = idx.shape[1]
    X, V, G = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 4))
    qb = np.empty(3)
    for l in range(idx.shape[0]):
        _gather(q, v, idx, ref, l, X, V)
        G[:] = f_grav[l]
        G[:, 0:2] += f_press[l]
        qb[:] = 0.0
        hb = _holder(q, v, bidx, bref, l)
        _foundation(X, V, G, hb, fnd_el, fnd_w, fnd_k, fnd_c, fnd_p[l], fnd_e[l], qb)
        _contact(X, V, G, con_el, con_w, pl, t, law, flags[l], slip[l], anchor[l])
        _cables(X, V, G, cab_first, ca, cb, beam)
        _scatter(F, lidx, lbidx, l, G, qb)


# ============================================================================= kernels: ANCF cables
# The elements after each lip's root element: Exudyn's ObjectANCFCable2D (axial strain |r'| - 1
# at the 5 Gauss points of the order-9 rule, curvature (r' x r'')/|r'|^2 at the 3 of the order-5
# rule, strain-rate damping), here with its analytic Jacobian instead of Exudyn's automatic
# differentiation. ``ca`` rows: S'(4) and the integration factor of an axial point; ``cb``
# rows: S'(4), S''(4) and the factor of a bending point; ``beam`` = (EI, EA, bending damping,
# axial damping).
@njit
def _map(w, off, qe):
    """``sum_j w[off + j] (qe[2 j], qe[2 j + 1])``: the slope (``off`` 0 of an ``S'`` row) or
    curvature vector (``off`` 4, ``S''``) of an element, or its rate from the velocities."""
    x = y = 0.0
    for j in range(4):
        x += w[off + j] * qe[2 * j]
        y += w[off + j] * qe[2 * j + 1]
    return x, y


@njit
def _element_coords(X, e, out):
    """The 8 element coordinates ``(r_0, r_0', r_1, r_1')`` of element ``e`` from ``X``."""
    for a in range(2):
        for c in range(4):
            out[4 * a + c] = X[e + a, c]


@njit
def _cable_lhs(qe, ve, ca, cb, beam, f):
    """Left-hand side (elastic and damping forces) of one cable element into ``f`` (8,)."""
    EI, EA, Db, Da = beam[0], beam[1], beam[2], beam[3]
    f[:] = 0.0
    for p in range(ca.shape[0]):
        rx0, rx1 = _map(ca[p], 0, qe)
        rt0, rt1 = _map(ca[p], 0, ve)
        nrm = math.sqrt(rx0 * rx0 + rx1 * rx1)
        force = EA * (nrm - 1.0) + Da * (rx0 * rt0 + rx1 * rt1) / nrm
        c = ca[p, 4] * force / nrm
        for j in range(4):
            f[2 * j] += c * ca[p, j] * rx0
            f[2 * j + 1] += c * ca[p, j] * rx1
    for p in range(cb.shape[0]):
        rx0, rx1 = _map(cb[p], 0, qe)
        rxx0, rxx1 = _map(cb[p], 4, qe)
        rt0, rt1 = _map(cb[p], 0, ve)
        rxt0, rxt1 = _map(cb[p], 4, ve)
        g = rx0 * rx0 + rx1 * rx1
        fc = rx0 * rxx1 - rx1 * rxx0
        fc_t = (rt0 * rxx1 - rt1 * rxx0) + (rx0 * rxt1 - rx1 * rxt0)
        g_t = 2.0 * (rx0 * rt0 + rx1 * rt1)
        moment = EI * fc / g + Db * (fc_t * g - fc * g_t) / (g * g)
        c = cb[p, 8] * moment
        for j in range(4):
            sx, sxx = cb[p, j], cb[p, 4 + j]
            f[2 * j] += c * ((sx * rxx1 - sxx * rx1) / g - 2.0 * fc / (g * g) * rx0 * sx)
            f[2 * j + 1] += c * ((-sx * rxx0 + sxx * rx0) / g - 2.0 * fc / (g * g) * rx1 * sx)


@njit
def _cables(X, V, G, first, ca, cb, beam):
    """Subtract the left-hand side of a lip's elements ``first``.. from its generalized forces."""
    qe, ve, f = np.empty(8), np.empty(8), np.empty(8)
    for e in range(first, X.shape[0] - 1):
        _element_coords(X, e, qe)
        _element_coords(V, e, ve)
        _cable_lhs(qe, ve, ca, cb, beam, f)
        for a in range(2):
            for c in range(4):
                G[e + a, c] -= f[4 * a + c]


@njit
def _cable_axial_jacobian(qe, ve, ca, beam, fq, fv, J):
    """The axial terms' ``fq d(lhs)/dq + fv d(lhs)/dv`` of one cable element added to ``J``:
    per point ``c S'_j S'_k A_im`` with the 2 x 2 ``A = n dN/dr' + N (I - n n')/|r'|`` (and
    ``n Da n'`` for the rates), ``n = r'/|r'|``."""
    EA, Da = beam[1], beam[3]
    for p in range(ca.shape[0]):
        rx0, rx1 = _map(ca[p], 0, qe)
        rt0, rt1 = _map(ca[p], 0, ve)
        nrm = math.sqrt(rx0 * rx0 + rx1 * rx1)
        n0, n1 = rx0 / nrm, rx1 / nrm
        eps_t = n0 * rt0 + n1 * rt1
        force = EA * (nrm - 1.0) + Da * eps_t
        # dN/dr'_m and the geometric term, combined with the factors
        d0 = EA * n0 + Da * (rt0 - eps_t * n0) / nrm
        d1 = EA * n1 + Da * (rt1 - eps_t * n1) / nrm
        g = force / nrm
        a00 = fq * (n0 * d0 + g * (1.0 - n0 * n0)) + fv * Da * n0 * n0
        a01 = fq * (n0 * d1 - g * n0 * n1) + fv * Da * n0 * n1
        a10 = fq * (n1 * d0 - g * n1 * n0) + fv * Da * n1 * n0
        a11 = fq * (n1 * d1 + g * (1.0 - n1 * n1)) + fv * Da * n1 * n1
        for j in range(4):
            for k in range(4):
                w = ca[p, 4] * ca[p, j] * ca[p, k]
                J[2 * j, 2 * k] += w * a00
                J[2 * j, 2 * k + 1] += w * a01
                J[2 * j + 1, 2 * k] += w * a10
                J[2 * j + 1, 2 * k + 1] += w * a11


@njit
def _cable_bending_jacobian(qe, ve, cb, beam, fq, fv, J, kp, a, b, H):
    """The bending terms' ``fq d(lhs)/dq + fv d(lhs)/dv`` of one cable element added to ``J``:
    per point ``c (dM/dq kappa' + M H)`` (and ``c Db kappa' kappa'`` for the rates) with
    ``kappa = f/g``, ``f = r' x r''``, ``g = |r'|^2``, its gradient ``kappa'`` and Hessian ``H``
    (``kp``, ``a``, ``b``, ``H``: work arrays)."""
    EI, Db = beam[0], beam[2]
    for p in range(cb.shape[0]):
        rx0, rx1 = _map(cb[p], 0, qe)
        rxx0, rxx1 = _map(cb[p], 4, qe)
        g = rx0 * rx0 + rx1 * rx1
        fc = rx0 * rxx1 - rx1 * rxx0
        for j in range(4):
            sx, sxx = cb[p, j], cb[p, 4 + j]
            a[2 * j], a[2 * j + 1] = sx * rxx1 - sxx * rx1, -sx * rxx0 + sxx * rx0      # df/dq
            b[2 * j], b[2 * j + 1] = 2.0 * rx0 * sx, 2.0 * rx1 * sx                      # dg/dq
        for r in range(8):
            kp[r] = a[r] / g - fc * b[r] / (g * g)
        # H = Hf/g - (a b' + b a')/g^2 - f Hg/g^2 + 2 f b b'/g^3 (Hf, Hg constant per point)
        for j in range(4):
            for k in range(4):
                hf = (cb[p, j] * cb[p, 4 + k] - cb[p, 4 + j] * cb[p, k]) / g
                hg = 2.0 * cb[p, j] * cb[p, k] * fc / (g * g)
                for i in range(2):
                    for m in range(2):
                        r, q = 2 * j + i, 2 * k + m
                        x = -(a[r] * b[q] + b[r] * a[q]) / (g * g) + 2.0 * fc * b[r] * b[q] / (g * g * g)
                        if i == m:
                            x -= hg
                        elif i == 0:
                            x += hf
                        else:
                            x -= hf
                        H[r, q] = x
        kappa_t = 0.0
        for r in range(8):
            kappa_t += kp[r] * ve[r]
        moment = EI * fc / g + Db * kappa_t
        c = cb[p, 8]
        for q in range(8):
            hqt = 0.0
            for r in range(8):
                hqt += H[q, r] * ve[r]
            dm = c * fq * (EI * kp[q] + Db * hqt)
            cv = c * fv * Db * kp[q]
            for r in range(8):
                J[r, q] += dm * kp[r] + c * fq * moment * H[r, q] + cv * kp[r]


@njit
def _cables_jacobian(X, V, first, ca, cb, beam, fq, fv, Jl, work):
    """Subtract a lip's elements' ``fq d(lhs)/dq + fv d(lhs)/dv`` from its block ``Jl``
    (``work``: (12, 8) scratch)."""
    qe, ve = work[0], work[1]
    Je = work[4:12]
    for e in range(first, X.shape[0] - 1):
        _element_coords(X, e, qe)
        _element_coords(V, e, ve)
        Je[:] = 0.0
        _cable_axial_jacobian(qe, ve, ca, beam, fq, fv, Je)
        _cable_bending_jacobian(qe, ve, cb, beam, fq, fv, Je, work[2], work[3], work[12], work[13:21])
        for r in range(8):
            for q in range(8):
                Jl[4 * e + r, 4 * e + q] -= Je[r, q]


@njit
def _cable_jacobian(qe, ve, ca, cb, beam, fq, fv, J):
    """``fq d(lhs)/dq + fv d(lhs)/dv`` of one cable element into ``J`` (8, 8)."""
    J[:] = 0.0
    work = np.empty((11, 8))
    _cable_axial_jacobian(qe, ve, ca, beam, fq, fv, J)
    _cable_bending_jacobian(qe, ve, cb, beam, fq, fv, J, work[0], work[1], work[2], work[3:11])


# ============================================================================= kernels: Jacobian
# A lip's Jacobian is summed into a dense block over its 4 n coordinates and its holder's 3
# (block index 4 i + c for node i, 4 n + c for the holder), whose non-zero entries are handed
# to Exudyn: a third of the triplets of one block per spring, and no duplicates to sort.
@njit
def _element_dofs(e, w, dof, wt):
    """Block indices of element ``e``'s 8 coordinates (x, y of each of the 4 weights) and the
    weight of each."""
    for a in range(2):
        for b in range(2):
            m = 2 * (2 * a + b)
            dof[m], dof[m + 1] = 4 * (e + a) + 2 * b, 4 * (e + a) + 2 * b + 1
            wt[m] = wt[m + 1] = w[2 * a + b]


@njit
def _foundation_jacobian(X, V, hb, fnd_el, fnd_w, fnd_k, fnd_c, p, er, fq, fv, J):
    """Add a lip's foundation Jacobian ``fq dQ/dq + fv dQ/dv`` to its block ``J``; a spring's
    11 coordinates are its element's 8 and the holder's 3."""
    cs, sn = math.cos(hb[2]), math.sin(hb[2])
    ax, ay = cs * er[0] - sn * er[1], sn * er[0] + cs * er[1]
    dof, wt = np.empty(11, dtype=np.int64), np.empty(8)
    vec, gq, gv, dvec = np.empty(11), np.empty(11), np.empty(11), np.empty(11)
    hold = J.shape[0] - 3
    dof[8], dof[9], dof[10] = hold, hold + 1, hold + 2
    for g in range(fnd_el.shape[0]):
        k, c = fnd_k[g], fnd_c[g]
        f, rpx, rpy, dx, dy, dvx, dvy = _spring(X, V, fnd_el[g], fnd_w[g], hb, cs, sn, p[g], ax, ay, k, c)
        gamma = -rpy * ax + rpx * ay
        _element_dofs(fnd_el[g], fnd_w[g], dof, wt)
        for m in range(0, 8, 2):
            # Q of the cable = -w a F; dF/dx_1 = k w a; d(-w a)/dtheta = -w perp(a)
            vec[m], vec[m + 1] = -wt[m] * ax, -wt[m] * ay
            gq[m], gq[m + 1] = k * wt[m] * ax, k * wt[m] * ay
            gv[m], gv[m + 1] = c * wt[m] * ax, c * wt[m] * ay
            dvec[m], dvec[m + 1] = wt[m] * ay, -wt[m] * ax
        vec[8], vec[9], vec[10] = ax, ay, gamma
        # dF/dtheta: the axis turns (perp(a)), and so do the holder point (perp(R p)) and its
        # velocity (-omega R p)
        dth = k * (-ay * dx + ax * dy - gamma) + c * (-ay * dvx + ax * dvy + hb[5] * (ax * rpx + ay * rpy))
        gq[8], gq[9], gq[10] = -k * ax, -k * ay, dth
        gv[8], gv[9], gv[10] = -c * ax, -c * ay, -c * gamma
        dvec[8], dvec[9], dvec[10] = -ay, ax, 0.0
        for i in range(11):
            for j in range(11):
                J[dof[i], dof[j]] += fq * vec[i] * gq[j] + fv * vec[i] * gv[j]
            J[dof[i], dof[10]] += fq * dvec[i] * f


@njit
def _contact_jacobian(con_el, con_w, pl, law, flags, slip, fq, fv, J):
    """Add a lip's contact Jacobian (points in contact) to its block ``J``."""
    nx, ny = pl[P_NX], pl[P_NY]
    tx, ty = -ny, nx
    dof, wt = np.empty(8, dtype=np.int64), np.empty(8)
    kq = np.empty((2, 2))
    for p in range(con_el.shape[0]):
        a = flags[p]
        if a == 0.0:
            continue
        sg = slip[p]
        st = a * (1.0 - abs(sg))
        # d(force)/d(x, v) of the point, 2 x 2: n (x) dfn + tau (x) dft
        for r in range(2):
            nr, tr = (nx, tx) if r == 0 else (ny, ty)
            for s in range(2):
                ns, ts = (nx, tx) if s == 0 else (ny, ty)
                dfn_q, dfn_v = -a * law[W_K] * ns, -a * law[W_D] * ns
                dft_q = -st * law[W_KT] * ts - sg * law[W_MU] * dfn_q
                dft_v = -st * law[W_DT] * ts - sg * law[W_MU] * dfn_v
                kq[r, s] = fq * (nr * dfn_q + tr * dft_q) + fv * (nr * dfn_v + tr * dft_v)
        _element_dofs(con_el[p], con_w[p], dof, wt)
        for i in range(8):
            if wt[i] != 0.0:
                for j in range(8):
                    if wt[j] != 0.0:
                        J[dof[i], dof[j]] += wt[i] * wt[j] * kq[i % 2, j % 2]


@njit
def _emit(J, lidx, lbidx, l, T, n):
    """Append the non-zero entries of lip ``l``'s block ``J`` as local-index triplets."""
    m = J.shape[0] - 3
    for i in range(J.shape[0]):
        ri = lidx[l, i // 4, i % 4] if i < m else lbidx[l, i - m]
        for j in range(J.shape[1]):
            if J[i, j] != 0.0:
                T[n, 0], T[n, 1], T[n, 2] = ri, (lidx[l, j // 4, j % 4] if j < m else lbidx[l, j - m]), J[i, j]
                n += 1
    return n


@njit
def lip_jacobian(q, v, fq, fv, idx, ref, bidx, bref, lidx, lbidx, fnd_el, fnd_w, fnd_k, fnd_c, fnd_p, fnd_e,
                 con_el, con_w, pl, law, flags, slip, cab_first, ca, cb, beam, T):
    """Triplets ``(row, column, value)`` (the loads object's local indices ``lidx``, ``lbidx``)
    of ``fq dQ/dq + fv dQ/dv`` of all lips' foundation, contact and cable forces ``Q`` into
    ``T``; returns their number."""
    n_nodes = idx.shape[1]
    X, V = np.empty((n_nodes, 4)), np.empty((n_nodes, 4))
    J = np.empty((4 * n_nodes + 3, 4 * n_nodes + 3))
    work = np.empty((21, 8))
    n = 0
    for l in range(idx.shape[0]):
        _gather(q, v, idx, ref, l, X, V)
        hb = _holder(q, v, bidx, bref, l)
        J[:] = 0.0
        _foundation_jacobian(X, V, hb, fnd_el, fnd_w, fnd_k, fnd_c, fnd_p[l], fnd_e[l], fq, fv, J)
        _contact_jacobian(con_el, con_w, pl, law, flags[l], slip[l], fq, fv, J)
        _cables_jacobian(X, V, cab_first, ca, cb, beam, fq, fv, J, work)
        n = _emit(J, lidx, lbidx, l, T, n)
    return n


# ============================================================================= kernels: contact set
@njit
def _point_update(x, y, vx, vy, pl, t, law, a0, s0, anc0, v_stick):
    """New active-set state ``(a, s, anchor)`` of one point from a converged state
    (:func:`cupmech.model.lip_contact.update_contact_states`, one point)."""
    nx, ny = pl[P_NX], pl[P_NY]
    rx, ry = x - (pl[P_X] + pl[P_VX] * t), y - (pl[P_Y] + pl[P_VY] * t)
    wx, wy = vx - pl[P_VX], vy - pl[P_VY]
    xt, vt = -ny * rx + nx * ry, -ny * wx + nx * wy
    pen = law[W_OFF] - (nx * rx + ny * ry)
    fn_lin = law[W_K] * pen - law[W_D] * (nx * wx + ny * wy)
    a = 1.0 if (pen > 0.0 and fn_lin > 0.0) else 0.0
    sg = s0 if a > 0.0 else 0.0
    anc = anc0
    new = a > 0.0 and a0 <= 0.0
    if new:
        anc, sg = xt, 0.0
    cont = a > 0.0 and a0 > 0.0
    fn = fn_lin if fn_lin > 0.0 else 0.0
    spring = law[W_KT] * (xt - anc) + law[W_DT] * vt
    if ((cont and s0 == 0.0) or new) and abs(spring) > law[W_MU] * fn:
        sg = 1.0 if spring > 0.0 else (-1.0 if spring < 0.0 else 0.0)
    if cont and s0 != 0.0 and s0 * vt < v_stick:
        anc = xt - s0 * law[W_MU] * fn / law[W_KT]
        sg = 0.0
    return a, sg, anc


@njit
def update_contact_sets(q, v, t, idx, ref, con_el, con_w, pl, law, flags, slip, anchor, last_gap, skip_gap,
                        v_stick, count_friction):
    """Active-set update of all lips' contact points after a Newton solve (in place); a lip
    ``skip_gap`` [m] or more from the plane at the last read-out with no point in contact is
    left alone. Returns the number of points whose contact flag changed (and, with
    ``count_friction``, whose stick/slip state changed)."""
    n_nodes = idx.shape[1]
    X, V = np.empty((n_nodes, 4)), np.empty((n_nodes, 4))
    n_contact = n_any = 0
    for l in range(idx.shape[0]):
        near = last_gap[l] <= skip_gap
        for k in range(con_el.shape[0]):
            if flags[l, k] != 0.0:
                near = True
        if not near:
            continue
        _gather(q, v, idx, ref, l, X, V)
        for k in range(con_el.shape[0]):
            x, y = _point(X, con_el[k], con_w[k])
            vx, vy = _point(V, con_el[k], con_w[k])
            a, sg, anc = _point_update(x, y, vx, vy, pl, t, law, flags[l, k], slip[l, k], anchor[l, k], v_stick)
            if a != flags[l, k]:
                n_contact += 1
            if a != flags[l, k] or sg != slip[l, k]:
                n_any += 1
            flags[l, k], slip[l, k], anchor[l, k] = a, sg, anc
    return n_any if count_friction else n_contact


# ============================================================================= kernels: read-out
@njit
def _poly_volume(px, py, m, a0x, a0y, axx, axy):
    """pi * first moment about the axis (a0, ax) of the closed polygon ``(px, py)[:m]`` (Pappus,
    half a revolution; :func:`cupmech.model.lip._volumes`)."""
    acc = 0.0
    r_first = z_first = r_prev = z_prev = 0.0
    for i in range(m):
        dx, dy = px[i] - a0x, py[i] - a0y
        r = abs(dy * axx - dx * axy)
        z = dx * axx + dy * axy
        if i == 0:
            r_first, z_first = r, z
        else:
            acc += (r_prev + r) * (r_prev * z - r * z_prev)
        r_prev, z_prev = r, z
    acc += (r_prev + r_first) * (r_prev * z_first - r_first * z_prev)
    return math.pi * abs(acc) / 6.0


@njit
def _seal_closure(sx, sy, m, p, n, off):
    """Where the chamber boundary leaves the lip (:func:`cupmech.model.lip._chamber_half_volumes`):
    ``(first, xs, ys)``, the first sample whose outer face reaches the plane (interpolated
    between it and the one before), or the sample nearest the plane if none does."""
    first, kmin = -1, 0
    gmin = math.inf
    g_prev = g_lo = g_first = 0.0
    for i in range(m):
        g = (sx[i] - p[0]) * n[0] + (sy[i] - p[1]) * n[1] - off
        if first < 0 and g <= 0.0:
            first, g_lo, g_first = i, g_prev, g
        if g < gmin:
            gmin, kmin = g, i
        g_prev = g
    lam = 1.0
    if first < 0:
        first = kmin
    elif first > 0:
        lam = g_lo / (g_lo - g_first)          # g_lo > 0 >= g_first
    lam = min(max(lam, 0.0), 1.0)
    lo = max(first - 1, 0)
    return first, sx[lo] + lam * (sx[first] - sx[lo]), sy[lo] + lam * (sy[first] - sy[lo])


@njit
def _half_volume(sx, sy, m, a0, ax, p, n, off, cap_height, px, py):
    """Half chamber volume [m^3] of one lip side with centre-line samples ``(sx, sy)[:m]`` from
    the root to the edge (:func:`cupmech.model.lip._chamber_half_volumes` for one lip; ``px``,
    ``py``: work arrays of length m + 3)."""
    first, xs, ys = _seal_closure(sx, sy, m, p, n, off)
    px[0], py[0] = a0[0], a0[1]
    for i in range(m):
        if i < first:
            px[1 + i], py[1 + i] = sx[i], sy[i]
        else:
            px[1 + i], py[1 + i] = xs, ys
    an = ax[0] * n[0] + ax[1] * n[1]
    d = (p[0] - a0[0]) * n[0] + (p[1] - a0[1]) * n[1]
    if abs(an) > 0.1 and d / an > 0.0:
        h = (xs - p[0]) * n[0] + (ys - p[1]) * n[1]
        px[m + 1], py[m + 1] = xs - h * n[0], ys - h * n[1]
        px[m + 2], py[m + 2] = a0[0] + d / an * ax[0], a0[1] + d / an * ax[1]
    else:
        s = (xs - a0[0]) * ax[0] + (ys - a0[1]) * ax[1]
        px[m + 1], py[m + 1] = a0[0] + s * ax[0], a0[1] + s * ax[1]
        px[m + 2], py[m + 2] = px[m + 1], py[m + 1]
    v = _poly_volume(px, py, m + 3, a0[0], a0[1], ax[0], ax[1])
    # the cap: the lip to its edge, then perpendicular to the axis, plus a cylinder under the mouth
    for i in range(m):
        px[1 + i], py[1 + i] = sx[i], sy[i]
    ex, ey = sx[m - 1] - a0[0], sy[m - 1] - a0[1]
    s = ex * ax[0] + ey * ax[1]
    px[m + 1], py[m + 1] = a0[0] + s * ax[0], a0[1] + s * ax[1]
    r_edge = abs(ex * -ax[1] + ey * ax[0])
    cap = _poly_volume(px, py, m + 2, a0[0], a0[1], ax[0], ax[1]) + 0.5 * math.pi * r_edge**2 * cap_height
    return min(v, cap)


@njit
def _contact_readout(X, V, con_el, con_w, pl, t, law, flags, slip, anchor):
    """A lip's seal gap and contact resultants: the smallest outer-face gap [m], the normal and
    tangential force [N] and the resultant ``(F_x, F_y, M_z)`` about the origin [N, N, N m]."""
    nx, ny = pl[P_NX], pl[P_NY]
    px, py = pl[P_X] + pl[P_VX] * t, pl[P_Y] + pl[P_VY] * t
    gmin = math.inf
    fn_s = ft_s = fx_s = fy_s = mz = 0.0
    for k in range(con_el.shape[0]):
        x, y = _point(X, con_el[k], con_w[k])
        g = (x - px) * nx + (y - py) * ny - law[W_OFF]
        if g < gmin:
            gmin = g
        if flags[k] != 0.0:
            vx, vy = _point(V, con_el[k], con_w[k])
            fn, ft = _contact_law(x, y, vx, vy, pl, t, law, flags[k], slip[k], anchor[k])
            fx, fy = nx * fn - ny * ft, ny * fn + nx * ft
            fn_s += fn
            ft_s += ft
            fx_s += fx
            fy_s += fy
            mz += x * fy - y * fx
    return gmin, fn_s, ft_s, fx_s, fy_s, mz


@njit
def lip_readout(q, v, t, idx, ref, bidx, bref, apl, aal, smp_el, smp_w, con_el, con_w, pl, law, flags, slip,
                anchor, cap_height, out, last_gap):
    """Per lip (rows of ``out``): half chamber volume [m^3], seal gap [m], normal and tangential
    contact force [N], contact resultant ``(F_x, F_y, M_z)`` [N, N, N m]; the seal gaps are also
    kept in ``last_gap`` (the contact-set update skips lips far from the plane). The chamber is
    bounded by the centre-line samples ``(smp_el, smp_w)``."""
    n_nodes, m = idx.shape[1], smp_el.shape[0]
    X, V = np.empty((n_nodes, 4)), np.empty((n_nodes, 4))
    sx, sy = np.empty(m), np.empty(m)
    wx, wy = np.empty(m + 3), np.empty(m + 3)
    a0, ax, p = np.empty(2), np.empty(2), np.empty(2)
    p[0], p[1] = pl[P_X] + pl[P_VX] * t, pl[P_Y] + pl[P_VY] * t
    nrm = pl[P_NX:P_NY + 1]
    for l in range(idx.shape[0]):
        _gather(q, v, idx, ref, l, X, V)
        hb = _holder(q, v, bidx, bref, l)
        cs, sn = math.cos(hb[2]), math.sin(hb[2])
        a0[0] = hb[0] + cs * apl[l, 0] - sn * apl[l, 1]
        a0[1] = hb[1] + sn * apl[l, 0] + cs * apl[l, 1]
        ax[0], ax[1] = math.cos(aal[l] + hb[2]), math.sin(aal[l] + hb[2])
        for i in range(m):
            sx[i], sy[i] = _point(X, smp_el[i], smp_w[i])
        out[l, 0] = _half_volume(sx, sy, m, a0, ax, p, nrm, law[W_OFF], cap_height, wx, wy)
        gmin, fn, ft, fx, fy, mz = _contact_readout(X, V, con_el, con_w, pl, t, law, flags[l], slip[l], anchor[l])
        out[l, 1], out[l, 2], out[l, 3], out[l, 4], out[l, 5], out[l, 6] = gmin, fn, ft, fx, fy, mz
        last_gap[l] = gmin


# ============================================================================= kernels: suction
@njit
def pressure_loads(q, idx, ref, side, dp, width, h, f_press, res):
    """Follower pressure ``dp[l]`` [Pa] on each lip's outer face
    (:meth:`cupmech.model.lip.LipHandle.set_pressure_difference`): nodal forces
    ``-dp b h side perp(t)/|t|`` (half at the root and the edge) into ``f_press[l]``, their
    resultant ``(F_x, F_y, M_z about the origin)`` into ``res[l]``."""
    n = idx.shape[1]
    for l in range(idx.shape[0]):
        fxs = fys = mz = 0.0
        for i in range(n):
            tx = ref[l, i, 2] + q[idx[l, i, 2]]
            ty = ref[l, i, 3] + q[idx[l, i, 3]]
            norm = max(math.hypot(tx, ty), 1e-300)
            c = -dp[l] * width * h * side[l] / norm
            if i == 0 or i == n - 1:
                c *= 0.5                      # the root's half goes through the clamp
            fx, fy = c * -ty, c * tx
            f_press[l, i, 0], f_press[l, i, 1] = fx, fy
            fxs += fx
            fys += fy
            mz += (ref[l, i, 0] + q[idx[l, i, 0]]) * fy - (ref[l, i, 1] + q[idx[l, i, 1]]) * fx
        res[l, 0], res[l, 1], res[l, 2] = fxs, fys, mz


# ============================================================================= the loads object
class LipLoads:
    """The foundation, contact, suction and weight of ANCF lips built with
    ``add_ancf_lip(..., compiled_loads=True)``, as one ``ObjectGenericODE2`` of ``mbs`` (see the
    module docstring). All lips must share the element count, contact points, section, contact
    law and a plane fixed or moving at constant velocity, and be clamped to rigid 2D bodies.

    Use: :meth:`add` the lips before ``mbs.Assemble()`` (again for lips built later, before the
    re-assembly), :meth:`finish` after it; then Exudyn calls :meth:`pre_newton` before every
    Newton residual and :meth:`jacobian` with every Jacobian. The caller updates the contact
    sets after each Newton solve (:meth:`update_contact_sets`, a post-Newton function) and may
    read the lips (:meth:`readout`) and load them with the chamber vacuum
    (:meth:`set_pressure`) in a pre-step function. Before a solve starts, :meth:`apply` sets the
    loads of the initial state (Exudyn's initial accelerations use them).

    Attributes
    ----------
    lips : list of LipHandle
    count_friction : bool
        :meth:`update_contact_sets` counts stick/slip changes as changes (Exudyn then repeats
        the step), not only contact changes.
    """

    def __init__(self):
        self.lips = []
        self.obj = None
        self.count_friction = True
        self._ready = False

    # -- building ----------------------------------------------------------------------------
    def add(self, mbs, lips) -> None:
        """Take over ``lips`` (LipHandles of ``add_ancf_lip(..., compiled_loads=True)``) and put
        their nodes and holders on the loads object (created at the first call); before
        ``mbs.Assemble()``."""
        from exudyn.itemInterface import ObjectGenericODE2

        lips = list(lips)
        for lp in lips:
            if lp.foundation_points is None:
                raise CupmechInputError("LipLoads: lips must be built with compiled_loads=True")
            self._check_compatible(lp)
        self.lips += lips
        self._holders = list(dict.fromkeys(_body_node(mbs, lp.body) for lp in self.lips))
        nodes = self._holders + [nd for lp in self.lips for nd in lp.nodes]
        nn = len(self.lips[0].nodes)
        base = 3 * len(self._holders)
        n = base + 4 * nn * len(self.lips)
        mass = _mass_matrix(self.lips, (base + np.arange(n - base)).reshape(len(self.lips), nn, 4), n)
        if self.obj is None:
            self.obj = int(mbs.AddObject(ObjectGenericODE2(nodeNumbers=nodes, massMatrix=mass, forceVector=[0.0] * n,
                                                           jacobianUserFunction=self.jacobian)))
            mbs.SetPreNewtonResidualUserFunction(self.pre_newton)
        else:
            mbs.SetObjectParameter(self.obj, "nodeNumbers", nodes)
            mbs.SetObjectParameter(self.obj, "massMatrix", mass)
            mbs.SetObjectParameter(self.obj, "forceVector", [0.0] * n)
        self._grow_states(len(lips))
        self._ready = False

    def _check_compatible(self, lp) -> None:
        if lp.plane.motion is not None or lp.plane.marker is not None:
            raise CupmechInputError("LipLoads: the plane must be fixed or move at constant velocity")
        l0 = self.lips[0] if self.lips else lp
        if (len(lp.nodes) != len(l0.nodes) or lp.contact_points != l0.contact_points or lp.plane != l0.plane
                or lp.contact_law != l0.contact_law or lp.section != l0.section or not lp.active_set
                or lp.foundation_points != l0.foundation_points):
            raise CupmechInputError("LipLoads: lips must share elements, contact points, section, law and plane "
                                    "and be in active-set form")

    def _grow_states(self, k: int) -> None:
        """Extend the per-lip state arrays by ``k`` new lips (old rows kept)."""
        L, l0 = len(self.lips), self.lips[0]
        nc, n = len(l0.contact_points), len(l0.nodes)
        old = L - k
        for name, shape in (("flags", (nc,)), ("slip", (nc,)), ("anchor", (nc,)), ("f_press", (n, 2)),
                            ("f_grav", (n, 4))):
            a = np.zeros((L,) + shape)
            if old:
                a[:old] = getattr(self, name)
            setattr(self, name, a)
        last = np.full(L, -np.inf)
        if old:
            last[:old] = self.last_gap
        self.last_gap = last
        for i, lp in enumerate(self.lips[old:], start=old):
            self.f_grav[i] = _weight_loads(lp)
            self.flags[i], self.slip[i], self.anchor[i] = lp._flags, lp._slip, lp._anchor
        for i, lp in enumerate(self.lips):          # the handles view the states
            lp._flags, lp._slip, lp._anchor = self.flags[i], self.slip[i], self.anchor[i]

    def finish(self, mbs) -> None:
        """Index arrays of the assembled system (call after every ``mbs.Assemble()``)."""
        from cupmech.model.lip import _dense_points

        lips = self.lips
        for lp in lips:
            lp._finish(mbs)
        l0 = lips[0]
        self.idx = np.stack([lp._idx for lp in lips]).astype(np.int64)
        self.ref = np.stack([lp._ref for lp in lips])
        self.bidx = np.stack([lp._bidx for lp in lips]).astype(np.int64)
        self.bref = np.stack([lp._bref for lp in lips])
        hpos = {nd: 3 * i for i, nd in enumerate(self._holders)}
        self.lbidx = np.array([[hpos[_body_node(mbs, lp.body)] + c for c in range(3)] for lp in lips], dtype=np.int64)
        n = len(l0.nodes)
        base = 3 * len(self._holders)
        self.lidx = (base + np.arange(len(lips) * n * 4, dtype=np.int64)).reshape(len(lips), n, 4)
        fp = np.array(l0.foundation_points, dtype=float)          # (ng, 4): element, xi, k, c
        h = l0.section.length / l0.n_elements
        self.fnd_el, self.fnd_w = _point_weights([(int(e), xi) for e, xi in fp[:, :2]], h)
        self.fnd_k, self.fnd_c = fp[:, 2].copy(), fp[:, 3].copy()
        self.fnd_p = np.stack([np.asarray(lp.foundation_local, dtype=float) for lp in lips])   # (L, ng, 2)
        self.fnd_e = np.stack([np.asarray(lp.foundation_direction, dtype=float) for lp in lips])
        self.con_el, self.con_w = _point_weights(l0.contact_points, h)
        self.smp_el, self.smp_w = _point_weights(_dense_points(l0.n_elements, h), h)
        self.apl = np.stack([np.asarray(lp.axis_point_local, dtype=float) for lp in lips])
        self.aal = np.array([lp.axis_angle_local for lp in lips])
        self.side = np.array([float(lp.side) for lp in lips])
        pl = l0.plane
        self.pl = np.array([*pl.point, *pl.normal, *pl.velocity], dtype=float)
        k, d, mu, _ = l0.contact_law
        self.law = np.array([k, d, mu, k, d, l0.contact_offset])
        self.cap_height = 0.5 * l0.section.thickness + l0.section.length
        self.h = h
        self.cab_first = len(l0.cables)                # the elements Exudyn holds, from the root
        self.ca, self.cb = _cable_points(h)
        self.beam = np.array(l0.beam, dtype=float)
        self.F = np.zeros(base + self.idx.size)
        self._T = np.zeros((len(lips) * (4 * n + 3) ** 2, 3))
        self.readouts = np.zeros((len(lips), 7))
        self._jac = _exudyn().MatrixContainer()
        # the kernel's arguments after (q, v, t); all arrays are updated in place from here on
        self._force_args = (self.idx, self.ref, self.bidx, self.bref, self.lidx, self.lbidx, self.fnd_el, self.fnd_w,
                            self.fnd_k, self.fnd_c, self.fnd_p, self.fnd_e, self.con_el, self.con_w, self.pl, self.law,
                            self.flags, self.slip, self.anchor, self.f_grav, self.f_press, self.cab_first, self.ca,
                            self.cb, self.beam, self.F)
        self._ready = True

    # -- Exudyn user functions ---------------------------------------------------------------
    def forces(self, q, v, t) -> np.ndarray:
        """The loads object's generalized forces at the state ``q``, ``v`` and time ``t`` [s]."""
        lip_forces(q, v, float(t), *self._force_args)
        return self.F

    def apply(self, mbs, q, v, t) -> None:
        """Set the loads of the state ``q``, ``v`` (system ODE2 coordinates and velocities) at
        time ``t`` [s], e.g. the initial state before a solve."""
        self.forces(q, v, t)
        mbs.SetObjectParameter(self.obj, "forceVector", self.F)

    def pre_newton(self, mbs, t, newton_it, discontinuous_it) -> None:
        """Exudyn's pre-Newton-residual function: the loads of the Newton iterate."""
        sd = mbs.systemData
        lip_forces(sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), t, *self._force_args)
        mbs.SetObjectParameter(self.obj, "forceVector", self.F)

    def jacobian(self, mbs, t, item, q_local, v_local, f_ode2, f_ode2_t):
        """The loads object's Jacobian function: ``-(f_ode2 dQ/dq + f_ode2_t dQ/dv)`` of the lips'
        loads ``Q`` (the left-hand side's; local indices, sparse triplets). Without it Exudyn
        differentiates the object numerically, one residual per coordinate."""
        sd = mbs.systemData
        cnt = lip_jacobian(sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), -float(f_ode2), -float(f_ode2_t),
                           self.idx, self.ref, self.bidx, self.bref, self.lidx, self.lbidx, self.fnd_el, self.fnd_w,
                           self.fnd_k, self.fnd_c, self.fnd_p, self.fnd_e, self.con_el, self.con_w, self.pl, self.law,
                           self.flags, self.slip, self.cab_first, self.ca, self.cb, self.beam, self._T)
        self._jac.SetWithSparseMatrixCSR(self.F.size, self.F.size, self._T[:cnt], useDenseMatrix=False)
        return self._jac

    # -- per step ----------------------------------------------------------------------------
    def update_contact_sets(self, q, v, t) -> int:
        """Active-set update after a Newton solve (in place); returns the number of changes
        (contact changes, and stick/slip changes with :attr:`count_friction`)."""
        from cupmech.model.lip import _SKIP_GAP
        from cupmech.model.lip_contact import STICK_VELOCITY

        return int(update_contact_sets(q, v, float(t), self.idx, self.ref, self.con_el, self.con_w, self.pl, self.law,
                                       self.flags, self.slip, self.anchor, self.last_gap, _SKIP_GAP, STICK_VELOCITY,
                                       self.count_friction))

    def readout(self, q, v, t) -> np.ndarray:
        """Per lip (rows): half chamber volume [m^3], seal gap [m], normal and tangential contact
        force [N], contact resultant ``(F_x, F_y, M_z about the origin)`` [N, N, N m] at the
        state ``q``, ``v`` and time ``t`` [s] (:meth:`cupmech.model.lip.LipHandle.readout` of each lip)."""
        lip_readout(q, v, float(t), self.idx, self.ref, self.bidx, self.bref, self.apl, self.aal, self.smp_el,
                    self.smp_w, self.con_el, self.con_w, self.pl, self.law, self.flags, self.slip, self.anchor,
                    self.cap_height, self.readouts, self.last_gap)
        return self.readouts

    def set_pressure(self, q, dp) -> np.ndarray:
        """Load every lip with the pressure difference ``dp[l] = p_a - p_chamber`` [Pa] from the
        node slopes of ``q`` (until the next call); returns the resultants (L, 3) of the nodal
        loads ``(F_x, F_y, M_z about the origin)`` [N, N, N m]."""
        dp = np.asarray(dp, dtype=float)
        if dp.shape != (len(self.lips),) or not np.all(np.isfinite(dp)):
            raise CupmechInputError("dp: one finite pressure difference [Pa] per lip")
        res = np.zeros((len(self.lips), 3))
        pressure_loads(q, self.idx, self.ref, self.side, dp, self.lips[0].section.width, self.h, self.f_press, res)
        for lp, x in zip(self.lips, dp.tolist()):
            lp._dp = x
        return res


def _exudyn():
    from cupmech.model import _exu

    return _exu.exudyn()


def _body_node(mbs, body) -> int:
    from cupmech.model import _exu

    node = _exu.body_node(mbs, body)
    if node is None:
        raise CupmechInputError("LipLoads: lips must be clamped to rigid bodies, not the ground")
    return int(node)


def _point_weights(points, h: float):
    """``(element (k,), Hermite weights (k, 4))`` of lip points ``[(element, xi [m]), ...]``."""
    from cupmech.model.lip import hermite_weights

    el = np.array([e for e, _ in points], dtype=np.int64)
    return el, np.array([hermite_weights(float(xi), h) for _, xi in points]).reshape(-1, 4)


def _shape_derivatives(x: float, h: float):
    """``S'`` and ``S''`` (4 each) of the cubic Hermite element of length ``h`` at ``x`` [m]
    (Exudyn's ``ComputeShapeFunctions_x``/``_xx``)."""
    h2, h3 = h * h, h * h * h
    sx = [-6.0 * x / h2 + 6.0 * x * x / h3, 1.0 - 4.0 * x / h + 3.0 * x * x / h2,
          6.0 * x / h2 - 6.0 * x * x / h3, -2.0 * x / h + 3.0 * x * x / h2]
    sxx = [12.0 * x / h3 - 6.0 / h2, 6.0 * x / h2 - 4.0 / h, 6.0 / h2 - 12.0 * x / h3, 6.0 * x / h2 - 2.0 / h]
    return sx, sxx


def _cable_points(h: float):
    """Integration points of a cable element of length ``h`` [m]: axial rows ``(S'(4), factor)``
    at the 5 Gauss points of the order-9 rule, bending rows ``(S'(4), S''(4), factor)`` at the 3
    of the order-5 rule (as ObjectANCFCable2D)."""
    rows = []
    for n_pts, with_xx in ((5, False), (3, True)):
        xg, wg = np.polynomial.legendre.leggauss(n_pts)
        out = []
        for xi, w in zip(xg, wg):
            x = 0.5 * h * (xi + 1.0)
            sx, sxx = _shape_derivatives(x, h)
            out.append(sx + (sxx if with_xx else []) + [0.5 * h * w])
        rows.append(np.array(out))
    return rows[0], rows[1]


def _mass_matrix(lips, lidx, n: int):
    """The loads object's mass matrix (``n`` x ``n``, sparse): the consistent mass of the cable
    elements it carries (all but each lip's Exudyn root elements), ``rho A int S_a S_b dx`` by
    the 4-point Gauss rule (exact; as ObjectANCFCable2D)."""
    from cupmech.model import _exu
    from cupmech.model.lip import hermite_weights

    trip = []
    for l, lp in enumerate(lips):
        h = lp.section.length / lp.n_elements
        xg, wg = np.polynomial.legendre.leggauss(4)
        m = np.zeros((4, 4))
        for xi, w in zip(xg, wg):
            sv = hermite_weights(0.5 * h * (xi + 1.0), h)
            m += np.outer(sv, sv) * lp.section.rho_A * 0.5 * h * w
        for e in range(len(lp.cables), lp.n_elements):
            for a in range(4):
                for b in range(4):
                    for i in range(2):
                        r = lidx[l, e + a // 2, 2 * (a % 2) + i]
                        c = lidx[l, e + b // 2, 2 * (b % 2) + i]
                        trip.append((r, c, m[a, b]))
    mc = _exu.exudyn().MatrixContainer()
    mc.SetWithSparseMatrixCSR(n, n, np.array(trip, dtype=float).reshape(-1, 3), useDenseMatrix=False)
    return mc


def _weight_loads(lp) -> np.ndarray:
    """Nodal generalized weight (n, 4) of a lip (``LoadMassProportional`` of its cables)."""
    n = len(lp.nodes)
    out = np.zeros((n, 4))
    if lp.gravity is None:
        return out
    g = np.asarray(lp.gravity, dtype=float)[:2]
    h = lp.section.length / lp.n_elements
    w = lp.section.rho_A * element_weight_integrals(h)
    for e in range(lp.n_elements):
        out[e, 0:2] += w[0] * g
        out[e, 2:4] += w[1] * g
        out[e + 1, 0:2] += w[2] * g
        out[e + 1, 2:4] += w[3] * g
    return out
