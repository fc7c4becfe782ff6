r"""Lumped pneumatics of the shared vacuum line (paper Sec. II-A/C, IV-A).

Model
-----
Isothermal ideal gas (air, ``R = 287.05 J/(kg K)``, temperature ``line.temperature``) in
``1 + n`` lumped volumes: the **line** (tubing, manifold and pump head, ``line.plenum_volume``)
and the **chamber** of each cup (volume ``V_i(t)`` given by the caller; it follows the lip).
All cups hang on the line without valves (Fig. 3a); the pump runs all the time.

Pump and orifices
    The pump draws its linear pump curve from the line; air flows through two orifices per cup
    (the compressible orifice and pump laws are :mod:`cupmech.physics.pneumatic_laws`):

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
    ``_solve_chamber``, ``_orifice_scalar``, ``_pump_flow``) are
    :mod:`cupmech.model.pneumatics.kernels`.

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
# the kernels are called through their module, so that a test can swap in their Python forms
from cupmech.model.pneumatics import kernels as _k
from cupmech.model.pneumatics.kernels import (
    _N_PAR, _N_WK, _P_ASIDE, _P_CDL, _P_CDT, _P_GV, _P_PA, _P_PUMP, _P_QFREE, _P_RT, _P_TWO_PI_RH,
    _P_VACMAX, ADVANCE_MAX_ITER, ADVANCE_TOL, ADVANCE_V_MIN,
)
from cupmech.physics.pneumatic_laws import R_AIR, trigger_area

__all__ = ["PneumaticNetwork"]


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
        return _k._pump_flow(self._par, float(pl))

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
            mt, tu, td = _k._orifice_scalar(pc, pl, self.cd * float(trig_areas[i]) / sq)
            gl = self.cd_leak * float(leak_areas[i]) / sq
            if pc > self.pa and gv > gl:
                gl = gv
            ml, _, ld = _k._orifice_scalar(self.pa, pc, gl)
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
        _k._rebase_chamber(self._m, self._vol, self._mdot, int(i) + 1, v, p, self.RT)

    def _implicit_euler(self, h, v_new, gaps, leaks, tol, max_iter, v_min):
        """One backward-Euler step of ``h`` [s] to the end-of-step chamber volumes ``v_new``
        [m^3] (1-D float64 arrays of >= n values, as ``gaps`` [m] and ``leaks`` [m^2]; volumes
        floored at ``v_min``): one call of :func:`_step_kernel`, which updates ``_m``, ``_vol``,
        ``_mdot`` and ``_gauge`` in place (nothing is changed if it fails)."""
        it = _k._step_kernel(self._par, self._m, self._vol, self._mdot, v_new, gaps, leaks, float(h),
                          float(tol), int(max_iter), float(v_min), self._wk, self._iw, self._gauge)
        if it < 0:
            if it == -2:
                raise CupmechInputError(f"volumes/gaps/leak_areas: need {self.n} values each")
            raise RuntimeError("PneumaticNetwork.step: Newton diverged")
        self.last_iterations = it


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

