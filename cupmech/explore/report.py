"""Outputs of ``cupmech explore``: tables, summary.json, report.md and the plots.

* ``DIR/designs.parquet`` -- every evaluated design (parameters [SI] as ``param:<key>``, the
  objectives of :data:`cupmech.explore.schema.OBJECTIVES`, its batch, lip law and wall time);
* ``DIR/pareto.parquet`` -- the search's non-dominated designs;
* ``DIR/summary.json`` -- ``schema``, ``study`` (name, file, fingerprint, seed), ``model_version``,
  ``parameters``, ``paper_design``, ``sensitivity`` (``morris``, ``sobol``), ``pareto``,
  ``verified``, ``run``;
* ``DIR/plots/morris.png``, ``sobol.png``, ``pareto.png`` (and SVG), ``DIR/report.md``.

Angles of the window are in degrees and its edges in the paper's sign (labelled so).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

__all__ = ["write_outputs", "plot_morris", "plot_sobol", "plot_pareto"]


def _fmt(v, nd=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v + 0.0:.{nd}g}" if isinstance(v, (int, float)) else str(v)


def _label(o: str) -> str:
    """An objective with its unit, e.g. ``mass [g]``."""
    from cupmech.explore.schema import OBJECTIVES

    return f"{o} [{OBJECTIVES[o][1]}]"


def plot_morris(morris: dict):
    """μ* against σ per objective, one panel each, points labelled by parameter."""
    from cupmech.export.plots import new_figure

    objs = list(morris["indices"])
    fig = new_figure(figsize=(3.2 * min(4, len(objs)), 2.9 * math.ceil(len(objs) / 4)))
    for i, o in enumerate(objs):
        ax = fig.add_subplot(math.ceil(len(objs) / 4), min(4, len(objs)), i + 1)
        for k, v in morris["indices"][o].items():
            x, y = v["mu_star"] or 0.0, v["sigma"] or 0.0
            ax.scatter([x], [y], s=14)
            ax.annotate(k.rpartition(".")[2], (x, y), fontsize=6)
        ax.set_title(_label(o), fontsize=8)
        ax.set_xlabel("mu*", fontsize=7)
        ax.set_ylabel("sigma", fontsize=7)
        ax.tick_params(labelsize=6)
    return fig


def plot_sobol(sobol: dict):
    """First-order and total Sobol indices per parameter, one panel per objective."""
    import numpy as np

    from cupmech.export.plots import new_figure

    objs = list(sobol["indices"])
    keys = sobol["parameters"]
    fig = new_figure(figsize=(3.2 * min(4, len(objs)), 2.7 * math.ceil(len(objs) / 4)))
    x = np.arange(len(keys))
    for i, o in enumerate(objs):
        ax = fig.add_subplot(math.ceil(len(objs) / 4), min(4, len(objs)), i + 1)
        d = sobol["indices"][o]
        ax.bar(x - 0.2, [d[k]["S1"] or 0.0 for k in keys], 0.4, label="S1")
        ax.bar(x + 0.2, [d[k]["ST"] or 0.0 for k in keys], 0.4, label="ST")
        ax.set_xticks(x, [k.rpartition(".")[2] for k in keys], fontsize=6)
        ax.set_title(o, fontsize=8)
        ax.tick_params(labelsize=6)
        if i == 0:
            ax.legend(fontsize=6)
    return fig


def plot_pareto(designs, front: list[dict], paper: dict, objectives: list[str]):
    """The first optimised objective against each other one: every design, the front, the paper's."""
    from cupmech.export.plots import new_figure

    o0, rest = objectives[0], objectives[1:] or objectives[:1]
    fig = new_figure(figsize=(3.4 * len(rest), 3.1))
    for i, o in enumerate(rest):
        ax = fig.add_subplot(1, len(rest), i + 1)
        ax.scatter(designs[o0], designs[o], s=8, c="0.75", label="evaluated")
        if front:
            ax.scatter([r[o0] for r in front], [r[o] for r in front], s=16, c="tab:blue", label="Pareto front")
        ax.scatter([paper[o0]], [paper[o]], s=60, marker="*", c="tab:red", label="paper design")
        ax.set_xlabel(_label(o0), fontsize=7)
        ax.set_ylabel(_label(o), fontsize=7)
        ax.tick_params(labelsize=6)
        if i == 0:
            ax.legend(fontsize=6)
    return fig


def write_outputs(study, out: Path, summary: dict, states, wall: float) -> list[Path]:
    """Write the tables, summary.json, the plots and report.md; returns the plot files."""
    import pandas as pd

    from cupmech import __version__
    from cupmech.cli._common import to_jsonable
    from cupmech.explore.evaluate import DesignCache
    from cupmech.export.plots import save_figure
    from cupmech.study.execute import simulator_model_version
    from cupmech.study.store import atomic_write_text

    rows = DesignCache(out).rows()
    designs = pd.DataFrame([r for r in rows if r["fidelity"] == "reduced"])
    designs.to_parquet(out / "designs.parquet", index=False)
    front = summary["pareto"].get("designs", [])
    pd.DataFrame(front).to_parquet(out / "pareto.parquet", index=False)
    summary = {"schema": "cupmech.explore/1",
               "study": {"name": study.name, "file": study.path, "fingerprint": study.fingerprint(), "seed": study.seed,
                         "evaluation_fingerprint": study.base.fingerprint()},
               "model_version": simulator_model_version(study.base.simulator), "cupmech_version": __version__,
               "parameters": [{"key": p.key, "low": p.low, "high": p.high, "unit": p.unit, "factor": p.factor,
                               "paper": p.base, "source": p.source} for p in study.parameters],
               "campaign": {"n_states": 0 if states is None else int(len(states)), "gripper": study.campaign.gripper,
                            "recorded_success": None if states is None or not len(states) else
                            float((states["outcome"] == "success").mean())},
               "infeasible": [{"design_id": r["design_id"], "infeasible": r["infeasible"]} for r in rows
                              if r.get("infeasible")],
               **summary, "run": {"n_designs": int(len(designs)), "wall_time_s": wall}}
    atomic_write_text(out / "summary.json", json.dumps(to_jsonable(summary), indent=2) + "\n")
    plots = []
    sens = summary["sensitivity"]
    if "morris" in sens:
        plots += save_figure(plot_morris(sens["morris"]), out / "plots" / "morris")
    if "sobol" in sens:
        plots += save_figure(plot_sobol(sens["sobol"]), out / "plots" / "sobol")
    if summary["pareto"]["objectives"] and len(designs):
        plots += save_figure(plot_pareto(designs, front, summary["paper_design"], summary["pareto"]["objectives"]),
                             out / "plots" / "pareto")
    atomic_write_text(out / "report.md", _report(study, summary))
    return plots


def designs_infeasible(s: dict) -> list[str]:
    """The reasons recorded for the designs that could not be simulated (``summary["infeasible"]``)."""
    return [f"{r['design_id']}: {r['infeasible']}" for r in s.get("infeasible", [])]


def _report(study, s: dict) -> str:
    from cupmech.explore.schema import OBJECTIVES

    L = [f"# Design exploration: {study.name}", "",
         f"Model {s['model_version']}, study fingerprint `{s['study']['fingerprint'][:16]}`, "
         f"{s['run']['n_designs']} designs evaluated in {s['run']['wall_time_s']:.0f} s. Window edges in the paper's "
         "sign (positive = under-rotated).", "", "## Parameters", "", "| parameter | low | high | unit | paper | source |",
         "|---|---|---|---|---|---|"]
    for p in study.parameters:
        L.append(f"| `{p.key}` | {_fmt(p.display(p.low))} | {_fmt(p.display(p.high))} | {p.unit} | "
                 f"{_fmt(p.display(p.base))} | {p.source} |")
    pd_ = s["paper_design"]
    L += ["", "## The paper's design", "", "| objective | value | unit |", "|---|---|---|"]
    L += [f"| {o} | {_fmt(pd_.get(o))} | {OBJECTIVES[o][1]} |" for o in OBJECTIVES]
    bad = designs_infeasible(s)
    if bad:
        L += ["", f"{len(bad)} designs could not be simulated (no lip law fits their lip; counted as perching nowhere "
              "in the sensitivity, left out of the search): " + "; ".join(bad[:5]) + (" ..." if len(bad) > 5 else "")]
    camp = s["campaign"]
    if camp["n_states"]:
        L += ["", f"Campaign: {camp['n_states']} contact states of the {camp['gripper']} flights; their recorded impact "
              f"success share {_fmt(camp['recorded_success'])} (the paper's design re-simulated: "
              f"{_fmt(pd_.get('campaign_success'))})."]
    sens = s["sensitivity"]
    if "morris" in sens:
        L += ["", "## Sensitivity (Morris)", "", "![morris](plots/morris.png)", "", "Dominant parameters by mu*:", ""]
        for o, d in sens["morris"]["indices"].items():
            top = sorted(d.items(), key=lambda kv: -(kv[1]["mu_star"] or 0.0))[:3]
            L.append(f"- {o}: " + ", ".join(f"{k.rpartition('.')[2]} ({_fmt(v['mu_star'])})" for k, v in top))
    if "sobol" in sens:
        L += ["", "## Sobol indices", "", "![sobol](plots/sobol.png)", "", "| objective | parameter | S1 | ST |",
              "|---|---|---|---|"]
        for o, d in sens["sobol"]["indices"].items():
            L += [f"| {o} | {k.rpartition('.')[2]} | {_fmt(v['S1'])} | {_fmt(v['ST'])} |" for k, v in d.items()]
    par = s["pareto"]
    if par["objectives"] and par.get("designs"):
        objs = par["objectives"]
        L += ["", "## Pareto front", "", "![pareto](plots/pareto.png)", "",
              "| trial | " + " | ".join(p.short for p in study.parameters) + " | " + " | ".join(objs) + " |",
              "|" + "---|" * (1 + len(study.parameters) + len(objs))]
        for r in par["designs"]:
            L.append(f"| {r['trial']} | " + " | ".join(_fmt(p.display(r[f'param:{p.key}'])) for p in study.parameters)
                     + " | " + " | ".join(_fmt(r[o]) for o in objs) + " |")
        L.append("| paper | " + " | ".join(_fmt(p.display(p.base)) for p in study.parameters) + " | "
                 + " | ".join(_fmt(pd_[o]) for o in objs) + " |")
    if s["verified"]:
        L += ["", "## Full-model verification", "", "| design | points | agreement | objective | reduced | full |",
              "|---|---|---|---|---|---|"]
        for v in s["verified"]:
            for o in [o for o in OBJECTIVES if o != "mass"]:
                L.append(f"| {v['label']} | {v['n_points']} | {_fmt(v['agreement'])} | {o} | {_fmt(v['reduced'][o])} | "
                         f"{_fmt(v['full'][o])} |")
        bad = [v["label"] for v in s["verified"] if not v["confirmed"]]
        L += ["", ("The full model does not confirm: " + ", ".join(bad) + ".") if bad else
              "The full model confirms every verified design."]
    return "\n".join(L) + "\n"
