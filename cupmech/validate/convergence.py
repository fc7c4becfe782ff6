"""Reduced model against two full references on the same points: how far the reference's own
outcome is converged (e.g. in the ANCF element count), and what the reduced model's agreement
means beside it.

Input: two agreement runs (:mod:`cupmech.validate.agreement`) on the same validation points
(same seed, independent-set seeds and ``n``), run with different full-model settings, e.g. 8
ANCF elements per lip side (the design file's count, converged against beam theory) and 4 (the
count of the fidelity sets, for speed). Every row is matched by (set seed, gripper, index); the
reduced outcome must be the same in both files (the same reduced model).

Reported, overall and per gripper, with Wilson 95 % intervals:

- ``reduced`` vs each reference;
- the two references against each other (the reference's own outcome convergence: a floor on
  what any agreement figure against the coarser one can mean);
- ``reduced`` vs the finer reference on the points where both references agree (points whose
  reference outcome is converged), and how the reduced model sides where they differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cupmech.errors import CupmechInputError
from cupmech.validate._result import Result, stem_paths, table, write_json, write_text
from cupmech.validate.points import stored_sets
from cupmech.stats import wilson_interval

__all__ = ["Convergence", "compare", "count"]


def _rows(path) -> tuple[dict, dict]:
    meta, sets = stored_sets(path)
    return meta, {(sd, r["gripper"], r["index"]): r for sd, rows in sets.items() for r in rows}


def count(rows, a: str, b: str) -> dict:
    """Rows where the keys ``a`` and ``b`` agree: ``n``, ``agree``, ``fraction``, ``wilson95``."""
    n = len(rows)
    k = sum(r[a] == r[b] for r in rows)
    lo, hi = wilson_interval(k, n)
    return {"n": n, "agree": k, "fraction": k / n if n else None, "wilson95": [lo, hi]}


def _pct(c: dict) -> str:
    lo, hi = c["wilson95"]
    return f"{c['agree']}/{c['n']} = {100 * c['fraction']:.1f} % ({100 * lo:.1f}-{100 * hi:.1f})"


def _group(sub) -> dict:
    conv = [r for r in sub if r["fine"] == r["coarse"]]
    split = [r for r in sub if r["fine"] != r["coarse"]]
    return {"reduced_vs_fine": count(sub, "reduced", "fine"),
            "reduced_vs_coarse": count(sub, "reduced", "coarse"),
            "coarse_vs_fine": count(sub, "coarse", "fine"),
            "reduced_vs_fine_where_references_agree": count(conv, "reduced", "fine"),
            "split_points": len(split),
            "reduced_sides_with_fine": sum(r["reduced"] == r["fine"] for r in split),
            "reduced_sides_with_coarse": sum(r["reduced"] == r["coarse"] for r in split)}


@dataclass(frozen=True)
class Convergence(Result):
    """Three-way agreement of the reduced model and two full references (:func:`compare`).

    Attributes
    ----------
    fine, coarse : dict
        Each reference's ``file``, ``lip_elements`` and ``model_version``.
    reduced_outcome_mismatch : int
        Rows whose reduced outcome differs between the two files (0 for the same reduced model).
    groups : dict
        ``overall`` and per gripper: the agreements (:func:`count`), ``split_points`` (the
        references differ) and which side the reduced model takes there.
    split_rows, reduced_errors_vs_fine : list of dict
        The rows where the references differ, and where the reduced model differs from the fine one.
    """

    fine: dict
    coarse: dict
    reduced_outcome_mismatch: int
    groups: dict
    split_rows: list
    reduced_errors_vs_fine: list

    def to_pandas(self):
        """One row per group (overall, grippers), dotted columns per agreement."""
        return table([{"group": k, **g} for k, g in self.groups.items()])

    def text(self) -> str:
        return "\n".join(
            f"{name}: reduced vs fine {_pct(g['reduced_vs_fine'])}; reduced vs coarse {_pct(g['reduced_vs_coarse'])}; "
            f"coarse vs fine {_pct(g['coarse_vs_fine'])}; where the references agree "
            f"{_pct(g['reduced_vs_fine_where_references_agree'])}" for name, g in self.groups.items())

    def markdown(self) -> str:
        f, c = self.fine, self.coarse
        lines = ["# Reduced model against two full references (same points)", "",
                 f"- fine reference: `{f['file']}` ({f['lip_elements']} ANCF elements per lip side, {f['model_version']})",
                 f"- coarse reference: `{c['file']}` ({c['lip_elements']} ANCF elements per lip side, {c['model_version']})",
                 f"- reduced outcomes differing between the two files: {self.reduced_outcome_mismatch} (must be 0)", "",
                 "Outcome agreement, Wilson 95 % interval in brackets:", "",
                 "| group | reduced vs fine | reduced vs coarse | coarse vs fine | reduced vs fine where the references "
                 "agree | split points: reduced sides with fine / coarse |", "|---|---|---|---|---|---|"]
        for name, g in self.groups.items():
            lines.append(f"| {name} | {_pct(g['reduced_vs_fine'])} | {_pct(g['reduced_vs_coarse'])} | "
                         f"{_pct(g['coarse_vs_fine'])} | {_pct(g['reduced_vs_fine_where_references_agree'])} | "
                         f"{g['split_points']}: {g['reduced_sides_with_fine']} / {g['reduced_sides_with_coarse']} |")
        for title, rows in (("Points where the two references differ", self.split_rows),
                            ("Reduced-model disagreements with the fine reference", self.reduced_errors_vs_fine)):
            lines += ["", f"## {title}", "",
                      "| seed | gripper | # | dv_zs | dv_ys | phi_e [deg] | fine | coarse | reduced |",
                      "|---|---|---|---|---|---|---|---|---|"]
            for r in rows:
                lines.append(f"| {r['seed']} | {r['gripper']} | {r['index']} | {r['dv_zs']:.3f} | {r['dv_ys']:.3f} | "
                             f"{r['phi_e_deg']:.1f} | {r['fine']}/{r['fine_mode']} | {r['coarse']}/{r['coarse_mode']} | "
                             f"{r['reduced']}/{r['reduced_mode']} |")
        return "\n".join(lines) + "\n"

    def write(self, out) -> tuple[Path, Path]:
        """Write ``OUT.json`` and ``OUT.md`` (each atomically)."""
        js, md = stem_paths(out)
        write_json(js, self.to_dict())
        write_text(md, self.markdown())
        return js, md


def _reference(path, meta: dict) -> dict:
    return {"file": str(path), "lip_elements": meta.get("lip_elements") or "design file",
            "model_version": meta.get("model_version")}


def compare(fine, coarse) -> Convergence:
    """Three-way agreement of ``reduced``, ``fine`` and ``coarse`` on the points common to both runs.

    Parameters
    ----------
    fine, coarse : path-like
        Agreement runs' JSONs with the finer and the coarser full model, same points.

    Raises
    ------
    CupmechInputError
        The runs share no point, or a shared point has other inputs in the two runs.
    """
    mf, rf = _rows(fine)
    mc, rc = _rows(coarse)
    keys = sorted(set(rf) & set(rc))
    if not keys:
        raise CupmechInputError("--fine/--coarse: the two runs share no points (same --seed/--holdout-seeds/--n?)")
    rows, mismatch = [], 0
    for k in keys:
        a, b = rf[k], rc[k]
        if abs(a["dv_zs"] - b["dv_zs"]) + abs(a["dv_ys"] - b["dv_ys"]) + abs(a["phi_e_deg"] - b["phi_e_deg"]) > 1e-9:
            raise CupmechInputError(f"--fine/--coarse: point {k} differs between the runs")
        mismatch += a["reduced_outcome"] != b["reduced_outcome"]
        rows.append({"seed": k[0], "gripper": k[1], "index": k[2], "dv_zs": a["dv_zs"], "dv_ys": a["dv_ys"],
                     "phi_e_deg": a["phi_e_deg"], "reduced": a["reduced_outcome"],
                     "reduced_mode": a["reduced_mode"], "fine": a["full_outcome"], "fine_mode": a["full_mode"],
                     "coarse": b["full_outcome"], "coarse_mode": b["full_mode"]})
    groups = {"overall": _group(rows)}
    for g in sorted({r["gripper"] for r in rows}):
        groups[g] = _group([r for r in rows if r["gripper"] == g])
    return Convergence(fine=_reference(fine, mf), coarse=_reference(coarse, mc), reduced_outcome_mismatch=mismatch,
                       groups=groups, split_rows=[r for r in rows if r["fine"] != r["coarse"]],
                       reduced_errors_vs_fine=[r for r in rows if r["reduced"] != r["fine"]])
