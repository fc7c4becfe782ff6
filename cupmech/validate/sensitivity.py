"""How many outcomes of the full model flip under a small physical perturbation (the reference's
own sensitivity on a validation set).

The reduced model is asked to reproduce the full model's outcome on >= 97 % of a validation set.
If the full model itself flips a comparable share of outcomes when a physical parameter moves by
an amount far inside its uncertainty (the friction coefficient by 2 %, say), then outcome
agreement on that set cannot separate a good reduced model from a perfect one.
:func:`full_sensitivity` re-runs the full model (same lip elements as the stored run) at every
point of an agreement run with the overrides applied and counts the outcomes that differ from
the stored full outcomes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from cupmech.validate._result import Result, stem_paths, table, write_json, write_text
from cupmech.validate.points import SIMULATOR, row_id, row_task, run_resumable, stored_sets

__all__ = ["Sensitivity", "full_sensitivity"]


@dataclass(frozen=True)
class Sensitivity(Result):
    """The full model's flips under a perturbation (:func:`full_sensitivity`).

    Attributes
    ----------
    source : str
        The agreement run's JSON.
    overrides : dict
        The perturbation (``{"stem:section.key": SI value}``, with the run's lip elements).
    sets : list of dict
        Per set: ``seed``, ``n`` and ``flips`` (the rows whose perturbed full outcome differs
        from the stored one, with the stored reduced outcome beside it).
    n, flips : int
        Rows and flips over all sets.
    wall_s : float
        Wall time of the re-run [s].
    """

    source: str
    overrides: dict
    sets: list
    n: int
    flips: int
    wall_s: float

    def to_pandas(self):
        """One row per flip, with its set's seed."""
        return table([dict(f, seed=st["seed"]) for st in self.sets for f in st["flips"]])

    def text(self) -> str:
        on_dis = sum(1 for st in self.sets for f in st["flips"] if f["reduced"] != f["stored"])
        return (f"full model with {self.overrides} against its stored outcomes ({self.source}): {self.flips}/{self.n} = "
                f"{100 * self.flips / self.n:.1f} % flip; {on_dis} of them at points where the stored reduced outcome "
                f"disagrees with the stored full one ({self.wall_s:.0f} s)")

    def write(self, out) -> tuple[Path, Path]:
        """Write ``OUT.json`` and ``OUT.md`` (the text line; each atomically)."""
        js, md = stem_paths(out)
        write_json(js, self.to_dict())
        write_text(md, self.text() + "\n")
        return js, md


def full_sensitivity(source, overrides: dict, workers: int | None = 2, simulator: str = SIMULATOR,
                     progress: bool = True, log=None) -> Sensitivity:
    """Re-run the full model with ``overrides`` at every stored row of ``source`` and count the flips.

    Parameters
    ----------
    source : path-like
        An agreement run's JSON.
    overrides : dict
        ``{"stem:section.key": SI value}``; the run's ``model:lip.elements`` is added unless given.
    workers : int or None
        Worker processes.
    simulator : str
        Simulator ``"module:function"``.
    progress : bool
        One line per finished impact on stderr.
    log : path-like, optional
        Resume log (:func:`cupmech.validate.points.run_resumable`).
    """
    meta, sets = stored_sets(Path(source))
    ov = dict(overrides)
    lip_el = meta.get("lip_elements") or 0
    if lip_el:
        ov.setdefault("model:lip.elements", lip_el)
    tasks = [row_task(meta, sd, r, "full", "perturbed", ov, simulator=simulator)
             for sd, rows in sets.items() for r in rows]
    t0 = time.time()
    res = run_resumable(tasks, log, workers, progress)
    out_sets = []
    for sd, rows in sets.items():
        fl = []
        for r in rows:
            x = res[row_id(r["gripper"], r["index"], "perturbed", sd)]
            if x["outcome"] != r["full_outcome"]:
                fl.append({"gripper": r["gripper"], "index": r["index"], "stored": r["full_outcome"],
                           "perturbed": x["outcome"], "reduced": r["reduced_outcome"], "dv_zs": r["dv_zs"],
                           "dv_ys": r["dv_ys"], "phi_e_deg": r["phi_e_deg"]})
        out_sets.append({"seed": sd, "n": len(rows), "flips": fl})
    return Sensitivity(source=str(source), overrides=ov, sets=out_sets, n=sum(st["n"] for st in out_sets),
                       flips=sum(len(st["flips"]) for st in out_sets), wall_s=time.time() - t0)
