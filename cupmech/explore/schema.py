"""Explore study files (``studies/explore_*.toml``): design parameters, objectives, methods.

An explore study is a map study (:mod:`cupmech.study.schema`: one gripper design, its surface
condition and the velocity and attitude sweeps that give each design its feasibility rectangle
and attitude window) with these tables more::

    [parameters."md_gripper:wheel.alpha_w"]     # any override key, <stem>:<section>.<key>
    low = 20
    high = 40
    unit = "deg"
    step = 1                                    # optional: values on low + k step (designs then share
                                                # lip laws: a lip parameter's grid bounds the fits)
    source = "Table II: 30 deg; the range Sec. IV-D discusses"

    [campaign]                                  # optional: the campaign whose contact states
    study = "perch_paper.toml"                  # each design re-simulates (run into DIR/campaign)
    # trials = "out/perch/trials.parquet"       #   or the trials table of an earlier run
    gripper = "MD"                              # the trials of this gripper
    max_trials = 200                            # a seeded subsample of them

    [mass]                                      # densities of the gripper's rigid solids (the cups'
    holder_density = { value = 1175, unit = "kg/m^3", source = "..." }   # rubber: the cup file's)
    wheel_density = { value = 1175, unit = "kg/m^3", source = "..." }

    [sensitivity]
    morris_trajectories = 10                    # 0: no screening
    morris_levels = 4
    sobol_top = 3                               # Sobol indices of the 3 largest mu* (0: none)
    sobol_n = 16                                # base samples (power of 2)

    [optimise]
    sampler = "nsga2"                           # or "tpe"
    population = 16
    generations = 8                             # 0: no search
    objectives = ["window_width", "rectangle_area", "campaign_success", "mass"]

    [verify]
    best = 3                                    # front designs re-run with the full model
    max_points = 40                             # of each design's reduced points (seeded subsample)
    paper = true                                # the paper's design with the full model too

A parameter on the cup's ``dimensions.D1`` also moves the lip's free length to reach the new
mouth radius: by ``dD1 / (2 sin(cone_angle))`` from the design file's value (the relation
``geometry/ss_cup.toml`` derives it by, ``(D1/2 - root_radius) / sin(cone_angle)``, taken as an
increment so that the design files' D1 gives their own lip), unless the free length is a
parameter itself.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pydantic import Field, ValidationError, field_validator

from cupmech.errors import CupmechInputError
from cupmech.study.schema import _no_bool, _Strict

__all__ = ["OBJECTIVES", "Parameter", "ExploreStudy", "load_explore_study", "parse_explore_study", "with_designs"]

#: objective name -> (direction, unit, description); the names of [optimise] objectives
OBJECTIVES = {
    "window_width": ("maximize", "deg", "attitude-window width"),
    "window_lower_paper": ("minimize", "deg", "attitude-window lower edge, paper sign"),
    "window_upper_paper": ("maximize", "deg", "attitude-window upper edge, paper sign"),
    "rectangle_dv_ys": ("maximize", "m/s", "feasibility-rectangle width in dV_Ys"),
    "rectangle_dv_zs": ("maximize", "m/s", "feasibility-rectangle width in dV_Zs"),
    "rectangle_area": ("maximize", "m^2/s^2", "feasibility-rectangle area"),
    "campaign_success": ("maximize", "1", "predicted success share at the campaign's contact states"),
    "mass": ("minimize", "g", "gripper mass from its solids"),
}
_EXPLORE_KEYS = ("parameters", "campaign", "mass", "sensitivity", "optimise", "verify")


class ParameterIn(_Strict):
    low: float = Field(allow_inf_nan=False)
    high: float = Field(allow_inf_nan=False)
    unit: str
    step: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    source: str = Field(min_length=1)
    note: str | None = None

    _b = field_validator("low", "high", "step", mode="before")(_no_bool)


class DensityIn(_Strict):
    value: float = Field(gt=100, le=25000, allow_inf_nan=False)
    unit: Literal["kg/m^3"]
    source: str = Field(min_length=1)
    note: str | None = None


class CampaignIn(_Strict):
    study: str | None = None
    trials: str | None = None
    gripper: str = "MD"
    max_trials: int = Field(default=200, ge=1, le=100000)


class MassIn(_Strict):
    holder_density: DensityIn
    wheel_density: DensityIn
    sections: int = Field(default=64, ge=8, le=1024)


class SensitivityIn(_Strict):
    morris_trajectories: int = Field(default=0, ge=0, le=1000)
    morris_levels: int = Field(default=4, ge=2, le=16)
    sobol_top: int = Field(default=0, ge=0, le=20)
    sobol_n: int = Field(default=8, ge=1, le=4096)


class OptimiseIn(_Strict):
    sampler: Literal["nsga2", "tpe"] = "nsga2"
    population: int = Field(default=16, ge=2, le=1000)
    generations: int = Field(default=0, ge=0, le=1000)
    #: default: window_width, rectangle_area, mass, and campaign_success with a [campaign]
    objectives: list[str] | None = Field(default=None, min_length=1)


class VerifyIn(_Strict):
    best: int = Field(default=0, ge=0, le=100)
    max_points: int = Field(default=40, ge=1, le=100000)
    paper: bool = True


class ExploreIn(_Strict):
    parameters: dict[str, ParameterIn] = Field(min_length=1)
    campaign: CampaignIn = Field(default_factory=CampaignIn)
    mass: MassIn
    sensitivity: SensitivityIn = Field(default_factory=SensitivityIn)
    optimise: OptimiseIn = Field(default_factory=OptimiseIn)
    verify: VerifyIn = Field(default_factory=VerifyIn)


@dataclass(frozen=True)
class Parameter:
    """A design parameter: override key, bounds [SI], the file's unit and the source."""

    key: str
    low: float
    high: float
    unit: str
    factor: float
    source: str
    base: float           # the design files' value [SI]
    step: float | None = None   # the values' spacing [SI] (None: continuous)

    def snap(self, v: float) -> float:
        """``v`` [SI] on the parameter's grid ``low + k step`` (unchanged without a step)."""
        if not self.step:
            return float(v)
        return min(max(self.low + round((float(v) - self.low) / self.step) * self.step, self.low), self.high)

    @property
    def short(self) -> str:
        return self.key.rpartition(".")[2]

    def display(self, v: float) -> float:
        """``v`` [SI] in the file's unit."""
        return v / self.factor


@dataclass(frozen=True)
class ExploreStudy:
    """A resolved explore study (:func:`load_explore_study`)."""

    name: str
    path: str
    seed: int
    base: object                          # the map Study of one design's evaluation
    parameters: tuple[Parameter, ...]
    campaign: CampaignIn
    mass: MassIn
    sensitivity: SensitivityIn
    optimise: OptimiseIn
    verify: VerifyIn
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(p.key for p in self.parameters)

    def snap(self, params: dict[str, float]) -> dict[str, float]:
        """A design with every parameter on its grid (:meth:`Parameter.snap`)."""
        ps = {p.key: p for p in self.parameters}
        return {k: ps[k].snap(v) if k in ps else float(v) for k, v in params.items()}

    def base_design(self) -> dict[str, float]:
        """The design files' values of the parameters [SI] (the paper's design)."""
        return {p.key: p.base for p in self.parameters}

    def overrides(self, params: dict[str, float]) -> dict[str, float]:
        """All overrides of a design: the study's fixed ones, ``params`` and derived values."""
        out = {**self.base.overrides, **{k: float(v) for k, v in params.items()}}
        gripper = self.base.designs[0]
        cstem = _cup_stem(self.base)
        d1 = f"{cstem}:dimensions.D1"
        fl = f"{cstem}:lip.free_length"
        if d1 in params and fl not in params:
            cup = self.base.design_state[gripper.stem]["cup"]
            a0 = out.get(f"{cstem}:lip.cone_angle", cup["lip"]["cone_angle"])
            # the mouth radius moves by dD1 / 2 along the cone: the free length by dD1 / (2 sin(cone))
            out[fl] = cup["lip"]["free_length"] + 0.5 * (out[d1] - cup["dimensions"]["D1"]) / math.sin(a0)
        return out

    def fingerprint(self) -> str:
        """SHA-256 over the evaluation study's fingerprint and the explore tables."""
        import hashlib
        import json

        h = hashlib.sha256(self.base.fingerprint().encode())
        h.update(json.dumps({k: self.raw.get(k) for k in _EXPLORE_KEYS}, sort_keys=True, default=repr).encode())
        return h.hexdigest()


def _cup_stem(study) -> str:
    from cupmech.design import load_gripper

    return Path(load_gripper(study.designs[0].path).cup.path).stem


def _base_value(study, key: str) -> float:
    from cupmech.design import load_gripper
    from cupmech.simulate.impact import load_impact_designs

    aux = {k: study.aux_files.get(k) for k in ("quadrotor", "pneumatics", "surface", "model")}
    d = load_impact_designs(load_gripper(study.designs[0].path), overrides=None, **aux)
    stem, _, fld = key.partition(":")
    g = d["gripper"]
    obj = {Path(g.path).stem: g, Path(g.cup.path).stem: g.cup}.get(stem)
    if obj is None:
        obj = next(v for v in (d["quad"], d["pneumatics"], d["surface"], d["model"]) if Path(v.path).stem == stem)
    for part in fld.split("."):
        obj = getattr(obj, part)
    return float(obj)


def _bounds(raw: dict, keys, ps, path, which: str):
    """Convert the ``which`` bound of every parameter to SI by parsing the study with that
    bound as a one-value design axis (the map study's own checks of keys, units and ranges)."""
    from cupmech.study.schema import parse_study

    r = {k: v for k, v in raw.items() if k not in _EXPLORE_KEYS}
    r["design_axes"] = {k: {"values": [getattr(ps[k], which)], "unit": ps[k].unit} for k in keys}
    st = parse_study(r, path)
    return {a.name: (a.values[0], a.factor) for a in st.design_axes}


def parse_explore_study(raw: dict, path: str | Path = "<explore study>") -> ExploreStudy:
    """Validate and resolve an explore study (see the module docstring).

    Raises
    ------
    CupmechInputError
        One line naming the file, the field and the allowed range.
    """
    from cupmech.study.schema import format_validation, parse_study

    path = Path(path)
    where = str(path)
    try:
        ex = ExploreIn.model_validate({k: raw[k] for k in _EXPLORE_KEYS if k in raw})
    except ValidationError as exc:
        raise CupmechInputError(format_validation(exc, where)) from None
    if "design_axes" in raw:
        raise CupmechInputError(f"{where}: design_axes: an explore study varies its [parameters]; remove design_axes")
    base = parse_study({k: v for k, v in raw.items() if k not in _EXPLORE_KEYS}, path)
    if len(base.designs) != 1:
        raise CupmechInputError(f"{where}: designs: an explore study explores one gripper design, got {len(base.designs)}")
    if len(base.conditions) != 1:
        raise CupmechInputError(f"{where}: conditions: an explore study evaluates its designs at one condition, "
                                f"got {len(base.conditions)}")
    for k, p in ex.parameters.items():
        if not p.low < p.high:
            raise CupmechInputError(f"{where}: parameters.{k}: need low < high, got low={p.low}, high={p.high}")
        if k in base.overrides:
            raise CupmechInputError(f"{where}: parameters.{k}: also in [overrides]; give it in one place")
    keys = list(ex.parameters)
    lows = _bounds(raw, keys, ex.parameters, path, "low")
    highs = _bounds(raw, keys, ex.parameters, path, "high")
    for k, p in ex.parameters.items():
        if p.step is not None:
            n = (p.high - p.low) / p.step
            if abs(n - round(n)) > 1e-9 * max(1.0, n):
                raise CupmechInputError(f"{where}: parameters.{k}.step: must divide high - low = {p.high - p.low:g} "
                                        f"{p.unit}, got {p.step:g}")
    params = tuple(Parameter(k, lows[k][0], highs[k][0], ex.parameters[k].unit, lows[k][1], ex.parameters[k].source,
                             _base_value(base, k), ex.parameters[k].step * lows[k][1] if ex.parameters[k].step else None)
                   for k in keys)
    if ex.optimise.objectives is None:
        objs = ["window_width", "rectangle_area"] + (["campaign_success"] if (ex.campaign.study or ex.campaign.trials)
                                                     else []) + ["mass"]
        ex = ex.model_copy(update={"optimise": ex.optimise.model_copy(update={"objectives": objs})})
    for o in ex.optimise.objectives:
        if o not in OBJECTIVES:
            raise CupmechInputError(f"{where}: optimise.objectives: unknown objective {o!r}; allowed: {', '.join(OBJECTIVES)}")
    if "campaign_success" in ex.optimise.objectives and not (ex.campaign.study or ex.campaign.trials):
        raise CupmechInputError(f"{where}: optimise.objectives: campaign_success needs [campaign] study or trials")
    if ex.campaign.study and ex.campaign.trials:
        raise CupmechInputError(f"{where}: campaign: give study or trials, not both")
    n = ex.sensitivity.sobol_n
    if n & (n - 1):
        raise CupmechInputError(f"{where}: sensitivity.sobol_n: must be a power of 2, got {n}")
    if ex.sensitivity.sobol_top > len(params):
        raise CupmechInputError(f"{where}: sensitivity.sobol_top: at most the {len(params)} parameters, "
                                f"got {ex.sensitivity.sobol_top}")
    camp = ex.campaign
    for k in ("study", "trials"):
        ref = getattr(camp, k)
        if ref:
            p = Path(ref)
            if not p.is_absolute():
                cands = [path.parent / p, Path(__file__).resolve().parents[2] / "studies" / p, p.resolve()]
                p = next((c for c in cands if c.is_file()), p)
            if not p.is_file():
                raise CupmechInputError(f"{where}: campaign.{k}: file {ref!r} not found")
            camp = camp.model_copy(update={k: str(p.resolve())})
    return ExploreStudy(base.name, str(path), base.seed, base, params, camp, ex.mass, ex.sensitivity, ex.optimise,
                        ex.verify, raw)


def load_explore_study(path: str | Path) -> ExploreStudy:
    """Read, validate and resolve an explore study file (a bare name is looked up in ``studies/``)."""
    from cupmech.study.schema import read_study_file

    p, raw = read_study_file(path, "explore study file")
    return parse_explore_study(raw, p)


def with_designs(study: ExploreStudy, designs: list[tuple[str, dict]], fidelity: str | None = None):
    """The evaluation's map Study with one design variant per ``(key, params)``."""
    from cupmech.study.schema import DesignVariant

    d0 = study.base.designs[0]
    variants = tuple(DesignVariant(key, d0.name, d0.path, d0.stem, study.overrides(p), dict(p)) for key, p in designs)
    return dataclasses.replace(study.base, designs=variants, fidelity=fidelity or study.base.fidelity, design_axes=())
