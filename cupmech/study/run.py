"""Run a study: sample, simulate (resumably), consolidate, summarise, plot.

:func:`run_study` is the library entry point used by ``cupmech map`` (and by calibration and
the reproduction report). It writes into ``DIR``:

* ``points.parquet`` — one row per simulated point, in a deterministic order (design, condition,
  sweep, grid index): identifiers, all inputs in SI, the grid indices, the simulator's outcome,
  mode and metrics, the point's seed and the model version (see :data:`POINT_COLUMNS`);
* ``summary.json`` — per design and condition the feasibility rectangle, the attitude window
  and the planner's terminal conditions (``docs/summary_schema.md``);
* ``plots/*.png`` and ``plots/*.svg`` (unless disabled); ``maps/*.nc`` when the study asks for
  netCDF grids;
* ``study.json`` and ``points.d/`` — the resumable store (:mod:`cupmech.study.store`).

Determinism: every point's seed is derived from the study seed and the point's physical inputs
(design, overrides, φ_s, ν_s, ΔV_Ys, ΔV_Zs, φ_e), never from its position in a queue, so the
results are the same for any worker count, scheduler or completion order. Only
``wall_time_s`` (and the ``run`` block of the summary) differ between runs.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from cupmech.errors import CupmechInputError
from cupmech.study.schema import SWEEP_AXES, Study, load_study

__all__ = ["run_study", "StudyRun", "POINT_COLUMNS", "RESULT_COLUMNS", "point_seed", "point_id",
           "summarize", "study_tasks"]

#: identifier and input columns of points.parquet, in order (SI units; override columns follow)
POINT_COLUMNS = ("point_id", "design", "design_name", "design_file", "condition", "sweep",
                 "phi_s", "surface_speed", "dv_ys", "dv_zs", "phi_e", "i_dv_zs", "i_dv_ys", "i_phi_e", "fidelity")
#: result columns that come first (the simulator's other scalar keys follow, sorted)
RESULT_COLUMNS = ("outcome", "mode", "cup", "peak_normal_force_N", "activation_time_s", "seal_time_s",
                  "min_pressure_Pa", "slider_angle_max_deg")
_TAIL = ("wall_time_s", "seed", "model_version")
_META = {"point_id", "seed", "model_version", "fingerprint", "wall_time_s", "_inputs"}


def _num(x: float) -> str:
    return format(float(x), ".12g")


def point_seed(study_seed: int, design_name: str, overrides: dict, inputs: dict) -> int:
    """Seed of one point: a 32-bit hash of the study seed and the point's physical inputs.

    Parameters
    ----------
    study_seed : int
        The study's ``seed``.
    design_name : str
        The gripper design's ``name``.
    overrides : dict
        Parameter overrides of the point [SI].
    inputs : dict
        ``phi_s``, ``surface_speed``, ``dv_ys``, ``dv_zs``, ``phi_e`` [SI].

    Returns
    -------
    int
        In [0, 2**32 - 1]; independent of scheduling order and worker count.
    """
    payload = json.dumps([int(study_seed), design_name, sorted((k, _num(v)) for k, v in overrides.items()),
                          [_num(inputs[k]) for k in ("phi_s", "surface_speed", "dv_ys", "dv_zs", "phi_e")]])
    return int(hashlib.sha256(payload.encode()).hexdigest()[:8], 16)


def point_id(design_key: str, condition_key: str, sweep_name: str, idx: tuple[int, ...], inputs: dict) -> str:
    """Stable identifier of a point of a study (design, condition, sweep, grid index, inputs)."""
    payload = json.dumps([design_key, condition_key, sweep_name, list(idx),
                          [_num(inputs[k]) for k in ("phi_s", "surface_speed", "dv_ys", "dv_zs", "phi_e")]])
    return hashlib.sha256(payload.encode()).hexdigest()[:24]


@dataclass
class _Map:
    """One sweep of one (design, condition): its sampler and point bookkeeping."""

    design: object
    condition: object
    sweep: object
    sampler: object
    ids: dict = field(default_factory=dict)  # idx -> point_id

    def inputs(self, idx) -> dict:
        d = self.sweep.inputs(idx)
        return {"phi_s": self.condition.phi_s, "surface_speed": self.condition.surface_speed,
                "dv_ys": d["dv_ys"], "dv_zs": d["dv_zs"], "phi_e": d["phi_e"]}

    def pid(self, idx) -> str:
        p = self.ids.get(idx)
        if p is None:
            p = point_id(self.design.key, self.condition.key, self.sweep.name, idx, self.inputs(idx))
            self.ids[idx] = p
        return p

    def labels(self, known: dict) -> dict:
        out = {}
        for idx, pid in self.ids.items():
            rec = known.get(pid)
            if rec is not None:
                out[idx] = rec["outcome"]
        return out


def _maps(study: Study, known: dict) -> list[_Map]:
    from cupmech.study.sampling import dense_points, sampler_for

    maps = []
    for d, c in study.cases():
        for s in study.sweeps:
            m = _Map(d, c, s, sampler_for(s))
            for idx in dense_points(s.shape):  # register ids so stored points are recognised
                m.pid(idx)
            maps.append(m)
    return maps


def _task(study: Study, m: _Map, idx) -> dict:
    inp = m.inputs(idx)
    t = {"point_id": m.pid(idx), "simulator": study.simulator, "gripper": m.design.path,
         **inp, "fidelity": study.fidelity, "overrides": dict(m.design.overrides),
         "seed": point_seed(study.seed, m.design.name, m.design.overrides, inp)}
    for k, v in study.aux_files.items():
        t[k] = v
    return t


def study_tasks(study: Study) -> list[dict]:
    """Every point task of the study's first round (dense sweeps: all points), for inspection."""
    maps = _maps(study, {})
    return [_task(study, m, idx) for m in maps for idx in m.sampler.pending({})]


def _record(study: Study, m: _Map, idx, res: dict) -> dict:
    inp = m.inputs(idx)
    rec = {k: v for k, v in res.items()}
    rec["_inputs"] = {
        "design": m.design.key, "design_name": m.design.name, "design_file": Path(m.design.path).name,
        "condition": m.condition.key, "sweep": m.sweep.name, **inp,
        **{f"i_{a}": (int(idx[m.sweep.axis_names.index(a)]) if a in m.sweep.axis_names else -1) for a in SWEEP_AXES},
        "fidelity": study.fidelity, "overrides": dict(m.design.overrides),
    }
    return rec


@dataclass
class StudyRun:
    """What :func:`run_study` did and wrote.

    Attributes
    ----------
    out : pathlib.Path
        Output directory.
    points_path, summary_path : pathlib.Path
        ``points.parquet`` and ``summary.json``.
    n_points : int
        Rows of points.parquet (simulated points of the study).
    n_simulated : int
        Points simulated by this call (the rest were reused from the store).
    n_reused : int
        Points found finished in the store.
    wall_time_s : float
        Wall time of this call [s].
    runner : str
        Where the points ran (or ``"none"`` when nothing was left to simulate).
    summary : dict
        The content of summary.json.
    plots : list of pathlib.Path
        Plot files written.
    """

    out: Path
    points_path: Path
    summary_path: Path
    n_points: int
    n_simulated: int
    n_reused: int
    wall_time_s: float
    runner: str
    summary: dict
    plots: list = field(default_factory=list)
    maps: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"out": str(self.out), "points": str(self.points_path), "summary": str(self.summary_path),
                "n_points": self.n_points, "n_simulated": self.n_simulated, "n_reused": self.n_reused,
                "wall_time_s": self.wall_time_s, "runner": self.runner,
                "plots": [str(p) for p in self.plots], "maps": [str(p) for p in self.maps]}


def _progress_bar(progress, total: int, initial: int, desc: str):
    from tqdm import tqdm

    disable = None if progress is None else (not progress)
    return tqdm(total=total, initial=initial, desc=desc, unit="pt", file=sys.stderr, disable=disable,
                dynamic_ncols=True, smoothing=0.1)


def run_study(path, out, scheduler: str | None = None, workers: int | None = None, fresh: bool = False,
              progress: bool | None = None, plots: bool | None = None, runner=None) -> StudyRun:
    """Run (or resume) a study and write its results into ``out``.

    Parameters
    ----------
    path : str, pathlib.Path or Study
        Study file (``studies/*.toml``) or an already loaded :class:`~cupmech.study.schema.Study`.
    out : str or pathlib.Path
        Output directory; created if missing. Finished points found there are reused.
    scheduler : str, optional
        None (local process pool), ``"local"`` (Dask LocalCluster) or ``"tcp://HOST:PORT"``.
    workers : int, optional
        Worker processes (default one per core).
    fresh : bool
        Discard results of a different study or model version in ``out`` instead of refusing.
    progress : bool, optional
        Progress bar with ETA on stderr (default: when stderr is a terminal).
    plots : bool, optional
        Write plots (default: the study's ``outputs.plots``).
    runner : cupmech.study.execute.Runner, optional
        An open runner to use instead of making one from ``scheduler`` / ``workers`` (it is
        left open, so several studies can share one pool or cluster).

    Returns
    -------
    StudyRun

    Raises
    ------
    CupmechInputError
        Bad study file or arguments, or ``out`` holds another study / model version.
    RuntimeError
        A point's simulation raised (the finished points stay in the store).
    """
    from cupmech.study.execute import parse_scheduler, simulator_model_version
    from cupmech.study.store import PointStore

    t0 = time.perf_counter()
    study = path if isinstance(path, Study) else load_study(path)
    parse_scheduler(scheduler)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise CupmechInputError(f"--workers: must be an integer >= 1, got {workers!r}")
    model_version = simulator_model_version(study.simulator)
    with PointStore(out, study.name, study.fingerprint(), model_version, fresh=fresh) as store:
        return _run(study, store, model_version, scheduler, workers, progress, plots, t0, runner)


def _run(study, store, model_version, scheduler, workers, progress, plots, t0, shared=None) -> StudyRun:
    from cupmech.study.execute import make_runner

    known = store.load()
    lip_laws = _lip_laws(study, shared, progress, scheduler, workers)
    maps = _maps(study, known)
    all_ids = {p for m in maps for p in m.ids.values()}
    n_reused = sum(1 for p in known if p in all_ids)
    n_new = 0
    runner = None
    bar = None
    try:
        while True:
            round_tasks, where = [], {}
            for m in maps:
                for idx in m.sampler.pending(m.labels(known)):
                    t = _task(study, m, idx)
                    round_tasks.append(t)
                    where[t["point_id"]] = (m, idx)
            if not round_tasks:
                break
            if runner is None:
                runner = shared if shared is not None else make_runner(scheduler, workers)
                runner.__enter__()
                bar = _progress_bar(progress, n_reused, n_reused, study.name)
            bar.total += len(round_tasks)
            bar.refresh()

            def on_result(res, where=where):
                nonlocal n_new
                m, idx = where[res["point_id"]]
                rec = _record(study, m, idx, res)
                if str(rec.get("model_version")) != model_version:
                    raise RuntimeError(f"point {res['point_id']}: simulator reported model version "
                                       f"{rec.get('model_version')!r}, expected {model_version!r}")
                store.put(rec)
                known[rec["point_id"]] = rec
                n_new += 1
                bar.update(1)

            runner.run(round_tasks, on_result)
    finally:
        if bar is not None:
            bar.close()
        if runner is not None and shared is None:
            runner.close()
    runner_desc = runner.describe() if runner is not None else "none"

    df = points_frame(study, maps, known)
    points_path = store.write_table(df)
    summary = summarize(study, df, model_version)
    if lip_laws:
        summary["lip_laws"] = lip_laws
    summary["run"] = {"n_points": int(len(df)), "n_simulated": n_new, "n_reused": n_reused, "runner": runner_desc,
                      "wall_time_s": time.perf_counter() - t0}
    summary_path = store.out / "summary.json"
    from cupmech.cli._common import to_jsonable
    from cupmech.study.store import atomic_write_text

    atomic_write_text(summary_path, json.dumps(to_jsonable(summary), indent=2) + "\n")
    written = []
    if study.plots if plots is None else plots:
        written = write_plots(study, df, summary, store.out / "plots")
    maps_written = []
    if study.netcdf:
        from cupmech.export.gridmap import write_study_maps

        maps_written = write_study_maps(study, df, store.out / "maps")
    return StudyRun(store.out, points_path, summary_path, int(len(df)), n_new, n_reused,
                    time.perf_counter() - t0, runner_desc, summary, written, maps_written)


def _lip_laws(study, shared, progress, scheduler=None, workers=None) -> dict:
    """Fit the lip laws the study's reduced designs need and lack (:mod:`cupmech.model.liplaw`)
    before their points run (on ``shared``, else a runner of their own from ``scheduler`` / ``workers``); returns ``{design key:
    law record}`` of the designs whose lip is not the default table's."""
    from cupmech.study.schema import DEFAULT_SIMULATOR

    if study.fidelity != "reduced" or study.simulator != DEFAULT_SIMULATOR:
        return {}
    from cupmech.model import liplaw

    aux = {k: study.aux_files.get(k) for k in ("quadrotor", "pneumatics", "surface", "model")}
    designs = [liplaw.designs_of(d.path, overrides=d.overrides, **aux) for d in study.designs]
    laws = liplaw.ensure_lip_laws(designs, runner=shared, progress=progress, scheduler=scheduler, workers=workers)
    for d, law in zip(study.designs, laws):
        if law.failed:
            raise CupmechInputError(f"design {d.key!r}: no lip law can be fitted to its lip: {law.failed}")
    return {d.key: law.to_dict() for d, law in zip(study.designs, laws) if law.key != "default"}


# ----------------------------------------------------------------------------- consolidation
def points_frame(study: Study, maps: list, known: dict):
    """The points table (one row per simulated point) in deterministic order."""
    import pandas as pd

    ovr_keys = sorted({k for d in study.designs for k in d.overrides})
    rows = []
    extra_keys: set[str] = set()
    for m in maps:
        for idx in sorted(m.ids):
            rec = known.get(m.ids[idx])
            if rec is None:
                continue
            inp = rec["_inputs"]
            row = {c: inp.get(c) for c in POINT_COLUMNS if c != "point_id"}
            row["point_id"] = rec["point_id"]
            for k in ovr_keys:
                row[k] = inp["overrides"].get(k, math.nan)
            for k, v in rec.items():
                if k in _META or k in row:
                    continue
                if isinstance(v, (dict, list, tuple)):
                    v = json.dumps(v, sort_keys=True)
                row[k] = v
                if k not in RESULT_COLUMNS:
                    extra_keys.add(k)
            row["wall_time_s"] = rec.get("wall_time_s")
            row["seed"] = rec["seed"]
            row["model_version"] = str(rec["model_version"])
            rows.append(row)
    cols = list(POINT_COLUMNS) + ovr_keys + list(RESULT_COLUMNS) + sorted(extra_keys) + list(_TAIL)
    df = pd.DataFrame(rows, columns=cols)
    for c in ("i_dv_zs", "i_dv_ys", "i_phi_e", "seed"):
        df[c] = df[c].astype("int64")
    return df


# ----------------------------------------------------------------------------- summary
def _case_rows(df, design_key: str, condition_key: str, sweeps: list[str]):
    return df[(df["design"] == design_key) & (df["condition"] == condition_key) & (df["sweep"].isin(sweeps))]


def _counts(rows) -> dict:
    vc = rows["outcome"].value_counts()
    return {o: int(vc.get(o, 0)) for o in ("success", "v_failure", "a_failure", "diverged")}


def _range_limited(rect, rows) -> list[str]:
    """Sides of ``rect`` lying on the edge of the sampled range (the map did not reach a failure there)."""
    if rect is None or not len(rows):
        return []
    out = []
    for side, col, fn in (("dv_zs_min", "dv_zs", min), ("dv_zs_max", "dv_zs", max),
                          ("dv_ys_min", "dv_ys", min), ("dv_ys_max", "dv_ys", max)):
        if getattr(rect, side) == fn(rows[col]):
            out.append(side)
    return out


def _axis_info(sweep) -> dict:
    out = {}
    for a in sweep.axes:
        v = a.values
        steps = [b - c for c, b in zip(v, v[1:])]
        out[a.name] = {"min": v[0], "max": v[-1], "num": len(v), "max_step": max(steps) if steps else 0.0,
                       "unit": "rad" if a.name == "phi_e" else "m/s", "file_unit": a.unit}
    return out


def summarize(study: Study, df, model_version: str) -> dict:
    """Build the summary (``docs/summary_schema.md``) from the points table.

    Parameters
    ----------
    study : Study
    df : pandas.DataFrame
        The points table of :func:`run_study` (``points.parquet``).
    model_version : str

    Returns
    -------
    dict
        JSON-ready summary; the rectangle of ``summary["designs"][d][c]`` is
        ``feasibility_rectangle`` of the rows of design ``d``, condition ``c`` and the sweeps
        listed in its ``rectangle_points["sweeps"]``.
    """
    from cupmech import __version__
    from cupmech.classify import attitude_window, feasibility_rectangle, recommend_terminal_velocity
    from cupmech.physics.terminal import terminal_states

    vel = [s.name for s in study.sweeps if s.varies_velocity]
    att = [s.name for s in study.sweeps if s.varies_attitude]
    designs: dict = {}
    for d, c in study.cases():
        entry = {"design": d.name, "design_file": Path(d.path).name, "overrides": dict(d.overrides),
                 "variant": dict(d.variant), "condition": c.to_dict()}
        rect = None
        if vel:
            rows = _case_rows(df, d.key, c.key, vel)
            rect = feasibility_rectangle(rows)
            entry["rectangle"] = rect.to_dict() if rect is not None else None
            entry["rectangle_points"] = {"sweeps": vel, "n": int(len(rows)), "counts": _counts(rows),
                                         "limited_by_range": _range_limited(rect, rows)}
        else:
            entry["rectangle"] = None
            entry["rectangle_points"] = None
        if att:
            rows = _case_rows(df, d.key, c.key, att)
            win = attitude_window(rows, nominal=0.0)
            entry["attitude_window"] = win.to_dict() if win is not None else None
            entry["attitude_points"] = {"sweeps": att, "n": int(len(rows)), "counts": _counts(rows), "nominal": 0.0}
        else:
            entry["attitude_window"] = None
            entry["attitude_points"] = None
        if rect is not None:
            z, y, margin = recommend_terminal_velocity(rect, _case_rows(df, d.key, c.key, vel))
            states = terminal_states(c.phi_s, c.surface, y, z, c.l_zs).to_dict()
            entry["terminal"] = {"dv_ys": y, "dv_zs": z, "margin": margin, "l_zs": c.l_zs,
                                 "surface": dict(zip(("y", "z", "vy", "vz"), c.surface)), "states": states}
        else:
            entry["terminal"] = None
        designs.setdefault(d.key, {})[c.key] = entry
    return {
        "schema": "cupmech.summary/1",
        "study": {"name": study.name, "description": study.description, "file": study.path,
                  "fingerprint": study.fingerprint(), "seed": study.seed, "fidelity": study.fidelity,
                  "simulator": study.simulator},
        "model_version": model_version,
        "cupmech_version": __version__,
        "sweeps": [{"name": s.name, "sampling": s.sampling, "coarse": s.coarse if s.sampling == "adaptive" else None,
                    "role": [r for r, ok in (("rectangle", s.varies_velocity), ("attitude_window", s.varies_attitude)) if ok],
                    "axes": _axis_info(s), "fixed": dict(s.fixed)} for s in study.sweeps],
        "design_axes": {a.name: {"values": list(a.values), "file_unit": a.unit} for a in study.design_axes},
        "designs": designs,
    }


# ----------------------------------------------------------------------------- plots
def _slug(s: str) -> str:
    import re

    s = re.sub(r"[^A-Za-z0-9.+-]+", "_", s.lower()).strip("_")
    return s or "x"


def write_plots(study: Study, df, summary: dict, folder: Path) -> list[Path]:
    """Velocity maps, attitude windows and design-study curves as PNG + SVG in ``folder``."""
    from cupmech.export import plots as P

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    vel = [s.name for s in study.sweeps if s.varies_velocity]
    att = [s.name for s in study.sweeps if s.varies_attitude]
    designs = summary["designs"]
    cond_keys = list(dict.fromkeys(c.key for _, c in study.cases()))
    for ck in cond_keys:
        case_designs = [d for d, c in study.cases() if c.key == ck]
        if vel:
            for d in case_designs:
                rows = _case_rows(df, d.key, ck, vel)
                fig = P.new_figure(figsize=(5.0, 4.2))
                ax = fig.add_subplot(1, 1, 1)
                P.plot_velocity_map(rows, designs[d.key][ck]["rectangle"], ax=ax,
                                    title=f"{d.key}, {ck}", color=P.design_color(d.name))
                written += P.save_figure(fig, folder / f"velocity_{_slug(d.key)}_{_slug(ck)}")
            if len(case_designs) > 1 and not study.design_axes:
                fig = P.new_figure(figsize=(4.6 * len(case_designs), 4.2))
                axes = [fig.add_subplot(1, len(case_designs), i + 1) for i in range(len(case_designs))]
                for i, (ax, d) in enumerate(zip(axes, case_designs)):
                    rows = _case_rows(df, d.key, ck, vel)
                    P.plot_velocity_map(rows, designs[d.key][ck]["rectangle"], ax=ax,
                                        title=f"({chr(97 + i)}) {d.key}", color=P.design_color(d.name))
                written += P.save_figure(fig, folder / f"velocity_compare_{_slug(ck)}")
        if att:
            fig = P.new_figure(figsize=(6.0, 1.0 + 0.55 * len(case_designs)))
            ax = fig.add_subplot(1, 1, 1)
            groups = {d.key: _case_rows(df, d.key, ck, att) for d in case_designs}
            windows = {d.key: designs[d.key][ck]["attitude_window"] for d in case_designs}
            P.plot_attitude_windows(groups, windows, ax=ax, title=f"attitude window, {ck}")
            written += P.save_figure(fig, folder / f"attitude_{_slug(ck)}")
        if study.design_axes:
            quantities = (["rectangle"] if vel else []) + (["window"] if att else [])
            for a in study.design_axes:
                fig = P.new_figure(figsize=(6.0, 3.6 * len(quantities)))
                for i, q in enumerate(quantities):
                    ax = fig.add_subplot(len(quantities), 1, i + 1)
                    P.plot_design_study(summary, a.name, quantity=q, condition=ck, ax=ax, factor=a.factor, unit=a.unit)
                written += P.save_figure(fig, folder / f"design_{_slug(a.name.rpartition('.')[2])}_{_slug(ck)}")
    return written
