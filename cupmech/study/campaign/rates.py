"""Success rates, flights lost before contact and the surface speed at impact of the campaign.

Rates beside the paper's Wilson 95 % intervals (:func:`rate_rows`), MD vs Conv with Newcombe's
interval of the difference (:func:`gripper_comparisons`), lost-before-contact counts
(:func:`lost_before_contact`) and the Avg ν_s spread of Tables IV-V (:func:`nu_s_spread`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cupmech.study.campaign.base import CALIBRATED, PREDICTED, _conf, _Rows, kind_of, touched_mask

__all__ = ["LostCount", "RateRow", "GripperComparison", "NuSpread", "lost_before_contact", "rate_rows",
           "gripper_comparisons", "nu_s_spread"]


@dataclass(frozen=True)
class LostCount(_Rows):
    """Flights of one configuration that never touched the surface (no impact velocity).

    Attributes
    ----------
    config : str
    trials, touched, lost : int
    by_status : dict
        Lost flights by flight status (``crash``, ``miss``, ``no_plan``, ``timeout``, ``error``).
    diverged : int
        Touched flights whose impact simulation failed numerically.
    """

    config: str
    trials: int
    touched: int
    lost: int
    by_status: dict
    diverged: int
    kind: str = PREDICTED


def lost_before_contact(trials, configurations=None) -> tuple[LostCount, ...]:
    """:class:`LostCount` per configuration (order: ``configurations`` or of appearance)."""
    keys = configurations if configurations is not None else list(dict.fromkeys(trials["config"]))
    out = []
    for k in keys:
        sub = trials[trials["config"] == k]
        t = touched_mask(sub)
        st = sub.loc[~t, "flight_status"].fillna("none").astype(str).value_counts().sort_index()
        out.append(LostCount(str(k), int(len(sub)), int(t.sum()), int((~t).sum()), {a: int(b) for a, b in st.items()},
                             int((t & (sub["outcome"] == "diverged")).sum())))
    return tuple(out)


@dataclass(frozen=True)
class RateRow(_Rows):
    """Success rate of one configuration beside the paper's.

    Attributes
    ----------
    config, gripper, motion : str
    phi_s_deg : float
    successes, trials : int
        Model (trials = K·n).
    wilson95 : tuple
        Model's Wilson 95 % interval at its trials.
    paper_successes, paper_trials : int or None
    paper_wilson95 : tuple or None
        The paper's Wilson 95 % interval at its own count.
    inside_paper_wilson95 : bool or None
        The model's rate lies in the paper's interval.
    """

    config: str
    gripper: str
    motion: str
    phi_s_deg: float
    successes: int
    trials: int
    wilson95: tuple
    paper_successes: int | None
    paper_trials: int | None
    paper_wilson95: tuple | None
    inside_paper_wilson95: bool | None
    kind: str

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["rate"] = self.successes / self.trials if self.trials else None
        d["paper_rate"] = None if not self.paper_trials else self.paper_successes / self.paper_trials
        d["wilson95"] = list(self.wilson95) if self.wilson95 else None
        d["paper_wilson95"] = list(self.paper_wilson95) if self.paper_wilson95 else None
        return d


def rate_rows(trials, configurations, targets=()) -> tuple[RateRow, ...]:
    """:class:`RateRow` per configuration (paper counts from each configuration's ``paper`` row)."""
    from cupmech.stats import wilson_interval
    from cupmech.study.perch.statistics import aggregate

    confs = [_conf(c) for c in configurations]
    counts = aggregate(trials, [c["key"] for c in confs])
    out = []
    for c in confs:
        m = counts[c["key"]]
        p = c.get("paper")
        pw = tuple(wilson_interval(p["successes"], p["trials"])) if p else None
        inside = None if not (p and m["trials"]) else bool(pw[0] <= m["rate"] <= pw[1])
        out.append(RateRow(c["key"], c["gripper"], c["motion"], float(c["phi_s_deg"]), m["successes"], m["trials"],
                           tuple(m["wilson95"]) if m["wilson95"] else None, p["successes"] if p else None,
                           p["trials"] if p else None, pw, inside, kind_of(targets, f"rate:{c['key']}")))
    return tuple(out)


@dataclass(frozen=True)
class GripperComparison(_Rows):
    """MD vs Conv at one inclination and motion: rates, Newcombe 95 % interval of MD − Conv."""

    motion: str
    phi_s_deg: float
    md: str
    conv: str
    md_rate: float | None
    conv_rate: float | None
    difference_newcombe95: tuple | None
    md_above_conv: bool | None
    paper_md: str | None
    paper_conv: str | None
    paper_md_above_conv: bool | None
    kind: str


def gripper_comparisons(rates, phi_s_deg: float = 70.0, motions=("forward", "backward")) -> tuple:
    """:class:`GripperComparison` of the MD and Conv rate rows per motion at ``phi_s_deg``."""
    from cupmech.stats import newcombe_interval

    out = []
    for mo in motions:
        sel = {r.gripper: r for r in rates if r.motion == mo and abs(r.phi_s_deg - phi_s_deg) < 1e-6}
        a, b = sel.get("MD"), sel.get("Conv")
        if a is None or b is None:
            continue
        ok = a.trials and b.trials
        ra, rb = (a.successes / a.trials, b.successes / b.trials) if ok else (None, None)
        ci = tuple(newcombe_interval(a.successes, a.trials, b.successes, b.trials)) if ok else None
        pa = f"{a.paper_successes}/{a.paper_trials}" if a.paper_trials else None
        pb = f"{b.paper_successes}/{b.paper_trials}" if b.paper_trials else None
        pabove = (a.paper_successes / a.paper_trials > b.paper_successes / b.paper_trials) if pa and pb else None
        out.append(GripperComparison(mo, phi_s_deg, a.config, b.config, ra, rb, ci, None if not ok else ra > rb,
                                     pa, pb, pabove, CALIBRATED if CALIBRATED in (a.kind, b.kind) else PREDICTED))
    return tuple(out)


@dataclass(frozen=True)
class NuSpread(_Rows):
    """Avg ν_s of the moving configurations beside the paper's, and their spread.

    Attributes
    ----------
    rows : tuple of dict
        ``config``, ``motion``, ``n_successes``, ``model_avg_nu_s`` (mean surface speed at contact
        of the successful perches) and ``paper_avg_nu_s`` [m/s].
    model_spread, paper_spread : float or None
        Pooled standard deviation of the Avg ν_s about their per-motion means [m/s]
        (``sqrt(sum (x - mean_motion)^2 / (N - number of motions))``).
    kind : str
        ``calibrated`` when ``nu_s_spread`` is a target (then also each row's Avg ν_s).
    """

    rows: tuple
    model_spread: float | None
    paper_spread: float | None
    kind: str

    def to_dict(self) -> dict:
        return {"rows": [dict(r) for r in self.rows], "model_spread": self.model_spread,
                "paper_spread": self.paper_spread, "unit": "m/s", "kind": self.kind}


def _pooled_sd(pairs) -> float | None:
    """Pooled sd of values about their group means: ``pairs`` = [(group, value)]."""
    groups: dict = {}
    for g, v in pairs:
        if v is not None:
            groups.setdefault(g, []).append(float(v))
    n = sum(len(v) for v in groups.values())
    dof = n - len(groups)
    if dof < 1:
        return None
    ss = sum((x - sum(v) / len(v)) ** 2 for v in groups.values() for x in v)
    return math.sqrt(ss / dof)


def nu_s_spread(trials, configurations, targets=()) -> NuSpread:
    """:class:`NuSpread` of the moving configurations."""
    hit = trials[touched_mask(trials) & (trials["outcome"] == "success")]
    rows = []
    for c in map(_conf, configurations):
        if c["motion"] == "static":
            continue
        v = hit.loc[hit["config"] == c["key"], "surface_speed"].astype(float)
        p = (c.get("paper") or {}).get("avg_nu_s")
        rows.append({"config": c["key"], "motion": c["motion"], "n_successes": int(len(v)),
                     "model_avg_nu_s": float(v.mean()) if len(v) else None, "paper_avg_nu_s": p})
    return NuSpread(tuple(rows), _pooled_sd((r["motion"], r["model_avg_nu_s"]) for r in rows),
                    _pooled_sd((r["motion"], r["paper_avg_nu_s"]) for r in rows), kind_of(targets, "nu_s_spread"))
