"""Maps of the impact model: the attitude scan and velocity lattice, and both fidelities side by side.

The lattice (:func:`lattice`), at ``phi_s`` (70 deg by default) on a static surface:

* attitude scan: phi_e = -40..40 deg in 5 deg steps at (dv_ys, dv_zs) = (0.3, -0.5) m/s (paper
  Table III); its attitude window is :func:`cupmech.classify.attitude_window`;
* velocity lattice: dv_zs = -1.6..0 m/s in 0.2 steps x dv_ys = -1.5..1.5 m/s in 0.25 steps at
  phi_e = 0; its rectangle is :func:`cupmech.classify.feasibility_rectangle`.

:func:`impact_scan` runs the lattice with the reduced model (:class:`Scan`). The point-wise
agreement of :mod:`cupmech.validate.agreement` counts impacts; the users of a sweep read its
*maps*: :func:`map_fidelity` runs the lattice with the reduced and the full model, both
grippers, and reports per gripper the attitude window and the feasibility rectangle of each
fidelity and the cells whose outcome differs (:class:`MapComparison`; about 12 min on 2 cores
with the full model at 4 ANCF elements per lip side). :func:`reduced_against` re-runs only the
reduced model against the full cells stored in an earlier comparison (valid while the full
model is unchanged since; about 1 min per angle).
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

from cupmech.validate._result import Result, stem_paths, table, write_json, write_text
from cupmech.validate.points import (
    GRIPPERS, SIMULATOR, cpu_name, make_tasks as make_point_tasks, run_resumable, run_tasks,
)

__all__ = [
    "PHI_E", "DV_ZS", "DV_YS", "LETTER", "FIDELITIES", "lattice", "make_tasks", "summarise", "Scan", "impact_scan",
    "MapComparison", "map_fidelity", "MapRecheck", "reduced_against", "default_out",
]

#: attitude scan [deg], velocity lattice [m/s]
PHI_E = list(range(-40, 41, 5))
DV_ZS = [round(-1.6 + 0.2 * i, 2) for i in range(9)]
DV_YS = [round(-1.5 + 0.25 * i, 2) for i in range(13)]
#: one letter per mode in the printed maps
LETTER = {"held": "S", "no_activation": "n", "bounce": "b", "peel": "p", "collision": "C", "no_seal": "A",
          "solver": "!"}
FIDELITIES = ("reduced", "full")
_RECT_KEYS = ("dv_zs_min", "dv_zs_max", "dv_ys_min", "dv_ys_max")
_LEGEND = "S held, n no_activation, b bounce, p peel, A no_seal, C collision"


def lattice() -> list:
    """``[(kind, dv_zs [m/s], dv_ys [m/s], phi_e [deg])]``: the attitude scan, then the velocity lattice."""
    pts = [("attitude", -0.5, 0.3, float(p)) for p in PHI_E]
    pts += [("velocity", vz, vy, 0.0) for vy in DV_YS for vz in DV_ZS]
    return pts


def make_tasks(points, lip_elements: int = 4, phi_s_deg: float = 70.0, fidelities=FIDELITIES,
               simulator: str = SIMULATOR) -> list:
    """Study-runner tasks for the lattice ``points``, both grippers and ``fidelities``.

    Point id ``gripper/index/fidelity`` (:func:`_key`); the full model runs with
    ``model:lip.elements = lip_elements`` (0: design file).
    """
    return make_point_tasks([p[1:] for p in points], GRIPPERS, phi_s_deg=phi_s_deg, lip_elements=lip_elements,
                            fidelities=fidelities, simulator=simulator)


def _key(stem: str, i: int, fidelity: str) -> str:
    """Result key (point id) of lattice point ``i`` of gripper ``stem`` at ``fidelity``."""
    return f"{stem}/{i:03d}/{fidelity}"


def _window_rectangle(attitude_rows, velocity_rows):
    """Attitude window ``[lower, upper]`` [deg] and rectangle ``{dv_zs_min, ...}`` [m/s] (None if none)."""
    import pandas as pd

    from cupmech.classify import attitude_window, feasibility_rectangle

    w = attitude_window(pd.DataFrame(attitude_rows))
    rect = feasibility_rectangle(pd.DataFrame(velocity_rows))
    return (None if w is None else [math.degrees(w.lower), math.degrees(w.upper)],
            None if rect is None else {k: float(getattr(rect, k)) for k in _RECT_KEYS})


def _size(rect) -> str:
    return "none" if rect is None else (f"{rect['dv_ys_max'] - rect['dv_ys_min']:.2f} x "
                                        f"{rect['dv_zs_max'] - rect['dv_zs_min']:.2f}")


def _labelled(points, recs) -> tuple[list, list]:
    """Attitude and velocity rows ``{kind, dv_zs, dv_ys, phi_e [rad], phi_e_deg, outcome, mode}`` of
    the lattice ``points`` with their results ``recs`` (in lattice order)."""
    rows = [{"kind": kind, "dv_zs": vz, "dv_ys": vy, "phi_e": math.radians(pe), "phi_e_deg": pe,
             "outcome": r["outcome"], "mode": r["mode"]} for (kind, vz, vy, pe), r in zip(points, recs)]
    return [r for r in rows if r["kind"] == "attitude"], [r for r in rows if r["kind"] == "velocity"]


def _fidelity_map(points, results, stem: str, fid: str) -> dict:
    """Window, rectangle and per-point modes of one gripper at one fidelity."""
    recs = [results[_key(stem, i, fid)] for i in range(len(points))]
    w, rect = _window_rectangle(*_labelled(points, recs))
    return {"attitude_window_deg": w, "rectangle": rect, "modes": [r["mode"] for r in recs]}


def summarise(points, results) -> dict:
    """Per gripper and fidelity the window [deg] and rectangle [m/s], and the differing cells."""
    out = {}
    for g in GRIPPERS:
        st = Path(g).stem
        s = {"differing": []}
        for fid in FIDELITIES:
            s[fid] = _fidelity_map(points, results, st, fid)
        for i, (kind, vz, vy, pe) in enumerate(points):
            a, b = (results[_key(st, i, f)] for f in FIDELITIES)
            if a["outcome"] != b["outcome"]:
                s["differing"].append({"kind": kind, "dv_zs": vz, "dv_ys": vy, "phi_e_deg": pe,
                                       "reduced": f"{a['outcome']}/{a['mode']}", "full": f"{b['outcome']}/{b['mode']}"})
        s["n"] = len(points)
        s["agree"] = len(points) - len(s["differing"])
        out[st] = s
    return out


# ----------------------------------------------------------------------------- reduced scan
@dataclass(frozen=True)
class Scan(Result):
    """The lattice run with the reduced model (:func:`impact_scan`).

    Attributes
    ----------
    model_version : str
    attitude, velocity : list of dict
        Every impact's result (:meth:`cupmech.simulate.ImpactResult.to_dict` and ``gripper``).
    summary : dict
        Per gripper file: ``attitude_window_deg``, ``attitude_successes_deg``, ``rectangle``
        [m/s] and ``velocity_modes`` (count per mode).
    wall_time_s : float
    """

    model_version: str
    attitude: list
    velocity: list
    summary: dict
    wall_time_s: float

    def to_pandas(self):
        """Every impact, attitude scan then velocity lattice, with a ``kind`` column."""
        return table([dict(r, kind="attitude") for r in self.attitude] + [dict(r, kind="velocity") for r in self.velocity])

    def text(self) -> str:
        lines = []
        for g, s in self.summary.items():
            att = [r for r in self.attitude if r["gripper"] == g]
            vel = [r for r in self.velocity if r["gripper"] == g]
            lines.append(f"{g:16s} phi_e  " + " ".join(f"{p:+d}:{LETTER[r['mode']]}" for p, r in zip(PHI_E, att)))
            lines.append(f"{'':16s} window {s['attitude_window_deg']}  rectangle {s['rectangle']}")
            lines.append(f"{'':16s} dv_ys \\ dv_zs " + " ".join(f"{z:5.1f}" for z in DV_ZS))
            for i, vy in enumerate(DV_YS):
                cells = [LETTER[vel[i * len(DV_ZS) + j]["mode"]] for j in range(len(DV_ZS))]
                lines.append(f"{'':16s} {vy:+6.2f}        " + " ".join(f"{c:>5s}" for c in cells))
        lines.append(f"legend: S success/held, n no_activation, b bounce, p peel, A no_seal, C collision; "
                     f"{self.wall_time_s:.1f} s")
        return "\n".join(lines)

    def write(self, path) -> Path:
        """Write the JSON (atomically)."""
        return write_json(path, self.to_dict(), default=float)


def _scan_summary(points, recs) -> dict:
    att, vel = _labelled(points, recs)
    w, rect = _window_rectangle(att, vel)
    return {"attitude_window_deg": w,
            "attitude_successes_deg": [p for p, r in zip(PHI_E, att) if r["outcome"] == "success"],
            "rectangle": rect,
            "velocity_modes": {m: sum(1 for r in vel if r["mode"] == m) for m in sorted({r["mode"] for r in vel})}}


def impact_scan(phi_s_deg: float = 70.0, workers: int | None = 1, simulator: str = SIMULATOR,
                progress: bool = True) -> Scan:
    """Run the attitude scan and the velocity lattice of both grippers with the reduced model.

    Every outcome comes from the simulated mechanics; nothing is fitted.

    Parameters
    ----------
    phi_s_deg : float
        Surface inclination [deg].
    workers : int or None
        Worker processes (1: in this process; None: one per core).
    simulator : str
        Simulator ``"module:function"``.
    progress : bool
        One line per finished impact on stderr.
    """
    from cupmech.study.execute import simulator_model_version

    t0 = time.perf_counter()
    points = lattice()
    results = run_tasks(make_tasks(points, phi_s_deg=phi_s_deg, fidelities=("reduced",), simulator=simulator),
                        workers, progress)
    out = {"attitude": [], "velocity": [], "summary": {}}
    for g in GRIPPERS:
        recs = []
        for i in range(len(points)):
            r = {k: v for k, v in results[_key(Path(g).stem, i, "reduced")].items() if k not in ("point_id", "seed")}
            recs.append(dict(r, gripper=g))
        out["attitude"] += recs[:len(PHI_E)]
        out["velocity"] += recs[len(PHI_E):]
        out["summary"][g] = _scan_summary(points, recs)
    return Scan(model_version=simulator_model_version(simulator), wall_time_s=time.perf_counter() - t0, **out)


# ----------------------------------------------------------------------------- both fidelities
def default_out(phi_s_deg: float) -> Path:
    """Output stem of a comparison: ``map_fidelity`` at 70 deg, ``map_fidelity_<phi_s>`` at other angles."""
    from cupmech.validate.points import results_dir

    return results_dir() / ("map_fidelity" if phi_s_deg == 70.0 else f"map_fidelity_{phi_s_deg:g}")


def _summary_lines(summary: dict, stored: dict | None = None) -> list:
    """One line per gripper: cells agreeing, windows and rectangles (and the stored ones beside)."""
    lines = []
    for st, s in summary.items():
        if stored is None:
            lines.append(f"{st}: {s['agree']}/{s['n']} cells agree; window reduced {s['reduced']['attitude_window_deg']} "
                         f"full {s['full']['attitude_window_deg']}; rectangle reduced {_size(s['reduced']['rectangle'])} "
                         f"full {_size(s['full']['rectangle'])}")
            continue
        old = stored[st]
        lines.append(f"{st}: {s['agree']}/{s['n']} cells agree (stored {old['agree']}); window reduced "
                     f"{s['reduced']['attitude_window_deg']} (stored {old['reduced']['attitude_window_deg']}) full "
                     f"{s['full']['attitude_window_deg']}; rectangle reduced {_size(s['reduced']['rectangle'])} (stored "
                     f"{_size(old['reduced']['rectangle'])}) full {_size(s['full']['rectangle'])}")
    return lines


def _lattice_markdown(st: str, s: dict, points) -> list:
    """The velocity lattice and attitude scan of one gripper, reduced / full mode letters."""
    vel = [i for i, p in enumerate(points) if p[0] == "velocity"]
    lines = ["", f"## {st}: velocity lattice, reduced / full ({_LEGEND})", "",
             "| dv_ys \\ dv_zs | " + " | ".join(f"{z:.1f}" for z in DV_ZS) + " |", "|---|" + "---|" * len(DV_ZS)]
    for j, vy in enumerate(DV_YS):
        cells = []
        for k in range(len(DV_ZS)):
            i = vel[j * len(DV_ZS) + k]
            a, b = (LETTER[s[f]["modes"][i]] for f in FIDELITIES)
            cells.append(a if a == b else f"**{a}/{b}**")
        lines.append(f"| {vy:+.2f} | " + " | ".join(cells) + " |")
    att = [i for i, p in enumerate(points) if p[0] == "attitude"]
    return lines + ["", f"attitude scan ({st}), reduced / full: " + " ".join(
        f"{points[i][3]:+.0f}:{LETTER[s['reduced']['modes'][i]]}/{LETTER[s['full']['modes'][i]]}" for i in att)]


def map_markdown(meta: dict, summary: dict, points) -> str:
    """The markdown report of a comparison."""
    lines = [f"# Maps of the reduced and the full model ({meta['model_version']})", "",
             f"`cupmech validate maps --phi-s {meta['phi_s_deg']:g} --lip-elements {meta['lip_elements']}`; "
             f"{meta['machine']}; {meta['date']}; {meta['wall_time_s'] / 60:.1f} min. phi_s = {meta['phi_s_deg']:g} deg, "
             "static surface. Attitude scan phi_e = -40..40 deg (5 deg) at (dv_ys, dv_zs) = (0.3, -0.5) m/s; velocity "
             "lattice dv_zs = -1.6..0 (0.2) x dv_ys = -1.5..1.5 m/s (0.25) at phi_e = 0. Rectangle: dv_ys x dv_zs "
             "extent [m/s].", "",
             "| gripper | cells agreeing | window reduced [deg] | window full [deg] | rectangle reduced | rectangle full |",
             "|---|---|---|---|---|---|"]
    for st, s in summary.items():
        wr, wf = (s[f]["attitude_window_deg"] for f in FIDELITIES)
        fmt = (lambda w: "none" if w is None else f"{w[0]:.1f} .. {w[1]:.1f}")
        lines.append(f"| {st} | {s['agree']}/{s['n']} | {fmt(wr)} | {fmt(wf)} | {_size(s['reduced']['rectangle'])} | "
                     f"{_size(s['full']['rectangle'])} |")
    for st, s in summary.items():
        lines += _lattice_markdown(st, s, points)
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class MapComparison(Result):
    """The lattice with both fidelities (:func:`map_fidelity`).

    Attributes
    ----------
    meta : dict
        Model version, phi_s [deg], lip elements, machine, date, wall time [s].
    summary : dict
        :func:`summarise`.
    results : dict
        ``{point_id: result}`` of every impact.
    """

    meta: dict
    summary: dict
    results: dict

    def to_pandas(self):
        """One row per gripper: cells agreeing, windows [deg] and rectangles [m/s] of both fidelities."""
        return table([{"gripper": st, "n": s["n"], "agree": s["agree"],
                       **{f"{f}.{k}": s[f][k] for f in FIDELITIES for k in ("attitude_window_deg", "rectangle")}}
                      for st, s in self.summary.items()])

    def text(self) -> str:
        return "\n".join(_summary_lines(self.summary))

    def write(self, out) -> tuple[Path, Path]:
        """Write ``OUT.json`` and ``OUT.md`` (each atomically)."""
        js, md = stem_paths(out)
        write_json(js, self.to_dict(), default=float)
        write_text(md, map_markdown(self.meta, self.summary, lattice()))
        return js, md


def map_fidelity(phi_s_deg: float = 70.0, workers: int | None = 2, lip_elements: int = 4,
                 simulator: str = SIMULATOR, progress: bool = True, log=None) -> MapComparison:
    """Run the lattice with the reduced and the full model, both grippers.

    Parameters
    ----------
    phi_s_deg : float
        Surface inclination [deg].
    workers : int or None
        Worker processes.
    lip_elements : int
        ANCF elements per lip side of the full model (4: as the fidelity sets; 0: the design file's).
    simulator : str
        Simulator ``"module:function"``.
    progress : bool
        One line per finished impact on stderr.
    log : path-like, optional
        Resume log (:func:`cupmech.validate.points.run_resumable`).
    """
    from cupmech.study.execute import simulator_model_version

    points = lattice()
    t0 = time.perf_counter()
    results = run_resumable(make_tasks(points, lip_elements, phi_s_deg, simulator=simulator), log, workers, progress)
    meta = {"model_version": simulator_model_version(simulator), "phi_s_deg": phi_s_deg, "lip_elements": lip_elements,
            "machine": f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}",
            "date": time.strftime("%Y-%m-%d"), "wall_time_s": time.perf_counter() - t0}
    return MapComparison(meta=meta, summary=summarise(points, results), results=results)


@dataclass(frozen=True)
class MapRecheck(Result):
    """The current reduced model against the full cells of a stored comparison (:func:`reduced_against`).

    Attributes
    ----------
    source : str
        The stored comparison's JSON.
    model : str or None
        The model design file of the reduced runs (None: ``geometry/model.toml``).
    model_version : str
        The reduced model's version now.
    summary : dict
        :func:`summarise` with the new reduced and the stored full cells.
    """

    source: str
    model: str | None
    model_version: str
    summary: dict
    stored_meta: dict = field(default_factory=dict, repr=False, metadata={"json": False})
    stored_summary: dict = field(default_factory=dict, repr=False, metadata={"json": False})

    def to_pandas(self):
        """One row per differing cell, with its gripper."""
        return table([dict(d, gripper=st) for st, s in self.summary.items() for d in s["differing"]])

    def text(self) -> str:
        m = self.stored_meta
        head = (f"full cells: {self.source} ({m.get('model_version')}); reduced now: {self.model_version}"
                f"{', model file ' + str(self.model) if self.model else ''}; phi_s = {m.get('phi_s_deg', 0.0):g} deg")
        return "\n".join([head] + _summary_lines(self.summary, self.stored_summary))

    def write(self, out) -> Path:
        """Write ``OUT.json`` (atomically)."""
        return write_json(Path(out).with_suffix(".json"), self.to_dict(), default=float)


def reduced_against(src, model=None, workers: int | None = 2, simulator: str = SIMULATOR,
                    progress: bool = True) -> MapRecheck:
    """Re-run the reduced model (with the model file ``model``, else the design files) on the lattice
    of the stored comparison ``src``, against its stored full cells."""
    from cupmech.study.execute import simulator_model_version

    d = json.loads(Path(src).read_text())
    meta, stored = d["meta"], d["results"]
    points = lattice()
    tasks = make_tasks(points, meta["lip_elements"], meta["phi_s_deg"], fidelities=("reduced",), simulator=simulator)
    for t in tasks:
        if model:
            t["model"] = str(model)
    results = dict(stored, **run_tasks(tasks, workers, progress))
    return MapRecheck(source=str(src), model=str(model) if model else None,
                      model_version=simulator_model_version(simulator), summary=summarise(points, results),
                      stored_meta=meta, stored_summary=d["summary"])
