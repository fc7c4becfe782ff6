"""Benchmark: wall times of the issue-3 component models (``python benchmarks/bench_lip.py``).

1. ``lip_compression``: both ANCF lip sides of one SS-Cup (``model.lip.elements`` each, hoop
   springs, penalty contact with friction) pressed by a surface moving at 0.05 m/s for 0.1 s
   (1000 generalized-alpha steps at h = 1e-4 s, model build included), for 4, 8 and 16 elements;
2. ``lever``: ``simulated_activation_force`` (Exudyn static solves of the trigger lever);
3. ``pneumatics_step``: one implicit ``PneumaticNetwork.step`` for 1 and 6 cups;
4. ``cup_press``: ``simulate_cup_press`` (lips + lever + pneumatics coupled, 0.1 s);
5. ``full_impact``: one full-fidelity impact (``simulate_impact(..., fidelity="full")``, model
   build included) at the paper's nominal condition (70 deg, dv = (0.3, -0.5) m/s, phi_e = 0)
   for both grippers, with 4 ANCF elements per lip side and with the design file's count
   (``--no-impact`` skips it); the run's step reductions are reported (0 expected).

Prints medians over ``--repeats`` runs as JSON (Exudyn import excluded). The machine is shared
(2 cores): the figures are indicative; quartiles are reported.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time


def _median(fn, repeats):
    walls = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    q = statistics.quantiles(walls, n=4, method="inclusive") if len(walls) > 1 else [walls[0]] * 3
    return {"median_ms": 1e3 * statistics.median(walls), "q1_ms": 1e3 * q[0], "q3_ms": 1e3 * q[2]}, out


def lip_compression(n_elements: int, t_end: float = 0.1):
    from exudyn.itemInterface import ObjectGround

    from cupmech.design import load_cup, load_model_params, load_surface
    from cupmech.model import _exu
    from cupmech.model.lip import add_ancf_lip, lip_mount, lip_section
    from cupmech.model.lip_contact import Plane

    cup, model, surf = load_cup(), load_model_params(), load_surface()
    sec = lip_section(cup)
    sc, mbs = _exu.new_system()
    og = mbs.AddObject(ObjectGround())
    z0 = -sec.length * math.cos(sec.cone_angle) - 0.5 * sec.thickness - 1e-4
    plane = Plane(point=(0.0, z0), normal=(0.0, 1.0), velocity=(0.0, 0.05))
    hs = []
    for side in (+1, -1):
        root, ang = lip_mount(cup, side)
        hs.append(add_ancf_lip(mbs, body=og, root_local=root, angle_local=ang, cup=cup, model=model,
                               surface=surf, plane=plane, side=side, n_elements=n_elements))
    mbs.Assemble()
    mbs.SolveDynamic(_exu.dynamic_settings(model, end_time=t_end))
    return sum(h.normal_force(mbs) for h in hs)


def full_impact(gripper: str, n_elements: int | None):
    from cupmech.simulate import simulate_impact

    ov = {"model:lip.elements": n_elements} if n_elements else None
    r = simulate_impact(gripper, phi_s=math.radians(70.0), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, fidelity="full",
                        overrides=ov)
    return {"outcome": f"{r.outcome}/{r.mode}", "sim_time_s": r.sim_time_s, "steps": r.steps,
            "step_size_s": r.step_size_s}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-impact", action="store_true", help="skip the full-impact timings")
    args = ap.parse_args(argv)
    import exudyn  # noqa: F401  (import cost excluded)

    from cupmech.design import load_cup, load_pneumatics
    from cupmech.model.lever import simulated_activation_force
    from cupmech.model.pneumatics import PneumaticNetwork, simulate_cup_press

    res = {}
    for n in (4, 8, 16):
        stats, f = _median(lambda n=n: lip_compression(n), args.repeats)
        res[f"lip_compression_{n}el"] = {**stats, "steps": 1000, "force_at_5mm_N": f}
    cup = load_cup()
    stats, fa = _median(lambda: simulated_activation_force(cup), args.repeats)
    res["lever_activation_force"] = {**stats, "F_act_sim_N": fa, "F_act_eq1_N": cup.activation_force}
    pn = load_pneumatics()
    for n in (1, 6):
        net = PneumaticNetwork(pn, n, 3e-6, cup=cup)

        def run(net=net, n=n):
            for _ in range(1000):
                net.step(1e-4, [3e-6] * n, [0.0] * n, [1e-4] * n, [1e-7] * n)
        stats, _ = _median(run, args.repeats)
        res[f"pneumatics_step_{n}cups"] = {"median_us_per_step": stats["median_ms"], "q1": stats["q1_ms"],
                                           "q3": stats["q3_ms"]}
    stats, r = _median(lambda: simulate_cup_press(t_end=0.1), max(1, args.repeats // 2))
    res["cup_press_0.1s"] = {**stats, "final_chamber_gauge_Pa": float(r["chamber_gauge"][-1])}
    if not args.no_impact:
        from cupmech.design import load_model_params

        n_file = int(load_model_params().lip.elements)
        for g in ("md_gripper.toml", "conv_cups.toml"):
            for n in sorted({4, n_file}):
                stats, info = _median(lambda g=g, n=n: full_impact(g, n), max(1, args.repeats // 2))
                res[f"full_impact_{g.split('.')[0]}_{n}el"] = {**stats, **info}
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
