"""Load design files (TOML) into frozen, validated models in SI units.

Format: every quantity is an inline table ``{value, unit, source, note}``; ``source`` is one of
``Table I``, ``Table II``, ``text``, ``derived``, ``assumed``, ``literature``, ``calibration``,
``datasheet`` or a file path. Bad input raises :class:`~cupmech.errors.CupmechInputError` with one
line naming the file, the field and the allowed range.

Calibrated overrides: ``data/calibration.toml`` (written by ``cupmech calibrate``) holds a table
``[parameters]`` whose keys are ``"<file stem>:<section>.<key>"`` with ``value`` in SI. They are
applied when a design file with that stem is loaded (``calibrated=True``, the default) and the
provenance records ``source = "calibration"``.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from cupmech.design.models import (
    CupDesign, GripperDesign, ModelParams, PneumaticsDesign, QuadrotorDesign, SurfaceDesign,
)
from cupmech.design.units import to_si
from cupmech.errors import CupmechInputError

__all__ = [
    "geometry_dir", "data_dir", "load_cup", "load_gripper", "load_quadrotor", "load_pneumatics",
    "load_surface", "load_model_params", "load_design", "calibration_overrides", "calibration_file",
    "resolve_design_path",
]

_SOURCES = {"Table I", "Table II", "text", "derived", "assumed", "literature", "calibration", "datasheet"}
_QKEYS = {"value", "unit", "source", "note"}
_REPO = Path(__file__).resolve().parents[2]


def geometry_dir() -> Path:
    """Folder of the shipped design files (``$CUPMECH_GEOMETRY`` overrides)."""
    return Path(os.environ.get("CUPMECH_GEOMETRY", _REPO / "geometry"))


def data_dir() -> Path:
    """Folder of the reference data (``$CUPMECH_DATA`` overrides)."""
    return Path(os.environ.get("CUPMECH_DATA", _REPO / "data"))


def resolve_design_path(path: str | os.PathLike | None, default: str) -> Path:
    """``path`` as given, else ``geometry_dir()/default``; a bare name is looked up in geometry/."""
    if path is None:
        return geometry_dir() / default
    p = Path(path)
    if not p.exists() and not p.is_absolute() and (geometry_dir() / p).exists():
        return geometry_dir() / p
    return p


def _read_toml(path: Path) -> dict:
    """The parsed TOML file ``path`` (a fresh copy: callers may change it). Parsed once per file
    version (path, modification time, size): a sweep loads the same design files for every
    point, and parsing them was ~5 ms of a ~60 ms reduced impact."""
    if not path.is_file():
        raise CupmechInputError(f"{path}: file not found")
    st = path.stat()
    return _fresh(_parse_toml(str(path), st.st_mtime_ns, st.st_size))


def _fresh(x):
    """A copy of parsed TOML (tables and arrays copied, the immutable leaves shared)."""
    if isinstance(x, dict):
        return {k: _fresh(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_fresh(v) for v in x]
    return x


@functools.lru_cache(maxsize=128)
def _parse_toml(path: str, mtime_ns: int, size: int) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise CupmechInputError(f"{path}: invalid TOML: {exc}") from None


def _field_info(model: type[BaseModel], dotted: list[str]):
    """Walk a model class along ``dotted`` field names; return the FieldInfo or None."""
    cls = model
    info = None
    for name in dotted:
        fields = getattr(cls, "model_fields", None)
        if fields is None or name not in fields:
            return None
        info = fields[name]
        ann = info.annotation
        sub = _model_in(ann)
        cls = sub if sub is not None else None
    return info


def _model_in(ann):
    import typing

    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for a in typing.get_args(ann):
        m = _model_in(a)
        if m is not None:
            return m
    return None


def _unit_of(info) -> str | None:
    if info is None:
        return None
    extra = info.json_schema_extra
    if isinstance(extra, dict) and "unit" in extra:
        return extra["unit"]
    import typing

    for a in typing.get_args(info.annotation):
        for m in getattr(a, "__metadata__", ()):
            e = getattr(m, "json_schema_extra", None)
            if isinstance(e, dict) and "unit" in e:
                return e["unit"]
    return None


def _range_of(info) -> str:
    if info is None:
        return ""
    import typing

    metas = list(info.metadata)
    for a in typing.get_args(info.annotation):
        metas += list(getattr(a, "__metadata__", ()))
        for m in getattr(a, "__metadata__", ()):
            metas += list(getattr(m, "metadata", ()))
    lo = hi = None
    for m in metas:
        for attr, side, br in (("gt", "lo", "("), ("ge", "lo", "["), ("lt", "hi", ")"), ("le", "hi", "]")):
            v = getattr(m, attr, None)
            if v is not None:
                if side == "lo":
                    lo = (br, v)
                else:
                    hi = (br, v)
    if lo is None and hi is None:
        return ""
    unit = _unit_of(info) or ""
    left = f"{lo[0]}{lo[1]:g}" if lo else "(-inf"
    right = f"{hi[1]:g}{hi[0]}" if hi else "inf)"
    return f"allowed range {left}, {right} {unit}".rstrip()


def _convert(raw: dict, model: type[BaseModel], path: Path, prov: dict, prefix: list[str] | None = None) -> dict:
    prefix = prefix or []
    out: dict[str, Any] = {}
    for key, val in raw.items():
        loc = prefix + [key]
        where = f"{path}: {'.'.join(loc)}"
        info = _field_info(model, loc)
        if isinstance(val, dict) and "value" in val:
            extra_keys = set(val) - _QKEYS
            if extra_keys:
                raise CupmechInputError(f"{where}: unknown key(s) {sorted(extra_keys)}; a quantity has value, unit, source, note")
            if "source" not in val:
                raise CupmechInputError(f"{where}: missing 'source' (one of {sorted(_SOURCES)} or a file)")
            v = val["value"]
            unit = val.get("unit")
            if isinstance(v, bool):
                raise CupmechInputError(f"{where}: expected a number, got a boolean")
            if isinstance(v, (int, float)):
                expected = _unit_of(info)
                if info is None:
                    raise CupmechInputError(f"{where}: unknown field")
                if unit is None:
                    raise CupmechInputError(f"{where}: missing 'unit' (SI unit of this field: {expected})")
                if not math.isfinite(float(v)):
                    raise CupmechInputError(f"{where}: must be finite; {_range_of(info)}")
                if expected is not None:
                    v = to_si(v, unit, expected, where)
                    if isinstance(val["value"], int) and expected == "1" and float(v).is_integer():
                        v = int(v)
            prov[".".join(loc)] = {k: val.get(k) for k in ("value", "unit", "source", "note")}
            out[key] = v
        elif isinstance(val, dict):
            out[key] = _convert(val, model, path, prov, loc)
        else:
            out[key] = val
    return out


def _format_validation(exc: ValidationError, model: type[BaseModel], path: Path) -> str:
    err = exc.errors()[0]
    loc = [str(x) for x in err["loc"] if not isinstance(x, int)]
    # drop union-branch tags that pydantic inserts (e.g. 'float', "literal['neck']")
    loc = [x for x in loc if _field_info(model, loc[: loc.index(x) + 1]) is not None] or loc
    info = _field_info(model, loc)
    where = ".".join(loc) if loc else "(top level)"
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        return f"{path}: {where}: unknown key (not a field of this design)"
    if kind == "missing":
        return f"{path}: {where}: required field is missing"
    rng = _range_of(info)
    got = err.get("input")
    got_s = f" (got {got!r} in SI)" if not isinstance(got, dict) else ""
    return f"{path}: {where}: {err['msg']}{got_s}{'; ' + rng if rng else ''}"


def calibration_file() -> Path | None:
    """The calibration file in force: ``$CUPMECH_CALIBRATION`` (``none`` disables) or
    ``data/calibration.toml``; None when calibration is disabled or the file does not exist."""
    env = os.environ.get("CUPMECH_CALIBRATION")
    if env is not None and env.lower() in ("", "none", "off"):
        return None
    cal = Path(env) if env else data_dir() / "calibration.toml"
    return cal if cal.is_file() else None


@contextlib.contextmanager
def calibration_in_force(value: str):
    """Set ``$CUPMECH_CALIBRATION`` to ``value`` (a file, or ``"none"``) for the block, for this
    process and the workers it starts; the previous setting is restored afterwards."""
    saved = os.environ.get("CUPMECH_CALIBRATION")
    os.environ["CUPMECH_CALIBRATION"] = value
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("CUPMECH_CALIBRATION", None)
        else:
            os.environ["CUPMECH_CALIBRATION"] = saved


#: the command that writes the calibration file (named in the version-mismatch refusal)
REFIT_COMMAND = "cupmech calibrate studies/calibration.toml"


def calibration_overrides(stem: str) -> dict[str, float]:
    """Fitted values for design file ``stem`` from ``data/calibration.toml`` ({"section.key": SI value}).

    ``$CUPMECH_CALIBRATION`` names another calibration file, or disables calibration with ``none``
    (``cupmech calibrate`` does that for its own runs, so a fit never starts from a previous fit).

    Raises
    ------
    CupmechInputError
        The file was fitted with another model version than the one in force (one line naming
        the command that refits it).
    """
    cal = calibration_file()
    if cal is None:
        return {}
    raw = _read_toml(cal)
    out = {}
    for key, entry in raw.get("parameters", {}).items():
        file_stem, _, field = key.partition(":")
        if file_stem == stem:
            out[field] = float(entry["value"] if isinstance(entry, dict) else entry)
    if out:
        check_calibration_version(cal, raw)
    return out


def check_calibration_version(path: Path, raw: dict) -> None:
    """Refuse a calibration file fitted with another model (impact or flight) version."""
    from cupmech.study.execute import simulator_model_version

    sim = raw.get("simulator", "cupmech.simulate:simulate_impact")
    have = {"model_version": simulator_model_version(sim)}
    if "flight_version" in raw:
        from cupmech.study.perch import FLIGHT_VERSION

        have["flight_version"] = FLIGHT_VERSION
    for k, v in have.items():
        if raw.get(k) != v:
            raise CupmechInputError(f"{path}: fitted with {k} {raw.get(k)!r}, the model in force is {v!r}; "
                                    f"refit with `{REFIT_COMMAND}` (or set CUPMECH_CALIBRATION=none)")


def _apply_overrides(data: dict, overrides: dict[str, float], prov: dict, path: Path) -> None:
    for field, value in overrides.items():
        *sections, key = field.split(".")
        node = data
        for s in sections:
            if s not in node or not isinstance(node[s], dict):
                raise CupmechInputError(f"data/calibration.toml: {path.stem}:{field}: no such field in {path}")
            node = node[s]
        node[key] = value
        prov[field] = {"value": value, "unit": "SI", "source": "calibration", "note": "data/calibration.toml (cupmech calibrate)"}


def _load(path, model: type[BaseModel], calibrated: bool = True, raw: dict | None = None, extra: dict | None = None):
    """Read, convert, apply the calibration, validate. ``extra``: already-built fields (a gripper's cup)."""
    path = Path(path)
    raw = _read_toml(path) if raw is None else raw
    prov: dict = {}
    data = _convert({k: v for k, v in raw.items() if k not in (extra or {})}, model, path, prov)
    if calibrated:
        _apply_overrides(data, calibration_overrides(path.stem), prov, path)
    data.update(extra or {})
    try:
        obj = model.model_validate(data)
    except ValidationError as exc:
        raise CupmechInputError(_format_validation(exc, model, path)) from None
    obj._provenance.update(prov)
    object.__setattr__(obj, "_path", str(path))
    return obj


def load_cup(path=None, calibrated: bool = True) -> CupDesign:
    """Load an SS-Cup design (default ``geometry/ss_cup.toml``)."""
    return _load(resolve_design_path(path, "ss_cup.toml"), CupDesign, calibrated)


def load_gripper(path=None, calibrated: bool = True) -> GripperDesign:
    """Load a gripper design (default ``geometry/md_gripper.toml``) with its cup file."""
    p = resolve_design_path(path, "md_gripper.toml")
    raw = _read_toml(p)
    cup_ref = raw.get("cup")
    if not isinstance(cup_ref, str):
        raise CupmechInputError(f"{p}: cup: required, the path of the cup design file (relative to {p.parent})")
    cup = load_cup(p.parent / cup_ref, calibrated)
    return _load(p, GripperDesign, calibrated, raw=raw, extra={"cup": cup})


def load_quadrotor(path=None, calibrated: bool = True) -> QuadrotorDesign:
    """Load the quadrotor design (default ``geometry/quadrotor.toml``)."""
    q = _load(resolve_design_path(path, "quadrotor.toml"), QuadrotorDesign, calibrated)
    if q.limits.z_min >= q.limits.z_max:
        raise CupmechInputError(f"{q.path}: limits.z_min must be < limits.z_max")
    return q


def load_pneumatics(path=None, calibrated: bool = True) -> PneumaticsDesign:
    """Load the vacuum line (default ``geometry/pneumatics.toml``)."""
    return _load(resolve_design_path(path, "pneumatics.toml"), PneumaticsDesign, calibrated)


def load_surface(path=None, calibrated: bool = True) -> SurfaceDesign:
    """Load the perching surface (default ``geometry/surface_glass.toml``)."""
    return _load(resolve_design_path(path, "surface_glass.toml"), SurfaceDesign, calibrated)


def load_model_params(path=None, calibrated: bool = True) -> ModelParams:
    """Load numerical/contact model parameters (default ``geometry/model.toml``)."""
    return _load(resolve_design_path(path, "model.toml"), ModelParams, calibrated)


_KIND_BY_SECTION = [
    ({"wheel"}, load_gripper), ({"fixed"}, load_gripper), ({"dimensions", "trigger"}, load_cup),
    ({"mass", "limits"}, load_quadrotor), ({"pump"}, load_pneumatics), ({"contact", "lip", "solver"}, load_model_params),
    ({"contact"}, load_surface),
]


def load_design(path, calibrated: bool = True):
    """Load any design file, recognising its kind from its sections."""
    p = resolve_design_path(path, "")
    raw = _read_toml(p)
    keys = set(raw)
    for sections, fn in _KIND_BY_SECTION:
        if sections <= keys:
            return fn(p, calibrated)
    raise CupmechInputError(f"{p}: not a cupmech design file (expected sections such as [dimensions], [wheel], [fixed], [mass], [pump], [contact])")
