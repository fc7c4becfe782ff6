"""Evaluate designs of an explore study: their objectives from simulated impacts.

A design is a dict of parameter values [SI] (:class:`cupmech.explore.schema.Parameter`). Its
evaluation runs, for a batch of designs at once on one runner (local pool or Dask):

* the study's velocity and attitude sweeps (adaptive or grid, :func:`cupmech.study.run_study`
  with one design variant per design; the lip laws the designs need are fitted first,
  :mod:`cupmech.model.liplaw`): the feasibility rectangle and the attitude window;
* the impacts at the campaign's contact states (:mod:`cupmech.explore.campaign`): the predicted
  campaign success share;
* the gripper's mass from its solids (:mod:`cupmech.explore.mass`).

Every finished design is kept in ``DIR/designs.d/<id>.json`` (a design met again is not
re-simulated), the points of each batch in its resumable store ``DIR/evals/<batch>/``.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from pathlib import Path

__all__ = ["design_id", "objectives_of", "evaluate_designs", "DesignCache", "BatchResult"]


def design_id(params: dict) -> str:
    """Stable 16-hex id of a design (its parameter values, 12 significant digits)."""
    payload = json.dumps(sorted((k, format(float(v), ".12g")) for k, v in params.items()))
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def objectives_of(entry: dict) -> dict:
    """Window and rectangle objectives of a summary entry (``summary["designs"][d][c]``).

    Angles in degrees; the window's edges in the paper's sign
    (:func:`cupmech.paperdata.phi_e_to_paper`: cupmech's upper edge is the paper's lower one).
    A missing window or rectangle gives zero widths and NaN edges.
    """
    from cupmech.paperdata import phi_e_to_paper

    w, r = entry.get("attitude_window"), entry.get("rectangle")
    out = {"window_width": 0.0, "window_lower_paper": math.nan, "window_upper_paper": math.nan,
           "rectangle_dv_ys": 0.0, "rectangle_dv_zs": 0.0, "rectangle_area": 0.0}
    if w:
        lo, hi = math.degrees(w["lower"]), math.degrees(w["upper"])
        out.update(window_width=hi - lo, window_lower_paper=float(phi_e_to_paper(hi)),
                   window_upper_paper=float(phi_e_to_paper(lo)))
    if r:
        dz, dy = r["dv_zs_max"] - r["dv_zs_min"], r["dv_ys_max"] - r["dv_ys_min"]
        out.update(rectangle_dv_ys=dy, rectangle_dv_zs=dz, rectangle_area=dy * dz)
    return out


class DesignCache:
    """The finished designs of an explore run, one JSON file each in ``DIR/designs.d``."""

    def __init__(self, out: Path):
        self.dir = Path(out) / "designs.d"
        self.dir.mkdir(parents=True, exist_ok=True)

    def get(self, did: str, fidelity: str = "reduced") -> dict | None:
        p = self.dir / f"{did}_{fidelity}.json"
        return json.loads(p.read_text()) if p.is_file() else None

    def put(self, row: dict) -> None:
        from cupmech.study.store import atomic_write_text

        atomic_write_text(self.dir / f"{row['design_id']}_{row['fidelity']}.json", json.dumps(row, sort_keys=True))

    def rows(self) -> list[dict]:
        return [json.loads(p.read_text()) for p in sorted(self.dir.glob("*.json"))]


class BatchResult:
    """Rows of a batch of designs (one per design, in the order asked) and its points tables.

    Attributes
    ----------
    rows : list of dict
    points : pandas.DataFrame or None
        The map points of the designs simulated in this batch (None when all were cached).
    """

    def __init__(self, rows: list[dict], points=None):
        self.rows = rows
        self.points = points

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame(self.rows)


def evaluate_designs(study, designs: list[dict], out, runner, batch: str, progress=None,
                     campaign_states=None) -> BatchResult:
    """Evaluate ``designs`` (parameter dicts [SI]) of ``study``; cached designs are not re-run.

    Parameters
    ----------
    study : cupmech.explore.schema.ExploreStudy
    designs : list of dict
    out : path
        The explore run's folder.
    runner : cupmech.study.execute.Runner
        Open runner (shared by the batches).
    batch : str
        Name of the batch's point store, ``DIR/evals/<batch>``.
    campaign_states : pandas.DataFrame, optional
        Contact states (:func:`cupmech.explore.campaign.campaign_states`); without them
        ``campaign_success`` is NaN.

    Returns
    -------
    BatchResult
    """
    from cupmech.explore.campaign import campaign_success
    from cupmech.explore.schema import with_designs
    from cupmech.study.run import run_study

    out = Path(out)
    cache = DesignCache(out)
    ids = [design_id(p) for p in designs]
    todo = {}
    for did, p in zip(ids, designs):
        if cache.get(did) is None:
            todo.setdefault(did, p)
    points = None
    for did, reason in _unfittable(study, todo, runner, progress).items():
        cache.put(_infeasible_row(study, did, todo.pop(did), batch, reason))
    if todo:
        t0 = time.perf_counter()
        st = with_designs(study, [(f"d{did}", p) for did, p in todo.items()])
        run = run_study(st, out / "evals" / batch, runner=runner, plots=False, progress=progress)
        points = run.points_path
        camp = campaign_success(study, todo, out / "evals" / f"{batch}_campaign", runner, campaign_states, progress)
        wall = (time.perf_counter() - t0) / len(todo)
        for did, p in todo.items():
            cache.put(_row(study, did, p, batch, run.summary, camp.get(did, math.nan), wall))
    return BatchResult([cache.get(did) for did in ids], points)


def _n(block) -> int:
    return int(block["n"]) if block else 0


def _row(study, did: str, params: dict, batch: str, summary: dict, campaign: float, wall: float) -> dict:
    """The row of one evaluated design (``designs.parquet``)."""
    from cupmech.explore.mass import gripper_mass

    entry = summary["designs"][f"d{did}"][study.base.conditions[0].key]
    law = summary.get("lip_laws", {}).get(f"d{did}", {})
    return {"design_id": did, "fidelity": "reduced", "batch": batch, **{f"param:{k}": v for k, v in params.items()},
            **objectives_of(entry), "campaign_success": campaign, "mass": 1e3 * gripper_mass(study, params),
            "n_points": _n(entry.get("rectangle_points")) + _n(entry.get("attitude_points")),
            "lip_law": law.get("key", "default"), "lip_check_max_abs_N": law.get("check_max_abs_N"),
            "infeasible": "", "wall_time_s": wall, "model_version": summary["model_version"]}


def _unfittable(study, designs: dict, runner, progress) -> dict:
    """``{design id: reason}`` of the designs whose lip law cannot be fitted (the fits that are
    missing run here, on ``runner``, before the batch's impacts)."""
    from cupmech.model import liplaw
    from cupmech.study.schema import DEFAULT_SIMULATOR

    if study.base.fidelity != "reduced" or study.base.simulator != DEFAULT_SIMULATOR or not designs:
        return {}
    aux = {k: study.base.aux_files.get(k) for k in ("quadrotor", "pneumatics", "surface", "model")}
    ds = [liplaw.designs_of(study.base.designs[0].path, overrides=study.overrides(p), **aux) for p in designs.values()]
    laws = liplaw.ensure_lip_laws(ds, runner=runner, progress=progress)
    return {did: law.failed for did, law in zip(designs, laws) if law.failed}


def _infeasible_row(study, did: str, params: dict, batch: str, reason: str) -> dict:
    """A design that cannot be simulated (no lip law fits its lip): it perches nowhere (zero
    window, rectangle and campaign share) and says why; its mass is still its own."""
    from cupmech.explore.mass import gripper_mass
    from cupmech.study.execute import simulator_model_version

    return {"design_id": did, "fidelity": "reduced", "batch": batch, **{f"param:{k}": v for k, v in params.items()},
            **objectives_of({"attitude_window": None, "rectangle": None}), "campaign_success": 0.0,
            "mass": 1e3 * gripper_mass(study, params), "n_points": 0, "lip_law": "failed", "lip_check_max_abs_N": None,
            "infeasible": reason, "wall_time_s": 0.0, "model_version": simulator_model_version(study.base.simulator)}
