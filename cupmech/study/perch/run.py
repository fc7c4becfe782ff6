"""Running a perch study: nominal flights, the trials on the study runner, the resumable store, the outputs.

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

``run_perch_study(..., trials_scale=K)`` (``--trials-scale K``) runs trials ``0 … K·n − 1`` of a
configuration of ``n`` trials; K is not part of the fingerprint, so runs with different K share
``DIR`` and reuse each other's trials.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from cupmech.errors import CupmechInputError
from cupmech.study.perch.disturbances import stream_seed
from cupmech.study.perch.offset import nominal_block
from cupmech.study.perch.parse import load_perch_study
from cupmech.study.perch.report import write_report
from cupmech.study.perch.schema import PerchStudy
from cupmech.study.perch.statistics import study_campaign, summarize
from cupmech.study.perch.trial import check_trials_scale, make_trials, trial_model_version

__all__ = ["PerchRun", "run_perch_study"]

#: the runner's simulator of one trial (:func:`cupmech.study.perch.trial.perch_trial`)
_SIMULATOR = "cupmech.study.perch:perch_trial"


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
        K in [1, 1000]: each configuration runs K times its trial count
        (:func:`~cupmech.study.perch.trial.make_trials`); the trials of another K found in ``out``
        are reused (same study fingerprint).
    plots : bool, optional
        Write the campaign figures into ``out/plots`` (default: when matplotlib is installed).

    Returns
    -------
    PerchRun
    """
    from cupmech.study.execute import parse_scheduler
    from cupmech.study.store import PointStore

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
        nominal = _nominal(store.out / "nominal.json", study, fp, mv)
        trials = make_trials(study, {k: v["l_zs_used"] for k, v in nominal.items()}, trials_scale)
        tasks = _tasks(study, trials, store.load())
        n_reused = len(trials) - len(tasks)
        runner_desc = _run_tasks(tasks, store, study.name, len(trials), n_reused, scheduler, workers, progress)
        df = _trials_frame(_records(study, trials, store.load()))
        trials_path = store.write_table(df, "trials.parquet")
        run = {"n_simulated": len(tasks), "n_reused": n_reused, "runner": runner_desc,
               "wall_time_s": time.perf_counter() - t0}
        summary, summary_path, report_path = _write_outputs(study, df, nominal, run, trials_scale, store.out, plots)
        return PerchRun(store.out, trials_path, summary_path, report_path, len(df), len(tasks), n_reused,
                        run["wall_time_s"], runner_desc, summary)
    finally:
        store.close()  # releases the directory lock


def _nominal(nom_path: Path, study: PerchStudy, fp: str, mv: str) -> dict:
    """Nominal flights and l_zs calibration (cheap, deterministic; cached in ``nominal.json``)."""
    from cupmech.study.store import atomic_write_text

    if nom_path.is_file():
        try:
            cached = json.loads(nom_path.read_text())
            if cached.get("fingerprint") == fp and cached.get("model_version") == mv:
                return cached["configurations"]
        except (OSError, ValueError, KeyError):
            pass
    nominal = nominal_block(study)
    atomic_write_text(nom_path, json.dumps({"fingerprint": fp, "model_version": mv, "configurations": nominal},
                                           indent=1, allow_nan=False, default=_json_default) + "\n")
    return nominal


def _point_id(t) -> str:
    return f"{t.config['key']}-{t.index:05d}"


def _tasks(study: PerchStudy, trials: list, known: dict) -> list[dict]:
    """Runner tasks of the trials not found in the store (``known``)."""
    tasks = []
    for t in trials:
        pid = _point_id(t)
        if pid in known:
            continue
        c = t.config
        tasks.append({"point_id": pid, "simulator": _SIMULATOR, "gripper": t,
                      "phi_s": c["phi_s"], "dv_ys": c["dv_ys"], "dv_zs": c["dv_zs"], "phi_e": 0.0,
                      "seed": stream_seed(study.seed, t.index, "trial") & 0xFFFFFFFF})
    return tasks


def _run_tasks(tasks: list, store, name: str, total: int, n_reused: int, scheduler, workers, progress) -> str:
    """Run ``tasks`` on the study runner, each result into ``store``; the runner's description ("none": no task)."""
    from cupmech.study.execute import make_runner

    if not tasks:
        return "none"
    bar = None
    if progress is None:
        progress = sys.stderr.isatty()
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=n_reused, desc=name, unit="trial", file=sys.stderr, dynamic_ncols=True)

    def on_result(rec):
        store.put(rec)
        if bar is not None:
            bar.update(1)

    try:
        with make_runner(scheduler, workers if workers is not None else min(len(tasks), _default_workers())) as runner:
            desc = runner.describe()
            runner.run(tasks, on_result)
    finally:
        if bar is not None:
            bar.close()
    return desc


def _records(study: PerchStudy, trials: list, recs: dict) -> list[dict]:
    """The stored records of ``trials`` with their configuration's position (``config_order``)."""
    order = {c.key: i for i, c in enumerate(study.configurations)}
    wanted = {_point_id(t) for t in trials}
    return [{**r, "config_order": order.get(r["config"], 10**6)} for pid, r in recs.items() if pid in wanted]


def _trials_frame(recs: list[dict]):
    import pandas as pd

    df = pd.DataFrame(recs)
    if len(df):
        df = df.sort_values(["config_order", "trial"]).drop(columns=["config_order", "fingerprint"], errors="ignore")
    return df.reset_index(drop=True)


def _write_outputs(study: PerchStudy, df, nominal: dict, run: dict, trials_scale: int, out: Path, plots):
    """Campaign figures, ``summary.json`` and ``report.md``: ``(summary, summary path, report path)``."""
    from cupmech.study.store import atomic_write_text

    campaign = study_campaign(study, df, trials_scale)
    figures = _campaign_plots(campaign, out / "plots", plots)
    summary = summarize(study, df, nominal, run, trials_scale, campaign)
    summary["plots"] = [str(p.relative_to(out)) for p in figures]
    summary_path = out / "summary.json"
    atomic_write_text(summary_path, json.dumps(summary, indent=1, allow_nan=False, default=_json_default) + "\n")
    return summary, summary_path, write_report(summary, out / "report.md")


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
