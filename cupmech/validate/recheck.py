"""Re-checks of a stored agreement run: the reduced model alone, and the full model refined.

Reduced-only re-check (:func:`reduced_recheck`)
    Re-runs only the reduced model on every point of an earlier run (main set and independent
    sets) and compares it with that run's stored full outcomes: about 20 s for 512 impacts
    instead of ~25 min. Valid only while the full model is unchanged since that run (its
    ``meta.model_version`` is reported next to the current one; a changed *reduced* model bumps
    the version too, so the check cannot be automatic). ``model`` runs the reduced model with
    another model design file (a copy of ``geometry/model.toml`` with a reduced-lip option or
    another lip table switched on), so word options are judged without editing the design file.

Refinement of the disagreements (:func:`refine_disagreements`)
    Re-runs the full model at every disagreeing point of an earlier run with the design file's
    ANCF element count and with half its step. A disagreement where the refined full model keeps
    its outcome is a reduced-model error; one where it flips is reference noise (the full
    model's outcome is not converged there).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cupmech.validate._result import Result, table
from cupmech.validate.points import (
    SIMULATOR, full_half_step, row_id, row_task, run_resumable, run_tasks, stored_sets,
)
from cupmech.stats import wilson_interval
from cupmech.validate.stats import agreement, pct

__all__ = ["Recheck", "Refinement", "reduced_recheck", "refine_disagreements"]


@dataclass(frozen=True)
class Recheck(Result):
    """The current reduced model against the stored full outcomes of an earlier run.

    Attributes
    ----------
    source : str
        The earlier run's JSON.
    source_model_version : str or None
        Its model version.
    sets : list of dict
        Per set: ``seed``, ``main``, ``agreement``, ``changed`` (rows whose reduced outcome
        changed) and ``disagreements`` (rows disagreeing with the stored full outcome).
    reduced_model_file : str or None
        The model design file of the reduced runs (None: ``geometry/model.toml``).
    model_version : str or None
        The reduced model's version now.
    independent : dict or None
        ``n`` and ``outcome_agree`` over the independent sets together.
    """

    source: str
    source_model_version: str | None
    sets: list
    reduced_model_file: str | None
    model_version: str | None
    independent: dict | None

    def to_pandas(self):
        """Every re-checked disagreement, one row per (set, gripper, point), with its set's seed."""
        return table([dict(r, seed=st["seed"]) for st in self.sets for r in st["disagreements"]])

    def text(self) -> str:
        lines = [f"stored full rows: {self.source} ({self.source_model_version}); reduced now: {self.model_version}"]
        for st in self.sets:
            lines.append(f"seed {st['seed']}{' (main)' if st['main'] else ''}: {pct(st['agreement'])}, "
                         f"{len(st['changed'])} reduced outcomes changed")
        if self.independent:
            i = self.independent
            lo, hi = wilson_interval(i["outcome_agree"], i["n"])
            lines.append(f"independent sets: {i['outcome_agree']}/{i['n']} = {100 * i['outcome_agree'] / i['n']:.1f} % "
                         f"(Wilson 95 % {100 * lo:.1f}-{100 * hi:.1f} %)")
        for st in self.sets:
            for r in st["changed"]:
                lines.append(f"  changed seed {st['seed']} {r['gripper']} #{r['index']}: {r['stored_reduced_outcome']} "
                             f"-> {r['reduced_outcome']}/{r['reduced_mode']} (full {r['full_outcome']})")
        return "\n".join(lines)


def reduced_recheck(src, workers: int | None = None, progress: bool = False, model=None,
                    simulator: str = SIMULATOR) -> Recheck:
    """Re-run the reduced model on every stored row of ``src`` against its stored full outcomes.

    Parameters
    ----------
    src : path-like
        An earlier agreement run's JSON (main rows and independent sets).
    workers : int or None
        Worker processes (None: one per core).
    progress : bool
        One line per finished impact on stderr.
    model : path-like, optional
        A model design file for the reduced runs (default ``geometry/model.toml``).
    simulator : str
        Simulator ``"module:function"``.
    """
    meta, sets = stored_sets(src)
    tasks = [row_task(meta, sd, r, "reduced", "reduced", model=model, simulator=simulator)
             for sd, rows in sets.items() for r in rows]
    res = run_tasks(tasks, workers, progress)
    out_sets, versions = [], []
    for sd, rows in sets.items():
        new = []
        for r in rows:
            x = res[row_id(r["gripper"], r["index"], "reduced", sd)]
            versions.append(x.get("model_version"))
            new.append(dict(r, reduced_outcome=x["outcome"], reduced_mode=x["mode"],
                            stored_reduced_outcome=r["reduced_outcome"]))
        out_sets.append({"seed": sd, "main": sd == meta["seed"], "agreement": agreement(new),
                         "changed": [r for r in new if r["reduced_outcome"] != r["stored_reduced_outcome"]],
                         "disagreements": [r for r in new if r["reduced_outcome"] != r["full_outcome"]]})
    ind = [st for st in out_sets if not st["main"]]
    independent = ({"n": sum(st["agreement"]["n"] for st in ind),
                    "outcome_agree": sum(st["agreement"]["outcome_agree"] for st in ind)} if ind else None)
    return Recheck(source=str(src), source_model_version=meta.get("model_version"), sets=out_sets,
                   reduced_model_file=str(model) if model else None, model_version=versions[0] if versions else None,
                   independent=independent)


@dataclass(frozen=True)
class Refinement(Result):
    """The full model refined at the disagreements of an earlier run.

    Attributes
    ----------
    source : str
        The earlier run's JSON.
    rows : list of dict
        Per disagreement: its inputs, the stored outcomes, ``design_elements_outcome`` and
        ``half_step_outcome`` of the refined full model, and ``reference_robust`` (both keep the
        stored full outcome: the disagreement is a reduced-model error).
    """

    source: str
    rows: list

    def to_pandas(self):
        """One row per disagreement."""
        return table(self.rows)

    def text(self) -> str:
        lines = [f"seed {r['seed']} {r['gripper']} #{r['index']}: reduced {r['reduced_outcome']}, full "
                 f"{r['full_outcome']}; design elements {r['design_elements_outcome']}, half step "
                 f"{r['half_step_outcome']} -> {'reduced-model error' if r['reference_robust'] else 'reference noise'}"
                 for r in self.rows]
        n_rob = sum(r["reference_robust"] for r in self.rows)
        return "\n".join(lines + [f"{n_rob}/{len(self.rows)} disagreements have a refinement-robust full outcome"])


def refine_disagreements(src, workers: int | None = None, progress: bool = False,
                         simulator: str = SIMULATOR, log=None) -> Refinement:
    """Re-run the full model refined (design-file elements; half step) at each disagreement of ``src``.

    ``log``: resume log (:func:`cupmech.validate.points.run_resumable`).
    """
    meta, sets = stored_sets(src)
    lip_el = meta.get("lip_elements") or 0
    variants = {"design_elements": {"model:lip.elements": 0},
                "half_step": {"model:solver.full_step_size": full_half_step(), "model:lip.elements": lip_el}}
    tasks, dis = [], []
    for sd, rows in sets.items():
        for r in rows:
            if r["reduced_outcome"] == r["full_outcome"]:
                continue
            dis.append((sd, r))
            for tag, ov in variants.items():
                tasks.append(row_task(meta, sd, r, "full", tag, {k: v for k, v in ov.items() if v},
                                      simulator=simulator))
    res = run_resumable(tasks, log, workers, progress) if tasks else {}
    out = []
    for sd, r in dis:
        row = {"seed": sd, "gripper": r["gripper"], "index": r["index"], "dv_zs": r["dv_zs"], "dv_ys": r["dv_ys"],
               "phi_e_deg": r["phi_e_deg"], "reduced_outcome": r["reduced_outcome"], "full_outcome": r["full_outcome"]}
        for tag in variants:
            row[f"{tag}_outcome"] = res[row_id(r["gripper"], r["index"], tag, sd)]["outcome"]
        row["reference_robust"] = all(row[f"{t}_outcome"] == r["full_outcome"] for t in variants)
        out.append(row)
    return Refinement(source=str(Path(src)), rows=out)
