"""Validation points and their runs, shared by the tools of :mod:`cupmech.validate`.

* the validation box and its fixed-seed Latin hypercube (:func:`validation_set`);
* study-runner tasks (:func:`cupmech.study.execute.run_point`) for new points
  (:func:`make_tasks`, point id ``gripper/index/fidelity<tag>``) and for the stored rows of an
  earlier agreement run (:func:`row_task`, point id ``gripper/index/tag-seedS``, :func:`row_id`);
* the stored sets of an earlier run's JSON (:func:`stored_sets`);
* the runner with a progress line per impact (:func:`run_tasks`) and its resumable form with an
  append-only JSON-lines log (:func:`run_logged`, :func:`read_log`);
* the machine description written beside the figures (:func:`cpu_name`, :func:`load_average`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

from cupmech.errors import CupmechInputError

__all__ = [
    "SIMULATOR", "BOX_LO", "BOX_HI", "GRIPPERS", "results_dir", "validation_set", "make_tasks", "stored_sets",
    "row_id", "row_task", "run_tasks", "read_log", "run_logged", "task_key", "run_resumable", "partial_log", "cpu_name",
    "load_average", "full_half_step",
]

#: simulator of every validation run ("module:function", :mod:`cupmech.study.execute`)
SIMULATOR = "cupmech.simulate:simulate_impact"
#: validation box: (dv_zs [m/s], dv_ys [m/s], phi_e [deg]) lower and upper bounds
BOX_LO = (-1.6, -1.5, -40.0)
BOX_HI = (0.0, 1.5, 40.0)
#: gripper design files of the validation sets and maps
GRIPPERS = ("md_gripper.toml", "conv_cups.toml")


def results_dir() -> Path:
    """Folder of the stored validation results, ``benchmarks/results/`` of the checkout."""
    return Path(__file__).resolve().parents[2] / "benchmarks" / "results"


def validation_set(n: int, seed: int = 3) -> list:
    """Points of a fixed-seed Latin hypercube over the validation box.

    Parameters
    ----------
    n : int
        Number of points, in [2, 100000]; one point per stratum in every dimension.
    seed : int
        Seed of :class:`scipy.stats.qmc.LatinHypercube`.

    Returns
    -------
    list of tuple
        ``(dv_zs [m/s], dv_ys [m/s], phi_e [deg])`` per point.
    """
    from scipy.stats import qmc

    if not (isinstance(n, int) and 2 <= n <= 100000):
        raise CupmechInputError(f"--n: must be an integer in [2, 100000], got {n!r}")
    u = qmc.LatinHypercube(d=3, seed=seed).random(n)
    pts = qmc.scale(u, BOX_LO, BOX_HI)
    return [tuple(float(v) for v in p) for p in pts]


def make_tasks(points, grippers=GRIPPERS, *, phi_s_deg: float = 70.0, lip_elements: int = 4,
               fidelities=("reduced", "full"), tag: str = "", simulator: str = SIMULATOR) -> list:
    """Study-runner tasks for every point, gripper and fidelity on a static surface.

    Parameters
    ----------
    points : sequence of tuple
        ``(dv_zs [m/s], dv_ys [m/s], phi_e [deg])``.
    grippers : sequence of str
        Gripper design files.
    phi_s_deg : float
        Surface inclination [deg].
    lip_elements : int
        ANCF elements per lip side of the full model (``model:lip.elements``; 0: design file).
    fidelities : sequence of str
        ``"reduced"`` and/or ``"full"``.
    tag : str
        Suffix of the point ids (``gripper/index/fidelity<tag>``).
    simulator : str
        Simulator ``"module:function"``.

    Returns
    -------
    list of dict
        One task per (gripper, point, fidelity); ``_index`` and ``_gripper`` (the file stem) are
        for pairing the results and are not sent to the runner.
    """
    tasks = []
    for g in grippers:
        for i, (dvz, dvy, phe) in enumerate(points):
            for fid in fidelities:
                ov = {"model:lip.elements": int(lip_elements)} if (fid == "full" and lip_elements) else {}
                tasks.append({
                    "point_id": f"{Path(g).stem}/{i:03d}/{fid}{tag}", "simulator": simulator, "gripper": g,
                    "phi_s": math.radians(phi_s_deg), "surface_speed": 0.0, "dv_ys": dvy, "dv_zs": dvz,
                    "phi_e": math.radians(phe), "fidelity": fid, "overrides": ov or None, "seed": 0,
                    "_index": i, "_gripper": Path(g).stem,
                })
    return tasks


def stored_sets(src) -> tuple[dict, dict]:
    """``(meta, {seed: rows})`` of an earlier agreement run's JSON: its main set and independent sets."""
    d = json.loads(Path(src).read_text())
    meta = d["meta"]
    sets = {meta["seed"]: d["rows"]}
    for st in d["summary"].get("holdout", {}).get("sets", []):
        sets[st["seed"]] = st["rows"]
    return meta, sets


def row_id(gripper: str, index: int, tag: str, seed: int) -> str:
    """Point id ``gripper/index/tag-seedS`` of a stored row re-run."""
    return f"{gripper}/{index:03d}/{tag}-seed{seed}"


def row_task(meta: dict, seed: int, row: dict, fidelity: str, tag: str, overrides=None, model=None,
             simulator: str = SIMULATOR) -> dict:
    """Study-runner task re-running the stored ``row`` of set ``seed`` at ``fidelity``.

    The point id is :func:`row_id`; ``overrides`` are design overrides (``{"stem:section.key":
    value}``); ``model`` is another model design file (default ``geometry/model.toml``).
    """
    extra = {"model": str(model)} if model else {}
    return {**extra, "point_id": row_id(row["gripper"], row["index"], tag, seed), "simulator": simulator,
            "gripper": f"{row['gripper']}.toml", "phi_s": math.radians(meta["phi_s_deg"]), "surface_speed": 0.0,
            "dv_ys": row["dv_ys"], "dv_zs": row["dv_zs"], "phi_e": math.radians(row["phi_e_deg"]),
            "fidelity": fidelity, "overrides": overrides or None, "seed": 0}


def run_tasks(tasks, workers: int | None = None, progress: bool = True, on_record=None) -> dict:
    """Run ``tasks`` with the study runner.

    Parameters
    ----------
    tasks : sequence of dict
        Study-runner tasks (keys starting with ``_`` are left out).
    workers : int or None
        Worker processes (None: one per core; 1: in this process).
    progress : bool
        One line per finished impact on stderr.
    on_record : callable, optional
        Called with each result as it arrives (before the progress line).

    Returns
    -------
    dict
        ``{point_id: result dict}``.
    """
    from cupmech.study.execute import make_runner

    runner = make_runner(None, workers)
    out: dict = {}
    t0 = time.perf_counter()
    clean = [{k: v for k, v in t.items() if not k.startswith("_")} for t in tasks]

    def on_result(rec):
        if on_record is not None:
            on_record(rec)
        out[rec["point_id"]] = rec
        if progress:
            print(f"  [{len(out)}/{len(clean)}] {rec['point_id']}: {rec['outcome']}/{rec['mode']} "
                  f"{rec['wall_time_s']:.2f} s ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    try:
        runner.run(clean, on_result)
    finally:
        runner.close()
    return out


def read_log(log) -> dict:
    """Finished records ``{point_id: record}`` of an append-only JSON-lines log.

    A torn last line, left by a killed run, is skipped; a point logged twice keeps its last record.
    """
    done = {}
    log = Path(log)
    if log.is_file():
        for line in log.read_text().splitlines():
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            done[rec["point_id"]] = rec
    return done


def run_logged(tasks, log, done: dict, workers: int | None, progress: bool, stamp=None) -> None:
    """Run the ``tasks`` not yet in ``done``, appending each record to ``log`` and ``done`` at once.

    Each record is flushed and fsynced as it arrives, so an interrupted run loses at most the
    impacts in flight. The log is opened for each record, so a file put in its place meanwhile
    (a ``git stash``/``checkout`` of a committed log) gets the records, not the unlinked old one.
    ``stamp(record)``: extra keys written with the record to the log (not to ``done``).
    """
    todo = [t for t in tasks if t["point_id"] not in done]
    if not todo:
        return
    log = Path(log)
    log.parent.mkdir(parents=True, exist_ok=True)
    _end_torn_line(log)

    def append(rec):
        line = dict(rec, **stamp(rec)) if stamp else rec
        with open(log, "a") as fh:
            fh.write(json.dumps(line, sort_keys=True, default=str) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        done[rec["point_id"]] = rec

    run_tasks(todo, workers, progress, on_record=append)


def task_key(task: dict) -> str:
    """Fingerprint of a study-runner task: every input its simulator gets (keys with ``_`` left out)."""
    clean = {k: v for k, v in task.items() if not k.startswith("_")}
    return hashlib.sha1(json.dumps(clean, sort_keys=True, default=str).encode()).hexdigest()[:16]


def run_resumable(tasks, log=None, workers: int | None = None, progress: bool = True) -> dict:
    """:func:`run_tasks`, resuming an interrupted run of the same ``tasks`` from the log ``log``.

    Each finished impact is appended to the JSON-lines ``log`` at once (:func:`run_logged`) with
    its task's fingerprint (:func:`task_key`); a logged record is reused only for a task with the
    same fingerprint and a simulator of the same model version, so a log of other settings or
    another model is never mixed in (its records are simulated again). The design files must not
    change between the interruption and the resume. Without ``log`` this is :func:`run_tasks`.

    Returns
    -------
    dict
        ``{point_id: result dict}`` of every task (the log's keys left out).
    """
    if log is None:
        return run_tasks(tasks, workers, progress)
    from cupmech.study.execute import simulator_model_version

    versions = {spec: simulator_model_version(spec) for spec in {t["simulator"] for t in tasks}}
    want = {t["point_id"]: (task_key(t), versions[t["simulator"]]) for t in tasks}
    done = {pid: {k: v for k, v in rec.items() if k != "task_key"} for pid, rec in read_log(log).items()
            if (rec.get("task_key"), rec.get("model_version")) == want.get(pid)}
    if progress and done:
        print(f"resuming: {len(done)} of {len(tasks)} impacts already in {log}", file=sys.stderr, flush=True)
    run_logged(tasks, log, done, workers, progress, stamp=lambda rec: {"task_key": want[rec["point_id"]][0]})
    return {t["point_id"]: done[t["point_id"]] for t in tasks}


def partial_log(out) -> Path:
    """The resume log of a run writing the output stem ``out``: ``OUT.partial.jsonl``."""
    return Path(out).with_suffix(".partial.jsonl")


def _end_torn_line(log: Path) -> None:
    """End a torn last line (a killed run's) with a newline, so the next record starts a line of its own."""
    if log.is_file() and log.stat().st_size:
        with open(log, "rb+") as fh:
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) != b"\n":
                fh.write(b"\n")


def cpu_name() -> str:
    """CPU model name from /proc/cpuinfo, else what :mod:`platform` reports."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load_average() -> float:
    """One-minute load average of the machine (NaN where the system has none)."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):  # pragma: no cover
        return float("nan")


def full_half_step() -> float:
    """Half the full model's step [s] (``ModelSolver.full_step``)."""
    from cupmech.design import load_model_params

    return 0.5 * load_model_params().solver.full_step
