"""Plots of study results: velocity maps, attitude windows, design-study curves.

Every plotting function takes ``ax=None`` (a new figure is made when omitted) and returns the
axes; nothing calls ``show()`` and pyplot is never used (figures are
:class:`matplotlib.figure.Figure` objects, so no GUI backend is touched). matplotlib is
imported inside the functions, keeping ``import cupmech`` light. Save with
:func:`save_figure` (PNG and SVG).

Conventions follow the paper's figures: the velocity map has ΔV_Zs on the horizontal and ΔV_Ys
on the vertical axis, successes as blue dots, velocity failures as red dots, angle failures as
light-red diamonds, and the feasibility rectangle as a shaded area (green for the MD-Gripper,
yellow for the Conv-Cups). Angles are shown in degrees.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

__all__ = [
    "new_figure", "save_figure", "design_color", "plot_velocity_map", "plot_attitude_windows",
    "plot_design_study", "plot_campaign_phi_e", "plot_campaign_velocities", "OUTCOME_STYLE", "MOTION_COLOR",
    "readable",
]

#: a number glued to a unit of several words (a study's design key, e.g. ``outer_shore_a=35Shore A``)
_GLUED_UNIT = re.compile(r"(\d)(Shore [A-Z0-9]+\b)")


def readable(text):
    """``text`` as a plot shows it: a multi-word unit set off from its number (``35 Shore A``).

    Design keys keep the compact form (they name stored points); only what is drawn changes.
    """
    return _GLUED_UNIT.sub(r"\1 \2", text) if isinstance(text, str) else text


#: marker style per outcome (matplotlib scatter keywords)
OUTCOME_STYLE = {
    "success": dict(marker="o", color="#1f5fd6", s=18, label="success", zorder=3),
    "v_failure": dict(marker="o", color="#d62728", s=18, label="V failure", zorder=3),
    "a_failure": dict(marker="D", color="#f4a3a3", s=20, label="A failure", zorder=3),
    "diverged": dict(marker="x", color="0.45", s=18, label="diverged", zorder=3),
}


#: box colour per surface motion in Fig. ``angleerrorsdistri`` (static blue, forward green, backward yellow)
MOTION_COLOR = {"static": "#5b8fd9", "forward": "#4caf50", "backward": "#e6c300"}
#: full names of the paper's grippers (panel titles)
_GRIPPER_NAME = {"MD": "MD-Gripper", "Conv": "Conv-Cups"}


def new_figure(figsize=(5.0, 4.0)):
    """A new :class:`matplotlib.figure.Figure` (no pyplot, no GUI backend)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def _ax_or_new(ax, figsize=(5.0, 4.0)):
    if ax is not None:
        return ax
    return new_figure(figsize).add_subplot(1, 1, 1)


def save_figure(fig_or_ax, stem, formats=("png", "svg"), dpi: int = 150) -> list[Path]:
    """Save a figure (or the figure of an axes) as ``stem.png`` and ``stem.svg``.

    Parameters
    ----------
    fig_or_ax : matplotlib Figure or Axes
    stem : str or pathlib.Path
        Path without suffix; the folder is created.
    formats : sequence of str
        File formats (suffixes).
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    list of pathlib.Path
    """
    fig = getattr(fig_or_ax, "figure", None) if not hasattr(fig_or_ax, "savefig") else fig_or_ax
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for fmt in formats:
        p = stem.with_name(f"{stem.name}.{fmt}")
        fig.savefig(p, dpi=dpi, metadata={"Date": None} if fmt == "svg" else None)
        out.append(p)
    return out


def design_color(name: str) -> str:
    """Rectangle colour of a design: green for MD-Gripper, yellow for Conv-Cups (the paper's)."""
    n = name.lower()
    if n.startswith("md"):
        return "#2ca02c"
    if "conv" in n:
        return "#e6c300"
    return "#17becf"


def _rect_bounds(rect):
    if rect is None:
        return None
    if isinstance(rect, dict):
        return rect["dv_zs_min"], rect["dv_zs_max"], rect["dv_ys_min"], rect["dv_ys_max"]
    return rect.dv_zs_min, rect.dv_zs_max, rect.dv_ys_min, rect.dv_ys_max


def plot_velocity_map(points, rect=None, ax=None, title: str | None = None, color: str = "#2ca02c",
                      legend: bool = True, label: str = "feasible region"):
    """Impact-velocity map: outcomes in the (ΔV_Zs, ΔV_Ys) plane and the feasibility rectangle.

    Parameters
    ----------
    points : pandas.DataFrame
        Columns ``dv_zs``, ``dv_ys`` [m/s] and ``outcome``.
    rect : Rectangle or dict, optional
        Feasibility rectangle (``cupmech.classify.Rectangle`` or its ``to_dict()``).
    ax : matplotlib Axes, optional
    title : str, optional
    color : str
        Fill colour of the rectangle.
    legend : bool
        Draw a legend.
    label : str
        Legend label of the rectangle.

    Returns
    -------
    matplotlib Axes
    """
    from matplotlib.patches import Rectangle as Patch

    ax = _ax_or_new(ax)
    b = _rect_bounds(rect)
    if b is not None:
        z0, z1, y0, y1 = b
        ax.add_patch(Patch((z0, y0), z1 - z0, y1 - y0, facecolor=color, alpha=0.35, edgecolor=color,
                           linewidth=1.5, label=readable(label), zorder=1))
    for outcome, style in OUTCOME_STYLE.items():
        sel = points[points["outcome"] == outcome]
        if len(sel):
            ax.scatter(sel["dv_zs"], sel["dv_ys"], **style)
    ax.set_xlabel(r"$\Delta V_{Z_s}$ (m/s)")
    ax.set_ylabel(r"$\Delta V_{Y_s}$ (m/s)")
    if title:
        ax.set_title(readable(title), fontsize=10)
    ax.grid(True, linewidth=0.3, alpha=0.6)
    if legend:
        ax.legend(fontsize=7, loc="best", framealpha=0.8)
    return ax


def _window_bounds(w):
    if w is None:
        return None
    if isinstance(w, dict):
        return w["lower"], w["upper"]
    if isinstance(w, (tuple, list)):
        return float(w[0]), float(w[1])
    return w.lower, w.upper


def plot_attitude_windows(groups: dict, windows: dict | None = None, ax=None, title: str | None = None,
                          reference: dict | None = None, legend: bool = True):
    """Outcomes against the attitude error φ_e, one row per design, with the attitude windows.

    Parameters
    ----------
    groups : dict
        Row label -> DataFrame with columns ``phi_e`` [rad] and ``outcome``.
    windows : dict, optional
        Row label -> attitude window (``AttitudeWindow``, its ``to_dict()``, or ``(lower, upper)``
        [rad]), drawn as a shaded bar.
    ax : matplotlib Axes, optional
    title : str, optional
    reference : dict, optional
        Row label -> ``(lower, upper)`` [rad] of a reference window (e.g. the paper's), drawn as a
        dashed bracket.
    legend : bool

    Returns
    -------
    matplotlib Axes
    """
    ax = _ax_or_new(ax, (6.0, 1.0 + 0.55 * max(len(groups), 1)))
    windows = windows or {}
    reference = reference or {}
    labels = list(groups)
    seen = set()
    for i, lab in enumerate(labels):
        y = len(labels) - 1 - i
        w = _window_bounds(windows.get(lab))
        if w is not None:
            col = design_color(str(lab))
            ax.barh(y, math.degrees(w[1] - w[0]), left=math.degrees(w[0]), height=0.5,
                    color=col, alpha=0.3, edgecolor=col, zorder=1,
                    label="window" if "window" not in seen else None)
            seen.add("window")
        r = _window_bounds(reference.get(lab))
        if r is not None:
            lo, hi = math.degrees(r[0]), math.degrees(r[1])
            ax.plot([lo, lo, hi, hi], [y - 0.3, y - 0.35, y - 0.35, y - 0.3], ls="--", color="k", lw=1,
                    label="reference" if "reference" not in seen else None, zorder=2)
            seen.add("reference")
        df = groups[lab]
        for outcome, style in OUTCOME_STYLE.items():
            sel = df[df["outcome"] == outcome]
            if len(sel):
                st = dict(style)
                if outcome in seen:
                    st.pop("label")
                seen.add(outcome)
                ax.scatter([math.degrees(v) for v in sel["phi_e"]], [y] * len(sel), **st)
    ax.set_yticks(range(len(labels)), [readable(str(x)) for x in reversed(labels)])
    ax.set_ylim(-0.8, len(labels) - 0.4)
    ax.set_xlabel(r"attitude error $\phi_e$ (deg)")
    ax.axvline(0.0, color="0.6", lw=0.6, zorder=0)
    ax.grid(True, axis="x", linewidth=0.3, alpha=0.6)
    if title:
        ax.set_title(readable(title), fontsize=10)
    if legend and seen:
        ax.legend(fontsize=7, loc="best", framealpha=0.8)
    return ax


def plot_design_study(summary: dict, param: str, quantity: str = "rectangle", condition: str | None = None,
                      ax=None, factor: float = 1.0, unit: str = ""):
    """Rectangle bounds or attitude-window bounds against one design parameter.

    Parameters
    ----------
    summary : dict
        A study summary (``summary.json``) with design variants.
    param : str
        Design-axis key, e.g. ``"md_gripper:wheel.alpha_w"``.
    quantity : {"rectangle", "window"}
        ``"rectangle"``: ΔV_Zs and ΔV_Ys extents of the rectangle [m/s] (0 where there is no
        rectangle); ``"window"``: lower and upper bound of the attitude window [deg] (a grey
        cross at 0 where there is none).
    condition : str, optional
        Condition key (default: the first one).
    ax : matplotlib Axes, optional
    factor : float
        The parameter is shown as ``SI value / factor`` (the study file's unit).
    unit : str
        Unit label of the parameter axis.

    Returns
    -------
    matplotlib Axes
    """
    if quantity not in ("rectangle", "window"):
        from cupmech.errors import CupmechInputError

        raise CupmechInputError(f"plot_design_study: quantity must be 'rectangle' or 'window', got {quantity!r}")
    ax = _ax_or_new(ax)
    series: dict = {}
    for key, conds in summary["designs"].items():
        if not conds:
            continue
        ck = condition if condition is not None else next(iter(conds))
        e = conds.get(ck)
        if e is None or param not in e.get("variant", {}):
            continue
        others = tuple(sorted((k, v) for k, v in e["variant"].items() if k != param))
        series.setdefault((e["design"], others), []).append((e["variant"][param] / factor, e))
    markers = "osD^v<>"
    for n, ((design, others), pts) in enumerate(sorted(series.items(), key=lambda kv: (kv[0][0], kv[0][1]))):
        pts.sort(key=lambda p: p[0])
        x = [p[0] for p in pts]
        tag = readable(design + ("" if not others else " (" + ", ".join(f"{k.rpartition('.')[2]}={v:.4g}" for k, v in others) + ")"))
        mk = markers[n % len(markers)]
        if quantity == "rectangle":
            for name, (lo, hi), ls in (("ΔV_Zs extent", ("dv_zs_min", "dv_zs_max"), "-"),
                                       ("ΔV_Ys extent", ("dv_ys_min", "dv_ys_max"), "--")):
                # no rectangle (no success) = no feasible velocities: extent 0
                y = [(e["rectangle"][hi] - e["rectangle"][lo]) if e.get("rectangle") else 0.0 for _, e in pts]
                ax.plot(x, y, ls=ls, marker=mk, label=f"{tag}: {name}")
            ax.set_ylabel("rectangle extent (m/s)")
        else:
            for name, k, ls in (("upper", "upper", "-"), ("lower", "lower", "--")):
                y = [math.degrees(e["attitude_window"][k]) if e.get("attitude_window") else math.nan for _, e in pts]
                ax.plot(x, y, ls=ls, marker=mk, label=f"{tag}: {name}")
            none = [p[0] for p in pts if not p[1].get("attitude_window")]
            if none:
                ax.scatter(none, [0.0] * len(none), marker="x", color="0.4", zorder=3, label=f"{tag}: no window")
            ax.axhline(0.0, color="0.6", lw=0.6)
            ax.set_ylabel(r"attitude window $\phi_e$ (deg)")
    short = param.rpartition(".")[2]
    ax.set_xlabel(readable(f"{short} ({unit})") if unit and unit != "1" else short)
    ax.grid(True, linewidth=0.3, alpha=0.6)
    if series:
        ax.legend(fontsize=7, loc="best", framealpha=0.8)
    return ax


def _campaign_order(impacts, order):
    """Configuration keys: ``order`` or MD first and Conv on the right (stable)."""
    if order is not None:
        return list(order)
    first = impacts.drop_duplicates("config")
    return list(first.sort_values("gripper", key=lambda g: g.eq("Conv"), kind="stable")["config"])


def _window_band(ax, xs, w, color, label, dashed=False):
    """A window [rad] drawn over the x range of one gripper's boxes (band, or dashed edges)."""
    lo, hi = math.degrees(w[0]), math.degrees(w[1])
    x0, x1 = min(xs) - 0.45, max(xs) + 0.45
    if dashed:
        ax.plot([x0, x1], [lo, lo], ls="--", color="k", lw=1.0, label=label, zorder=2)
        ax.plot([x0, x1], [hi, hi], ls="--", color="k", lw=1.0, zorder=2)
    else:
        ax.fill_between([x0, x1], [lo, lo], [hi, hi], color=color, alpha=0.18, lw=0, label=label, zorder=0)


def plot_campaign_phi_e(impacts, windows: dict | None = None, paper: dict | None = None, order=None, ax=None,
                        title: str | None = None, legend: bool = True):
    """Fig. ``angleerrorsdistri`` of a campaign: box plots of φ_e of the successes per configuration.

    Boxes are coloured by surface motion (:data:`MOTION_COLOR`), the A-failures are red diamonds at
    their configuration, and each gripper's pooled window (shaded) and the paper's (dashed) span its
    boxes. The left axis is cupmech's sign (φ − φ_s, positive = over-rotated), the right axis the
    paper's sign.

    Parameters
    ----------
    impacts : pandas.DataFrame
        Touched flights with ``config``, ``gripper``, ``motion``, ``phi_s_deg``, ``phi_e`` [rad] and
        ``paper_class`` (:func:`cupmech.study.campaign.classify_impacts`).
    windows, paper : dict, optional
        ``{gripper: (lower, upper)}`` [rad, cupmech sign]: pooled model windows / the paper's.
    order : sequence of str, optional
        Configuration keys left to right (default: MD first, Conv on the right).
    ax : matplotlib Axes, optional
    title : str, optional
    legend : bool

    Returns
    -------
    matplotlib Axes
    """
    from matplotlib.patches import Patch

    ax = _ax_or_new(ax, (8.0, 4.2))
    keys = _campaign_order(impacts, order)
    meta = impacts.drop_duplicates("config").set_index("config")
    xs_of: dict = {}
    for x, k in enumerate(keys):
        sub = impacts[impacts["config"] == k]
        s = [math.degrees(v) for v in sub.loc[sub["paper_class"] == "success", "phi_e"]]
        motion = meta.loc[k, "motion"] if k in meta.index else "static"
        if s:
            ax.boxplot([s], positions=[x], widths=0.55, patch_artist=True, manage_ticks=False,
                       boxprops=dict(facecolor=MOTION_COLOR.get(motion, "0.7"), edgecolor="0.2"),
                       medianprops=dict(color="0.1"), flierprops=dict(marker=".", markersize=3))
        a = [math.degrees(v) for v in sub.loc[sub["paper_class"] == "a_failure", "phi_e"]]
        if a:
            ax.scatter([x] * len(a), a, marker="D", color="#d62728", s=22, zorder=4)
        if k in meta.index:
            xs_of.setdefault(str(meta.loc[k, "gripper"]), []).append(x)
    for g, xs in xs_of.items():
        if (windows or {}).get(g) is not None:
            _window_band(ax, xs, windows[g], design_color(g), f"{g} pooled window (model)")
        if (paper or {}).get(g) is not None:
            _window_band(ax, xs, paper[g], "k", "paper's window" if g == next(iter(xs_of)) else None, dashed=True)
    for i, (g, xs) in enumerate(xs_of.items()):
        if i:
            ax.axvline(min(xs) - 0.5, color="0.5", lw=0.8)
        ax.text(0.5 * (min(xs) + max(xs)), 1.01, _GRIPPER_NAME.get(g, g), transform=ax.get_xaxis_transform(),
                ha="center", va="bottom", fontsize=8)
    labels = [f"{meta.loc[k, 'phi_s_deg']:g}°\n{meta.loc[k, 'gripper']}" if k in meta.index else k for k in keys]
    ax.set_xticks(range(len(keys)), labels, fontsize=7)
    ax.set_xlim(-0.7, len(keys) - 0.3)
    ax.set_ylabel(r"$\phi_e$ (deg), cupmech sign: + over-rotated")
    sec = ax.secondary_yaxis("right", functions=(lambda v: -v, lambda v: -v))
    sec.set_ylabel(r"paper's $\phi_e$ (deg): + under-rotated")
    ax.axhline(0.0, color="0.6", lw=0.6, zorder=0)
    ax.grid(True, axis="y", linewidth=0.3, alpha=0.6)
    if title:
        ax.set_title(readable(title), fontsize=10, pad=14)
    if legend:
        h, lab = ax.get_legend_handles_labels()
        h += [Patch(facecolor=c, edgecolor="0.2", label=m) for m, c in MOTION_COLOR.items()]
        h.append(ax.scatter([], [], marker="D", color="#d62728", s=22, label="A failure"))
        ax.legend(handles=h, fontsize=6.5, loc="upper left", bbox_to_anchor=(1.12, 1.0), framealpha=0.8)
    return ax


def plot_campaign_velocities(impacts, rectangles: dict | None = None, grippers=("MD", "Conv"), ax=None):
    """Fig. ``collisionveldistribution_horizon`` of a campaign: one panel per gripper, side by side.

    The flights' actual (ΔV_Zs, ΔV_Ys) at contact by paper-rule class: successes blue dots,
    V-failures red dots, A-failures light-red diamonds (:data:`OUTCOME_STYLE`); the gripper's
    rectangle in its colour (MD green, Conv yellow). The panels share their axis ranges.

    Parameters
    ----------
    impacts : pandas.DataFrame
        Touched flights with ``gripper``, ``dv_zs``, ``dv_ys`` [m/s] and ``paper_class``.
    rectangles : dict, optional
        ``{gripper: Rectangle or its to_dict() or None}``.
    grippers : sequence of str
        Panels, left to right.
    ax : sequence of matplotlib Axes, optional
        One per gripper (default: a new figure with a row of panels).

    Returns
    -------
    list of matplotlib Axes
    """
    grippers = list(grippers)
    if ax is None:
        fig = new_figure((4.6 * len(grippers), 4.2))
        ax = [fig.add_subplot(1, len(grippers), i + 1) for i in range(len(grippers))]
    axes = list(ax)
    pts = impacts.assign(outcome=impacts["paper_class"])
    for i, (a, g) in enumerate(zip(axes, grippers)):
        sub = pts[pts["gripper"] == g]
        rect = (rectangles or {}).get(g)
        plot_velocity_map(sub, rect, ax=a, title=f"({chr(97 + i)}) {_GRIPPER_NAME.get(g, g)}", color=design_color(g),
                          label=f"{g} rectangle", legend=bool(len(sub)) or rect is not None)
    if len(pts):
        pad = 0.05
        xl = (pts["dv_zs"].min() - pad, pts["dv_zs"].max() + pad)
        yl = (pts["dv_ys"].min() - pad, pts["dv_ys"].max() + pad)
        for a in axes:
            a.set_xlim(*xl)
            a.set_ylim(*yl)
    return axes
