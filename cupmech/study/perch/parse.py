"""Reading a perch study file: validation against :mod:`cupmech.study.perch.schema` and resolution to SI.

:func:`load_perch_study` reads a file, :func:`parse_perch_study` validates parsed TOML; both
return a :class:`~cupmech.study.perch.schema.PerchStudy`. Every error is one line naming the
file, the field and the allowed range (:class:`cupmech.errors.CupmechInputError`).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from pydantic import ValidationError

from cupmech.errors import CupmechInputError
from cupmech.study.perch.disturbances import calibrated_disturbances, disturbance_from_file
from cupmech.study.perch.schema import (
    DEFAULT_IMPACT, MOTIONS, Configuration, PerchStudy, _PerchFile, _PreIn, si_value,
)
from cupmech.study.schema import (find_design_file, format_validation, read_study_file, resolve_aux_designs,
                                  resolve_callable_spec)

__all__ = ["parse_perch_study", "load_perch_study"]

_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
_PAPER_RE = re.compile(r"^\s*(III|IV|V)\s*:\s*(\d+(?:\.\d*)?)\s*:\s*(MD|Conv)\s*$", re.IGNORECASE)
#: flight setting -> (SI unit, lower bound, upper bound) of the ClosedLoopConfig quantities
_FLIGHT_QUANTITIES = {"dt": ("s", 1e-5, 0.01), "hold_time": ("s", 0.0, 10.0), "history_window": ("s", 1e-3, 10.0),
                      "surface_noise": ("m", 0.0, 1.0), "force_margin": ("N", 0.0, 100.0), "t_max": ("s", 0.1, 120.0)}


def parse_perch_study(raw: dict, path: str | Path = "<study>", calibrated: bool = True) -> PerchStudy:
    """Validate and resolve a perch study from its parsed TOML ``raw`` (see :mod:`cupmech.study.perch.schema`).

    With ``calibrated``, disturbance parameters fitted by ``cupmech calibrate`` (keys
    ``"<study stem>:disturbances.<target>.<param>"`` of ``data/calibration.toml``, SI) replace the
    file's values.

    Raises
    ------
    CupmechInputError
        One line naming the file, the field and the allowed range.
    """
    from cupmech.study.campaign import parse_calibration_targets

    path = Path(path)
    where = str(path)
    raw = dict(raw)
    targets_raw = raw.pop("calibration_targets", None)  # marks report rows only; not part of the fingerprint
    sf = _validated_file(raw, where)
    base = path.parent
    impact = resolve_callable_spec(sf.impact or DEFAULT_IMPACT, base, f"{where}: impact")
    aux, aux_given = resolve_aux_designs(sf, base, where)
    flight, vehicle = _flight_settings(sf.flight, where)
    start = (si_value(sf.start.y, "m", -1e3, 1e3, f"{where}: start.y"),
             si_value(sf.start.z, "m", 0.0, 1e3, f"{where}: start.z"))
    geometry = _geometry(sf, where)
    dists = tuple(disturbance_from_file(k, d, f"{where}: disturbances.{k}") for k, d in sorted(sf.disturbances.items()))
    if calibrated:
        dists = calibrated_disturbances(dists, path, where)
    cache: dict = {}
    configs = [_configuration(c, f"{where}: configurations[{i}]", base, geometry, cache)
               for i, c in enumerate(sf.configurations)]
    _check_speed_signs(dists, configs, where)
    keys = _unique_keys(configs, where)
    margin, pre = _l_zs_settings(sf, where)
    targets = parse_calibration_targets(targets_raw, keys, where)
    return PerchStudy(sf.name, sf.description, str(path), sf.seed, sf.fidelity, sf.l_zs, impact, aux_given,
                      flight, start, geometry, dists, tuple(configs), _input_files(configs, aux, impact), margin,
                      targets, vehicle, pre)


def _validated_file(raw: dict, where: str) -> _PerchFile:
    """The pydantic model of the file (schema and name checked)."""
    try:
        sf = _PerchFile.model_validate(raw)
    except ValidationError as exc:
        raise CupmechInputError(format_validation(exc, where)) from None
    if not _NAME_RE.match(sf.name):
        raise CupmechInputError(f"{where}: name: {sf.name!r} must use only letters, digits, '_', '.', '-'")
    return sf


def _flight_settings(fl, where: str) -> tuple[dict, dict]:
    """``(ClosedLoopConfig kwargs, vehicle settings)`` of the ``[flight]`` table (SI; validated by building one)."""
    flight = {"planner": fl.planner, "s0": fl.s0, "control_rate": float(fl.control_rate_hz)}
    for k, (si, lo, hi) in _FLIGHT_QUANTITIES.items():
        q = getattr(fl, k)
        if q is not None:
            flight[k] = si_value(q, si, lo, hi, f"{where}: flight.{k}")
    vehicle = {"ground_effect": bool(fl.ground_effect)}
    if fl.gust_time is not None:
        vehicle["gust_time"] = si_value(fl.gust_time, "s", 1e-4, 10.0, f"{where}: flight.gust_time")
    try:
        from cupmech.planner import ClosedLoopConfig

        ClosedLoopConfig(**flight)
    except CupmechInputError as exc:
        raise CupmechInputError(f"{where}: flight: {exc}") from None
    except TypeError as exc:  # pragma: no cover - planner API drift
        raise CupmechInputError(f"{where}: flight: not accepted by ClosedLoopConfig ({exc})") from None
    return flight, vehicle


def _geometry(sf: _PerchFile, where: str) -> dict:
    """``{motion: {"surface_y", "surface_z", "t_start"}}`` [m, m, s]."""
    geometry = {}
    for motion, g in sf.geometry.items():
        w = f"{where}: geometry.{motion}"
        geometry[motion] = {"surface_y": si_value(g.surface_y, "m", -1e3, 1e3, f"{w}.surface_y"),
                            "surface_z": si_value(g.surface_z, "m", -1e3, 1e3, f"{w}.surface_z"),
                            "t_start": si_value(g.t_start, "s", -100.0, 100.0, f"{w}.t_start") if g.t_start else 0.0}
    return geometry


# ============================================================================ configurations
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


def _paper_row(spec: str | None, w: str, cache: dict) -> dict | None:
    """The ``data/perching_conditions.csv`` row named by ``paper = spec`` (None without one).

    ``cache`` holds the table once read (one read per study file).
    """
    if spec is None:
        return None
    m = _PAPER_RE.match(spec)
    if not m:
        raise CupmechInputError(f"{w}.paper: expected 'TABLE:PHI_S_DEG:GRIPPER' with TABLE in III/IV/V and "
                                f"GRIPPER MD or Conv (e.g. 'IV:70:MD'), got {spec!r}")
    if "rows" not in cache:
        cache["rows"] = _paper_rows()
    rows = cache["rows"]
    tkey = (m.group(1).upper(), float(m.group(2)), "MD" if m.group(3).upper() == "MD" else "Conv")
    row = rows.get(tkey)
    if row is None:
        have = ", ".join(f"{t}:{p:g}:{g}" for t, p, g in rows)
        raise CupmechInputError(f"{w}.paper: no row {spec!r} in data/perching_conditions.csv (have: {have})")
    return row


def _configuration(c, w: str, base: Path, geometry: dict, cache: dict) -> Configuration:
    """One ``[[configurations]]`` entry ``c`` (``_ConfigIn``) resolved against its paper row."""
    from cupmech.design import load_gripper
    from cupmech.planner.conditions import RANGES

    row = _paper_row(c.paper, w, cache)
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
        return si_value(q, si, lo, hi, f"{w}.{name}")

    motion = _motion(c, row, geometry, w)
    v = {"motion": motion,
         "phi_s": val("phi_s", "rad", 0.0, math.pi, math.radians(row["phi_s_deg"]) if row else None),
         "dv_ys": val("dv_ys", "m/s", *RANGES["dv_ys"], row["dv_ys"] if row else None),
         "dv_zs": val("dv_zs", "m/s", *RANGES["dv_zs"], row["dv_zs"] if row else None),
         "l_zs": val("l_zs", "m", *RANGES["l_zs"], row["l_zs"] if row else None)}
    paper_speed = None
    if row:
        paper_speed = 0.0 if row["motion"] == "static" else row["avg_nu_s"]
    v["surface_speed"] = val("surface_speed", "m/s", -10.0, 10.0, paper_speed if c.surface_speed is None and row else
                             (0.0 if motion == "static" else None))
    _check_speed(motion, v["surface_speed"], w)
    v["trials"] = c.trials if c.trials is not None else (row["trials"] if row else None)
    if v["trials"] is None:
        raise CupmechInputError(f"{w}.trials: required when the configuration names no paper row")
    glabel = row["gripper"] if row else gdesign.name
    return Configuration(_key(c.label, row, motion, v["phi_s"], glabel, w), row["table"] if row else None, motion,
                         v["phi_s"], glabel, str(gpath), v["dv_ys"], v["dv_zs"], v["l_zs"], v["surface_speed"],
                         int(v["trials"]), row, _overridden(v, row, paper_speed))


def _motion(c, row: dict | None, geometry: dict, w: str) -> str:
    motion = c.motion or (row["motion"] if row else None)
    if motion is None:
        raise CupmechInputError(f"{w}.motion: required when the configuration names no paper row "
                                f"(one of {', '.join(MOTIONS)})")
    if motion not in geometry:
        raise CupmechInputError(f"{w}: motion {motion!r} has no [geometry.{motion}] table")
    return motion


def _check_speed(motion: str, speed: float, w: str) -> None:
    """The surface speed's sign matches the motion (0 static, > 0 forward, < 0 backward)."""
    if motion == "static" and speed != 0.0:
        raise CupmechInputError(f"{w}.surface_speed: a static configuration has surface_speed 0, got {speed:g} m/s")
    if motion == "forward" and not speed > 0 or motion == "backward" and not speed < 0:
        raise CupmechInputError(f"{w}.surface_speed: must be {'> 0' if motion == 'forward' else '< 0'} m/s "
                                f"for motion {motion!r}, got {speed:g}")


def _overridden(v: dict, row: dict | None, paper_speed) -> tuple:
    """Names of the resolved values ``v`` that differ from the paper row."""
    if not row:
        return ()
    paper = {"motion": row["motion"], "phi_s": math.radians(row["phi_s_deg"]), "dv_ys": row["dv_ys"],
             "dv_zs": row["dv_zs"], "l_zs": row["l_zs"], "surface_speed": paper_speed, "trials": row["trials"]}
    return tuple(name for name, pv in paper.items() if v[name] != pv)


def _key(label: str | None, row: dict | None, motion: str, phi_s: float, glabel: str, w: str) -> str:
    """The configuration's key: its label, or ``<table>_<motion>_<phi_s>deg_<gripper>``."""
    if label is not None:
        if not _NAME_RE.match(label):
            raise CupmechInputError(f"{w}.label: {label!r} must use only letters, digits, '_', '.', '-'")
        return label
    key = f"{(row['table'] + '_') if row else ''}{motion}_{math.degrees(phi_s):.4g}deg_{glabel}".replace(" ", "-")
    return re.sub(r"[^A-Za-z0-9_.\-]", "", key)


def _check_speed_signs(dists: tuple, configs: list, where: str) -> None:
    """No ``surface_speed`` disturbance may reverse a moving surface."""
    sd = next((d for d in dists if d.name == "surface_speed"), None)
    if sd is None:
        return
    lo_s, hi_s = sd.support
    for i, c in enumerate(configs):
        if sd.applies(c.motion) and not (c.surface_speed + lo_s > 0 if c.motion == "forward" else c.surface_speed + hi_s < 0):
            raise CupmechInputError(
                f"{where}: disturbances.surface_speed: offsets in [{lo_s:g}, {hi_s:g}] m/s can reverse the "
                f"surface of configurations[{i}] ({c.surface_speed:g} m/s); give min/max that keep its sign")


def _unique_keys(configs: list, where: str) -> list:
    keys = [c.key for c in configs]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise CupmechInputError(f"{where}: configurations: two configurations share the key {dup[0]!r}; give them distinct labels")
    return keys


# ============================================================================ the rest of the study
def _input_files(configs: list, aux: dict, impact: str) -> tuple:
    """Every design / data file the study reads (sorted; their bytes enter the fingerprint)."""
    from cupmech.design import data_dir, load_gripper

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
    return tuple(sorted(inputs))


def _l_zs_settings(sf: _PerchFile, where: str) -> tuple[float, dict]:
    """``(l_zs_margin [m], pre_experiment settings)`` checked against the ``l_zs`` mode."""
    margin = 0.0
    if sf.pre_experiment is not None and sf.l_zs != "pre_experiment":
        raise CupmechInputError(f"{where}: pre_experiment: only with l_zs = \"pre_experiment\"")
    pre = dict(sf.pre_experiment or _PreIn()) if sf.l_zs == "pre_experiment" else {}
    if sf.l_zs_margin is not None:
        if sf.l_zs not in ("calibrated", "pre_experiment"):
            raise CupmechInputError(f"{where}: l_zs_margin: only with l_zs = \"calibrated\" or \"pre_experiment\"")
        margin = si_value(sf.l_zs_margin, "m", 0.0, 0.5, f"{where}: l_zs_margin")
    return margin, pre


def load_perch_study(path: str | Path, calibrated: bool = True) -> PerchStudy:
    """Read, validate and resolve a perch study file (a bare name is looked up in ``studies/``).

    Raises
    ------
    CupmechInputError
        Missing file, invalid TOML, or invalid content (one line naming the field).
    """
    if isinstance(path, PerchStudy):
        return path
    p, raw = read_study_file(path)
    return parse_perch_study(raw, p, calibrated=calibrated)
