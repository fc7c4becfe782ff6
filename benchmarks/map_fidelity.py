"""The maps of the two fidelities side by side: attitude window and feasibility rectangle.

``python benchmarks/map_fidelity.py [--phi-s 70] [--workers 2] [--lip-elements 4] [--out benchmarks/results/map_fidelity]``

The point-wise agreement of ``benchmarks/fidelity_agreement.py`` counts impacts; the users of a
sweep read its *maps*. This runs the lattice of ``benchmarks/impact_scan.py`` (phi_s = ``--phi-s``,
70 deg by default, static surface; attitude scan phi_e = -40..40 deg in 5 deg steps at (dv_ys, dv_zs) = (0.3, -0.5)
m/s; velocity lattice dv_zs = -1.6..0 m/s in 0.2 steps x dv_ys = -1.5..1.5 m/s in 0.25 steps at
phi_e = 0) with the reduced and the full model, both grippers, and reports per gripper the
attitude window (:func:`cupmech.classify.attitude_window`) and the feasibility rectangle
(:func:`cupmech.classify.feasibility_rectangle`) of each fidelity and the cells whose outcome
differs. The full model runs with ``model:lip.elements = --lip-elements`` (4: as the fidelity
sets; 0: the design file's 8). About 12 min on 2 cores at 4 elements.

``--reduced-against JSON [--model TOML]`` re-runs only the reduced model (optionally with another
model design file, e.g. a reduced-lip option switched in a copy of ``geometry/model.toml``) and
compares it with the full cells stored in an earlier run's JSON (valid while the full model is
unchanged since; its model version is printed); about 1 min per angle. It writes nothing unless
``--out`` is given.

Writes ``OUT.json`` (every point of both fidelities and the summary) and ``OUT.md``; ``OUT`` is
``benchmarks/results/map_fidelity`` at 70 deg and ``map_fidelity_<phi_s>`` at other angles.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from fidelity_agreement import make_tasks as make_point_tasks, run_tasks  # noqa: E402
from impact_scan import DV_YS, DV_ZS, GRIPPERS, LETTER, PHI_E  # noqa: E402

FIDELITIES = ("reduced", "full")


def lattice():
    """``[(kind, dv_zs [m/s], dv_ys [m/s], phi_e [deg])]``: the attitude scan, then the velocity lattice."""
    pts = [("attitude", -0.5, 0.3, float(p)) for p in PHI_E]
    pts += [("velocity", vz, vy, 0.0) for vy in DV_YS for vz in DV_ZS]
    return pts


def make_tasks(points, lip_elements: int = 4, phi_s_deg: float = 70.0):
    """Study-runner tasks of :func:`fidelity_agreement.make_tasks` for the lattice ``points``, both
    grippers and both fidelities (point id ``gripper/index/fidelity``, :func:`_key`)."""
    return make_point_tasks([p[1:] for p in points], GRIPPERS, phi_s_deg=phi_s_deg, lip_elements=lip_elements,
                            fidelities=FIDELITIES)


def _key(stem: str, i: int, fidelity: str) -> str:
    """Result key (point id) of lattice point ``i`` of gripper ``stem`` at ``fidelity``."""
    return f"{stem}/{i:03d}/{fidelity}"


def summarise(points, results) -> dict:
    """Per gripper and fidelity the window [deg] and rectangle [m/s], and the differing cells."""
    import pandas as pd

    from cupmech.classify import attitude_window, feasibility_rectangle

    out = {}
    for g in GRIPPERS:
        st = Path(g).stem
        s = {"differing": []}
        for fid in FIDELITIES:
            rows = []
            for i, (kind, vz, vy, pe) in enumerate(points):
                r = results[_key(st, i, fid)]
                rows.append({"kind": kind, "dv_zs": vz, "dv_ys": vy, "phi_e": math.radians(pe), "phi_e_deg": pe,
                             "outcome": r["outcome"], "mode": r["mode"]})
            df = pd.DataFrame(rows)
            w = attitude_window(df[df.kind == "attitude"])
            rect = feasibility_rectangle(df[df.kind == "velocity"])
            s[fid] = {"attitude_window_deg": None if w is None else [math.degrees(w.lower), math.degrees(w.upper)],
                      "rectangle": None if rect is None else {k: float(getattr(rect, k)) for k in
                                                              ("dv_zs_min", "dv_zs_max", "dv_ys_min", "dv_ys_max")},
                      "modes": [r["mode"] for r in rows]}
        for i, (kind, vz, vy, pe) in enumerate(points):
            a, b = (results[_key(st, i, f)] for f in FIDELITIES)
            if a["outcome"] != b["outcome"]:
                s["differing"].append({"kind": kind, "dv_zs": vz, "dv_ys": vy, "phi_e_deg": pe,
                                       "reduced": f"{a['outcome']}/{a['mode']}", "full": f"{b['outcome']}/{b['mode']}"})
        s["n"] = len(points)
        s["agree"] = len(points) - len(s["differing"])
        out[st] = s
    return out


def _size(rect):
    return "none" if rect is None else (f"{rect['dv_ys_max'] - rect['dv_ys_min']:.2f} x "
                                        f"{rect['dv_zs_max'] - rect['dv_zs_min']:.2f}")


def write_markdown(path: Path, meta: dict, summary: dict, points) -> None:
    lines = [f"# Maps of the reduced and the full model ({meta['model_version']})", "",
             f"`python benchmarks/map_fidelity.py --phi-s {meta['phi_s_deg']:g} --lip-elements {meta['lip_elements']}`; {meta['machine']}; "
             f"{meta['date']}; {meta['wall_time_s'] / 60:.1f} min. phi_s = {meta['phi_s_deg']:g} deg, static surface. Attitude scan "
             "phi_e = -40..40 deg (5 deg) at (dv_ys, dv_zs) = (0.3, -0.5) m/s; velocity lattice dv_zs = -1.6..0 "
             "(0.2) x dv_ys = -1.5..1.5 m/s (0.25) at phi_e = 0. Rectangle: dv_ys x dv_zs extent [m/s].", "",
             "| gripper | cells agreeing | window reduced [deg] | window full [deg] | rectangle reduced | rectangle full |",
             "|---|---|---|---|---|---|"]
    for st, s in summary.items():
        wr, wf = (s[f]["attitude_window_deg"] for f in FIDELITIES)
        fmt = (lambda w: "none" if w is None else f"{w[0]:.1f} .. {w[1]:.1f}")
        lines.append(f"| {st} | {s['agree']}/{s['n']} | {fmt(wr)} | {fmt(wf)} | {_size(s['reduced']['rectangle'])} | "
                     f"{_size(s['full']['rectangle'])} |")
    vel = [i for i, p in enumerate(points) if p[0] == "velocity"]
    for st, s in summary.items():
        lines += ["", f"## {st}: velocity lattice, reduced / full (S held, n no_activation, b bounce, p peel, "
                  "A no_seal, C collision)", "", "| dv_ys \\ dv_zs | " + " | ".join(f"{z:.1f}" for z in DV_ZS) + " |",
                  "|---|" + "---|" * len(DV_ZS)]
        for j, vy in enumerate(DV_YS):
            cells = []
            for k in range(len(DV_ZS)):
                i = vel[j * len(DV_ZS) + k]
                a, b = (LETTER[s[f]["modes"][i]] for f in FIDELITIES)
                cells.append(a if a == b else f"**{a}/{b}**")
            lines.append(f"| {vy:+.2f} | " + " | ".join(cells) + " |")
        att = [i for i, p in enumerate(points) if p[0] == "attitude"]
        lines += ["", f"attitude scan ({st}), reduced / full: " + " ".join(
            f"{points[i][3]:+.0f}:{LETTER[s['reduced']['modes'][i]]}/{LETTER[s['full']['modes'][i]]}" for i in att)]
    path.write_text("\n".join(lines) + "\n")


def _reduced_against(src: Path, model, workers: int, out) -> int:
    """The reduced model (with the model file ``model``, else the design files) on the lattice of
    the stored map ``src``, against its stored full cells."""
    from cupmech.simulate import MODEL_VERSION

    d = json.loads(src.read_text())
    meta, stored = d["meta"], d["results"]
    points = lattice()
    tasks = [t for t in make_tasks(points, meta["lip_elements"], meta["phi_s_deg"]) if t["fidelity"] == "reduced"]
    for t in tasks:
        if model:
            t["model"] = str(model)
    results = dict(stored, **run_tasks(tasks, workers=workers))
    summary = summarise(points, results)
    print(f"full cells: {src} ({meta['model_version']}); reduced now: {MODEL_VERSION}"
          f"{', model file ' + str(model) if model else ''}; phi_s = {meta['phi_s_deg']:g} deg")
    for st, s in summary.items():
        old = d["summary"][st]
        print(f"{st}: {s['agree']}/{s['n']} cells agree (stored {old['agree']}); window reduced "
              f"{s['reduced']['attitude_window_deg']} (stored {old['reduced']['attitude_window_deg']}) full "
              f"{s['full']['attitude_window_deg']}; rectangle reduced {_size(s['reduced']['rectangle'])} (stored "
              f"{_size(old['reduced']['rectangle'])}) full {_size(s['full']['rectangle'])}")
    if out:
        Path(out).with_suffix(".json").write_text(json.dumps(
            {"source": str(src), "model": str(model) if model else None, "model_version": MODEL_VERSION,
             "summary": summary}, indent=1, default=float))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--phi-s", type=float, default=70.0, help="surface inclination [deg], 0..90")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--lip-elements", type=int, default=4)
    ap.add_argument("--out", default=None)
    ap.add_argument("--reduced-against", metavar="JSON", default=None,
                    help="re-run only the reduced model against the full cells of an earlier run's JSON")
    ap.add_argument("--model", metavar="TOML", default=None,
                    help="with --reduced-against: model design file for the reduced runs")
    a = ap.parse_args(argv)
    from cupmech.errors import CupmechInputError

    try:
        if not 0.0 <= a.phi_s <= 90.0:
            raise CupmechInputError(f"--phi-s: must be in [0, 90] deg, got {a.phi_s:g}")
        if not 1 <= a.workers <= 64:
            raise CupmechInputError(f"--workers: must be in [1, 64], got {a.workers}")
        if not (a.lip_elements == 0 or 2 <= a.lip_elements <= 64):
            raise CupmechInputError(f"--lip-elements: must be 0 (design file) or in [2, 64], got {a.lip_elements}")
        for name, f in (("--reduced-against", a.reduced_against), ("--model", a.model)):
            if f is not None and not Path(f).is_file():
                raise CupmechInputError(f"{name}: no such file {f}")
        if a.model and not a.reduced_against:
            raise CupmechInputError("--model: only with --reduced-against")
    except CupmechInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if a.reduced_against:
        return _reduced_against(Path(a.reduced_against), a.model, a.workers, a.out)
    import os
    import platform

    from _machine import cpu_name

    from cupmech.simulate import MODEL_VERSION

    points = lattice()
    t0 = time.perf_counter()
    results = run_tasks(make_tasks(points, a.lip_elements, a.phi_s), workers=a.workers)
    summary = summarise(points, results)
    meta = {"model_version": MODEL_VERSION, "phi_s_deg": a.phi_s, "lip_elements": a.lip_elements,
            "machine": f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}",
            "date": time.strftime("%Y-%m-%d"), "wall_time_s": time.perf_counter() - t0}
    name = "map_fidelity" if a.phi_s == 70.0 else f"map_fidelity_{a.phi_s:g}"
    out = Path(a.out) if a.out else Path(__file__).with_name("results") / name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"meta": meta, "summary": summary, "results": results},
                                                   indent=1, default=float))
    write_markdown(out.with_suffix(".md"), meta, summary, points)
    for st, s in summary.items():
        print(f"{st}: {s['agree']}/{s['n']} cells agree; window reduced {s['reduced']['attitude_window_deg']} "
              f"full {s['full']['attitude_window_deg']}; rectangle reduced {_size(s['reduced']['rectangle'])} "
              f"full {_size(s['full']['rectangle'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
