"""``cupmech validate TOOL``: the reduced impact model against the full (ANCF-lip) model, and the
full model itself (:mod:`cupmech.validate`).

Tools: ``agreement`` (a validation set; with ``--render``, ``--reduced-against``,
``--refine-disagreements`` or ``--rerun-full`` one of its re-checks of stored runs), ``maps``
(windows and rectangles of both fidelities), ``scan`` (the reduced model's attitude scan and
velocity lattice), ``convergence`` (two full references), ``sensitivity`` (the full model's
flips under a perturbation) and ``replay`` (the reduced lips along recorded full-model cups).
Every input is checked before anything runs; files are written atomically, impacts report their
progress on stderr, and the long runs resume: ``--rerun-full --log``, ``replay --cache``, and the
runs writing ``--out STEM`` (a validation set, ``--refine-disagreements``, ``maps``,
``sensitivity``) from ``STEM.partial.jsonl``, which is removed once ``STEM.json`` is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cupmech.cli._common import _workers, add_json_flag, emit, finite_float
from cupmech.errors import CupmechInputError
from cupmech.validate.points import partial_log

__all__ = ["register", "run"]


def _int(lo: int, hi: int):
    """argparse ``type=``: an integer in [lo, hi]."""
    def conv(s: str) -> int:
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer in [{lo}, {hi}], got {s!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be an integer in [{lo}, {hi}], got {v}")
        return v

    return conv


def _lip_elements(s: str) -> int:
    v = _int(0, 64)(s)
    if v == 1:
        raise argparse.ArgumentTypeError("must be 0 (design file) or an integer in [2, 64], got 1")
    return v


def _file(s: str) -> str:
    if not Path(s).is_file():
        raise argparse.ArgumentTypeError(f"no such file {s}")
    return s


def _common(p, workers_default=None, simulator: bool = True) -> None:
    p.add_argument("--workers", type=_workers, default=workers_default, metavar="N",
                   help="worker processes" + (f" (default {workers_default})" if workers_default else
                                              " (default: one per core)"))
    if simulator:
        from cupmech.validate.points import SIMULATOR

        p.add_argument("--simulator", default=SIMULATOR, metavar="MODULE:FUNCTION",
                       help=f"simulator of the impacts, as in a study file (default {SIMULATOR})")
    add_json_flag(p)


# ----------------------------------------------------------------------------- parsers
def _parser(sub, name: str, tool, help: str, description: str):
    """The parser of tool ``name``, run by ``tool(args)``."""
    p = sub.add_parser(name, help=help, description=description)
    p.set_defaults(func=run, tool=tool)
    return p


def _add_agreement(sub) -> None:
    from cupmech.validate.points import GRIPPERS

    p = _parser(sub, "agreement", _run_agreement,
                help="reduced vs full outcomes on a validation set, and re-checks of stored runs",
                description="Run the reduced and the full model on a fixed-seed Latin hypercube of impacts "
                            "(dv_zs -1.6..0 m/s, dv_ys -1.5..1.5 m/s, phi_e -40..40 deg) and report their outcome "
                            "agreement (OUT.json, OUT.md); or re-check a stored run (one of --render, "
                            "--reduced-against, --refine-disagreements, --rerun-full).")
    p.add_argument("--n", type=_int(2, 100000), default=64, help="impacts per gripper (default 64)")
    p.add_argument("--seed", type=_int(0, 2**32 - 1), default=3, help="seed of the main set (default 3)")
    p.add_argument("--grippers", nargs="+", default=list(GRIPPERS), help="gripper design files")
    p.add_argument("--phi-s", type=finite_float("--phi-s", 0.0, 180.0), default=70.0, help="surface inclination [deg]")
    p.add_argument("--lip-elements", type=_lip_elements, default=4,
                   help="ANCF elements per lip side of the full model (0: design file; default 4)")
    for flag, what in (("--element-check", "the full model with the design file's element count"),
                       ("--step-check", "the reduced model at a quarter of its step"),
                       ("--full-step-check", "the full model at half its step")):
        p.add_argument(flag, type=_int(0, 100000), default=0, metavar="K",
                       help=f"re-run the first K points per gripper with {what}")
    p.add_argument("--holdout-seeds", type=_int(0, 2**32 - 1), nargs="*", default=[], metavar="S",
                   help="also run independent Latin hypercubes with these seeds (outcome agreement only)")
    p.add_argument("--holdout-n", type=_int(2, 100000), default=64, help="impacts per gripper of each independent set")
    p.add_argument("--out", default=None, metavar="STEM",
                   help="output stem (.json, .md; default benchmarks/results/fidelity; the re-checks write STEM.json "
                        "only when given)")
    p.add_argument("--note", action="append", default=[], help="free-text note for the report (repeatable)")
    p.add_argument("--no-characteristic", action="store_true", help="skip the static lip force-compression comparison")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--render", metavar="JSON", type=_file, default=None,
                      help="only re-write the markdown report of an earlier run's JSON (next to it)")
    mode.add_argument("--reduced-against", metavar="JSON", type=_file, default=None,
                      help="only re-run the reduced model against the stored full outcomes of an earlier run's JSON")
    mode.add_argument("--refine-disagreements", metavar="JSON", type=_file, default=None,
                      help="only re-run the full model, refined, at the disagreements of an earlier run's JSON")
    mode.add_argument("--rerun-full", metavar="JSON", type=_file, nargs="+", default=None,
                      help="only re-run both models at every row of earlier runs' JSONs, resumably (--log)")
    p.add_argument("--model", metavar="TOML", type=_file, default=None,
                   help="with --reduced-against, or --rerun-full --summary-only: model design file for the reduced runs")
    p.add_argument("--log", metavar="JSONL", default=None,
                   help="with --rerun-full: append-only log of finished impacts (resumes from it)")
    p.add_argument("--prioritise", metavar="JSON", type=_file, nargs="*", default=[],
                   help="with --rerun-full: run the full model first at the rows a --model variant output changed")
    p.add_argument("--summary-only", action="store_true", help="with --rerun-full: only summarise the --log")
    _common(p)


def _add_maps(sub) -> None:
    p = _parser(sub, "maps", _run_maps,
                help="attitude window and feasibility rectangle of both fidelities side by side",
                description="Run the attitude scan (phi_e -40..40 deg at dv_ys 0.3, dv_zs -0.5 m/s) and the "
                            "velocity lattice (dv_zs -1.6..0 x dv_ys -1.5..1.5 m/s at phi_e 0) with the reduced "
                            "and the full model, both grippers; compare windows, rectangles and cells.")
    p.add_argument("--phi-s", type=finite_float("--phi-s", 0.0, 90.0), default=70.0, help="surface inclination [deg]")
    p.add_argument("--lip-elements", type=_lip_elements, default=4,
                   help="ANCF elements per lip side of the full model (0: design file; default 4)")
    p.add_argument("--out", default=None, metavar="STEM",
                   help="output stem (default benchmarks/results/map_fidelity[_<phi_s>]; with --reduced-against "
                        "STEM.json only when given)")
    p.add_argument("--reduced-against", metavar="JSON", type=_file, default=None,
                   help="re-run only the reduced model against the full cells of an earlier run's JSON")
    p.add_argument("--model", metavar="TOML", type=_file, default=None,
                   help="with --reduced-against: model design file for the reduced runs")
    _common(p, workers_default=2)


def _add_scan(sub) -> None:
    p = _parser(sub, "scan", _run_scan,
                help="attitude scan and velocity lattice of both grippers, reduced model",
                description="The reduced model's attitude scan (phi_e -40..40 deg, phi_s 70 deg, dv_ys 0.3, "
                            "dv_zs -0.5 m/s) with its attitude window, and its velocity lattice with the "
                            "feasibility rectangle, both grippers.")
    p.add_argument("--out", default=None, metavar="JSON", help="output file (default benchmarks/results/impact_scan.json)")
    _common(p, workers_default=1)


def _add_convergence(sub) -> None:
    p = _parser(sub, "convergence", _run_convergence,
                help="the reduced model against two full references on the same points",
                description="Three-way outcome agreement of the reduced model and two full references (e.g. 8 "
                            "and 4 ANCF elements per lip side) on the same validation points.")
    p.add_argument("--fine", required=True, type=_file, metavar="JSON", help="agreement run with the finer full model")
    p.add_argument("--coarse", required=True, type=_file, metavar="JSON",
                   help="agreement run with the coarser full model, same points")
    p.add_argument("--out", default=None, metavar="STEM", help="output stem (.json and .md)")
    add_json_flag(p)


def _add_sensitivity(sub) -> None:
    p = _parser(sub, "sensitivity", _run_sensitivity,
                help="the full model's own outcome flips under a small perturbation",
                description="Re-run the full model at every stored point of an agreement run with --override "
                            "applied and count the outcomes that differ from the stored full ones.")
    p.add_argument("--from", dest="source", required=True, type=_file, metavar="JSON", help="agreement run")
    p.add_argument("--override", action="append", required=True, metavar="KEY=VALUE",
                   help="design override '<stem>:<section>.<key>=<SI number>' (repeatable)")
    p.add_argument("--out", default=None, metavar="STEM", help="write STEM.json and STEM.md")
    _common(p, workers_default=2)


def _add_replay(sub) -> None:
    p = _parser(sub, "replay", _run_replay,
                help="the reduced lips replayed along recorded full-model cup trajectories",
                description="Record the selected impacts of agreement runs with the full model (every step, "
                            "once, into --cache) and replay the reduced lips along each cup's trajectory.")
    p.add_argument("--from", dest="sources", nargs="+", required=True, type=_file, metavar="JSON",
                   help="agreement runs")
    p.add_argument("--select", choices=("disagreements", "all"), default="disagreements")
    p.add_argument("--extra", type=_int(0, 100000), default=0,
                   help="with --select disagreements: this many agreeing points too")
    p.add_argument("--gripper", choices=("md_gripper", "conv_cups"), default=None, help="only this gripper")
    p.add_argument("--seed", type=_int(0, 2**32 - 1), default=1, help="seed of the draw of the agreeing points")
    p.add_argument("--cache", default="out/lip_replay", help="folder of the recorded full impacts (reused)")
    p.add_argument("--override", action="append", default=[], metavar="model:SECTION.KEY=VALUE",
                   help="model override for the replayed lips (repeatable)")
    p.add_argument("--out", default=None, metavar="STEM", help="write STEM.json and STEM.md")
    _common(p, workers_default=2, simulator=False)


def register(subparsers) -> None:
    """Add the ``validate`` command and its tools to the CLI."""
    p = subparsers.add_parser("validate", help="validate the reduced model against the full model, and the full model",
                              description="Validate the reduced impact model against the full (ANCF-lip) model, and "
                                          "the full model itself: agreement, maps, scan, convergence, sensitivity, "
                                          "replay (each with --help).")
    sub = p.add_subparsers(dest="validate_tool", metavar="TOOL")
    for add in (_add_agreement, _add_maps, _add_scan, _add_convergence, _add_sensitivity, _add_replay):
        add(sub)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run(args) -> int:
    """Run the tool of ``args`` (checked first; one line and exit code 2 on bad input)."""
    return args.tool(args)


# ----------------------------------------------------------------------------- agreement
def _check_agreement(a) -> None:
    rerun = a.rerun_full is not None
    if a.model and not (a.reduced_against or (rerun and a.summary_only)):
        raise CupmechInputError("--model: only with --reduced-against, or with --rerun-full --summary-only")
    if rerun and not a.log:
        raise CupmechInputError("--rerun-full: needs --log JSONL")
    for flag, given in (("--log", a.log), ("--summary-only", a.summary_only), ("--prioritise", a.prioritise)):
        if given and not rerun:
            raise CupmechInputError(f"{flag}: only with --rerun-full")
    if a.seed in a.holdout_seeds:
        raise CupmechInputError(f"--holdout-seeds: {a.seed} is the main set's seed")
    for flag in ("element_check", "step_check", "full_step_check"):
        if getattr(a, flag) > a.n:
            raise CupmechInputError(f"--{flag.replace('_', '-')}: must be in [0, --n = {a.n}], got {getattr(a, flag)}")
    from cupmech.design.loader import resolve_design_path

    for g in a.grippers:
        if not resolve_design_path(g, g).is_file():
            raise CupmechInputError(f"--grippers: no such design file {g} (here or in geometry/)")


def _drop(log) -> None:
    """Remove the resume log of a run whose output is written."""
    if log is not None:
        Path(log).unlink(missing_ok=True)


def _write_if(out, res) -> str:
    """Write ``res`` to ``OUT.json`` when ``--out`` is given; the report's line for it."""
    if not out:
        return ""
    from cupmech.validate._result import write_json

    return f"\nwrote {write_json(Path(out).with_suffix('.json'), res.to_dict(), default=str)}"


def _run_rerun(a) -> int:
    import json

    from cupmech.validate.points import read_log, row_id
    from cupmech.validate.rerun import full_rerun_comparison, rerun_full, rerun_summary, variant_against_rerun

    pri = []
    for pf in a.prioritise:
        pri += [row_id(c["gripper"], c["index"], "full", c["seed"]) for c in json.loads(Path(pf).read_text())["changed"]]
    done = (read_log(Path(a.log)) if a.summary_only
            else rerun_full(a.rerun_full, Path(a.log), a.workers, prioritise=pri, simulator=a.simulator))
    rs = rerun_summary(a.rerun_full, done, simulator=a.simulator)
    fc = full_rerun_comparison(a.rerun_full, done, simulator=a.simulator)
    v = variant_against_rerun(a.rerun_full, done, a.model, a.workers, simulator=a.simulator) if a.model else None
    text = rs.text() + "\n" + fc.text() + ("\n" + v.text() + _write_if(a.out, v) if v else _write_if(a.out, fc))
    emit({"rerun": rs.to_dict(), "full_rerun": fc.to_dict(), "variant": v.to_dict() if v else None}, a.json, text)
    return 0


def _run_agreement(a) -> int:
    _check_agreement(a)
    if a.rerun_full:
        return _run_rerun(a)
    if a.refine_disagreements or a.reduced_against:
        from cupmech.validate.recheck import reduced_recheck, refine_disagreements

        log = partial_log(a.out) if a.out else None
        res = (refine_disagreements(a.refine_disagreements, a.workers, progress=True, simulator=a.simulator, log=log)
               if a.refine_disagreements else reduced_recheck(a.reduced_against, a.workers, progress=True,
                                                              model=a.model, simulator=a.simulator))
        text = res.text() + _write_if(a.out, res)
        _drop(log)
        emit(res.to_dict(), a.json, text)
        return 0
    if a.render:
        from cupmech.validate.agreement import rerender

        md = rerender(a.render)
        emit({"markdown": str(md)}, a.json, f"wrote {md}")
        return 0
    from cupmech.validate.agreement import run_agreement
    from cupmech.validate.points import results_dir

    out = a.out or results_dir() / "fidelity"
    res = run_agreement(a.n, a.seed, a.grippers, phi_s_deg=a.phi_s, workers=a.workers, lip_elements=a.lip_elements,
                        element_check=a.element_check, step_check=a.step_check, full_step_check=a.full_step_check,
                        holdout_seeds=a.holdout_seeds, holdout_n=a.holdout_n, characteristic=not a.no_characteristic,
                        notes=a.note, simulator=a.simulator, log=partial_log(out))
    js, md = res.write(out)
    _drop(partial_log(out))
    emit(dict(res.to_dict(), files=[str(js), str(md)]), a.json,
         res.text() + f"\nwrote {js} and {md} ({res.meta['total_wall_s']:.0f} s)")
    return 0


# ----------------------------------------------------------------------------- the other tools
def _run_maps(a) -> int:
    from cupmech.validate import maps

    if a.model and not a.reduced_against:
        raise CupmechInputError("--model: only with --reduced-against")
    if a.reduced_against:
        res = maps.reduced_against(a.reduced_against, a.model, a.workers, simulator=a.simulator)
        files = [str(res.write(a.out))] if a.out else []
    else:
        out = a.out or maps.default_out(a.phi_s)
        res = maps.map_fidelity(a.phi_s, a.workers, a.lip_elements, simulator=a.simulator, log=partial_log(out))
        files = [str(f) for f in res.write(out)]
        _drop(partial_log(out))
    emit(dict(res.to_dict(), files=files), a.json, res.text() + "".join(f"\nwrote {f}" for f in files))
    return 0


def _run_scan(a) -> int:
    from cupmech.validate.maps import impact_scan
    from cupmech.validate.points import results_dir

    res = impact_scan(workers=a.workers, simulator=a.simulator)
    out = res.write(a.out or results_dir() / "impact_scan.json")
    emit(dict(res.to_dict(), files=[str(out)]), a.json, res.text() + f" -> {out}")
    return 0


def _run_convergence(a) -> int:
    from cupmech.validate.convergence import compare

    res = compare(a.fine, a.coarse)
    files = [str(f) for f in res.write(a.out)] if a.out else []
    emit(dict(res.to_dict(), files=files), a.json, res.text() + (f"\nwrote {files[0]} and .md" if files else ""))
    return 0


def _number_overrides(items, simulator: str) -> dict:
    """``{key: float}`` of ``--override KEY=NUMBER``, checked against the design files."""
    from cupmech.cli._common import check_impact_overrides, number_overrides
    from cupmech.validate.points import SIMULATOR

    ov = number_overrides(items)
    if simulator == SIMULATOR:
        check_impact_overrides("md_gripper.toml", ov)
    return ov


def _run_sensitivity(a) -> int:
    from cupmech.validate.sensitivity import full_sensitivity

    log = partial_log(a.out) if a.out else None
    res = full_sensitivity(a.source, _number_overrides(a.override, a.simulator), a.workers, simulator=a.simulator,
                           log=log)
    files = [str(f) for f in res.write(a.out)] if a.out else []
    _drop(log)
    emit(dict(res.to_dict(), files=files), a.json, res.text())
    return 0


def _model_overrides(items) -> dict:
    """``{"model:SECTION.KEY": number or word}`` of ``--override``, checked against the model design."""
    ov = {}
    for kv in items:
        k, _, v = kv.partition("=")
        if not k.startswith("model:") or not v:
            raise CupmechInputError(f"--override: needs model:SECTION.KEY=VALUE, got {kv!r}")
        try:
            ov[k] = float(v)
        except ValueError:
            ov[k] = v
    if ov:
        from cupmech.design import load_model_params
        from cupmech.design.overrides import override

        override(load_model_params(), {k.split(":", 1)[1]: v for k, v in ov.items()})
    return ov


def _run_replay(a) -> int:
    from cupmech.validate.replay import lip_replay

    res = lip_replay(a.sources, a.select, a.extra, a.gripper, a.seed, a.workers, a.cache, _model_overrides(a.override))
    files = [str(f) for f in res.write(a.out)] if a.out else []
    emit(dict(res.to_dict(), files=files), a.json, res.text())
    return 0
