"""Reduced model against two full references on the same points: how far the reference's own
outcome is converged in the ANCF element count, and what the reduced model's agreement means
beside it.

Input: two ``fidelity_agreement.py`` results on the same validation points (same ``--seed``,
``--holdout-seeds`` and ``--n``), run with different full-model settings, e.g. 8 ANCF elements
per lip side (the design file's count, converged against beam theory) and 4 (the count the
earlier agreement figures used for speed). Every row is matched by (set seed, gripper, index);
the reduced outcome must be the same in both files (the same reduced model).

Reported, overall and per gripper, with Wilson 95 % intervals:

- ``reduced`` vs each reference;
- the two references against each other (the reference's own outcome convergence: a floor on
  what any agreement figure against the coarser one can mean);
- ``reduced`` vs the finer reference on the points where both references agree (points whose
  reference outcome is converged), and how the reduced model sides where they differ.

Run: ``python benchmarks/reference_convergence.py --fine benchmarks/results/fidelity_fresh4_e8.json
--coarse benchmarks/results/fidelity_fresh4.json --out benchmarks/results/reference_convergence``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _rows(path: Path) -> tuple[dict, dict]:
    from fidelity_agreement import _stored_sets

    meta, sets = _stored_sets(path)
    return meta, {(sd, r["gripper"], r["index"]): r for sd, rows in sets.items() for r in rows}


def _count(rows, a: str, b: str) -> dict:
    from fidelity_agreement import wilson

    n = len(rows)
    k = sum(r[a] == r[b] for r in rows)
    lo, hi = wilson(k, n)
    return {"n": n, "agree": k, "fraction": k / n if n else None, "wilson95": [lo, hi]}


def compare(fine: Path, coarse: Path) -> dict:
    """Three-way agreement of ``reduced``, ``fine`` and ``coarse`` on the points common to both runs."""
    mf, rf = _rows(fine)
    mc, rc = _rows(coarse)
    keys = sorted(set(rf) & set(rc))
    if not keys:
        raise SystemExit("reference_convergence: the two runs share no points (same --seed/--holdout-seeds/--n?)")
    rows, mismatch = [], 0
    for k in keys:
        a, b = rf[k], rc[k]
        if abs(a["dv_zs"] - b["dv_zs"]) + abs(a["dv_ys"] - b["dv_ys"]) + abs(a["phi_e_deg"] - b["phi_e_deg"]) > 1e-9:
            raise SystemExit(f"reference_convergence: point {k} differs between the runs")
        mismatch += a["reduced_outcome"] != b["reduced_outcome"]
        rows.append({"seed": k[0], "gripper": k[1], "index": k[2], "dv_zs": a["dv_zs"], "dv_ys": a["dv_ys"],
                     "phi_e_deg": a["phi_e_deg"], "reduced": a["reduced_outcome"],
                     "reduced_mode": a["reduced_mode"], "fine": a["full_outcome"], "fine_mode": a["full_mode"],
                     "coarse": b["full_outcome"], "coarse_mode": b["full_mode"]})
    groups = {"overall": rows}
    for g in sorted({r["gripper"] for r in rows}):
        groups[g] = [r for r in rows if r["gripper"] == g]
    out = {"fine": {"file": str(fine), "lip_elements": mf.get("lip_elements") or "design file",
                    "model_version": mf.get("model_version")},
           "coarse": {"file": str(coarse), "lip_elements": mc.get("lip_elements") or "design file",
                      "model_version": mc.get("model_version")},
           "reduced_outcome_mismatch": mismatch, "groups": {}}
    for name, sub in groups.items():
        conv = [r for r in sub if r["fine"] == r["coarse"]]
        split = [r for r in sub if r["fine"] != r["coarse"]]
        out["groups"][name] = {
            "reduced_vs_fine": _count(sub, "reduced", "fine"),
            "reduced_vs_coarse": _count(sub, "reduced", "coarse"),
            "coarse_vs_fine": _count(sub, "coarse", "fine"),
            "reduced_vs_fine_where_references_agree": _count(conv, "reduced", "fine"),
            "split_points": len(split),
            "reduced_sides_with_fine": sum(r["reduced"] == r["fine"] for r in split),
            "reduced_sides_with_coarse": sum(r["reduced"] == r["coarse"] for r in split),
        }
    out["split_rows"] = [r for r in rows if r["fine"] != r["coarse"]]
    out["reduced_errors_vs_fine"] = [r for r in rows if r["reduced"] != r["fine"]]
    return out


def _pct(c: dict) -> str:
    lo, hi = c["wilson95"]
    return f"{c['agree']}/{c['n']} = {100 * c['fraction']:.1f} % ({100 * lo:.1f}-{100 * hi:.1f})"


def write_markdown(path: Path, res: dict) -> None:
    f, c = res["fine"], res["coarse"]
    lines = ["# Reduced model against two full references (same points)", "",
             f"- fine reference: `{f['file']}` ({f['lip_elements']} ANCF elements per lip side, {f['model_version']})",
             f"- coarse reference: `{c['file']}` ({c['lip_elements']} ANCF elements per lip side, {c['model_version']})",
             f"- reduced outcomes differing between the two files: {res['reduced_outcome_mismatch']} (must be 0)", "",
             "Outcome agreement, Wilson 95 % interval in brackets:", "",
             "| group | reduced vs fine | reduced vs coarse | coarse vs fine | reduced vs fine where the references agree "
             "| split points: reduced sides with fine / coarse |", "|---|---|---|---|---|---|"]
    for name, g in res["groups"].items():
        lines.append(f"| {name} | {_pct(g['reduced_vs_fine'])} | {_pct(g['reduced_vs_coarse'])} | "
                     f"{_pct(g['coarse_vs_fine'])} | {_pct(g['reduced_vs_fine_where_references_agree'])} | "
                     f"{g['split_points']}: {g['reduced_sides_with_fine']} / {g['reduced_sides_with_coarse']} |")
    for title, key in (("Points where the two references differ", "split_rows"),
                       ("Reduced-model disagreements with the fine reference", "reduced_errors_vs_fine")):
        lines += ["", f"## {title}", "",
                  "| seed | gripper | # | dv_zs | dv_ys | phi_e [deg] | fine | coarse | reduced |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in res[key]:
            lines.append(f"| {r['seed']} | {r['gripper']} | {r['index']} | {r['dv_zs']:.3f} | {r['dv_ys']:.3f} | "
                         f"{r['phi_e_deg']:.1f} | {r['fine']}/{r['fine_mode']} | {r['coarse']}/{r['coarse_mode']} | "
                         f"{r['reduced']}/{r['reduced_mode']} |")
    Path(path).write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fine", required=True, help="fidelity_agreement JSON with the finer full model")
    ap.add_argument("--coarse", required=True, help="fidelity_agreement JSON with the coarser full model, same points")
    ap.add_argument("--out", default=None, help="output stem (.json and .md)")
    a = ap.parse_args(argv)
    for name in ("fine", "coarse"):
        if not Path(getattr(a, name)).is_file():
            print(f"--{name}: no such file {getattr(a, name)}", file=sys.stderr)
            return 2
    res = compare(Path(a.fine), Path(a.coarse))
    for name, g in res["groups"].items():
        print(f"{name}: reduced vs fine {_pct(g['reduced_vs_fine'])}; reduced vs coarse {_pct(g['reduced_vs_coarse'])}; "
              f"coarse vs fine {_pct(g['coarse_vs_fine'])}; where the references agree "
              f"{_pct(g['reduced_vs_fine_where_references_agree'])}")
    if a.out:
        Path(a.out).with_suffix(".json").write_text(json.dumps(res, indent=1))
        write_markdown(Path(a.out).with_suffix(".md"), res)
        print(f"wrote {Path(a.out).with_suffix('.json')} and .md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
