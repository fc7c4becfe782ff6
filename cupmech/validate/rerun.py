"""Re-run of stored references: both models, as the code and design files are now, at every
stored row of earlier agreement runs, resumably, and a reduced-model variant judged against them.

:func:`rerun_full` re-runs the full model (e.g. after a change of its step) and the reduced
model at every stored row, and :func:`rerun_summary` compares the new outcomes. Each finished
impact is appended to a JSON-lines log at once, a re-start runs only the rest; the stored
disagreements run first, then the other rows in a fixed random order, so a partial log
estimates the agreement without bias (the flip rate of the re-run agreeing rows applied to all
of them). :func:`variant_against_rerun` runs the reduced model with another model design file at
every row and compares it and the default with the best full reference there is (the re-run full
outcome where logged, else the stored one). :func:`full_rerun_comparison` judges a change of the
full model's numerics (same physics): the re-run full rows against the stored full rows.

Run it from a separate work tree (``git worktree add``, ``PYTHONPATH`` pointing there) when the
package will be edited meanwhile: the workers read the design files as they start.
"""

from __future__ import annotations

import random
import sys
from dataclasses import dataclass, field
from pathlib import Path

from cupmech.errors import CupmechInputError
from cupmech.validate._result import Result, table
from cupmech.validate.points import SIMULATOR, read_log, row_task, run_logged, run_tasks, stored_sets
from cupmech.stats import wilson_interval
from cupmech.validate.stats import METRICS, agreement, confusion, metric_differences, quantile

__all__ = ["RerunSummary", "VariantComparison", "FullRerunComparison", "rerun_full", "rerun_summary",
           "variant_against_rerun", "full_rerun_comparison"]

_COUNTS = ("n", "finished", "dis_n", "dis_done", "dis_now_agree", "agree_done", "agree_now_disagree")


def _rerun_rows(srcs, simulator: str = SIMULATOR):
    """``(source, seed, row, reduced task, full task)`` for every stored row of the runs ``srcs``."""
    for src in srcs:
        meta, sets = stored_sets(Path(src))
        ov = {"model:lip.elements": meta["lip_elements"]} if meta.get("lip_elements") else None
        for sd, rows in sets.items():
            for r in rows:
                yield (src, sd, r, row_task(meta, sd, r, "reduced", "reduced", simulator=simulator),
                       row_task(meta, sd, r, "full", "full", ov, simulator=simulator))


def _rerun_order(rows, done: dict, order_seed: int = 0):
    """Full tasks of ``rows`` (:func:`_rerun_rows`): those whose re-run reduced outcome (in ``done``)
    differs from the stored full one, and the others in the fixed random order of the re-run."""
    first = [full for _, _, r, red, full in rows if done[red["point_id"]]["outcome"] != r["full_outcome"]]
    rest = [full for _, _, r, red, full in rows if done[red["point_id"]]["outcome"] == r["full_outcome"]]
    random.Random(order_seed).shuffle(rest)
    return first, rest


def rerun_full(srcs, log, workers: int | None = None, order_seed: int = 0, progress: bool = True,
               prioritise=(), simulator: str = SIMULATOR) -> dict:
    """Re-run both fidelities at every stored row of the earlier runs ``srcs``, resumably.

    Parameters
    ----------
    srcs : sequence of path-like
        Earlier agreement runs' JSONs.
    log : path-like
        Append-only JSON-lines log of finished impacts (resumed from; a log of another model
        version is refused).
    workers : int or None
        Worker processes (None: one per core).
    order_seed : int
        Seed of the random order of the agreeing rows.
    progress : bool
        Progress lines on stderr.
    prioritise : sequence of str
        Full point ids to run before all others (e.g. the rows where a reduced variant changes
        the outcome); the random sample then counts the rest only.
    simulator : str
        Simulator ``"module:function"``.

    Returns
    -------
    dict
        ``{point_id: record}`` of every finished impact. Order: all reduced impacts (cheap),
        then the full impacts of the prioritised rows and of the rows where the reduced outcome
        differs from the stored full one, then the others in the fixed random order.
    """
    from cupmech.study.execute import simulator_model_version

    version = simulator_model_version(simulator)
    done = read_log(Path(log))
    bad = {r.get("model_version") for r in done.values()} - {version}
    if bad:
        raise CupmechInputError(f"--log {log}: holds records of model version {sorted(bad)}, the model is now "
                                f"{version}; choose another --log")
    rows = list(_rerun_rows(srcs, simulator))
    if progress:
        print(f"{len(done)} of {2 * len(rows)} impacts already in {log}", file=sys.stderr, flush=True)
    run_logged([red for *_, red, _ in rows], log, done, workers, progress)
    first, rest = _rerun_order(rows, done, order_seed)
    pri = set(prioritise)
    first = [t for t in first + rest if t["point_id"] in pri] + [t for t in first if t["point_id"] not in pri]
    rest = [t for t in rest if t["point_id"] not in pri]
    if progress:
        print(f"full model: {len(first)} rows first (prioritised, and where the reduced model disagrees with the "
              f"stored full outcome), then {len(rest)}", file=sys.stderr, flush=True)
    run_logged(first + rest, log, done, workers, progress)
    return done


@dataclass(frozen=True)
class RerunSummary(Result):
    """Re-run reduced outcomes against re-run full ones, per source (:func:`rerun_summary`).

    Attributes
    ----------
    sources : list of dict
        Per source: ``n`` rows, ``finished`` (full re-run), ``dis_n`` stored disagreements (of
        the re-run reduced outcome with the stored full one), ``dis_done`` of them re-run,
        ``dis_now_agree``, ``agree_done``, ``agree_now_disagree`` and ``estimate`` (agreeing
        rows expected when all are re-run; None without a sample).
    changed : list of dict
        Rows whose re-run full outcome differs from the stored one.
    sample, sample_flips : int
        Agreeing rows in the finished prefix of the random order, and how many of them flipped.
    classes : dict
        ``{"gripper: full outcome/mode, reduced outcome/mode": count}`` of the disagreements.
    flip_rate : float or None
        ``sample_flips / sample``.
    """

    sources: list
    changed: list
    sample: int
    sample_flips: int
    classes: dict
    flip_rate: float | None

    def to_pandas(self):
        """One row per source."""
        return table(self.sources)

    def _total(self) -> dict:
        tot = {k: sum(s[k] for s in self.sources) for k in _COUNTS}
        tot["estimate"] = None if self.flip_rate is None else sum(s["estimate"] for s in self.sources)
        return dict(tot, source="all")

    def text(self) -> str:
        lines = []
        for s in self.sources + ([self._total()] if len(self.sources) > 1 else []):
            stored = s["n"] - s["dis_n"]
            line = (f"{s['source']}: {s['finished']}/{s['n']} re-run; stored agreement {stored}/{s['n']}; "
                    f"stored disagreements now agreeing {s['dis_now_agree']}/{s['dis_done']} (of {s['dis_n']}); "
                    f"stored agreements now disagreeing {s['agree_now_disagree']}/{s['agree_done']}")
            if s["estimate"] is not None:
                line += f"; estimated agreement {s['estimate']:.0f}/{s['n']} = {100 * s['estimate'] / s['n']:.1f} %"
            lines.append(line)
        if self.flip_rate is not None:
            lo, hi = wilson_interval(self.sample_flips, self.sample)
            lines.append(f"random sample: {self.sample_flips} of {self.sample} agreeing rows flipped "
                         f"(rate {100 * self.flip_rate:.2f} %, Wilson 95 % {100 * lo:.2f}-{100 * hi:.2f} %)")
        if self.classes:
            lines.append("disagreements with a re-run full outcome, by class:")
            for cls, n in sorted(self.classes.items(), key=lambda kv: -kv[1]):
                lines.append(f"  {n:4d}  {cls}")
        for c in self.changed:
            lines.append(f"  changed {Path(c['source']).stem} seed {c['seed']} {c['gripper']} #{c['index']} "
                         f"(dv_zs {c['dv_zs']:.2f}, dv_ys {c['dv_ys']:.2f}, phi_e {c['phi_e_deg']:.0f}): full "
                         f"{c['full_stored']} -> {c['full_now']}/{c['full_now_mode']}, reduced {c['reduced']}")
        return "\n".join(lines)


def _count_row(st: dict, acc: dict, src, sd, r: dict, done: dict, red: dict, full: dict, sample: set) -> None:
    """Add one stored row to its source's counts ``st`` and to the classes, flips and changes ``acc``."""
    r = dict(r, reduced_outcome=done[red["point_id"]]["outcome"])
    st["n"] += 1
    stored_dis = r["reduced_outcome"] != r["full_outcome"]
    st["dis_n"] += stored_dis
    rec = done.get(full["point_id"])
    if rec is None:
        return
    st["finished"] += 1
    now_agree = rec["outcome"] == r["reduced_outcome"]
    if not now_agree:
        red_rec = done[red["point_id"]]
        cls = f"{r['gripper']}: full {rec['outcome']}/{rec['mode']}, reduced {red_rec['outcome']}/{red_rec['mode']}"
        acc["classes"][cls] = acc["classes"].get(cls, 0) + 1
    if stored_dis:
        st["dis_done"] += 1
        st["dis_now_agree"] += now_agree
    else:
        st["agree_done"] += 1
        st["agree_now_disagree"] += not now_agree
        acc["sample_flips"] += (not now_agree) and full["point_id"] in sample
    if rec["outcome"] != r["full_outcome"]:
        acc["changed"].append({"source": str(src), "seed": sd, "gripper": r["gripper"], "index": r["index"],
                               "dv_zs": r["dv_zs"], "dv_ys": r["dv_ys"], "phi_e_deg": r["phi_e_deg"],
                               "reduced": r["reduced_outcome"], "full_stored": r["full_outcome"],
                               "full_now": rec["outcome"], "full_now_mode": rec["mode"]})


def rerun_summary(srcs, done: dict, order_seed: int = 0, simulator: str = SIMULATOR) -> RerunSummary:
    """Agreement of the re-run reduced outcomes with the re-run full ones, per source.

    Counts the rows where the reduced outcome differs from the stored full one (re-run first),
    the agreeing rows re-run so far, and an estimate for all rows while the run is partial: the
    rows not yet re-run that agreed keep agreeing at the rate measured on the random sample (the
    agreeing rows in the finished prefix of the re-run's random order, so prioritised rows do not
    bias it); plus the full outcomes the re-run changed.

    Parameters
    ----------
    srcs : sequence of path-like
        The earlier runs' JSONs, as given to :func:`rerun_full`.
    done : dict
        ``{point_id: record}`` of the log (:func:`cupmech.validate.points.read_log`).
    order_seed : int
        Seed of the re-run's random order.
    """
    rows = list(_rerun_rows(srcs, simulator))
    if not all(red["point_id"] in done for *_, red, _ in rows):
        raise CupmechInputError("--rerun-full: the log lacks reduced rows; run without --summary-only first")
    _, rest = _rerun_order(rows, done, order_seed)
    k = next((i for i, t in enumerate(rest) if t["point_id"] not in done), len(rest))
    sample = {t["point_id"] for t in rest[:k]}
    acc = {"changed": [], "sample_flips": 0, "classes": {}}
    by_src: dict = {}
    for src, sd, r, red, full in rows:
        st = by_src.setdefault(src, {"source": str(src), **{c: 0 for c in _COUNTS}})
        _count_row(st, acc, src, sd, r, done, red, full, sample)
    rate = acc["sample_flips"] / len(sample) if sample else None
    for st in by_src.values():
        agree_left = (st["n"] - st["dis_n"]) - st["agree_done"]
        known = st["dis_now_agree"] + st["agree_done"] - st["agree_now_disagree"]
        st["estimate"] = known + agree_left * (1.0 - rate) if rate is not None else None
    return RerunSummary(sources=list(by_src.values()), changed=acc["changed"], sample=len(sample),
                        sample_flips=acc["sample_flips"], classes=acc["classes"], flip_rate=rate)


@dataclass(frozen=True)
class VariantComparison(Result):
    """A reduced-model variant and the default against the best full reference at every stored row.

    Attributes
    ----------
    model : str
        The variant's model design file.
    n, rerun_n : int
        Rows, and rows whose full outcome was re-run.
    default, variant, rerun_default, rerun_variant : int
        Rows where the default / the variant give the reference outcome (all rows; re-run rows).
    sources : dict
        ``{source: {"n", "default", "variant"}}``.
    changed : list of dict
        Rows where the variant's outcome differs from the default's.
    """

    model: str
    n: int
    rerun_n: int
    default: int
    variant: int
    rerun_default: int
    rerun_variant: int
    sources: dict = field(default_factory=dict)
    changed: list = field(default_factory=list)

    def to_pandas(self):
        """One row per changed outcome."""
        return table(self.changed)

    def text(self) -> str:
        lines = [f"reduced variant {self.model} against the best full reference (re-run where logged, else stored):",
                 f"  all {self.n} rows: default {self.default} ({100 * self.default / self.n:.1f} %), "
                 f"variant {self.variant} ({100 * self.variant / self.n:.1f} %)"]
        if self.rerun_n:
            lines.append(f"  the {self.rerun_n} rows with a re-run full outcome: default {self.rerun_default}, "
                         f"variant {self.rerun_variant}")
        for src, st in self.sources.items():
            lines.append(f"  {Path(src).stem}: default {st['default']}/{st['n']}, variant {st['variant']}/{st['n']}")
        gain = sum(c["variant"] == c["full"] for c in self.changed)
        loss = sum(c["default"] == c["full"] for c in self.changed)
        lines.append(f"  {len(self.changed)} outcomes changed: {gain} to the full outcome, {loss} away from it")
        return "\n".join(lines)


def variant_against_rerun(srcs, done: dict, model, workers: int | None = None, progress: bool = False,
                          simulator: str = SIMULATOR) -> VariantComparison:
    """Run the reduced model with the model design file ``model`` at every stored row of ``srcs``.

    Compared, as the default reduced model (the log's re-run, else the stored outcome), with the
    best full reference there is: the re-run full outcome where the log ``done`` has it, else the
    stored one (the re-run changes few agreeing rows' full outcomes, :func:`rerun_summary`).
    """
    rows = list(_rerun_rows(srcs, simulator))
    tasks = [dict(red, model=str(model), point_id=red["point_id"].replace("/reduced-", "/variant-"))
             for *_, red, _ in rows]
    res = run_tasks(tasks, workers, progress)
    c = {k: 0 for k in ("n", "rerun_n", "default", "variant", "rerun_default", "rerun_variant")}
    sources, changed = {}, []
    for (src, sd, r, red, full), t in zip(rows, tasks):
        rec = done.get(full["point_id"])
        ref = rec["outcome"] if rec else r["full_outcome"]
        dflt = done[red["point_id"]]["outcome"] if red["point_id"] in done else r["reduced_outcome"]
        var = res[t["point_id"]]["outcome"]
        st = sources.setdefault(str(src), {"n": 0, "default": 0, "variant": 0})
        for acc, pre in [(c, ""), (st, "")] + ([(c, "rerun_")] if rec else []):
            acc[f"{pre}n"] += 1
            acc[f"{pre}default"] += dflt == ref
            acc[f"{pre}variant"] += var == ref
        if var != dflt:
            changed.append({"source": str(src), "seed": sd, "gripper": r["gripper"], "index": r["index"],
                            "dv_zs": r["dv_zs"], "dv_ys": r["dv_ys"], "phi_e_deg": r["phi_e_deg"],
                            "full": ref, "full_rerun": bool(rec), "default": dflt, "variant": var,
                            "variant_mode": res[t["point_id"]]["mode"]})
    return VariantComparison(model=str(model), sources=sources, changed=changed, **c)


@dataclass(frozen=True)
class FullRerunComparison(Result):
    """The re-run full model against the stored full rows (:func:`full_rerun_comparison`).

    Attributes
    ----------
    n : int
        Rows whose full model is re-run (in the log).
    agreement : dict
        Outcome and outcome + mode agreement, stored against re-run, with Wilson intervals.
    confusion : dict
        ``{stored outcome: {re-run outcome: count}}``.
    metrics : dict
        Differences re-run minus stored of the metrics on the rows whose outcomes agree.
    per_gripper : dict
        The agreement, metric differences and median full-model wall times [s] per gripper.
    changed, mode_changed : list of dict
        Rows whose outcome changed, and rows whose outcome kept but mode changed.
    rows : list of dict
        Every compared row (stored and re-run outcome, mode, cup, wall and simulated time, metrics).
    """

    n: int
    agreement: dict
    confusion: dict
    metrics: dict
    per_gripper: dict
    changed: list
    mode_changed: list
    rows: list

    def to_pandas(self):
        """One row per re-run stored row."""
        return table(self.rows)

    def text(self) -> str:
        a = self.agreement
        lo, hi = a["outcome_wilson95"]
        lines = [f"re-run full model against the stored full rows: {a['outcome_agree']}/{a['n']} outcomes "
                 f"({100 * a['outcome_fraction']:.1f} %, Wilson 95 % {100 * lo:.1f}-{100 * hi:.1f} %), "
                 f"{a['mode_agree']}/{a['n']} outcome and mode"]
        for g, pg in self.per_gripper.items():
            w = {k: "-" if x is None else f"{x:.2f} s" for k, x in pg["median_wall_time_s"].items()}
            lines.append(f"  {g}: {pg['agreement']['outcome_agree']}/{pg['agreement']['n']}; median full wall time "
                         f"{w['stored']} stored, {w['rerun']} re-run")
        for k, m in self.metrics.items():
            if m["n"]:
                lines.append(f"  {k} ({m['kind']}, {m['n']} rows): median |re-run - stored| {m['median_abs']:.3g}, "
                             f"90 % {m['p90_abs']:.3g}")
        for r in self.changed:
            lines.append(f"  changed seed {r['seed']} {r['gripper']} #{r['index']} (dv_zs {r['dv_zs']:.2f}, dv_ys "
                         f"{r['dv_ys']:.2f}, phi_e {r['phi_e_deg']:.0f}): {r['stored_outcome']}/{r['stored_mode']} -> "
                         f"{r['rerun_outcome']}/{r['rerun_mode']}")
        return "\n".join(lines)


def _compared_row(src, sd, r: dict, rec: dict) -> dict:
    """A stored row beside its re-run full record (:func:`full_rerun_comparison`)."""
    row = {k: r[k] for k in ("gripper", "index", "dv_zs", "dv_ys", "phi_e_deg")} | {"source": str(src), "seed": sd}
    row |= {"stored_outcome": r["full_outcome"], "stored_mode": r["full_mode"], "stored_cup": r.get("full_cup"),
            "stored_wall_time_s": r.get("full_wall_time_s"), "stored_sim_time_s": r.get("full_sim_time_s")}
    row |= {"rerun_outcome": rec["outcome"], "rerun_mode": rec["mode"], "rerun_cup": rec.get("cup"),
            "rerun_wall_time_s": rec.get("wall_time_s"), "rerun_sim_time_s": rec.get("sim_time_s"),
            "rerun_detail": rec.get("detail", "")}
    for k in METRICS:
        row[f"stored_{k}"], row[f"rerun_{k}"] = r.get(f"full_{k}"), rec.get(k)
    return row


def full_rerun_comparison(srcs, done: dict, simulator: str = SIMULATOR) -> FullRerunComparison:
    """The re-run full model (the log ``done``) against the stored full rows of ``srcs``, at the
    rows re-run so far: agreement, confusion, metric differences on the agreeing rows, median wall
    times, and every row whose outcome (or only mode) changed. It judges a change of the full
    model's numerics, whose agreement with its own references is limited by the model's
    convergence noise only."""
    rows = [_compared_row(src, sd, r, done[full["point_id"]])
            for src, sd, r, _, full in _rerun_rows(srcs, simulator) if full["point_id"] in done]
    per_gripper = {}
    for g in sorted({r["gripper"] for r in rows}):
        sub = [r for r in rows if r["gripper"] == g]
        walls = {f: quantile([r[f"{f}_wall_time_s"] for r in sub if r.get(f"{f}_wall_time_s") is not None], 0.5)
                 for f in ("stored", "rerun")}
        per_gripper[g] = {"agreement": agreement(sub, "stored", "rerun"),
                          "metrics": metric_differences(sub, "rerun", "stored"), "median_wall_time_s": walls}
    return FullRerunComparison(
        n=len(rows), agreement=agreement(rows, "stored", "rerun"), confusion=confusion(rows, "stored", "rerun"),
        metrics=metric_differences(rows, "rerun", "stored"), per_gripper=per_gripper,
        changed=[r for r in rows if r["stored_outcome"] != r["rerun_outcome"]],
        mode_changed=[r for r in rows if r["stored_outcome"] == r["rerun_outcome"] and r["stored_mode"] != r["rerun_mode"]],
        rows=rows)
