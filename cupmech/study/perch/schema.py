"""Perch study files: the TOML schema, and the resolved study and configurations (SI).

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

The disturbance targets and their units are :data:`cupmech.study.perch.disturbances.TARGETS`;
:func:`cupmech.study.perch.parse.parse_perch_study` validates a file against this schema and
resolves it to a :class:`PerchStudy`.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from pydantic import Field, field_validator

from cupmech.errors import CupmechInputError
from cupmech.study.schema import QuantityIn, _no_bool, _Strict

if TYPE_CHECKING:
    from cupmech.study.perch.disturbances import Disturbance

__all__ = ["MOTIONS", "DEFAULT_IMPACT", "Configuration", "PerchStudy"]

DEFAULT_IMPACT = "cupmech.simulate:simulate_impact"
MOTIONS = ("static", "forward", "backward")


# ============================================================================ the file (pydantic)
class _QuantityIn(QuantityIn):
    source: str | None = None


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


# ============================================================================ resolved (SI)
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


# ============================================================================ quantities
def unit_factor(unit: str, si: str, where: str) -> float:
    from cupmech.design.units import UNITS

    if unit not in UNITS or UNITS[unit][0] != si:
        allowed = ", ".join(sorted(u for u, (s, _) in UNITS.items() if s == si))
        raise CupmechInputError(f"{where}: unit {unit!r} is not a unit of {si}; allowed: {allowed}")
    return UNITS[unit][1]


def si_value(q: _QuantityIn, si: str, lo: float, hi: float, where: str) -> float:
    f = unit_factor(q.unit, si, where)
    v = q.value * f
    if not lo - 1e-12 <= v <= hi + 1e-12:
        raise CupmechInputError(f"{where}: {q.value:g} {q.unit} is outside the allowed range "
                                f"[{lo / f:.6g}, {hi / f:.6g}] {q.unit}")
    return v
