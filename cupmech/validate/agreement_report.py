"""Markdown report of a reduced/full agreement run (:class:`cupmech.validate.agreement.AgreementRun`).

Sections: outcome agreement per set, the independent sets, confusion matrices, metric
differences, wall times, outcomes per fidelity, disagreement categories and lines, and, when
they were run, the element check, the agreement on refinement-robust points, both step checks
and the static lip force-compression characteristic.
"""

from __future__ import annotations

from cupmech.validate.points import BOX_HI, BOX_LO
from cupmech.validate.stats import OUTCOMES, REQUIRED_AGREEMENT, pct, summary_grippers

__all__ = ["agreement_markdown"]

#: report scale and unit of each metric (relative metrics in percent)
_UNITS = {"peak_normal_force_N": (100, "%"), "activation_time_s": (1e3, "ms"), "seal_time_s": (1e3, "ms"),
          "min_pressure_Pa": (1e-3, "kPa"), "slider_angle_max_deg": (1, "deg")}


def _fmt(x, nd=3):
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{nd}g}"
    return str(x)


def _scaled(k: str, v) -> str:
    sc, u = _UNITS[k]
    return "-" if v is None else f"{sc * v:.3g} {u}"


def _cell(x: dict) -> str:
    lo, hi = x["outcome_wilson95"]
    return f"{x['outcome_agree']}/{x['n']} ({100 * x['outcome_fraction']:.1f} %, Wilson {100 * lo:.1f}-{100 * hi:.1f} %)"


def _header(meta: dict, summary: dict) -> list:
    lines = ["# Fidelity agreement: reduced vs full impact model", "",
             f"{meta['machine']}; {meta['date']}; validation set: Latin hypercube n = {meta['n']} (seed "
             f"{meta['seed']}) over dv_zs in [{BOX_LO[0]}, {BOX_HI[0]}] m/s, dv_ys in [{BOX_LO[1]}, {BOX_HI[1]}] "
             f"m/s, phi_e in [{BOX_LO[2]}, {BOX_HI[2]}] deg, phi_s = {meta['phi_s_deg']} deg, static surface; "
             f"grippers {', '.join(meta['grippers'])}; full model: {meta['lip_elements'] or 'design-file'} ANCF "
             f"elements per lip side. Required: >= {100 * REQUIRED_AGREEMENT:.0f} % identical outcomes.",
             f"Load average (1 min) at start / end: {meta['load_start']:.2f} / {meta['load_end']:.2f} on "
             f"{meta['cpus']} CPUs shared with other work (wall times include waiting for a CPU).", "",
             "## Outcome agreement", "",
             "| set | impacts | same outcome | Wilson 95 % | same outcome and mode |",
             "|---|---|---|---|---|"]
    for key in ["overall"] + summary_grippers(summary):
        a = summary[key]["agreement"]
        lo, hi = a["outcome_wilson95"]
        lines.append(f"| {key} | {a['n']} | {a['outcome_agree']} ({100 * a['outcome_fraction']:.1f} %) | "
                     f"{100 * lo:.1f}-{100 * hi:.1f} % | {a['mode_agree']} ({100 * a['mode_fraction']:.1f} %) |")
    ov = summary["overall"]["agreement"]
    verdict = "meets" if ov["outcome_fraction"] >= REQUIRED_AGREEMENT else "does NOT meet"
    return lines + ["", f"Overall outcome agreement {100 * ov['outcome_fraction']:.1f} %: {verdict} the 97 % "
                        "requirement.", ""]


def _per_gripper(x: dict, gs) -> str:
    return " | ".join(f"{x[g]['outcome_agree']}/{x[g]['n']}" for g in gs)


def _holdout(meta: dict, summary: dict) -> list:
    ho = summary.get("holdout")
    if not ho:
        return []
    ov = summary["overall"]["agreement"]
    gs = sorted(ho["all_sets_per_gripper"])
    lines = ["### Independent sets", "",
             "Latin hypercubes over the same box with other seeds, reduced and full model at their production "
             "settings (outcome only). The main set above has been used to trace disagreements while the models "
             "were developed; these have not (unless the notes say otherwise).", "",
             "| set | impacts | same outcome | " + " | ".join(gs) + " |", "|---|---|---|" + "---|" * len(gs)]
    main_pg = {g: summary[g]["agreement"] for g in gs if g in summary}
    lines.append(f"| main (seed {meta['seed']}) | {ov['n']} | {_cell(ov)} | " + _per_gripper(main_pg, gs) + " |")
    for st in ho["sets"]:
        x = st["agreement"]
        lines.append(f"| seed {st['seed']} | {x['n']} | {_cell(x)} | " + _per_gripper(st["per_gripper"], gs) + " |")
    io, al = ho["independent_only"], ho["all_sets"]
    lines.append(f"| independent sets together | {io['n']} | {_cell(io)} | "
                 + _per_gripper(ho["independent_per_gripper"], gs) + " |")
    lines.append(f"| all sets | {al['n']} | {_cell(al)} | " + _per_gripper(ho["all_sets_per_gripper"], gs) + " |")
    v2 = "meets" if al["outcome_fraction"] >= REQUIRED_AGREEMENT else "does NOT meet"
    lines += ["", f"Over all sets: {100 * al['outcome_fraction']:.1f} %, {v2} the 97 % requirement; "
                  f"independent sets alone {100 * io['outcome_fraction']:.1f} %.", "",
              "| set | gripper | # | dv_zs [m/s] | dv_ys [m/s] | phi_e [deg] | reduced | full |",
              "|---|---|---|---|---|---|---|---|"]
    for st in ho["sets"]:
        for d in st["disagreements"]:
            lines.append(f"| seed {st['seed']} | {d['gripper']} | {d['index']} | {d['dv_zs']:.3f} | {d['dv_ys']:.3f} | "
                         f"{d['phi_e_deg']:.1f} | {d['reduced']} | {d['full']} |")
    return lines + [""]


def _confusions(summary: dict) -> list:
    lines = []
    for key in ["overall"] + summary_grippers(summary):
        cm = summary[key]["confusion"]
        lines += [f"### Confusion matrix, {key} (rows reduced, columns full)", "",
                  "| reduced \\ full | " + " | ".join(OUTCOMES) + " |", "|---|" + "---|" * len(OUTCOMES)]
        for o in OUTCOMES:
            lines.append(f"| {o} | " + " | ".join(str(cm[o][p]) for p in OUTCOMES) + " |")
        lines.append("")
    return lines


def _metrics_walls_outcomes(summary: dict) -> list:
    lines = ["## Metric differences (reduced - full, impacts with the same outcome)", "",
             "| set | metric | n | median abs | p90 abs | median signed |", "|---|---|---|---|---|---|"]
    for key in ["overall"] + summary_grippers(summary):
        for k, m in summary[key]["metrics"].items():
            lines.append(f"| {key} | {k} | {m['n']} | {_scaled(k, m['median_abs'])} | {_scaled(k, m['p90_abs'])} | "
                         f"{_scaled(k, m['median_signed'])} |")
    lines += ["", "## Wall time of one impact (model build included)", "",
              "| gripper | fidelity | median [s] | q1 [s] | q3 [s] | max [s] |", "|---|---|---|---|---|---|"]
    for g in summary_grippers(summary):
        for fid, w in summary[g]["wall_time_s"].items():
            lines.append(f"| {g} | {fid} | {_fmt(w['median'])} | {_fmt(w['q1'])} | {_fmt(w['q3'])} | {_fmt(w['max'])} |")
    lines += ["", "## Outcomes per fidelity", "", "| gripper | fidelity | " + " | ".join(OUTCOMES) + " |",
              "|---|---|" + "---|" * len(OUTCOMES)]
    for g in summary_grippers(summary):
        for fid, c in summary[g]["outcomes"].items():
            lines.append(f"| {g} | {fid} | " + " | ".join(str(c[o]) for o in OUTCOMES) + " |")
    return lines


def _kpa(v):
    return _fmt(None if v is None else v / 1e3)


def _disagreements(summary: dict) -> list:
    lines = ["", "## Disagreement categories", "", "| gripper | reduced | full | impacts |", "|---|---|---|---|"]
    for c in summary.get("categories", []):
        lines.append(f"| {c['gripper']} | {c['reduced']} | {c['full']} | {c['count']} |")
    lines += ["", "## Disagreements", "",
              "| gripper | # | dv_zs [m/s] | dv_ys [m/s] | phi_e [deg] | reduced | full | cup (red / full) | "
              "slider max [deg] (red / full) | p_min [kPa] (red / full) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for d in summary["disagreements"]:
        lines.append(f"| {d['gripper']} | {d['index']} | {d['dv_zs']:.3f} | {d['dv_ys']:.3f} | {d['phi_e_deg']:.1f} | "
                     f"{d['reduced']} | {d['full']} | {d['reduced_cup']} / {d['full_cup']} | "
                     f"{_fmt(d['reduced_slider_angle_max_deg'])} / {_fmt(d['full_slider_angle_max_deg'])} | "
                     f"{_kpa(d['reduced_min_pressure_Pa'])} / {_kpa(d['full_min_pressure_Pa'])} |")
    return lines


def _element_check(meta: dict, element_check: dict | None) -> list:
    if not element_check:
        return []
    a = element_check["agreement"]
    lines = ["", f"## Element check: full model, {meta['lip_elements']} vs {element_check['elements']} elements per "
                 "lip side", "", f"{a['outcome_agree']}/{a['n']} identical outcomes, {a['mode_agree']}/{a['n']} "
             "identical outcome and mode.", "", "| metric | n | median abs | p90 abs |", "|---|---|---|---|"]
    for k, m in element_check["metrics"].items():
        lines.append(f"| {k} | {m['n']} | {_scaled(k, m['median_abs'])} | {_scaled(k, m['p90_abs'])} |")
    w = element_check["wall_time_s"]
    return lines + ["", f"Median wall time of the re-run impacts: {_fmt(w['coarse'])} s ({meta['lip_elements']} "
                        f"elements) vs {_fmt(w['fine'])} s ({element_check['elements']} elements)."]


def _robust(summary: dict) -> list:
    robust = summary.get("robust")
    if not robust:
        return []

    def pc(x):
        return pct(x) if x else "-"

    return ["", "## Agreement on refinement-robust points", "",
            f"{robust['points']} of {robust['of']} points keep their outcome under both models' own refinement "
            "(full: design-file elements; reduced: a quarter step). On them the reduced model reproduces the "
            f"full model's outcome on {pc(robust['overall'])}; "
            + "; ".join(f"{g}: {pc(robust[g])}" for g in summary_grippers(summary) if g in robust) + "."]


def _step_checks(step_check: dict | None, full_step_check: dict | None) -> list:
    lines = []
    if step_check:
        lines += ["", "## Step check: reduced model at its step h and at h/4", "",
                  "How far the outcome itself is converged in the step (a floor for any reduced-vs-full agreement):", "",
                  f"- reduced(h) vs reduced(h/4): {pct(step_check['self'])} identical outcomes;",
                  f"- reduced(h/4) vs full: {pct(step_check['fine_vs_full'])};",
                  f"- reduced(h) vs full on the same points: {pct(step_check['coarse_vs_full'])}."]
    if full_step_check:
        fs = full_step_check
        lines += ["", "## Step check: full model at its step and at half of it", "",
                  "Whether refining both models brings them together:", "",
                  f"- full(h) vs full(h/2): {pct(fs['self'])} identical outcomes;",
                  f"- reduced(h) vs full(h/2): {pct(fs['reduced_vs_fine'])};"]
        if "reduced_fine_vs_fine" in fs:
            lines += [f"- reduced(h/4) vs full(h/2): {pct(fs['reduced_fine_vs_fine'])}."]
    return lines


def _characteristic(ch: dict | None) -> list:
    if not ch:
        return []
    ratio = " | ".join(f"{r / f:.2f}" if f > 0 else "-" for r, f in zip(ch["reduced_N"], ch["full_N"]))
    return ["", "## Lip force-compression characteristic (aligned cup, both edges, static)", "",
            f"Surface pushed past the lip edges by the depth (the lip's axial depth is {ch['lip_axial_depth_mm']:.2f} "
            f"mm); full model: {ch['lip_elements']} ANCF elements per side.", "",
            "| depth [mm] | " + " | ".join(f"{d:g}" for d in ch["depth_mm"]) + " |",
            "|---|" + "---|" * len(ch["depth_mm"]),
            "| reduced (PRB) [N] | " + " | ".join(f"{f:.3f}" for f in ch["reduced_N"]) + " |",
            "| full (ANCF) [N] | " + " | ".join(f"{f:.3f}" for f in ch["full_N"]) + " |",
            "| ratio reduced/full | " + ratio + " |"]


def agreement_markdown(meta: dict, summary: dict, element_check: dict | None = None,
                       characteristic: dict | None = None, step_check: dict | None = None,
                       full_step_check: dict | None = None) -> str:
    """The markdown report of an agreement run (the blocks of its JSON, :class:`AgreementRun`)."""
    lines = (_header(meta, summary) + _holdout(meta, summary) + _confusions(summary)
             + _metrics_walls_outcomes(summary) + _disagreements(summary) + _element_check(meta, element_check)
             + _robust(summary) + _step_checks(step_check, full_step_check) + _characteristic(characteristic))
    if meta.get("notes"):
        lines += ["", "## Notes", ""] + [f"- {x}" for x in meta["notes"]]
    return "\n".join(lines) + "\n"
