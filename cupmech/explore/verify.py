"""Full-model verification of designs found with the reduced model.

For each design to verify, a seeded subsample of at most ``verify.max_points`` of its reduced
impacts (its map points and its campaign states) is re-simulated with the full (ANCF-lip) model
at the same inputs. Reported per design: the outcome agreement on those points, the objectives
from the full and from the reduced outcomes of the same points (window, rectangle, campaign
share), and whether the full model confirms the design: agreement of at least
:data:`CONFIRM_AGREEMENT` and the full model's objectives on the points no worse than the
reduced model's in the optimised objectives.
"""

from __future__ import annotations

import hashlib
import json
import math

__all__ = ["CONFIRM_AGREEMENT", "verify_designs"]

#: the outcome agreement a design's full-model re-run must reach to confirm it (the reduced
#: model's agreement with the full one on the fidelity sets is 96-97 %, README)
CONFIRM_AGREEMENT = 0.9
_IN = ("phi_s", "surface_speed", "dv_ys", "dv_zs", "phi_e")


def _subsample(rows: list[dict], n: int, seed: int, did: str) -> list[dict]:
    import numpy as np

    if len(rows) <= n:
        return rows
    s = int(hashlib.sha256(f"{seed}:{did}".encode()).hexdigest()[:8], 16)
    idx = np.sort(np.random.default_rng(s).choice(len(rows), n, replace=False))
    return [rows[i] for i in idx]


def _reduced_points(study, out, did: str, batch: str, states) -> list[dict]:
    """The design's reduced impacts: map points of its batch store, then its campaign impacts."""
    import pandas as pd

    from cupmech.explore.campaign import campaign_tasks, run_tasks

    df = pd.read_parquet(out / "evals" / batch / "points.parquet")
    df = df[df["design"] == f"d{did}"]
    rows = [{"kind": "map", "sweep": r["sweep"], **{k: float(r[k]) for k in _IN}, "outcome": r["outcome"]}
            for _, r in df.iterrows()]
    if states is not None and len(states):
        params = _params_of(study, out, did)
        tasks = campaign_tasks(study, {did: params}, states)
        recs = run_tasks(study, tasks, out / "evals" / f"{batch}_campaign", _NoRunner())
        rows += [{"kind": "campaign", **{k: t[k] for k in _IN}, "outcome": recs[t["point_id"]]["outcome"]}
                 for t in tasks if t["point_id"] in recs]
    return rows


class _NoRunner:
    def run(self, tasks, on_result, fn=None):
        if tasks:
            raise RuntimeError("verify: the design's campaign impacts are not in its batch store")


def _params_of(study, out, did: str) -> dict:
    from cupmech.explore.evaluate import DesignCache

    row = DesignCache(out).get(did)
    return {k: row[f"param:{k}"] for k in study.keys}


def _objectives(study, rows: list[dict], key: str) -> dict:
    """Window, rectangle and campaign share from the outcomes ``key`` of ``rows``."""
    import pandas as pd

    from cupmech.classify import attitude_window, feasibility_rectangle
    from cupmech.explore.evaluate import objectives_of

    vel = [s.name for s in study.base.sweeps if s.varies_velocity]
    att = [s.name for s in study.base.sweeps if s.varies_attitude]
    df = pd.DataFrame([{**{k: r[k] for k in _IN}, "sweep": r["sweep"], "outcome": r[key]}
                       for r in rows if r["kind"] == "map"], columns=[*_IN, "sweep", "outcome"])
    w = attitude_window(df[df["sweep"].isin(att)]) if df["sweep"].isin(att).any() else None
    r = feasibility_rectangle(df[df["sweep"].isin(vel)]) if df["sweep"].isin(vel).any() else None
    out = objectives_of({"attitude_window": w.to_dict() if w else None, "rectangle": r.to_dict() if r else None})
    camp = [r for r in rows if r["kind"] == "campaign"]
    out["campaign_success"] = sum(r[key] == "success" for r in camp) / len(camp) if camp else math.nan
    return out


def verify_designs(study, out, runner, targets: list[dict], states, progress=None) -> list[dict]:
    """Re-run ``targets`` (``{"design_id", "batch", "label"}``) with the full model.

    Returns
    -------
    list of dict
        Per design: ``design_id``, ``label``, ``n_points``, ``agreement``, ``reduced`` and
        ``full`` objectives on the verified points, ``confirmed``, ``model_version``.
    """
    from cupmech.explore.campaign import run_tasks
    from cupmech.explore.schema import OBJECTIVES
    from cupmech.study.execute import simulator_model_version
    from cupmech.study.run import point_seed

    base = study.base
    d0 = base.designs[0]
    res = []
    for t in targets:
        did = t["design_id"]
        pts = _subsample(_reduced_points(study, out, did, t["batch"], states), study.verify.max_points, study.seed, did)
        ovr = study.overrides(_params_of(study, out, did))
        tasks = []
        for p in pts:
            inp = {k: p[k] for k in _IN}
            pid = hashlib.sha256(json.dumps([did, "full", [format(inp[k], ".12g") for k in _IN]]).encode()).hexdigest()[:24]
            tasks.append({"point_id": pid, "simulator": base.simulator, "gripper": d0.path, **inp, "fidelity": "full",
                          "overrides": ovr, "seed": point_seed(base.seed, d0.name, ovr, inp), **base.aux_files})
        recs = run_tasks(study, tasks, out / "verify" / did, runner, progress, desc="full model")
        for p, tk in zip(pts, tasks):
            p["full"] = recs[tk["point_id"]]["outcome"]
        agree = sum(p["outcome"] == p["full"] for p in pts) / len(pts) if pts else math.nan
        red, full = _objectives(study, pts, "outcome"), _objectives(study, pts, "full")
        worse = [o for o in study.optimise.objectives if o != "mass" and
                 (full[o] < red[o] - 1e-9 if OBJECTIVES[o][0] == "maximize" else full[o] > red[o] + 1e-9)]
        res.append({"design_id": did, "label": t["label"], "n_points": len(pts), "agreement": agree,
                    "reduced": red, "full": full, "full_worse_in": worse,
                    "confirmed": bool(agree >= CONFIRM_AGREEMENT and not worse),
                    "model_version": simulator_model_version(base.simulator)})
    return res
