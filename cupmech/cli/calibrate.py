"""``cupmech calibrate [SPEC.toml] [--out FILE]``: fit declared parameters to declared targets."""

from __future__ import annotations

from cupmech.cli._common import add_json_flag, emit

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="fit model parameters to calibration targets from data/")
    p.add_argument("spec", nargs="?", default=None, help="calibration file (default studies/calibration.toml)")
    p.add_argument("--out", default=None, help="output file (default data/calibration.toml)")
    p.add_argument("--scheduler", default=None, help="'local' (Dask LocalCluster) or tcp://HOST:PORT")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    add_json_flag(p)
    p.set_defaults(func=run)


def _text(res) -> str:
    lines = ["calibration targets (these are calibrated, not predictions):"]
    for name, t in res.targets.items():
        lines.append(f"  {name:24s} paper {t['paper']:9.4g}  start {t['initial_model']:9.4g}  "
                     f"fitted {t['model']:9.4g}  residual {t['residual']:+.3g}")
    lines.append("fitted parameters (SI):")
    for key, p in res.parameters.items():
        lines.append(f"  {key:36s} {p['initial']:.5g} -> {p['fitted']:.5g}  [{p['lower']:.4g}, {p['upper']:.4g}]")
    lines.append(f"{res.evaluations} evaluations")
    v = res.verification
    if v:
        lines.append(f"verified at fidelity {v['fidelity']}: kept the {v['kept']} point (cost there: fitted "
                     f"{v['fitted']['cost']:.4g}, initial {v['initial']['cost']:.4g})")
    return "\n".join(lines)


def run(args) -> int:
    from pathlib import Path

    from cupmech.study.calibrate import calibrate

    spec = args.spec or str(Path(__file__).resolve().parents[2] / "studies" / "calibration.toml")
    res = calibrate(spec, out=args.out, scheduler=args.scheduler, workers=args.workers, progress=not args.json)
    emit(res.to_dict(), args.json, text=lambda: _text(res))
    return 0
