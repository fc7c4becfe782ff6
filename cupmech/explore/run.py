"""``cupmech explore``: sensitivity, optimisation and full-model verification of one study.

:func:`run_explore` runs, on one runner (local process pool or Dask, as ``cupmech map``):

1. the paper's design (the design files' values) -- the reference of every table and plot;
2. the Morris screening of all parameters, then Sobol indices of the ``sobol_top`` that matter
   most (:mod:`cupmech.explore.sensitivity`);
3. the optuna search (:mod:`cupmech.explore.optimise`, ``DIR/optuna.db``);
4. the full-model verification of the ``verify.best`` designs of the front (and of the paper's
   design) (:mod:`cupmech.explore.verify`);

and writes ``DIR/designs.parquet`` (every evaluated design), ``DIR/pareto.parquet``,
``DIR/summary.json`` (``sensitivity``, ``pareto``, ``verified``, the study's fingerprint and the
model version), ``DIR/report.md`` and ``DIR/plots/``. Every step resumes from what ``DIR``
holds (finished designs, point stores, the optuna storage).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["run_explore", "ExploreRun", "best_designs"]


@dataclass
class ExploreRun:
    """What :func:`run_explore` wrote: folder, summary and wall time [s]."""

    out: Path
    summary: dict
    wall_time_s: float
    plots: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"out": str(self.out), "wall_time_s": self.wall_time_s, "summary": str(self.out / "summary.json"),
                "report": str(self.out / "report.md"), "plots": [str(p) for p in self.plots]}

    def to_pandas(self):
        import pandas as pd

        return pd.read_parquet(self.out / "designs.parquet")


def best_designs(study, front: list[dict], n: int) -> list[dict]:
    """The ``n`` front designs of the best mean rank over the optimised objectives (ties by trial)."""
    from cupmech.explore.schema import OBJECTIVES

    if not front:
        return []
    rank = {r["trial"]: 0.0 for r in front}
    for o in study.optimise.objectives:
        sign = -1.0 if OBJECTIVES[o][0] == "maximize" else 1.0
        for i, r in enumerate(sorted(front, key=lambda r: (sign * r[o], r["trial"]))):
            rank[r["trial"]] += i
    return sorted(front, key=lambda r: (rank[r["trial"]], r["trial"]))[:n]


def _log(msg: str, quiet: bool) -> None:
    import sys

    if not quiet:
        print(f"cupmech explore: {msg}", file=sys.stderr, flush=True)


def run_explore(path, out, scheduler: str | None = None, workers: int | None = None, progress: bool | None = None,
                quiet: bool = False, fresh: bool = False) -> ExploreRun:
    """Run (or resume) an explore study into ``out`` (see the module docstring).

    ``out`` is bound to one study fingerprint and model version (``DIR/explore.json``); another
    study's or model's folder is refused unless ``fresh`` (which empties it first).

    Raises
    ------
    CupmechInputError
        Bad study file or arguments, or ``out`` holds another study (nothing written).
    """
    from cupmech.explore import sensitivity as S
    from cupmech.explore.campaign import campaign_states
    from cupmech.explore.evaluate import evaluate_designs
    from cupmech.explore.optimise import pareto_rows, search
    from cupmech.explore.report import write_outputs
    from cupmech.explore.schema import OBJECTIVES, load_explore_study
    from cupmech.explore.verify import verify_designs
    from cupmech.study.execute import make_runner, parse_scheduler

    t0 = time.perf_counter()
    study = path if not isinstance(path, (str, Path)) else load_explore_study(path)
    parse_scheduler(scheduler)
    if study.optimise.generations and study.optimise.objectives:
        from cupmech.explore.optimise import _optuna

        _optuna()
    if study.sensitivity.morris_trajectories:
        S._salib()
    out = _bind(Path(out), study, fresh)
    objectives = list(OBJECTIVES)
    summary: dict = {"sensitivity": {}, "pareto": {}, "verified": []}
    with make_runner(scheduler, workers) as runner:
        _log(f"{study.name}: campaign states", quiet)
        states = campaign_states(study, out, scheduler=scheduler, workers=workers, progress=progress)

        def evaluate(designs, batch):
            return evaluate_designs(study, designs, out, runner, batch, progress, states).rows

        _log("the paper's design", quiet)
        paper = evaluate([study.base_design()], "paper")[0]
        if study.sensitivity.morris_trajectories:
            designs = S.morris_designs(study)
            _log(f"Morris screening: {len(designs)} designs", quiet)
            morris = S.morris_analyse(study, designs, evaluate(designs, "morris"), objectives)
            summary["sensitivity"]["morris"] = morris.to_dict()
            if study.sensitivity.sobol_top:
                keys = S.top_parameters(morris, study.sensitivity.sobol_top)
                designs = S.sobol_designs(study, keys)
                _log(f"Sobol indices of {', '.join(keys)}: {len(designs)} designs", quiet)
                summary["sensitivity"]["sobol"] = S.sobol_analyse(study, keys, evaluate(designs, "sobol"),
                                                                  objectives).to_dict()
        front = []
        if study.optimise.generations:
            _log(f"search: {study.optimise.generations} generations of {study.optimise.population}", quiet)
            search(study, out, evaluate, progress)
            front = pareto_rows(study, out)
        summary["pareto"] = {"objectives": study.optimise.objectives, "directions":
                             [OBJECTIVES[o][0] for o in study.optimise.objectives], "designs": front}
        targets = [{"design_id": r["design_id"], "batch": _batch_of(out, r["design_id"]), "label": f"trial {r['trial']}"}
                   for r in best_designs(study, front, study.verify.best)]
        if targets and study.verify.paper:
            targets.append({"design_id": paper["design_id"], "batch": "paper", "label": "paper design"})
        if targets:
            _log(f"full-model verification of {len(targets)} designs", quiet)
            summary["verified"] = verify_designs(study, out, runner, targets, states, progress)
    summary["paper_design"] = paper
    plots = write_outputs(study, out, summary, states, time.perf_counter() - t0)
    return ExploreRun(out, json.loads((out / "summary.json").read_text()), time.perf_counter() - t0, plots)


def _batch_of(out: Path, did: str) -> str:
    from cupmech.explore.evaluate import DesignCache

    return DesignCache(out).get(did)["batch"]



def _bind(out: Path, study, fresh: bool) -> Path:
    """Create or check ``out``'s manifest (study name, fingerprint, model version)."""
    import shutil

    from cupmech.errors import CupmechInputError
    from cupmech.study.execute import simulator_model_version
    from cupmech.study.store import atomic_write_text

    man = {"study": study.name, "fingerprint": study.fingerprint(),
           "model_version": simulator_model_version(study.base.simulator)}
    p = out / "explore.json"
    if p.is_file():
        old = json.loads(p.read_text())
        if old != man:
            if not fresh:
                raise CupmechInputError(f"--out {out}: holds explore study {old.get('study')!r} (fingerprint "
                                        f"{str(old.get('fingerprint'))[:12]}, {old.get('model_version')}); this is "
                                        f"{man['study']!r} ({man['fingerprint'][:12]}, {man['model_version']}): use "
                                        "another folder or --fresh")
            for name in ("designs.d", "evals", "verify", "campaign", "plots", "optuna.db", "designs.parquet",
                         "pareto.parquet", "summary.json", "report.md"):
                q = out / name
                shutil.rmtree(q) if q.is_dir() else q.unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(p, json.dumps(man, indent=2) + "\n")
    return out
