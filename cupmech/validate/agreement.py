"""Agreement of the reduced and the full (ANCF-lip) impact model on a validation set.

Validation set
    A fixed-seed Latin hypercube (:func:`cupmech.validate.points.validation_set`, one point per
    stratum in every dimension) of ``n`` impacts over ``dv_zs in [-1.6, 0] m/s``, ``dv_ys in
    [-1.5, 1.5] m/s``, ``phi_e in [-40, 40] deg`` at ``phi_s = 70 deg`` on a static surface, the
    same points for each gripper (MD-Gripper and Conv-Cups by default). The box contains the
    paper's velocity maps and attitude windows and reaches well outside them, so every outcome
    occurs.

Runs
    Every impact is simulated with ``fidelity="reduced"`` and ``fidelity="full"`` by
    :func:`cupmech.simulate.simulate_impact` in a process pool. ``lip_elements`` sets the full
    model's ANCF elements per lip side (``model.lip.elements`` override; 0 keeps the design
    file's value). Optional checks re-run the first ``K`` points of each gripper refined: the
    full model at the design file's element count (``element_check``), the reduced model at a
    quarter of its step (``step_check``), the full model at half its step (``full_step_check``).
    Independent sets (``holdout_seeds``) are other Latin hypercubes over the same box.

Result (:class:`AgreementRun`, written as ``OUT.json`` and ``OUT.md``)
    Outcome agreement (outcome, and outcome + mode) with a Wilson 95 % interval, confusion
    matrices (rows reduced, columns full) overall and per gripper, the disagreeing cases and
    their categories, the static force-compression curve of both lip models, the differences of
    the metrics on the impacts where both fidelities have them (peak normal force relative;
    activation and seal time after contact, minimum chamber pressure and maximum slider angle
    absolute) and the median wall times of both fidelities. The reduced model is required to
    give >= 97 % identical outcomes.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

from cupmech.errors import CupmechInputError
from cupmech.validate._result import Result, stem_paths, table, write_json, write_text
from cupmech.validate.points import (
    GRIPPERS, SIMULATOR, full_half_step, load_average, make_tasks, run_resumable, validation_set,
)
from cupmech.validate.stats import (
    METRICS, agreement, categories, metric_differences, quantile, refinement_rows, robust_agreement, summarise,
    summary_grippers,
)

__all__ = ["AgreementRun", "run_agreement", "rerender", "lip_characteristic", "pair_rows"]


@dataclass(frozen=True)
class AgreementRun(Result):
    """A reduced/full agreement run: the blocks of its JSON file.

    Attributes
    ----------
    meta : dict
        Settings, machine, date, load average, total wall time [s], model version, notes.
    summary : dict
        :func:`cupmech.validate.stats.summarise` of the main set, plus ``categories``,
        ``robust`` and ``holdout`` (independent sets) where run.
    element_check, step_check, full_step_check : dict or None
        The refinement checks (agreement of the run's and the refined outcomes, their rows).
    lip_characteristic : dict or None
        :func:`lip_characteristic`.
    rows : list of dict
        One row per (gripper, point) with both fidelities' outcome, mode and metrics.
    """

    meta: dict
    summary: dict
    element_check: dict | None
    step_check: dict | None
    full_step_check: dict | None
    lip_characteristic: dict | None
    rows: list

    @classmethod
    def from_json(cls, path) -> "AgreementRun":
        """Read a stored run (``OUT.json``)."""
        d = json.loads(Path(path).read_text())
        return cls(meta=d["meta"], summary=d["summary"], element_check=d.get("element_check"),
                   step_check=d.get("step_check"), full_step_check=d.get("full_step_check"),
                   lip_characteristic=d.get("lip_characteristic"), rows=d["rows"])

    def to_pandas(self):
        """The main set's rows, one per (gripper, point)."""
        return table(self.rows)

    def markdown(self) -> str:
        """The markdown report."""
        from cupmech.validate.agreement_report import agreement_markdown

        return agreement_markdown(self.meta, self.summary, self.element_check, self.lip_characteristic,
                                  self.step_check, self.full_step_check)

    def write(self, out) -> tuple[Path, Path]:
        """Write ``OUT.json`` and ``OUT.md`` (each atomically)."""
        js, md = stem_paths(out)
        write_json(js, self.to_dict(), default=str)
        write_text(md, self.markdown())
        return js, md

    def text(self) -> str:
        s, meta = self.summary, self.meta
        ov = s["overall"]["agreement"]
        lines = []
        if "holdout" in s:
            al = s["holdout"]["all_sets"]
            lines.append(f"all sets (main + independent seeds {', '.join(str(x['seed']) for x in s['holdout']['sets'])}): "
                         f"{al['outcome_agree']}/{al['n']} = {100 * al['outcome_fraction']:.1f} %")
        lines.append(f"outcome agreement: {ov['outcome_agree']}/{ov['n']} = {100 * ov['outcome_fraction']:.1f} % "
                     f"(Wilson 95 % {100 * ov['outcome_wilson95'][0]:.1f}-{100 * ov['outcome_wilson95'][1]:.1f} %); "
                     f"outcome+mode {100 * ov['mode_fraction']:.1f} %")
        for g in meta["grippers"]:
            w = s[g]["wall_time_s"]
            lines.append(f"{g}: agreement {100 * s[g]['agreement']['outcome_fraction']:.1f} %, median wall "
                         f"reduced {w['reduced']['median']:.3f} s, full {w['full']['median']:.2f} s")
        return "\n".join(lines)


def pair_rows(tasks, results, tag: str = "") -> list:
    """One row per (gripper, point) with both fidelities' outcome, mode and metrics, in key order."""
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


def lip_characteristic(depths_mm=(0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0), lip_elements: int = 4) -> dict:
    """Static compression force [N] of an aligned SS-Cup's two lip edges against the depth [mm].

    The depth is how far the surface is pushed past the lip edge: the reduced model's
    pseudo-rigid lips (:func:`cupmech.model.cup.lip_normal_force`, two edges) and the full
    model's ANCF lips (both sides, active-set contact as in the impact, the surface pushed at
    0.02 m/s).
    """
    from cupmech.design import load_cup, load_model_params, load_surface
    from cupmech.model import _exu
    from cupmech.model.cup import cup_constants, lip_normal_force
    from cupmech.model.lip import lip_section
    from cupmech.model.lip_contact import Plane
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


def _check_tasks(pts, grippers, phi_s_deg, lip_elements, element_check, step_check, full_step_check,
                 simulator) -> dict:
    """Tasks of the refinement checks: ``{"element": ..., "step": ..., "full_step": ...}``."""
    kw = dict(phi_s_deg=phi_s_deg, simulator=simulator)
    out = {"element": [], "step": [], "full_step": []}
    if element_check:
        out["element"] = make_tasks(pts[:element_check], grippers, lip_elements=0, fidelities=("full",),
                                    tag="-design-elements", **kw)
    if step_check:
        from cupmech.design import load_model_params

        h_fine = 0.25 * load_model_params().solver.reduced_step_size
        out["step"] = make_tasks(pts[:step_check], grippers, fidelities=("reduced",), tag="-quarter-step", **kw)
        for t in out["step"]:
            t["overrides"] = {"model:solver.reduced_step_size": h_fine}
    if full_step_check:
        h_half = full_half_step()
        out["full_step"] = make_tasks(pts[:full_step_check], grippers, lip_elements=lip_elements,
                                      fidelities=("full",), tag="-half-step", **kw)
        for t in out["full_step"]:
            t["overrides"] = dict(t["overrides"] or {}, **{"model:solver.full_step_size": h_half})
    return out


def _element_check(rows, tasks, results) -> dict | None:
    """The full model at the design file's element count against the run's on the same points."""
    if not tasks:
        return None
    from cupmech.design import load_model_params

    crow = refinement_rows(rows, tasks, results, "full")
    return {"elements": int(load_model_params().lip.elements),
            "agreement": agreement(crow, "coarse", "fine"),
            "metrics": metric_differences(crow, "coarse", "fine", only_agreeing=True),
            "wall_time_s": {"coarse": quantile([c["coarse_wall_time_s"] for c in crow], 0.5),
                            "fine": quantile([c["fine_wall_time_s"] for c in crow], 0.5)},
            "rows": crow}


def _step_check(rows, tasks, results) -> dict | None:
    """The reduced model at a quarter step against itself and the full model."""
    if not tasks:
        return None
    srow = refinement_rows(rows, tasks, results, "reduced", keep_full=True)
    return {"step_ratio": 0.25, "self": agreement(srow, "coarse", "fine"),
            "fine_vs_full": agreement(srow, "fine", "full"),
            "coarse_vs_full": agreement(srow, "coarse", "full"), "rows": srow}


def _full_step_check(rows, tasks, results, step_check) -> dict | None:
    """The full model at half its step against itself and both reduced steps."""
    if not tasks:
        return None
    frow = refinement_rows(rows, tasks, results, "full")
    by_key = {(r["gripper"], r["index"]): r for r in rows}
    sc_key = {(r["gripper"], r["index"]): r for r in (step_check or {}).get("rows", [])}
    for r in frow:
        key = (r["gripper"], r["index"])
        r["reduced_outcome"], r["reduced_mode"] = by_key[key]["reduced_outcome"], by_key[key]["reduced_mode"]
        if key in sc_key:
            r["reduced_fine_outcome"] = sc_key[key]["fine_outcome"]
            r["reduced_fine_mode"] = sc_key[key]["fine_mode"]
    out = {"step_ratio": 0.5, "self": agreement(frow, "coarse", "fine"),
           "reduced_vs_fine": agreement(frow, "reduced", "fine"), "rows": frow}
    both = [r for r in frow if "reduced_fine_outcome" in r]
    if both:
        out["reduced_fine_vs_fine"] = agreement(both, "reduced_fine", "fine")
    return out


def _per_gripper(rows, grippers) -> dict:
    return {g: agreement([r for r in rows if r["gripper"] == g]) for g in grippers}


def _holdout(rows, hold_tasks: dict, results, holdout_n: int) -> dict | None:
    """Outcome agreement of the independent sets, alone and with the main set."""
    if not hold_tasks:
        return None
    sets, every = [], list(rows)
    for sd, ts in hold_tasks.items():
        hr = pair_rows(ts, results)
        every += hr
        hs = summarise(hr)
        sets.append({"seed": sd, "n": holdout_n, "agreement": hs["overall"]["agreement"],
                     "per_gripper": {g: hs[g]["agreement"] for g in summary_grippers(hs)},
                     "disagreements": hs["disagreements"], "rows": hr})
    gs = sorted({r["gripper"] for r in every})
    independent = [r for st in sets for r in st["rows"]]
    return {"sets": sets, "all_sets": agreement(every), "all_sets_per_gripper": _per_gripper(every, gs),
            "independent_only": agreement(independent),
            "independent_per_gripper": _per_gripper(independent, gs)}


def run_agreement(n: int = 64, seed: int = 3, grippers=GRIPPERS, *, phi_s_deg: float = 70.0,
                  workers: int | None = None, lip_elements: int = 4, element_check: int = 0, step_check: int = 0,
                  full_step_check: int = 0, holdout_seeds=(), holdout_n: int = 64, characteristic: bool = True,
                  notes=(), simulator: str = SIMULATOR, progress: bool = True, log=None) -> AgreementRun:
    """Run the reduced and the full model on a validation set (see the module docstring).

    Parameters
    ----------
    n, seed : int
        Impacts per gripper and seed of the main set.
    grippers : sequence of str
        Gripper design files.
    phi_s_deg : float
        Surface inclination [deg].
    workers : int or None
        Worker processes (None: one per core).
    lip_elements : int
        ANCF elements per lip side of the full model (0: design file).
    element_check, step_check, full_step_check : int
        Re-run the first K points per gripper refined (0: no check).
    holdout_seeds : sequence of int
        Seeds of independent sets of ``holdout_n`` impacts per gripper (outcome agreement only).
    characteristic : bool
        Compare the static lip force-compression curves (:func:`lip_characteristic`).
    notes : sequence of str
        Free-text notes of the report.
    simulator : str
        Simulator ``"module:function"``.
    progress : bool
        One line per finished impact on stderr.
    log : path-like, optional
        Resume log (:func:`cupmech.validate.points.run_resumable`): an interrupted run with the
        same settings resumes from it.
    """
    if seed in set(holdout_seeds):
        raise CupmechInputError(f"--holdout-seeds: {seed} is the main set's seed")
    pts = validation_set(n, seed)
    kw = dict(phi_s_deg=phi_s_deg, simulator=simulator)
    tasks = make_tasks(pts, grippers, lip_elements=lip_elements, **kw)
    checks = _check_tasks(pts, grippers, phi_s_deg, lip_elements, element_check, step_check, full_step_check,
                          simulator)
    hold_tasks = {sd: make_tasks(validation_set(holdout_n, sd), grippers, lip_elements=lip_elements,
                                 tag=f"-seed{sd}", **kw) for sd in holdout_seeds}
    load0 = load_average()
    t0 = time.perf_counter()
    results = run_resumable(tasks + [t for v in checks.values() for t in v]
                            + [t for v in hold_tasks.values() for t in v], log, workers, progress)
    wall = time.perf_counter() - t0
    rows = pair_rows(tasks, results)
    summary = summarise(rows)
    summary["categories"] = categories(rows)
    lip = lip_characteristic(lip_elements=lip_elements or 4) if characteristic else None
    ec = _element_check(rows, checks["element"], results)
    sc = _step_check(rows, checks["step"], results)
    fsc = _full_step_check(rows, checks["full_step"], results, sc)
    summary["robust"] = robust_agreement(rows, ec, sc)
    ho = _holdout(rows, hold_tasks, results, holdout_n)
    if ho:
        summary["holdout"] = ho
    meta = {"n": n, "seed": seed, "grippers": [Path(g).stem for g in grippers], "phi_s_deg": phi_s_deg,
            "lip_elements": lip_elements, "workers": workers, "total_wall_s": wall,
            "machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}",
            "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count(), "load_start": load0, "load_end": load_average(),
            "model_version": next(iter(results.values())).get("model_version"), "notes": list(notes)}
    return AgreementRun(meta=meta, summary=summary, element_check=ec, step_check=sc, full_step_check=fsc,
                        lip_characteristic=lip, rows=rows)


def rerender(src) -> Path:
    """Recompute the robust agreement of a stored run, rewrite its JSON and its markdown report.

    The JSON keeps every block it had; returns the report's path (``SRC`` with ``.md``).
    """
    src = Path(src)
    d = json.loads(src.read_text())
    d["summary"]["robust"] = robust_agreement(d["rows"], d.get("element_check"), d.get("step_check"))
    write_json(src, d, default=str)
    md = src.with_suffix(".md")
    write_text(md, AgreementRun.from_json(src).markdown())
    return md
