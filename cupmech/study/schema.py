"""Study files (``studies/*.toml``): validated, resolved to SI.

A study names the gripper designs, the surface conditions, the sweeps over the impact inputs
(ΔV_Zs, ΔV_Ys, φ_e) and, optionally, design-parameter axes (design variants). Quantities are
written ``{ value = 70, unit = "deg" }`` as in the design files (units of
:data:`cupmech.design.units.UNITS`); everything is converted to SI here.

Format
------
::

    name = "velocity_70deg_static"          # required, [A-Za-z0-9_.-]
    description = "..."                     # optional, free text
    seed = 20240                            # study seed, integer in [0, 2**32 - 1]
    fidelity = "reduced"                    # "reduced" (default) or "full"
    designs = ["md_gripper", "conv_cups"]   # gripper design files: relative to the study file or geometry/
    # optional: simulator = "module:function" | "path/to/file.py:function" (default cupmech.simulate:simulate_impact)
    # optional: quadrotor / pneumatics / surface / model = "<design file>" (default: geometry/ defaults)

    [overrides]                             # optional fixed parameter overrides for every simulation
    "ss_cup:trigger.gap_threshold" = { value = 0.15, unit = "mm" }

    [design_axes."md_gripper:wheel.alpha_w"]    # optional design-parameter axes: outer product of
    values = [20, 25, 30, 35]                   # their values gives design variants
    unit = "deg"

    [[conditions]]                          # one or more surface conditions
    phi_s = { value = 70, unit = "deg" }    # inclination, [0, 180] deg
    surface_speed = { value = 0, unit = "m/s" }  # optional, default 0, [-10, 10] m/s
    l_zs = { value = 0.25, unit = "m" }     # terminal offset for the planner, [0, 5] m
    surface_y = { value = 0, unit = "m" }   # optional surface position at rendezvous (default 0)
    surface_z = { value = 0, unit = "m" }
    label = "70deg"                         # optional key in summary.json (default "70deg",
                                            # "70deg_+0.93mps" when the surface moves)
    designs = ["md_gripper"]                # optional: only these designs of the study

    [[sweeps]]                              # one or more sweeps of the impact inputs
    name = "velocity"
    sampling = "adaptive"                   # "grid" (dense, default) or "adaptive"
    coarse = 4                              # adaptive: initial lattice stride, power of 2 in [2, 64]
    [sweeps.axes.dv_zs]                     # axes: dv_zs, dv_ys, phi_e; values = [...] or start/stop/num
    start = -1.6
    stop = 0.0
    num = 17
    unit = "m/s"
    [sweeps.axes.dv_ys]
    values = [-0.4, 0.0, 0.4]
    unit = "m/s"
    [sweeps.fixed]                          # the inputs that are not axes (phi_e defaults to 0)
    phi_e = { value = 0, unit = "deg" }

    [outputs]                               # optional
    plots = true                            # PNG + SVG plots in DIR/plots
    netcdf = false                          # DIR/maps/*.nc grids (needs xarray)

Override keys are ``"<design file stem>:<section>.<key>"`` (:mod:`cupmech.design.overrides`);
the stem must be the gripper's file, its cup file, or one of the quadrotor / pneumatics /
surface / model files of the study. The value's unit must be a unit of the field's SI unit.

Bad input raises :class:`~cupmech.errors.CupmechInputError` with one line naming the file, the
field and the allowed range.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from cupmech.errors import CupmechInputError

__all__ = [
    "INPUTS", "SWEEP_AXES", "DEFAULT_SIMULATOR",
    "StudyFile", "Axis", "Sweep", "Condition", "DesignVariant", "Study",
    "load_study", "parse_study", "read_study_file",
]

#: default simulator of a study: ``module:function``
DEFAULT_SIMULATOR = "cupmech.simulate:simulate_impact"

#: input name -> (SI unit, lower bound, upper bound, description); bounds in SI
INPUTS: dict[str, tuple[str, float, float, str]] = {
    "phi_s": ("rad", 0.0, math.pi, "surface inclination"),
    "surface_speed": ("m/s", -10.0, 10.0, "surface speed along global Y"),
    "dv_ys": ("m/s", -10.0, 10.0, "tangential relative impact velocity"),
    "dv_zs": ("m/s", -10.0, 10.0, "normal relative impact velocity"),
    "phi_e": ("rad", -math.pi / 2, math.pi / 2, "attitude error at impact"),
    "l_zs": ("m", 0.0, 5.0, "terminal offset along Z_s"),
    "surface_y": ("m", -1e4, 1e4, "surface position Y at rendezvous"),
    "surface_z": ("m", -1e4, 1e4, "surface position Z at rendezvous"),
}
#: inputs a sweep may vary, in the order of the grid axes
SWEEP_AXES = ("dv_zs", "dv_ys", "phi_e")
_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
_MAX_NUM = 4097


# ----------------------------------------------------------------------------- raw file models
class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _no_bool(v):
    if isinstance(v, bool):
        raise ValueError("expected a number, got a boolean")
    return v


class QuantityIn(_Strict):
    """``{ value = ..., unit = "..." }`` as written in the file."""

    value: float = Field(allow_inf_nan=False)
    unit: str
    note: str | None = None

    _b = field_validator("value", mode="before")(_no_bool)


class AxisIn(_Strict):
    """An axis: explicit ``values`` or ``start``/``stop``/``num`` (inclusive linspace)."""

    unit: str
    values: list[float] | None = Field(default=None, min_length=1, max_length=_MAX_NUM)
    start: float | None = Field(default=None, allow_inf_nan=False)
    stop: float | None = Field(default=None, allow_inf_nan=False)
    num: int | None = Field(default=None, ge=1, le=_MAX_NUM)

    _b = field_validator("start", "stop", "num", mode="before")(_no_bool)

    @field_validator("values", mode="before")
    @classmethod
    def _values_numbers(cls, v):
        if isinstance(v, list):
            for x in v:
                _no_bool(x)
                if isinstance(x, (int, float)) and not math.isfinite(float(x)):
                    raise ValueError("values must be finite numbers")
        return v


class ConditionIn(_Strict):
    phi_s: QuantityIn
    l_zs: QuantityIn
    surface_speed: QuantityIn | None = None
    surface_y: QuantityIn | None = None
    surface_z: QuantityIn | None = None
    label: str | None = None
    designs: list[str] | None = Field(default=None, min_length=1)


class SweepIn(_Strict):
    name: str
    sampling: Literal["grid", "adaptive"] = "grid"
    coarse: int = Field(default=4, ge=2, le=64)
    axes: dict[str, AxisIn] = Field(min_length=1)
    fixed: dict[str, QuantityIn] = Field(default_factory=dict)


class OutputsIn(_Strict):
    plots: bool = True
    netcdf: bool = False


class StudyFile(_Strict):
    """The raw study file (user units), validated for structure and types."""

    name: str
    description: str = ""
    seed: int = Field(ge=0, le=2**32 - 1)
    fidelity: Literal["reduced", "full"] = "reduced"
    designs: list[str] = Field(min_length=1)
    simulator: str | None = None
    quadrotor: str | None = None
    pneumatics: str | None = None
    surface: str | None = None
    model: str | None = None
    overrides: dict[str, QuantityIn] = Field(default_factory=dict)
    design_axes: dict[str, AxisIn] = Field(default_factory=dict)
    conditions: list[ConditionIn] = Field(min_length=1)
    sweeps: list[SweepIn] = Field(min_length=1)
    outputs: OutputsIn = Field(default_factory=OutputsIn)

    _b = field_validator("seed", mode="before")(_no_bool)


# ----------------------------------------------------------------------------- resolved study
@dataclass(frozen=True)
class Axis:
    """A resolved sweep or design axis.

    Attributes
    ----------
    name : str
        Input name (``dv_zs``, ``dv_ys``, ``phi_e``) or override key.
    values : tuple of float
        Strictly increasing values in SI.
    unit : str
        The unit written in the study file (for display).
    factor : float
        ``SI value = file value * factor``.
    """

    name: str
    values: tuple[float, ...]
    unit: str
    factor: float

    @property
    def n(self) -> int:
        return len(self.values)

    def display(self, v: float) -> str:
        """``v`` [SI] in the file's unit, e.g. ``"30deg"``."""
        return f"{v / self.factor:.6g}{'' if self.unit == '1' else self.unit}"


@dataclass(frozen=True)
class Sweep:
    """A resolved sweep: grid axes (subset of :data:`SWEEP_AXES`, in that order) and fixed inputs."""

    name: str
    sampling: str
    coarse: int
    axes: tuple[Axis, ...]
    fixed: dict[str, float]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.n for a in self.axes)

    @property
    def axis_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def varies_velocity(self) -> bool:
        """Whether the sweep maps impact velocities (its rows feed the feasibility rectangle)."""
        return any(a in ("dv_zs", "dv_ys") for a in self.axis_names)

    @property
    def varies_attitude(self) -> bool:
        """Whether the sweep varies φ_e (its rows feed the attitude window)."""
        return "phi_e" in self.axis_names

    def inputs(self, idx: tuple[int, ...]) -> dict[str, float]:
        """SI inputs ``dv_zs, dv_ys, phi_e`` of grid point ``idx``."""
        out = dict(self.fixed)
        for a, i in zip(self.axes, idx):
            out[a.name] = a.values[i]
        return out


@dataclass(frozen=True)
class Condition:
    """A resolved surface condition (SI)."""

    key: str
    phi_s: float
    surface_speed: float
    l_zs: float
    surface_y: float
    surface_z: float
    designs: tuple[str, ...] | None  # design file stems, None = all

    @property
    def surface(self) -> tuple[float, float, float, float]:
        """Surface state ``(y, z, vy, vz)`` at rendezvous [m, m, m/s, m/s] (moves along Y)."""
        return (self.surface_y, self.surface_z, self.surface_speed, 0.0)

    def to_dict(self) -> dict:
        """Key (also as ``label``), inclination [rad and deg], speed, l_zs, surface state (SI)."""
        return {"key": self.key, "label": self.key, "phi_s": self.phi_s, "phi_s_deg": math.degrees(self.phi_s), "surface_speed": self.surface_speed,
                "l_zs": self.l_zs, "surface": dict(zip(("y", "z", "vy", "vz"), self.surface))}


@dataclass(frozen=True)
class DesignVariant:
    """A gripper design with the override values of one design variant.

    Attributes
    ----------
    key : str
        Unique name in summary.json / points.parquet, e.g. ``"MD-Gripper"`` or
        ``"MD-Gripper [alpha_w=25deg]"``.
    name : str
        The design's own ``name``.
    path : str
        Resolved gripper design file.
    stem : str
        Its file stem (used by :attr:`Condition.designs`).
    overrides : dict
        All overrides of this variant (study ``[overrides]`` + design axes) [SI].
    variant : dict
        The design-axis values of this variant only [SI].
    """

    key: str
    name: str
    path: str
    stem: str
    overrides: dict[str, float]
    variant: dict[str, float]


@dataclass(frozen=True)
class Study:
    """A resolved study (SI values, resolved paths). Build with :func:`load_study`."""

    name: str
    description: str
    path: str
    seed: int
    fidelity: str
    simulator: str
    designs: tuple[DesignVariant, ...]
    conditions: tuple[Condition, ...]
    sweeps: tuple[Sweep, ...]
    design_axes: tuple[Axis, ...]
    overrides: dict[str, float]
    aux_files: dict[str, str | None]  # quadrotor / pneumatics / surface / model (None = default)
    plots: bool = True
    netcdf: bool = False
    input_files: tuple[str, ...] = field(default=())  # files hashed as bytes (a file simulator)
    design_state: dict = field(default_factory=dict)  # file stem -> loaded design values (SI)

    def cases(self):
        """``(design, condition)`` pairs of the study, in order."""
        for d in self.designs:
            for c in self.conditions:
                if c.designs is None or d.stem in c.designs:
                    yield d, c

    def definition(self) -> dict:
        """Everything that determines the results (JSON-safe, SI), for the fingerprint."""
        return {
            "seed": self.seed, "fidelity": self.fidelity, "simulator": self.simulator,
            "designs": [{"key": d.key, "path": Path(d.path).name, "overrides": d.overrides} for d in self.designs],
            "conditions": [c.__dict__ | {"designs": list(c.designs) if c.designs else None} for c in self.conditions],
            "sweeps": [{"name": s.name, "sampling": s.sampling, "coarse": s.coarse,
                        "axes": {a.name: list(a.values) for a in s.axes}, "fixed": s.fixed} for s in self.sweeps],
            "aux_files": {k: (Path(v).name if v else None) for k, v in self.aux_files.items()},
        }

    def fingerprint(self) -> str:
        """SHA-256 over :meth:`definition`, the loaded design values and a file simulator's source.

        The design values are those the simulator will see: every design file the study uses,
        loaded with the calibration in force (``data/calibration.toml`` or
        ``$CUPMECH_CALIBRATION``), so editing a value or recalibrating changes the fingerprint
        while editing a comment does not.
        """
        h = hashlib.sha256()
        h.update(json.dumps(self.definition(), sort_keys=True, default=repr).encode())
        h.update(json.dumps(self.design_state, sort_keys=True, default=repr).encode())
        for p in self.input_files:
            pp = Path(p)
            h.update(pp.name.encode())
            h.update(pp.read_bytes() if pp.is_file() else b"<absent>")
        return h.hexdigest()


# ----------------------------------------------------------------------------- loading
def format_validation(exc: ValidationError, where: str) -> str:
    """The first pydantic error as one line: ``<where>: <loc>: <message> (got ...)``."""
    err = exc.errors()[0]
    parts: list[str] = []
    for x in err["loc"]:
        if isinstance(x, int):
            parts[-1:] = [f"{parts[-1]}[{x}]"] if parts else [f"[{x}]"]
        else:
            parts.append(str(x))
    loc = ".".join(parts) or "(top level)"
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        return f"{where}: {loc}: unknown key"
    if kind == "missing":
        return f"{where}: {loc}: required field is missing"
    msg = err["msg"].removeprefix("Value error, ")
    got = err.get("input")
    got_s = f" (got {got!r})" if not isinstance(got, (dict, list)) else ""
    return f"{where}: {loc}: {msg}{got_s}"


def _to_si(q_value: float, unit: str, si: str, where: str) -> tuple[float, float]:
    from cupmech.design.units import UNITS

    allowed = ", ".join(sorted(u for u, (s, _) in UNITS.items() if s == si))
    if unit not in UNITS or UNITS[unit][0] != si:
        raise CupmechInputError(f"{where}: unit {unit!r} is not a unit of {si}; allowed: {allowed}")
    f = UNITS[unit][1]
    return float(q_value) * f, f


def _check_range(v_si: float, name: str, unit: str, factor: float, where: str) -> None:
    si, lo, hi, _ = INPUTS[name]
    if not (lo - 1e-12 <= v_si <= hi + 1e-12):
        raise CupmechInputError(
            f"{where}: {v_si / factor:.6g} {unit} is outside the allowed range "
            f"[{lo / factor:.6g}, {hi / factor:.6g}] {unit}")


def _quantity(q: QuantityIn, name: str, where: str) -> float:
    v, f = _to_si(q.value, q.unit, INPUTS[name][0], where)
    _check_range(v, name, q.unit, f, where)
    return v


def _axis_values(ax: AxisIn, where: str) -> list[float]:
    if ax.values is not None:
        if any(x is not None for x in (ax.start, ax.stop, ax.num)):
            raise CupmechInputError(f"{where}: give either values or start/stop/num, not both")
        vals = [float(x) for x in ax.values]
    else:
        if ax.start is None or ax.stop is None or ax.num is None:
            raise CupmechInputError(f"{where}: give values = [...] or all of start, stop, num (num in [1, {_MAX_NUM}])")
        if ax.num == 1:
            if ax.start != ax.stop:
                raise CupmechInputError(f"{where}: num = 1 needs start == stop")
            vals = [float(ax.start)]
        else:
            import numpy as np

            vals = [float(x) for x in np.linspace(ax.start, ax.stop, ax.num)]
    if any(b <= a for a, b in zip(vals, vals[1:])):
        raise CupmechInputError(f"{where}: values must be strictly increasing (got {vals[:6]}{'...' if len(vals) > 6 else ''})")
    return vals


def find_design_file(ref: str, base: Path, where: str) -> Path:
    """A design file named in a study: as given, next to the study file, or in geometry/ (".toml" optional)."""
    from cupmech.design import geometry_dir

    cands = []
    for root in (base, geometry_dir()):
        cands += [root / ref, root / f"{ref}.toml"]
    p = Path(ref)
    if p.is_absolute():
        cands = [p, p.with_name(p.name + ".toml")] + cands
    for c in cands:
        if c.is_file():
            return c.resolve()
    raise CupmechInputError(f"{where}: design file {ref!r} not found (looked next to the study file and in {geometry_dir()})")


def _field_unit(model_cls, dotted: list[str]) -> tuple[str | None, bool]:
    """SI unit of a design-model field (``None`` if unknown) and whether the field exists."""
    import typing

    from pydantic import BaseModel as _BM

    cls = model_cls
    info = None
    for name in dotted:
        fields = getattr(cls, "model_fields", None)
        if not fields or name not in fields:
            return None, False
        info = fields[name]
        cls = None
        stack = [info.annotation]
        while stack:
            a = stack.pop()
            if isinstance(a, type) and issubclass(a, _BM):
                cls = a
                break
            stack.extend(typing.get_args(a))
    if cls is not None:  # a section, not a quantity
        return None, False
    extra = info.json_schema_extra
    if isinstance(extra, dict) and "unit" in extra:
        return extra["unit"], True
    for a in typing.get_args(info.annotation):
        for m in getattr(a, "__metadata__", ()):
            e = getattr(m, "json_schema_extra", None)
            if isinstance(e, dict) and "unit" in e:
                return e["unit"], True
    return "1", True


class _Targets:
    """Design objects a study's override keys may address, by file stem."""

    def __init__(self, gripper, aux: dict[str, Path]):
        from cupmech.design import (
            load_model_params, load_pneumatics, load_quadrotor, load_surface,
        )

        self.gripper = gripper
        self.gstem = Path(gripper.path).stem
        self.cstem = Path(gripper.cup.path).stem
        self._aux_loaders = {"quadrotor": load_quadrotor, "pneumatics": load_pneumatics,
                             "surface": load_surface, "model": load_model_params}
        self.aux = aux

    def stems(self) -> list[str]:
        return [self.gstem, self.cstem] + [p.stem for p in self.aux.values()]

    def check(self, overrides: dict[str, float], where: str) -> None:
        from cupmech.design.overrides import override

        on_gripper: dict[str, float] = {}
        on_aux: dict[str, dict[str, float]] = {}
        for key, v in overrides.items():
            stem, _, fld = key.partition(":")
            if stem == self.gstem:
                on_gripper[fld] = v
            elif stem == self.cstem:
                on_gripper[f"cup.{fld}"] = v
            else:
                kind = next(k for k, p in self.aux.items() if p.stem == stem)
                on_aux.setdefault(kind, {})[fld] = v
        try:
            override(self.gripper, on_gripper)
            for kind, upd in on_aux.items():
                override(self._aux_loaders[kind](self.aux[kind]), upd)
        except CupmechInputError as exc:
            raise CupmechInputError(f"{where}: {exc} (values in SI units)") from None


def _override_value(key: str, q_value: float, unit: str, targets: _Targets, where: str) -> tuple[float, float]:
    """Convert one override value to SI after checking that ``key`` addresses a field."""
    from cupmech.design.overrides import split_key

    try:
        stem, fld = split_key(key)
    except CupmechInputError as exc:
        raise CupmechInputError(f"{where}: {exc}") from None
    if stem not in targets.stems():
        raise CupmechInputError(
            f"{where}: override {key!r} addresses file stem {stem!r}, which design "
            f"{targets.gripper.name!r} does not use; allowed stems: {', '.join(targets.stems())}")
    if stem == targets.gstem:
        model_cls, path = type(targets.gripper), fld
    elif stem == targets.cstem:
        model_cls, path = type(targets.gripper.cup), fld
    else:
        kind = next(k for k, p in targets.aux.items() if p.stem == stem)
        model_cls = type(targets._aux_loaders[kind](targets.aux[kind]))
        path = fld
    si, exists = _field_unit(model_cls, path)
    if not exists:
        raise CupmechInputError(f"{where}: override {key!r}: no numeric field {fld!r} in the {stem!r} design")
    return _to_si(q_value, unit, si, where)


#: the auxiliary design files of a study and their defaults in geometry/
AUX_DESIGNS = {"quadrotor": "quadrotor.toml", "pneumatics": "pneumatics.toml",
               "surface": "surface_glass.toml", "model": "model.toml"}


def resolve_aux_designs(sf, base: Path, where: str) -> tuple[dict, dict]:
    """Paths of the quadrotor/pneumatics/surface/model files a study names (else geometry/ defaults),
    and which of them were given explicitly ({kind: path or None})."""
    from cupmech.design import geometry_dir

    aux: dict[str, Path] = {}
    given: dict[str, str | None] = {}
    for kind, default in AUX_DESIGNS.items():
        ref = getattr(sf, kind)
        aux[kind] = find_design_file(ref, base, f"{where}: {kind}") if ref else (geometry_dir() / default).resolve()
        given[kind] = str(aux[kind]) if ref else None
    return aux, given


def resolve_callable_spec(spec: str, base: Path, where: str) -> str:
    """Check a ``"module:function"`` / ``"file.py:function"`` spec; a relative file is resolved
    against ``base`` (the study file's folder) and returned absolute."""
    mod, sep, fn = spec.rpartition(":")
    if not sep or not mod or not fn.isidentifier():
        raise CupmechInputError(f"{where}: expected 'module:function' or 'file.py:function', got {spec!r}")
    if mod.endswith(".py"):
        p = Path(mod)
        if not p.is_absolute():
            p = (base / p) if (base / p).is_file() else p.resolve()
        if not p.is_file():
            raise CupmechInputError(f"{where}: file {mod!r} not found")
        return f"{p.resolve()}:{fn}"
    return spec


def parse_study(raw: dict, path: str | Path = "<study>") -> Study:
    """Validate and resolve a study from its parsed TOML ``raw`` (see the module docstring).

    Parameters
    ----------
    raw : dict
        The parsed TOML document.
    path : str or pathlib.Path
        The study file (for messages and for resolving relative design paths).

    Returns
    -------
    Study

    Raises
    ------
    CupmechInputError
        One line naming the file, the field and the allowed range.
    """
    from cupmech.design import geometry_dir, load_gripper
    from cupmech.design.models import GripperDesign

    path = Path(path)
    where = str(path)
    try:
        sf = StudyFile.model_validate(raw)
    except ValidationError as exc:
        raise CupmechInputError(format_validation(exc, where)) from None
    if not _NAME_RE.match(sf.name):
        raise CupmechInputError(f"{where}: name: {sf.name!r} must use only letters, digits, '_', '.', '-'")
    base = path.parent

    simulator = resolve_callable_spec(sf.simulator or DEFAULT_SIMULATOR, base, f"{where}: simulator")

    aux, aux_given = resolve_aux_designs(sf, base, where)
    if len({p.stem for p in aux.values()}) < len(aux):
        raise CupmechInputError(f"{where}: quadrotor/pneumatics/surface/model files must have distinct file stems")

    grippers = []
    for i, ref in enumerate(sf.designs):
        w = f"{where}: designs[{i}]"
        p = find_design_file(ref, base, w)
        try:
            g = load_gripper(p)
        except CupmechInputError as exc:
            raise CupmechInputError(f"{w}: {exc}") from None
        if not isinstance(g, GripperDesign):  # pragma: no cover - load_gripper guarantees it
            raise CupmechInputError(f"{w}: {p} is not a gripper design")
        grippers.append(g)
    stems = [Path(g.path).stem for g in grippers]
    if len(set(stems)) != len(stems):
        raise CupmechInputError(f"{where}: designs: each design file may appear once (file stems {stems})")
    if len({g.name for g in grippers}) != len(grippers):
        raise CupmechInputError(f"{where}: designs: the designs' names must differ (got {[g.name for g in grippers]})")
    targets = [_Targets(g, aux) for g in grippers]

    # fixed overrides and design axes (converted with the first design's field units)
    fixed_ovr: dict[str, float] = {}
    for key, q in sf.overrides.items():
        w = f"{where}: overrides.{key}"
        vals = [_override_value(key, q.value, q.unit, t, w)[0] for t in targets]
        fixed_ovr[key] = vals[0]
    design_axes: list[Axis] = []
    for key, ax in sf.design_axes.items():
        w = f"{where}: design_axes.{key}"
        if key in fixed_ovr:
            raise CupmechInputError(f"{w}: {key!r} is also in [overrides]; give it in one place")
        vals = _axis_values(ax, w)
        f = None
        for t in targets:
            _, f = _override_value(key, vals[0], ax.unit, t, w)
        design_axes.append(Axis(key, tuple(v * f for v in vals), ax.unit, f))

    short = {}
    for a in design_axes:
        s = a.name.rpartition(".")[2]
        short[a.name] = s if sum(b.name.rpartition(".")[2] == s for b in design_axes) == 1 else a.name
    variants: list[DesignVariant] = []
    for g, t, stem in zip(grippers, targets, stems):
        combos = itertools.product(*[a.values for a in design_axes]) if design_axes else [()]
        for combo in combos:
            var = {a.name: v for a, v in zip(design_axes, combo)}
            ovr = {**fixed_ovr, **var}
            t.check(ovr, f"{where}: design {g.name!r}")
            label = ", ".join(f"{short[a.name]}={a.display(v)}" for a, v in zip(design_axes, combo))
            key = f"{g.name} [{label}]" if label else g.name
            variants.append(DesignVariant(key, g.name, str(Path(g.path).resolve()), stem, ovr, var))

    conditions: list[Condition] = []
    for i, c in enumerate(sf.conditions):
        w = f"{where}: conditions[{i}]"
        phi_s = _quantity(c.phi_s, "phi_s", f"{w}.phi_s")
        vals = {"surface_speed": 0.0, "surface_y": 0.0, "surface_z": 0.0}
        for k in vals:
            q = getattr(c, k)
            if q is not None:
                vals[k] = _quantity(q, k, f"{w}.{k}")
        l_zs = _quantity(c.l_zs, "l_zs", f"{w}.l_zs")
        if c.label is not None:
            if not _NAME_RE.match(c.label):
                raise CupmechInputError(f"{w}.label: {c.label!r} must use only letters, digits, '_', '.', '-'")
            key = c.label
        else:
            key = f"{math.degrees(phi_s):.6g}deg"
            if vals["surface_speed"] != 0.0:
                key += f"_{vals['surface_speed']:+.6g}mps"
        only = None
        if c.designs is not None:
            only = []
            for j, ref in enumerate(c.designs):
                st = Path(ref).stem if ref.endswith(".toml") else Path(ref).name
                if st not in stems:
                    raise CupmechInputError(f"{w}.designs[{j}]: {ref!r} is not one of the study's designs ({', '.join(stems)})")
                only.append(st)
            only = tuple(only)
        conditions.append(Condition(key, phi_s, vals["surface_speed"], l_zs, vals["surface_y"], vals["surface_z"], only))
    for d in stems:
        keys = [c.key for c in conditions if c.designs is None or d in c.designs]
        dup = {k for k in keys if keys.count(k) > 1}
        if dup:
            raise CupmechInputError(f"{where}: conditions: two conditions of design {d!r} share the key {sorted(dup)[0]!r}; give them distinct labels")
        if not keys:
            raise CupmechInputError(f"{where}: designs: {d!r} takes part in no condition")

    sweeps: list[Sweep] = []
    for i, s in enumerate(sf.sweeps):
        w = f"{where}: sweeps[{i}]"
        if not _NAME_RE.match(s.name):
            raise CupmechInputError(f"{w}.name: {s.name!r} must use only letters, digits, '_', '.', '-'")
        if s.coarse & (s.coarse - 1):
            raise CupmechInputError(f"{w}.coarse: must be a power of 2 in [2, 64], got {s.coarse}")
        for k in s.axes:
            if k not in SWEEP_AXES:
                raise CupmechInputError(f"{w}.axes.{k}: unknown axis; allowed: {', '.join(SWEEP_AXES)}")
        for k in s.fixed:
            if k not in SWEEP_AXES:
                raise CupmechInputError(f"{w}.fixed.{k}: unknown input; allowed: {', '.join(SWEEP_AXES)}")
            if k in s.axes:
                raise CupmechInputError(f"{w}.fixed.{k}: {k} is also an axis of this sweep; give it in one place")
        axes = []
        for k in SWEEP_AXES:
            if k in s.axes:
                aw = f"{w}.axes.{k}"
                ax = s.axes[k]
                vals = _axis_values(ax, aw)
                si_unit = INPUTS[k][0]
                _, f = _to_si(1.0, ax.unit, si_unit, aw)
                for v in (vals[0], vals[-1]):
                    _check_range(v * f, k, ax.unit, f, aw)
                axes.append(Axis(k, tuple(v * f for v in vals), ax.unit, f))
        fixed = {"phi_e": 0.0}
        for k, q in s.fixed.items():
            fixed[k] = _quantity(q, k, f"{w}.fixed.{k}")
        missing = [k for k in SWEEP_AXES if k not in fixed and k not in s.axes]
        if missing:
            raise CupmechInputError(f"{w}: {missing[0]} is neither an axis nor in [sweeps.fixed]")
        for k in s.axes:
            fixed.pop(k, None)
        sweeps.append(Sweep(s.name, s.sampling, s.coarse, tuple(axes), fixed))
    names = [s.name for s in sweeps]
    if len(set(names)) != len(names):
        raise CupmechInputError(f"{where}: sweeps: sweep names must differ (got {names})")

    inputs = set()
    if simulator.rpartition(":")[0].endswith(".py"):
        inputs.add(simulator.rpartition(":")[0])
    state = {}
    for g in grippers:
        state[Path(g.path).stem] = g.model_dump(mode="json")
    for kind, p in aux.items():
        state[p.stem] = targets[0]._aux_loaders[kind](p).model_dump(mode="json")
    return Study(
        name=sf.name, description=sf.description, path=str(path), seed=sf.seed, fidelity=sf.fidelity,
        simulator=simulator, designs=tuple(variants), conditions=tuple(conditions), sweeps=tuple(sweeps),
        design_axes=tuple(design_axes), overrides=fixed_ovr, aux_files=aux_given,
        plots=sf.outputs.plots, netcdf=sf.outputs.netcdf, input_files=tuple(sorted(inputs)), design_state=state,
    )


def load_study(path: str | Path) -> Study:
    """Read, validate and resolve a study file.

    Parameters
    ----------
    path : str or pathlib.Path
        ``studies/<name>.toml``; a bare name is also looked up in the repository's ``studies/``.

    Returns
    -------
    Study

    Raises
    ------
    CupmechInputError
        Missing file, invalid TOML, or invalid content (one line naming the field).
    """
    p, raw = read_study_file(path)
    return parse_study(raw, p)


def read_study_file(path: str | Path, what: str = "study file") -> tuple[Path, dict]:
    """Find a study file (a bare name is also looked up in the repository's ``studies/``, with
    or without ``.toml``) and parse its TOML; ``(path, raw)``.

    Raises
    ------
    CupmechInputError
        Missing file (``<path>: <what> not found``) or invalid TOML.
    """
    p = Path(path)
    if not p.is_file():
        alt = Path(__file__).resolve().parents[2] / "studies" / p.name
        for c in (alt, alt.with_name(alt.name + ".toml")):
            if not p.is_absolute() and c.is_file():
                p = c
                break
        else:
            raise CupmechInputError(f"{path}: {what} not found")
    try:
        with open(p, "rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise CupmechInputError(f"{p}: invalid TOML: {exc}") from None
    except OSError as exc:
        raise CupmechInputError(f"{p}: cannot read the {what} ({exc})") from None
    return p, raw
