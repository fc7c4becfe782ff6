"""The pneumatic network's step kernels: one backward-Euler step of the line and chamber masses.

Plain Python over floats and float64 arrays, compiled by Numba when available
(:mod:`cupmech.model._jit`; about 2 microseconds per ``advance`` of six cups) and otherwise run
as they are, with the same results. They read the network's packed parameters (``_P_*``) and
work array (``_W_*``); :class:`~cupmech.model.pneumatics.network.PneumaticNetwork` fills both,
and the reduced impact's pre-step kernel calls :func:`_step_kernel` and :func:`_rebase_chamber`
on its own copies. The orifice law is :mod:`cupmech.physics.pneumatic_laws` evaluated per
scalar (:func:`_orifice_scalar`).
"""

from __future__ import annotations

import math

from cupmech.model._jit import njit
from cupmech.physics.pneumatic_laws import _C, _E1, _E2, _EPS_LIN, _PSI_C, _PSI_L, _XC, _XL

# Packed scalar parameters of a network (``PneumaticNetwork._par``, float64), read by the kernels.
# Module-level ints: compile-time constants under Numba.
_P_RT = 0           #: R T [J/kg]
_P_PA = 1           #: ambient pressure [Pa]
_P_CDT = 2          #: trigger conductance per area cd / sqrt(R T) [s/m]
_P_CDL = 3          #: leak conductance per area cd_leak / sqrt(R T) [s/m]
_P_GV = 4           #: check-valve conductance cd_leak vent_area / sqrt(R T) [m s]
_P_ASIDE = 5        #: trigger side opening area [m^2]
_P_TWO_PI_RH = 6    #: 2 pi r_h [m]
_P_QFREE = 7        #: pump free flow [m^3/s]
_P_VACMAX = 8       #: pump shut-off vacuum [Pa]
_P_PUMP = 9         #: pump running (1.0) or off (0.0)
_N_PAR = 10

#: the fast step's (:meth:`PneumaticNetwork.advance`, the impact pre-step's) relative Newton
#: tolerance of the pressures [1], line iterations and volume floor [m^3]
ADVANCE_TOL = 1e-7
ADVANCE_MAX_ITER = 30
ADVANCE_V_MIN = 1e-12

# Columns of the per-step work array ``PneumaticNetwork._wk`` (float64, (n + 1, _N_WK)). Rows
# 0..k-1 of the first columns hold the k chambers with an open trigger (chamber index in
# ``_iw[j]``), _W_MNEW the new masses (rows 0..n: line, chambers), _W_VN the end-of-step
# chamber volumes (rows 0..n-1).
_W_C = 0            #: c_i = V_i / (R T) [kg/Pa]
_W_M = 1            #: old mass m_i [kg]
_W_GT = 2           #: trigger conductance [m s]
_W_GL = 3           #: leak conductance [m s]
_W_P0 = 4           #: old-mass pressure m_i / c_i [Pa]
_W_P = 5            #: pressure iterate [Pa]
_W_F = 6            #: arrow-head: net inflow [kg/s]
_W_R = 7            #: arrow-head: residual, then Newton update
_W_A = 8            #: arrow-head: diagonal of the Schur elimination
_W_E = 9            #: arrow-head: coupling h d mdot_trig / d p_L
_W_ML = 10          #: nested: leak flow of the last evaluation [kg/s]
_W_MT = 11          #: nested: trigger flow of the last evaluation [kg/s]
_W_MNEW = 12
_W_VN = 13
_N_WK = 14

_ARROWHEAD_ITER = 8  #: iterations of the arrow-head fast path before the safeguarded fallback


@njit
def _orifice_scalar(p_up, p_dn, g):
    """Scalar ``(mdot, d/dp_up, d/dp_dn)`` for air [kg/s, kg/(s Pa)]; ``g = cd A / sqrt(R T)``
    [m s]. A kernel (compiled when Numba is available)."""
    if g == 0.0:
        return 0.0, 0.0, 0.0
    if p_up >= p_dn:
        hi, lo, sg = p_up, p_dn, 1.0
    else:
        hi, lo, sg = p_dn, p_up, -1.0
    x = lo / hi
    if x <= _XC:
        psi, dpsi = _PSI_C, 0.0
    elif x >= _XL:
        psi, dpsi = _PSI_L * (1.0 - x) / _EPS_LIN, -_PSI_L / _EPS_LIN
    else:
        a = x**_E1
        b = x**_E2
        psi = math.sqrt(_C * (a - b))
        dpsi = _C * (_E1 * a - _E2 * b) / (x * 2.0 * psi)
    m = g * hi * psi
    d_hi = g * (psi - x * dpsi)
    d_lo = g * dpsi
    if sg > 0:
        return m, d_hi, d_lo
    return -m, -d_lo, -d_hi


@njit
def _pump_flow(par, pl):
    """Pump mass outflow [kg/s] at line pressure ``pl`` [Pa] and its derivative [kg/(s Pa)]."""
    if par[_P_PUMP] == 0.0:
        return 0.0, 0.0
    q_free = par[_P_QFREE]
    vac_max = par[_P_VACMAX]
    frac = 1.0 - (par[_P_PA] - pl) / vac_max
    if frac <= 0.0:
        return 0.0, 0.0
    if frac >= 1.0:
        q, dq = q_free, 0.0
    else:
        q, dq = q_free * frac, q_free / vac_max
    RT = par[_P_RT]
    return pl * q / RT, (q + pl * dq) / RT


@njit
def _commit(par, m, vol, mdot, wk, h, gauge):
    """Accept the step: volumes and masses from the work array, ``mdot = (m_new - m_old) / h``,
    chamber gauges ``m RT / V - p_a`` [Pa]."""
    n = m.shape[0] - 1
    RT = par[_P_RT]
    pa = par[_P_PA]
    for i in range(n):
        vol[i + 1] = wk[i, _W_VN]
    for i in range(n + 1):
        mm = wk[i, _W_MNEW]
        mdot[i] = (mm - m[i]) / h
        m[i] = mm
    for i in range(n):
        gauge[i] = m[i + 1] * RT / vol[i + 1] - pa


@njit
def _rebase_chamber(m, vol, mdot, k, volume, pressure, RT):
    """Chamber ``k`` (state index, 1-based: 0 is the line) re-based to ``volume`` [m^3] at the
    absolute ``pressure`` [Pa]: its gas mass to match, its last mass flow zero (kernel shared by
    :meth:`PneumaticNetwork.reset_chamber` and the impact pre-step)."""
    vol[k] = volume
    m[k] = pressure * volume / RT
    mdot[k] = 0.0


@njit
def _step_kernel(par, m, vol, mdot, v_new, gaps, leaks, h, tol, max_iter, v_min, wk, iw, gauge):
    """One backward-Euler step of the masses (safeguarded scalar Newton), in place.

    With ``c = V_new / (R T)`` the step solves, for the chambers and the line,

    .. math::

       F_i(p_i; p_L) = c_i p_i - m_i - h\\,(\\dot m_{leak,i}(p_i) - \\dot m_{trig,i}(p_i, p_L)) = 0,

       G(p_L) = c_L p_L - m_L - h\\,(\\textstyle\\sum_i \\dot m_{trig,i}(p_i(p_L), p_L)
                - \\dot m_{pump}(p_L)) = 0.

    Every ``F_i`` increases strictly with ``p_i`` and ``G`` (the chambers solved for the
    given ``p_L``) with ``p_L``; the discrete maximum principle brackets each root between
    the old-mass pressures ``m/c``, the ambient pressure and (line) the pump's shut-off
    pressure. The coupled system is first tried by plain Newton on the arrow-head Jacobian
    (:func:`_arrowhead`); if that leaves the bracket or does not converge quickly, each scalar
    equation is solved by Newton's method safeguarded by bisection of its bracket: the orifice
    flow's square-root shape near zero pressure drop makes plain Newton oscillate without
    converging when an area is large (an unsealed lip, ~1e-4 m^2). Chambers with a closed
    trigger do not depend on ``p_L`` and are solved once (nothing to solve when nothing
    flows); the line iteration re-solves only the open chambers, warm-started. The masses are
    updated with the flows of the last evaluation, the same numbers on both sides of every
    orifice, so mass is conserved to round-off.

    Parameters
    ----------
    par : ndarray (_N_PAR,)
        Packed parameters (``_P_*``).
    m, vol, mdot : ndarray (1 + n,)
        State ``[line, chambers]``: gas masses [kg], volumes [m^3], last mass-change rates
        [kg/s]; updated in place on success.
    v_new, gaps, leaks : ndarray (>= n,)
        End-of-step chamber volumes [m^3] (floored at ``v_min``), trigger gaps [m] (<= 0
        closed), leak areas [m^2] (<= 0 none).
    h, tol, max_iter
        Step [s], relative Newton tolerance, line iterations (chambers: at least 60).
    wk, iw : ndarray (n + 1, _N_WK) float64, (n,) int64
        Work arrays (``_W_*``).
    gauge : ndarray (n,)
        Out: chamber gauge pressures [Pa] at the end of the step.

    Returns
    -------
    int
        Newton iterations of the step (the largest count of any scalar or coupled iteration);
        -1 if the line iteration diverged, -2 if an input has fewer than ``n`` values (then
        nothing is modified).
    """
    n = m.shape[0] - 1
    if v_new.shape[0] < n or gaps.shape[0] < n or leaks.shape[0] < n:
        return -2
    RT = par[_P_RT]
    pa = par[_P_PA]
    cdt = par[_P_CDT]
    cdl = par[_P_CDL]
    gv = par[_P_GV]
    a_side = par[_P_ASIDE]
    two_pi_rh = par[_P_TWO_PI_RH]
    pump_on = par[_P_PUMP] != 0.0
    inner_iter = max_iter if max_iter > 60 else 60
    for i in range(n + 1):
        wk[i, _W_MNEW] = m[i]
    k = 0   # chambers with an open trigger (rows 0..k-1 of wk, indices in iw)
    its = 0
    for i in range(n):
        vi = v_new[i]
        vi = vi if vi > v_min else v_min
        wk[i, _W_VN] = vi
        gi = gaps[i]
        la = leaks[i]
        gl = cdl * la if la > 0.0 else 0.0
        ci = vi / RT
        mi = m[i + 1]
        if gi > 0.0:
            a = two_pi_rh * gi
            iw[k] = i
            wk[k, _W_C] = ci
            wk[k, _W_M] = mi
            wk[k, _W_GT] = cdt * (a if a < a_side else a_side)
            wk[k, _W_GL] = gl
            wk[k, _W_P0] = mi / ci
            k += 1
            continue
        # closed trigger: the chamber sees the atmosphere only (leak, check valve)
        p = mi / ci
        if p == pa or (gl == 0.0 and (gv == 0.0 or p <= pa)):
            continue  # no flow: the mass is kept, the pressure follows the volume
        p, ml, _, _, _, _, it = _solve_chamber(ci, mi, h, 0.0, 0.0, gl, gv, pa, p, tol, inner_iter)
        its = it if it > its else its
        mm = mi + h * ml
        wk[i + 1, _W_MNEW] = mm if mm > 0.0 else ci * p
    # the line with the open chambers: scalar safeguarded Newton on p_L
    c0 = vol[0] / RT
    m0 = m[0]
    pl = m0 / c0
    shut = pa - par[_P_VACMAX]
    if k == 0 and (not pump_on or pl <= shut * (1.0 + 1e-12)):
        _commit(par, m, vol, mdot, wk, h, gauge)   # the line alone at (or below) shut-off
        return its
    lo = hi = pl
    if pump_on and shut < lo:
        lo = shut
    for j in range(k):
        p0 = wk[j, _W_P0]
        a, b = (p0, pa) if p0 < pa else (pa, p0)
        if a < lo:
            lo = a
        if b > hi:
            hi = b
    it = _arrowhead(par, h, c0, m0, pl, k, iw, wk, mdot, gv, lo, hi, tol, _ARROWHEAD_ITER)
    if it > 0:
        _commit(par, m, vol, mdot, wk, h, gauge)
        return it if it > its else its
    for j in range(k):
        wk[j, _W_P] = wk[j, _W_P0]
    it = 0
    s_mt = 0.0
    mp = 0.0
    for it in range(1, max_iter + 1):
        s_mt = 0.0
        ds = 0.0
        for j in range(k):
            r0, r1, r2, r3, r4, r5, r6 = _solve_chamber(wk[j, _W_C], wk[j, _W_M], h, pl, wk[j, _W_GT],
                                                        wk[j, _W_GL], gv, pa, wk[j, _W_P], tol, inner_iter)
            wk[j, _W_P] = r0
            wk[j, _W_ML] = r1
            wk[j, _W_MT] = r2
            s_mt += r2
            ds += r4 * (1.0 - h * r3 / r5)
            its = r6 if r6 > its else its
        mp, dmp = _pump_flow(par, pl)
        G = c0 * pl - m0 - h * (s_mt - mp)
        if G == 0.0:
            break
        dG = c0 - h * (ds - dmp)
        if G > 0.0:
            hi = pl
        else:
            lo = pl
        d = G / dG
        if (d if d > 0.0 else -d) <= tol * pl:
            break
        pn = pl - d
        if not (lo < pn < hi):
            pn = 0.5 * (lo + hi)
        pl = pn
    if not (math.isfinite(pl) and pl > 0.0):
        return -1
    mm = m0 + h * (s_mt - mp)
    wk[0, _W_MNEW] = mm if mm > 0.0 else c0 * pl
    for j in range(k):
        mm = wk[j, _W_M] + h * (wk[j, _W_ML] - wk[j, _W_MT])
        wk[iw[j] + 1, _W_MNEW] = mm if mm > 0.0 else wk[j, _W_C] * wk[j, _W_P]
    _commit(par, m, vol, mdot, wk, h, gauge)
    return it if it > its else its


@njit
def _arrowhead(par, h, c0, m0, pl, k, iw, wk, mdot, gv, lo, hi, tol, max_iter):
    """Fast path of the coupled step: plain Newton on the line and the ``k`` open chambers
    together (arrow-head Jacobian, O(k) per iteration).

    Accepted only if it converges within ``max_iter`` iterations with every iterate inside the
    maximum-principle bracket ``[lo, hi]`` [Pa]; otherwise 0 is returned and the new masses
    (``wk[:, _W_MNEW]``) are untouched (the caller then runs the safeguarded nested
    iteration). On success the new masses of the line and the open chambers are set from the
    flows of the last evaluation and the iteration count (>= 1) is returned. The start value
    is the predictor ``(m + h mdot) / c`` (the gas masses extrapolated with the previous step's
    mass flows ``mdot``: exact for steady flows; the implicit step itself does not depend on
    it), clipped to the bracket.
    """
    pa = par[_P_PA]
    for j in range(k):
        x = (wk[j, _W_M] + h * mdot[iw[j] + 1]) / wk[j, _W_C]
        wk[j, _W_P] = lo if x < lo else (hi if x > hi else x)
    x = (m0 + h * mdot[0]) / c0
    pl = lo if x < lo else (hi if x > hi else x)
    f0 = 0.0
    it = 0
    converged = False
    for it in range(1, max_iter + 1):
        f0 = 0.0
        jll = 0.0
        r0_acc = 0.0
        s0_acc = 0.0
        for j in range(k):
            ci = wk[j, _W_C]
            gl = wk[j, _W_GL]
            pc = wk[j, _W_P]
            mt, tu, td = _orifice_scalar(pc, pl, wk[j, _W_GT])
            ml, _, ld = _orifice_scalar(pa, pc, gv if (pc > pa and gv > gl) else gl)
            f0 += mt
            jll += td
            fj = ml - mt
            wk[j, _W_F] = fj
            aj = ci - h * (ld - tu)
            rj = ci * pc - wk[j, _W_M] - h * fj
            ej = h * td
            wk[j, _W_A] = aj
            wk[j, _W_R] = rj
            wk[j, _W_E] = ej
            s0_acc -= h * tu * ej / aj
            r0_acc -= h * tu * rj / aj
        mp, dmp = _pump_flow(par, pl)
        f0 -= mp
        jll -= dmp
        dp0 = (c0 * pl - m0 - h * f0 - r0_acc) / (c0 - h * jll - s0_acc)
        err = (dp0 if dp0 > 0.0 else -dp0) / pl
        for j in range(k):
            d = (wk[j, _W_R] - wk[j, _W_E] * dp0) / wk[j, _W_A]
            wk[j, _W_R] = d
            e = (d if d > 0.0 else -d) / wk[j, _W_P]
            if e > err:
                err = e
        if err < tol:
            converged = True
            break
        pl -= dp0
        if not (lo <= pl <= hi):
            return 0
        for j in range(k):
            x = wk[j, _W_P] - wk[j, _W_R]
            if not (lo <= x <= hi):
                return 0
            wk[j, _W_P] = x
    if not converged:
        return 0
    mm = m0 + h * f0
    wk[0, _W_MNEW] = mm if mm > 0.0 else c0 * pl
    for j in range(k):
        mm = wk[j, _W_M] + h * wk[j, _W_F]
        wk[iw[j] + 1, _W_MNEW] = mm if mm > 0.0 else wk[j, _W_C] * wk[j, _W_P]
    return it


@njit
def _solve_chamber(ci, mi, h, pl, gt, gl, gv, pa, p, tol, max_iter):
    """Chamber pressure of one backward-Euler step for a given line pressure ``pl``.

    Solves ``F(p) = ci p - mi - h (mdot_leak(p) - mdot_trig(p, pl)) = 0`` (strictly
    increasing in ``p``) by Newton's method safeguarded by bisection of the bracket spanned by
    ``mi/ci``, ``pa`` and (trigger open, ``gt > 0``) ``pl``. ``gl``/``gt`` are the leak and
    trigger conductances ``Cd A / sqrt(R T)``; above ``pa`` the leak conductance is at least
    ``gv`` (the lip check valve). ``p`` is the start value.

    Returns ``(p, mdot_leak, mdot_trig, d mdot_trig/d p, d mdot_trig/d pl, dF/dp, iterations)``
    evaluated at the returned ``p``.
    """
    lo = mi / ci
    hi = lo
    if pa < lo:
        lo = pa
    elif pa > hi:
        hi = pa
    if gt > 0.0:
        if pl < lo:
            lo = pl
        elif pl > hi:
            hi = pl
    if not (lo <= p <= hi):
        p = 0.5 * (lo + hi)
    ml = mt = tu = td = 0.0
    dF = ci
    it = 0
    f_prev = math.inf
    for it in range(1, max_iter + 1):
        g = gv if (p > pa and gv > gl) else gl
        ml, _, ld = _orifice_scalar(pa, p, g)
        if gt > 0.0:
            mt, tu, td = _orifice_scalar(p, pl, gt)
        F = ci * p - mi - h * (ml - mt)
        dF = ci - h * ld + h * tu
        if F == 0.0:
            break
        if F > 0.0:
            hi = p
        else:
            lo = p
        d = F / dF
        if (d if d > 0.0 else -d) <= tol * p or hi - lo <= tol * p:
            break  # converged: the flows of this evaluation are the step's flows
        pn = p - d
        aF = F if F > 0.0 else -F
        if not (lo < pn < hi) or aF > 0.5 * f_prev:
            # out of the bracket, or too slow (Newton on the orifice's square root about a zero
            # pressure drop jumps from side to side without converging): bisect
            pn = 0.5 * (lo + hi)
        f_prev = aF
        p = pn
    return p, ml, mt, tu, td, dF, it
