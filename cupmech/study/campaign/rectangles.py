"""Paper-rule classes and impact-velocity rectangles of the campaign (Fig. ``collisionveldistribution_horizon``).

A failure with φ_e outside the gripper's tolerable range is an A-failure, every other failure
a V-failure (:func:`classify_impacts`, l. 512-514); per gripper the largest rectangle in the
flights' (ΔV_Zs, ΔV_Ys) at contact with no V-failure (:func:`campaign_rectangles`, l. 514).
"""

from __future__ import annotations

from dataclasses import dataclass

from cupmech.study.campaign.base import PAPER_CLASSES, PREDICTED, _paper_windows, _Rows, touched_mask

__all__ = ["GripperRectangle", "RectangleComparison", "classify_impacts", "campaign_rectangles", "compare_rectangles"]


def classify_impacts(trials, windows: dict) -> "object":
    """The touched flights with their class under the paper's rule.

    Parameters
    ----------
    trials : pandas.DataFrame
        Trials table.
    windows : dict
        ``{gripper: (lower, upper)}`` [rad, cupmech sign] of the tolerable range, or None for a
        gripper without one (every failure a V-failure).

    Returns
    -------
    pandas.DataFrame
        The touched rows with ``paper_class``: ``success``, ``a_failure`` (a failure with φ_e
        outside the closed range), ``v_failure`` (every other failure) or ``diverged`` (no
        impact result).
    """
    import numpy as np

    hit = trials[touched_mask(trials)].copy()
    cls = np.where(hit["outcome"] == "success", "success", "v_failure").astype(object)
    cls[(hit["outcome"] == "diverged").to_numpy()] = "diverged"
    phi = hit["phi_e"].to_numpy(dtype=float)
    for g, w in windows.items():
        if w is None:
            continue
        out = (hit["gripper"] == g).to_numpy() & ((phi < w[0]) | (phi > w[1])) & (cls == "v_failure")
        cls[out] = "a_failure"
    hit["paper_class"] = cls
    return hit.reset_index(drop=True)


@dataclass(frozen=True)
class GripperRectangle(_Rows):
    """The campaign rectangle of one gripper (paper rule, A-failures at the pooled window).

    Attributes
    ----------
    gripper : str
    rectangle : cupmech.classify.Rectangle or None
        Bounds [m/s] (None: no success).
    counts : dict
        Touched flights by paper-rule class.
    modes : dict
        ``{paper class: {impact mode: count}}``.
    a_failures_paper_window : int
        A-failures when the paper's printed window (cupmech sign) is the tolerable range.
    rectangle_paper_window : cupmech.classify.Rectangle or None
        The rectangle under that split.
    """

    gripper: str
    rectangle: object
    counts: dict
    modes: dict
    a_failures_paper_window: int | None
    rectangle_paper_window: object = None
    kind: str = PREDICTED

    def to_dict(self) -> dict:
        def rect(r):
            return None if r is None else {**r.to_dict(), "dv_ys_width": r.height, "dv_zs_width": r.width}

        return {"gripper": self.gripper, "rectangle": rect(self.rectangle), "counts": dict(self.counts),
                "modes": {k: dict(v) for k, v in self.modes.items()},
                "a_failures_paper_window": self.a_failures_paper_window,
                "rectangle_paper_window": rect(self.rectangle_paper_window), "kind": self.kind}


def _rectangle(points):
    from cupmech.classify import feasibility_rectangle

    return feasibility_rectangle(points.assign(outcome=points["paper_class"])[["dv_zs", "dv_ys", "outcome"]])


def campaign_rectangles(impacts, trials, paper_windows=None, grippers=None) -> tuple[GripperRectangle, ...]:
    """Per gripper the paper's rectangle in the flights' actual (ΔV_Zs, ΔV_Ys) at contact.

    Parameters
    ----------
    impacts : pandas.DataFrame
        :func:`classify_impacts` at the pooled windows.
    trials : pandas.DataFrame
        The trials table (for the split at the paper's windows).
    paper_windows : dict, optional
        ``{gripper: (lower, upper)}`` [rad, cupmech sign]; default the paper's.
    grippers : sequence of str, optional

    Returns
    -------
    tuple of GripperRectangle
    """
    pw = _paper_windows(paper_windows)
    at_paper = classify_impacts(trials, {g: pw.get(str(g)) for g in set(trials["gripper"])})
    out = []
    for g in grippers if grippers is not None else list(dict.fromkeys(impacts["gripper"])):
        sub = impacts[impacts["gripper"] == g]
        counts = {c: int((sub["paper_class"] == c).sum()) for c in PAPER_CLASSES}
        modes = {c: {str(m): int(n) for m, n in sub.loc[sub["paper_class"] == c, "mode"].fillna("none")
                     .value_counts().sort_index().items()} for c in PAPER_CLASSES if counts[c]}
        ap = at_paper[at_paper["gripper"] == g]
        has_paper = str(g) in pw
        out.append(GripperRectangle(str(g), _rectangle(sub), counts, modes,
                                    int((ap["paper_class"] == "a_failure").sum()) if has_paper else None,
                                    _rectangle(ap) if has_paper else None))
    return tuple(out)


@dataclass(frozen=True)
class RectangleComparison(_Rows):
    """MD vs Conv: ΔV_Ys widths [m/s] and areas [m²/s²] of the campaign rectangles.

    ``md_wider`` is the paper's finding ("significantly larger ... in the tangential direction",
    l. 525) read on the model: MD's ΔV_Ys width strictly larger than Conv's (0 without a rectangle).
    """

    md_dv_ys_width: float
    conv_dv_ys_width: float
    md_area: float
    conv_area: float
    md_wider: bool
    paper: str = "MD larger, significantly in the tangential direction (ΔV_Ys)"
    kind: str = PREDICTED


def compare_rectangles(rects, md: str = "MD", conv: str = "Conv") -> RectangleComparison | None:
    """:class:`RectangleComparison` of two grippers' :class:`GripperRectangle` (None if one is missing)."""
    by = {r.gripper: r.rectangle for r in rects}
    if md not in by or conv not in by:
        return None
    wm, wc = ((0.0, 0.0) if r is None else (r.height, r.area) for r in (by[md], by[conv]))
    return RectangleComparison(wm[0], wc[0], wm[1], wc[1], wm[0] > wc[0])
