"""``cupmech reproduce [--out DIR]``: the paper studies and the validation report (main job)."""

from __future__ import annotations

from cupmech.cli._common import add_execution_flags, add_json_flag, emit, trials_scale

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="run the paper studies and write the validation report")
    p.add_argument("--out", default="out/reproduce", help="output folder (default out/reproduce); resumes there")
    add_execution_flags(p)
    p.add_argument("--study", action="append", default=None, help="run these study files instead of the paper set")
    p.add_argument("--perch-study", default=None, metavar="STUDY.toml",
                   help="flight campaign to run beside the map studies (default studies/perch_paper.toml)")
    p.add_argument("--no-campaign", action="store_true", help="skip the flight campaign")
    p.add_argument("--trials-scale", type=trials_scale, default=1, metavar="K",
                   help="the campaign runs K times each configuration's trial count (default 1)")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from cupmech.study.reproduce import PERCH_STUDY, reproduce

    perch = None if args.no_campaign else (args.perch_study or PERCH_STUDY)
    res = reproduce(args.out, scheduler=args.scheduler, workers=args.workers, studies=args.study, fresh=args.fresh,
                    progress=False if args.no_progress else None, perch_study=perch, trials_scale=args.trials_scale)
    emit(res.to_dict(), args.json, text=lambda: res.report.read_text() + f"\nreport: {res.report}\n")
    return 0
