"""Statistics of outcome agreement between two models on the same impacts (pure functions).

A *row* is one impact (gripper, point index, inputs) with each model's results under a prefix:
``reduced_outcome``, ``full_mode``, ``reduced_peak_normal_force_N`` ... The prefixes ``a`` and
``b`` of every function name the two models compared (``reduced`` / ``full`` by default; the
refinement checks compare ``coarse`` / ``fine``).
"""

from __future__ import annotations

import math

from cupmech.stats import wilson_interval

__all__ = [
    "OUTCOMES", "METRICS", "REQUIRED_AGREEMENT", "quantile", "agreement", "confusion",
    "metric_differences", "categories", "summarise", "refinement_rows", "robust_agreement", "summary_grippers",
    "pct",
]

OUTCOMES = ("success", "v_failure", "a_failure", "diverged")
#: compared metrics and how their difference is taken ("relative" to the second model, or "absolute")
METRICS = {
    "peak_normal_force_N": "relative",
    "activation_time_s": "absolute",
    "seal_time_s": "absolute",
    "min_pressure_Pa": "absolute",
    "slider_angle_max_deg": "absolute",
}
#: share of identical outcomes the reduced model must reach against the full model
REQUIRED_AGREEMENT = 0.97
#: keys of a :func:`summarise` dict that are not grippers
_NOT_GRIPPERS = ("overall", "disagreements", "categories", "robust", "holdout")


def quantile(x, q: float):
    """Quantile ``q`` in [0, 1] of the values ``x``, linear between order statistics (None if empty)."""
    x = sorted(x)
    if not x:
        return None
    i = q * (len(x) - 1)
    lo = int(math.floor(i))
    hi = min(lo + 1, len(x) - 1)
    return x[lo] + (x[hi] - x[lo]) * (i - lo)


def agreement(rows, a: str = "reduced", b: str = "full") -> dict:
    """Outcome and outcome+mode agreement of ``a`` and ``b`` with Wilson 95 % intervals.

    Returns
    -------
    dict
        ``n``, ``outcome_agree``, ``outcome_fraction`` (None for no rows), ``outcome_wilson95``,
        ``mode_agree``, ``mode_fraction``, ``mode_wilson95``.
    """
    n = len(rows)
    k = sum(r[f"{a}_outcome"] == r[f"{b}_outcome"] for r in rows)
    km = sum(r[f"{a}_outcome"] == r[f"{b}_outcome"] and r[f"{a}_mode"] == r[f"{b}_mode"] for r in rows)
    return {"n": n, "outcome_agree": k, "outcome_fraction": k / n if n else None,
            "outcome_wilson95": wilson_interval(k, n), "mode_agree": km, "mode_fraction": km / n if n else None,
            "mode_wilson95": wilson_interval(km, n)}


def confusion(rows, a: str = "reduced", b: str = "full") -> dict:
    """Confusion matrix ``{outcome_a: {outcome_b: count}}`` over :data:`OUTCOMES`."""
    m = {o: {p: 0 for p in OUTCOMES} for o in OUTCOMES}
    for r in rows:
        m[r[f"{a}_outcome"]][r[f"{b}_outcome"]] += 1
    return m


def _difference(r, k: str, kind: str, a: str, b: str):
    """``a - b`` of metric ``k`` in row ``r`` (relative to ``|b|`` for a relative metric), or None."""
    va, vb = r.get(f"{a}_{k}"), r.get(f"{b}_{k}")
    if va is None or vb is None:
        return None
    if kind == "relative":
        return None if abs(vb) < 1e-9 else (va - vb) / abs(vb)
    return va - vb


def metric_differences(rows, a: str = "reduced", b: str = "full", *, only_agreeing: bool = True) -> dict:
    """Differences ``a - b`` of each of :data:`METRICS` on the rows where both have it.

    Parameters
    ----------
    only_agreeing : bool
        Only the rows whose outcomes agree.

    Returns
    -------
    dict
        Per metric: ``kind``, ``n``, the median and 90th percentile of the absolute difference
        (SI units of the metric; relative metrics as a fraction of ``b``) and the median signed one.
    """
    out = {}
    for k, kind in METRICS.items():
        d = []
        for r in rows:
            if only_agreeing and r[f"{a}_outcome"] != r[f"{b}_outcome"]:
                continue
            x = _difference(r, k, kind, a, b)
            if x is not None:
                d.append(x)
        ad = [abs(x) for x in d]
        out[k] = {"kind": kind, "n": len(d), "median_abs": quantile(ad, 0.5), "p90_abs": quantile(ad, 0.9),
                  "median_signed": quantile(d, 0.5)}
    return out


def categories(rows, a: str = "reduced", b: str = "full") -> list:
    """Counts of the disagreeing ``(gripper, a outcome/mode, b outcome/mode)``, most frequent first."""
    c: dict = {}
    for r in rows:
        if r[f"{a}_outcome"] == r[f"{b}_outcome"]:
            continue
        key = (r["gripper"], f"{r[f'{a}_outcome']}/{r[f'{a}_mode']}", f"{r[f'{b}_outcome']}/{r[f'{b}_mode']}")
        c[key] = c.get(key, 0) + 1
    return [{"gripper": g, a: x, b: y, "count": n} for (g, x, y), n in sorted(c.items(), key=lambda kv: -kv[1])]


def _gripper_block(sub, a: str, b: str) -> dict:
    """Agreement, confusion, metrics, wall times [s] and outcome counts of one gripper's rows."""
    walls = {f: [r[f"{f}_wall_time_s"] for r in sub if r.get(f"{f}_wall_time_s") is not None] for f in (a, b)}
    return {"agreement": agreement(sub, a, b), "confusion": confusion(sub, a, b),
            "metrics": metric_differences(sub, a, b),
            "wall_time_s": {f: {"median": quantile(w, 0.5), "q1": quantile(w, 0.25), "q3": quantile(w, 0.75),
                                "max": max(w) if w else None} for f, w in walls.items()},
            "outcomes": {f: {o: sum(r[f"{f}_outcome"] == o for r in sub) for o in OUTCOMES} for f in (a, b)}}


def _disagreement(r, a: str, b: str) -> dict:
    """The report's line of a disagreeing row: inputs, both outcomes/modes, cups, slider and pressure."""
    return ({k: r[k] for k in ("gripper", "index", "dv_zs", "dv_ys", "phi_e_deg")}
            | {f"{f}": f"{r[f'{f}_outcome']}/{r[f'{f}_mode']}" for f in (a, b)}
            | {f"{f}_cup": r.get(f"{f}_cup") for f in (a, b)}
            | {f"{f}_slider_angle_max_deg": r.get(f"{f}_slider_angle_max_deg") for f in (a, b)}
            | {f"{f}_min_pressure_Pa": r.get(f"{f}_min_pressure_Pa") for f in (a, b)})


def summarise(rows, *, a: str = "reduced", b: str = "full") -> dict:
    """Agreement, confusion matrices, metric differences and wall times, overall and per gripper.

    Returns
    -------
    dict
        ``overall`` (agreement, confusion, metrics), one block per gripper (also wall times and
        outcome counts) and ``disagreements`` (one line per disagreeing row).
    """
    res = {"overall": {"agreement": agreement(rows, a, b), "confusion": confusion(rows, a, b),
                       "metrics": metric_differences(rows, a, b)}}
    for g in sorted({r["gripper"] for r in rows}):
        res[g] = _gripper_block([r for r in rows if r["gripper"] == g], a, b)
    res["disagreements"] = [_disagreement(r, a, b) for r in rows if r[f"{a}_outcome"] != r[f"{b}_outcome"]]
    return res


def summary_grippers(summary: dict) -> list:
    """The gripper keys of a :func:`summarise` dict, in its order."""
    return [g for g in summary if g not in _NOT_GRIPPERS]


def pct(x: dict) -> str:
    """``k/n (p %)`` of an :func:`agreement` dict."""
    return f"{x['outcome_agree']}/{x['n']} ({100 * x['outcome_fraction']:.1f} %)"


def refinement_rows(rows, fine_tasks, results, fidelity: str, keep_full: bool = False) -> list:
    """Rows of the points re-run refined, the run's and the refined results side by side.

    Parameters
    ----------
    rows : list of dict
        The run's rows.
    fine_tasks : list of dict
        Tasks of the refined re-run (with ``_gripper`` and ``_index``).
    results : dict
        ``{point_id: result}`` of the runs.
    fidelity : str
        The model refined: its row results become ``coarse_*``, the re-run's ``fine_*``.
    keep_full : bool
        Also keep the full model's row results as ``full_*``.
    """
    fine = {(t["_gripper"], t["_index"]): results[t["point_id"]] for t in fine_tasks}
    out = []
    for r in rows:
        f = fine.get((r["gripper"], r["index"]))
        if f is None:
            continue
        c = {"gripper": r["gripper"], "index": r["index"]}
        for k in ("outcome", "mode", "wall_time_s", *METRICS):
            c[f"coarse_{k}"] = r[f"{fidelity}_{k}"]
            c[f"fine_{k}"] = f.get(k)
            if keep_full:
                c[f"full_{k}"] = r[f"full_{k}"]
        out.append(c)
    return out


def robust_agreement(rows, element_check, step_check) -> dict | None:
    """Agreement on the points whose outcome survives both models' own refinement.

    The full model refined at the design file's element count (``element_check``), the reduced
    model at a quarter step (``step_check``). Returns ``overall``, ``points`` (kept), ``of``
    (all) and one agreement per gripper (None for a gripper with no point kept); None without
    both checks.
    """
    if not element_check or not step_check:
        return None
    ec = {(r["gripper"], r["index"]): r for r in element_check["rows"]}
    sc = {(r["gripper"], r["index"]): r for r in step_check["rows"]}

    def stable(key):
        return (key in ec and key in sc and ec[key]["coarse_outcome"] == ec[key]["fine_outcome"]
                and sc[key]["coarse_outcome"] == sc[key]["fine_outcome"])

    keep = [r for r in rows if stable((r["gripper"], r["index"]))]
    out = {"overall": agreement(keep), "points": len(keep), "of": len(rows)}
    for g in sorted({r["gripper"] for r in rows}):
        kg = [r for r in keep if r["gripper"] == g]
        out[g] = agreement(kg) if kg else None
    return out
