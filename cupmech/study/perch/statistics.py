"""Success rates of a perch study: counts per configuration, paired gripper comparisons, ``summary.json``.

Rates carry their Wilson 95 % interval, the model-minus-paper difference Newcombe's hybrid
score interval and paired comparisons the exact McNemar p-value (:mod:`cupmech.stats`).
"""

from __future__ import annotations

import math
from pathlib import Path

from cupmech.stats import mcnemar_exact, newcombe_interval, wilson_interval
from cupmech.study.perch.schema import PerchStudy
from cupmech.study.perch.trial import trial_model_version

__all__ = ["aggregate", "paired_comparisons", "summarize"]


def aggregate(trials, configurations=None) -> dict:
    """Success counts per configuration from a trials table.

    Parameters
    ----------
    trials : pandas.DataFrame
        Rows with ``config`` and ``outcome`` (and optionally ``mode``, ``flight_status``).
    configurations : iterable of str, optional
        Keys in output order (default: order of first appearance).

    Returns
    -------
    dict
        ``{config: {"successes", "trials", "rate", "wilson95": [lo, hi], "outcomes": {...},
        "modes": {...}, "flight_status": {...}, "diverged"}}``; a ``diverged`` trial counts as a
        trial that did not succeed and is also reported separately.
    """
    keys = list(configurations) if configurations is not None else list(dict.fromkeys(trials["config"]))
    out = {}
    for k in keys:
        sub = trials[trials["config"] == k]
        n = int(len(sub))
        s = int((sub["outcome"] == "success").sum())
        e = {"successes": s, "trials": n, "rate": (s / n) if n else None,
             "wilson95": list(wilson_interval(s, n)) if n else None,
             "outcomes": {str(a): int(b) for a, b in sub["outcome"].value_counts().sort_index().items()},
             "diverged": int((sub["outcome"] == "diverged").sum())}
        for col, name in (("mode", "modes"), ("flight_status", "flight_status")):
            if col in sub:
                e[name] = {str(a): int(b) for a, b in sub[col].fillna("none").value_counts().sort_index().items()}
        if "flight_status" in sub and "mode" in sub:  # failure modes of the trials that touched the surface
            hit = sub[(sub["flight_status"] == "contact") & (sub["outcome"] != "success")]
            e["impact_modes"] = {str(a): int(b) for a, b in hit["mode"].fillna("none").value_counts().sort_index().items()}
        out[k] = e
    return out


def paired_comparisons(study: PerchStudy, trials, l_zs_used: dict) -> list:
    """Gripper comparisons on identical flights (trial by trial).

    Configurations that differ only in the gripper (same motion, inclination, perching
    conditions, offset used and surface speed) fly the same trials (common random numbers), so
    trial *i* of both reaches the same state at contact; their outcomes form pairs.

    Returns
    -------
    list of dict
        ``a``, ``b`` (configuration keys), ``pairs``, ``both``, ``only_a``, ``only_b``,
        ``neither`` (success counts), ``mcnemar_p`` (exact, two-sided) and ``identical_flights``
        (the states at contact agree in every pair).
    """
    groups: dict = {}
    for c in study.configurations:
        key = (c.motion, round(c.phi_s, 12), c.dv_ys, c.dv_zs, round(l_zs_used.get(c.key, c.l_zs), 12), c.surface_speed)
        groups.setdefault(key, []).append(c)
    out = []
    for cs in groups.values():
        for i, a in enumerate(cs):
            for b in cs[i + 1:]:
                if Path(a.gripper).resolve() == Path(b.gripper).resolve():
                    continue
                pair = _pair(a.key, b.key, trials)
                if pair is not None:
                    out.append(pair)
    return out


def _pair(a: str, b: str, trials) -> dict | None:
    """Paired success counts of configurations ``a`` and ``b`` over their common trial indices."""
    import numpy as np

    ta = trials[trials["config"] == a].set_index("trial")
    tb = trials[trials["config"] == b].set_index("trial")
    idx = ta.index.intersection(tb.index)
    if len(idx) == 0:
        return None
    sa = (ta.loc[idx, "outcome"] == "success").to_numpy()
    sb = (tb.loc[idx, "outcome"] == "success").to_numpy()
    same = True
    for col in ("dv_ys", "dv_zs", "phi_e"):
        if col in ta and col in tb:
            xa = ta.loc[idx, col].to_numpy(dtype=float)
            xb = tb.loc[idx, col].to_numpy(dtype=float)
            same &= bool(np.allclose(xa, xb, rtol=1e-12, atol=1e-12, equal_nan=True))
    oa, ob = int((sa & ~sb).sum()), int((~sa & sb).sum())
    return {"a": a, "b": b, "pairs": int(len(idx)), "both": int((sa & sb).sum()), "only_a": oa, "only_b": ob,
            "neither": int((~sa & ~sb).sum()), "mcnemar_p": mcnemar_exact(oa, ob), "identical_flights": same}


def _spread(sub, col):
    import numpy as np

    v = np.asarray([x for x in sub[col] if x is not None and np.isfinite(x)], dtype=float) if col in sub else np.array([])
    if v.size == 0:
        return None
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max()), "n": int(v.size)}


def summarize(study: PerchStudy, trials, nominal: dict, run: dict | None = None, trials_scale: int = 1,
              campaign=None) -> dict:
    """``summary.json`` content (``docs/summary_schema.md``, section ``cupmech perch``).

    Parameters
    ----------
    trials_scale : int
        K of the run (the trials table holds K times each configuration's count).
    campaign : cupmech.study.campaign.Campaign, optional
        The paper's analysis of ``trials`` (computed when omitted).
    """
    if campaign is None:
        campaign = study_campaign(study, trials, trials_scale)
    counts = aggregate(trials, [c.key for c in study.configurations])
    confs = {c.key: _configuration_summary(study, c, counts[c.key], trials, nominal) for c in study.configurations}
    tot_s = sum(v["model"]["successes"] for v in confs.values())
    tot_n = sum(v["model"]["trials"] for v in confs.values())
    return {
        "study": {"name": study.name, "description": study.description, "path": study.path, "seed": study.seed,
                  "fidelity": study.fidelity, "l_zs_mode": study.l_zs_mode, "l_zs_margin": study.l_zs_margin,
                  "impact": study.impact,
                  "fingerprint": study.fingerprint(), "model_version": trial_model_version(study.impact),
                  "trials": study.n_trials * trials_scale, "trials_scale": trials_scale,
                  "calibration_targets": list(study.calibration_targets)},
        "flight": dict(study.flight), "start": {"y": study.start[0], "z": study.start[1]},
        "geometry": study.geometry,
        "disturbances": {d.name: d.to_dict() for d in study.disturbances},
        "configurations": confs,
        "paired": paired_comparisons(study, trials, {k: v["l_zs_used"] for k, v in confs.items()}),
        "total": {"successes": tot_s, "trials": tot_n},
        "campaign": campaign.to_dict(),
        "run": run or {},
    }


def _configuration_summary(study: PerchStudy, c, m: dict, trials, nominal: dict) -> dict:
    """One entry of ``summary.json``'s ``configurations``: the model's counts ``m`` beside the paper's."""
    from cupmech.study.campaign import kind_of

    e = {**c.to_dict(), "l_zs_used": nominal.get(c.key, {}).get("l_zs_used", c.l_zs), "model": m,
         "kind": kind_of(study.calibration_targets, f"rate:{c.key}")}
    if c.paper is not None:
        ps, pn = c.paper["successes"], c.paper["trials"]
        e["paper_rate"] = {"successes": ps, "trials": pn, "rate": ps / pn, "wilson95": list(wilson_interval(ps, pn))}
        if m["trials"]:
            lo, hi = newcombe_interval(m["successes"], m["trials"], ps, pn)
            e["difference"] = {"model_minus_paper": m["rate"] - ps / pn, "newcombe95": [lo, hi],
                               "consistent": lo <= 0.0 <= hi,
                               "paper_rate_in_model_wilson95": m["wilson95"][0] <= ps / pn <= m["wilson95"][1]}
    else:
        e["paper_rate"] = None
    sub = trials[(trials["config"] == c.key) & (trials["flight_status"] == "contact")]
    deg = 180.0 / math.pi
    e["at_contact"] = {"n": int(len(sub)), "dv_ys": _spread(sub, "dv_ys"), "dv_zs": _spread(sub, "dv_zs"),
                       "phi_e_deg": _spread(sub.assign(phi_e_deg=sub["phi_e"] * deg) if len(sub) else sub, "phi_e_deg"),
                       "surface_speed": _spread(sub, "surface_speed")}
    e["nominal"] = nominal.get(c.key)
    return e


def study_campaign(study: PerchStudy, df, trials_scale: int):
    """The paper's analysis of the trials table ``df`` (:func:`cupmech.study.campaign.analyse_campaign`)."""
    from cupmech.study.campaign import analyse_campaign

    return analyse_campaign(df, study.configurations, study.calibration_targets, trials_scale)
