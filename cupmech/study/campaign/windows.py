"""Attitude-error windows from the campaign's flights (Fig. ``angleerrorsdistri``, l. 508-510).

The tolerable range of a gripper is the range of φ_e over all its successful perches, pooled
over motions and inclinations (:func:`pooled_windows`); per configuration the φ_e
distribution of the successes (:func:`phi_e_distributions`).
"""

from __future__ import annotations

from dataclasses import dataclass

from cupmech.study.campaign.base import (
    PREDICTED, WINDOW_BAND_DEG, _conf, _deg, _paper_windows, _Rows, _to_paper_sign, kind_of, touched_mask,
)

__all__ = ["PooledWindow", "PhiEDistribution", "pooled_windows", "phi_e_distributions"]


@dataclass(frozen=True)
class PooledWindow(_Rows):
    """Range of φ_e over all successful perches of one gripper (cupmech sign).

    Attributes
    ----------
    gripper : str
    n_successes : int
    lower, upper : float or None
        Model window [rad] (None without a success).
    paper_lower, paper_upper : float or None
        The paper's printed window in cupmech's sign [rad] (None: no paper window).
    kind : str
        ``calibrated`` (``window:<gripper>`` is a target) or ``predicted``.
    """

    gripper: str
    n_successes: int
    lower: float | None
    upper: float | None
    paper_lower: float | None
    paper_upper: float | None
    kind: str

    @property
    def band_deg(self) -> float:
        """Acceptance band of each edge against the paper's [deg] (:data:`WINDOW_BAND_DEG`)."""
        return WINDOW_BAND_DEG[self.kind]

    def bounds(self):
        """``(lower, upper)`` [rad] or None."""
        return None if self.lower is None else (self.lower, self.upper)

    def to_dict(self) -> dict:
        lo, hi, plo, phi = (_deg(v) for v in (self.lower, self.upper, self.paper_lower, self.paper_upper))
        d = {"gripper": self.gripper, "sign": "cupmech", "n_successes": self.n_successes, "lower_deg": lo,
             "upper_deg": hi, "width_deg": None if lo is None else hi - lo, "paper_lower_deg": plo,
             "paper_upper_deg": phi, "failure_edge": "lower", "kind": self.kind, "band_deg": self.band_deg,
             "paper_sign": {"model": _to_paper_sign(lo, hi), "paper": _to_paper_sign(plo, phi)}}
        for edge, m, p in (("lower", lo, plo), ("upper", hi, phi)):
            diff = None if m is None or p is None else m - p
            d[f"difference_{edge}_deg"] = diff
            d[f"within_{edge}"] = None if diff is None else abs(diff) <= self.band_deg + 1e-9
        return d


def pooled_windows(trials, targets=(), paper_windows=None, grippers=None) -> tuple[PooledWindow, ...]:
    """The pooled φ_e window of every gripper from its successful perches.

    Parameters
    ----------
    trials : pandas.DataFrame
        Trials table (see the module docstring); only touched flights count.
    targets : sequence of str
        Calibration targets (:func:`parse_calibration_targets`).
    paper_windows : dict, optional
        ``{gripper: (lower, upper)}`` [rad, cupmech sign]; default the paper's
        (:func:`cupmech.paperdata.paper_attitude_windows`).
    grippers : sequence of str, optional
        Output order (default: order of appearance).

    Returns
    -------
    tuple of PooledWindow
    """
    from cupmech.classify import attitude_window

    pw = _paper_windows(paper_windows)
    hit = trials[touched_mask(trials)]
    out = []
    for g in grippers if grippers is not None else list(dict.fromkeys(trials["gripper"])):
        s = hit[(hit["gripper"] == g) & (hit["outcome"] == "success")]
        w = attitude_window(s[["phi_e", "outcome"]]) if len(s) else None  # no A-failure given: the range
        p = pw.get(str(g))
        out.append(PooledWindow(str(g), int(len(s)), None if w is None else w.lower, None if w is None else w.upper,
                                None if p is None else p[0], None if p is None else p[1],
                                kind_of(targets, f"window:{g}")))
    return tuple(out)


@dataclass(frozen=True)
class PhiEDistribution(_Rows):
    """φ_e of the successful perches of one configuration (a box of Fig. ``angleerrorsdistri``).

    Attributes
    ----------
    config, gripper, motion : str
    phi_s_deg : float
        Inclination [deg].
    n_successes : int
    quantiles_deg : tuple or None
        ``(min, q1, median, q3, max)`` [deg, cupmech sign] (linear interpolation).
    mean_deg : float or None
    a_failures_deg : tuple of float
        φ_e of the failures past the gripper's pooled window [deg, cupmech sign].
    """

    config: str
    gripper: str
    motion: str
    phi_s_deg: float
    n_successes: int
    quantiles_deg: tuple | None
    mean_deg: float | None
    a_failures_deg: tuple = ()
    kind: str = PREDICTED

    def to_dict(self) -> dict:
        q = self.quantiles_deg or (None,) * 5
        names = ("min_deg", "q1_deg", "median_deg", "q3_deg", "max_deg")
        d = {"config": self.config, "gripper": self.gripper, "motion": self.motion, "phi_s_deg": self.phi_s_deg,
             "sign": "cupmech", "n_successes": self.n_successes, **dict(zip(names, q)), "mean_deg": self.mean_deg,
             "n_a_failures": len(self.a_failures_deg), "a_failures_deg": list(self.a_failures_deg), "kind": self.kind}
        d["paper_sign"] = None if q[0] is None else {
            "min_deg": -q[4], "median_deg": -q[2], "max_deg": -q[0]}
        return d


def phi_e_distributions(impacts, configurations=None) -> tuple[PhiEDistribution, ...]:
    """Per configuration the φ_e distribution of the successes and the A-failures' φ_e.

    Parameters
    ----------
    impacts : pandas.DataFrame
        :func:`classify_impacts` result (touched flights with ``paper_class``).
    configurations : sequence, optional
        Configurations (objects or dicts with ``key``, ``gripper``, ``motion``, ``phi_s_deg``) in
        output order; default: those of ``impacts`` in order of appearance.

    Returns
    -------
    tuple of PhiEDistribution
    """
    import numpy as np

    if configurations is None:
        configurations = impacts.drop_duplicates("config").rename(columns={"config": "key"}).to_dict("records")
    out = []
    for c in map(_conf, configurations):
        sub = impacts[impacts["config"] == c["key"]]
        s = np.degrees(sub.loc[sub["paper_class"] == "success", "phi_e"].to_numpy(dtype=float))
        a = np.degrees(sub.loc[sub["paper_class"] == "a_failure", "phi_e"].to_numpy(dtype=float))
        q = tuple(float(v) for v in np.percentile(s, [0, 25, 50, 75, 100])) if s.size else None
        out.append(PhiEDistribution(str(c["key"]), str(c["gripper"]), str(c["motion"]), float(c["phi_s_deg"]),
                                    int(s.size), q, float(s.mean()) if s.size else None,
                                    tuple(float(v) for v in np.sort(a))))
    return tuple(out)
