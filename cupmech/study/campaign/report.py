"""The campaign in reports: markdown sections, flat report rows and the two figures."""

from __future__ import annotations

from cupmech.study.campaign.base import CALIBRATED, PREDICTED

__all__ = ["campaign_markdown", "campaign_rows", "write_campaign_plots"]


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


def write_campaign_plots(campaign, folder) -> list:
    """Figs. ``angleerrorsdistri`` and ``collisionveldistribution_horizon`` of a :class:`Campaign` as PNG + SVG.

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
