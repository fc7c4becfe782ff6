"""Agreement of the reduced and the full (ANCF-lip) impact model on a validation set (issue 3).

``python benchmarks/fidelity_agreement.py [--n 64] [--seed 3] [--workers 2] [--lip-elements 4]
[--element-check 8] [--step-check 64] [--full-step-check 64] [--out benchmarks/results/fidelity]``

Validation set
    A fixed-seed Latin hypercube (``scipy.stats.qmc.LatinHypercube``, one point per stratum
    in every dimension) of ``--n`` impacts over ``dv_zs in [-1.6, 0] m/s``, ``dv_ys in [-1.5,
    1.5] m/s``, ``phi_e in [-40, 40] deg`` at ``phi_s = 70 deg`` on a static surface, the same
    points for each gripper (MD-Gripper and Conv-Cups by default). The box contains the paper's
    velocity maps and attitude windows and reaches well outside them, so every outcome occurs.

Runs
    Every impact is simulated with ``fidelity="reduced"`` and ``fidelity="full"`` by
    :func:`cupmech.simulate.simulate_impact` in a process pool
    (:func:`cupmech.study.execute.make_runner`). ``--lip-elements`` sets the full model's ANCF
    elements per lip side (``model.lip.elements`` override; ``0`` keeps the design file's
    value); ``--element-check K`` re-runs the first ``K`` points of each gripper with the
    design file's element count to show that the validated element count does not change the
    full model's outcomes.

Reduced-only re-check (``--reduced-against JSON``)
    Re-runs only the reduced model on every point of an earlier run (main set and independent
    sets) and compares it with that run's stored full outcomes: about 20 s for 512 impacts
    instead of ~25 min. Valid only while the full model is unchanged since that run (its
    ``meta.model_version`` is printed next to the current one; a changed *reduced* model bumps
    the version too, so the check cannot be automatic). Prints the agreement per set, the points
    whose reduced outcome changed and the remaining disagreements; ``--out`` gets a JSON of them.
    ``--model TOML`` runs the reduced model with another model design file (a copy of
    ``geometry/model.toml`` with a reduced-lip option or another lip table switched on), so word
    options are judged without editing the design file.

Refinement of the disagreements (``--refine-disagreements JSON``)
    Re-runs the full model at every disagreeing point of an earlier run (main set and
    independent sets) with the design file's ANCF element count and with half its step. A
    disagreement where the refined full model keeps its outcome is a reduced-model error; one
    where it flips is reference noise (the full model's outcome is not converged there).

Re-run of the stored references (``--rerun-full JSON [JSON ...] --log JSONL``)
    Re-runs the full model, as the code and design files are now (e.g. after a change of its
    step), at every stored row of earlier runs, and compares the stored reduced outcomes with
    the new full ones. Resumable: each finished impact is appended to the log at once, a
    re-start runs only the rest; the stored disagreements run first, then the other rows in a
    fixed random order, so a partial log estimates the agreement without bias (the flip rate of
    the re-run agreeing rows applied to all of them). ``--summary-only`` just summarises the log;
    with ``--model TOML`` it also runs the reduced model with that model file at every row and
    compares it and the default with the best full reference there is (the re-run full outcome
    where logged, else the stored one).
    Run it from a separate work tree (``git worktree add``, ``PYTHONPATH`` pointing there) when
    the package will be edited meanwhile: the workers read the design files as they start.

Output (``--out`` stem, ``.json`` and ``.md``)
    Outcome agreement (outcome, and outcome + mode) with a Wilson 95 % interval, confusion
    matrices (rows reduced, columns full) overall and per gripper, the disagreeing cases and
    their categories, the static force-compression curve of both lip models, and
    the differences of the metrics on the impacts where both fidelities have them: peak normal
    force (relative), activation and seal time after contact (absolute), minimum chamber
    pressure (absolute) and maximum slider angle (absolute); median wall times of both
    fidelities. Issue 3 requires >= 97 % identical outcomes.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path

SIMULATOR = "cupmech.simulate:simulate_impact"
#: validation box: (dv_zs [m/s], dv_ys [m/s], phi_e [deg]) lower and upper bounds
BOX_LO = (-1.6, -1.5, -40.0)
BOX_HI = (0.0, 1.5, 40.0)
GRIPPERS = ("md_gripper.toml", "conv_cups.toml")
OUTCOMES = ("success", "v_failure", "a_failure", "diverged")
METRICS = {
    "peak_normal_force_N": "relative",
    "activation_time_s": "absolute",
    "seal_time_s": "absolute",
    "min_pressure_Pa": "absolute",
    "slider_angle_max_deg": "absolute",
}
REQUIRED_AGREEMENT = 0.97


def validation_set(n: int, seed: int = 3):
    """``n`` points ``(dv_zs [m/s], dv_ys [m/s], phi_e [deg])`` of a fixed-seed Latin hypercube
    over the validation box (list of tuples)."""
    from scipy.stats import qmc

    from cupmech.errors import CupmechInputError

    if not (isinstance(n, int) and 2 <= n <= 100000):
        raise CupmechInputError(f"--n: must be an integer in [2, 100000], got {n!r}")
    u = qmc.LatinHypercube(d=3, seed=seed).random(n)
    pts = qmc.scale(u, BOX_LO, BOX_HI)
    return [tuple(float(v) for v in p) for p in pts]


def make_tasks(points, grippers=GRIPPERS, *, phi_s_deg: float = 70.0, lip_elements: int = 4,
               fidelities=("reduced", "full"), tag: str = ""):
    """Study-runner tasks (:func:`cupmech.study.execute.run_point`) for every point, gripper and
    fidelity; the full model gets ``model:lip.elements = lip_elements`` (0: design file)."""
    tasks = []
    for g in grippers:
        for i, (dvz, dvy, phe) in enumerate(points):
            for fid in fidelities:
                ov = {"model:lip.elements": int(lip_elements)} if (fid == "full" and lip_elements) else {}
                tasks.append({
                    "point_id": f"{Path(g).stem}/{i:03d}/{fid}{tag}", "simulator": SIMULATOR, "gripper": g,
                    "phi_s": math.radians(phi_s_deg), "surface_speed": 0.0, "dv_ys": dvy, "dv_zs": dvz,
                    "phi_e": math.radians(phe), "fidelity": fid, "overrides": ov or None, "seed": 0,
                    "_index": i, "_gripper": Path(g).stem,
                })
    return tasks


def run_tasks(tasks, workers: int | None = None, progress: bool = True, on_record=None) -> dict:
    """Run ``tasks`` with the study runner; returns ``{point_id: result dict}``. ``on_record``:
    called with each result as it arrives (before the progress line)."""
    from cupmech.study.execute import make_runner

    runner = make_runner(None, workers)
    out: dict = {}
    t0 = time.perf_counter()
    clean = [{k: v for k, v in t.items() if not k.startswith("_")} for t in tasks]

    def on_result(rec):
        if on_record is not None:
            on_record(rec)
        out[rec["point_id"]] = rec
        if progress:
            print(f"  [{len(out)}/{len(clean)}] {rec['point_id']}: {rec['outcome']}/{rec['mode']} "
                  f"{rec['wall_time_s']:.2f} s ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    try:
        runner.run(clean, on_result)
    finally:
        runner.close()
    return out


def pair_rows(tasks, results, tag: str = ""):
    """One row per (gripper, point) with both fidelities' outcome, mode and metrics."""
    rows = {}
    for t in tasks:
        key = (t["_gripper"], t["_index"])
        r = results[t["point_id"]]
        row = rows.setdefault(key, {"gripper": t["_gripper"], "index": t["_index"],
                                    "dv_zs": t["dv_zs"], "dv_ys": t["dv_ys"],
                                    "phi_e_deg": math.degrees(t["phi_e"])})
        fid = t["fidelity"]
        for k in ("outcome", "mode", "cup", "wall_time_s", "sim_time_s", "detail", *METRICS):
            row[f"{fid}_{k}"] = r.get(k)
    return [rows[k] for k in sorted(rows)]


def wilson(k: int, n: int, z: float = 1.959963984540054):
    """Wilson score interval of a proportion ``k/n`` (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, c - h), min(1.0, c + h))


def confusion(rows, a: str = "reduced", b: str = "full"):
    """Confusion matrix ``{outcome_a: {outcome_b: count}}`` over :data:`OUTCOMES`."""
    m = {o: {p: 0 for p in OUTCOMES} for o in OUTCOMES}
    for r in rows:
        m[r[f"{a}_outcome"]][r[f"{b}_outcome"]] += 1
    return m


def _quantile(x, q):
    x = sorted(x)
    if not x:
        return None
    i = q * (len(x) - 1)
    lo = int(math.floor(i))
    hi = min(lo + 1, len(x) - 1)
    return x[lo] + (x[hi] - x[lo]) * (i - lo)


def metric_differences(rows, a: str = "reduced", b: str = "full", *, only_agreeing: bool = True):
    """Differences ``a - b`` of each metric on rows where both have it (and, by default, the
    outcomes agree): count, median and 90th percentile of the absolute (or relative to ``b``)
    difference, and the median signed difference."""
    out = {}
    for k, kind in METRICS.items():
        d = []
        for r in rows:
            if only_agreeing and r[f"{a}_outcome"] != r[f"{b}_outcome"]:
                continue
            va, vb = r.get(f"{a}_{k}"), r.get(f"{b}_{k}")
            if va is None or vb is None:
                continue
            if kind == "relative":
                if abs(vb) < 1e-9:
                    continue
                d.append((va - vb) / abs(vb))
            else:
                d.append(va - vb)
        ad = [abs(x) for x in d]
        out[k] = {"kind": kind, "n": len(d), "median_abs": _quantile(ad, 0.5), "p90_abs": _quantile(ad, 0.9),
                  "median_signed": _quantile(d, 0.5)}
    return out


def agreement(rows, a: str = "reduced", b: str = "full") -> dict:
    """Outcome and outcome+mode agreement with Wilson intervals."""
    n = len(rows)
    k = sum(r[f"{a}_outcome"] == r[f"{b}_outcome"] for r in rows)
    km = sum(r[f"{a}_outcome"] == r[f"{b}_outcome"] and r[f"{a}_mode"] == r[f"{b}_mode"] for r in rows)
    return {"n": n, "outcome_agree": k, "outcome_fraction": k / n if n else None,
            "outcome_wilson95": wilson(k, n), "mode_agree": km, "mode_fraction": km / n if n else None,
            "mode_wilson95": wilson(km, n)}


def summarise(rows, *, a: str = "reduced", b: str = "full") -> dict:
    """Agreement, confusion matrices, metric differences and wall times, overall and per gripper."""
    grippers = sorted({r["gripper"] for r in rows})
    res = {"overall": {"agreement": agreement(rows, a, b), "confusion": confusion(rows, a, b),
                       "metrics": metric_differences(rows, a, b)}}
    for g in grippers:
        sub = [r for r in rows if r["gripper"] == g]
        walls = {f: [r[f"{f}_wall_time_s"] for r in sub if r.get(f"{f}_wall_time_s") is not None] for f in (a, b)}
        res[g] = {"agreement": agreement(sub, a, b), "confusion": confusion(sub, a, b),
                  "metrics": metric_differences(sub, a, b),
                  "wall_time_s": {f: {"median": _quantile(w, 0.5), "q1": _quantile(w, 0.25), "q3": _quantile(w, 0.75),
                                      "max": max(w) if w else None} for f, w in walls.items()},
                  "outcomes": {f: {o: sum(r[f"{f}_outcome"] == o for r in sub) for o in OUTCOMES} for f in (a, b)}}
    res["disagreements"] = [
        {k: r[k] for k in ("gripper", "index", "dv_zs", "dv_ys", "phi_e_deg")}
        | {f"{f}": f"{r[f'{f}_outcome']}/{r[f'{f}_mode']}" for f in (a, b)}
        | {f"{f}_cup": r.get(f"{f}_cup") for f in (a, b)}
        | {f"{f}_slider_angle_max_deg": r.get(f"{f}_slider_angle_max_deg") for f in (a, b)}
        | {f"{f}_min_pressure_Pa": r.get(f"{f}_min_pressure_Pa") for f in (a, b)}
        for r in rows if r[f"{a}_outcome"] != r[f"{b}_outcome"]]
    return res


def lip_characteristic(depths_mm=(0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0), lip_elements: int = 4) -> dict:
    """Static compression force [N] of an aligned SS-Cup's two lip edges against the depth the
    surface is pushed past the lip edge [mm]: the reduced model's pseudo-rigid lips
    (:func:`cupmech.model.cup.lip_normal_force`, two edges) and the full model's ANCF lips
    (both sides, active-set contact as in the impact, surface pushed at 0.02 m/s)."""
    from cupmech.design import load_cup, load_model_params, load_surface
    from cupmech.model import _exu
    from cupmech.model.cup import cup_constants, lip_normal_force
    from cupmech.model.lip import Plane, lip_section
    from cupmech.model.lipfit import _ground_lips, _press_settings, _solve_span

    cup, model, surf = load_cup(), load_model_params(), load_surface()
    sec = lip_section(cup)
    cc = cup_constants(cup, model)
    v = 0.02
    sc, mbs = _exu.new_system()
    plane = Plane(point=(0.0, -sec.length * math.cos(sec.cone_angle) - 0.5 * sec.thickness), normal=(0.0, 1.0),
                  velocity=(0.0, v))
    hs = _ground_lips(mbs, cup, model, surf, plane, lip_elements)
    ss = _press_settings(mbs, hs, model)
    t0, full = 0.0, []
    for d in depths_mm:
        t0 = _solve_span(mbs, ss, model, t0, 1e-3 * d / v)
        full.append(sum(h.normal_force(mbs) for h in hs))
    reduced = [2.0 * lip_normal_force(cc, 1e-3 * d) for d in depths_mm]
    return {"depth_mm": list(depths_mm), "reduced_N": reduced, "full_N": full, "lip_elements": lip_elements,
            "lip_axial_depth_mm": 1e3 * cc.h_l}


def refinement_rows(rows, fine_tasks, results, fidelity: str, keep_full: bool = False):
    """Rows ``coarse_*`` (this run's ``fidelity`` results) beside ``fine_*`` (the re-run of the
    same point in ``fine_tasks``), and with ``keep_full`` the full model's as ``full_*``, for
    the points that were re-run."""
    fine = {(t["_gripper"], t["_index"]): results[t["point_id"]] for t in fine_tasks}
    out = []
    for r in rows:
        f = fine.get((r["gripper"], r["index"]))
        if f is None:
            continue
        c = {"gripper": r["gripper"], "index": r["index"]}
        for k in ("outcome", "mode", "wall_time_s", *METRICS):
            c[f"coarse_{k}"] = r[f"{fidelity}_{k}"]
            c[f"fine_{k}"] = f.get(k)
            if keep_full:
                c[f"full_{k}"] = r[f"full_{k}"]
        out.append(c)
    return out


def robust_agreement(rows, element_check, step_check) -> dict | None:
    """Agreement on the points whose outcome survives both models' own refinement (the full
    model at the design file's element count, the reduced model at a quarter step): overall and
    per gripper, ``{key: agreement dict}`` (None without both checks)."""
    if not element_check or not step_check:
        return None
    ec = {(r["gripper"], r["index"]): r for r in element_check["rows"]}
    sc = {(r["gripper"], r["index"]): r for r in step_check["rows"]}
    keep = [r for r in rows if (r["gripper"], r["index"]) in ec and (r["gripper"], r["index"]) in sc
            and ec[(r["gripper"], r["index"])]["coarse_outcome"] == ec[(r["gripper"], r["index"])]["fine_outcome"]
            and sc[(r["gripper"], r["index"])]["coarse_outcome"] == sc[(r["gripper"], r["index"])]["fine_outcome"]]
    out = {"overall": agreement(keep), "points": len(keep), "of": len(rows)}
    for g in sorted({r["gripper"] for r in rows}):
        kg = [r for r in keep if r["gripper"] == g]
        out[g] = agreement(kg) if kg else None
    return out


def categories(rows, a: str = "reduced", b: str = "full"):
    """Counts of the disagreeing (outcome/mode, outcome/mode) pairs, most frequent first."""
    c: dict = {}
    for r in rows:
        if r[f"{a}_outcome"] == r[f"{b}_outcome"]:
            continue
        key = (r["gripper"], f"{r[f'{a}_outcome']}/{r[f'{a}_mode']}", f"{r[f'{b}_outcome']}/{r[f'{b}_mode']}")
        c[key] = c.get(key, 0) + 1
    return [{"gripper": g, a: x, b: y, "count": n} for (g, x, y), n in sorted(c.items(), key=lambda kv: -kv[1])]


def _fmt(x, nd=3):
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{nd}g}"
    return str(x)


def _grippers(summary):
    return [g for g in summary if g not in ("overall", "disagreements", "categories", "robust", "holdout")]


def _pct(x) -> str:
    """``k/n (p %)`` of an :func:`agreement` dict."""
    return f"{x['outcome_agree']}/{x['n']} ({100 * x['outcome_fraction']:.1f} %)"


def write_markdown(path: Path, meta: dict, summary: dict, element_check: dict | None,
                   characteristic: dict | None = None, step_check: dict | None = None,
                   full_step_check: dict | None = None) -> None:
    ov = summary["overall"]["agreement"]
    lines = ["# Fidelity agreement: reduced vs full impact model", "",
             f"{meta['machine']}; {meta['date']}; validation set: Latin hypercube n = {meta['n']} (seed "
             f"{meta['seed']}) over dv_zs in [{BOX_LO[0]}, {BOX_HI[0]}] m/s, dv_ys in [{BOX_LO[1]}, {BOX_HI[1]}] "
             f"m/s, phi_e in [{BOX_LO[2]}, {BOX_HI[2]}] deg, phi_s = {meta['phi_s_deg']} deg, static surface; "
             f"grippers {', '.join(meta['grippers'])}; full model: {meta['lip_elements'] or 'design-file'} ANCF "
             f"elements per lip side. Required (issue 3): >= {100 * REQUIRED_AGREEMENT:.0f} % identical outcomes.",
             f"Load average (1 min) at start / end: {meta['load_start']:.2f} / {meta['load_end']:.2f} on "
             f"{meta['cpus']} CPUs shared with other work (wall times include waiting for a CPU).", "",
             "## Outcome agreement", "",
             "| set | impacts | same outcome | Wilson 95 % | same outcome and mode |",
             "|---|---|---|---|---|"]
    for key in ["overall"] + _grippers(summary):
        a = summary[key]["agreement"]
        lo, hi = a["outcome_wilson95"]
        lines.append(f"| {key} | {a['n']} | {a['outcome_agree']} ({100 * a['outcome_fraction']:.1f} %) | "
                     f"{100 * lo:.1f}-{100 * hi:.1f} % | {a['mode_agree']} ({100 * a['mode_fraction']:.1f} %) |")
    verdict = "meets" if ov["outcome_fraction"] >= REQUIRED_AGREEMENT else "does NOT meet"
    lines += ["", f"Overall outcome agreement {100 * ov['outcome_fraction']:.1f} %: {verdict} the 97 % requirement.", ""]
    ho = summary.get("holdout")
    if ho:
        def cell(x):
            lo, hi = x["outcome_wilson95"]
            return f"{x['outcome_agree']}/{x['n']} ({100 * x['outcome_fraction']:.1f} %, Wilson {100 * lo:.1f}-{100 * hi:.1f} %)"

        gs = sorted(ho["all_sets_per_gripper"])
        lines += ["### Independent sets", "",
                  "Latin hypercubes over the same box with other seeds, reduced and full model at their production "
                  "settings (outcome only). The main set above has been used to trace disagreements while the models "
                  "were developed; these have not (unless the notes say otherwise).", "",
                  "| set | impacts | same outcome | " + " | ".join(gs) + " |", "|---|---|---|" + "---|" * len(gs)]
        main_pg = {g: summary[g]["agreement"] for g in gs if g in summary}
        lines.append(f"| main (seed {meta['seed']}) | {ov['n']} | {cell(ov)} | " + " | ".join(
            f"{main_pg[g]['outcome_agree']}/{main_pg[g]['n']}" for g in gs) + " |")
        for st in ho["sets"]:
            x = st["agreement"]
            lines.append(f"| seed {st['seed']} | {x['n']} | {cell(x)} | " + " | ".join(
                f"{st['per_gripper'][g]['outcome_agree']}/{st['per_gripper'][g]['n']}" for g in gs) + " |")
        io, al = ho["independent_only"], ho["all_sets"]
        lines.append(f"| independent sets together | {io['n']} | {cell(io)} | " + " | ".join(
            f"{ho['independent_per_gripper'][g]['outcome_agree']}/{ho['independent_per_gripper'][g]['n']}" for g in gs) + " |")
        lines.append(f"| all sets | {al['n']} | {cell(al)} | " + " | ".join(
            f"{ho['all_sets_per_gripper'][g]['outcome_agree']}/{ho['all_sets_per_gripper'][g]['n']}" for g in gs) + " |")
        v2 = "meets" if al["outcome_fraction"] >= REQUIRED_AGREEMENT else "does NOT meet"
        lines += ["", f"Over all sets: {100 * al['outcome_fraction']:.1f} %, {v2} the 97 % requirement; "
                      f"independent sets alone {100 * io['outcome_fraction']:.1f} %.", "",
                  "| set | gripper | # | dv_zs [m/s] | dv_ys [m/s] | phi_e [deg] | reduced | full |",
                  "|---|---|---|---|---|---|---|---|"]
        for st in ho["sets"]:
            for d in st["disagreements"]:
                lines.append(f"| seed {st['seed']} | {d['gripper']} | {d['index']} | {d['dv_zs']:.3f} | {d['dv_ys']:.3f} | "
                             f"{d['phi_e_deg']:.1f} | {d['reduced']} | {d['full']} |")
        lines.append("")
    for key in ["overall"] + _grippers(summary):
        cm = summary[key]["confusion"]
        lines += [f"### Confusion matrix, {key} (rows reduced, columns full)", "",
                  "| reduced \\ full | " + " | ".join(OUTCOMES) + " |", "|---|" + "---|" * len(OUTCOMES)]
        for o in OUTCOMES:
            lines.append(f"| {o} | " + " | ".join(str(cm[o][p]) for p in OUTCOMES) + " |")
        lines.append("")
    lines += ["## Metric differences (reduced - full, impacts with the same outcome)", "",
              "| set | metric | n | median abs | p90 abs | median signed |", "|---|---|---|---|---|---|"]
    units = {"peak_normal_force_N": ("relative", 100, "%"), "activation_time_s": ("ms", 1e3, "ms"),
             "seal_time_s": ("ms", 1e3, "ms"), "min_pressure_Pa": ("kPa", 1e-3, "kPa"),
             "slider_angle_max_deg": ("deg", 1, "deg")}
    for key in ["overall"] + _grippers(summary):
        for k, m in summary[key]["metrics"].items():
            _, sc, u = units[k]
            f = (lambda v: "-" if v is None else f"{sc * v:.3g} {u}")
            lines.append(f"| {key} | {k} | {m['n']} | {f(m['median_abs'])} | {f(m['p90_abs'])} | {f(m['median_signed'])} |")
    lines += ["", "## Wall time of one impact (model build included)", "",
              "| gripper | fidelity | median [s] | q1 [s] | q3 [s] | max [s] |", "|---|---|---|---|---|---|"]
    for g in _grippers(summary):
        for fid, w in summary[g]["wall_time_s"].items():
            lines.append(f"| {g} | {fid} | {_fmt(w['median'])} | {_fmt(w['q1'])} | {_fmt(w['q3'])} | {_fmt(w['max'])} |")
    lines += ["", "## Outcomes per fidelity", "", "| gripper | fidelity | " + " | ".join(OUTCOMES) + " |",
              "|---|---|" + "---|" * len(OUTCOMES)]
    for g in _grippers(summary):
        for fid, c in summary[g]["outcomes"].items():
            lines.append(f"| {g} | {fid} | " + " | ".join(str(c[o]) for o in OUTCOMES) + " |")
    lines += ["", "## Disagreement categories", "", "| gripper | reduced | full | impacts |", "|---|---|---|---|"]
    for c in summary.get("categories", []):
        lines.append(f"| {c['gripper']} | {c['reduced']} | {c['full']} | {c['count']} |")
    lines += ["", "## Disagreements", "",
              "| gripper | # | dv_zs [m/s] | dv_ys [m/s] | phi_e [deg] | reduced | full | cup (red / full) | "
              "slider max [deg] (red / full) | p_min [kPa] (red / full) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for d in summary["disagreements"]:
        lines.append(f"| {d['gripper']} | {d['index']} | {d['dv_zs']:.3f} | {d['dv_ys']:.3f} | {d['phi_e_deg']:.1f} | "
                     f"{d['reduced']} | {d['full']} | {d['reduced_cup']} / {d['full_cup']} | "
                     f"{_fmt(d['reduced_slider_angle_max_deg'])} / {_fmt(d['full_slider_angle_max_deg'])} | "
                     f"{_fmt(None if d['reduced_min_pressure_Pa'] is None else d['reduced_min_pressure_Pa'] / 1e3)} / "
                     f"{_fmt(None if d['full_min_pressure_Pa'] is None else d['full_min_pressure_Pa'] / 1e3)} |")
    if element_check:
        a = element_check["agreement"]
        lines += ["", f"## Element check: full model, {meta['lip_elements']} vs {element_check['elements']} elements per lip side",
                  "", f"{a['outcome_agree']}/{a['n']} identical outcomes, {a['mode_agree']}/{a['n']} identical "
                  "outcome and mode.", "", "| metric | n | median abs | p90 abs |", "|---|---|---|---|"]
        for k, m in element_check["metrics"].items():
            _, sc, u = units[k]
            f = (lambda v: "-" if v is None else f"{sc * v:.3g} {u}")
            lines.append(f"| {k} | {m['n']} | {f(m['median_abs'])} | {f(m['p90_abs'])} |")
        w = element_check["wall_time_s"]
        lines.append("")
        lines.append(f"Median wall time of the re-run impacts: {_fmt(w['coarse'])} s ({meta['lip_elements']} elements) vs "
                     f"{_fmt(w['fine'])} s ({element_check['elements']} elements).")
    robust = summary.get("robust")
    if robust:
        def pc(x):
            return f"{x['outcome_agree']}/{x['n']} ({100 * x['outcome_fraction']:.1f} %)" if x else "-"

        lines += ["", "## Agreement on refinement-robust points", "",
                  f"{robust['points']} of {robust['of']} points keep their outcome under both models' own refinement "
                  "(full: design-file elements; reduced: a quarter step). On them the reduced model reproduces the "
                  f"full model's outcome on {pc(robust['overall'])}; "
                  + "; ".join(f"{g}: {pc(robust[g])}" for g in _grippers(summary) if g in robust) + "."]
    if step_check:
        lines += ["", "## Step check: reduced model at its step h and at h/4", "",
                  "How far the outcome itself is converged in the step (a floor for any reduced-vs-full agreement):", "",
                  f"- reduced(h) vs reduced(h/4): {_pct(step_check['self'])} identical outcomes;",
                  f"- reduced(h/4) vs full: {_pct(step_check['fine_vs_full'])};",
                  f"- reduced(h) vs full on the same points: {_pct(step_check['coarse_vs_full'])}."]
    if full_step_check:
        fs = full_step_check

        lines += ["", "## Step check: full model at its step and at half of it", "",
                  "Whether refining both models brings them together:", "",
                  f"- full(h) vs full(h/2): {_pct(fs['self'])} identical outcomes;",
                  f"- reduced(h) vs full(h/2): {_pct(fs['reduced_vs_fine'])};"]
        if "reduced_fine_vs_fine" in fs:
            lines += [f"- reduced(h/4) vs full(h/2): {_pct(fs['reduced_fine_vs_fine'])}."]
    if characteristic:
        ch = characteristic
        lines += ["", "## Lip force-compression characteristic (aligned cup, both edges, static)", "",
                  f"Surface pushed past the lip edges by the depth (the lip's axial depth is {ch['lip_axial_depth_mm']:.2f} "
                  f"mm); full model: {ch['lip_elements']} ANCF elements per side.", "",
                  "| depth [mm] | " + " | ".join(f"{d:g}" for d in ch["depth_mm"]) + " |",
                  "|---|" + "---|" * len(ch["depth_mm"]),
                  "| reduced (PRB) [N] | " + " | ".join(f"{f:.3f}" for f in ch["reduced_N"]) + " |",
                  "| full (ANCF) [N] | " + " | ".join(f"{f:.3f}" for f in ch["full_N"]) + " |",
                  "| ratio reduced/full | " + " | ".join(f"{r / f:.2f}" if f > 0 else "-" for r, f in
                                                     zip(ch["reduced_N"], ch["full_N"])) + " |"]
    if meta.get("notes"):
        lines += ["", "## Notes", ""] + [f"- {x}" for x in meta["notes"]]
    path.write_text("\n".join(lines) + "\n")


def _stored_sets(src: Path):
    """``(meta, {seed: rows})`` of an earlier run's JSON: its main set and independent sets."""
    d = json.loads(Path(src).read_text())
    meta = d["meta"]
    sets = {meta["seed"]: d["rows"]}
    for st in d["summary"].get("holdout", {}).get("sets", []):
        sets[st["seed"]] = st["rows"]
    return meta, sets


def _row_id(gripper: str, index: int, tag: str, seed: int) -> str:
    """Point id ``gripper/index/tag-seedS`` of a stored row re-run by the tools below."""
    return f"{gripper}/{index:03d}/{tag}-seed{seed}"


def _row_task(meta: dict, seed: int, row: dict, fidelity: str, tag: str, overrides=None, model=None) -> dict:
    """Study-runner task re-running the stored ``row`` of set ``seed`` at ``fidelity`` (point id
    ``gripper/index/tag-seedS``); ``model``: another model design file (default ``geometry/model.toml``)."""
    extra = {"model": str(model)} if model else {}
    return {**extra, "point_id": _row_id(row["gripper"], row["index"], tag, seed), "simulator": SIMULATOR,
            "gripper": f"{row['gripper']}.toml", "phi_s": math.radians(meta["phi_s_deg"]), "surface_speed": 0.0,
            "dv_ys": row["dv_ys"], "dv_zs": row["dv_zs"], "phi_e": math.radians(row["phi_e_deg"]),
            "fidelity": fidelity, "overrides": overrides or None, "seed": 0}


def reduced_recheck(src: Path, workers: int | None = None, progress: bool = False, model=None) -> dict:
    """Reduced model (current code) against the stored full outcomes of an earlier run's JSON
    ``src`` (main rows and independent sets); see the module docstring. ``model``: a model design
    file for the reduced runs (a reduced-lip option or table switched in a copy of
    ``geometry/model.toml``)."""
    meta, sets = _stored_sets(src)
    tasks = [_row_task(meta, sd, r, "reduced", "reduced", model=model) for sd, rows in sets.items() for r in rows]
    res = run_tasks(tasks, workers, progress)
    out = {"source": str(src), "source_model_version": meta.get("model_version"), "sets": [],
           "reduced_model_file": str(model) if model else None}
    for sd, rows in sets.items():
        new = []
        for r in rows:
            x = res[_row_id(r["gripper"], r["index"], "reduced", sd)]
            out.setdefault("model_version", x.get("model_version"))
            new.append(dict(r, reduced_outcome=x["outcome"], reduced_mode=x["mode"],
                            stored_reduced_outcome=r["reduced_outcome"]))
        out["sets"].append({"seed": sd, "main": sd == meta["seed"], "agreement": agreement(new),
                            "changed": [r for r in new if r["reduced_outcome"] != r["stored_reduced_outcome"]],
                            "disagreements": [r for r in new if r["reduced_outcome"] != r["full_outcome"]]})
    ind = [st for st in out["sets"] if not st["main"]]
    out["independent"] = ({"n": sum(st["agreement"]["n"] for st in ind),
                           "outcome_agree": sum(st["agreement"]["outcome_agree"] for st in ind)} if ind else None)
    return out


def _full_half_step() -> float:
    """Half the full model's step [s] (``ModelSolver.full_step``)."""
    from cupmech.design import load_model_params

    return 0.5 * load_model_params().solver.full_step


def refine_disagreements(src: Path, workers: int | None = None, progress: bool = False) -> list:
    """Full model refined (design-file elements; half step) at each disagreement of ``src``."""
    meta, sets = _stored_sets(src)
    lip_el = meta.get("lip_elements") or 0
    variants = {"design_elements": {"model:lip.elements": 0},
                "half_step": {"model:solver.full_step_size": _full_half_step(), "model:lip.elements": lip_el}}
    tasks, dis = [], []
    for sd, rows in sets.items():
        for r in rows:
            if r["reduced_outcome"] == r["full_outcome"]:
                continue
            dis.append((sd, r))
            for tag, ov in variants.items():
                tasks.append(_row_task(meta, sd, r, "full", tag, {k: v for k, v in ov.items() if v}))
    res = run_tasks(tasks, workers, progress) if tasks else {}
    out = []
    for sd, r in dis:
        row = {"seed": sd, "gripper": r["gripper"], "index": r["index"], "dv_zs": r["dv_zs"], "dv_ys": r["dv_ys"],
               "phi_e_deg": r["phi_e_deg"], "reduced_outcome": r["reduced_outcome"], "full_outcome": r["full_outcome"]}
        for tag in variants:
            row[f"{tag}_outcome"] = res[_row_id(r["gripper"], r["index"], tag, sd)]["outcome"]
        row["reference_robust"] = all(row[f"{t}_outcome"] == r["full_outcome"] for t in variants)
        out.append(row)
    return out


def _read_log(log: Path) -> dict:
    """Finished records of an append-only JSON-lines log ``{point_id: record}`` (a torn last line,
    left by a killed run, is skipped)."""
    done = {}
    if log.is_file():
        for line in log.read_text().splitlines():
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            done[rec["point_id"]] = rec
    return done


def _run_logged(tasks, log: Path, done: dict, workers: int | None, progress: bool) -> None:
    """Run ``tasks`` not yet in ``done``, appending each finished record to ``log`` at once
    (flushed and fsynced) and to ``done``. The log is opened for each record, so a file put in
    its place meanwhile (a ``git stash``/``checkout`` of a committed log) gets the records, not
    the unlinked old one."""
    import os

    todo = [t for t in tasks if t["point_id"] not in done]
    if not todo:
        return
    log.parent.mkdir(parents=True, exist_ok=True)

    def append(rec):
        with open(log, "a") as fh:
            fh.write(json.dumps(rec, sort_keys=True, default=str) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        done[rec["point_id"]] = rec

    run_tasks(todo, workers, progress, on_record=append)


def _rerun_rows(srcs):
    """``(seed, row, reduced task, full task)`` for every stored row of the runs ``srcs``."""
    for src in srcs:
        meta, sets = _stored_sets(Path(src))
        ov = {"model:lip.elements": meta["lip_elements"]} if meta.get("lip_elements") else None
        for sd, rows in sets.items():
            for r in rows:
                yield (src, sd, r, _row_task(meta, sd, r, "reduced", "reduced"),
                       _row_task(meta, sd, r, "full", "full", ov))


def rerun_full(srcs, log: Path, workers: int | None = None, order_seed: int = 0, progress: bool = True,
               prioritise=()) -> dict:
    """Re-run both fidelities (current code and design files) at every stored row of the earlier
    runs ``srcs``, resumably; returns ``{point_id: record}`` of every finished point.

    Each finished impact is appended to the JSON-lines ``log`` at once, so an interrupted run
    loses at most the impacts in flight and a re-start runs only the rest; a log of another
    model version is refused. Order: all reduced impacts (cheap), then the full impacts of the
    rows where the reduced outcome differs from the stored full one, then the other full impacts
    in a fixed random order (``order_seed``), so a partial log samples the agreeing rows without
    bias. ``prioritise``: full point ids to run before all others (e.g. the rows where a reduced
    variant changes the outcome, ``--prioritise``); the random sample then counts the rest only.
    """
    from cupmech.simulate.impact import MODEL_VERSION

    done = _read_log(log)
    bad = {r.get("model_version") for r in done.values()} - {MODEL_VERSION}
    if bad:
        raise SystemExit(f"--log {log}: holds records of model version {sorted(bad)}, the model is now "
                         f"{MODEL_VERSION}; choose another --log")
    rows = list(_rerun_rows(srcs))
    if progress:
        print(f"{len(done)} of {2 * len(rows)} impacts already in {log}", file=sys.stderr, flush=True)
    _run_logged([red for *_, red, _ in rows], log, done, workers, progress)
    first, rest = _rerun_order(rows, done, order_seed)
    pri = set(prioritise)
    first = [t for t in first + rest if t["point_id"] in pri] + [t for t in first if t["point_id"] not in pri]
    rest = [t for t in rest if t["point_id"] not in pri]
    if progress:
        print(f"full model: {len(first)} rows first (prioritised, and where the reduced model disagrees with the "
              f"stored full outcome), then {len(rest)}", file=sys.stderr, flush=True)
    _run_logged(first + rest, log, done, workers, progress)
    return done


def _rerun_order(rows, done: dict, order_seed: int = 0):
    """Full tasks of ``rows`` (``_rerun_rows``): those whose re-run reduced outcome (in ``done``)
    differs from the stored full one, and the others in the fixed random order of the re-run."""
    import random

    first = [full for _, _, r, red, full in rows if done[red["point_id"]]["outcome"] != r["full_outcome"]]
    rest = [full for _, _, r, red, full in rows if done[red["point_id"]]["outcome"] == r["full_outcome"]]
    random.Random(order_seed).shuffle(rest)
    return first, rest


def rerun_summary(srcs, done: dict, order_seed: int = 0) -> dict:
    """Agreement of the re-run reduced outcomes with the re-run full ones, per source: the rows
    where the reduced outcome differs from the stored full one (re-run first), the agreeing rows
    re-run so far, and an estimate for all rows while the run is partial: the rows not yet re-run
    that agreed keep agreeing at the rate measured on the random sample (the agreeing rows in the
    finished prefix of the re-run's random order, so prioritised rows do not bias it); plus the
    full outcomes the re-run changed."""
    rows = list(_rerun_rows(srcs))
    if not all(red["point_id"] in done for *_, red, _ in rows):
        raise SystemExit("--rerun-full: the log lacks reduced rows; run without --summary-only first")
    _, rest = _rerun_order(rows, done, order_seed)
    k = next((i for i, t in enumerate(rest) if t["point_id"] not in done), len(rest))
    sample = {t["point_id"] for t in rest[:k]}
    out = {"sources": [], "changed": [], "sample": len(sample), "sample_flips": 0, "classes": {}}
    by_src: dict = {}
    for src, sd, r, red, full in rows:
        st = by_src.get(src)
        if st is None:
            st = by_src[src] = {"source": str(src), "n": 0, "finished": 0, "dis_n": 0, "dis_done": 0,
                                "dis_now_agree": 0, "agree_done": 0, "agree_now_disagree": 0}
            out["sources"].append(st)
        r = dict(r, reduced_outcome=done[red["point_id"]]["outcome"])
        st["n"] += 1
        stored_dis = r["reduced_outcome"] != r["full_outcome"]
        st["dis_n"] += stored_dis
        rec = done.get(full["point_id"])
        if rec is None:
            continue
        st["finished"] += 1
        now_agree = rec["outcome"] == r["reduced_outcome"]
        if not now_agree:
            red_rec = done[red["point_id"]]
            cls = (f"{r['gripper']}: full {rec['outcome']}/{rec['mode']}, "
                   f"reduced {red_rec['outcome']}/{red_rec['mode']}")
            out["classes"][cls] = out["classes"].get(cls, 0) + 1
        if stored_dis:
            st["dis_done"] += 1
            st["dis_now_agree"] += now_agree
        else:
            st["agree_done"] += 1
            st["agree_now_disagree"] += not now_agree
            out["sample_flips"] += (not now_agree) and full["point_id"] in sample
        if rec["outcome"] != r["full_outcome"]:
            out["changed"].append({"source": str(src), "seed": sd, "gripper": r["gripper"], "index": r["index"],
                                   "dv_zs": r["dv_zs"], "dv_ys": r["dv_ys"], "phi_e_deg": r["phi_e_deg"],
                                   "reduced": r["reduced_outcome"], "full_stored": r["full_outcome"],
                                   "full_now": rec["outcome"], "full_now_mode": rec["mode"]})
    rate = out["sample_flips"] / out["sample"] if out["sample"] else None
    out["flip_rate"] = rate
    for st in out["sources"]:
        agree_left = (st["n"] - st["dis_n"]) - st["agree_done"]
        known = st["dis_now_agree"] + st["agree_done"] - st["agree_now_disagree"]
        st["estimate"] = known + agree_left * (1.0 - rate) if rate is not None else None
    return out


def _print_rerun(rs: dict) -> None:
    keys = ("n", "finished", "dis_n", "dis_done", "dis_now_agree", "agree_done", "agree_now_disagree")
    tot = {k: sum(s[k] for s in rs["sources"]) for k in keys}
    tot["estimate"] = None if rs["flip_rate"] is None else sum(s["estimate"] for s in rs["sources"])
    for s in rs["sources"] + ([dict(tot, source="all")] if len(rs["sources"]) > 1 else []):
        stored = s["n"] - s["dis_n"]
        line = (f"{s['source']}: {s['finished']}/{s['n']} re-run; stored agreement {stored}/{s['n']}; "
                f"stored disagreements now agreeing {s['dis_now_agree']}/{s['dis_done']} (of {s['dis_n']}); "
                f"stored agreements now disagreeing {s['agree_now_disagree']}/{s['agree_done']}")
        if s["estimate"] is not None:
            line += f"; estimated agreement {s['estimate']:.0f}/{s['n']} = {100 * s['estimate'] / s['n']:.1f} %"
        print(line)
    if rs["flip_rate"] is not None:
        print(f"random sample: {rs['sample_flips']} of {rs['sample']} agreeing rows flipped "
              f"(rate {100 * rs['flip_rate']:.2f} %, Wilson 95 % "
              f"{100 * wilson(rs['sample_flips'], rs['sample'])[0]:.2f}-"
              f"{100 * wilson(rs['sample_flips'], rs['sample'])[1]:.2f} %)")
    if rs["classes"]:
        print("disagreements with a re-run full outcome, by class:")
        for cls, n in sorted(rs["classes"].items(), key=lambda kv: -kv[1]):
            print(f"  {n:4d}  {cls}")
    for c in rs["changed"]:
        print(f"  changed {Path(c['source']).stem} seed {c['seed']} {c['gripper']} #{c['index']} "
              f"(dv_zs {c['dv_zs']:.2f}, dv_ys {c['dv_ys']:.2f}, phi_e {c['phi_e_deg']:.0f}): full {c['full_stored']} -> "
              f"{c['full_now']}/{c['full_now_mode']}, reduced {c['reduced']}")


def variant_against_rerun(srcs, done: dict, model, workers: int | None = None, progress: bool = False) -> dict:
    """The reduced model with the model design file ``model`` (a reduced-lip option switched in a
    copy of ``geometry/model.toml``) at every stored row of ``srcs``, against the best full
    reference there is: the re-run full outcome where the log ``done`` has it, else the stored
    one (the re-run changes few agreeing rows' full outcomes, see ``rerun_summary``). Returns the
    agreement of the default reduced model (the log's re-run) and of the variant, overall and
    over the rows whose full outcome was re-run, and the rows where the two differ."""
    rows = list(_rerun_rows(srcs))
    tasks = [dict(red, model=str(model), point_id=red["point_id"].replace("/reduced-", "/variant-"))
             for *_, red, _ in rows]
    res = run_tasks(tasks, workers, progress)
    out = {"model": str(model), "n": 0, "rerun_n": 0, "default": 0, "variant": 0, "rerun_default": 0,
           "rerun_variant": 0, "sources": {}, "changed": []}
    for (src, sd, r, red, full), t in zip(rows, tasks):
        rec = done.get(full["point_id"])
        ref = rec["outcome"] if rec else r["full_outcome"]
        dflt = done[red["point_id"]]["outcome"] if red["point_id"] in done else r["reduced_outcome"]
        var = res[t["point_id"]]["outcome"]
        out["n"] += 1
        out["default"] += dflt == ref
        out["variant"] += var == ref
        st = out["sources"].setdefault(str(src), {"n": 0, "default": 0, "variant": 0})
        st["n"] += 1
        st["default"] += dflt == ref
        st["variant"] += var == ref
        if rec:
            out["rerun_n"] += 1
            out["rerun_default"] += dflt == ref
            out["rerun_variant"] += var == ref
        if var != dflt:
            out["changed"].append({"source": str(src), "seed": sd, "gripper": r["gripper"], "index": r["index"],
                                   "dv_zs": r["dv_zs"], "dv_ys": r["dv_ys"], "phi_e_deg": r["phi_e_deg"],
                                   "full": ref, "full_rerun": bool(rec), "default": dflt, "variant": var,
                                   "variant_mode": res[t["point_id"]]["mode"]})
    return out


def _print_variant(v: dict) -> None:
    print(f"reduced variant {v['model']} against the best full reference (re-run where logged, else stored):")
    print(f"  all {v['n']} rows: default {v['default']} ({100 * v['default'] / v['n']:.1f} %), "
          f"variant {v['variant']} ({100 * v['variant'] / v['n']:.1f} %)")
    if v["rerun_n"]:
        print(f"  the {v['rerun_n']} rows with a re-run full outcome: default {v['rerun_default']}, "
              f"variant {v['rerun_variant']}")
    for src, st in v["sources"].items():
        print(f"  {Path(src).stem}: default {st['default']}/{st['n']}, variant {st['variant']}/{st['n']}")
    gain = sum(c["variant"] == c["full"] for c in v["changed"])
    loss = sum(c["default"] == c["full"] for c in v["changed"])
    print(f"  {len(v['changed'])} outcomes changed: {gain} to the full outcome, {loss} away from it")


def _print_recheck(rc: dict) -> None:
    print(f"stored full rows: {rc['source']} ({rc['source_model_version']}); reduced now: {rc['model_version']}")
    for st in rc["sets"]:
        a = st["agreement"]
        print(f"seed {st['seed']}{' (main)' if st['main'] else ''}: {_pct(a)}, {len(st['changed'])} reduced outcomes "
              "changed")
    if rc["independent"]:
        i = rc["independent"]
        lo, hi = wilson(i["outcome_agree"], i["n"])
        print(f"independent sets: {i['outcome_agree']}/{i['n']} = {100 * i['outcome_agree'] / i['n']:.1f} % "
              f"(Wilson 95 % {100 * lo:.1f}-{100 * hi:.1f} %)")
    for st in rc["sets"]:
        for r in st["changed"]:
            print(f"  changed seed {st['seed']} {r['gripper']} #{r['index']}: {r['stored_reduced_outcome']} -> "
                  f"{r['reduced_outcome']}/{r['reduced_mode']} (full {r['full_outcome']})")


def _load():
    try:
        import os

        return os.getloadavg()[0]
    except (AttributeError, OSError):  # pragma: no cover
        return float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=64, help="impacts per gripper")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--grippers", nargs="+", default=list(GRIPPERS))
    ap.add_argument("--phi-s", type=float, default=70.0, help="surface inclination [deg]")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--lip-elements", type=int, default=4, help="ANCF elements per lip side of the full model (0: design file)")
    ap.add_argument("--element-check", type=int, default=0, metavar="K",
                    help="re-run the first K points per gripper with the design file's element count")
    ap.add_argument("--step-check", type=int, default=0, metavar="K",
                    help="re-run the first K points per gripper with the reduced model at a quarter of its step")
    ap.add_argument("--full-step-check", type=int, default=0, metavar="K",
                    help="re-run the first K points per gripper with the full model at half its step")
    ap.add_argument("--holdout-seeds", type=int, nargs="*", default=[], metavar="S",
                    help="also run independent Latin hypercubes with these seeds (outcome agreement only)")
    ap.add_argument("--holdout-n", type=int, default=64, help="impacts per gripper of each independent set")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "fidelity"))
    ap.add_argument("--note", action="append", default=[], help="free-text note for the report (repeatable)")
    ap.add_argument("--no-characteristic", action="store_true", help="skip the static lip force-compression comparison")
    ap.add_argument("--render", metavar="JSON", default=None,
                    help="only re-write the markdown report of an earlier run's JSON (next to it)")
    ap.add_argument("--reduced-against", metavar="JSON", default=None,
                    help="only re-run the reduced model against the stored full outcomes of an earlier run's JSON")
    ap.add_argument("--model", metavar="TOML", default=None,
                    help="with --reduced-against, or --rerun-full --summary-only: model design file for the reduced runs "
                         "(default geometry/model.toml)")
    ap.add_argument("--refine-disagreements", metavar="JSON", default=None,
                    help="only re-run the full model, refined, at the disagreements of an earlier run's JSON")
    ap.add_argument("--rerun-full", metavar="JSON", nargs="+", default=None,
                    help="only re-run the full model at every row of earlier runs' JSONs, resumably (--log)")
    ap.add_argument("--log", metavar="JSONL", default=None,
                    help="with --rerun-full: append-only log of finished impacts (resumes from it)")
    ap.add_argument("--prioritise", metavar="JSON", nargs="*", default=[],
                    help="with --rerun-full: run the full model first at the rows a --model variant output changed")
    ap.add_argument("--summary-only", action="store_true", help="with --rerun-full: only summarise the --log")
    a = ap.parse_args(argv)
    import os

    if a.rerun_full:
        missing = [s for s in a.rerun_full if not Path(s).is_file()]
        if missing or not a.log:
            print(f"--rerun-full: no such file {missing[0]}" if missing else "--rerun-full: needs --log JSONL",
                  file=sys.stderr)
            return 2
        if a.model and not (a.summary_only and Path(a.model).is_file()):
            print(f"--rerun-full --model: needs --summary-only and an existing file, got {a.model}", file=sys.stderr)
            return 2
        pri = []
        for pf in a.prioritise:
            pri += [_row_id(c["gripper"], c["index"], "full", c["seed"])
                    for c in json.loads(Path(pf).read_text())["changed"]]
        done = (_read_log(Path(a.log)) if a.summary_only
                else rerun_full(a.rerun_full, Path(a.log), a.workers, prioritise=pri))
        _print_rerun(rerun_summary(a.rerun_full, done))
        if a.model:
            v = variant_against_rerun(a.rerun_full, done, a.model, a.workers)
            _print_variant(v)
            if a.out != ap.get_default("out"):
                Path(a.out).with_suffix(".json").write_text(json.dumps(v, indent=1, default=str))
                print(f"wrote {Path(a.out).with_suffix('.json')}")
        return 0

    if a.refine_disagreements:
        src = Path(a.refine_disagreements)
        if not src.is_file():
            print(f"--refine-disagreements: no such file {src}", file=sys.stderr)
            return 2
        rows = refine_disagreements(src, a.workers, progress=True)
        for r in rows:
            print(f"seed {r['seed']} {r['gripper']} #{r['index']}: reduced {r['reduced_outcome']}, full "
                  f"{r['full_outcome']}; design elements {r['design_elements_outcome']}, half step "
                  f"{r['half_step_outcome']} -> {'reduced-model error' if r['reference_robust'] else 'reference noise'}")
        n_rob = sum(r["reference_robust"] for r in rows)
        print(f"{n_rob}/{len(rows)} disagreements have a refinement-robust full outcome")
        if a.out != ap.get_default("out"):
            Path(a.out).with_suffix(".json").write_text(json.dumps({"source": str(src), "rows": rows}, indent=1))
            print(f"wrote {Path(a.out).with_suffix('.json')}")
        return 0

    if a.reduced_against:
        src = Path(a.reduced_against)
        if not src.is_file():
            print(f"--reduced-against: no such file {src}", file=sys.stderr)
            return 2
        if a.model and not Path(a.model).is_file():
            print(f"--model: no such file {a.model}", file=sys.stderr)
            return 2
        rc = reduced_recheck(src, a.workers, model=a.model)
        _print_recheck(rc)
        if a.out != ap.get_default("out"):
            Path(a.out).with_suffix(".json").write_text(json.dumps(rc, indent=1, default=str))
            print(f"wrote {Path(a.out).with_suffix('.json')}")
        return 0

    if a.render:
        src = Path(a.render)
        d = json.loads(src.read_text())
        d["summary"]["robust"] = robust_agreement(d["rows"], d.get("element_check"), d.get("step_check"))
        src.write_text(json.dumps(d, indent=1, default=str))
        write_markdown(src.with_suffix(".md"), d["meta"], d["summary"], d.get("element_check"),
                       d.get("lip_characteristic"), d.get("step_check"), d.get("full_step_check"))
        print(f"wrote {src.with_suffix('.md')}")
        return 0

    pts = validation_set(a.n, a.seed)
    tasks = make_tasks(pts, a.grippers, phi_s_deg=a.phi_s, lip_elements=a.lip_elements)
    check_tasks = []
    if a.element_check:
        check_tasks = make_tasks(pts[:a.element_check], a.grippers, phi_s_deg=a.phi_s, lip_elements=0,
                                 fidelities=("full",), tag="-design-elements")
    step_tasks = []
    if a.step_check:
        from cupmech.design import load_model_params

        h_fine = 0.25 * load_model_params().solver.reduced_step_size
        step_tasks = make_tasks(pts[:a.step_check], a.grippers, phi_s_deg=a.phi_s, fidelities=("reduced",),
                                tag="-quarter-step")
        for t in step_tasks:
            t["overrides"] = {"model:solver.reduced_step_size": h_fine}
    fstep_tasks = []
    if a.full_step_check:
        h_half = _full_half_step()
        fstep_tasks = make_tasks(pts[:a.full_step_check], a.grippers, phi_s_deg=a.phi_s, lip_elements=a.lip_elements,
                                 fidelities=("full",), tag="-half-step")
        for t in fstep_tasks:
            t["overrides"] = dict(t["overrides"] or {}, **{"model:solver.full_step_size": h_half})
    hold_tasks = {}
    for sd in a.holdout_seeds:
        if sd == a.seed:
            ap.error(f"--holdout-seeds: {sd} is the main set's seed")
        hold_tasks[sd] = make_tasks(validation_set(a.holdout_n, sd), a.grippers, phi_s_deg=a.phi_s,
                                    lip_elements=a.lip_elements, tag=f"-seed{sd}")
    load0 = _load()
    t0 = time.perf_counter()
    results = run_tasks(tasks + check_tasks + step_tasks + fstep_tasks + [t for v in hold_tasks.values() for t in v],
                        a.workers)
    wall = time.perf_counter() - t0
    rows = pair_rows(tasks, results)
    summary = summarise(rows)
    summary["categories"] = categories(rows)
    characteristic = None if a.no_characteristic else lip_characteristic(lip_elements=a.lip_elements or 4)
    element_check = None
    if check_tasks:
        from cupmech.design import load_model_params

        crow = refinement_rows(rows, check_tasks, results, "full")
        element_check = {"elements": int(load_model_params().lip.elements),
                         "agreement": agreement(crow, "coarse", "fine"),
                         "metrics": metric_differences(crow, "coarse", "fine", only_agreeing=True),
                         "wall_time_s": {"coarse": _quantile([c["coarse_wall_time_s"] for c in crow], 0.5),
                                         "fine": _quantile([c["fine_wall_time_s"] for c in crow], 0.5)},
                         "rows": crow}
    step_check = None
    if step_tasks:
        srow = refinement_rows(rows, step_tasks, results, "reduced", keep_full=True)
        step_check = {"step_ratio": 0.25, "self": agreement(srow, "coarse", "fine"),
                      "fine_vs_full": agreement(srow, "fine", "full"),
                      "coarse_vs_full": agreement(srow, "coarse", "full"), "rows": srow}
    full_step_check = None
    if fstep_tasks:
        frow = refinement_rows(rows, fstep_tasks, results, "full")
        by_key = {(r["gripper"], r["index"]): r for r in rows}
        sc_key = {(r["gripper"], r["index"]): r for r in (step_check or {}).get("rows", [])}
        for r in frow:
            key = (r["gripper"], r["index"])
            r["reduced_outcome"], r["reduced_mode"] = by_key[key]["reduced_outcome"], by_key[key]["reduced_mode"]
            if key in sc_key:
                r["reduced_fine_outcome"] = sc_key[key]["fine_outcome"]
                r["reduced_fine_mode"] = sc_key[key]["fine_mode"]
        full_step_check = {"step_ratio": 0.5, "self": agreement(frow, "coarse", "fine"),
                           "reduced_vs_fine": agreement(frow, "reduced", "fine"), "rows": frow}
        both = [r for r in frow if "reduced_fine_outcome" in r]
        if both:
            full_step_check["reduced_fine_vs_fine"] = agreement(both, "reduced_fine", "fine")
    summary["robust"] = robust_agreement(rows, element_check, step_check)
    if hold_tasks:
        sets = []
        every = list(rows)
        for sd, ts in hold_tasks.items():
            hr = pair_rows(ts, results)
            every += hr
            hs = summarise(hr)
            sets.append({"seed": sd, "n": a.holdout_n, "agreement": hs["overall"]["agreement"],
                         "per_gripper": {g: hs[g]["agreement"] for g in _grippers(hs)},
                         "disagreements": hs["disagreements"], "rows": hr})
        summary["holdout"] = {"sets": sets, "all_sets": agreement(every),
                              "all_sets_per_gripper": {g: agreement([r for r in every if r["gripper"] == g])
                                                       for g in sorted({r["gripper"] for r in every})},
                              "independent_only": agreement([r for st in sets for r in st["rows"]]),
                              "independent_per_gripper": {
                                  g: agreement([r for st in sets for r in st["rows"] if r["gripper"] == g])
                                  for g in sorted({r["gripper"] for r in every})}}
    meta = {"n": a.n, "seed": a.seed, "grippers": [Path(g).stem for g in a.grippers], "phi_s_deg": a.phi_s,
            "lip_elements": a.lip_elements, "workers": a.workers, "total_wall_s": wall,
            "machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}",
            "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(), "load_start": load0, "load_end": _load(),
            "model_version": next(iter(results.values())).get("model_version"), "notes": a.note}
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"meta": meta, "summary": summary, "element_check": element_check,
                                                    "step_check": step_check, "full_step_check": full_step_check,
                                                    "lip_characteristic": characteristic,
                                                    "rows": rows}, indent=1, default=str))
    write_markdown(out.with_suffix(".md"), meta, summary, element_check, characteristic, step_check, full_step_check)
    ov = summary["overall"]["agreement"]
    if "holdout" in summary:
        al = summary["holdout"]["all_sets"]
        print(f"all sets (main + independent seeds {', '.join(str(x['seed']) for x in summary['holdout']['sets'])}): "
              f"{al['outcome_agree']}/{al['n']} = {100 * al['outcome_fraction']:.1f} %")
    print(f"outcome agreement: {ov['outcome_agree']}/{ov['n']} = {100 * ov['outcome_fraction']:.1f} % "
          f"(Wilson 95 % {100 * ov['outcome_wilson95'][0]:.1f}-{100 * ov['outcome_wilson95'][1]:.1f} %); "
          f"outcome+mode {100 * ov['mode_fraction']:.1f} %")
    for g in meta["grippers"]:
        w = summary[g]["wall_time_s"]
        print(f"{g}: agreement {100 * summary[g]['agreement']['outcome_fraction']:.1f} %, median wall "
              f"reduced {w['reduced']['median']:.3f} s, full {w['full']['median']:.2f} s")
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.md')} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
