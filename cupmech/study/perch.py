"""Closed loop to contact and Monte Carlo perching success rates (paper Sec. IV, Tables III-V).

One **trial** is one simulated perch: the disturbances declared in the study file are drawn,
the planar closed-loop flight (:func:`cupmech.planner.simulate_closed_loop`: replanning at
30 Hz, Eq. 13-15 tracking, attitude cascade, motor lag) flies the quadrotor to the surface, and
the state reached **at contact** (relative velocity ``dv_ys``, ``dv_zs`` in the surface frame,
attitude error ``phi_e``, surface speed) starts :func:`cupmech.simulate.simulate_impact` for the
configuration's gripper. A flight that never touches the surface (``miss``, ``crash``,
``no_plan``, ``timeout``) is a ``v_failure`` / ``no_activation`` (no contact at all, the same
rule as :mod:`cupmech.simulate.outcome`) and simulates no impact.

A **configuration** is one column of Tables III-V: surface motion (static / forward /
backward), inclination, gripper, perching conditions (ΔV_Ys, ΔV_Zs, l_Zs) and, for moving
surfaces, the average surface speed. A configuration normally names its row of
``data/perching_conditions.csv`` (``paper = "IV:70:MD"``) and takes the conditions, the speed
and the number of trials from there; explicit values override them.

Study file (``studies/perch_*.toml``)
-------------------------------------
::

    name = "perch_paper"                  # [A-Za-z0-9_.-]
    description = "..."
    seed = 20240                          # integer in [0, 2**32 - 1]
    fidelity = "reduced"                  # impact model fidelity: "reduced" | "full"
    l_zs = "calibrated"                   # planner offset: "paper" (the configuration's l_zs),
                                          # "calibrated" (calibrate_l_zs on the undisturbed flight) or
                                          # "pre_experiment" (then lowered until disturbed flights reach)
    l_zs_margin = { value = 0, unit = "mm" }  # optional: subtracted from the calibrated l_zs
    pre_experiment = { flights = 20, reach = 0.95 }  # with l_zs = "pre_experiment"
    calibration_targets = ["window:MD"]   # optional: campaign numbers fitted elsewhere; marks their report
                                          # rows "calibrated" (window:MD, window:Conv, nu_s_spread,
                                          # rate:<configuration key>); not part of the fingerprint
    # optional: quadrotor / pneumatics / surface / model = "<design file>" (default geometry/)
    # optional: impact = "module:function" (default cupmech.simulate:simulate_impact)

    [flight]                              # optional ClosedLoopConfig settings
    planner = "fast"                      # "fast" | "alg1"
    dt = { value = 1, unit = "ms" }       # also: hold_time, history_window [s], surface_noise [m],
    control_rate_hz = 30                  #       force_margin [N], s0 = "measured" | "reference"

    [start]                               # nominal initial hover position of the quadrotor
    y = { value = 0.0, unit = "m" }
    z = { value = 1.0, unit = "m" }

    [geometry.static]                     # surface reference point at t = 0, per motion
    surface_y = { value = 2.0, unit = "m" }
    surface_z = { value = 1.2, unit = "m" }
    t_start = { value = -0.3, unit = "s" }  # start of the surface's acceleration (moving only)

    [disturbances.mass_scale]             # one table per disturbed quantity (names: TARGETS)
    dist = "normal"                       # "normal" (mean, std, optional min/max truncation),
    mean = 1.0                            # "uniform" (low, high) or "fixed" (value)
    std = 0.01
    unit = "1"
    source = "assumed: ..."               # where the magnitude comes from (required)
    applies_to = "all"                    # "all" | "static" | "moving"

    [[configurations]]
    paper = "III:47:MD"                   # table:phi_s_deg:gripper of data/perching_conditions.csv
    gripper = "md_gripper"                # gripper design file
    # optional: label, motion ("static"|"forward"|"backward"), trials, phi_s, dv_ys, dv_zs, l_zs,
    #           surface_speed ({value, unit}); each overrides the paper row

Disturbance targets (:data:`TARGETS`): offsets ``start_y``, ``start_z`` [m], initial
velocity ``start_vy``, ``start_vz`` [m/s], surface start offsets ``surface_y``,
``surface_z`` [m], ``surface_speed`` (offset of the top speed, moving only) [m/s],
``surface_accel`` (acceleration to the top speed; not declared = constant speed) [m/s^2],
``surface_t_start`` (offset of the start of that acceleration) [s], ``mass_scale``,
``thrust_scale``, ``lift_scale`` (true / planner's mass, lift, lift bound) [-], ``motor_lag``
(rotor lift time constant) [s]; the real vehicle's departures from the planner's model
(:mod:`cupmech.planner.vehicle`): ``state_latency``, ``command_latency`` [s],
``attitude_omega_n`` [rad/s], ``attitude_zeta`` [-], ``attitude_rate_max`` [rad/s] (the
autopilot's own attitude loop), ``roll_bias`` [rad], ``gust_torque`` [N m] (standard deviation
of the rotor-flow roll torque; its correlation time is the flight setting ``gust_time``). The
observation noise of the surface position is the flight setting ``surface_noise``; the flight
setting ``ground_effect = true`` scales each rotor pair's lift near the surface (both random
streams are seeded per trial).

Seeds and determinism
---------------------
Every draw has its own random stream, seeded by a hash of (study seed, trial index, target
name): the disturbances of trial *i* are the same in every configuration (common random
numbers, so the MD-Gripper / Conv-Cups comparison at 70° is paired) and adding a disturbance
does not change the others. A trial's result depends only on its task, so the results are the
same for any worker count, scheduler or completion order.

``run_perch_study(..., trials_scale=K)`` (``--trials-scale K``) runs trials ``0 … K·n − 1`` of a
configuration of ``n`` trials; trial *i* does not depend on K, and K is not part of the
fingerprint, so runs with different K share ``DIR`` and reuse each other's trials.

Outputs (``DIR``)
-----------------
``trials.parquet`` (one row per trial: disturbances, flight status, terminal state and errors,
impact outcome / mode / metrics), ``summary.json`` (per configuration the model's success rate
with its Wilson 95 % interval beside the paper's, and their difference with Newcombe's
interval; the paper's analysis of the flights, :mod:`cupmech.study.campaign`, in ``campaign``;
schema: ``docs/summary_schema.md``), ``report.md``, ``plots/campaign_phi_e.*`` and
``plots/campaign_impact_velocities.*`` (Figs. ``angleerrorsdistri``,
``collisionveldistribution_horizon``), ``nominal.json`` (undisturbed flights, calibrated l_zs),
and the resumable store ``study.json`` + ``points.d/`` (:class:`cupmech.study.store.PointStore`).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from statistics import NormalDist
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from cupmech.errors import CupmechInputError
from cupmech.study.schema import find_design_file, format_validation, resolve_aux_designs, resolve_callable_spec

__all__ = [
    "TARGETS", "MOTIONS", "FLIGHT_VERSION", "MODEL_VERSION", "DEFAULT_IMPACT",
    "Disturbance", "Configuration", "PerchStudy", "PerchTrial", "PerchRun",
    "load_perch_study", "parse_perch_study", "stream_seed", "draw_disturbances", "nominal_draws",
    "make_trials", "check_trials_scale", "MAX_TRIALS_SCALE", "fly", "simulate_trial", "perch_trial", "nominal_flight", "calibrated_l_zs", "l_zs_offsets",
    "trial_model_version",
    "wilson_interval", "newcombe_interval", "mcnemar_exact", "aggregate", "paired_comparisons", "summarize", "write_report",
    "run_perch_study",
]

#: version of the perch-trial composition (flight -> impact); bump when a change alters results
FLIGHT_VERSION = "perch-0.2.0"
DEFAULT_IMPACT = "cupmech.simulate:simulate_impact"
MOTIONS = ("static", "forward", "backward")

#: disturbance target -> (SI unit, lower bound, upper bound, description); bounds in SI
TARGETS: dict[str, tuple[str, float, float, str]] = {
    "start_y": ("m", -5.0, 5.0, "offset of the initial hover position along Y"),
    "start_z": ("m", -5.0, 5.0, "offset of the initial hover position along Z"),
    "start_vy": ("m/s", -3.0, 3.0, "initial velocity along Y"),
    "start_vz": ("m/s", -3.0, 3.0, "initial velocity along Z"),
    "surface_y": ("m", -5.0, 5.0, "offset of the surface start position along Y"),
    "surface_z": ("m", -5.0, 5.0, "offset of the surface start position along Z"),
    "surface_speed": ("m/s", -3.0, 3.0, "offset of the surface top speed (moving surfaces)"),
    "surface_accel": ("m/s^2", 0.05, 50.0, "acceleration of the surface to its top speed (moving surfaces)"),
    "surface_t_start": ("s", -5.0, 5.0, "offset of the start of the surface acceleration (moving surfaces)"),
    "mass_scale": ("1", 0.5, 2.0, "true mass / planner's mass"),
    "thrust_scale": ("1", 0.5, 2.0, "true lift / commanded lift"),
    "lift_scale": ("1", 0.5, 2.0, "true lift bound F_max / planner's"),
    "motor_lag": ("s", 0.0, 0.2, "rotor-lift time constant of the attitude loop"),
    "state_latency": ("s", 0.0, 0.5, "age of the motion-capture states the ground station computes with"),
    "command_latency": ("s", 0.0, 0.5, "delay from the station's command to its action on the vehicle"),
    "attitude_omega_n": ("rad/s", 1.0, 200.0, "natural frequency of the autopilot's attitude loop"),
    "attitude_zeta": ("1", 0.1, 5.0, "damping ratio of the autopilot's attitude loop"),
    "attitude_rate_max": ("rad/s", 0.5, 100.0, "the autopilot's roll-rate limit"),
    "roll_bias": ("rad", -0.3, 0.3, "offset of the autopilot's attitude estimate (it holds phi_c - bias)"),
    "gust_torque": ("N*m", 0.0, 1.0, "standard deviation of the random roll torque of the rotor flow"),
}
#: targets that only act on moving surfaces (ignored, and reported as such, on static ones)
_MOVING_ONLY = {"surface_speed", "surface_accel", "surface_t_start"}
_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
_PAPER_RE = re.compile(r"^\s*(III|IV|V)\s*:\s*(\d+(?:\.\d*)?)\s*:\s*(MD|Conv)\s*$", re.IGNORECASE)
_SRC_PREFIX = ("assumed", "derived", "literature", "text", "table", "datasheet", "data", "calibration")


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
    """Short hash of the flight code (planner, terminal states, this module) and the impact version."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]
    files = sorted((root / "planner").glob("*.py")) + [root / "physics" / "terminal.py", Path(__file__).resolve()]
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


# ============================================================================ statistics
def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    ``(p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with ``p = k/n`` and ``z`` the
    two-sided normal quantile of ``confidence``.

    Parameters
    ----------
    successes, trials : int
        ``0 <= successes <= trials``, ``trials >= 1``.
    confidence : float
        In (0, 1).

    Returns
    -------
    (float, float)
        Lower and upper bound in [0, 1].
    """
    k, n = _counts(successes, trials)
    if not 0.0 < confidence < 1.0:
        raise CupmechInputError(f"wilson_interval: confidence must be in (0, 1), got {confidence!r}")
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    lo, hi = centre - half, centre + half
    if k == 0:
        lo = 0.0
    if k == n:
        hi = 1.0
    return max(0.0, lo), min(1.0, hi)


def newcombe_interval(k1: int, n1: int, k2: int, n2: int, confidence: float = 0.95) -> tuple[float, float]:
    """Newcombe's hybrid score interval of ``p1 - p2`` (two independent proportions, method 10).

    ``d - sqrt((p1 - l1)^2 + (u2 - p2)^2)``, ``d + sqrt((u1 - p1)^2 + (p2 - l2)^2)`` with
    ``(l_i, u_i)`` the Wilson intervals of ``p_i`` (Newcombe, Stat. Med. 17, 1998).

    Returns
    -------
    (float, float)
        Bounds of ``k1/n1 - k2/n2`` in [-1, 1].
    """
    k1, n1 = _counts(k1, n1)
    k2, n2 = _counts(k2, n2)
    p1, p2 = k1 / n1, k2 / n2
    l1, u1 = wilson_interval(k1, n1, confidence)
    l2, u2 = wilson_interval(k2, n2, confidence)
    d = p1 - p2
    return max(-1.0, d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)), min(1.0, d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2))


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value for paired binary outcomes.

    ``min(1, 2 P(X <= min(b, c)))`` with ``X ~ Binomial(b + c, 1/2)``, ``b``, ``c`` the discordant
    pair counts (1 when there is no discordant pair).
    """
    b, c = int(only_a), int(only_b)
    if b < 0 or c < 0:
        raise CupmechInputError(f"mcnemar_exact: counts must be >= 0, got {b}, {c}")
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def _counts(k, n) -> tuple[int, int]:
    ok = all(isinstance(x, int) and not isinstance(x, bool) or (hasattr(x, "is_integer") and float(x).is_integer())
             for x in (k, n))
    if not ok:
        raise CupmechInputError(f"success counts: successes and trials must be integers, got {k!r}, {n!r}")
    k, n = int(k), int(n)
    if n < 1 or not 0 <= k <= n:
        raise CupmechInputError(f"success counts: need trials >= 1 and 0 <= successes <= trials, got {k}/{n}")
    return k, n


# ============================================================================ study file
class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _no_bool(v):
    if isinstance(v, bool):
        raise ValueError("expected a number, got a boolean")
    return v


class _QuantityIn(_Strict):
    value: float = Field(allow_inf_nan=False)
    unit: str
    note: str | None = None
    source: str | None = None

    _b = field_validator("value", mode="before")(_no_bool)


class _DistIn(_Strict):
    dist: Literal["normal", "uniform", "fixed"]
    unit: str
    source: str = Field(min_length=3)
    applies_to: Literal["all", "static", "moving"] = "all"
    note: str | None = None
    mean: float | None = Field(default=None, allow_inf_nan=False)
    std: float | None = Field(default=None, allow_inf_nan=False)
    min: float | None = Field(default=None, allow_inf_nan=False)
    max: float | None = Field(default=None, allow_inf_nan=False)
    low: float | None = Field(default=None, allow_inf_nan=False)
    high: float | None = Field(default=None, allow_inf_nan=False)
    value: float | None = Field(default=None, allow_inf_nan=False)

    _b = field_validator("mean", "std", "min", "max", "low", "high", "value", mode="before")(_no_bool)


class _FlightIn(_Strict):
    planner: Literal["fast", "alg1"] = "fast"
    s0: Literal["measured", "reference"] = "measured"
    control_rate_hz: float = Field(default=30.0, allow_inf_nan=False)
    dt: _QuantityIn | None = None
    hold_time: _QuantityIn | None = None
    history_window: _QuantityIn | None = None
    surface_noise: _QuantityIn | None = None
    force_margin: _QuantityIn | None = None
    t_max: _QuantityIn | None = None
    gust_time: _QuantityIn | None = None
    ground_effect: bool = False

    _b = field_validator("control_rate_hz", mode="before")(_no_bool)


class _PointIn(_Strict):
    y: _QuantityIn
    z: _QuantityIn


class _GeometryIn(_Strict):
    surface_y: _QuantityIn
    surface_z: _QuantityIn
    t_start: _QuantityIn | None = None


class _PreIn(_Strict):
    flights: int = Field(default=20, ge=1, le=1000)
    reach: float = Field(default=0.95, gt=0.0, le=1.0)

    _b = field_validator("flights", "reach", mode="before")(_no_bool)


class _ConfigIn(_Strict):
    paper: str | None = None
    gripper: str
    label: str | None = None
    motion: Literal["static", "forward", "backward"] | None = None
    trials: int | None = Field(default=None, ge=1, le=100000)
    phi_s: _QuantityIn | None = None
    dv_ys: _QuantityIn | None = None
    dv_zs: _QuantityIn | None = None
    l_zs: _QuantityIn | None = None
    surface_speed: _QuantityIn | None = None

    _b = field_validator("trials", mode="before")(_no_bool)


class _PerchFile(_Strict):
    name: str
    description: str = ""
    seed: int = Field(ge=0, le=2**32 - 1)
    fidelity: Literal["reduced", "full"] = "reduced"
    l_zs: Literal["paper", "calibrated", "pre_experiment"] = "calibrated"
    l_zs_margin: _QuantityIn | None = None
    pre_experiment: _PreIn | None = None
    impact: str | None = None
    quadrotor: str | None = None
    pneumatics: str | None = None
    surface: str | None = None
    model: str | None = None
    flight: _FlightIn = Field(default_factory=_FlightIn)
    start: _PointIn
    geometry: dict[Literal["static", "forward", "backward"], _GeometryIn] = Field(min_length=1)
    disturbances: dict[str, _DistIn] = Field(default_factory=dict)
    configurations: list[_ConfigIn] = Field(min_length=1)

    _b = field_validator("seed", mode="before")(_no_bool)


@dataclass(frozen=True)
class Disturbance:
    """One declared disturbance (SI).

    Attributes
    ----------
    name : str
        Target name (:data:`TARGETS`).
    dist : {"normal", "uniform", "fixed"}
    params : dict
        ``mean``, ``std`` (and optional truncation ``min``, ``max``; the target's allowed range
        otherwise) | ``low``, ``high`` | ``value`` [SI].
    unit : str
        Unit written in the study file (for display); ``factor`` converts it to SI.
    factor : float
    source : str
        Where the magnitude comes from.
    applies_to : {"all", "static", "moving"}
    """

    name: str
    dist: str
    params: dict
    unit: str
    factor: float
    source: str
    applies_to: str = "all"

    @property
    def nominal(self) -> float:
        """Undisturbed value [SI]: the mean (normal, clipped into its truncation), the midpoint
        (uniform) or the value (fixed)."""
        p = self.params
        if self.dist == "normal":
            return min(max(p["mean"], p.get("min", -math.inf)), p.get("max", math.inf))
        if self.dist == "uniform":
            return 0.5 * (p["low"] + p["high"])
        return p["value"]

    @property
    def support(self) -> tuple[float, float]:
        """Smallest and largest value a draw can take [SI]."""
        p = self.params
        if self.dist == "normal":
            return p.get("min", TARGETS[self.name][1]), p.get("max", TARGETS[self.name][2])
        if self.dist == "uniform":
            return p["low"], p["high"]
        return p["value"], p["value"]

    def draw(self, rng) -> float:
        """One sample [SI] from ``rng`` (truncated normal by rejection)."""
        p = self.params
        if self.dist == "fixed":
            return p["value"]
        if self.dist == "uniform":
            return float(rng.uniform(p["low"], p["high"]))
        lo, hi = p.get("min", TARGETS[self.name][1]), p.get("max", TARGETS[self.name][2])
        for _ in range(10000):
            x = float(rng.normal(p["mean"], p["std"]))
            if lo <= x <= hi:
                return x
        raise CupmechInputError(f"disturbances.{self.name}: truncation [min, max] holds (almost) no probability")

    def applies(self, motion: str) -> bool:
        if self.name in _MOVING_ONLY and motion == "static":
            return False
        return self.applies_to == "all" or (self.applies_to == "static") == (motion == "static")

    def to_dict(self) -> dict:
        return {"dist": self.dist, "params_si": dict(self.params), "si_unit": TARGETS[self.name][0],
                "unit": self.unit, "params": {k: v / self.factor for k, v in self.params.items()},
                "nominal_si": self.nominal, "source": self.source, "applies_to": self.applies_to,
                "meaning": TARGETS[self.name][3]}


@dataclass(frozen=True)
class Configuration:
    """One configuration (a column of Tables III-V), resolved to SI.

    Attributes
    ----------
    key : str
        Identifier (filename-safe), e.g. ``"III_static_70deg_MD"``.
    table : str or None
        ``"III"``, ``"IV"``, ``"V"`` when the configuration names a paper row.
    motion : {"static", "forward", "backward"}
    phi_s : float
        Inclination [rad].
    gripper_label : str
        ``"MD"`` / ``"Conv"`` as in the paper data (or the design name).
    gripper : str
        Resolved gripper design file.
    dv_ys, dv_zs, l_zs : float
        Perching conditions [m/s, m/s, m] (the paper's unless overridden).
    surface_speed : float
        Top speed of the surface along Y [m/s] (paper Avg ν_s; 0 static).
    trials : int
    paper : dict or None
        The data row: ``successes``, ``trials``, ``avg_nu_s``, ``dv_ys``, ``dv_zs``, ``l_zs``.
    overridden : tuple of str
        Fields given explicitly that differ from the paper row.
    """

    key: str
    table: str | None
    motion: str
    phi_s: float
    gripper_label: str
    gripper: str
    dv_ys: float
    dv_zs: float
    l_zs: float
    surface_speed: float
    trials: int
    paper: dict | None
    overridden: tuple = ()

    def to_dict(self) -> dict:
        return {"key": self.key, "table": self.table, "motion": self.motion, "phi_s": self.phi_s,
                "phi_s_deg": math.degrees(self.phi_s), "gripper": self.gripper_label,
                "gripper_file": Path(self.gripper).name, "dv_ys": self.dv_ys, "dv_zs": self.dv_zs,
                "l_zs_paper": self.l_zs, "surface_speed": self.surface_speed, "trials": self.trials,
                "paper": self.paper, "overridden": list(self.overridden)}


@dataclass(frozen=True)
class PerchStudy:
    """A resolved perch Monte Carlo study (SI). Build with :func:`load_perch_study`."""

    name: str
    description: str
    path: str
    seed: int
    fidelity: str
    l_zs_mode: str
    impact: str
    aux_files: dict
    flight: dict
    start: tuple
    geometry: dict
    disturbances: tuple
    configurations: tuple
    input_files: tuple = field(default=())
    l_zs_margin: float = 0.0
    calibration_targets: tuple = ()
    vehicle: dict = field(default_factory=dict)
    pre_experiment: dict = field(default_factory=dict)

    def definition(self) -> dict:
        """Everything that determines the results (JSON-safe, SI), for the fingerprint."""
        return {
            "seed": self.seed, "fidelity": self.fidelity, "l_zs_mode": self.l_zs_mode,
            "l_zs_margin": self.l_zs_margin, "impact": self.impact,
            "aux_files": {k: (Path(v).name if v else None) for k, v in self.aux_files.items()},
            "flight": self.flight, "vehicle": self.vehicle, "pre_experiment": self.pre_experiment,
            "start": list(self.start), "geometry": self.geometry,
            "disturbances": {d.name: [d.dist, d.params, d.applies_to] for d in self.disturbances},
            "configurations": [{**c.to_dict(), "gripper_file": Path(c.gripper).name} for c in self.configurations],
        }

    def fingerprint(self) -> str:
        """SHA-256 over :meth:`definition` and the bytes of every design / data file it reads."""
        h = hashlib.sha256()
        h.update(json.dumps(self.definition(), sort_keys=True, default=repr).encode())
        for p in self.input_files:
            pp = Path(p)
            h.update(pp.name.encode())
            h.update(pp.read_bytes() if pp.is_file() else b"<absent>")
        return h.hexdigest()

    @property
    def n_trials(self) -> int:
        return sum(c.trials for c in self.configurations)

    def disturbance(self, name: str) -> Disturbance | None:
        return next((d for d in self.disturbances if d.name == name), None)


def _unit(unit: str, si: str, where: str) -> float:
    from cupmech.design.units import UNITS

    if unit not in UNITS or UNITS[unit][0] != si:
        allowed = ", ".join(sorted(u for u, (s, _) in UNITS.items() if s == si))
        raise CupmechInputError(f"{where}: unit {unit!r} is not a unit of {si}; allowed: {allowed}")
    return UNITS[unit][1]


def _q(q: _QuantityIn, si: str, lo: float, hi: float, where: str) -> float:
    f = _unit(q.unit, si, where)
    v = q.value * f
    if not lo - 1e-12 <= v <= hi + 1e-12:
        raise CupmechInputError(f"{where}: {q.value:g} {q.unit} is outside the allowed range "
                                f"[{lo / f:.6g}, {hi / f:.6g}] {q.unit}")
    return v


def _paper_rows() -> dict:
    from cupmech.paperdata import load_table

    df = load_table("perching_conditions")
    rows = {}
    for r in df.to_dict("records"):
        key = (str(r["table"]), float(r["phi_s_deg"]), str(r["gripper"]))
        nu = r.get("avg_nu_s")
        rows[key] = {"table": str(r["table"]), "motion": str(r["surface_motion"]), "phi_s_deg": float(r["phi_s_deg"]),
                     "gripper": str(r["gripper"]), "dv_ys": float(r["dv_ys"]), "dv_zs": float(r["dv_zs"]),
                     "l_zs": float(r["l_zs"]), "successes": int(r["successes"]), "trials": int(r["trials"]),
                     "avg_nu_s": None if nu is None or (isinstance(nu, float) and math.isnan(nu)) else float(nu)}
    return rows


def _disturbance(name: str, d: _DistIn, where: str) -> Disturbance:
    if name not in TARGETS:
        raise CupmechInputError(f"{where}: unknown disturbance target {name!r}; allowed: {', '.join(TARGETS)}")
    si, lo, hi, _ = TARGETS[name]
    f = _unit(d.unit, si, f"{where}.unit")
    if not d.source.strip().lower().startswith(_SRC_PREFIX):
        raise CupmechInputError(f"{where}.source: must start with one of {', '.join(_SRC_PREFIX)} "
                                f"(where the magnitude comes from), got {d.source!r}")
    need = {"normal": ("mean", "std"), "uniform": ("low", "high"), "fixed": ("value",)}[d.dist]
    allowed = set(need) | ({"min", "max"} if d.dist == "normal" else set())
    given = {k for k in ("mean", "std", "min", "max", "low", "high", "value") if getattr(d, k) is not None}
    for k in need:
        if k not in given:
            raise CupmechInputError(f"{where}: dist = {d.dist!r} needs {' and '.join(need)} ({k} missing)")
    extra = sorted(given - allowed)
    if extra:
        raise CupmechInputError(f"{where}.{extra[0]}: not a parameter of dist = {d.dist!r} (allowed: {', '.join(sorted(allowed))})")
    p = {k: getattr(d, k) * f for k in ("mean", "std", "min", "max", "low", "high", "value") if k in given}
    rng_s = f"[{lo / f:.6g}, {hi / f:.6g}] {d.unit}"

    def inside(k):
        if not lo - 1e-12 <= p[k] <= hi + 1e-12:
            raise CupmechInputError(f"{where}.{k}: {getattr(d, k):g} {d.unit} is outside the allowed range {rng_s}")

    if d.dist == "normal":
        if not p["std"] > 0:
            raise CupmechInputError(f"{where}.std: must be > 0, got {d.std:g} {d.unit}")
        for k in ("min", "max"):
            if k in p:
                inside(k)
        if p.get("min", lo) >= p.get("max", hi):
            raise CupmechInputError(f"{where}: min must be < max, got {d.min}, {d.max}")
        inside("mean")
        if p["mean"] - 6 * p["std"] < p.get("min", lo) - 1e-12 and "min" not in p or \
                p["mean"] + 6 * p["std"] > p.get("max", hi) + 1e-12 and "max" not in p:
            raise CupmechInputError(f"{where}: mean +- 6 std leaves the allowed range {rng_s}; give min/max (truncation)")
    elif d.dist == "uniform":
        if not p["low"] < p["high"]:
            raise CupmechInputError(f"{where}: low must be < high, got {d.low:g}, {d.high:g} {d.unit}")
        inside("low")
        inside("high")
    else:
        inside("value")
    return Disturbance(name, d.dist, p, d.unit, f, d.source.strip(), d.applies_to)


def parse_perch_study(raw: dict, path: str | Path = "<study>", calibrated: bool = True) -> PerchStudy:
    """Validate and resolve a perch study from its parsed TOML ``raw`` (see the module docstring).

    With ``calibrated``, disturbance parameters fitted by ``cupmech calibrate`` (keys
    ``"<study stem>:disturbances.<target>.<param>"`` of ``data/calibration.toml``, SI) replace the
    file's values.

    Raises
    ------
    CupmechInputError
        One line naming the file, the field and the allowed range.
    """
    from cupmech.design import data_dir, load_gripper
    from cupmech.planner.conditions import RANGES

    path = Path(path)
    where = str(path)
    raw = dict(raw)
    targets_raw = raw.pop("calibration_targets", None)  # marks report rows only; not part of the fingerprint
    try:
        sf = _PerchFile.model_validate(raw)
    except ValidationError as exc:
        raise CupmechInputError(format_validation(exc, where)) from None
    if not _NAME_RE.match(sf.name):
        raise CupmechInputError(f"{where}: name: {sf.name!r} must use only letters, digits, '_', '.', '-'")
    base = path.parent

    impact = resolve_callable_spec(sf.impact or DEFAULT_IMPACT, base, f"{where}: impact")

    aux, aux_given = resolve_aux_designs(sf, base, where)

    # flight settings -> ClosedLoopConfig kwargs (validated by building one)
    fl = sf.flight
    flight = {"planner": fl.planner, "s0": fl.s0, "control_rate": float(fl.control_rate_hz)}
    spec = {"dt": ("s", 1e-5, 0.01), "hold_time": ("s", 0.0, 10.0), "history_window": ("s", 1e-3, 10.0),
            "surface_noise": ("m", 0.0, 1.0), "force_margin": ("N", 0.0, 100.0), "t_max": ("s", 0.1, 120.0)}
    for k, (si, lo, hi) in spec.items():
        q = getattr(fl, k)
        if q is not None:
            flight[k] = _q(q, si, lo, hi, f"{where}: flight.{k}")
    vehicle = {"ground_effect": bool(fl.ground_effect)}
    if fl.gust_time is not None:
        vehicle["gust_time"] = _q(fl.gust_time, "s", 1e-4, 10.0, f"{where}: flight.gust_time")
    try:
        from cupmech.planner import ClosedLoopConfig

        ClosedLoopConfig(**flight)
    except CupmechInputError as exc:
        raise CupmechInputError(f"{where}: flight: {exc}") from None
    except TypeError as exc:  # pragma: no cover - planner API drift
        raise CupmechInputError(f"{where}: flight: not accepted by ClosedLoopConfig ({exc})") from None

    start = (_q(sf.start.y, "m", -1e3, 1e3, f"{where}: start.y"), _q(sf.start.z, "m", 0.0, 1e3, f"{where}: start.z"))
    geometry = {}
    for motion, g in sf.geometry.items():
        w = f"{where}: geometry.{motion}"
        geometry[motion] = {"surface_y": _q(g.surface_y, "m", -1e3, 1e3, f"{w}.surface_y"),
                            "surface_z": _q(g.surface_z, "m", -1e3, 1e3, f"{w}.surface_z"),
                            "t_start": _q(g.t_start, "s", -100.0, 100.0, f"{w}.t_start") if g.t_start else 0.0}

    dists = tuple(_disturbance(k, d, f"{where}: disturbances.{k}") for k, d in sorted(sf.disturbances.items()))
    if calibrated:
        dists = _calibrated_disturbances(dists, path, where)

    rows = None
    configs: list[Configuration] = []
    for i, c in enumerate(sf.configurations):
        w = f"{where}: configurations[{i}]"
        row = None
        if c.paper is not None:
            m = _PAPER_RE.match(c.paper)
            if not m:
                raise CupmechInputError(f"{w}.paper: expected 'TABLE:PHI_S_DEG:GRIPPER' with TABLE in III/IV/V and "
                                        f"GRIPPER MD or Conv (e.g. 'IV:70:MD'), got {c.paper!r}")
            rows = rows if rows is not None else _paper_rows()
            tkey = (m.group(1).upper(), float(m.group(2)), "MD" if m.group(3).upper() == "MD" else "Conv")
            row = rows.get(tkey)
            if row is None:
                have = ", ".join(f"{t}:{p:g}:{g}" for t, p, g in rows)
                raise CupmechInputError(f"{w}.paper: no row {c.paper!r} in data/perching_conditions.csv (have: {have})")
        gpath = find_design_file(c.gripper, base, f"{w}.gripper")
        try:
            gdesign = load_gripper(gpath)
        except CupmechInputError as exc:
            raise CupmechInputError(f"{w}.gripper: {exc}") from None

        def val(name, si, lo, hi, paper_value):
            q = getattr(c, name)
            if q is None:
                if paper_value is None:
                    raise CupmechInputError(f"{w}.{name}: required when the configuration names no paper row")
                return paper_value
            return _q(q, si, lo, hi, f"{w}.{name}")

        motion = c.motion or (row["motion"] if row else None)
        if motion is None:
            raise CupmechInputError(f"{w}.motion: required when the configuration names no paper row "
                                    f"(one of {', '.join(MOTIONS)})")
        if motion not in geometry:
            raise CupmechInputError(f"{w}: motion {motion!r} has no [geometry.{motion}] table")
        phi_s = val("phi_s", "rad", 0.0, math.pi, math.radians(row["phi_s_deg"]) if row else None)
        dv_ys = val("dv_ys", "m/s", *RANGES["dv_ys"], row["dv_ys"] if row else None)
        dv_zs = val("dv_zs", "m/s", *RANGES["dv_zs"], row["dv_zs"] if row else None)
        l_zs = val("l_zs", "m", *RANGES["l_zs"], row["l_zs"] if row else None)
        paper_speed = None
        if row:
            paper_speed = 0.0 if row["motion"] == "static" else row["avg_nu_s"]
        speed = val("surface_speed", "m/s", -10.0, 10.0, paper_speed if c.surface_speed is None and row else
                    (0.0 if motion == "static" else None))
        if motion == "static" and speed != 0.0:
            raise CupmechInputError(f"{w}.surface_speed: a static configuration has surface_speed 0, got {speed:g} m/s")
        if motion == "forward" and not speed > 0 or motion == "backward" and not speed < 0:
            raise CupmechInputError(f"{w}.surface_speed: must be {'> 0' if motion == 'forward' else '< 0'} m/s "
                                    f"for motion {motion!r}, got {speed:g}")
        trials = c.trials if c.trials is not None else (row["trials"] if row else None)
        if trials is None:
            raise CupmechInputError(f"{w}.trials: required when the configuration names no paper row")
        glabel = row["gripper"] if row else gdesign.name
        over = []
        if row:
            for name, v, pv in (("motion", motion, row["motion"]), ("phi_s", phi_s, math.radians(row["phi_s_deg"])),
                                ("dv_ys", dv_ys, row["dv_ys"]), ("dv_zs", dv_zs, row["dv_zs"]), ("l_zs", l_zs, row["l_zs"]),
                                ("surface_speed", speed, paper_speed), ("trials", trials, row["trials"])):
                if v != pv:
                    over.append(name)
        if c.label is not None:
            if not _NAME_RE.match(c.label):
                raise CupmechInputError(f"{w}.label: {c.label!r} must use only letters, digits, '_', '.', '-'")
            key = c.label
        else:
            key = f"{(row['table'] + '_') if row else ''}{motion}_{math.degrees(phi_s):.4g}deg_{glabel}".replace(" ", "-")
            key = re.sub(r"[^A-Za-z0-9_.\-]", "", key)
        configs.append(Configuration(key, row["table"] if row else None, motion, phi_s, glabel, str(gpath),
                                     dv_ys, dv_zs, l_zs, speed, int(trials), row, tuple(over)))
    sd = next((d for d in dists if d.name == "surface_speed"), None)
    if sd is not None:
        lo_s, hi_s = sd.support
        for i, c in enumerate(configs):
            if sd.applies(c.motion) and not (c.surface_speed + lo_s > 0 if c.motion == "forward" else c.surface_speed + hi_s < 0):
                raise CupmechInputError(
                    f"{where}: disturbances.surface_speed: offsets in [{lo_s:g}, {hi_s:g}] m/s can reverse the "
                    f"surface of configurations[{i}] ({c.surface_speed:g} m/s); give min/max that keep its sign")
    keys = [c.key for c in configs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise CupmechInputError(f"{where}: configurations: two configurations share the key {dup[0]!r}; give them distinct labels")

    inputs = set()
    for c in configs:
        inputs.add(c.gripper)
        try:
            inputs.add(str(Path(load_gripper(c.gripper).cup.path).resolve()))
        except (CupmechInputError, TypeError):  # pragma: no cover
            pass
    inputs |= {str(p) for p in aux.values()}
    inputs.add(str((data_dir() / "calibration.toml").resolve()))
    inputs.add(str((data_dir() / "perching_conditions.csv").resolve()))
    if impact.rpartition(":")[0].endswith(".py"):
        inputs.add(impact.rpartition(":")[0])
    margin = 0.0
    if sf.pre_experiment is not None and sf.l_zs != "pre_experiment":
        raise CupmechInputError(f"{where}: pre_experiment: only with l_zs = \"pre_experiment\"")
    pre = dict(sf.pre_experiment or _PreIn()) if sf.l_zs == "pre_experiment" else {}
    if sf.l_zs_margin is not None:
        if sf.l_zs not in ("calibrated", "pre_experiment"):
            raise CupmechInputError(f"{where}: l_zs_margin: only with l_zs = \"calibrated\" or \"pre_experiment\"")
        margin = _q(sf.l_zs_margin, "m", 0.0, 0.5, f"{where}: l_zs_margin")
    from cupmech.study.campaign import parse_calibration_targets

    targets = parse_calibration_targets(targets_raw, keys, where)
    return PerchStudy(sf.name, sf.description, str(path), sf.seed, sf.fidelity, sf.l_zs, impact, aux_given,
                      flight, start, geometry, dists, tuple(configs), tuple(sorted(inputs)), margin, targets,
                      vehicle, pre)


def _calibrated_disturbances(dists: tuple, path: Path, where: str) -> tuple:
    """The disturbances with the calibration file's fitted parameters for this study applied."""
    from dataclasses import replace

    from cupmech.design import calibration_overrides

    fitted = calibration_overrides(Path(path).stem)
    if not fitted:
        return dists
    by_name = {d.name: d for d in dists}
    for field_, value in fitted.items():
        parts = field_.split(".")
        if len(parts) != 3 or parts[0] != "disturbances" or parts[1] not in by_name or parts[2] not in by_name[parts[1]].params:
            raise CupmechInputError(f"data/calibration.toml: {Path(path).stem}:{field_}: no such disturbance "
                                    f"parameter in {where}")
        d = by_name[parts[1]]
        _, lo, hi, _ = TARGETS[d.name]
        if not lo - 1e-12 <= value <= hi + 1e-12:
            raise CupmechInputError(f"data/calibration.toml: {Path(path).stem}:{field_} = {value:g} is outside "
                                    f"[{lo:g}, {hi:g}] {TARGETS[d.name][0]}")
        p = {**d.params, parts[2]: float(value)}
        if d.dist == "uniform" and not p["low"] < p["high"] or d.dist == "normal" and not p["std"] > 0:
            raise CupmechInputError(f"data/calibration.toml: {Path(path).stem}:{field_} = {value:g} leaves "
                                    f"disturbances.{d.name} without a valid {d.dist} distribution")
        by_name[d.name] = replace(d, params=p, source=f"{d.source} [{parts[2]} fitted: data/calibration.toml]")
    return tuple(by_name[d.name] for d in dists)


def load_perch_study(path: str | Path, calibrated: bool = True) -> PerchStudy:
    """Read, validate and resolve a perch study file (a bare name is looked up in ``studies/``).

    Raises
    ------
    CupmechInputError
        Missing file, invalid TOML, or invalid content (one line naming the field).
    """
    if isinstance(path, PerchStudy):
        return path
    p = Path(path)
    if not p.is_file():
        alt = Path(__file__).resolve().parents[2] / "studies" / p.name
        for c in (alt, alt.with_name(alt.name + ".toml")):
            if not p.is_absolute() and c.is_file():
                p = c
                break
        else:
            raise CupmechInputError(f"{path}: study file not found")
    try:
        with open(p, "rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise CupmechInputError(f"{p}: invalid TOML: {exc}") from None
    except OSError as exc:
        raise CupmechInputError(f"{p}: cannot read the study file ({exc})") from None
    return parse_perch_study(raw, p, calibrated=calibrated)


# ============================================================================ trials
def stream_seed(study_seed: int, trial: int, target: str) -> int:
    """Seed of one random stream: a 63-bit hash of (study seed, trial index, target name)."""
    payload = json.dumps([int(study_seed), int(trial), str(target)])
    return int(hashlib.sha256(payload.encode()).hexdigest()[:16], 16) >> 1


def draw_disturbances(study: PerchStudy, config: Configuration, trial: int) -> dict:
    """The disturbance values of one trial [SI]: ``{target: value}`` for every declared target
    that applies to the configuration's motion (see "Seeds and determinism")."""
    import numpy as np

    out = {}
    for d in study.disturbances:
        if d.applies(config.motion):
            out[d.name] = d.draw(np.random.default_rng(stream_seed(study.seed, trial, d.name)))
    return out


def nominal_draws(study: PerchStudy, config: Configuration) -> dict:
    """The undisturbed values [SI] (:attr:`Disturbance.nominal`) of the applicable targets."""
    return {d.name: d.nominal for d in study.disturbances if d.applies(config.motion)}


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
    from cupmech.study.execute import load_simulator

    t0 = time.perf_counter()
    c = trial.config
    rec = {"config": c["key"], "trial": trial.index, "table": c["table"], "motion": c["motion"],
           "phi_s_deg": c["phi_s_deg"], "gripper": c["gripper"], "gripper_file": c["gripper_file"],
           "dv_ys_cmd": c["dv_ys"], "dv_zs_cmd": c["dv_zs"], "l_zs": trial.l_zs,
           "surface_speed_cmd": c["surface_speed"]}
    for k in TARGETS:
        rec[f"d_{k}"] = trial.draws.get(k)
    rec.update({"flight_status": None, "T_end": None, "n_plans": None, "impact_simulated": False, "detail": ""})
    try:
        res = fly(trial)
    except _NUMERIC_ERRORS as exc:
        rec.update({"flight_status": "error", "outcome": "diverged", "mode": "solver",
                    "detail": f"flight: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"})
        return _finish(rec, trial, t0, t0)
    t_fl = time.perf_counter()
    term = res.terminal
    rec.update({"flight_status": res.status, "T_end": _f(res.errors.get("T_end")), "n_plans": len(res.plans),
                "t_contact": term.t, "y": term.y, "z": term.z, "vy": term.vy, "vz": term.vz, "phi": term.phi,
                "omega": term.omega, "gap": term.gap, "surface_y": term.surface[0], "surface_speed": term.surface[2],
                "dv_ys": term.dv_ys, "dv_zs": term.dv_zs, "phi_e": term.phi_e})
    for k in ("e_ys", "e_zs", "e_dv_ys", "e_dv_zs"):
        rec[k] = _f(res.errors.get(k))
    rec["e_phi_e"] = _f(res.errors.get("phi_e"))
    rec["e_at"] = res.errors.get("at")
    if res.status != "contact":
        rec.update({"outcome": "v_failure", "mode": "no_activation", "detail": f"flight {res.status}: no contact"})
        return _finish(rec, trial, t0, t_fl)
    if not abs(term.phi_e) < math.pi / 2 - 1e-6:
        rec.update({"outcome": "a_failure", "mode": "collision",
                    "detail": f"|phi_e| = {math.degrees(abs(term.phi_e)):.1f} deg >= 90 deg at contact"})
        return _finish(rec, trial, t0, t_fl)
    overrides = {}
    if "mass_scale" in trial.draws:  # the vehicle that flew is the one that lands
        from cupmech.design import load_quadrotor

        q = load_quadrotor(trial.aux_files.get("quadrotor"))
        stem = Path(getattr(q, "path", None) or "quadrotor.toml").stem
        overrides[f"{stem}:mass.system"] = q.mass.system * trial.draws["mass_scale"]
    fn = load_simulator(trial.impact)
    a = trial.aux_files
    try:
        imp = fn(c["gripper_path"], phi_s=c["phi_s"], surface_speed=term.surface[2], dv_ys=term.dv_ys, dv_zs=term.dv_zs, phi_e=term.phi_e,
                 fidelity=trial.fidelity, quadrotor=a.get("quadrotor"), pneumatics=a.get("pneumatics"),
                 surface=a.get("surface"), model=a.get("model"), overrides=overrides or None,
                 seed=stream_seed(trial.noise_seed, trial.index, "impact") & 0xFFFFFFFF)
        d = imp.to_dict() if hasattr(imp, "to_dict") else dict(imp)
    except _NUMERIC_ERRORS as exc:
        rec.update({"impact_simulated": True, "outcome": "diverged", "mode": "solver",
                    "detail": f"impact: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"})
        return _finish(rec, trial, t0, t_fl)
    rec["impact_simulated"] = True
    rec["outcome"] = d.get("outcome")
    rec["mode"] = d.get("mode")
    rec["detail"] = d.get("detail", "") or ""
    skip = {"outcome", "mode", "detail", "phi_s", "surface_speed", "dv_ys", "dv_zs", "phi_e", "wall_time_s",
            "fidelity", "history"}
    for k, v in d.items():
        if k not in skip and (v is None or isinstance(v, (int, float, str, bool))):
            rec[f"impact_{k}"] = v
    rec["impact_wall_s"] = d.get("wall_time_s")
    return _finish(rec, trial, t0, t_fl)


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


def nominal_flight(study: PerchStudy, config: Configuration, l_zs: float | None = None) -> dict:
    """The undisturbed flight of ``config`` (disturbances at their nominal values, no noise).

    Returns
    -------
    dict
        The :func:`simulate_trial` record of that flight (trial index -1).
    """
    t = _trial(study, config, -1, nominal_draws(study, config), config.l_zs if l_zs is None else l_zs, noise=False)
    return simulate_trial(t)


def calibrated_l_zs(study: PerchStudy, config: Configuration) -> dict:
    """The planner's offset ``l_zs`` found by the study's simulated pre-experiment.

    ``l_zs = "calibrated"``: the offset at which the undisturbed flight of ``config`` touches the
    surface at the planned T (:func:`cupmech.planner.calibrate_l_zs`). ``"pre_experiment"``: that
    offset, then lowered until the disturbed pre-experiment flights (:func:`pre_experiment_l_zs`)
    reach the surface in the declared share. Both stand for the paper's pre-experiments that set
    l_Zs to absorb the vehicle's lag (Sec. III-D, IV-D l. 531).
    """
    from cupmech.planner import calibrate_l_zs

    t = _trial(study, config, -1, nominal_draws(study, config), config.l_zs, noise=False)
    quad, limits, cfg, plant, initial, surface, cond, errors = _flight_setup(t)
    r = calibrate_l_zs(initial, surface, config.dv_ys, config.dv_zs, limits, cfg, plant, errors=errors)
    out = {"l_zs": float(r["l_zs"]), "converged": bool(r["converged"]), "status": r["result"].status}
    if study.l_zs_mode == "pre_experiment":
        out["nominal_l_zs"] = out["l_zs"]
        pre = pre_experiment_l_zs(study, config, out["l_zs"])
        out.update({"l_zs": pre["l_zs"], "pre_experiment": pre})
    return out


#: trial index of pre-experiment flight j: negative indices -2, -3, ... (-1 is the nominal flight),
#: so their random streams are not the campaign's
def _pre_index(j: int) -> int:
    return -2 - int(j)


def pre_experiment_l_zs(study: PerchStudy, config: Configuration, l_zs: float, tol: float = 5e-3) -> dict:
    """The largest ``l_zs`` at most ``l_zs`` at which the pre-experiment flights reach the surface.

    ``study.pre_experiment = {"flights": n, "reach": r}``: n flights of ``config`` with the
    study's disturbances (their own random streams, not the campaign's); the offset is bisected
    on [0, ``l_zs``] to ``tol`` for the largest value at which at least ``r n`` of them touch the
    surface (a lower offset puts the rendezvous point closer to the surface, so more flights
    reach it). Only the flights are judged, never an impact outcome.

    Returns
    -------
    dict
        ``l_zs`` [m], ``reached`` (share of the flights that touched at it), ``flights``,
        ``target``, ``evaluations``.
    """
    n = int(study.pre_experiment.get("flights", 20))
    reach = float(study.pre_experiment.get("reach", 0.95))
    draws = [draw_disturbances(study, config, _pre_index(j)) for j in range(n)]
    evals = 0

    def share(lz):
        nonlocal evals
        evals += 1
        hit = sum(fly(_trial(study, config, _pre_index(j), draws[j], lz)).status == "contact" for j in range(n))
        return hit / n

    hi, s_hi = float(l_zs), share(float(l_zs))
    if s_hi >= reach - 1e-12:
        return {"l_zs": hi, "reached": s_hi, "flights": n, "target": reach, "evaluations": evals}
    lo, s_lo = 0.0, share(0.0)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        s_mid = share(mid)
        if s_mid >= reach - 1e-12:
            lo, s_lo = mid, s_mid
        else:
            hi = mid
    return {"l_zs": lo, "reached": s_lo, "flights": n, "target": reach, "evaluations": evals}


# ============================================================================ aggregation
def aggregate(trials, configurations=None) -> dict:
    """Success counts per configuration from a trials table.

    Parameters
    ----------
    trials : pandas.DataFrame
        Rows with ``config`` and ``outcome`` (and optionally ``mode``, ``flight_status``).
    configurations : iterable of str, optional
        Keys in output order (default: order of first appearance).

    Returns
    -------
    dict
        ``{config: {"successes", "trials", "rate", "wilson95": [lo, hi], "outcomes": {...},
        "modes": {...}, "flight_status": {...}, "diverged"}}``; a ``diverged`` trial counts as a
        trial that did not succeed and is also reported separately.
    """
    keys = list(configurations) if configurations is not None else list(dict.fromkeys(trials["config"]))
    out = {}
    for k in keys:
        sub = trials[trials["config"] == k]
        n = int(len(sub))
        s = int((sub["outcome"] == "success").sum())
        e = {"successes": s, "trials": n, "rate": (s / n) if n else None,
             "wilson95": list(wilson_interval(s, n)) if n else None,
             "outcomes": {str(a): int(b) for a, b in sub["outcome"].value_counts().sort_index().items()},
             "diverged": int((sub["outcome"] == "diverged").sum())}
        for col, name in (("mode", "modes"), ("flight_status", "flight_status")):
            if col in sub:
                e[name] = {str(a): int(b) for a, b in sub[col].fillna("none").value_counts().sort_index().items()}
        if "flight_status" in sub and "mode" in sub:  # failure modes of the trials that touched the surface
            hit = sub[(sub["flight_status"] == "contact") & (sub["outcome"] != "success")]
            e["impact_modes"] = {str(a): int(b) for a, b in hit["mode"].fillna("none").value_counts().sort_index().items()}
        out[k] = e
    return out


def paired_comparisons(study: PerchStudy, trials, l_zs_used: dict) -> list:
    """Gripper comparisons on identical flights (trial by trial).

    Configurations that differ only in the gripper (same motion, inclination, perching
    conditions, offset used and surface speed) fly the same trials (common random numbers), so
    trial *i* of both reaches the same state at contact; their outcomes form pairs.

    Returns
    -------
    list of dict
        ``a``, ``b`` (configuration keys), ``pairs``, ``both``, ``only_a``, ``only_b``,
        ``neither`` (success counts), ``mcnemar_p`` (exact, two-sided) and ``identical_flights``
        (the states at contact agree in every pair).
    """
    import numpy as np

    groups: dict = {}
    for c in study.configurations:
        key = (c.motion, round(c.phi_s, 12), c.dv_ys, c.dv_zs, round(l_zs_used.get(c.key, c.l_zs), 12), c.surface_speed)
        groups.setdefault(key, []).append(c)
    out = []
    for cs in groups.values():
        for i, a in enumerate(cs):
            for b in cs[i + 1:]:
                if Path(a.gripper).resolve() == Path(b.gripper).resolve():
                    continue
                ta = trials[trials["config"] == a.key].set_index("trial")
                tb = trials[trials["config"] == b.key].set_index("trial")
                idx = ta.index.intersection(tb.index)
                if len(idx) == 0:
                    continue
                sa = (ta.loc[idx, "outcome"] == "success").to_numpy()
                sb = (tb.loc[idx, "outcome"] == "success").to_numpy()
                same = True
                for col in ("dv_ys", "dv_zs", "phi_e"):
                    if col in ta and col in tb:
                        xa = ta.loc[idx, col].to_numpy(dtype=float)
                        xb = tb.loc[idx, col].to_numpy(dtype=float)
                        same &= bool(np.allclose(xa, xb, rtol=1e-12, atol=1e-12, equal_nan=True))
                oa, ob = int((sa & ~sb).sum()), int((~sa & sb).sum())
                out.append({"a": a.key, "b": b.key, "pairs": int(len(idx)), "both": int((sa & sb).sum()),
                            "only_a": oa, "only_b": ob, "neither": int((~sa & ~sb).sum()),
                            "mcnemar_p": mcnemar_exact(oa, ob), "identical_flights": same})
    return out


def _spread(sub, col):
    import numpy as np

    v = np.asarray([x for x in sub[col] if x is not None and np.isfinite(x)], dtype=float) if col in sub else np.array([])
    if v.size == 0:
        return None
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max()), "n": int(v.size)}


def summarize(study: PerchStudy, trials, nominal: dict, run: dict | None = None, trials_scale: int = 1,
              campaign=None) -> dict:
    """``summary.json`` content (``docs/summary_schema.md``, section ``cupmech perch``).

    Parameters
    ----------
    trials_scale : int
        K of the run (the trials table holds K times each configuration's count).
    campaign : cupmech.study.campaign.Campaign, optional
        The paper's analysis of ``trials`` (computed when omitted).
    """
    from cupmech.study.campaign import kind_of

    if campaign is None:
        campaign = _campaign(study, trials, trials_scale)
    counts = aggregate(trials, [c.key for c in study.configurations])
    confs = {}
    for c in study.configurations:
        m = counts[c.key]
        e = {**c.to_dict(), "l_zs_used": nominal.get(c.key, {}).get("l_zs_used", c.l_zs), "model": m,
             "kind": kind_of(study.calibration_targets, f"rate:{c.key}")}
        if c.paper is not None:
            ps, pn = c.paper["successes"], c.paper["trials"]
            e["paper_rate"] = {"successes": ps, "trials": pn, "rate": ps / pn, "wilson95": list(wilson_interval(ps, pn))}
            if m["trials"]:
                lo, hi = newcombe_interval(m["successes"], m["trials"], ps, pn)
                e["difference"] = {"model_minus_paper": m["rate"] - ps / pn, "newcombe95": [lo, hi],
                                   "consistent": lo <= 0.0 <= hi,
                                   "paper_rate_in_model_wilson95": m["wilson95"][0] <= ps / pn <= m["wilson95"][1]}
        else:
            e["paper_rate"] = None
        sub = trials[(trials["config"] == c.key) & (trials["flight_status"] == "contact")]
        deg = 180.0 / math.pi
        e["at_contact"] = {"n": int(len(sub)), "dv_ys": _spread(sub, "dv_ys"), "dv_zs": _spread(sub, "dv_zs"),
                           "phi_e_deg": _spread(sub.assign(phi_e_deg=sub["phi_e"] * deg) if len(sub) else sub, "phi_e_deg"),
                           "surface_speed": _spread(sub, "surface_speed")}
        e["nominal"] = nominal.get(c.key)
        confs[c.key] = e
    tot_s = sum(v["model"]["successes"] for v in confs.values())
    tot_n = sum(v["model"]["trials"] for v in confs.values())
    return {
        "study": {"name": study.name, "description": study.description, "path": study.path, "seed": study.seed,
                  "fidelity": study.fidelity, "l_zs_mode": study.l_zs_mode, "l_zs_margin": study.l_zs_margin,
                  "impact": study.impact,
                  "fingerprint": study.fingerprint(), "model_version": trial_model_version(study.impact),
                  "trials": study.n_trials * trials_scale, "trials_scale": trials_scale,
                  "calibration_targets": list(study.calibration_targets)},
        "flight": dict(study.flight), "start": {"y": study.start[0], "z": study.start[1]},
        "geometry": study.geometry,
        "disturbances": {d.name: d.to_dict() for d in study.disturbances},
        "configurations": confs,
        "paired": paired_comparisons(study, trials, {k: v["l_zs_used"] for k, v in confs.items()}),
        "total": {"successes": tot_s, "trials": tot_n},
        "campaign": campaign.to_dict(),
        "run": run or {},
    }


def _pct(x):
    return "–" if x is None else f"{100 * x:.0f} %"


def write_report(summary: dict, path) -> Path:
    """Write ``report.md`` from a :func:`summarize` result; return its path."""
    from cupmech.study.store import atomic_write_text

    s = summary["study"]
    deg = 180.0 / math.pi
    L = [f"# Perch Monte Carlo: {s['name']}", ""]
    if s["description"]:
        L += [s["description"], ""]
    L += [f"Study `{s['path']}`, seed {s['seed']}, impact fidelity `{s['fidelity']}`, planner offset l_zs: "
          f"`{s['l_zs_mode']}`" + (f" minus {1e3 * s['l_zs_margin']:.0f} mm" if s.get("l_zs_margin") else "")
          + f", model version `{s['model_version']}`, {s['trials']} trials"
          + (f" ({s['trials_scale']} times each configuration's count)" if s.get("trials_scale", 1) > 1 else "") + ".", "",
          "## Success rates", "",
          "Model: closed-loop flight with the declared disturbances -> state at contact -> simulated impact. "
          "Paper: Tables III-V. 95 % intervals: Wilson (rates), Newcombe hybrid score (difference).", "",
          "| configuration | ΔV_Ys, ΔV_Zs [m/s] | l_Zs paper / used [m] | ν_s [m/s] | paper | model [95 % CI] | model − paper [95 % CI] | failures (mode) | kind |",
          "|---|---|---|---|---|---|---|---|---|"]
    for k, e in summary["configurations"].items():
        m = e["model"]
        p = e.get("paper_rate")
        ptxt = f"{p['successes']}/{p['trials']} ({_pct(p['rate'])})" if p else "–"
        mtxt = (f"{m['successes']}/{m['trials']} ({_pct(m['rate'])}) [{_pct(m['wilson95'][0])}, {_pct(m['wilson95'][1])}]"
                if m["trials"] else "–")
        d = e.get("difference")
        dtxt = (f"{100 * d['model_minus_paper']:+.0f} pts [{100 * d['newcombe95'][0]:+.0f}, {100 * d['newcombe95'][1]:+.0f}]"
                + ("" if d["consistent"] else " **differs**")) if d else "–"
        fl = {k2: v for k2, v in m.get("flight_status", {}).items() if k2 != "contact"}
        im = dict(m.get("impact_modes", {}))
        parts = []
        if fl:
            parts.append("flight " + ", ".join(f"{a} {b}" for a, b in fl.items()))
        if im:
            parts.append("impact " + ", ".join(f"{a} {b}" for a, b in im.items()))
        fails = "; ".join(parts) or "none"
        L.append(f"| {k} | {e['dv_ys']:.2g}, {e['dv_zs']:.2g} | {e['l_zs_paper']:.3g} / {e['l_zs_used']:.3g} | "
                 f"{e['surface_speed']:+.2f} | {ptxt} | {mtxt} | {dtxt} | {fails} | {e.get('kind', 'predicted')} |")
    tot = summary["total"]
    L += ["", f"All configurations: {tot['successes']}/{tot['trials']} successes. Failures: `flight` = the flight "
          "never touched the surface (miss: no contact within hold_time after T; crash: fell below z = 0 first), "
          "counted as v_failure / no_activation; `impact` = the mode of the simulated impact.", ""]
    if summary.get("paired"):
        L += ["### Gripper comparison on identical flights", "",
              "Trial i of both configurations flies the same disturbances to the same state at contact.", "",
              "| a | b | pairs | both succeed | only a | only b | neither | exact McNemar p |", "|---|---|---|---|---|---|---|---|"]
        for pc in summary["paired"]:
            flag = "" if pc["identical_flights"] else " (flights differ!)"
            L.append(f"| {pc['a']} | {pc['b']}{flag} | {pc['pairs']} | {pc['both']} | {pc['only_a']} | {pc['only_b']} | "
                     f"{pc['neither']} | {pc['mcnemar_p']:.3g} |")
        L.append("")
    if summary.get("campaign"):
        from cupmech.study.campaign import campaign_markdown

        L += campaign_markdown(summary["campaign"], [Path(path).parent / p for p in summary.get("plots", [])],
                               Path(path).parent)
    L += [
          "## Nominal flights (no disturbance)", "",
          "Tracking errors at the planned rendezvous time T with respect to the desired terminal state of the true "
          "surface (position along Y_s / Z_s, tangential / normal relative velocity, attitude), then the state reached "
          "at contact (the input of the impact) and the impact outcome.", "",
          "| configuration | l_Zs used [m] | flight | e_Ys, e_Zs [mm] | e_ΔV_Ys, e_ΔV_Zs [m/s] | φ_e at T [deg] | "
          "at contact: ΔV_Ys, ΔV_Zs [m/s], φ_e [deg] | impact | with the paper's l_Zs |",
          "|---|---|---|---|---|---|---|---|---|"]
    for k, e in summary["configurations"].items():
        n = e.get("nominal") or {}
        r = n.get("record") or {}

        def g(key, scale=1.0, fmt="{:+.0f}"):
            v = r.get(key)
            return "–" if v is None else fmt.format(v * scale)

        pap = n.get("paper_l_zs_flight") or {}
        ptxt = "–" if not pap else f"{pap.get('flight_status')} ({pap.get('outcome')})"
        L.append(f"| {k} | {n.get('l_zs_used', float('nan')):.3f} | {r.get('flight_status', '–')} | "
                 f"{g('e_ys', 1e3)}, {g('e_zs', 1e3)} | {g('e_dv_ys', 1, '{:+.2f}')}, {g('e_dv_zs', 1, '{:+.2f}')} | "
                 f"{g('e_phi_e', deg, '{:+.1f}')} | {g('dv_ys', 1, '{:+.2f}')}, {g('dv_zs', 1, '{:+.2f}')}, "
                 f"{g('phi_e', deg, '{:+.1f}')} | {r.get('outcome', '–')} / {r.get('mode', '–')} | {ptxt} |")
    L += ["", "## Spread of the state at contact (trials that touched the surface)", "",
          "| configuration | n | ΔV_Ys mean ± sd [m/s] | ΔV_Zs mean ± sd [m/s] | φ_e mean ± sd [deg] | ν_s at contact [m/s] |",
          "|---|---|---|---|---|---|"]
    for k, e in summary["configurations"].items():
        a = e["at_contact"]

        def ms(x, fmt="{:+.2f}"):
            return "–" if not x else f"{fmt.format(x['mean'])} ± {abs(x['std']):.2f}"

        L.append(f"| {k} | {a['n']} | {ms(a['dv_ys'])} | {ms(a['dv_zs'])} | {ms(a['phi_e_deg'], '{:+.1f}')} | "
                 f"{ms(a['surface_speed'])} |")
    L += ["", "## Disturbances", "", "| target | distribution | applies to | source |", "|---|---|---|---|"]
    for name, d in summary["disturbances"].items():
        p = ", ".join(f"{a}={b:g}" for a, b in d["params"].items() if math.isfinite(b))
        L.append(f"| {name} ({d['meaning']}) | {d['dist']}({p}) {d['unit']} | {d['applies_to']} | {d['source']} |")
    fl = summary["flight"]
    L += ["", f"Flight: {', '.join(f'{k}={v}' for k, v in fl.items())}; start (y, z) = "
          f"({summary['start']['y']:.3g}, {summary['start']['z']:.3g}) m; surface geometry "
          + "; ".join(f"{m}: y={g['surface_y']:.3g} m, z={g['surface_z']:.3g} m, t_start={g['t_start']:.3g} s"
                      for m, g in summary["geometry"].items()) + ".", ""]
    run = summary.get("run") or {}
    if run:
        L += [f"Run: {run.get('n_simulated', 0)} trials simulated now, {run.get('n_reused', 0)} reused, on "
              f"{run.get('runner', '?')}, {run.get('wall_time_s', 0):.1f} s.", ""]
    path = Path(path)
    atomic_write_text(path, "\n".join(L) + "\n")
    return path


# ============================================================================ running
@dataclass
class PerchRun:
    """What :func:`run_perch_study` did and wrote."""

    out: Path
    trials_path: Path
    summary_path: Path
    report_path: Path
    n_trials: int
    n_simulated: int
    n_reused: int
    wall_time_s: float
    runner: str
    summary: dict

    def to_dict(self) -> dict:
        return {"out": str(self.out), "trials": str(self.trials_path), "summary": str(self.summary_path),
                "report": str(self.report_path), "n_trials": self.n_trials, "n_simulated": self.n_simulated,
                "n_reused": self.n_reused, "wall_time_s": self.wall_time_s, "runner": self.runner}


def l_zs_offsets(study: PerchStudy) -> dict:
    """Offset used by the planner per configuration [m]: the configuration's ``l_zs``
    (``l_zs = "paper"``) or :func:`calibrated_l_zs` minus ``l_zs_margin`` (``"calibrated"``)."""
    if study.l_zs_mode not in ("calibrated", "pre_experiment"):
        return {c.key: c.l_zs for c in study.configurations}
    return {c.key: max(0.0, calibrated_l_zs(study, c)["l_zs"] - study.l_zs_margin) for c in study.configurations}


def _nominal_block(study: PerchStudy) -> dict:
    out = {}
    for c in study.configurations:
        e = {"l_zs_paper": c.l_zs}
        if study.l_zs_mode in ("calibrated", "pre_experiment"):
            cal = calibrated_l_zs(study, c)
            e["calibration"] = cal
            e["l_zs_used"] = max(0.0, cal["l_zs"] - study.l_zs_margin)
            e["paper_l_zs_flight"] = nominal_flight(study, c, c.l_zs)
        else:
            e["l_zs_used"] = c.l_zs
        e["record"] = nominal_flight(study, c, e["l_zs_used"])
        out[c.key] = e
    return out


def _trials_frame(recs: list[dict]):
    import pandas as pd

    df = pd.DataFrame(recs)
    if len(df):
        df = df.sort_values(["config_order", "trial"]).drop(columns=["config_order", "fingerprint"], errors="ignore")
    return df.reset_index(drop=True)


def run_perch_study(path, out, scheduler: str | None = None, workers: int | None = None, fresh: bool = False,
                    progress: bool | None = None, trials_scale: int = 1, plots: bool | None = None) -> PerchRun:
    """Run (or resume) a perch Monte Carlo study and write its outputs into ``out``.

    Parameters
    ----------
    path : str, pathlib.Path or PerchStudy
        Study file.
    out : str or pathlib.Path
        Output directory; trials found finished there are reused.
    scheduler : str, optional
        None (local process pool), ``"local"`` (Dask LocalCluster) or ``"tcp://HOST:PORT"``.
    workers : int, optional
        Worker processes (default one per core).
    fresh : bool
        Discard results of another study or model version in ``out``.
    progress : bool, optional
        Progress bar on stderr (default: when stderr is a terminal).
    trials_scale : int
        K in [1, 1000]: each configuration runs K times its trial count (:func:`make_trials`);
        the trials of another K found in ``out`` are reused (same study fingerprint).
    plots : bool, optional
        Write the campaign figures into ``out/plots`` (default: when matplotlib is installed).

    Returns
    -------
    PerchRun
    """
    from cupmech.study.execute import make_runner, parse_scheduler
    from cupmech.study.store import PointStore, atomic_write_text

    t0 = time.perf_counter()
    trials_scale = check_trials_scale(trials_scale)
    study = load_perch_study(path)
    parse_scheduler(scheduler)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 1024):
        raise CupmechInputError(f"--workers: must be an integer in [1, 1024], got {workers!r}")
    mv = trial_model_version(study.impact)
    fp = study.fingerprint()
    outp = Path(out)
    if fresh and outp.is_dir():
        for name in ("trials.parquet", "report.md", "nominal.json"):
            (outp / name).unlink(missing_ok=True)
    store = PointStore(out, study.name, fp, mv, fresh=fresh)
    try:

        # nominal flights and l_zs calibration (cheap, deterministic; cached in nominal.json)
        nom_path = store.out / "nominal.json"
        nominal = None
        if nom_path.is_file():
            try:
                cached = json.loads(nom_path.read_text())
                if cached.get("fingerprint") == fp and cached.get("model_version") == mv:
                    nominal = cached["configurations"]
            except (OSError, ValueError, KeyError):
                nominal = None
        if nominal is None:
            nominal = _nominal_block(study)
            atomic_write_text(nom_path, json.dumps({"fingerprint": fp, "model_version": mv, "configurations": nominal},
                                                   indent=1, allow_nan=False, default=_json_default) + "\n")
        l_zs = {k: v["l_zs_used"] for k, v in nominal.items()}

        trials = make_trials(study, l_zs, trials_scale)
        order = {c.key: i for i, c in enumerate(study.configurations)}
        known = store.load()
        tasks = []
        for t in trials:
            pid = f"{t.config['key']}-{t.index:05d}"
            if pid in known:
                continue
            c = t.config
            tasks.append({"point_id": pid, "simulator": "cupmech.study.perch:perch_trial", "gripper": t,
                          "phi_s": c["phi_s"], "dv_ys": c["dv_ys"], "dv_zs": c["dv_zs"], "phi_e": 0.0,
                          "seed": stream_seed(study.seed, t.index, "trial") & 0xFFFFFFFF})
        n_reused = len(trials) - len(tasks)
        runner_desc = "none"
        bar = None
        if tasks:
            if progress is None:
                progress = sys.stderr.isatty()
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=len(trials), initial=n_reused, desc=study.name, unit="trial", file=sys.stderr,
                           dynamic_ncols=True)

            def on_result(rec):
                store.put(rec)
                if bar is not None:
                    bar.update(1)

            try:
                with make_runner(scheduler, workers if workers is not None else min(len(tasks), _default_workers())) as runner:
                    runner_desc = runner.describe()
                    runner.run(tasks, on_result)
            finally:
                if bar is not None:
                    bar.close()
        recs = store.load()
        wanted = {f"{t.config['key']}-{t.index:05d}" for t in trials}
        rows = [{**r, "config_order": order.get(r["config"], 10**6)} for pid, r in recs.items() if pid in wanted]
        df = _trials_frame(rows)
        trials_path = store.write_table(df, "trials.parquet")
        run = {"n_simulated": len(tasks), "n_reused": n_reused, "runner": runner_desc,
               "wall_time_s": time.perf_counter() - t0}
        campaign = _campaign(study, df, trials_scale)
        figures = _campaign_plots(campaign, store.out / "plots", plots)
        summary = summarize(study, df, nominal, run, trials_scale, campaign)
        summary["plots"] = [str(p.relative_to(store.out)) for p in figures]
        summary_path = store.out / "summary.json"
        atomic_write_text(summary_path, json.dumps(summary, indent=1, allow_nan=False, default=_json_default) + "\n")
        report_path = write_report(summary, store.out / "report.md")
        return PerchRun(store.out, trials_path, summary_path, report_path, len(df), len(tasks), n_reused,
                        run["wall_time_s"], runner_desc, summary)
    finally:
        store.close()  # releases the directory lock


def _campaign(study: PerchStudy, df, trials_scale: int):
    from cupmech.study.campaign import analyse_campaign

    return analyse_campaign(df, study.configurations, study.calibration_targets, trials_scale)


def _campaign_plots(campaign, folder: Path, plots: bool | None) -> list[Path]:
    """The campaign figures (none when ``plots`` is False, or None and matplotlib is missing)."""
    if plots is False:
        return []
    if plots is None:
        import importlib.util

        if importlib.util.find_spec("matplotlib") is None:
            return []
    from cupmech.study.campaign import write_campaign_plots

    return write_campaign_plots(campaign, folder)


def _default_workers() -> int:
    from cupmech.study.execute import default_workers

    return default_workers()


def _json_default(o):
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(o, float) and not math.isfinite(o):
        return None
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
