"""How many outcomes of the full model flip under a small physical perturbation (the reference's
own sensitivity on a validation set).

The fidelity must-show asks the reduced model to reproduce the full model's outcome on >= 97 %
of a validation set. If the full model itself flips a comparable share of outcomes when a
physical parameter moves by an amount far inside its uncertainty (the friction coefficient by
2 %, say), then outcome agreement on that set cannot separate a good reduced model from a
perfect one. This re-runs the full model (same lip elements as the stored run) at every point
of a ``fidelity_agreement.py`` result with ``--override KEY=VALUE`` applied and counts the
outcomes that differ from the stored full outcomes.

Run: ``python benchmarks/full_sensitivity.py --from benchmarks/results/fidelity_fresh3.json
--override surface:contact.mu=0.306 --out benchmarks/results/full_sensitivity_mu``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main(argv=None) -> int:
    from fidelity_agreement import _row_task, _stored_sets, run_tasks

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--from", dest="source", required=True, metavar="JSON")
    ap.add_argument("--override", action="append", default=[], required=True, metavar="KEY=VALUE")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="write STEM.json and STEM.md")
    a = ap.parse_args(argv)
    ov = {}
    for kv in a.override:
        k, _, v = kv.partition("=")
        try:
            ov[k] = float(v)
        except ValueError:
            raise SystemExit(f"full_sensitivity: --override needs KEY=NUMBER, got {kv!r}") from None
    meta, sets = _stored_sets(Path(a.source))
    lip_el = meta.get("lip_elements") or 0
    if lip_el:
        ov.setdefault("model:lip.elements", lip_el)
    tasks = [_row_task(meta, sd, r, "full", "perturbed", ov) for sd, rows in sets.items() for r in rows]
    t0 = time.time()
    res = run_tasks(tasks, a.workers, True)
    out = {"source": a.source, "overrides": ov, "sets": []}
    n = flips = 0
    for sd, rows in sets.items():
        fl = []
        for r in rows:
            x = res[f"{r['gripper']}/{r['index']:03d}/perturbed-seed{sd}"]
            if x["outcome"] != r["full_outcome"]:
                fl.append({"gripper": r["gripper"], "index": r["index"], "stored": r["full_outcome"], "perturbed": x["outcome"],
                           "reduced": r["reduced_outcome"], "dv_zs": r["dv_zs"], "dv_ys": r["dv_ys"], "phi_e_deg": r["phi_e_deg"]})
        out["sets"].append({"seed": sd, "n": len(rows), "flips": fl})
        n += len(rows)
        flips += len(fl)
    out["n"], out["flips"], out["wall_s"] = n, flips, time.time() - t0
    on_dis = sum(1 for st in out["sets"] for f in st["flips"] if f["reduced"] != f["stored"])
    text = (f"full model with {ov} against its stored outcomes ({a.source}): {flips}/{n} = {100 * flips / n:.1f} % flip; "
            f"{on_dis} of them at points where the stored reduced outcome disagrees with the stored full one "
            f"({out['wall_s']:.0f} s)")
    print(text)
    if a.out:
        Path(a.out).with_suffix(".json").write_text(json.dumps(out, indent=1))
        Path(a.out).with_suffix(".md").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
