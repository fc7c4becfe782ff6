"""One perch trial: the closed-loop flight to contact, then the impact at the state reached.

One **trial** is one simulated perch: the disturbances declared in the study file are drawn
(:mod:`cupmech.study.perch.disturbances`), the planar closed-loop flight
(:func:`cupmech.planner.simulate_closed_loop`: replanning at 30 Hz, Eq. 13-15 tracking,
attitude cascade, motor lag) flies the quadrotor to the surface, and the state reached **at
contact** (relative velocity ``dv_ys``, ``dv_zs`` in the surface frame, attitude error
``phi_e``, surface speed) starts :func:`cupmech.simulate.simulate_impact` for the
configuration's gripper. A flight that never touches the surface (``miss``, ``crash``,
``no_plan``, ``timeout``) is a ``v_failure`` / ``no_activation`` (no contact at all, the same
rule as :mod:`cupmech.simulate.outcome`) and simulates no impact.

``make_trials(..., trials_scale=K)`` (``--trials-scale K``) gives trials ``0 … K·n − 1`` of a
configuration of ``n`` trials; trial *i* does not depend on K, and K is not part of the
fingerprint, so runs with different K share their output folder and reuse each other's trials.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from cupmech.errors import CupmechInputError
from cupmech.study.perch.disturbances import TARGETS, draw_disturbances, stream_seed
from cupmech.study.perch.schema import Configuration, PerchStudy

__all__ = [
    "FLIGHT_VERSION", "MODEL_VERSION", "MAX_TRIALS_SCALE", "PerchTrial", "check_trials_scale", "make_trials",
    "fly", "simulate_trial", "perch_trial", "trial_model_version",
]

#: version of the perch-trial composition (flight -> impact); bump when a change alters results
FLIGHT_VERSION = "perch-0.2.0"
#: largest accepted ``--trials-scale``
MAX_TRIALS_SCALE = 1000


def check_trials_scale(k) -> int:
    """``k`` as an int if it is an integer in [1, :data:`MAX_TRIALS_SCALE`].

    Raises
    ------
    CupmechInputError
        One line naming ``--trials-scale`` and the allowed range.
    """
    if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= MAX_TRIALS_SCALE:
        raise CupmechInputError(f"--trials-scale: must be an integer in [1, {MAX_TRIALS_SCALE}], got {k!r}")
    return k


def _source_tree_hash() -> str:
    """Short hash of the flight code: the planner, the terminal states and this package's modules."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    root = here.parents[1]
    files = sorted((root / "planner").glob("*.py")) + [root / "physics" / "terminal.py"] + sorted(here.glob("*.py"))
    for f in files:
        h.update(f.name.encode())
        try:
            h.update(f.read_bytes())
        except OSError:
            h.update(b"<absent>")
    return h.hexdigest()[:10]


def _impact_version(spec: str) -> str:
    from cupmech.study.execute import simulator_model_version

    return simulator_model_version(spec)


#: model version of a perch trial: composition version + flight-code hash + impact MODEL_VERSION
MODEL_VERSION = f"{FLIGHT_VERSION}+flight-{_source_tree_hash()}"


@dataclass(frozen=True)
class PerchTrial:
    """Everything one trial needs (picklable; runs in a worker).

    Attributes
    ----------
    config : dict
        :meth:`Configuration.to_dict` plus ``gripper_path`` (the resolved design file).
    index : int
        Trial index (``-1`` for the nominal flight).
    draws : dict
        Disturbance values [SI].
    l_zs : float
        Offset used by the planner [m].
    flight : dict
        ClosedLoopConfig settings (SI).
    start : tuple
        Nominal initial hover position ``(y, z)`` [m].
    geometry : dict
        ``surface_y``, ``surface_z``, ``t_start`` of the configuration's motion.
    noise_seed : int
        Seed of the surface observation noise.
    fidelity : str
    impact : str
        ``module:function`` of the impact simulator.
    aux_files : dict
        quadrotor / pneumatics / surface / model design files (None = default).
    model_version : str
        :func:`trial_model_version`, fixed by the parent process (workers do not recompute it).
    vehicle : dict
        Flight-error settings of the study (``ground_effect``, ``gust_time``).
    error_seed : int
        Seed of the random roll torque.
    """

    config: dict
    index: int
    draws: dict
    l_zs: float
    flight: dict
    start: tuple
    geometry: dict
    noise_seed: int
    fidelity: str
    impact: str
    aux_files: dict
    model_version: str = ""
    vehicle: dict = field(default_factory=dict)
    error_seed: int = 0

    def __str__(self) -> str:  # used in the runner's error messages
        return f"{self.config['key']}#trial{self.index}"


def _trial(study: PerchStudy, config: Configuration, index: int, draws: dict, l_zs: float, noise: bool = True) -> PerchTrial:
    flight = dict(study.flight)
    if not noise:
        flight["surface_noise"] = 0.0
    return PerchTrial({**config.to_dict(), "gripper_path": config.gripper}, int(index), dict(draws), float(l_zs), flight,
                      tuple(study.start), dict(study.geometry[config.motion]),
                      stream_seed(study.seed, index, "surface_noise"), study.fidelity, study.impact,
                      dict(study.aux_files), trial_model_version(study.impact), dict(study.vehicle),
                      stream_seed(study.seed, index, "flight_errors"))


def make_trials(study: PerchStudy, l_zs: dict | None = None, trials_scale: int = 1) -> list[PerchTrial]:
    """All trials of the study, in order (configuration, trial index).

    Parameters
    ----------
    l_zs : dict, optional
        ``{configuration key: l_zs [m]}`` (default: each configuration's own ``l_zs``).
    trials_scale : int
        K: every configuration runs K times its trial count. Trial *i* is the same for every K
        (its draws are seeded by its index), so the first ``trials`` of each configuration are
        those of K = 1.
    """
    k = check_trials_scale(trials_scale)
    out = []
    for c in study.configurations:
        lz = (l_zs or {}).get(c.key, c.l_zs)
        for i in range(c.trials * k):
            out.append(_trial(study, c, i, draw_disturbances(study, c, i), lz))
    return out


def _flight_setup(trial: PerchTrial):
    from cupmech.design import load_quadrotor
    from cupmech.planner import (
        AttitudeLoop, ClosedLoopConfig, PlannerLimits, PlantParams, QuadState, SurfaceMotion, TerminalConditions,
    )

    quad = load_quadrotor(trial.aux_files.get("quadrotor"))
    limits = PlannerLimits.from_design(quad)
    d = trial.draws
    kw = dict(trial.flight)
    if "motor_lag" in d:
        kw["attitude"] = AttitudeLoop(tau_motor=d["motor_lag"])
    cfg = ClosedLoopConfig.from_design(quad, log=False, **kw)
    plant = PlantParams.from_limits(limits, mass_scale=d.get("mass_scale", 1.0), thrust_scale=d.get("thrust_scale", 1.0),
                                    lift_scale=d.get("lift_scale", 1.0))
    c = trial.config
    g = trial.geometry
    initial = QuadState(trial.start[0] + d.get("start_y", 0.0), trial.start[1] + d.get("start_z", 0.0),
                        d.get("start_vy", 0.0), d.get("start_vz", 0.0))
    if c["motion"] == "static":
        surface = SurfaceMotion(g["surface_y"] + d.get("surface_y", 0.0), g["surface_z"] + d.get("surface_z", 0.0), c["phi_s"])
    else:
        speed = c["surface_speed"] + d.get("surface_speed", 0.0)
        if speed * c["surface_speed"] <= 0:
            raise CupmechInputError(f"{trial}: the surface_speed disturbance reverses the surface ({speed:g} m/s)")
        surface = SurfaceMotion(g["surface_y"] + d.get("surface_y", 0.0), g["surface_z"] + d.get("surface_z", 0.0),
                                c["phi_s"], speed=speed, accel=d.get("surface_accel"),
                                t_start=g["t_start"] + d.get("surface_t_start", 0.0))
    cond = TerminalConditions(c["dv_ys"], c["dv_zs"], trial.l_zs)
    return quad, limits, cfg, plant, initial, surface, cond, _flight_errors(quad, cfg, d, trial.vehicle)


def _flight_errors(quad, cfg, d: dict, vehicle: dict):
    """The :class:`cupmech.planner.FlightErrors` of one trial's draws ``d`` and the study's settings."""
    from dataclasses import replace

    from cupmech.planner import FlightErrors

    att = cfg.attitude
    loop = {"omega_n": d.get("attitude_omega_n"), "zeta": d.get("attitude_zeta"), "rate_max": d.get("attitude_rate_max")}
    loop = {k: v for k, v in loop.items() if v is not None}
    return FlightErrors.from_design(
        quad, state_latency=d.get("state_latency", 0.0), command_latency=d.get("command_latency", 0.0),
        attitude=replace(att, **loop) if loop else None, roll_bias=d.get("roll_bias", 0.0),
        gust_torque=d.get("gust_torque", 0.0), **vehicle)


def fly(trial: PerchTrial, log: bool = False):
    """The closed-loop flight of ``trial`` (:class:`cupmech.planner.ClosedLoopResult`)."""
    from dataclasses import replace

    from cupmech.planner import simulate_closed_loop

    quad, limits, cfg, plant, initial, surface, cond, errors = _flight_setup(trial)
    if log:
        cfg = replace(cfg, log=True)
    return simulate_closed_loop(initial, surface, cond, limits, cfg, plant, rng=trial.noise_seed, errors=errors,
                                error_rng=trial.error_seed)


#: exceptions of the flight / impact code recorded as a ``diverged`` trial instead of aborting the run
_NUMERIC_ERRORS = (ArithmeticError, ValueError, RuntimeError, OverflowError, FloatingPointError)


def simulate_trial(trial: PerchTrial) -> dict:
    """Fly one trial to contact and simulate its impact.

    Returns
    -------
    dict
        Flat, JSON-ready record: ``config``, ``trial``, ``d_<target>`` (draws, SI),
        ``l_zs``, ``flight_status``, ``T_end`` [s], ``n_plans``, terminal state at contact /
        end of flight ``t_contact``, ``y``, ``z``, ``vy``, ``vz``, ``phi`` [rad], ``omega``
        [rad/s], ``gap`` [m], ``surface_y``, ``surface_speed`` [m/s], ``dv_ys``, ``dv_zs``
        [m/s], ``phi_e`` [rad]; tracking errors at the rendezvous time ``e_ys``, ``e_zs`` [m],
        ``e_dv_ys``, ``e_dv_zs`` [m/s], ``e_phi_e`` [rad], ``e_at``; ``impact_simulated``,
        ``outcome``, ``mode`` and the impact metrics (prefix ``impact_``), ``detail``,
        ``flight_wall_s``, ``wall_time_s``, ``model_version``.
    """
    t0 = time.perf_counter()
    rec = _base_record(trial)
    try:
        res = fly(trial)
    except _NUMERIC_ERRORS as exc:
        rec.update({"flight_status": "error", "outcome": "diverged", "mode": "solver", "detail": _error("flight", exc)})
        return _finish(rec, trial, t0, t0)
    t_fl = time.perf_counter()
    rec.update(_flight_record(res))
    failure = _contact_failure(res)
    if failure is not None:
        rec.update(failure)
        return _finish(rec, trial, t0, t_fl)
    fn, overrides = _impact_call(trial)
    try:
        d = _impact(fn, overrides, trial, res.terminal)
    except _NUMERIC_ERRORS as exc:
        rec.update({"impact_simulated": True, "outcome": "diverged", "mode": "solver", "detail": _error("impact", exc)})
        return _finish(rec, trial, t0, t_fl)
    rec.update(_impact_record(d))
    return _finish(rec, trial, t0, t_fl)


def _base_record(trial: PerchTrial) -> dict:
    """The record's configuration, draws and empty flight fields."""
    c = trial.config
    rec = {"config": c["key"], "trial": trial.index, "table": c["table"], "motion": c["motion"],
           "phi_s_deg": c["phi_s_deg"], "gripper": c["gripper"], "gripper_file": c["gripper_file"],
           "dv_ys_cmd": c["dv_ys"], "dv_zs_cmd": c["dv_zs"], "l_zs": trial.l_zs,
           "surface_speed_cmd": c["surface_speed"]}
    for k in TARGETS:
        rec[f"d_{k}"] = trial.draws.get(k)
    rec.update({"flight_status": None, "T_end": None, "n_plans": None, "impact_simulated": False, "detail": ""})
    return rec


def _error(stage: str, exc: Exception) -> str:
    return f"{stage}: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"


def _flight_record(res) -> dict:
    """Status, terminal state and tracking errors of a flight (:class:`cupmech.planner.ClosedLoopResult`)."""
    term = res.terminal
    rec = {"flight_status": res.status, "T_end": _f(res.errors.get("T_end")), "n_plans": len(res.plans),
           "t_contact": term.t, "y": term.y, "z": term.z, "vy": term.vy, "vz": term.vz, "phi": term.phi,
           "omega": term.omega, "gap": term.gap, "surface_y": term.surface[0], "surface_speed": term.surface[2],
           "dv_ys": term.dv_ys, "dv_zs": term.dv_zs, "phi_e": term.phi_e}
    for k in ("e_ys", "e_zs", "e_dv_ys", "e_dv_zs"):
        rec[k] = _f(res.errors.get(k))
    rec["e_phi_e"] = _f(res.errors.get("phi_e"))
    rec["e_at"] = res.errors.get("at")
    return rec


def _contact_failure(res) -> dict | None:
    """Outcome of a flight that simulates no impact: no contact, or |phi_e| >= 90 deg at contact."""
    if res.status != "contact":
        return {"outcome": "v_failure", "mode": "no_activation", "detail": f"flight {res.status}: no contact"}
    phi_e = res.terminal.phi_e
    if not abs(phi_e) < math.pi / 2 - 1e-6:
        return {"outcome": "a_failure", "mode": "collision",
                "detail": f"|phi_e| = {math.degrees(abs(phi_e)):.1f} deg >= 90 deg at contact"}
    return None


def _impact_call(trial: PerchTrial):
    """``(simulator function, design overrides)`` of the trial's impact."""
    from cupmech.study.execute import load_simulator

    overrides = {}
    if "mass_scale" in trial.draws:  # the vehicle that flew is the one that lands
        from cupmech.design import load_quadrotor

        q = load_quadrotor(trial.aux_files.get("quadrotor"))
        stem = Path(getattr(q, "path", None) or "quadrotor.toml").stem
        overrides[f"{stem}:mass.system"] = q.mass.system * trial.draws["mass_scale"]
    return load_simulator(trial.impact), overrides


def _impact(fn, overrides: dict, trial: PerchTrial, term) -> dict:
    """The result dict of the impact simulator ``fn`` at the terminal state ``term`` of the flight."""
    c = trial.config
    a = trial.aux_files
    imp = fn(c["gripper_path"], phi_s=c["phi_s"], surface_speed=term.surface[2], dv_ys=term.dv_ys, dv_zs=term.dv_zs,
             phi_e=term.phi_e, fidelity=trial.fidelity, quadrotor=a.get("quadrotor"), pneumatics=a.get("pneumatics"),
             surface=a.get("surface"), model=a.get("model"), overrides=overrides or None,
             seed=stream_seed(trial.noise_seed, trial.index, "impact") & 0xFFFFFFFF)
    return imp.to_dict() if hasattr(imp, "to_dict") else dict(imp)


#: impact result keys not copied into the record as ``impact_<key>`` (inputs, or copied under their own name)
_IMPACT_SKIP = {"outcome", "mode", "detail", "phi_s", "surface_speed", "dv_ys", "dv_zs", "phi_e", "wall_time_s",
                "fidelity", "history"}


def _impact_record(d: dict) -> dict:
    """Outcome, mode, detail and the scalar metrics (``impact_<key>``) of an impact result ``d``."""
    rec = {"impact_simulated": True, "outcome": d.get("outcome"), "mode": d.get("mode"),
           "detail": d.get("detail", "") or ""}
    for k, v in d.items():
        if k not in _IMPACT_SKIP and (v is None or isinstance(v, (int, float, str, bool))):
            rec[f"impact_{k}"] = v
    rec["impact_wall_s"] = d.get("wall_time_s")
    return rec


def _f(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v)


def _finish(rec: dict, trial: PerchTrial, t0: float, t_fl: float) -> dict:
    rec["flight_wall_s"] = t_fl - t0
    rec["wall_time_s"] = time.perf_counter() - t0
    rec["model_version"] = trial.model_version or trial_model_version(trial.impact)
    for k, v in list(rec.items()):
        if isinstance(v, float) and not math.isfinite(v):
            rec[k] = None
    return rec


def trial_model_version(impact: str) -> str:
    """Model version of a trial: :data:`MODEL_VERSION` + the impact simulator's MODEL_VERSION."""
    return f"{MODEL_VERSION}+{_impact_version(impact)}"


def perch_trial(trial: PerchTrial, **_study_keys) -> dict:
    """Adapter for :func:`cupmech.study.execute.run_point`: the task's ``gripper`` is the
    :class:`PerchTrial`; the other study keys (nominal inputs, for messages) are ignored."""
    return simulate_trial(trial)
