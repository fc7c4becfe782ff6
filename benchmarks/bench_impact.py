"""Benchmark: wall time of one impact, model build included (``python benchmarks/bench_impact.py``).

Prints the median (and quartiles) over a set of representative impacts for the ``reduced``
fidelity and, unless ``--no-full``, the ``full`` (ANCF) model. Exudyn's import and the first
impact of the process (which loads, or on a new machine compiles, the Numba kernels; reported
as ``first_impact_ms``) are excluded (one per worker process); each call builds its model from
the design objects, as study workers do. Target (issue 3): reduced median <= 60 ms on a 2-core
machine.

``--baseline DIR`` also runs the same cases with the cupmech package of another checkout
``DIR`` (e.g. ``git worktree add /tmp/base <commit>``), in a subprocess, interleaved with this
one ``--rounds`` times, and reports the ratio of the medians (the machines are shared and
noisy: interleaving exposes both to the same load). ``--out FILE`` writes the JSON.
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


def bench(fidelity: str, gripper: str, repeats: int) -> dict:
    from cupmech.simulate import simulate_impact
    from cupmech.simulate.impact import load_impact_designs

    designs = load_impact_designs(gripper)
    kw = dict(gripper=designs["gripper"], quadrotor=designs["quad"], pneumatics=designs["pneumatics"],
              surface=designs["surface"], model=designs["model"])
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
    return [bench("reduced", g, repeats) for g in ("md_gripper.toml", "conv_cups.toml")]


def _run_elsewhere(root: str, repeats: int) -> list:
    """The reduced cases with the cupmech package of the checkout ``root`` (a subprocess)."""
    env = dict(os.environ, PYTHONPATH=str(root))
    code = (f"import sys, json; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench_impact as b; "
            f"print(json.dumps(b._reduced_pair({repeats})))")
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
    if args.baseline:
        rounds = {"this": [], "baseline": []}
        for _ in range(args.rounds):
            rounds["baseline"].append(_run_elsewhere(args.baseline, args.repeats))
            rounds["this"].append(_reduced_pair(args.repeats))
        comparison = {"baseline": str(args.baseline), "baseline_commit": _git_head(args.baseline), "rounds": rounds,
                      "median_of_round_medians_ms": {}, "ratio_baseline_over_this": {}}
        for i, g in enumerate(("md_gripper.toml", "conv_cups.toml")):
            b = statistics.median(r[i]["median_wall_ms"] for r in rounds["baseline"])
            t = statistics.median(r[i]["median_wall_ms"] for r in rounds["this"])
            comparison["median_of_round_medians_ms"][g] = {"baseline": b, "this": t}
            comparison["ratio_baseline_over_this"][g] = b / t
        out.extend(rounds["this"][-1])
    else:
        out.extend(_reduced_pair(args.repeats))
    if not args.no_full:
        out.append(bench("full", "md_gripper.toml", 1))
    meta["load_end"] = os.getloadavg()[0]
    for o in out:
        print(json.dumps(o))
    if comparison:
        print(json.dumps({k: comparison[k] for k in ("baseline_commit", "median_of_round_medians_ms",
                                                     "ratio_baseline_over_this")}))
    if args.out:
        doc = dict(meta, results=out)
        if comparison:
            doc["comparison"] = comparison
        Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
