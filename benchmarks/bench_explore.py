"""Design-exploration benchmark: one design evaluation, the Morris screening, the Dask speed-up.

Run:  .venv/bin/python benchmarks/bench_explore.py [--only design|morris|dask] [--repeat 3] [--pairs 3]
      [--trajectories 4]

All parts evaluate designs of ``studies/explore_md_gripper.toml`` (reduced model, the adaptive
70 deg maps) with :func:`cupmech.explore.evaluate.evaluate_designs`, each run into a fresh
temporary folder (the campaign left out: window and rectangle only).

1. **design**: one design evaluation (window + rectangle, adaptive) of the paper's design on a
   2-worker process pool, wall time (pool start included), median of ``--repeat``. Target <= 10 s.
2. **morris**: the Morris screening of the study's first 8 parameters, ``--trajectories`` x 9
   designs on 2 workers, with an empty lip-law cache (every new lip is fitted: the cold figure)
   and again with the fitted laws cached (the warm one). Target <= 20 min on 2 cores.
3. **dask**: the same batch of 4 designs on a Dask LocalCluster of 2 workers against one, in
   ``--pairs`` ABBA pairs (cluster start included); median wall times and the median of the
   paired ratios, which stays meaningful on a shared machine whose speed drifts, and beside each
   pair the speed-up a pure-Python loop gets on a 2-process pool at that time (the machine's own
   ceiling, ``bench_study.machine_ceiling``: below 2 when others' work shares the cores).

Writes ``benchmarks/results/explore.json``; the load average is recorded beside each part.
"""

from __future__ import annotations

from _machine import cpu_name  # benchmarks/_machine.py (the script folder is on sys.path)
import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
STUDY = ROOT / "studies" / "explore_md_gripper.toml"


def _study(n_params: int | None = None, trajectories: int = 4):
    import dataclasses

    from cupmech.explore.schema import load_explore_study

    st = load_explore_study(STUDY)
    if n_params:
        st = dataclasses.replace(st, parameters=st.parameters[:n_params],
                                 sensitivity=st.sensitivity.model_copy(update={"morris_trajectories": trajectories}))
    return st


def _evaluate(st, designs, scheduler=None, workers=2, batch="bench"):
    from cupmech.explore.evaluate import evaluate_designs
    from cupmech.study.execute import make_runner

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        with make_runner(scheduler, workers) as r:
            rows = evaluate_designs(st, designs, Path(d), r, batch, progress=False).rows
        return time.perf_counter() - t0, rows


def bench_design(repeat: int) -> dict:
    st = _study()
    os.environ["CUPMECH_LIP_CACHE"] = tempfile.mkdtemp()      # the paper's lip needs none: none is fitted
    walls, rows = [], None
    for _ in range(repeat):
        w, rows = _evaluate(st, [st.base_design()])
        walls.append(w)
    r = rows[0]
    return {"wall_s": walls, "median_s": statistics.median(walls), "target_s": 10.0, "n_points": r["n_points"],
            "window_width_deg": r["window_width"], "rectangle_area": r["rectangle_area"], "load": os.getloadavg()}


def bench_morris(trajectories: int, save=lambda r: None) -> dict:
    from cupmech.explore import sensitivity as S

    st = _study(8, trajectories)
    designs = S.morris_designs(st)
    out = {"n_parameters": 8, "trajectories": trajectories, "n_designs": len(designs), "target_s": 1200.0}
    with tempfile.TemporaryDirectory() as cache:
        os.environ["CUPMECH_LIP_CACHE"] = cache
        for label in ("cold", "warm"):
            load0 = os.getloadavg()
            w, rows = _evaluate(st, designs, batch="morris")
            out[label] = {"wall_s": w, "lip_laws": len(list(Path(cache).glob("lip_*.toml"))),
                          "lip_laws_failed": len(list(Path(cache).glob("lip_*.failed.json"))),
                          "infeasible": sum(1 for r in rows if r.get("infeasible")), "load": [load0, os.getloadavg()]}
            save(out)
        out["mu_star"] = S.morris_analyse(st, designs, rows, ["window_width", "rectangle_area", "mass"]).to_dict()
    return out


def bench_dask(pairs: int) -> dict:
    import numpy as np

    st = _study()
    rng = np.random.default_rng(1)
    non_lip = [p for p in st.parameters if p.key.partition(":")[2].split(".")[0] in ("wheel", "trigger", "pump")]
    designs = [{**st.base_design(), **{p.key: float(rng.uniform(p.low, p.high)) for p in non_lip}} for _ in range(4)]
    from bench_study import machine_ceiling  # the speed-up a pure-Python loop gets on the pool right now

    one, two, ceil = [], [], []
    for i in range(pairs):
        order = (1, 2, 2, 1) if i % 2 == 0 else (2, 1, 1, 2)
        for n in order[:2]:
            (one if n == 1 else two).append(_evaluate(st, designs, scheduler="local", workers=n)[0])
        ceil.append(machine_ceiling(2)["speedup"])
    ratios = [a / b for a, b in zip(one, two)]
    return {"one_worker_s": one, "two_workers_s": two, "median_one_s": statistics.median(one),
            "median_two_s": statistics.median(two), "paired_speedups": ratios,
            "median_paired_speedup": statistics.median(ratios), "machine_ceiling": ceil,
            "n_designs": len(designs), "load": os.getloadavg()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("design", "morris", "dask"), action="append")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--trajectories", type=int, default=4)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "explore.json"))
    a = ap.parse_args(argv)
    parts = a.only or ["design", "morris", "dask"]
    p = Path(a.out)
    res = json.loads(p.read_text()) if p.is_file() else {}
    res["machine"] = {"cpu": cpu_name(), "cores": len(os.sched_getaffinity(0))}
    from cupmech.simulate.impact import MODEL_VERSION

    res["model_version"] = MODEL_VERSION
    for part in parts:
        def save(r, part=part):
            res[part] = r
            p.write_text(json.dumps(res, indent=1, default=str) + "\n")

        r = {"design": lambda: bench_design(a.repeat), "morris": lambda: bench_morris(a.trajectories, save),
             "dask": lambda: bench_dask(a.pairs)}[part]()
        res[part] = r
        print(part, json.dumps({k: v for k, v in r.items() if k != "mu_star"}, default=str))
        p.write_text(json.dumps(res, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
