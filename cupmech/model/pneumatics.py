r"""Lumped pneumatics of the shared vacuum line (paper Sec. II-A/C, IV-A).

Model
-----
Isothermal ideal gas (air, ``R = 287.05 J/(kg K)``, temperature ``line.temperature``) in
``1 + n`` lumped volumes: the **line** (tubing, manifold and pump head, ``line.plenum_volume``)
and the **chamber** of each cup (volume ``V_i(t)`` given by the caller; it follows the lip).
All cups hang on the line without valves (Fig. 3a); the pump runs all the time.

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

    * cup chamber -> line through the trigger gap ``delta_i``: area
      ``min(trigger.side_opening_area, 2 pi r_h max(delta_i, 0))``, ``C_d = line
      .discharge_coefficient``;
    * atmosphere -> chamber through an unsealed lip gap: area ``leak_areas[i]`` (from the
      caller, e.g. perimeter times the lip's seal gap), ``C_d = line.leak_discharge_coefficient``.

Balances (``m = p V / (R T)``)
    ``dm_L/dt = sum_i mdot_trig,i - rho_L Q``; ``dm_i/dt = mdot_leak,i - mdot_trig,i``; in
    pressure form ``dp_i/dt = (R T dm_i/dt - p_i dV_i/dt) / V_i`` (:meth:`PneumaticNetwork.rates`,
    :meth:`PneumaticNetwork.ode` for ``scipy.integrate.solve_ivp``).

Time stepping
    :meth:`PneumaticNetwork.step` integrates the *masses* by backward (implicit) Euler with
    Newton iterations on the pressures (analytic Jacobian, arrow-head structure solved in
    O(n)); it is L-stable for the stiff small chamber volumes behind large leak or trigger
    areas, keeps pressures positive, conserves mass exactly when the pump is off (flows are
    antisymmetric) and converges with order 1 in the step size (``tests/test_pneumatics.py``).
    Intended call: once per Exudyn step from a pre-step user function with ``dt = h``;
    :meth:`PneumaticNetwork.advance` is the same step on float sequences or arrays with
    end-of-step volumes (the path of the impact models). Both run the step as one kernel call
    on the state held in float64 arrays; the kernels (``_step_kernel``, ``_arrowhead``,
    ``_solve_chamber``, ``_orifice_scalar``, ``_pump_flow``) are plain Python over floats and
    float64 arrays, compiled by Numba when available (:mod:`cupmech.model._jit`; about 2
    microseconds per ``advance`` of six cups) and otherwise run as they are, with the same
    results.

Lip check valve (option ``vent_area``)
    The lip seals against a lower inside pressure only; an overpressure in the chamber (a
    sealed cup compressed by the impact) lifts it, so above ambient the chamber vents through
    at least ``vent_area``. The leak flow stays continuous and monotone in ``p_i`` (only its
    slope changes at ``p_i = p_a``), so the Newton iteration keeps converging.

"""

from __future__ import annotations

import math

import numpy as np

from cupmech.errors import CupmechInputError
from cupmech.model._jit import njit

__all__ = [
    "R_AIR", "GAMMA_AIR", "CRITICAL_RATIO", "orifice_mass_flow", "orifice_mass_flow_derivatives",
    "pump_volume_flow", "trigger_area", "PneumaticNetwork", "simulate_cup_press",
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


class _Param:
    """A scalar parameter of :class:`PneumaticNetwork`; assigning it re-packs ``_par``."""

    def __set_name__(self, owner, name):
        self.slot = "_p_" + name

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        return obj.__dict__[self.slot]

    def __set__(self, obj, value):
        obj.__dict__[self.slot] = value
        if "_par" in obj.__dict__:
            obj._pack()


class PneumaticNetwork:
    """Line (plenum) at the pump plus ``n_cups`` cup chambers; state = gas masses.

    Parameters
    ----------
    pneumatics : PneumaticsDesign
        ``pump.*`` (free_flow [m^3/s], max_vacuum [Pa], ambient_pressure [Pa]) and ``line.*``
        (plenum_volume [m^3], temperature [K], discharge coefficients).
    n_cups : int
        Number of cup chambers on the line (>= 1).
    chamber_volumes0 : array_like (n_cups,) or float
        Initial chamber volumes [m^3] (> 0).
    cup : CupDesign, optional
        Source of ``trigger.r_h`` and ``trigger.side_opening_area`` (default ``load_cup()``).
    p_line0, p_chambers0 : float or array_like, optional
        Initial absolute pressures [Pa] (default: ambient everywhere; a running pump before the
        impact is modelled by ``p_line0 = ambient - max_vacuum``, see :meth:`settle_line`).
    pump_on : bool
        Run the pump (False for mass-conservation checks).
    vent_area : float
        Lip check valve [m^2] (default 0: off). The outer-cup lip closes the chamber only
        against a *lower* inside pressure; an internal overpressure lifts it (the overpressure
        force on the mouth exceeds the lip's contact force within a few hundred Pa), so a
        chamber above ambient vents to the atmosphere through at least ``vent_area``
        (``leak_discharge_coefficient`` applies), whatever its leak area. Below ambient the
        leak area alone applies. The flow stays continuous (zero at ambient pressure).

    Attributes
    ----------
    pressures : ndarray (1 + n_cups,)
        ``[p_line, p_1, ..., p_n]`` absolute [Pa] (a copy computed from the state).
    pa, RT, cd, cd_leak, q_free, vac_max, r_h, a_side, pump_on, vent_area
        Scalar parameters (ambient pressure [Pa], R T [J/kg], discharge coefficients [1], pump
        free flow [m^3/s] and shut-off vacuum [Pa], trigger radius [m] and side opening area
        [m^2], pump switch, check-valve area [m^2]). They may be reassigned (e.g. the impact
        model's adapter raises ``vent_area``); the packed copy the kernels read follows.

    Notes
    -----
    Two steppers share one implicit (backward-Euler) solver: :meth:`step` (validated, NumPy
    friendly, sub-steps, volume rates) and :meth:`advance` (the fast path of the impact
    pre-step: sequences or float64 arrays, end-of-step volumes, returns the chamber gauges). In
    both, a chamber whose trigger is closed is decoupled from the line, so it is solved by its
    own scalar Newton iteration (none at all when nothing flows), and only the line and the cups
    with an open trigger form the arrow-head system. The solver is one kernel call per step
    (:func:`_step_kernel`, compiled by Numba when available, see :mod:`cupmech.model._jit`) on
    the state kept as float64 arrays ``_m`` (gas masses [kg]), ``_vol`` (volumes [m^3]) and
    ``_mdot`` (mass-change rates of the last step [kg/s]), each ``[line, chamber 1..n]``.
    """

    pa = _Param()
    RT = _Param()
    cd = _Param()
    cd_leak = _Param()
    q_free = _Param()
    vac_max = _Param()
    r_h = _Param()
    a_side = _Param()
    pump_on = _Param()
    vent_area = _Param()

    def __init__(self, pneumatics, n_cups: int, chamber_volumes0, *, cup=None, p_line0=None,
                 p_chambers0=None, pump_on: bool = True, vent_area: float = 0.0):
        n = int(n_cups)
        if n < 1 or n > 64:
            raise CupmechInputError(f"n_cups: must be in 1..64, got {n_cups!r}")
        v0 = np.broadcast_to(np.asarray(chamber_volumes0, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(v0)) or np.any(v0 <= 0):
            raise CupmechInputError("chamber_volumes0: must be finite and > 0 m^3")
        va = float(vent_area)
        if not (math.isfinite(va) and va >= 0.0):
            raise CupmechInputError(f"vent_area: must be finite and >= 0 m^2, got {vent_area!r}")
        if cup is None:
            from cupmech.design import load_cup

            cup = load_cup()
        pu, ln = pneumatics.pump, pneumatics.line
        self.n = n
        self.pa = float(pu.ambient_pressure)
        self.T = float(ln.temperature)
        self.RT = R_AIR * self.T
        self.v_line = float(ln.plenum_volume)
        self.cd = float(ln.discharge_coefficient)
        self.cd_leak = float(ln.leak_discharge_coefficient)
        self.q_free = float(pu.free_flow)
        self.vac_max = float(pu.max_vacuum)
        self.r_h = float(cup.trigger.r_h)
        self.a_side = float(cup.trigger.side_opening_area)
        self.pump_on = bool(pump_on)
        self.vent_area = va
        pl = self.pa if p_line0 is None else float(p_line0)
        pc = np.broadcast_to(np.asarray(self.pa if p_chambers0 is None else p_chambers0, dtype=float), (n,))
        p = [pl] + [float(x) for x in pc]
        if not all(math.isfinite(x) and x > 0 for x in p):
            raise CupmechInputError("initial pressures: must be finite and > 0 Pa")
        # state, [line, chamber 1..n]: volumes the masses refer to [m^3], gas masses [kg], mass
        # flows of the last step [kg/s] (the Newton predictor)
        self._vol = np.array([self.v_line] + [float(x) for x in v0], dtype=np.float64)
        self._m = np.array([pi * vi / self.RT for pi, vi in zip(p, self._vol.tolist())], dtype=np.float64)
        self._mdot = np.zeros(n + 1)
        self._par = np.empty(_N_PAR)
        self._pack()
        self._wk = np.zeros((n + 1, _N_WK))           # kernel work arrays (see _W_*)
        self._iw = np.zeros(n, dtype=np.int64)
        self._gauge = np.zeros(n)                      # chamber gauges of the last step [Pa]
        self.time = 0.0
        self.last_iterations = 0

    def _pack(self) -> None:
        """Copy the scalar parameters into ``_par`` (the kernels' view, see ``_P_*``)."""
        sq = math.sqrt(self.RT)
        self._sq = sq
        par = self._par
        par[_P_RT] = self.RT
        par[_P_PA] = self.pa
        par[_P_CDT] = self.cd / sq
        par[_P_CDL] = cdl = self.cd_leak / sq
        par[_P_GV] = cdl * self.vent_area
        par[_P_ASIDE] = self.a_side
        par[_P_TWO_PI_RH] = 2.0 * math.pi * self.r_h
        par[_P_QFREE] = self.q_free
        par[_P_VACMAX] = self.vac_max
        par[_P_PUMP] = 1.0 if self.pump_on else 0.0

    # -- state -------------------------------------------------------------------------------
    @property
    def pressures(self) -> np.ndarray:
        """``[p_line, p_1..p_n]`` absolute pressures [Pa]."""
        return self._m * self.RT / self._vol

    @property
    def masses(self) -> np.ndarray:
        """Gas masses ``[m_line, m_1..m_n]`` [kg] (a copy)."""
        return self._m.copy()

    @property
    def volumes(self) -> np.ndarray:
        """Chamber volumes of the current state [m^3] (n,) (a copy)."""
        return self._vol[1:].copy()

    def chamber_gauge(self) -> np.ndarray:
        """Chamber gauge pressures ``p_i - p_ambient`` [Pa] (negative = vacuum)."""
        return self.pressures[1:] - self.pa

    def chamber_gauges(self) -> list:
        """Chamber gauge pressures [Pa] as a list of Python floats."""
        return (self._m[1:] * self.RT / self._vol[1:] - self.pa).tolist()

    def line_gauge(self) -> float:
        """Line gauge pressure [Pa]."""
        return float(self._m[0] * self.RT / self._vol[0] - self.pa)

    def suction_forces(self, areas) -> np.ndarray:
        """Suction force ``(p_a - p_i) A_i`` [N] of each cup for its sealed areas ``A_i`` [m^2]."""
        return -self.chamber_gauge() * np.broadcast_to(np.asarray(areas, dtype=float), (self.n,))

    def set_state(self, pressures, volumes=None) -> None:
        """Set absolute pressures [Pa] (1 + n) and optionally the chamber volumes [m^3] (n)."""
        p = np.asarray(pressures, dtype=float).reshape(-1)
        if p.size != self.n + 1 or not np.all(np.isfinite(p)) or np.any(p <= 0):
            raise CupmechInputError(f"pressures: need {self.n + 1} finite values > 0 Pa")
        if volumes is not None:
            v = np.asarray(volumes, dtype=float).reshape(-1)
            if v.size != self.n or np.any(~np.isfinite(v)) or np.any(v <= 0):
                raise CupmechInputError(f"volumes: need {self.n} finite values > 0 m^3")
            self._vol[0] = self.v_line
            self._vol[1:] = v
        self._m[:] = p * self._vol / self.RT
        self._mdot[:] = 0.0

    def settle_line(self) -> None:
        """Put the line at the pump's shut-off vacuum (pump running long before the impact,
        all triggers closed): ``p_line = p_a - max_vacuum``."""
        if self.pump_on:
            self._m[0] = (self.pa - self.vac_max) * self._vol[0] / self.RT
            self._mdot[0] = 0.0

    # -- flows -------------------------------------------------------------------------------
    def _inputs(self, gaps, leak_areas):
        g = np.broadcast_to(np.asarray(gaps, dtype=float), (self.n,))
        la = np.broadcast_to(np.asarray(leak_areas, dtype=float), (self.n,))
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(la))) or np.any(la < 0):
            raise CupmechInputError("gaps/leak_areas: must be finite, leak_areas >= 0 m^2")
        return trigger_area(g, self.r_h, self.a_side), la

    def _pump(self, pl):
        """Pump mass outflow [kg/s] and its derivative with respect to ``p_line`` [kg/(s Pa)]."""
        return _pump_flow(self._par, float(pl))

    def mass_flows(self, p, trig_areas, leak_areas):
        """Net mass inflow ``[dm_line, dm_1..dm_n]/dt`` [kg/s] at pressures ``p`` and its
        Jacobian pieces ``(J_LL, J_Li, J_iL, J_ii)`` (arrow-head structure)."""
        n = self.n
        pl = float(p[0])
        sq = self._sq
        gv = self.cd_leak * self.vent_area / sq
        f = np.empty(n + 1)
        j_li = np.empty(n)
        j_il = np.empty(n)
        j_ii = np.empty(n)
        f0 = 0.0
        j_ll = 0.0
        for i in range(n):
            pc = float(p[i + 1])
            mt, tu, td = _orifice_scalar(pc, pl, self.cd * float(trig_areas[i]) / sq)
            gl = self.cd_leak * float(leak_areas[i]) / sq
            if pc > self.pa and gv > gl:
                gl = gv
            ml, _, ld = _orifice_scalar(self.pa, pc, gl)
            f0 += mt
            j_ll += td
            f[i + 1] = ml - mt
            j_li[i] = tu
            j_il[i] = -td
            j_ii[i] = ld - tu
        mp, dmp = self._pump(pl)
        f0 -= mp
        j_ll -= dmp
        f[0] = f0
        return f, (j_ll, j_li, j_il, j_ii)

    def rates(self, pressures, volumes, volume_rates, gaps, leak_areas) -> np.ndarray:
        """Pressure rates ``d[p_line, p_1..p_n]/dt`` [Pa/s] (pressure form of the balances).

        Parameters
        ----------
        pressures : (1 + n,) absolute pressures [Pa]
        volumes : (n,) chamber volumes [m^3]
        volume_rates : (n,) dV/dt [m^3/s]
        gaps : (n,) trigger gaps delta [m] (<= 0 closed)
        leak_areas : (n,) lip leak areas to atmosphere [m^2]
        """
        p = np.asarray(pressures, dtype=float)
        v = np.broadcast_to(np.asarray(volumes, dtype=float), (self.n,))
        vd = np.broadcast_to(np.asarray(volume_rates, dtype=float), (self.n,))
        at, la = self._inputs(gaps, leak_areas)
        f, _ = self.mass_flows(p, at, la)
        out = np.empty(self.n + 1)
        out[0] = self.RT * f[0] / self.v_line
        out[1:] = (self.RT * f[1:] - p[1:] * vd) / v
        return out

    def ode(self, volumes, gaps, leak_areas):
        """Right-hand side ``fun(t, p)`` for ``scipy.integrate.solve_ivp``.

        ``volumes(t) -> (V, dV/dt)``, ``gaps(t)`` and ``leak_areas(t)`` are callables (or
        constants) giving the (n,) inputs at time ``t`` [s].
        """
        def as_fn(x):
            return x if callable(x) else (lambda t, _x=x: _x)

        vf = volumes if callable(volumes) else (lambda t, _v=volumes: (_v, np.zeros(self.n)))
        gf, lf = as_fn(gaps), as_fn(leak_areas)

        def fun(t, p):
            v, vd = vf(t)
            return self.rates(p, v, vd, gf(t), lf(t))

        return fun

    # -- implicit step -------------------------------------------------------------------------
    def step(self, dt: float, volumes, volume_rates, gaps, leak_areas, *, substeps: int = 1,
             tol: float = 1e-10, max_iter: int = 30) -> np.ndarray:
        """Advance the state by ``dt`` [s] (backward Euler on the masses); return pressures [Pa].

        Parameters
        ----------
        dt : float
            Time step [s] (e.g. the Exudyn step h ~ 1e-4 s).
        volumes : (n,) array_like
            Chamber volumes at the start of the step [m^3] (> 0); the end-of-step volumes are
            ``volumes + dt * volume_rates`` (not below half of ``volumes``).
        volume_rates : (n,) array_like
            dV/dt [m^3/s].
        gaps : (n,) array_like
            Trigger gaps delta [m], held over the step.
        leak_areas : (n,) array_like
            Lip leak areas to the atmosphere [m^2], held over the step.
        substeps : int
            Equal sub-steps (volumes interpolated linearly).
        tol : float
            Newton tolerance on the relative pressure update.
        max_iter : int
            Newton iterations per (sub-)step.
        """
        n = self.n
        if not (dt > 0 and math.isfinite(dt)):
            raise CupmechInputError("dt: must be finite and > 0 s")
        v_start = _floats(volumes, n)
        vd = _floats(volume_rates, n)
        g = _floats(gaps, n)
        la = _floats(leak_areas, n)
        if v_start is None or vd is None or min(v_start) <= 0.0:
            raise CupmechInputError("volumes: must be finite and > 0 m^3; volume_rates finite")
        if g is None or la is None or min(la) < 0.0:
            raise CupmechInputError("gaps/leak_areas: must be finite, leak_areas >= 0 m^2")
        v_end = [max(v + dt * r, 0.5 * v) for v, r in zip(v_start, vd)]
        ns = max(1, int(substeps))
        h = dt / ns
        ga = np.array(g, dtype=np.float64)
        lg = np.array(la, dtype=np.float64)
        for k in range(1, ns + 1):
            w = k / ns
            vk = np.array([a + (b - a) * w for a, b in zip(v_start, v_end)], dtype=np.float64)
            self._implicit_euler(h, vk, ga, lg, tol, max_iter, 0.0)
        self.time += dt
        return self.pressures

    def advance(self, dt: float, volumes, gaps, leak_areas, *, tol: float = ADVANCE_TOL,
                max_iter: int = ADVANCE_MAX_ITER) -> list:
        """Fast step (the impact pre-step path): one backward-Euler step of ``dt`` [s].

        Same equations and solver as :meth:`step` with one sub-step, but the inputs are
        sequences of ``n`` floats (or float64 arrays, passed on without a copy) and are not
        validated beyond what keeps the solver sound (at least ``n`` values each; volumes are
        floored at 1e-12 m^3, non-positive gaps are closed triggers, negative leak areas count as
        0). The default Newton tolerance is a relative pressure update of 1e-7 (~0.01 Pa at a
        vacuum): the masses stay exactly conserved (flows of the last evaluation), and the
        pressures agree with the tight (1e-10) solution within 1 Pa
        (``tests/test_impact_pneumatics.py``).

        Parameters
        ----------
        dt : float
            Time step [s].
        volumes : sequence of float or ndarray (n,)
            Chamber volumes at the *end* of the step [m^3] (the gas mass is carried over from
            the previous volume: the volume change acts implicitly).
        gaps : sequence of float or ndarray (n,)
            Trigger gaps delta [m].
        leak_areas : sequence of float or ndarray (n,)
            Lip leak areas to the atmosphere [m^2].

        Returns
        -------
        list of float
            Chamber gauge pressures [Pa] at the end of the step.
        """
        f64 = np.float64   # float64 arrays pass through without a copy
        self._implicit_euler(dt, np.asarray(volumes, dtype=f64), np.asarray(gaps, dtype=f64),
                             np.asarray(leak_areas, dtype=f64), tol, max_iter, ADVANCE_V_MIN)
        self.time += dt
        return self._gauge.tolist()

    def reset_chamber(self, i: int, volume: float, pressure: float | None = None) -> None:
        """Re-base chamber ``i`` (0-based): volume [m^3] and absolute pressure [Pa] (default
        ambient), its gas mass to match, its last mass flow zero (a chamber whose boundary is
        replaced while it is open to the atmosphere: the full impact model's new ANCF lips)."""
        v = float(volume)
        p = self.pa if pressure is None else float(pressure)
        if not (0 <= int(i) < self.n):
            raise CupmechInputError(f"i: must be in 0..{self.n - 1}, got {i!r}")
        if not (math.isfinite(v) and v > 0.0 and math.isfinite(p) and p > 0.0):
            raise CupmechInputError("volume and pressure: must be finite and > 0")
        _rebase_chamber(self._m, self._vol, self._mdot, int(i) + 1, v, p, self.RT)

    def _implicit_euler(self, h, v_new, gaps, leaks, tol, max_iter, v_min):
        """One backward-Euler step of ``h`` [s] to the end-of-step chamber volumes ``v_new``
        [m^3] (1-D float64 arrays of >= n values, as ``gaps`` [m] and ``leaks`` [m^2]; volumes
        floored at ``v_min``): one call of :func:`_step_kernel`, which updates ``_m``, ``_vol``,
        ``_mdot`` and ``_gauge`` in place (nothing is changed if it fails)."""
        it = _step_kernel(self._par, self._m, self._vol, self._mdot, v_new, gaps, leaks, float(h),
                          float(tol), int(max_iter), float(v_min), self._wk, self._iw, self._gauge)
        if it < 0:
            if it == -2:
                raise CupmechInputError(f"volumes/gaps/leak_areas: need {self.n} values each")
            raise RuntimeError("PneumaticNetwork.step: Newton diverged")
        self.last_iterations = it


# ================================================================================ step kernels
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


def _floats(x, n):
    """``x`` broadcast to a list of ``n`` finite floats, or None if not finite."""
    if np.ndim(x) == 0:
        v = float(x)
        out = [v] * n
    else:
        out = [float(e) for e in np.asarray(x, dtype=float).reshape(-1)]
        if len(out) == 1:
            out = out * n
        if len(out) != n:
            raise CupmechInputError(f"expected {n} values, got {len(out)}")
    return out if all(math.isfinite(e) for e in out) else None


# ============================================================================= coupled single cup
def simulate_cup_press(push: float = 1.5, t_end: float = 0.1, *, cup=None, model=None, surface=None,
                       pneumatics=None, n_elements: int | None = None, stop_offset: float = 0.5e-3,
                       stop_stiffness_factor: float = 10.0) -> dict:
    """One SS-Cup pushed onto a fixed surface: ANCF lips + trigger lever + pneumatics, coupled.

    The paper's working principle (Sec. II-A, Fig. 4) as a stand-alone Exudyn experiment and the
    reference use of :meth:`PneumaticNetwork.step` from a pre-step function. A holder (0.1 kg,
    sliding along the cup axis, which is the surface normal) carries both lip sides
    (:func:`~cupmech.model.lip.add_ancf_lip`) and the trigger lever
    (:func:`~cupmech.model.lever.add_trigger_lever`, rim ``trigger.recess`` behind the lip
    edges, in contact with the surface). Its end face, ``stop_offset`` behind the trigger rim,
    is a penalty stop on the surface (``stop_stiffness_factor`` x the contact stiffness; the
    paper gives neither). A constant ``push`` [N] presses the holder on. Each step the
    pre-step function reads the chamber volume and its rate and the seal gaps from the lips, the
    trigger gap from the lever, advances the pneumatics by one implicit step with the leak area
    ``pi R max(seal_gap, 0)`` per side (half the mouth perimeter times the gap), and applies the
    suction ``dp = p_a - p_chamber`` to the lips (follower pressure) and ``dp (pi R^2 - lip
    projected areas)`` to the holder: seal -> trigger open -> vacuum -> more compression
    emerges from the state. The line starts at the pump's shut-off vacuum (pump running).

    Returns
    -------
    dict
        Arrays over the steps: ``t`` [s], ``chamber_gauge`` [Pa], ``line_gauge`` [Pa], ``gap``
        [m] (trigger), ``rim_force`` [N], ``seal_gap`` [m] (larger of the two sides),
        ``volume`` [m^3], ``leak_area`` [m^2]; scalar ``wall_time_s``.
    """
    import time

    from exudyn.itemInterface import (
        LoadForceVector, MarkerBodyPosition, MarkerNodeCoordinate, NodePointGround, NodeRigidBody2D,
        ObjectConnectorCoordinate, ObjectRigidBody2D,
    )

    from cupmech.design import load_cup, load_model_params, load_pneumatics, load_surface
    from cupmech.model import _exu
    from cupmech.model.lever import add_trigger_lever, lever_geometry
    from cupmech.model.lip import Plane, add_ancf_lip, add_plane_contact, lip_mount, lip_section

    if not (math.isfinite(push) and push >= 0 and t_end > 0):
        raise CupmechInputError("simulate_cup_press: push >= 0 N and t_end > 0 s required")
    cup = cup or load_cup()
    model = model or load_model_params()
    surface = surface or load_surface()
    pneumatics = pneumatics or load_pneumatics()
    sec = lip_section(cup)
    g = lever_geometry(cup, model)

    sc, mbs = _exu.new_system()
    edge = sec.length * math.cos(sec.cone_angle) + 0.5 * sec.thickness   # lip outer face below the root
    nb = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, edge + 1e-4, 0.0]))
    ob = mbs.AddObject(ObjectRigidBody2D(nodeNumber=nb, mass=0.1, inertia=1e-5))
    ng = mbs.AddNode(NodePointGround())
    mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ng, coordinate=0))
    for c in (0, 2):                                   # slide along y only
        mc = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nb, coordinate=c))
        mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[mg, mc]))
    plane = Plane(point=(0.0, 0.0), normal=(0.0, 1.0))
    lips = []
    for side in (+1, -1):
        root, ang = lip_mount(cup, side)
        lips.append(add_ancf_lip(mbs, body=ob, root_local=root, angle_local=ang, cup=cup, model=model,
                                 surface=surface, plane=plane, side=side, n_elements=n_elements))
    th0 = g.closed_equilibrium()
    rim_level = edge - cup.trigger.recess
    lever = add_trigger_lever(mbs, body=ob, cup=cup, model=model, plane=plane, surface=surface,
                              fulcrum_axial=rim_level + (g.R - g.r) * math.sin(th0))
    for sgn in (+1, -1):
        mk = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ob, localPosition=[sgn * g.r_h, -(rim_level - stop_offset), 0.0]))
        add_plane_contact(mbs, mk, plane, stiffness=stop_stiffness_factor * model.contact.stiffness,
                          damping=model.contact.damping, mu=surface.contact.mu,
                          v_reg=model.contact.friction_regularisation)
    mh = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ob, localPosition=[0.0, 0.0, 0.0]))
    load = mbs.AddLoad(LoadForceVector(markerNumber=mh, loadVector=[0.0, -push, 0.0]))
    mbs.Assemble()

    net = PneumaticNetwork(pneumatics, 1, sum(lp.chamber_volume(mbs) for lp in lips), cup=cup)
    net.settle_line()
    h = model.solver.step_size
    R = cup.radius
    rec = []

    def prestep(mbs, t):
        st = [lp.chamber_state(mbs) for lp in lips]
        vol = st[0][0] + st[1][0]
        leak = math.pi * R * (max(st[0][2], 0.0) + max(st[1][2], 0.0))
        gap = lever.gap(mbs)
        net.step(h, max(vol, 1e-12), st[0][1] + st[1][1], gap, leak)
        dp = -float(net.chamber_gauge()[0])
        for lp in lips:
            lp.set_pressure_difference(mbs, dp)
        a_holder = math.pi * R**2 - st[0][3] - st[1][3]
        mbs.SetLoadParameter(load, "loadVector", [0.0, -push - dp * a_holder, 0.0])
        rec.append((t, -dp, net.line_gauge(), gap, lever.normal_force(mbs), max(st[0][2], st[1][2]), vol, leak))
        return True

    mbs.SetPreStepUserFunction(prestep)
    t0 = time.perf_counter()
    mbs.SolveDynamic(_exu.dynamic_settings(model, end_time=t_end))
    wall = time.perf_counter() - t0
    a = np.array(rec)
    keys = ("t", "chamber_gauge", "line_gauge", "gap", "rim_force", "seal_gap", "volume", "leak_area")
    out = {k: a[:, i] for i, k in enumerate(keys)}
    out["wall_time_s"] = wall
    return out
