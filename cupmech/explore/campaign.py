"""The campaign's contact states re-simulated with a design: its predicted success share.

The contact states (ΔV_Ys, ΔV_Zs, φ_e, φ_s, surface speed at the first contact of each flight
that reached the surface) come from a perch campaign's ``trials.parquet``
(:mod:`cupmech.study.perch`): the explore study names the campaign study (run into
``DIR/campaign``, resumable) or an earlier run's trials table. A seeded subsample of at most
``max_trials`` of the gripper's flights is kept. Each design re-simulates the impacts at those
states; its predicted campaign success is the share that perch (``success``).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

__all__ = ["campaign_states", "campaign_tasks", "campaign_success"]

_STATE_COLS = ("phi_s", "surface_speed", "dv_ys", "dv_zs", "phi_e")


def campaign_states(study, out, runner=None, scheduler=None, workers=None, progress=None):
    """The campaign's contact states of the study's gripper (a pandas DataFrame, SI), or None.

    Columns ``trial`` (the row's position in the trials table), ``phi_s``, ``surface_speed``,
    ``dv_ys``, ``dv_zs``, ``phi_e``, ``outcome`` (the campaign's own impact outcome) and
    ``model_version``; at most ``campaign.max_trials`` rows, a subsample drawn with the study seed.
    """
    import numpy as np
    import pandas as pd

    c = study.campaign
    if not (c.study or c.trials):
        return None
    path = Path(c.trials) if c.trials else None
    if c.study:
        from cupmech.study.perch import run_perch_study

        run = run_perch_study(c.study, Path(out) / "campaign", scheduler=scheduler, workers=workers,
                              progress=progress, plots=False)
        path = Path(run.out) / "trials.parquet"
    df = pd.read_parquet(path)
    df = df[(df["gripper"] == c.gripper)].reset_index(drop=True)
    df["trial"] = np.arange(len(df))
    df["phi_s"] = np.radians(df["phi_s_deg"].astype(float))
    ok = np.isfinite(df[["phi_s", "dv_ys", "dv_zs", "phi_e"]].to_numpy(dtype=float)).all(axis=1)
    df = df[ok & df["outcome"].isin(("success", "v_failure", "a_failure", "diverged"))]
    if len(df) > c.max_trials:
        rng = np.random.default_rng(study.seed)
        df = df.iloc[np.sort(rng.choice(len(df), c.max_trials, replace=False))]
    cols = ["trial", *_STATE_COLS, "outcome"] + (["impact_model_version"] if "impact_model_version" in df else [])
    return df[cols].reset_index(drop=True)


def campaign_tasks(study, designs: dict, states, fidelity: str = "reduced") -> list[dict]:
    """Impact tasks (:func:`cupmech.study.execute.run_point`) of every design at every state."""
    from cupmech.study.run import point_seed

    base = study.base
    d0 = base.designs[0]
    tasks = []
    for did, p in designs.items():
        ovr = study.overrides(p)
        for s in states.itertuples(index=False):
            inp = {k: float(getattr(s, k)) for k in _STATE_COLS}
            pid = hashlib.sha256(json.dumps([did, fidelity, int(s.trial), [format(inp[k], ".12g") for k in _STATE_COLS]])
                                 .encode()).hexdigest()[:24]
            tasks.append({"point_id": pid, "simulator": base.simulator, "gripper": d0.path, **inp, "fidelity": fidelity,
                          "overrides": ovr, "seed": point_seed(base.seed, d0.name, ovr, inp), "design_id": did,
                          "trial": int(s.trial), **base.aux_files})
    return tasks


def run_tasks(study, tasks: list[dict], folder, runner, progress=None, desc: str = "campaign") -> dict:
    """Run impact tasks into a resumable store in ``folder`` (those found there are not run
    again); ``{point_id: record}`` of every record in the store."""
    import sys

    from tqdm import tqdm

    from cupmech.study.execute import simulator_model_version
    from cupmech.study.store import PointStore

    mv = simulator_model_version(study.base.simulator)
    # the store belongs to the explore study (its tasks are found by their point ids)
    fp = hashlib.sha256(f"{study.fingerprint()}:{desc}".encode()).hexdigest()
    with PointStore(folder, f"{study.name}-{desc}", fp, mv, fresh=False) as store:
        known = store.load()
        todo = [t for t in tasks if t["point_id"] not in known]
        bar = tqdm(total=len(todo), desc=desc, unit="pt", file=sys.stderr,
                   disable=None if progress is None else not progress)

        def on_result(rec):
            store.put(rec)
            known[rec["point_id"]] = rec
            bar.update(1)

        try:
            if todo:
                runner.run(todo, on_result)
        finally:
            bar.close()
    return known


def campaign_success(study, designs: dict, folder, runner, states, progress=None, fidelity: str = "reduced") -> dict:
    """``{design id: success share}`` of ``designs`` at the campaign ``states`` (empty without)."""
    if states is None or not len(states) or not designs:
        return {}
    tasks = campaign_tasks(study, designs, states, fidelity)
    recs = run_tasks(study, tasks, folder, runner, progress)
    out = {}
    for did in designs:
        oc = [recs[t["point_id"]]["outcome"] for t in tasks if t["design_id"] == did]
        out[did] = sum(o == "success" for o in oc) / len(oc) if oc else math.nan
    return out
