"""``cupmech perch STUDY.toml --out DIR``: closed-loop perching Monte Carlo (paper Tables III-V).

Flies every trial of the study to contact (planner + tracking controller, with the declared
disturbances), simulates the impact for the configuration's gripper, and writes
``DIR/trials.parquet``, ``DIR/summary.json`` and ``DIR/report.md`` (success rates beside the
paper's, and the paper's analysis of the simulated flights: pooled attitude windows, campaign
rectangles, flights lost before contact; :mod:`cupmech.study.campaign`) and the campaign figures
``DIR/plots/campaign_*.png|svg``. ``--trials-scale K`` runs K times each configuration's trial
count; trial *i* is the same for every K, so a run with another K in the same ``DIR`` reuses the
finished trials. Resumes an interrupted run in the same ``DIR``; refuses a ``DIR`` holding
another study or model version unless ``--fresh``.
"""

from __future__ import annotations

import math

from cupmech.cli._common import add_execution_flags, add_json_flag, emit, trials_scale

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the ``perch`` command to the CLI."""
    p = subparsers.add_parser(
        "perch", help="closed-loop perch Monte Carlo: success rates beside Tables III-V",
        description="Run a perch study file (studies/perch_*.toml): fly each trial to contact with its disturbances, "
                    "simulate the impact, write trials.parquet, summary.json and report.md into --out.")
    p.add_argument("study", metavar="STUDY.toml", help="perch study file; a bare name is looked up in studies/")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (resumed if it holds this study)")
    p.add_argument("--trials-scale", type=trials_scale, default=1, metavar="K",
                   help="run K times each configuration's trial count (default 1); trial i is the same for every K, "
                        "so the finished trials in DIR are reused")
    p.add_argument("--no-plots", action="store_true", help="skip the campaign figures")
    add_execution_flags(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the perch study of ``args``; print the rate table (or one JSON object with ``--json``)."""
    from cupmech.study.perch import run_perch_study

    res = run_perch_study(args.study, args.out, scheduler=args.scheduler, workers=args.workers, fresh=args.fresh,
                          progress=False if args.no_progress else None, trials_scale=args.trials_scale,
                          plots=False if args.no_plots else None)
    s = res.summary

    def text() -> str:
        lines = [f"perch study {s['study']['name']}: {res.n_trials} trials ({res.n_simulated} simulated now, "
                 f"{res.n_reused} reused) on {res.runner} in {res.wall_time_s:.1f} s",
                 f"  {res.trials_path}", f"  {res.summary_path}", f"  {res.report_path}"]
        for key, e in s["configurations"].items():
            m = e["model"]
            p = e.get("paper_rate")
            ptxt = f"paper {p['successes']}/{p['trials']}" if p else "paper -"
            lo, hi = m["wilson95"] if m["wilson95"] else (math.nan, math.nan)
            d = e.get("difference")
            dtxt = f", diff {100 * d['model_minus_paper']:+.0f} pts" if d else ""
            lines.append(f"  {key}: model {m['successes']}/{m['trials']} [{100 * lo:.0f}, {100 * hi:.0f}] %, {ptxt}{dtxt}")
        return "\n".join(lines + _campaign_lines(s["campaign"]))

    emit({**res.to_dict(), "summary": s}, args.json, text=text)
    return 0


def _campaign_lines(c: dict) -> list[str]:
    """A few lines of the campaign analysis (cupmech's sign) for the text output."""
    n = c["rates_inside_paper_wilson95"]
    lines = [f"  rates inside the paper's Wilson 95 % interval: {n['inside']} of {n['of']}"]
    for w in c["windows"]:
        if w["lower_deg"] is not None:
            paper = "" if w["paper_lower_deg"] is None else \
                f", paper ({w['paper_lower_deg']:+.1f}, {w['paper_upper_deg']:+.1f}) deg"
            lines.append(f"  pooled window {w['gripper']} (cupmech sign): ({w['lower_deg']:+.1f}, {w['upper_deg']:+.1f}) deg"
                         f"{paper} [{w['kind']}]")
    for r in c["rectangles"]:
        rr = r["rectangle"]
        lines.append(f"  rectangle {r['gripper']}: " + ("none" if rr is None else
                     f"dv_zs [{rr['dv_zs_min']:+.2f}, {rr['dv_zs_max']:+.2f}] x dv_ys [{rr['dv_ys_min']:+.2f}, "
                     f"{rr['dv_ys_max']:+.2f}] m/s (dv_ys width {rr['dv_ys_width']:.2f})"))
    lost = sum(x["lost"] for x in c["lost_before_contact"])
    lines.append(f"  lost before contact: {lost} of {sum(x['trials'] for x in c['lost_before_contact'])} flights")
    return lines
