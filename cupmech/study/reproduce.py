"""``cupmech reproduce``: run the paper studies and write the validation report.

The report sets each model quantity beside the paper's and marks it

* **calibrated** — the quantity is a target of ``data/calibration.toml`` (fitted, so agreement
  is by construction and is *not* evidence for the model);
* **predicted** — everything else (not used in any fit).

The studies are the shipped ``studies/paper_*.toml`` files (:data:`PAPER_STUDIES`); each runs with
:func:`cupmech.study.run.run_study` into ``OUT/<study>/`` and resumes there after an interruption.
Beside them the flight campaign :data:`PERCH_STUDY` runs with
:func:`cupmech.study.perch.run_perch_study` into ``OUT/perch_paper/`` (resumable as well), and the
report gets its campaign section (:func:`cupmech.study.campaign.campaign_markdown`; rows
``campaign_*`` in ``report.json``). Campaign rows are calibrated or predicted by the perch
study's ``calibration_targets``, the map rows by ``data/calibration.toml``.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

from cupmech.errors import CupmechInputError
from cupmech.study.campaign import WINDOW_BAND_DEG

__all__ = ["PAPER_STUDIES", "PERCH_STUDY", "reproduce", "build_report", "ReproduceResult"]

#: studies run by ``cupmech reproduce`` (in studies/), in order
PAPER_STUDIES = ("paper_velocity_maps.toml", "paper_attitude_windows.toml")
#: the flight campaign of Tables III-V run by ``cupmech reproduce`` (in studies/)
PERCH_STUDY = "perch_paper.toml"

#: design file stem -> label used in data/*.csv
_GRIPPER_LABEL = {"md_gripper": "MD", "conv_cups": "Conv"}


@dataclass
class ReproduceResult:
    out: Path
    report: Path
    rows: list
    wall_time_s: float

    def to_dict(self) -> dict:
        return {"out": str(self.out), "report": str(self.report), "wall_time_s": self.wall_time_s, "rows": self.rows}


def _studies_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "studies"


def _calibration_targets() -> dict:
    """The targets of the calibration file in force (empty when there is none)."""
    from cupmech.design import calibration_file

    p = calibration_file()
    return {} if p is None else tomllib.loads(p.read_text()).get("targets", {})


def _entries(summaries: list[dict]):
    """(gripper label, condition dict, entry) for every design/condition of every summary."""
    for s in summaries:
        for dkey, conds in s["designs"].items():
            for ckey, e in conds.items():
                stem = Path(e["design_file"]).stem
                yield _GRIPPER_LABEL.get(stem, e["design"]), e["condition"], e


def _phi_deg(cond) -> float:
    return round(math.degrees(cond["phi_s"]), 6)


def build_report(summaries: list[dict], out: Path, wall_time_s: float, plots: list[Path],
                 campaign: dict | None = None) -> tuple[str, list]:
    """Markdown report and its rows (list of dicts) from the studies' summaries.

    Parameters
    ----------
    campaign : dict, optional
        ``{"summary": perch summary.json content, "out": its folder}``: adds the campaign section.
    """
    from cupmech import __version__
    from cupmech.paperdata import load_table
    from cupmech.physics.adhesion import load_check

    cal = _calibration_targets()
    def kind_of(name: str, phi_s_deg: float | None = None) -> str:
        """calibrated when ``name`` is a target of the calibration file at this inclination."""
        t = cal.get(name)
        if t is None or str(t.get("kind", "")).startswith("campaign_"):
            return "predicted"
        if phi_s_deg is not None and "phi_s_deg" in t and abs(float(t["phi_s_deg"]) - phi_s_deg) > 1e-6:
            return "predicted"
        return "calibrated"

    rows: list[dict] = []
    md: list[str] = []
    mv = {s.get("model_version") for s in summaries}
    md += ["# cupmech reproduction report", "",
           f"cupmech {__version__}, model {', '.join(sorted(map(str, mv)))}, "
           f"{_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')}, wall time {wall_time_s:.0f} s.", "",
           "Each row sets a model quantity beside the paper's. **calibrated** rows are targets of "
           "`data/calibration.toml` (fitted; agreement there is by construction). **predicted** rows were not used "
           "in any fit." + (" The campaign section's rows are marked by the flight study's `calibration_targets` "
                            "instead." if campaign is not None else ""), ""]
    if cal:
        md += ["Calibration targets in force: " + ", ".join(f"`{k}`" for k in cal) + ".", ""]
    else:
        md += ["No `data/calibration.toml`: every row is a prediction from the design-file defaults.", ""]

    # ---------------------------------------------------------------- attitude windows
    from cupmech.paperdata import paper_attitude_windows

    win_paper = paper_attitude_windows()
    md += ["## Attitude-error windows (paper Fig. `angleerrorsdistri`)", "",
           "All angles in cupmech's sign (φ_e = φ − φ_s, positive = over-rotated); the paper prints the opposite "
           "sign (`data/README.md`, \"Sign of φ_e\"), so its (−19.5°, 31.6°) for the MD-Gripper reads (−31.6°, 19.5°) "
           "here and its failures past the upper limits are failures below the lower edge (the *failure edge*).", "",
           "| gripper | condition | edge | paper [deg] | model [deg] | difference [deg] | kind | band | within |",
           "|---|---|---|---|---|---|---|---|---|"]
    for g, cond, e in _entries(summaries):
        w = e.get("attitude_window")
        if e.get("attitude_points") is None or g not in win_paper.index:
            continue
        for edge, key in (("lower", "lower_deg"), ("upper", "upper_deg")):
            name = f"{g.lower()}_window_{edge}"
            k = kind_of(name, _phi_deg(cond))
            paper = float(win_paper.loc[g, key])
            model = None if w is None else float(w[key])
            diff = None if model is None else model - paper
            band = WINDOW_BAND_DEG[k]
            ok = diff is not None and abs(diff) <= band
            label = edge + (" (failure edge)" if edge == win_paper.loc[g, "failure_edge"] else "")
            rows.append({"section": "window", "gripper": g, "condition": cond.get("label"), "edge": edge,
                         "failure_edge": edge == win_paper.loc[g, "failure_edge"], "sign": "cupmech",
                         "paper": paper, "model": model, "difference": diff, "kind": k, "band": band, "within": ok})
            md.append(f"| {g} | {cond.get('label')} | {label} | {paper:.1f} | {'–' if model is None else f'{model:.1f}'} | "
                      f"{'–' if diff is None else f'{diff:+.1f}'} | {k} | ±{band:.0f} | {'yes' if ok else '**no**'} |")
    md += ["", "The paper's windows pool all successful perches (static and moving, 47–90°); the model's are the "
           "φ_e sweeps at the condition named in the row.", ""]

    # ---------------------------------------------------------------- rectangles
    md += ["## Impact-velocity feasibility rectangles (paper Fig. `collisionveldistribution_horizon`)", "",
           "| gripper | condition | ΔV_Zs range [m/s] | ΔV_Ys range [m/s] | ΔV_Ys width | ΔV_Zs width | area [m²/s²] |",
           "|---|---|---|---|---|---|---|"]
    rects: dict = {}
    for g, cond, e in _entries(summaries):
        if e.get("rectangle_points") is None:
            continue
        r = e.get("rectangle")
        rects[(g, _phi_deg(cond), cond.get("surface_speed", 0.0))] = r
        if r is None:
            md.append(f"| {g} | {cond.get('label')} | none | none | 0 | 0 | 0 |")
        else:
            md.append(f"| {g} | {cond.get('label')} | [{r['dv_zs_min']:+.2f}, {r['dv_zs_max']:+.2f}] | "
                      f"[{r['dv_ys_min']:+.2f}, {r['dv_ys_max']:+.2f}] | {r['dv_ys_max'] - r['dv_ys_min']:.2f} | "
                      f"{r['dv_zs_max'] - r['dv_zs_min']:.2f} | {r['area']:.3f} |")
    md.append("")
    for (g, phi, v), r in sorted(rects.items(), key=lambda kv: str(kv[0])):
        if g != "MD" or ("Conv", phi, v) not in rects:
            continue
        rc = rects[("Conv", phi, v)]
        wm = 0.0 if r is None else r["dv_ys_max"] - r["dv_ys_min"]
        wc = 0.0 if rc is None else rc["dv_ys_max"] - rc["dv_ys_min"]
        am = 0.0 if r is None else r["area"]
        ac = 0.0 if rc is None else rc["area"]
        ok = wm > wc
        rows.append({"section": "rectangle", "gripper": "MD vs Conv", "condition": f"{phi:g}deg", "paper": "MD larger, most of all in ΔV_Ys",
                     "model": {"md_dv_ys_width": wm, "conv_dv_ys_width": wc, "md_area": am, "conv_area": ac},
                     "kind": "predicted", "within": ok})
        md += [f"MD vs Conv at {phi:g}° (predicted): ΔV_Ys width {wm:.2f} vs {wc:.2f} m/s, area {am:.3f} vs {ac:.3f}. "
               f"Paper: the MD rectangle is clearly larger, most of all tangentially → "
               f"{'**agrees**' if ok else '**disagrees**'}.", ""]

    # ---------------------------------------------------------------- perching conditions
    pc = load_table("perching_conditions")
    md += ["## Perching conditions of Tables III–V inside the model's rectangle", "",
           "The relative impact velocity is what the cup sees; a surface moving at constant speed changes nothing in "
           "the surface frame, so each condition is checked against the map of its inclination and gripper.", "",
           "| table | motion | φ_s [deg] | gripper | (ΔV_Ys, ΔV_Zs) [m/s] | paper success | inside model rectangle | margin [m/s] |",
           "|---|---|---|---|---|---|---|---|"]
    for _, c in pc.iterrows():
        key = next((k for k in rects if k[0] == c["gripper"] and abs(k[1] - c["phi_s_deg"]) < 1e-6), None)
        r = rects.get(key) if key else None
        if key is None:
            inside, margin = None, None
        elif r is None:
            inside, margin = False, None
        else:
            from cupmech.classify import Rectangle

            R = Rectangle(r["dv_zs_min"], r["dv_zs_max"], r["dv_ys_min"], r["dv_ys_max"])
            inside, margin = bool(R.contains(c["dv_zs"], c["dv_ys"])), float(R.margin(c["dv_zs"], c["dv_ys"]))
        rows.append({"section": "conditions", "table": c["table"], "motion": c["surface_motion"], "phi_s_deg": c["phi_s_deg"],
                     "gripper": c["gripper"], "dv_ys": c["dv_ys"], "dv_zs": c["dv_zs"],
                     "paper": f"{c['successes']}/{c['trials']}", "model": inside, "margin": margin, "kind": "predicted"})
        md.append(f"| {c['table']} | {c['surface_motion']} | {c['phi_s_deg']:g} | {c['gripper']} | ({c['dv_ys']:+.2f}, {c['dv_zs']:+.2f}) | "
                  f"{c['successes']}/{c['trials']} | {'not mapped' if inside is None else ('yes' if inside else '**no**')} | "
                  f"{'–' if margin is None else f'{margin:+.3f}'} |")
    md.append("")

    # ---------------------------------------------------------------- pressure
    pmins = [e.get("min_pressure_kPa") for _, _, e in _entries(summaries) if e.get("min_pressure_kPa") is not None]
    pt = load_table("pressure_tests")
    paper_p = float(pt.loc[pt["scope"] == "all", "mean_pressure_kpa"].iloc[0])
    from cupmech.design import load_pneumatics

    pn = load_pneumatics()
    steady = -pn.pump.max_vacuum / 1e3
    md += ["## Negative pressure (paper Sec. IV-C)", "",
           "| quantity | paper [kPa] | model [kPa] | difference | kind |", "|---|---|---|---|---|"]
    rows.append({"section": "pressure", "quantity": "sealed steady state", "paper": paper_p, "model": steady,
                 "kind": "calibrated", "difference": steady - paper_p})
    md.append(f"| steady pressure of a sealed cup (= pump shut-off, `pneumatics.toml` max_vacuum) | {paper_p:.1f} | "
              f"{steady:.1f} | {steady - paper_p:+.1f} | calibrated (set from the measurement) |")
    model_p = float(sum(pmins) / len(pmins)) if pmins else None
    rows.append({"section": "pressure", "quantity": "reached within the simulated hold", "paper": paper_p, "model": model_p,
                 "kind": "predicted", "difference": None if model_p is None else model_p - paper_p})
    md.append(f"| mean lowest cup pressure reached in the simulated impacts that succeeded (transient, from the "
              f"impact until the perch is at rest) | {paper_p:.1f} | {'–' if model_p is None else f'{model_p:.1f}'} | "
              f"{'–' if model_p is None else f'{model_p - paper_p:+.1f}'} | predicted |")
    md += ["", "The paper measured the pressure after the perch had settled. The model's value is the lowest pressure "
           "of each run: a sealed chamber stretched (its cup pulled from the surface) faster than the line refills it "
           "through the trigger gap falls below the pump's shut-off vacuum for a while.", ""]

    # ---------------------------------------------------------------- load check (closed form)
    lc_tab = load_table("load_check").set_index("quantity")
    from cupmech.design import load_quadrotor, load_surface

    q, sf = load_quadrotor(), load_surface()
    lc = load_check(float(lc_tab.loc["cup_radius", "value"]), float(lc_tab.loc["mean_negative_pressure", "value"]) * 1e3,
                    sf.contact.mu, q.mass.system, cups=2, g=q.mass.gravity)
    md += ["## Load check (paper Sec. IV-D, closed form)", "", "| quantity | paper [N] | cupmech [N] |", "|---|---|---|",
           f"| adhesion of two grippers F_G | {lc_tab.loc['adhesion_force_two_grippers', 'value']} | {lc.adhesion_N:.2f} |",
           f"| friction capacity F_f | {lc_tab.loc['max_friction_force', 'value']} | {lc.friction_N:.2f} |",
           f"| weight | {lc_tab.loc['system_weight', 'value']} | {lc.weight_N:.3f} |", "",
           f"Holds: {'yes' if lc.ok else 'no'} (F_G and F_f both exceed the weight).", ""]
    rows.append({"section": "load_check", "paper": 86.9, "model": lc.adhesion_N, "kind": "closed form"})
    if campaign is not None:
        md, rows = _campaign_section(md, rows, campaign, out)
    if plots:
        md += ["## Plots", ""] + [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in plots if p.suffix == ".png"] + [""]
    return "\n".join(md) + "\n", rows


def _campaign_section(md: list, rows: list, campaign: dict, out: Path) -> tuple[list, list]:
    """The flight campaign's section and rows (``campaign_*``)."""
    from cupmech.study.campaign import campaign_markdown, campaign_rows

    s = campaign["summary"]
    st = s["study"]
    md = md + [f"Flight campaign `{Path(st['path']).name}` ({st['trials']} flights, model `{st['model_version']}`), "
               f"run into `{Path(campaign['out']).relative_to(out).as_posix()}/`.", ""]
    figs = [Path(campaign["out"]) / p for p in s.get("plots", [])]
    return md + campaign_markdown(s["campaign"], figs, out), rows + campaign_rows(s["campaign"])


def reproduce(out="out/reproduce", scheduler=None, workers=None, studies=None, progress=None,
              fresh: bool = False, perch_study=PERCH_STUDY, trials_scale: int = 1) -> ReproduceResult:
    """Run the paper studies into ``out`` and write ``out/report.md`` and ``out/report.json``.

    Finished points in ``out`` are reused; results of another model version or study definition
    (e.g. after a re-calibration) are refused unless ``fresh=True``, which discards them.

    Parameters
    ----------
    studies : sequence of str, optional
        Map study files (default :data:`PAPER_STUDIES`).
    perch_study : str or pathlib.Path or None
        The flight campaign (default :data:`PERCH_STUDY`), run into ``out/<its stem>/``; None: none.
    trials_scale : int
        K of the campaign (:func:`cupmech.study.perch.run_perch_study`).
    """
    from cupmech.cli._common import to_jsonable
    from cupmech.study.run import run_study
    from cupmech.study.store import atomic_write_text

    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [Path(s) if Path(s).is_file() else _studies_dir() / s for s in (studies or PAPER_STUDIES)]
    perch = None if perch_study is None else (Path(perch_study) if Path(perch_study).is_file()
                                              else _studies_dir() / str(perch_study))
    for f in files + ([perch] if perch else []):
        if not f.is_file():
            raise CupmechInputError(f"reproduce: study file {f} not found")
    from cupmech.study.perch import check_trials_scale, load_perch_study

    check_trials_scale(trials_scale)
    if perch:
        load_perch_study(perch)  # bad campaign input is refused before anything runs
    summaries, plots = [], []
    for f in files:
        run = run_study(f, out / f.stem, scheduler=scheduler, workers=workers, progress=progress, fresh=fresh)
        summary = dict(run.summary)
        _attach_pressures(summary, run.points_path)
        summaries.append(summary)
        plots += [Path(p) for p in run.plots]
    campaign = None
    if perch:
        from cupmech.study.perch import run_perch_study

        pr = run_perch_study(perch, out / perch.stem, scheduler=scheduler, workers=workers, fresh=fresh,
                             progress=progress, trials_scale=trials_scale)
        campaign = {"summary": pr.summary, "out": pr.out}
    text, rows = build_report(summaries, out, time.perf_counter() - t0, plots, campaign)
    report = out / "report.md"
    atomic_write_text(report, text)
    atomic_write_text(out / "report.json", json.dumps(to_jsonable({"rows": rows}), indent=2) + "\n")
    return ReproduceResult(out, report, rows, time.perf_counter() - t0)


def _attach_pressures(summary: dict, points_path) -> None:
    """Mean cup pressure of successful perches per design/condition (kPa) into the summary entries."""
    import pandas as pd

    df = pd.read_parquet(points_path)
    if "min_pressure_Pa" not in df:
        return
    for dkey, conds in summary["designs"].items():
        for ckey, e in conds.items():
            sel = df[(df["design"] == dkey) & (df["condition"] == ckey) & (df["outcome"] == "success")]
            if len(sel):
                e["min_pressure_kPa"] = float(sel["min_pressure_Pa"].mean() / 1e3)
