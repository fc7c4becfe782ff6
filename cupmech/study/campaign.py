"""The paper's analysis applied to a simulated perch campaign (Sec. IV-C, l. 496-514).

Input: the trials table of :func:`cupmech.study.perch.run_perch_study` (``trials.parquet``: one
row per simulated flight, columns ``config``, ``trial``, ``gripper``, ``motion``,
``phi_s_deg``, ``flight_status``, ``outcome``, ``mode``, ``phi_e`` [rad], ``dv_ys``, ``dv_zs``
[m/s], ``surface_speed`` [m/s]). Every function is pure (no file or network access); the
results are frozen objects with ``to_dict()`` (JSON-ready) and ``to_pandas()``.

The analysis, as the paper does it with its flights
--------------------------------------------------
* **Touched / lost.** A flight whose status is not ``contact`` never touched the surface: it has
  no impact velocity, is counted "lost before contact" per configuration (by flight status) and
  enters neither a window nor a scatter (:func:`lost_before_contact`). A touched flight whose
  impact simulation failed numerically (outcome ``diverged``) is no observation either: it is
  counted apart and drawn as a grey cross, never a V- or A-failure.
* **Windows** (Fig. ``angleerrorsdistri``, l. 508-510). The tolerable range of a gripper is the
  range of φ_e over all its successful perches, pooled over static / forward / backward and
  47-90° (:func:`pooled_windows`; :func:`cupmech.classify.attitude_window` of the successes
  alone, which is their range). Per configuration the φ_e distribution of the successes is
  reported as the figure's box plots (:func:`phi_e_distributions`).
* **A- and V-failures** (l. 512-514). A failure whose φ_e lies outside the gripper's tolerable
  range (closed interval) is an A-failure, every other failure a V-failure
  (:func:`classify_impacts`). *The tolerable range used is the gripper's pooled simulated
  window* (the paper's own procedure on the simulated flights: its range is that of its own
  successes); the A-failure count under the paper's printed window (converted to cupmech's sign)
  is reported beside it. A gripper without a success has no range: every failure is a V-failure.
  The impact model's own mechanism (``mode``: ``peel``, ``bounce``, ``no_seal``, ``collision``,
  ``no_activation``) is reported beside the paper-rule class.
* **Rectangles** (Fig. ``collisionveldistribution_horizon``, l. 514). Per gripper the largest
  rectangle in the scatter of the flights' actual (ΔV_Zs, ΔV_Ys) at contact that holds no
  V-failure and has a success on each side, A-failures ignored
  (:func:`cupmech.classify.feasibility_rectangle` on the paper-rule classes).
* **Rates.** The model's successes at N = K·n trials with their Wilson 95 % interval beside the
  paper's count and its Wilson interval at the paper's n; a model rate is "inside" when it lies
  in the paper's interval (:func:`rate_rows`). MD vs Conv at 70° per motion with Newcombe's
  interval of the difference (:func:`gripper_comparisons`).
* **Avg ν_s** (Tables IV-V). Per moving configuration the mean surface speed at contact of the
  successful perches beside the paper's, and their spread: the pooled standard deviation about
  the per-motion means (:func:`nu_s_spread`).

Signs
-----
Every φ_e here is cupmech's (φ − φ_s, positive = over-rotated; ``docs/ARCHITECTURE.md``). The
paper's numbers enter only through :func:`cupmech.paperdata.paper_attitude_windows`; every
window also carries its values in the paper's sign (``paper_sign``, via
:func:`cupmech.paperdata.phi_e_to_paper`).

Calibrated or predicted
-----------------------
A perch study may list ``calibration_targets`` (:func:`parse_calibration_targets`; vocabulary
``window:MD``, ``window:Conv``, ``nu_s_spread``, ``rate:<configuration key>``). Every row
carries ``kind``: ``calibrated`` when its quantity is such a target, else ``predicted``
(:func:`kind_of`). A comparison is calibrated when one of its rates is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cupmech.errors import CupmechInputError

__all__ = [
    "CALIBRATED", "PREDICTED", "TARGET_NAMES", "WINDOW_BAND_DEG", "PAPER_CLASSES",
    "parse_calibration_targets", "kind_of", "touched_mask",
    "PooledWindow", "PhiEDistribution", "GripperRectangle", "RectangleComparison", "LostCount", "RateRow",
    "GripperComparison", "NuSpread", "Campaign",
    "pooled_windows", "phi_e_distributions", "classify_impacts", "campaign_rectangles", "compare_rectangles",
    "lost_before_contact", "rate_rows", "gripper_comparisons", "nu_s_spread", "analyse_campaign",
    "campaign_markdown", "campaign_rows", "write_campaign_plots",
]

CALIBRATED = "calibrated"
PREDICTED = "predicted"
#: fixed calibration-target names (besides ``rate:<configuration key>``)
TARGET_NAMES = ("window:MD", "window:Conv", "nu_s_spread")
#: acceptance band of a pooled window edge against the paper's [deg], by kind
WINDOW_BAND_DEG = {CALIBRATED: 3.0, PREDICTED: 5.0}
#: classes of a touched flight under the paper's rule (``diverged``: no impact result)
PAPER_CLASSES = ("success", "v_failure", "a_failure", "diverged")
_DEG = 180.0 / math.pi


# ============================================================================ calibration targets
def parse_calibration_targets(raw, config_keys, where: str = "calibration_targets") -> tuple[str, ...]:
    """Validate a study's ``calibration_targets`` list.

    Parameters
    ----------
    raw : list of str or None
        The entries as read from the study file (None: no target).
    config_keys : sequence of str
        The study's configuration keys (for ``rate:<key>``).
    where : str
        Prefix of the error message (file name).

    Returns
    -------
    tuple of str
        The entries, in file order, without repetitions.

    Raises
    ------
    CupmechInputError
        Not a list of strings, or an entry outside the vocabulary (one line naming the field and
        the allowed values).
    """
    keys = list(config_keys)
    allowed = ", ".join(TARGET_NAMES) + ", rate:<configuration key> (" + ", ".join(keys) + ")"
    if raw is None:
        return ()
    if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
        raise CupmechInputError(f"{where}: calibration_targets: must be a list of strings; allowed: {allowed}")
    ok = set(TARGET_NAMES) | {f"rate:{k}" for k in keys}
    for i, x in enumerate(raw):
        if x not in ok:
            raise CupmechInputError(f"{where}: calibration_targets[{i}]: {x!r} is not allowed; allowed: {allowed}")
    return tuple(dict.fromkeys(raw))


def kind_of(targets, *names: str) -> str:
    """``"calibrated"`` when one of ``names`` is in ``targets``, else ``"predicted"``."""
    return CALIBRATED if any(n in set(targets) for n in names) else PREDICTED


# ============================================================================ helpers
class _Rows:
    """A tuple of row objects with ``to_dict()``: ``to_dict()`` lists them, ``to_pandas()`` tabulates."""

    def to_dict(self) -> dict:
        return {k: (v.to_dict() if hasattr(v, "to_dict") else v) for k, v in self.__dict__.items()}

    def to_pandas(self):
        import pandas as pd

        return pd.json_normalize([self.to_dict()])


def _frame(rows):
    import pandas as pd

    return pd.json_normalize([r.to_dict() for r in rows]) if rows else pd.DataFrame()


def touched_mask(trials):
    """Boolean Series: the flight touched the surface (``flight_status == "contact"``)."""
    return trials["flight_status"].astype(str) == "contact"


def _deg(x):
    return None if x is None else float(x) * _DEG


def _paper_windows(paper_windows):
    """``{gripper: (lower, upper)}`` [rad, cupmech sign] of the paper (default: data/)."""
    if paper_windows is not None:
        return {g: (float(a), float(b)) for g, (a, b) in paper_windows.items()}
    from cupmech.paperdata import paper_attitude_windows

    pw = paper_attitude_windows()
    return {str(g): (math.radians(r["lower_deg"]), math.radians(r["upper_deg"])) for g, r in pw.iterrows()}


def _to_paper_sign(lo_deg, hi_deg):
    """A window [deg, cupmech sign] in the paper's sign: ``{"lower_deg", "upper_deg"}``."""
    from cupmech.paperdata import phi_e_to_paper

    if lo_deg is None:
        return None
    a, b = phi_e_to_paper(lo_deg), phi_e_to_paper(hi_deg)
    return {"lower_deg": min(a, b), "upper_deg": max(a, b)}


# ============================================================================ windows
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


# ============================================================================ classes and rectangles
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


# ============================================================================ lost, rates, ν_s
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


def _conf(c) -> dict:
    """A configuration as a dict (:class:`cupmech.study.perch.Configuration` or its ``to_dict()``)."""
    return c.to_dict() if hasattr(c, "to_dict") else dict(c)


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


# ============================================================================ everything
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


# ============================================================================ report
def _f(x, fmt="{:+.1f}"):
    return "–" if x is None else fmt.format(x)


def _pct(x):
    return "–" if x is None else f"{100 * x:.0f} %"


def _ci(ci):
    return "–" if not ci else f"[{_pct(ci[0])}, {_pct(ci[1])}]"


def _md_rates(c: dict) -> list[str]:
    L = ["| configuration | paper k/n [Wilson 95 %] | model k/N [Wilson 95 %] | model rate inside the paper's interval | kind |",
         "|---|---|---|---|---|"]
    for r in c["rates"]:
        p = "–" if r["paper_trials"] is None else (f"{r['paper_successes']}/{r['paper_trials']} ({_pct(r['paper_rate'])}) "
                                                   f"{_ci(r['paper_wilson95'])}")
        ins = {None: "–", True: "yes", False: "**no**"}[r["inside_paper_wilson95"]]
        L.append(f"| {r['config']} | {p} | {r['successes']}/{r['trials']} ({_pct(r['rate'])}) {_ci(r['wilson95'])} | "
                 f"{ins} | {r['kind']} |")
    n = c["rates_inside_paper_wilson95"]
    L += ["", f"**{n['inside']} of {n['of']}** model rates lie inside the paper's Wilson 95 % interval "
          f"(the paper's interval at its own trial count; the model's at K·n, K = {c['trials_scale']}).", ""]
    if c["comparisons"]:
        L += ["MD-Gripper vs Conv-Cups (model rates; 95 % interval of MD − Conv: Newcombe's hybrid score):", "",
              "| motion | φ_s [deg] | paper MD / Conv | model MD / Conv | MD − Conv [95 %] | MD above Conv: model (paper) | kind |",
              "|---|---|---|---|---|---|---|"]
        for g in c["comparisons"]:
            ci = g["difference_newcombe95"]
            d = "–" if ci is None else f"{100 * (g['md_rate'] - g['conv_rate']):+.0f} pts [{100 * ci[0]:+.0f}, {100 * ci[1]:+.0f}]"
            yes = {None: "–", True: "yes", False: "**no**"}
            L.append(f"| {g['motion']} | {g['phi_s_deg']:g} | {g['paper_md']} / {g['paper_conv']} | {_pct(g['md_rate'])} / "
                     f"{_pct(g['conv_rate'])} | {d} | {yes[g['md_above_conv']]} ({yes[g['paper_md_above_conv']]}) | {g['kind']} |")
        L.append("")
    return L


def _md_windows(c: dict) -> list[str]:
    L = ["Pooled over every successful perch of the gripper (static, forward, backward; all inclinations). Angles in "
         "cupmech's sign (φ_e = φ − φ_s, positive = over-rotated); the paper's sign (positive = under-rotated) in the "
         "last column. The paper's A-failures lie past its upper limits, in cupmech's sign below the lower edge "
         "(the *failure edge*). Band: ±3° for a calibrated, ±5° for a predicted window.", "",
         "| gripper | successes | model [deg] | paper [deg] | model − paper, lower / upper [deg] | band | within, lower / upper | kind | model / paper in the paper's sign [deg] |",
         "|---|---|---|---|---|---|---|---|---|"]
    yes = {None: "–", True: "yes", False: "**no**"}
    for w in c["windows"]:
        ps = w["paper_sign"]
        pss = " / ".join("–" if x is None else f"({x['lower_deg']:+.1f}, {x['upper_deg']:+.1f})" for x in (ps["model"], ps["paper"]))
        L.append(f"| {w['gripper']} | {w['n_successes']} | ({_f(w['lower_deg'])}, {_f(w['upper_deg'])}) | "
                 f"({_f(w['paper_lower_deg'])}, {_f(w['paper_upper_deg'])}) | {_f(w['difference_lower_deg'])} / "
                 f"{_f(w['difference_upper_deg'])} | ±{w['band_deg']:.0f} | {yes[w['within_lower']]} / "
                 f"{yes[w['within_upper']]} | {w['kind']} | {pss} |")
    L += ["", "φ_e of the successes per configuration (the boxes of Fig. `angleerrorsdistri`; cupmech's sign, median "
          "in the paper's sign beside it) and the A-failures past the gripper's pooled window:", "",
          "| configuration | successes | min | q1 | median | q3 | max [deg] | median, paper's sign | A-failures φ_e [deg] | kind |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for d in c["distributions"]:
        a = ", ".join(f"{x:+.1f}" for x in d["a_failures_deg"]) or "–"
        ps = d["paper_sign"]
        L.append(f"| {d['config']} | {d['n_successes']} | {_f(d['min_deg'])} | {_f(d['q1_deg'])} | {_f(d['median_deg'])} | "
                 f"{_f(d['q3_deg'])} | {_f(d['max_deg'])} | {_f(ps['median_deg'] if ps else None)} | {a} | {d['kind']} |")
    return L + [""]


def _md_rect(r):
    if r is None:
        return "none | none | 0 | 0 | 0"
    return (f"[{r['dv_zs_min']:+.2f}, {r['dv_zs_max']:+.2f}] | [{r['dv_ys_min']:+.2f}, {r['dv_ys_max']:+.2f}] | "
            f"{r['dv_ys_width']:.2f} | {r['dv_zs_width']:.2f} | {r['area']:.3f}")


def _md_rectangles(c: dict) -> list[str]:
    L = ["The largest rectangle in the flights' actual (ΔV_Zs, ΔV_Ys) at contact with no V-failure and a success on "
         "each side (l. 514). A-failure: a failure with φ_e outside the gripper's pooled simulated window (the paper's "
         "procedure on the simulated flights); every other failure is a V-failure. The A-failure count and the "
         "rectangle with the paper's printed window as the tolerable range are given beside. Flights lost before "
         "contact are not in the scatter; `diverged` impacts (no result) are counted apart.", "",
         "| gripper | success / V / A / diverged | ΔV_Zs range [m/s] | ΔV_Ys range [m/s] | ΔV_Ys width | ΔV_Zs width | area [m²/s²] | A at the paper's window | rectangle at the paper's window: ΔV_Ys width | kind |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for r in c["rectangles"]:
        k = r["counts"]
        rp = r["rectangle_paper_window"]
        L.append(f"| {r['gripper']} | {k['success']} / {k['v_failure']} / {k['a_failure']} / {k['diverged']} | "
                 f"{_md_rect(r['rectangle'])} | {_f(r['a_failures_paper_window'], '{}')} | "
                 f"{'–' if rp is None else format(rp['dv_ys_width'], '.2f')} | {r['kind']} |")
    L += ["", "The impact model's own mechanism beside the paper-rule class:", "",
          "| gripper | class | impact modes |", "|---|---|---|"]
    for r in c["rectangles"]:
        for cls, modes in r["modes"].items():
            L.append(f"| {r['gripper']} | {cls} | {', '.join(f'{m} {n}' for m, n in modes.items())} |")
    rc = c.get("rectangle_comparison")
    if rc:
        L += ["", f"MD vs Conv ({rc['kind']}): ΔV_Ys width {rc['md_dv_ys_width']:.2f} vs {rc['conv_dv_ys_width']:.2f} m/s, "
              f"area {rc['md_area']:.3f} vs {rc['conv_area']:.3f} m²/s². Paper: {rc['paper']} → "
              f"{'**agrees**' if rc['md_wider'] else '**disagrees**'}."]
    return L + [""]


def _md_lost(c: dict) -> list[str]:
    L = ["| configuration | trials | touched | lost before contact (by flight status) | impact diverged |", "|---|---|---|---|---|"]
    for x in c["lost_before_contact"]:
        st = ", ".join(f"{a} {b}" for a, b in x["by_status"].items())
        L.append(f"| {x['config']} | {x['trials']} | {x['touched']} | {x['lost']}{f' ({st})' if st else ''} | {x['diverged']} |")
    tot = sum(x["lost"] for x in c["lost_before_contact"])
    n = sum(x["trials"] for x in c["lost_before_contact"])
    return L + ["", f"Lost before contact: {tot} of {n} flights.", ""]


def _md_nu(c: dict) -> list[str]:
    nu = c["nu_s"]
    L = ["Avg ν_s: mean surface speed at contact of the successful perches (m/s; the configurations' nominal top "
         "speed is the paper's Avg ν_s).", "", "| configuration | successes | paper | model | kind |", "|---|---|---|---|---|"]
    for r in nu["rows"]:
        L.append(f"| {r['config']} | {r['n_successes']} | {_f(r['paper_avg_nu_s'], '{:+.2f}')} | "
                 f"{_f(r['model_avg_nu_s'], '{:+.2f}')} | {nu['kind']} |")
    return L + ["", f"Spread of Avg ν_s (pooled sd about the per-motion means): paper {_f(nu['paper_spread'], '{:.3f}')}, "
                f"model {_f(nu['model_spread'], '{:.3f}')} m/s ({nu['kind']}).", ""]


def campaign_markdown(c: dict, plots=(), base=None, level: int = 2) -> list[str]:
    """Markdown lines of a campaign analysis (:meth:`Campaign.to_dict`).

    Parameters
    ----------
    c : dict
        The ``campaign`` block of a perch ``summary.json``.
    plots : sequence of pathlib.Path
        Figures to link (PNG files are embedded).
    base : pathlib.Path, optional
        Folder the links are relative to.
    level : int
        Heading level of the section.
    """
    h = "#" * level
    tg = ", ".join(f"`{t}`" for t in c["calibration_targets"]) or "none (every row is predicted)"
    L = [f"{h} The paper's analysis of the simulated campaign", "",
         f"Trials per configuration: K = {c['trials_scale']} times the paper's count. Calibration targets of the study "
         f"(`calibration_targets`): {tg}. Rows marked **calibrated** are targets (agreement by construction); "
         "**predicted** rows were not fitted.", "",
         f"{h}# Success rates", ""] + _md_rates(c)
    L += [f"{h}# Attitude-error windows from the flights (Fig. `angleerrorsdistri`)", ""] + _md_windows(c)
    L += [f"{h}# Impact-velocity rectangles from the flights (Fig. `collisionveldistribution_horizon`)", ""]
    L += _md_rectangles(c) + [f"{h}# Flights lost before contact", ""] + _md_lost(c)
    L += [f"{h}# Surface speed at impact", ""] + _md_nu(c)
    if c.get("mechanisms"):
        from cupmech.study.mechanisms import MechanismCheck, mechanisms_markdown

        L += mechanisms_markdown([MechanismCheck(**m) for m in c["mechanisms"]], level + 1)
    pngs = [p for p in plots if str(p).endswith(".png")]
    if pngs:
        from pathlib import Path

        L += [f"![{Path(p).stem}]({(Path(p).relative_to(base) if base else Path(p)).as_posix()})" for p in pngs] + [""]
    return L


def campaign_rows(c: dict) -> list[dict]:
    """The campaign as flat report rows (``section`` ``campaign_*``, each with ``kind``)."""
    rows = [{"section": "campaign_rate", **r} for r in c["rates"]]
    rows.append({"section": "campaign_rates_inside", **c["rates_inside_paper_wilson95"], "kind": (
        "calibrated" if any(r["kind"] == CALIBRATED for r in c["rates"]) else "predicted")})
    rows += [{"section": "campaign_comparison", **g} for g in c["comparisons"]]
    rows += [{"section": "campaign_window", **w} for w in c["windows"]]
    rows += [{"section": "campaign_phi_e", **d} for d in c["distributions"]]
    rows += [{"section": "campaign_rectangle", **r} for r in c["rectangles"]]
    if c.get("rectangle_comparison"):
        rows.append({"section": "campaign_rectangle_comparison", **c["rectangle_comparison"]})
    rows += [{"section": "campaign_lost", **x} for x in c["lost_before_contact"]]
    rows.append({"section": "campaign_nu_s", **c["nu_s"]})
    rows += [{"section": "campaign_mechanism", **m, "kind": PREDICTED} for m in c.get("mechanisms", [])]
    return rows


def write_campaign_plots(campaign: Campaign, folder) -> list:
    """Figs. ``angleerrorsdistri`` and ``collisionveldistribution_horizon`` of the campaign as PNG + SVG.

    Returns
    -------
    list of pathlib.Path
        ``folder/campaign_phi_e.*`` and ``folder/campaign_impact_velocities.*``.
    """
    from cupmech.export import plots as P

    wins = {w.gripper: w.bounds() for w in campaign.windows}
    paper = {w.gripper: (w.paper_lower, w.paper_upper) for w in campaign.windows if w.paper_lower is not None}
    order = [d.config for d in sorted(campaign.distributions, key=lambda d: d.gripper == "Conv")]  # Conv on the right
    fig = P.new_figure(figsize=(max(6.0, 0.55 * len(order) + 4.0), 4.2))
    P.plot_campaign_phi_e(campaign.impacts, wins, paper, order=order, ax=fig.add_subplot(1, 1, 1))
    out = P.save_figure(fig, f"{folder}/campaign_phi_e")
    rects = {r.gripper: r.rectangle for r in campaign.rectangles}
    grippers = [g for g in ("MD", "Conv") if g in rects] or list(rects)
    fig = P.new_figure(figsize=(4.6 * max(len(grippers), 1), 4.2))
    axes = [fig.add_subplot(1, max(len(grippers), 1), i + 1) for i in range(max(len(grippers), 1))]
    P.plot_campaign_velocities(campaign.impacts, rects, grippers=grippers, ax=axes)
    return out + P.save_figure(fig, f"{folder}/campaign_impact_velocities")
