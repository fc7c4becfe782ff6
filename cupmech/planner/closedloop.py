"""Planar closed-loop perching flight: replanning at 30 Hz, tracking, attitude loop, motor lag.

One flight (paper Sec. III and IV-B):

1. the quadrotor starts in the given state (hover by default); the surface moves along Y
   (:class:`SurfaceMotion`: static, constant speed, or accelerating to a top speed as the
   paper's car does) and is observed at the control rate (optionally with noise);
2. at every control tick (``control_rate``, 30 Hz) the surface history is fitted by first-order
   least squares (:class:`~cupmech.planner.surface.SurfaceEstimator`), the planner (fast search or
   the literal Algorithm 1) is called with the current state, and a new minimum-jerk plan
   replaces the old one when the call returns one; when the call returns Null (T < 0.4 s) the
   planning stops and the last plan is flown to its end (``stop_planning_on_null``);
3. the position controller of Eqs. (13)-(14) turns the reference into a command acceleration,
   Eq. (15) into thrust and roll command (held between ticks, as sent over the radio link); the
   feed-forward acceleration is taken ``lead_time`` ahead to offset the attitude-loop lag (a
   cupmech addition, see :class:`ClosedLoopConfig`; ``lead_time=0`` is the paper's controller);
4. the attitude cascade (:class:`~cupmech.planner.controller.AttitudeLoop`) runs at every
   simulation step ``dt``; rotor-pair lifts follow through a first-order lag and saturate;
   the rigid body of Eq. (3) is integrated by semi-implicit Euler with step ``dt``;
5. after the plan's end ``T`` the quadrotor holds the attitude of the surface with the terminal
   feed-forward acceleration (paper: "commanded to hold the attitude consistent with the
   surface");
6. the flight ends at **contact**, when the lowest gripper point reaches the surface plane:
   ``(r - r_s) . Z_s - d_l1 cos(phi_e) - d_l2 |sin(phi_e)| <= 0`` (grippers at ``-d_l1`` along
   Z_q and ``+-d_l2`` along Y_q, Table II), or ``hold_time`` after T (``miss``), or when z < 0
   (``crash``: fell to the ground without touching the surface).

The result carries the terminal state reached in flight (:class:`FlightTerminal`: position,
velocities, attitude, and the relative ``dv_ys``, ``dv_zs``, ``phi_e`` in the surface frame),
which is what :func:`cupmech.simulate.simulate_impact` needs, and the tracking errors at the
planned rendezvous time T.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from cupmech.errors import CupmechInputError
from cupmech.physics.terminal import attitude_error, relative_velocity, terminal_states
from cupmech.planner.conditions import TerminalConditions
from cupmech.planner.controller import (
    _num,
    AttitudeLoop, ControllerGains, PositionController, mix_and_saturate, thrust_and_attitude,
)
from cupmech.planner.flatness import FeasibilityChecker
from cupmech.planner.limits import PlannerLimits
from cupmech.planner.minjerk import QuadState
from cupmech.planner.search import T_STOP, Algorithm1, FastSearch
from cupmech.planner.surface import SurfaceEstimator
from cupmech.planner.vehicle import FlightErrors, GustTorque, rotor_pair_ground_effect

__all__ = [
    "SurfaceMotion", "PlantParams", "ClosedLoopConfig", "FlightTerminal", "ClosedLoopResult",
    "simulate_closed_loop", "plant_step", "calibrate_l_zs",
]


@dataclass(frozen=True)
class SurfaceMotion:
    """True motion of the surface reference point along Y (constant height and inclination).

    Attributes
    ----------
    y0, z0 : float
        Surface point at ``t_start`` [m].
    phi_s : float
        Inclination [rad], in [0, pi].
    speed : float
        Velocity along Y [m/s] (paper nu_s; > 0 forward, < 0 backward), in [-10, 10].
    accel : float or None
        None: constant ``speed`` at all times. Otherwise the surface rests until ``t_start``
        and then accelerates at ``accel`` [m/s^2] (> 0) until it reaches ``speed``.
    t_start : float
        Reference time of ``y0`` / start of the acceleration [s].
    """

    y0: float
    z0: float
    phi_s: float
    speed: float = 0.0
    accel: float | None = None
    t_start: float = 0.0

    def __post_init__(self):
        _num("SurfaceMotion.y0", self.y0, -1e3, 1e3)
        _num("SurfaceMotion.z0", self.z0, -1e3, 1e3)
        _num("SurfaceMotion.phi_s", self.phi_s, 0.0, math.pi)
        _num("SurfaceMotion.speed", self.speed, -10.0, 10.0)
        _num("SurfaceMotion.t_start", self.t_start, -100.0, 100.0)
        if self.accel is not None:
            _num("SurfaceMotion.accel", self.accel, 0.0, 100.0, lo_open=True)

    def state(self, t: float) -> tuple[float, float, float, float]:
        """``(y, z, vy, vz)`` at time ``t`` [s]."""
        tau = t - self.t_start
        if self.accel is None:
            return self.y0 + self.speed * tau, self.z0, self.speed, 0.0
        if tau <= 0.0:
            return self.y0, self.z0, 0.0, 0.0
        sgn = 1.0 if self.speed >= 0 else -1.0
        t_r = abs(self.speed) / self.accel
        if tau < t_r:
            return self.y0 + 0.5 * sgn * self.accel * tau * tau, self.z0, sgn * self.accel * tau, 0.0
        return self.y0 + 0.5 * sgn * self.accel * t_r * t_r + self.speed * (tau - t_r), self.z0, self.speed, 0.0


@dataclass(frozen=True)
class PlantParams:
    """The simulated (true) quadrotor; may differ from the planner's model.

    Attributes
    ----------
    m, J, d_s, F_max, g : float
        Mass [kg], roll inertia [kg m^2], moment arm [m], lift bound per rotor pair [N], gravity.
    thrust_scale : float
        True lift / commanded lift (thrust-model error) [-].
    """

    m: float
    J: float
    d_s: float
    F_max: float
    g: float = 9.8
    thrust_scale: float = 1.0

    def __post_init__(self):
        for k in ("m", "J", "d_s", "F_max", "g", "thrust_scale"):
            _num(f"PlantParams.{k}", getattr(self, k), 0.0, 1e6, lo_open=True)

    @classmethod
    def from_limits(cls, limits: PlannerLimits, mass_scale: float = 1.0, thrust_scale: float = 1.0,
                    lift_scale: float = 1.0) -> "PlantParams":
        """Plant from the planner's model, with optional mass, thrust and lift-bound factors."""
        return cls(limits.m * mass_scale, limits.J, limits.d_s, limits.F_max * lift_scale, limits.g, thrust_scale)


def plant_step(x: list, F1c: float, F2c: float, dt: float, p: PlantParams, tau_motor: float,
               torque: float = 0.0, lift_factors: tuple = (1.0, 1.0)) -> None:
    """Advance the plant state in place by ``dt`` [s] (semi-implicit Euler, Eq. 3).

    ``x = [y, z, vy, vz, phi, omega, F1, F2]`` (SI); ``F1c, F2c`` are the lift commands [N],
    reached through a first-order lag ``tau_motor`` [s] (exact for a constant command over dt);
    ``torque`` is an external roll torque [N m] and ``lift_factors`` scale the two rotor pairs'
    lifts (ground effect, :func:`~cupmech.planner.vehicle.rotor_pair_ground_effect`).
    """
    a = 1.0 if tau_motor <= 0 else 1.0 - math.exp(-dt / tau_motor)
    x[6] += (F1c - x[6]) * a
    x[7] += (F2c - x[7]) * a
    L1 = x[6] * lift_factors[0] * p.thrust_scale
    L2 = x[7] * lift_factors[1] * p.thrust_scale
    Fs, Fd = L1 + L2, L1 - L2
    phi = x[4]
    x[2] += -Fs / p.m * math.sin(phi) * dt
    x[3] += (Fs / p.m * math.cos(phi) - p.g) * dt
    x[5] += (Fd * p.d_s + torque) / p.J * dt
    x[0] += x[2] * dt
    x[1] += x[3] * dt
    x[4] += x[5] * dt


@dataclass(frozen=True)
class ClosedLoopConfig:
    """Settings of a closed-loop flight.

    Attributes
    ----------
    dt : float
        Simulation and attitude-loop step [s] (default 1 ms).
    control_rate : float
        Position control and replanning rate [Hz] (paper: 30).
    planner : {"fast", "alg1"}
        Searcher used for control.
    shadow_planner : {"fast", "alg1"} or None
        A second searcher called with the same inputs at every tick, for comparison only.
    t_stop : float
        Stop threshold of the searchers [s] (paper 0.4).
    force_margin : float
        Lift margin of the planner's feasibility test [N]: the plans keep F1, F2 in
        [margin, F_max - margin], leaving control authority for the feedback (0 = the paper's
        test).
    stop_planning_on_null : bool
        Stop replanning after the first Null (T < t_stop) and fly the last plan (default True).
    lead_time : float or None
        Lead of the feed-forward acceleration [s]: Eq. (13) uses ``a_ref(t + lead)`` to offset
        the lag between the command and the realised acceleration (a cupmech addition; 0 = the
        paper's controller). None (default) = :attr:`effective_lead`: the low-frequency delay
        of the attitude loop ``2 zeta / omega_n`` + half a control period (zero-order hold of
        the 30 Hz commands), 0.097 s with the defaults (adding the 30 ms motor lag gave larger
        terminal errors in the nominal flights). Without a lead the minimum-time plans, which use
        the whole lift range, are tracked with terminal errors of 0.5-1.8 m/s and 10-50 deg
        (nominal Table III-V conditions, measured with this module).
    replan : bool
        Replan at every control tick (default True); False plans once and flies that plan.
    s0 : {"measured", "reference"}
        Source of S_0 at a replanning call: ``measured`` = the quadrotor's position and velocity
        (the paper's "current states"), ``reference`` = the flown reference at that time (the
        PID of Eq. 13 then corrects the tracking errors). The acceleration is always the
        reference acceleration (it is not measured on the vehicle).
    history_window : float
        Length of the surface history fitted by least squares [s].
    surface_noise : float
        Standard deviation of the observed surface position [m].
    hold_time : float
        Longest flight after the plan's end before the flight counts as a miss [s].
    t_max : float
        Absolute cap on the simulated time [s].
    d_l1, d_l2 : float
        Gripper contact points: ``d_l1`` below the COM along -Z_q, ``+-d_l2`` along Y_q [m].
    gains : ControllerGains
    attitude : AttitudeLoop
    log : bool
        Keep the time histories (``to_pandas``).
    """

    dt: float = 1e-3
    control_rate: float = 30.0
    planner: str = "fast"
    shadow_planner: str | None = None
    t_stop: float = T_STOP
    force_margin: float = 0.0
    stop_planning_on_null: bool = True
    replan: bool = True
    lead_time: float | None = None
    s0: str = "measured"
    history_window: float = 0.5
    surface_noise: float = 0.0
    hold_time: float = 1.0
    t_max: float = 15.0
    d_l1: float = 0.0859
    d_l2: float = 0.0539
    gains: ControllerGains = field(default_factory=ControllerGains)
    attitude: AttitudeLoop = field(default_factory=AttitudeLoop)
    log: bool = True

    def __post_init__(self):
        _num("ClosedLoopConfig.dt", self.dt, 1e-5, 0.01)
        _num("ClosedLoopConfig.control_rate", self.control_rate, 1.0, 1000.0)
        if self.control_rate * self.dt > 1.0:
            raise CupmechInputError("ClosedLoopConfig.dt: must not exceed the control period 1/control_rate")
        for k in ("planner", "shadow_planner"):
            v = getattr(self, k)
            if not (v in ("fast", "alg1") or (k == "shadow_planner" and v is None)):
                raise CupmechInputError(f"ClosedLoopConfig.{k}: must be 'fast' or 'alg1', got {v!r}")
        if self.s0 not in ("reference", "measured"):
            raise CupmechInputError(f"ClosedLoopConfig.s0: must be 'measured' or 'reference', got {self.s0!r}")
        _num("ClosedLoopConfig.t_stop", self.t_stop, 0.0, 10.0)
        _num("ClosedLoopConfig.force_margin", self.force_margin, 0.0, 100.0)
        if self.lead_time is not None:
            _num("ClosedLoopConfig.lead_time", self.lead_time, 0.0, 1.0)
        _num("ClosedLoopConfig.history_window", self.history_window, 0.0, 10.0, lo_open=True)
        _num("ClosedLoopConfig.surface_noise", self.surface_noise, 0.0, 1.0)
        _num("ClosedLoopConfig.hold_time", self.hold_time, 0.0, 10.0)
        _num("ClosedLoopConfig.t_max", self.t_max, 0.1, 120.0)
        _num("ClosedLoopConfig.d_l1", self.d_l1, 0.0, 2.0)
        _num("ClosedLoopConfig.d_l2", self.d_l2, 0.0, 2.0)

    @property
    def effective_lead(self) -> float:
        """Lead of the feed-forward actually used [s] (see ``lead_time``)."""
        if self.lead_time is not None:
            return self.lead_time
        return self.attitude.delay + 0.5 / self.control_rate

    @classmethod
    def from_design(cls, quadrotor, **kwargs) -> "ClosedLoopConfig":
        """Config with the gripper contact offsets ``geometry.d_l1``, ``geometry.d_l2`` of a design."""
        return cls(d_l1=quadrotor.geometry.d_l1, d_l2=quadrotor.geometry.d_l2, **kwargs)


@dataclass(frozen=True)
class FlightTerminal:
    """State of the quadrotor at one instant, with its relation to the surface.

    Attributes
    ----------
    t : float
        Time [s].
    y, z, vy, vz : float
        Position [m] and velocity [m/s] of the COM.
    phi, omega : float
        Roll angle [rad] and rate [rad/s].
    surface : tuple
        True surface state ``(y, z, vy, vz)`` at ``t``.
    phi_s : float
        Inclination [rad].
    dv_ys, dv_zs : float
        Relative velocity in the surface frame [m/s] (``dv_zs < 0`` approaching).
    phi_e : float
        Attitude error phi - phi_s [rad].
    gap : float
        Distance of the lowest gripper point to the surface plane [m] (<= 0 at contact).
    contact : bool
        True when the flight ended at contact.
    """

    t: float
    y: float
    z: float
    vy: float
    vz: float
    phi: float
    omega: float
    surface: tuple
    phi_s: float
    dv_ys: float
    dv_zs: float
    phi_e: float
    gap: float
    contact: bool

    def to_dict(self) -> dict:
        d = asdict(self)
        d["surface"] = list(self.surface)
        return d


def _terminal_at(t, x, surf, phi_s, cfg, contact):
    ys, zs, vys, vzs = surf
    dv_ys, dv_zs = relative_velocity(phi_s, x[2], x[3], vys, vzs)
    phi_e = attitude_error(x[4], phi_s)
    return FlightTerminal(float(t), x[0], x[1], x[2], x[3], x[4], x[5], (ys, zs, vys, vzs), phi_s,
                          dv_ys, dv_zs, phi_e, _gap(x, surf, phi_s, cfg), bool(contact))


def _gap(x, surf, phi_s, cfg):
    n = (-math.sin(phi_s), math.cos(phi_s))
    h = (x[0] - surf[0]) * n[0] + (x[1] - surf[1]) * n[1]
    e = x[4] - phi_s
    return h - cfg.d_l1 * math.cos(e) - cfg.d_l2 * abs(math.sin(e))


@dataclass
class ClosedLoopResult:
    """Outcome of :func:`simulate_closed_loop`.

    Attributes
    ----------
    status : str
        ``contact`` (gripper reached the surface), ``miss`` (no contact within ``hold_time``
        after T), ``crash`` (z < 0 before any contact), ``no_plan`` (the planner never returned a plan),
        ``timeout`` (``t_max`` reached).
    terminal : FlightTerminal
        State at contact (or at the end of the flight): the input of an impact simulation.
    at_T : FlightTerminal or None
        State at the rendezvous time T of the last plan (or at contact if that came first).
    errors : dict
        Tracking errors at ``at_T`` w.r.t. the desired terminal state of the true surface:
        ``e_ys``, ``e_zs`` (position along Y_s, Z_s [m]), ``e_dv_ys``, ``e_dv_zs`` (relative
        velocity minus the desired one [m/s]), ``phi_e`` [rad], ``at`` (``"T"`` or ``"contact"``),
        ``T_end`` [s].
    plans : list of dict
        One entry per replanning call: ``t``, ``T``, ``status``, ``solve_time_s`` (wall),
        ``cpu_time_s``, ``n_tests``, and the same with prefix ``shadow_`` for the shadow planner.
    history : dict of ndarray
        Time histories (empty when ``config.log`` is False).
    min_gap : float
        Smallest distance of the gripper to the surface plane during the flight [m] (<= 0 at
        contact): how far a flight that did not touch stayed off.
    """

    status: str
    terminal: FlightTerminal
    at_T: FlightTerminal | None
    errors: dict
    plans: list
    history: dict
    min_gap: float = math.inf

    def to_pandas(self):
        """Time histories as a :class:`pandas.DataFrame` (one row per simulation step)."""
        import pandas as pd

        return pd.DataFrame(self.history)

    def plans_to_pandas(self):
        import pandas as pd

        return pd.DataFrame(self.plans)

    def to_dict(self) -> dict:
        return {"status": self.status, "terminal": self.terminal.to_dict(),
                "at_T": None if self.at_T is None else self.at_T.to_dict(), "errors": dict(self.errors),
                "n_plans": len(self.plans), "min_gap": self.min_gap}


def _make_searcher(kind, limits, conditions, cfg):
    cls = FastSearch if kind == "fast" else Algorithm1
    return cls(limits, conditions, t_stop=cfg.t_stop, checker=FeasibilityChecker(limits, force_margin=cfg.force_margin))


_LOG_KEYS = ("t", "y", "z", "vy", "vz", "phi", "omega", "F1", "F2", "y_ref", "z_ref", "vy_ref", "vz_ref",
             "phi_cmd", "thrust_cmd", "y_s", "z_s", "gap")


def simulate_closed_loop(initial: QuadState, surface: SurfaceMotion, conditions: TerminalConditions,
                         limits: PlannerLimits, config: ClosedLoopConfig | None = None,
                         plant: PlantParams | None = None, rng=None, errors: FlightErrors | None = None,
                         error_rng=None) -> ClosedLoopResult:
    """Fly one planned perch in closed loop (see the module docstring).

    Parameters
    ----------
    initial : QuadState
        Initial flat-output state; attitude and collective lift are those of Eqs. (4)-(5) for
        its acceleration (hover for zero acceleration), roll rate 0.
    surface : SurfaceMotion
        True surface motion.
    conditions : TerminalConditions
        Desired (dv_ys, dv_zs, l_zs).
    limits : PlannerLimits
        The planner's model and bounds.
    config : ClosedLoopConfig, optional
    plant : PlantParams, optional
        The simulated quadrotor (default: the planner's model).
    rng : numpy.random.Generator or int, optional
        For the surface observation noise.
    errors : FlightErrors, optional
        Latencies, the autopilot's own attitude loop and estimate offset, rotor-flow torque and
        ground effect of the real vehicle (:mod:`cupmech.planner.vehicle`; default: none).
    error_rng : numpy.random.Generator or int, optional
        For the random roll torque of ``errors``.

    Returns
    -------
    ClosedLoopResult
    """
    if not isinstance(initial, QuadState):
        raise CupmechInputError("simulate_closed_loop: initial must be a QuadState")
    if errors is not None and not isinstance(errors, FlightErrors):
        raise CupmechInputError("simulate_closed_loop: errors must be a FlightErrors")
    return _Flight(initial, surface, conditions, limits, config or ClosedLoopConfig(),
                   plant or PlantParams.from_limits(limits), rng, errors or FlightErrors(), error_rng).run()


class _Flight:
    """One closed-loop flight: the station's control tick, the vehicle's step, the end tests."""

    def __init__(self, initial, surface, conditions, limits, cfg, plant, rng, errors, error_rng):
        self.initial, self.surface, self.conditions, self.limits, self.cfg, self.p = (
            initial, surface, conditions, limits, cfg, plant)
        self.rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
        self.err = errors
        self.vatt = errors.attitude or cfg.attitude  # the autopilot's own loop
        erng = np.random.default_rng(error_rng) if not isinstance(error_rng, np.random.Generator) else error_rng
        self.gust = GustTorque(errors.gust_torque, errors.gust_time, cfg.dt, erng)
        self.n_state = int(round(errors.state_latency / cfg.dt))
        self.n_cmd = int(round(errors.command_latency / cfg.dt))
        self._xbuf = deque(maxlen=self.n_state + 1)
        self._pending = deque()
        self.phi_s = surface.phi_s
        # initial plant state consistent with the initial acceleration (Eqs. 4-5)
        b = initial.az + plant.g
        Fs0 = plant.m * math.hypot(initial.ay, b) / plant.thrust_scale
        phi0 = math.atan2(-initial.ay, b)
        self.x = [float(initial.y), float(initial.z), float(initial.vy), float(initial.vz), phi0, 0.0,
                  0.5 * Fs0, 0.5 * Fs0]
        self.n_sub = max(1, int(round(1.0 / (cfg.control_rate * cfg.dt))))
        self.Tc = self.n_sub * cfg.dt
        self.est = SurfaceEstimator(self.phi_s, cfg.history_window)
        for k in range(-int(math.ceil(cfg.history_window / self.Tc)), 0):
            self._observe(k * self.Tc)
        self.searcher = _make_searcher(cfg.planner, limits, conditions, cfg)
        self.shadow = _make_searcher(cfg.shadow_planner, limits, conditions, cfg) if cfg.shadow_planner else None
        self.ctrl = PositionController(cfg.gains)
        self.lead = cfg.effective_lead
        self.traj = None
        self.t_plan, self.T_end = 0.0, math.inf
        self.term_acc = (0.0, 0.0)
        self.planning = True
        self.plans: list = []
        self.hist = {k: [] for k in _LOG_KEYS} if cfg.log else None
        self.hover = (float(initial.y), float(initial.z))
        self.f_cmd, self.phi_cmd = plant.m * limits.g, phi0
        self.f_act, self.phi_act = self.f_cmd, self.phi_cmd  # the command acting on the vehicle
        self.ref = (self.hover[0], self.hover[1], 0.0, 0.0, 0.0, 0.0)
        self.at_T = None
        self.step = 0
        self.min_gap = math.inf

    def _observe(self, t):
        """One surface observation, ``state_latency`` old but stamped ``t`` (the station's clock)."""
        ys, zs, _, _ = self.surface.state(t - self.err.state_latency)
        if self.cfg.surface_noise > 0:
            ys += self.rng.normal(0.0, self.cfg.surface_noise)
            zs += self.rng.normal(0.0, self.cfg.surface_noise)
        self.est.update(t, ys, zs)

    def run(self) -> ClosedLoopResult:
        cfg, x = self.cfg, self.x
        t, status, contact_state = 0.0, None, None
        while True:
            t = self.step * cfg.dt
            self._xbuf.append(tuple(x))
            if self.step % self.n_sub == 0:
                self._station_tick(t)
                self._pending.append((self.step + self.n_cmd, self.f_cmd, self.phi_cmd))
            while self._pending and self._pending[0][0] <= self.step:
                _, self.f_act, self.phi_act = self._pending.popleft()
            surf = self.surface.state(t)
            gap = _gap(x, surf, self.phi_s, cfg)
            self.min_gap = min(self.min_gap, gap)
            self._record(t, surf, gap)
            if self.at_T is None and self.traj is not None and t >= self.T_end:
                self.at_T = _terminal_at(t, x, surf, self.phi_s, cfg, False)
            status = self._end_status(t, gap)
            if status == "contact":
                contact_state = _terminal_at(t, x, surf, self.phi_s, cfg, True)
            if status is not None:
                break
            self._vehicle_step(surf)
            self.step += 1
        return self._result(t, status, contact_state)

    def _station_tick(self, t):
        """Control tick: observe the surface, replan, and compute the command (Eqs. 13-15)."""
        self._observe(t)
        x = self._xbuf[0]  # the measured state, state_latency old
        if self.planning:
            self._replan(t, x)
        lim, g = self.limits, self.limits.g
        if self.traj is None:
            self.ref = (self.hover[0], self.hover[1], 0.0, 0.0, 0.0, 0.0)
            a_c = self.ctrl.command(t, math.inf, self.ref[0:2], self.ref[2:4], self.ref[4:6], (x[0], x[1]),
                                    (x[2], x[3]), self.Tc)
            self.f_cmd, self.phi_cmd = thrust_and_attitude(a_c, x[4], lim.m, g)
        elif t <= self.T_end:
            dy, dz = self.traj.derivatives(t - self.t_plan, 2)
            self.ref = (float(dy[0]), float(dz[0]), float(dy[1]), float(dz[1]), float(dy[2]), float(dz[2]))
            a_ff = self.ref[4:6]
            if self.lead > 0:  # feed-forward taken ahead to offset the attitude lag
                dyl, dzl = self.traj.derivatives(min(t - self.t_plan + self.lead, self.traj.T), 2)
                a_ff = (float(dyl[2]), float(dzl[2]))
            a_c = self.ctrl.command(t, self.T_end, self.ref[0:2], self.ref[2:4], a_ff, (x[0], x[1]), (x[2], x[3]),
                                    self.Tc)
            self.f_cmd, self.phi_cmd = thrust_and_attitude(a_c, x[4], lim.m, g)
        else:  # hold: attitude of the surface, terminal feed-forward acceleration
            self.f_cmd, _ = thrust_and_attitude(self.term_acc, x[4], lim.m, g)
            self.phi_cmd = self.phi_s

    def _replan(self, t, x):
        """One call of the searcher with the measured state ``x`` and the surface prediction."""
        cfg = self.cfg
        if self.traj is not None:
            dy, dz = self.traj.derivatives(min(t - self.t_plan, self.traj.T), 2)
            r0 = [float(dy[0]), float(dz[0]), float(dy[1]), float(dz[1]), float(dy[2]), float(dz[2])]
        else:
            r0 = [x[0], x[1], x[2], x[3], self.initial.ay, self.initial.az]
        if cfg.s0 == "measured":
            r0[0:4] = list(x[0:4])
        S0 = QuadState(*r0)
        pred = self.est.predict(t)
        res = self.searcher.solve(S0, pred, now=t)
        entry = {"t": t, "T": res.T, "status": res.status, "solve_time_s": res.solve_time_s,
                 "cpu_time_s": res.cpu_time_s, "n_tests": res.n_tests}
        if self.shadow is not None:
            sres = self.shadow.solve(S0, pred, now=t)
            entry.update({"shadow_T": sres.T, "shadow_status": sres.status,
                          "shadow_solve_time_s": sres.solve_time_s, "shadow_cpu_time_s": sres.cpu_time_s,
                          "shadow_n_tests": sres.n_tests})
        self.plans.append(entry)
        if res.ok:
            self.traj = res.trajectory(S0)
            self.t_plan, self.T_end = t, t + res.T
            self.term_acc = (res.terminal.ay, res.terminal.az)
            self.at_T = None  # a new rendezvous time
            if not cfg.replan:
                self.planning = False
        elif res.status == "stopped" and self.traj is not None and cfg.stop_planning_on_null:
            self.planning = False

    def _record(self, t, surf, gap):
        if self.hist is None:
            return
        x, ref = self.x, self.ref
        for k, v in zip(_LOG_KEYS, (t, x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], ref[0], ref[1],
                                    ref[2], ref[3], self.phi_cmd, self.f_cmd, surf[0], surf[1], gap)):
            self.hist[k].append(v)

    def _end_status(self, t, gap):
        """``contact``, ``crash``, ``miss``, ``timeout`` / ``no_plan``, or None to go on."""
        if gap <= 0.0:
            return "contact"
        if self.x[1] < 0.0:
            return "crash"
        if self.traj is not None and t > self.T_end + self.cfg.hold_time:
            return "miss"
        if t > self.cfg.t_max:
            return "timeout" if self.traj is not None else "no_plan"
        return None

    def _vehicle_step(self, surf):
        """The autopilot's attitude loop, the mixer and the plant over one ``dt``."""
        att, lim, x, e = self.vatt, self.limits, self.x, self.err
        alpha_c = att.angular_acceleration_command(self.phi_act, x[4] + e.roll_bias, x[5])
        F1c, F2c = mix_and_saturate(self.f_act, alpha_c * lim.J / lim.d_s, self.p.F_max)
        lift = (1.0, 1.0)
        if e.ground_effect:
            lift = rotor_pair_ground_effect(x[0], x[1], x[4], surf[0:2], self.phi_s, self.p.d_s, e.rotor_height,
                                            e.rotor_radius)
        plant_step(x, F1c, F2c, self.cfg.dt, self.p, att.tau_motor, self.gust.step(), lift)

    def _result(self, t, status, contact_state) -> ClosedLoopResult:
        x, cfg, phi_s = self.x, self.cfg, self.phi_s
        final = contact_state or _terminal_at(t, x, self.surface.state(t), phi_s, cfg, False)
        ref_state = self.at_T if self.at_T is not None else (final if status == "contact" else None)
        errors = {}
        if ref_state is not None:
            c = self.conditions
            want = terminal_states(phi_s, ref_state.surface, c.dv_ys, c.dv_zs, c.l_zs, g=self.limits.g)
            ey, ez = ref_state.y - want.y, ref_state.z - want.z
            co, si = math.cos(phi_s), math.sin(phi_s)
            errors = {
                "e_ys": ey * co + ez * si, "e_zs": -ey * si + ez * co,
                "e_dv_ys": ref_state.dv_ys - c.dv_ys, "e_dv_zs": ref_state.dv_zs - c.dv_zs,
                "phi_e": ref_state.phi_e, "at": "T" if self.at_T is not None else "contact", "T_end": self.T_end,
            }
        history = {k: np.asarray(v) for k, v in self.hist.items()} if self.hist is not None else {}
        return ClosedLoopResult(status, final, ref_state, errors, self.plans, history, self.min_gap)


def calibrate_l_zs(initial: QuadState, surface: SurfaceMotion, dv_ys: float, dv_zs: float,
                   limits: PlannerLimits, config: ClosedLoopConfig | None = None, plant: PlantParams | None = None,
                   lo: float = 0.0, hi: float = 0.8, tol: float = 2e-3, max_iter: int = 25,
                   errors: FlightErrors | None = None) -> dict:
    """Offset ``l_zs`` for which the nominal flight touches the surface at the planned T.

    The paper sets l_zs by pre-experiments to absorb the lag of attitude and position
    (Sec. III-D); this is the simulated counterpart: a bisection on l_zs between "contact before
    T" (offset too small) and "no contact by T" (too large).

    Parameters
    ----------
    initial, surface, limits, config, plant, errors
        As :func:`simulate_closed_loop` (the random torque of ``errors`` is left out: the
        pre-experiment flies the undisturbed vehicle).
    dv_ys, dv_zs : float
        Desired relative velocity [m/s].
    lo, hi : float
        Bracket of l_zs [m], 0 <= lo < hi <= 2.
    tol : float
        Width of the final bracket [m].
    max_iter : int
        Bisection steps at most.

    Returns
    -------
    dict
        ``l_zs`` [m] (upper end of the final bracket), ``converged`` (bool: the bracket was
        valid and shrank below ``tol``), ``result`` (the :class:`ClosedLoopResult` at ``l_zs``).
    """
    _num("calibrate_l_zs.lo", lo, 0.0, 2.0)
    _num("calibrate_l_zs.hi", hi, 0.0, 2.0)
    if not lo < hi:
        raise CupmechInputError(f"calibrate_l_zs: lo must be < hi, got {lo}, {hi}")
    cfg = replace(config or ClosedLoopConfig(), log=False)
    errors = replace(errors, gust_torque=0.0) if errors is not None else None

    def early(l):
        r = simulate_closed_loop(initial, surface, TerminalConditions(dv_ys, dv_zs, l), limits, cfg, plant,
                                 errors=errors)
        return r.status == "contact" and r.errors.get("at") == "contact", r

    e_hi, r_hi = early(hi)
    if e_hi:
        return {"l_zs": hi, "converged": False, "result": r_hi}
    e_lo, _ = early(lo)
    if not e_lo:
        return {"l_zs": lo, "converged": False, "result": _}
    it = 0
    while hi - lo > tol and it < max_iter:
        mid = 0.5 * (lo + hi)
        e, r = early(mid)
        if e:
            lo = mid
        else:
            hi, r_hi = mid, r
        it += 1
    return {"l_zs": hi, "converged": hi - lo <= tol, "result": r_hi}
