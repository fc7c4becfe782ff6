"""Benchmark: wall time of one impact, model build included (``python benchmarks/bench_impact.py``).

Prints the median (and quartiles) over a set of representative impacts for the ``reduced``
fidelity and, unless ``--no-full``, the ``full`` (ANCF) model. Exudyn's import and the first
impact of the process (which loads, or on a new machine compiles, the Numba kernels; reported
as ``first_impact_ms``) are excluded (one per worker process); each call builds its model from
the design objects, as study workers do. Target: reduced median <= 60 ms on a 2-core
machine.

``--baseline DIR`` also runs the same cases with the cupmech package of another checkout
``DIR`` (e.g. ``git worktree add /tmp/base <commit>``), in a subprocess, interleaved with this
one ``--rounds`` times, and reports the ratio of the medians (the machines are shared and
noisy: interleaving exposes both to the same load). ``--paired N`` (with ``--baseline``) runs
both in two warm worker processes, the same impact one after the other in ABBA order, ``N``
pairs per case, and reports the median of the pairs' ratios (robust against the machine's
speed drifting within minutes); ``--fidelity full`` pairs the full model instead of the reduced
one (both grippers; the baseline needs no environment of its own, the workers run with this
interpreter and the baseline's package on ``PYTHONPATH``). ``--profile`` splits one full
MD-Gripper impact (70 deg, (0.3, -0.5) m/s, phi_e = 0) into Exudyn's own time and the
Python user functions (and, with ``--baseline``, the baseline's). ``--out FILE`` writes the
JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

CASES = [
    dict(phi_s=70, dv_ys=0.3, dv_zs=-0.5, phi_e=0.0),
    dict(phi_s=47, dv_ys=0.3, dv_zs=-0.5, phi_e=5.0),
    dict(phi_s=90, dv_ys=0.3, dv_zs=-0.5, phi_e=-10.0),
    dict(phi_s=70, dv_ys=0.3, dv_zs=-0.2, phi_e=10.0),
    dict(phi_s=70, dv_ys=-0.5, dv_zs=-0.6, phi_e=15.0),
    dict(phi_s=70, dv_ys=0.3, dv_zs=-1.5, phi_e=0.0),
]
GRIPPERS = ("md_gripper.toml", "conv_cups.toml")


def _design_kwargs(gripper: str) -> dict:
    """``simulate_impact`` keyword arguments with the loaded designs of ``gripper`` (built once,
    as study workers do, so each timed call builds only its model)."""
    from cupmech.simulate.impact import load_impact_designs

    d = load_impact_designs(gripper)
    return dict(gripper=d["gripper"], quadrotor=d["quad"], pneumatics=d["pneumatics"], surface=d["surface"],
                model=d["model"])


def bench(fidelity: str, gripper: str, repeats: int) -> dict:
    from cupmech.simulate import simulate_impact

    kw = _design_kwargs(gripper)
    t0 = time.perf_counter()
    simulate_impact(**kw, phi_s=1.2, dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, fidelity=fidelity)  # warm-up
    first = time.perf_counter() - t0
    walls, cpus, outcomes = [], [], []
    for _ in range(repeats):
        for c in CASES:
            t0, c0 = time.perf_counter(), time.process_time()
            r = simulate_impact(**kw, phi_s=math.radians(c["phi_s"]), dv_ys=c["dv_ys"], dv_zs=c["dv_zs"],
                                phi_e=math.radians(c["phi_e"]), fidelity=fidelity)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            outcomes.append(r.outcome)
    q = statistics.quantiles(walls, n=4)
    return {"fidelity": fidelity, "gripper": gripper, "runs": len(walls),
            "median_wall_ms": 1e3 * statistics.median(walls), "q1_ms": 1e3 * q[0], "q3_ms": 1e3 * q[2],
            "median_cpu_ms": 1e3 * statistics.median(cpus), "first_impact_ms": 1e3 * first,
            "outcomes": {o: outcomes.count(o) for o in sorted(set(outcomes))}}


def _reduced_pair(repeats: int) -> list:
    return [bench("reduced", g, repeats) for g in GRIPPERS]


def _run_elsewhere(root: str, repeats: int) -> list:
    """The reduced cases with the cupmech package of the checkout ``root`` (a subprocess)."""
    env = dict(os.environ, PYTHONPATH=str(root))
    code = (f"import sys, json; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_impact as b; "
            f"print(json.dumps(b._reduced_pair({repeats})))")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _serve(fidelity: str = "reduced") -> None:
    """Worker of ``--paired``: warm up, then run one impact of ``fidelity`` per request line
    ``"<gripper> <case index>"`` on stdin and answer its wall time [ms] (and outcome)."""
    from cupmech.simulate import simulate_impact

    kws = {}
    for g in GRIPPERS:
        kws[g] = _design_kwargs(g)
        simulate_impact(**kws[g], phi_s=1.2, dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, fidelity=fidelity)
    print("ready", flush=True)
    for line in sys.stdin:
        g, i = line.split()
        c = CASES[int(i)]
        t0 = time.perf_counter()
        r = simulate_impact(**kws[g], phi_s=math.radians(c["phi_s"]), dv_ys=c["dv_ys"], dv_zs=c["dv_zs"],
                            phi_e=math.radians(c["phi_e"]), fidelity=fidelity)
        print(f"{1e3 * (time.perf_counter() - t0)!r} {r.outcome}", flush=True)


def _paired(baseline: str, pairs: int, fidelity: str = "reduced", grippers=GRIPPERS, cases=None) -> dict:
    """Paired comparison with the checkout ``baseline``: two warm worker processes (this
    checkout's cupmech and the baseline's) run the same impact of ``fidelity`` one after the
    other, in ABBA order, ``pairs`` times per case and gripper; the ratio of each pair's wall
    times cancels the machine's slow drifts (shared machines change speed by 1.5x within
    minutes). ``grippers``, ``cases`` (indices into :data:`CASES`): a subset."""
    here = Path(__file__).resolve().parents[1]
    cases = list(range(len(CASES))) if cases is None else list(cases)
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_impact as b; "
            f"b._serve({fidelity!r})")
    procs = {}
    for key, root in (("this", here), ("baseline", Path(baseline))):
        env = dict(os.environ, PYTHONPATH=str(root))
        procs[key] = subprocess.Popen([sys.executable, "-c", code], env=env, cwd=str(root), text=True,
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    for p in procs.values():
        if p.stdout.readline().strip() != "ready":
            raise RuntimeError("bench worker failed to start")

    def run(key, g, i):
        p = procs[key]
        p.stdin.write(f"{g} {i}\n")
        p.stdin.flush()
        ms, outcome = p.stdout.readline().split()
        return float(ms), outcome

    res = {"fidelity": fidelity}
    try:
        for g in grippers:
            walls = {"this": [], "baseline": []}
            ratios, mismatches = [], 0
            for k in range(pairs):
                order = ("this", "baseline") if k % 2 == 0 else ("baseline", "this")
                for i in cases:
                    got = {key: run(key, g, i) for key in order}
                    walls["this"].append(got["this"][0])
                    walls["baseline"].append(got["baseline"][0])
                    ratios.append(got["baseline"][0] / got["this"][0])
                    mismatches += got["this"][1] != got["baseline"][1]
            q = statistics.quantiles(ratios, n=4)
            res[g] = {"pairs": len(ratios), "median_wall_ms": {k: statistics.median(v) for k, v in walls.items()},
                      "median_ratio_baseline_over_this": statistics.median(ratios),
                      "ratio_q1": q[0], "ratio_q3": q[2], "outcome_mismatches": mismatches}
    finally:
        for p in procs.values():
            p.stdin.close()
            p.wait(timeout=600)
    return res


#: the user functions of the full model that Exudyn calls: (module, class, method) -> label;
#: the Newton-residual loads and their Jacobian exist from the compiled lip loads on
_CALLBACKS = {("cupmech.model.impact", "ImpactModel", "_prestep"): "pre_step",
              ("cupmech.model.impact_full", "FullImpactModel", "_postnewton"): "post_newton",
              ("cupmech.model.lip_loads", "LipLoads", "pre_newton"): "newton_residual_loads",
              ("cupmech.model.lip_loads", "LipLoads", "jacobian"): "loads_jacobian"}


def profile_split() -> dict:
    """One full MD-Gripper impact (the first case, after a warm-up impact): its wall time [s],
    the time in each Python user function Exudyn calls (:data:`_CALLBACKS`, timed by a wrapper,
    so the split costs far less than a profiler would) and the rest, Exudyn's own (solver,
    elements, factorization), and the solver's step, Newton-iteration and Jacobian counts."""
    import importlib

    from cupmech.simulate import simulate_impact

    acc = {}
    for (mod, cls, meth), label in _CALLBACKS.items():
        try:
            klass = getattr(importlib.import_module(mod), cls)
        except (ImportError, AttributeError):
            continue                                    # a checkout without that user function
        fn = getattr(klass, meth)

        def timed(*a, _fn=fn, _label=label, **k):
            t0 = time.perf_counter()
            try:
                return _fn(*a, **k)
            finally:
                acc[_label] = acc.get(_label, 0.0) + time.perf_counter() - t0

        setattr(klass, meth, timed)
    kw = _design_kwargs("md_gripper.toml")
    c = CASES[0]
    args = dict(phi_s=math.radians(c["phi_s"]), dv_ys=c["dv_ys"], dv_zs=c["dv_zs"], phi_e=math.radians(c["phi_e"]),
                fidelity="full")
    simulate_impact(**kw, **args)
    acc.clear()
    t0 = time.perf_counter()
    r = simulate_impact(**kw, **args)
    wall = time.perf_counter() - t0
    out = {"wall_s": wall, "steps": r.steps, "outcome": r.outcome, **{f"{k}_s": v for k, v in acc.items()}}
    out["exudyn_and_build_s"] = wall - sum(acc.values())
    return out


def _profile_elsewhere(root: str) -> dict:
    """:func:`profile_split` with the cupmech package of the checkout ``root`` (a subprocess)."""
    env = dict(os.environ, PYTHONPATH=str(root))
    code = (f"import sys, json; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_impact as b; "
            "print(json.dumps(b.profile_split()))")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _git_head(root) -> str:
    try:
        return subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-full", action="store_true")
    ap.add_argument("--baseline", default=None, help="checkout whose cupmech to compare with (interleaved)")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds with --baseline")
    ap.add_argument("--paired", type=int, default=0, metavar="N",
                    help="with --baseline: N ABBA pairs per case in two warm workers instead of rounds")
    ap.add_argument("--fidelity", choices=("reduced", "full"), default="reduced",
                    help="with --paired: the model the workers compare (full: both grippers' full model)")
    ap.add_argument("--grippers", nargs="+", default=list(GRIPPERS), help="with --paired: the grippers compared")
    ap.add_argument("--cases", type=int, nargs="+", default=None, metavar="I",
                    help="with --paired: the cases compared (indices into CASES; default all)")
    ap.add_argument("--profile", action="store_true",
                    help="split one full MD-Gripper impact into Exudyn and the Python user functions")
    ap.add_argument("--out", default=None, help="write the results (JSON) here")
    args = ap.parse_args(argv)
    import platform

    from _machine import cpu_name  # benchmarks/_machine.py (the script folder is on sys.path)
    from cupmech.model import _jit
    from cupmech.simulate.impact import MODEL_VERSION

    here = Path(__file__).resolve().parents[1]
    meta = {"machine": f"{platform.machine()}, Python {platform.python_version()}", "cpu": cpu_name(),
            "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(), "model_version": MODEL_VERSION,
            "commit": _git_head(here), "jit": _jit.JIT_ENABLED, "load_start": os.getloadavg()[0],
            "command": "python benchmarks/bench_impact.py " + " ".join(argv if argv is not None else sys.argv[1:]),
            "target_reduced_median_ms": 60}
    out = []
    comparison = None
    if args.baseline and args.paired:
        comparison = {"baseline": str(args.baseline), "baseline_commit": _git_head(args.baseline),
                      "paired": _paired(args.baseline, args.paired, args.fidelity, args.grippers, args.cases)}
        out.extend(_reduced_pair(args.repeats))
    elif args.baseline:
        rounds = {"this": [], "baseline": []}
        for _ in range(args.rounds):
            rounds["baseline"].append(_run_elsewhere(args.baseline, args.repeats))
            rounds["this"].append(_reduced_pair(args.repeats))
        comparison = {"baseline": str(args.baseline), "baseline_commit": _git_head(args.baseline), "rounds": rounds,
                      "median_of_round_medians_ms": {}, "ratio_baseline_over_this": {}}
        for i, g in enumerate(GRIPPERS):
            b = statistics.median(r[i]["median_wall_ms"] for r in rounds["baseline"])
            t = statistics.median(r[i]["median_wall_ms"] for r in rounds["this"])
            comparison["median_of_round_medians_ms"][g] = {"baseline": b, "this": t}
            comparison["ratio_baseline_over_this"][g] = b / t
        out.extend(rounds["this"][-1])
    else:
        out.extend(_reduced_pair(args.repeats))
    if not args.no_full:
        out.append(bench("full", "md_gripper.toml", 1))
        out.append(bench("full", "conv_cups.toml", 1))
    profile = None
    if args.profile:
        profile = {"this": profile_split()}
        if args.baseline:
            profile["baseline"] = _profile_elsewhere(args.baseline)
        print(json.dumps(profile))
    meta["load_end"] = os.getloadavg()[0]
    for o in out:
        print(json.dumps(o))
    if comparison:
        print(json.dumps({k: comparison[k] for k in ("baseline_commit", "paired", "median_of_round_medians_ms",
                                                     "ratio_baseline_over_this") if k in comparison}))
    if args.out:
        doc = dict(meta, results=out)
        if comparison:
            doc["comparison"] = comparison
        if profile:
            doc["profile"] = profile
        Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
