"""``cupmech explore STUDY.toml --out DIR``: sensitivity, optimisation and full-model verification.

Writes ``DIR/summary.json``, ``DIR/report.md``, ``DIR/designs.parquet``, ``DIR/pareto.parquet``
and ``DIR/plots/`` (:mod:`cupmech.explore.run`); resumes an interrupted run in the same ``DIR``
(finished designs, point stores, the optuna storage ``DIR/optuna.db``).
"""

from __future__ import annotations

from cupmech.cli._common import add_execution_flags, add_json_flag, emit

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the ``explore`` command to the CLI."""
    p = subparsers.add_parser(
        "explore", help="design exploration: sensitivity, multi-objective search, full-model verification",
        description="Run an explore study (studies/explore_*.toml): the paper's design, Morris and Sobol "
                    "sensitivity, an optuna search and the full-model verification of its best designs "
                    "(resumable), into --out.")
    p.add_argument("study", metavar="STUDY.toml", help="explore study file; a bare name is looked up in studies/")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (resumed if it holds this study)")
    add_execution_flags(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the explore study of ``args``; print where it wrote (or one JSON object with ``--json``)."""
    from cupmech.explore.run import run_explore

    res = run_explore(args.study, args.out, scheduler=args.scheduler, workers=args.workers,
                      progress=False if args.no_progress else None, quiet=args.json, fresh=args.fresh)
    s = res.summary

    def text() -> str:
        pd_ = s["paper_design"]
        lines = [f"explore {s['study']['name']}: {s['run']['n_designs']} designs ({s['model_version']}) in "
                 f"{res.wall_time_s:.1f} s", f"  {res.out / 'summary.json'}", f"  {res.out / 'report.md'}",
                 f"  paper design: window {pd_['window_width']:.3g} deg, rectangle {pd_['rectangle_dv_ys']:.3g} x "
                 f"{pd_['rectangle_dv_zs']:.3g} m/s, campaign {pd_['campaign_success']:.3g}, {pd_['mass']:.3g} g",
                 f"  Pareto front: {len(s['pareto'].get('designs', []))} designs"]
        for v in s["verified"]:
            lines.append(f"  full model, {v['label']}: agreement {v['agreement']:.3g} on {v['n_points']} points, "
                         f"{'confirmed' if v['confirmed'] else 'NOT confirmed'}")
        return "\n".join(lines)

    emit({**res.to_dict(), "summary": s}, args.json, text=text)
    return 0
