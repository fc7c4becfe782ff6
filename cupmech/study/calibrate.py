"""Calibration: fit declared model parameters to declared targets from ``data/``.

A calibration file (``studies/calibration.toml``) declares

* ``[[parameters]]`` — ``key`` (override address ``"<file stem>:<section>.<key>"``), ``lower``,
  ``upper`` and ``unit`` (a unit of the field's SI unit); the start value is the design file's;
* ``[[targets]]`` — ``name``, ``kind`` ∈ {``window_lower``, ``window_upper``, ``min_pressure``},
  the ``gripper`` design, the impact condition (``phi_s_deg``, ``surface_speed``, ``dv_ys``,
  ``dv_zs``), the paper value (``table``, ``row`` selector and ``column`` in ``data/``) and a
  ``scale`` (the residual is (model - paper) / scale, in the target's own unit).

``calibrate()`` minimises the sum of squared scaled residuals: a coarse grid (``grid_levels`` per
parameter) over the parameters normalised to [0, 1], then scipy's bounded Nelder-Mead from the best
grid point and writes ``data/calibration.toml``: the targets, the
fitted values, the start values, the residuals and how they were obtained. The loaders apply the
fitted values from then on (:func:`cupmech.design.calibration_overrides`); reports mark the
targets *calibrated* and everything else *predicted*.

Attitude-window edges are found from simulated impacts: a coarse φ_e scan, the window of
:func:`cupmech.classify.attitude_window` on the samples, then bisection of each edge between the
outermost success and the nearest angle failure, to ``resolution_deg``.
"""

from __future__ import annotations

import datetime as _dt
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from cupmech.errors import CupmechInputError

__all__ = ["CalibrationSpec", "load_calibration_spec", "calibrate", "window_search", "CalibrationResult"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParameterIn(_Strict):
    key: str
    lower: float = Field(allow_inf_nan=False)
    upper: float = Field(allow_inf_nan=False)
    unit: str
    note: str = ""


class TargetIn(_Strict):
    name: str
    kind: Literal["window_lower", "window_upper", "min_pressure", "campaign_window_lower", "campaign_window_upper"]
    gripper: str
    # impact condition of the window_* / min_pressure kinds
    phi_s_deg: float | None = Field(default=None, ge=0, le=180)
    surface_speed: float = Field(default=0.0, ge=-10, le=10)
    dv_ys: float | None = Field(default=None, ge=-10, le=10)
    dv_zs: float | None = Field(default=None, ge=-10, le=10)
    phi_e_deg: float = Field(default=0.0, ge=-90, le=90)
    # campaign_* kinds: the pooled attitude window of the successful perches of ``gripper`` (the
    # label of data/perching_conditions.csv, "MD" or "Conv") in the perch study ``study``, run
    # with ``trials_scale`` times the paper's trials; the edge is the mean over ``subsamples``
    # draws of the paper's trial counts (the statistic the paper's own window is)
    study: str | None = None
    trials_scale: int = Field(default=1, ge=1, le=100)
    subsamples: int = Field(default=200, ge=1, le=100000)
    table: str
    row: dict[str, str | float] = Field(default_factory=dict)
    column: str
    # "paper_phi_e": the cell is an attitude error in the paper's sign, converted to cupmech's
    # (cupmech.paperdata.phi_e_from_paper); "none": used as printed
    convert: Literal["none", "paper_phi_e"] = "none"
    scale: float = Field(gt=0)


class CalibrationSpec(_Strict):
    name: str
    fidelity: Literal["reduced", "full"] = "reduced"
    simulator: str | None = None  # "module:function"; default cupmech.simulate:simulate_impact
    max_evaluations: int = Field(default=40, ge=1, le=2000)
    grid_levels: int = Field(default=3, ge=0, le=9)  # coarse grid per parameter before Nelder-Mead
    scan_step_deg: float = Field(default=5.0, gt=0, le=30)
    scan_limit_deg: float = Field(default=60.0, gt=0, le=89)
    resolution_deg: float = Field(default=0.5, gt=0, le=10)
    # the fit runs at ``fidelity``; with ``verify_fidelity`` its best point and the start point are
    # evaluated again at that (reference) fidelity and the one with the lower cost there is kept
    verify_fidelity: Literal["reduced", "full"] | None = None
    parameters: list[ParameterIn] = Field(default_factory=list)
    targets: list[TargetIn] = Field(min_length=1)


def load_calibration_spec(path) -> CalibrationSpec:
    """Read and validate a calibration file (one-line errors, see :class:`CupmechInputError`)."""
    p = Path(path)
    if not p.is_file():
        raise CupmechInputError(f"{p}: file not found")
    try:
        raw = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CupmechInputError(f"{p}: invalid TOML: {exc}") from None
    try:
        spec = CalibrationSpec.model_validate(raw)
    except ValidationError as exc:
        e = exc.errors()[0]
        loc = ".".join(str(x) for x in e["loc"])
        raise CupmechInputError(f"{p}: {loc}: {e['msg']}") from None
    from cupmech.design.overrides import split_key

    if spec.verify_fidelity and any(t.kind.startswith("campaign_") for t in spec.targets):
        raise CupmechInputError(f"{p}: verify_fidelity: not available with campaign_* targets (their fidelity is "
                                f"the perch study's own `fidelity`)")
    for i, t in enumerate(spec.targets):
        campaign = t.kind.startswith("campaign_")
        need = ("study",) if campaign else ("phi_s_deg", "dv_ys", "dv_zs")
        miss = [k for k in need if getattr(t, k) is None]
        if miss:
            raise CupmechInputError(f"{p}: targets[{i}] ({t.name}): kind {t.kind!r} needs {', '.join(need)} "
                                    f"({miss[0]} missing)")
    for i, par in enumerate(spec.parameters):
        split_key(par.key)
        if not par.lower < par.upper:
            raise CupmechInputError(f"{p}: parameters[{i}] ({par.key}): lower must be < upper")
    return spec


def _paper_value(t: TargetIn) -> float:
    """The target's paper value, in cupmech's sign convention (``convert``)."""
    from cupmech.paperdata import load_table, phi_e_from_paper

    df = load_table(t.table)
    for col, val in t.row.items():
        if col not in df.columns:
            raise CupmechInputError(f"target {t.name}: table {t.table} has no column {col!r}")
        df = df[df[col] == val]
    if len(df) != 1 or t.column not in df.columns:
        raise CupmechInputError(f"target {t.name}: selector {t.row} / column {t.column!r} must pick one cell of {t.table}")
    v = float(df[t.column].iloc[0])
    return phi_e_from_paper(v) if t.convert == "paper_phi_e" else v


def _si_param(par: ParameterIn, value_user: float) -> float:
    from cupmech.design.units import UNITS

    if par.unit not in UNITS:
        raise CupmechInputError(f"parameter {par.key}: unknown unit {par.unit!r}")
    return value_user * UNITS[par.unit][1]


# ----------------------------------------------------------------------------- window search
def _task(gripper: str, phi_s, surface_speed, dv_ys, dv_zs, phi_e, fidelity, overrides, pid, simulator=None) -> dict:
    from cupmech.study.schema import DEFAULT_SIMULATOR

    return dict(point_id=pid, simulator=simulator or DEFAULT_SIMULATOR, gripper=gripper, phi_s=phi_s,
                surface_speed=surface_speed, dv_ys=dv_ys, dv_zs=dv_zs, phi_e=phi_e,
                fidelity=fidelity, overrides=dict(overrides), seed=0)


def _run_batch(runner, tasks) -> list[dict]:
    out: dict = {}
    runner.run(tasks, lambda rec: out.__setitem__(rec["point_id"], rec))
    return [out[t["point_id"]] for t in tasks]


def window_search(runner, gripper, *, phi_s, surface_speed, dv_ys, dv_zs, fidelity="reduced",
                  overrides=None, step_deg=5.0, limit_deg=60.0, resolution_deg=0.5, simulator=None):
    """Attitude window of one condition from simulated impacts (coarse scan + edge bisection).

    Returns
    -------
    (window, samples) : (AttitudeWindow or None, pandas.DataFrame)
        The window of :func:`cupmech.classify.attitude_window` on all simulated samples
        (columns ``phi_e`` [rad], ``outcome``, ``mode``), and the samples.
    """
    import numpy as np
    import pandas as pd

    from cupmech.classify import attitude_window

    overrides = overrides or {}
    n = int(round(limit_deg / step_deg))
    phis = [math.radians(step_deg * k) for k in range(-n, n + 1)]
    base = dict(gripper=str(gripper), phi_s=phi_s, surface_speed=surface_speed, dv_ys=dv_ys, dv_zs=dv_zs,
                fidelity=fidelity, overrides=overrides, simulator=simulator)
    recs = _run_batch(runner, [_task(phi_e=p, pid=f"scan{i}", **base) for i, p in enumerate(phis)])
    samples = {p: r for p, r in zip(phis, recs)}

    def frame():
        return pd.DataFrame({"phi_e": list(samples), "outcome": [r["outcome"] for r in samples.values()],
                             "mode": [r.get("mode") for r in samples.values()]})

    res = math.radians(resolution_deg)
    for it in range(40):
        win = attitude_window(frame())
        if win is None:
            return None, frame()
        keys = np.array(sorted(samples))
        brackets = []
        for edge, direction in ((win.lower, -1), (win.upper, +1)):
            beyond = keys[keys < edge] if direction < 0 else keys[keys > edge]
            fails = [k for k in (beyond[::-1] if direction < 0 else beyond) if samples[k]["outcome"] == "a_failure"]
            if fails and abs(fails[0] - edge) > res:
                brackets.append(0.5 * (edge + fails[0]))
        if not brackets:
            return win, frame()
        recs = _run_batch(runner, [_task(phi_e=p, pid=f"bis{it}_{j}", **base) for j, p in enumerate(brackets)])
        for p, r in zip(brackets, recs):
            samples[p] = r
    return attitude_window(frame()), frame()


# ----------------------------------------------------------------------------- calibration
@dataclass
class CalibrationResult:
    spec_path: str
    parameters: dict  # key -> {initial, fitted, unit SI}
    targets: dict  # name -> {paper, initial, model, residual, unit}
    evaluations: int
    history: list = field(default_factory=list)
    simulator: str | None = None
    verification: dict | None = None

    def to_dict(self) -> dict:
        return {"spec": self.spec_path, "parameters": self.parameters, "targets": self.targets,
                "evaluations": self.evaluations, "verification": self.verification}


def _evaluate_targets(spec: CalibrationSpec, overrides: dict, runner, pool: tuple = (None, None)) -> dict:
    """Model values of every target with the candidate ``overrides`` (SI); ``pool`` is the
    (scheduler, workers) the campaign targets run their perch studies on."""
    from cupmech.design import resolve_design_path
    from cupmech.study.calibrate_campaign import campaign_values

    values = {}
    windows: dict = {}
    campaign = [t for t in spec.targets if t.kind.startswith("campaign_")]
    if campaign:
        values.update(campaign_values(campaign, overrides, spec.simulator, *pool))
    design = {k: v for k, v in overrides.items() if not _is_perch_key(k)}
    for t in spec.targets:
        if t in campaign:
            continue
        grip = str(resolve_design_path(t.gripper, t.gripper))
        cond = dict(phi_s=math.radians(t.phi_s_deg), surface_speed=t.surface_speed, dv_ys=t.dv_ys, dv_zs=t.dv_zs)
        if t.kind in ("window_lower", "window_upper"):
            key = (grip, tuple(cond.values()))
            if key not in windows:
                windows[key], _ = window_search(runner, grip, fidelity=spec.fidelity, overrides=design,
                                                simulator=spec.simulator,
                                                step_deg=spec.scan_step_deg, limit_deg=spec.scan_limit_deg,
                                                resolution_deg=spec.resolution_deg, **cond)
            w = windows[key]
            values[t.name] = float("nan") if w is None else math.degrees(w.lower if t.kind == "window_lower" else w.upper)
        else:
            rec = _run_batch(runner, [_task(gripper=grip, phi_e=math.radians(t.phi_e_deg), fidelity=spec.fidelity,
                                            overrides=design, pid=f"p_{t.name}", simulator=spec.simulator,
                                            **cond)])[0]
            mp = rec.get("min_pressure_Pa")
            values[t.name] = float("nan") if mp is None or rec["outcome"] != "success" else mp / 1e3
    return values


def _is_perch_key(key: str) -> bool:
    return key.partition(":")[2].startswith("disturbances.")


def calibrate(spec_path, out=None, scheduler=None, workers=None, progress=True) -> CalibrationResult:
    """Fit the spec's parameters to its targets and write ``data/calibration.toml`` (or ``out``).

    The design files are loaded *uncalibrated* for the start values, so a re-run starts from the
    documented defaults, never from a previous fit.
    """
    import numpy as np

    from cupmech.design import data_dir, load_design, resolve_design_path
    from cupmech.design.loader import calibration_in_force
    from cupmech.design.overrides import split_key
    from cupmech.study.calibrate_campaign import perch_parameter_value

    spec = load_calibration_spec(spec_path)
    papers = {t.name: _paper_value(t) for t in spec.targets}
    scales = {t.name: t.scale for t in spec.targets}
    lows = np.array([_si_param(p, p.lower) for p in spec.parameters])
    highs = np.array([_si_param(p, p.upper) for p in spec.parameters])
    init = []
    for p in spec.parameters:
        v = perch_parameter_value(p.key) if _is_perch_key(p.key) else None
        if v is None:
            stem, fields = split_key(p.key)
            v = load_design(resolve_design_path(stem + ".toml", stem + ".toml"), calibrated=False)
            for f in fields:
                v = getattr(v, f)
        init.append(float(v))
    init = np.array(init)
    if np.any((init < lows) | (init > highs)):
        raise CupmechInputError(f"{spec_path}: a parameter's design value lies outside its [lower, upper] bounds")
    history = []
    # the fit starts from the uncalibrated designs: workers must not apply an earlier fit
    verification = None
    with calibration_in_force("none"):
        best, init_vals = _fit(spec, lows, highs, init, papers, scales, history, scheduler, workers, progress)
        if spec.verify_fidelity:
            best, init_vals, verification = _verify(spec, best, history[0], init_vals, papers, scales,
                                                    scheduler, workers, progress)
    params = {p.key: {"initial": float(i), "fitted": float(f), "lower": float(lo), "upper": float(hi), "unit": "SI"}
              for p, i, f, lo, hi in zip(spec.parameters, init, best["x"], lows, highs)}
    targets = {t.name: {"kind": t.kind, "gripper": t.gripper, "phi_s_deg": t.phi_s_deg, "dv_ys": t.dv_ys,
                        "dv_zs": t.dv_zs, "surface_speed": t.surface_speed, "study": t.study,
                        "trials_scale": t.trials_scale,
                        "paper": papers[t.name], "initial_model": init_vals[t.name],
                        "model": best["values"][t.name],
                        "residual": best["values"][t.name] - papers[t.name], "scale": t.scale,
                        "source": f"data/{t.table}.csv {t.row} {t.column}"} for t in spec.targets}
    result = CalibrationResult(str(spec_path), params, targets, len(history), history, spec.simulator, verification)
    write_calibration(result, Path(out) if out else data_dir() / "calibration.toml")
    return result


def _cost(values, papers, scales):
    return sum(((values[k] - papers[k]) / scales[k] if math.isfinite(values[k]) else 1e3) ** 2 for k in values)


def _verify(spec, best, start, init_vals, papers, scales, scheduler, workers, progress):
    """The fit's best point and its start point at ``spec.verify_fidelity``: keep the one with
    the lower cost there (a surrogate's optimum can sit on outcomes the reference does not
    reproduce). Returns ``(kept history entry, start values at the fit fidelity, record)``."""
    import sys

    from cupmech.study.execute import make_runner

    ref = spec.model_copy(update={"fidelity": spec.verify_fidelity})
    out = {}
    with make_runner(scheduler, workers) as runner:
        for name, h in (("fitted", best), ("initial", start)):
            ov = {p.key: float(v) for p, v in zip(spec.parameters, h["x"])}
            vals = _evaluate_targets(ref, ov, runner, (scheduler, workers))
            out[name] = {"x": list(h["x"]), "values": vals, "cost": _cost(vals, papers, scales),
                         "fit_values": h["values"], "fit_cost": h["cost"]}
            if progress:
                sys.stderr.write(f"calibrate: verify {name} at {spec.verify_fidelity}: cost {out[name]['cost']:.4g}  "
                                 + " ".join(f"{k}={v:.4g}" for k, v in vals.items()) + "\n")
    kept = "fitted" if out["fitted"]["cost"] <= out["initial"]["cost"] else "initial"
    record = {"fidelity": spec.verify_fidelity, "kept": kept, "fitted": out["fitted"], "initial": out["initial"]}
    return (best if kept == "fitted" else start), init_vals, record


def _fit(spec, lows, highs, init, papers, scales, history, scheduler, workers, progress):
    import sys

    import numpy as np
    from scipy.optimize import minimize

    from cupmech.study.execute import make_runner

    def overrides_of(x):
        return {p.key: float(v) for p, v in zip(spec.parameters, x)}

    with make_runner(scheduler, workers) as runner:
        def objective(u):
            x = lows + np.clip(u, 0, 1) * (highs - lows)
            vals = _evaluate_targets(spec, overrides_of(x), runner, (scheduler, workers))
            cost = _cost(vals, papers, scales)
            history.append({"x": x.tolist(), "values": vals, "cost": cost})
            if progress:
                sys.stderr.write(f"calibrate: eval {len(history):3d} cost {cost:9.4g}  "
                                 + " ".join(f"{k}={v:.4g}" for k, v in vals.items()) + "\n")
            return cost

        u0 = (init - lows) / np.where(highs > lows, highs - lows, 1.0)
        objective(u0)
        if len(spec.parameters):
            # outcome-based targets are piecewise constant in the parameters: a coarse grid over the
            # normalised box first (so a flat start cannot stall the simplex), then Nelder-Mead from
            # the best point with the remaining evaluations
            import itertools

            levels = np.linspace(0.0, 1.0, spec.grid_levels) if spec.grid_levels > 1 else np.array([])
            for u in itertools.product(levels, repeat=len(u0)):
                if len(history) >= spec.max_evaluations:
                    break
                objective(np.array(u))
            best_u = (np.array(min(history, key=lambda h: h["cost"])["x"]) - lows) / np.where(highs > lows, highs - lows, 1.0)
            left = spec.max_evaluations - len(history)
            if left > len(u0):
                minimize(objective, best_u, method="Nelder-Mead", bounds=[(0, 1)] * len(u0),
                         options={"maxfev": left, "xatol": 1e-3, "fatol": 1e-3, "initial_simplex": _simplex(best_u)})
    best = min(history, key=lambda h: h["cost"])
    return best, history[0]["values"]


def _simplex(u0):
    import numpy as np

    n = len(u0)
    pts = [np.array(u0, float)]
    for i in range(n):
        e = np.array(u0, float)
        e[i] = e[i] + 0.25 if e[i] <= 0.75 else e[i] - 0.25
        pts.append(e)
    return np.array(pts)


def write_calibration(result: CalibrationResult, path: Path) -> None:
    """Write the calibration file atomically (TOML)."""
    from cupmech.study.store import atomic_write_text

    from cupmech.study.calibrate_campaign import version_header

    campaign = any(t["kind"].startswith("campaign_") for t in result.targets.values())
    lines = [
        "# Written by `cupmech calibrate` - do not edit by hand; re-run the calibration instead.",
        f"# spec: {result.spec_path}",
        f"# date: {_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')}",
        *version_header(result.simulator, campaign),
        f"evaluations = {result.evaluations}",
        "",
        "# Fitted parameters (SI). Keys are '<design file stem>:<section>.<key>'; the loaders apply them.",
        "[parameters]",
    ]
    src = f"fitted by cupmech calibrate {Path(result.spec_path).name} to {', '.join(result.targets)}"
    for key, p in result.parameters.items():
        lines.append(f'"{key}" = {{ value = {p["fitted"]:.9g}, initial = {p["initial"]:.9g}, '
                     f'lower = {p["lower"]:.9g}, upper = {p["upper"]:.9g}, source = "{src}" }}')
    lines += ["", "# Calibration targets: these are NOT predictions of the model.", "[targets]"]
    for name, t in result.targets.items():
        def f(v):
            return "nan" if not math.isfinite(v) else f"{v:.6g}"
        if t["kind"].startswith("campaign_"):
            where = f'study = "{t["study"]}", trials_scale = {t["trials_scale"]}'
        else:
            where = (f'phi_s_deg = {t["phi_s_deg"]:g}, dv_ys = {t["dv_ys"]:g}, dv_zs = {t["dv_zs"]:g}, '
                     f'surface_speed = {t["surface_speed"]:g}')
        lines.append(f'{name} = {{ kind = "{t["kind"]}", gripper = "{t["gripper"]}", {where}, '
                     f'paper = {f(t["paper"])}, initial_model = {f(t["initial_model"])}, '
                     f'model = {f(t["model"])}, residual = {f(t["residual"])}, scale = {t["scale"]:g}, source = "{t["source"]}" }}')
    v = result.verification
    if v:
        lines += ["", f"# Verification at fidelity {v['fidelity']}: the fit's best point and its start point evaluated again;",
                  f"# the one with the lower cost there is kept ({v['kept']}).", "[verification]",
                  f'fidelity = "{v["fidelity"]}"', f'kept = "{v["kept"]}"']
        def table(values):
            return ", ".join(f"{k} = {x:.6g}" if math.isfinite(x) else f"{k} = nan" for k, x in values.items())

        for name in ("fitted", "initial"):
            e = v[name]
            lines.append(f"{name} = {{ x = [{', '.join(f'{x:.9g}' for x in e['x'])}], cost = {e['cost']:.6g}, "
                         f"values = {{ {table(e['values'])} }}, fit_cost = {e['fit_cost']:.6g}, "
                         f"fit_values = {{ {table(e['fit_values'])} }} }}")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, "\n".join(lines) + "\n")
