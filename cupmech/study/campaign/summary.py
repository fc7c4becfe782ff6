"""The whole analysis of one simulated campaign: :func:`analyse_campaign` and its :class:`Campaign`."""

from __future__ import annotations

from dataclasses import dataclass, field

from cupmech.study.campaign.base import _conf, _frame
from cupmech.study.campaign.rates import NuSpread, gripper_comparisons, lost_before_contact, nu_s_spread, rate_rows
from cupmech.study.campaign.rectangles import (
    RectangleComparison, campaign_rectangles, classify_impacts, compare_rectangles,
)
from cupmech.study.campaign.windows import PooledWindow, phi_e_distributions, pooled_windows

__all__ = ["Campaign", "analyse_campaign"]


@dataclass(frozen=True)
class Campaign:
    """The paper's analysis of one simulated campaign (:func:`analyse_campaign`).

    ``to_dict()`` is the ``campaign`` block of the perch ``summary.json``
    (``docs/summary_schema.md``); ``to_pandas()`` gives one DataFrame per table.
    """

    trials_scale: int
    targets: tuple
    rates: tuple
    comparisons: tuple
    windows: tuple
    distributions: tuple
    rectangles: tuple
    rectangle_comparison: RectangleComparison | None
    lost: tuple
    nu_s: NuSpread
    impacts: object = field(repr=False, default=None)
    mechanisms: tuple = ()

    def window(self, gripper: str) -> PooledWindow | None:
        return next((w for w in self.windows if w.gripper == gripper), None)

    def to_dict(self) -> dict:
        rin = [r for r in self.rates if r.inside_paper_wilson95 is not None]
        return {
            "sign": "cupmech (phi_e = phi - phi_s, positive = over-rotated); paper_sign blocks: the paper's",
            "trials_scale": self.trials_scale, "calibration_targets": list(self.targets),
            "rates": [r.to_dict() for r in self.rates],
            "rates_inside_paper_wilson95": {"inside": sum(r.inside_paper_wilson95 for r in rin), "of": len(rin)},
            "comparisons": [c.to_dict() for c in self.comparisons],
            "windows": [w.to_dict() for w in self.windows],
            "distributions": [d.to_dict() for d in self.distributions],
            "rectangles": [r.to_dict() for r in self.rectangles],
            "rectangle_comparison": None if self.rectangle_comparison is None else self.rectangle_comparison.to_dict(),
            "lost_before_contact": [x.to_dict() for x in self.lost],
            "nu_s": self.nu_s.to_dict(),
            "mechanisms": [m.to_dict() for m in self.mechanisms],
            "a_failure_range": "the gripper's pooled simulated window (counts at the paper's window beside it)",
        }

    def to_pandas(self) -> dict:
        """``{"rates", "comparisons", "windows", "distributions", "rectangles", "lost", "nu_s", "impacts"}``."""
        import pandas as pd

        return {"rates": _frame(self.rates), "comparisons": _frame(self.comparisons), "windows": _frame(self.windows),
                "distributions": _frame(self.distributions), "rectangles": _frame(self.rectangles),
                "lost": _frame(self.lost), "nu_s": pd.DataFrame(list(self.nu_s.rows)), "impacts": self.impacts}


def analyse_campaign(trials, configurations, targets=(), trials_scale: int = 1, paper_windows=None) -> Campaign:
    """The paper's analysis of a simulated campaign (see the module docstring).

    Parameters
    ----------
    trials : pandas.DataFrame
        The trials table (``trials.parquet``).
    configurations : sequence
        :class:`cupmech.study.perch.Configuration` (or their ``to_dict()``), in report order.
    targets : sequence of str
        Calibration targets (:func:`parse_calibration_targets`).
    trials_scale : int
        K: the trials table holds K times each configuration's count.
    paper_windows : dict, optional
        ``{gripper: (lower, upper)}`` [rad, cupmech sign]; default the paper's.

    Returns
    -------
    Campaign
    """
    confs = [_conf(c) for c in configurations]
    keys = [c["key"] for c in confs]
    grippers = list(dict.fromkeys(c["gripper"] for c in confs))
    trials = trials[trials["config"].isin(keys)]
    wins = pooled_windows(trials, targets, paper_windows, grippers)
    impacts = classify_impacts(trials, {w.gripper: w.bounds() for w in wins})
    rates = rate_rows(trials, confs, targets)
    rects = campaign_rectangles(impacts, trials, paper_windows, grippers)
    from cupmech.study.mechanisms import check_mechanisms

    mech = check_mechanisms(impacts, {r.gripper: None if r.rectangle is None else r.rectangle.to_dict() for r in rects},
                            {w.gripper: w.bounds() for w in wins})
    return Campaign(int(trials_scale), tuple(targets), rates, gripper_comparisons(rates), wins,
                    phi_e_distributions(impacts, confs), rects, compare_rectangles(rects),
                    lost_before_contact(trials, keys), nu_s_spread(trials, confs, targets), impacts, mech)
