"""Perch-study disturbances: the targets, their distributions and the per-trial draws.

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
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

from cupmech.errors import CupmechInputError
from cupmech.study.perch.schema import Configuration, PerchStudy, unit_factor

__all__ = ["TARGETS", "Disturbance", "stream_seed", "draw_disturbances", "nominal_draws"]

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
_SRC_PREFIX = ("assumed", "derived", "literature", "text", "table", "datasheet", "data", "calibration")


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


# ============================================================================ from the study file
_PARAMS = ("mean", "std", "min", "max", "low", "high", "value")
#: parameters each distribution needs
_NEEDS = {"normal": ("mean", "std"), "uniform": ("low", "high"), "fixed": ("value",)}


def disturbance_from_file(name: str, d, where: str) -> Disturbance:
    """The :class:`Disturbance` of the file's table ``d`` (``_DistIn``) for target ``name``, validated."""
    if name not in TARGETS:
        raise CupmechInputError(f"{where}: unknown disturbance target {name!r}; allowed: {', '.join(TARGETS)}")
    si, lo, hi, _ = TARGETS[name]
    f = unit_factor(d.unit, si, f"{where}.unit")
    if not d.source.strip().lower().startswith(_SRC_PREFIX):
        raise CupmechInputError(f"{where}.source: must start with one of {', '.join(_SRC_PREFIX)} "
                                f"(where the magnitude comes from), got {d.source!r}")
    given = _given_params(d, where)
    p = {k: getattr(d, k) * f for k in _PARAMS if k in given}
    _check_ranges(d, p, lo, hi, f, where)
    return Disturbance(name, d.dist, p, d.unit, f, d.source.strip(), d.applies_to)


def _given_params(d, where: str) -> set:
    """The parameters given in ``d``: every one its distribution needs, no other."""
    need = _NEEDS[d.dist]
    allowed = set(need) | ({"min", "max"} if d.dist == "normal" else set())
    given = {k for k in _PARAMS if getattr(d, k) is not None}
    for k in need:
        if k not in given:
            raise CupmechInputError(f"{where}: dist = {d.dist!r} needs {' and '.join(need)} ({k} missing)")
    extra = sorted(given - allowed)
    if extra:
        raise CupmechInputError(f"{where}.{extra[0]}: not a parameter of dist = {d.dist!r} (allowed: {', '.join(sorted(allowed))})")
    return given


def _check_ranges(d, p: dict, lo: float, hi: float, f: float, where: str) -> None:
    """The SI parameters ``p`` lie in the target's range [lo, hi] and form a valid distribution."""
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


def calibrated_disturbances(dists: tuple, path: Path, where: str) -> tuple:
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


# ============================================================================ draws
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
