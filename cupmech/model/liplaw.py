"""The reduced lip's edge law of a lip design: which table a design uses, and its fit.

The reduced lip (:mod:`cupmech.model.cup`) carries the ANCF lip's static characteristic as a
table (``model.reduced_lip.table``, :mod:`cupmech.model.lipfit`). A table is fitted to one lip:
the quantities of :func:`lip_design` (the lip's section and silicone, the ANCF lip's contact and
integration parameters, the surface's friction). A design whose lip differs from the lip of its
table must not be simulated with it:

* :func:`resolve_model` (called by :func:`cupmech.simulate.simulate_impact` for the reduced
  model) returns the model design with the table fitted to the design's own lip -- the model's
  own table when it was fitted to that lip, else the cached fit of that lip -- or refuses with one
  line naming the lip and how to fit it;
* :func:`ensure_lip_laws` fits the missing laws of a list of designs (one task per ANCF
  experiment, run on a :class:`cupmech.study.execute.Runner`, so locally or on Dask) into the
  cache (:func:`cache_dir`), named by the lip's fingerprint; each fitted table records its lip
  (``[fitted_lip]``), the fit's residuals and a check against an ANCF run off the fitted grid.

A table without a ``[fitted_lip]`` record is taken to be fitted to the lip of the design files
in ``geometry/`` (as ``data/reduced_lip_table.toml``'s header says). A per-design fit covers the
blocks the reduced lip's law reads (:func:`needed_blocks`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from cupmech.errors import CupmechInputError

__all__ = ["FIT_VERSION", "LIP_ELEMENTS", "lip_design", "lip_fingerprint", "needed_blocks", "law_key",
           "cache_dir", "cached_table", "table_record", "resolve_model", "LipLaw", "fit_tasks",
           "run_fit_task", "assemble_fit", "ensure_lip_laws", "designs_of"]

#: version of the per-design fit (part of every fingerprint: a change refits)
FIT_VERSION = "liplaw-1"
#: ANCF elements per lip side of the fitted experiments (as data/reduced_lip_table.toml)
LIP_ELEMENTS = 4
#: off-grid check of a fit: the aligned cup at a vacuum between the fitted levels [Pa] and depths
#: between the table's [mm]
CHECK_DP = 30e3
CHECK_DEPTHS_MM = (0.75, 1.25, 2.25, 3.25)
_SIG = 12


def _r(x) -> float:
    return float(f"{float(x):.{_SIG}g}")


def lip_design(cup, model, surface) -> dict:
    """The quantities a fitted lip table depends on (SI; keys ``<stem>:<section>.<key>``-like).

    The lip section (``t1``, the lip's root radius, cone angle and free length), its silicone
    (Shore A, modulus relation, density, Poisson's ratio), the ANCF lip's damping and contact
    points, the contact law and the quasi-static experiments' integration, the surface friction.
    """
    d, m, lp, c, s = cup.dimensions, cup.materials, cup.lip, model.contact, model.solver
    return {
        "cup:dimensions.t1": _r(d.t1), "cup:lip.root_radius": _r(lp.root_radius),
        "cup:lip.cone_angle": _r(lp.cone_angle), "cup:lip.free_length": _r(lp.free_length),
        "cup:materials.outer_shore_a": _r(m.outer_shore_a), "cup:materials.modulus_relation": m.modulus_relation,
        "cup:materials.rubber_density": _r(m.rubber_density), "cup:materials.rubber_poisson": _r(m.rubber_poisson),
        "model:lip.damping_ratio": _r(model.lip.damping_ratio),
        "model:lip.contact_points_per_element": int(model.lip.contact_points_per_element),
        "model:contact.stiffness": _r(c.stiffness), "model:contact.damping": _r(c.damping),
        "model:contact.friction_regularisation": _r(c.friction_regularisation),
        "model:solver.step_size": _r(s.step_size), "model:solver.spectral_radius": _r(s.spectral_radius),
        "surface:contact.mu": _r(surface.contact.mu),
    }


def lip_fingerprint(cup, model, surface) -> str:
    """SHA-256 (hex) of :func:`lip_design`, the fit version and its element count."""
    payload = json.dumps([FIT_VERSION, LIP_ELEMENTS, lip_design(cup, model, surface)], sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


#: the table blocks of a per-design fit: the pressed edge, the free reach, the swing mode and
#: the seal-first pressure length (the reduced lip's law, geometry/model.toml)
BLOCKS = ("press", "reach", "swing", "seal_first_steep")


def needed_blocks(model) -> tuple[str, ...]:
    """The table blocks a per-design fit of the model's reduced lip needs (:data:`BLOCKS`)."""
    return BLOCKS


def law_key(cup, model, surface) -> str:
    """Name of the cached fit of this lip for the model's options: fingerprint and blocks."""
    blocks = needed_blocks(model)
    return hashlib.sha256(json.dumps([lip_fingerprint(cup, model, surface), blocks]).encode()).hexdigest()[:24]


def cache_dir() -> Path:
    """Where fitted lip laws are kept: ``$CUPMECH_LIP_CACHE`` or ``~/.cache/cupmech/lip_laws``
    (a remote Dask cluster's workers need the same folder)."""
    env = os.environ.get("CUPMECH_LIP_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "cupmech" / "lip_laws"


def cached_table(key: str) -> Path:
    """Path of the cached fit ``key`` (it may not exist)."""
    return cache_dir() / f"lip_{key}.toml"


@functools.lru_cache(maxsize=64)
def _record(path: str, mtime: float) -> dict | None:
    import tomllib

    with open(path, "rb") as fh:
        return tomllib.load(fh).get("fitted_lip")


def table_record(name: str) -> dict | None:
    """The ``[fitted_lip]`` record of a lip table (file in ``data/`` unless a path), or None."""
    from cupmech.design.loader import data_dir

    p = Path(name)
    if not p.is_absolute() and not p.exists():
        p = data_dir() / name
    if not p.is_file():
        raise CupmechInputError(f"model.reduced_lip.table: lip table {name!r} not found")
    return _record(str(p), p.stat().st_mtime)


@functools.lru_cache(maxsize=1)
def _default_fingerprint() -> str:
    from cupmech.design import load_cup, load_model_params, load_surface

    return lip_fingerprint(load_cup(), load_model_params(), load_surface())


def _table_fingerprint(model) -> str:
    rec = table_record(model.reduced_lip.table)
    return rec["fingerprint"] if rec else _default_fingerprint()


def _describe(cup, surface) -> str:
    m = cup.materials
    return (f"t1 = {1e3 * cup.dimensions.t1:.4g} mm, free length {1e3 * cup.lip.free_length:.4g} mm, "
            f"{m.outer_shore_a:.4g} Shore A, mu = {surface.contact.mu:.4g}")


def resolve_model(cup, model, surface):
    """The model design whose lip table was fitted to this lip, or a refusal.

    Parameters
    ----------
    cup : CupDesign
    model : ModelParams
    surface : SurfaceDesign

    Returns
    -------
    ModelParams
        ``model`` itself when its table was fitted to this lip (or the law is ``prb``), else
        a copy whose ``reduced_lip.table`` is the cached fit of this lip.

    Raises
    ------
    CupmechInputError
        The lip differs from the table's and no fit of it is cached (one line).
    """
    fp = lip_fingerprint(cup, model, surface)
    if fp == _table_fingerprint(model):
        return model
    key = law_key(cup, model, surface)
    path = cached_table(key)
    if not path.is_file() and _failure(key):
        raise CupmechInputError(f"no lip law can be fitted to this lip: {_failure(key)}")
    if not path.is_file():
        raise CupmechInputError(
            f"lip ({_describe(cup, surface)}) is not the lip the reduced lip table {model.reduced_lip.table} was fitted "
            f"to, and no lip law fitted to it is in {cache_dir()}; `cupmech map` and `cupmech explore` fit it "
            "(cupmech.model.liplaw.ensure_lip_laws)")
    from cupmech.design.overrides import override

    return override(model, {"reduced_lip.table": str(path)})


# ----------------------------------------------------------------------------- fitting
@dataclass(frozen=True)
class LipLaw:
    """A lip law in use: its key, table, and the fit's record (residuals, check).

    Attributes
    ----------
    key : str
        :func:`law_key` (``"default"`` for the model's own table).
    table : str
        Table file.
    record : dict
        Its ``[fitted_lip]`` record (empty for the default table).
    fitted_now : bool
        Whether :func:`ensure_lip_laws` fitted it in this call.
    failed : str
        Why the lip could not be fitted ("" when it was): its ANCF experiments did not converge
        (the failure is cached too and not tried again).
    """

    key: str
    table: str
    record: dict = field(default_factory=dict)
    fitted_now: bool = False
    failed: str = ""

    def to_dict(self) -> dict:
        return {"key": self.key, "table": self.table, "fitted_now": self.fitted_now, "failed": self.failed,
                **self.record}


def _seal_angles(cup, blocks) -> tuple[float, ...]:
    from cupmech.model.lipfit import SEAL_FIRST_ANGLES_DEG

    if "seal_first" in blocks:
        return tuple(SEAL_FIRST_ANGLES_DEG)
    b_al = 90.0 - math.degrees(cup.lip.cone_angle)          # the aligned cup's lip angle
    return tuple(round(b_al + 10.0 * i, 9) for i in range(4) if b_al + 10.0 * i < 80.0) if "seal_first_steep" in blocks else ()


def fit_tasks(key: str, designs: dict) -> list[dict]:
    """The ANCF experiments of one fit as independent tasks (for :meth:`Runner.run`).

    ``designs``: ``{"cup", "model", "surface"}``. One task per vacuum level of the press, the
    free reach, the swing, each (angle, depth) of the seal-first share and the off-grid check.
    """
    from cupmech.model.lipfit import TABLE_DEPTHS_MM, TABLE_DP

    blocks = needed_blocks(designs["model"])
    base = {"key": key, **designs}
    out = [{**base, "kind": "press", "dp": dp} for dp in (0.0,) + tuple(TABLE_DP)]
    out.append({**base, "kind": "reach"})
    out.append({**base, "kind": "check"})
    if "swing" in blocks:
        out.append({**base, "kind": "swing"})
    for b in _seal_angles(designs["cup"], blocks):
        out += [{**base, "kind": "seal_first", "beta_deg": b, "depth_mm": d} for d in TABLE_DEPTHS_MM if d > 0.0]
    for i, t in enumerate(out):
        t["point_id"] = f"lip-{key}-{i}"
    return out


def run_fit_task(task: dict) -> dict:
    """Run one ANCF experiment of :func:`fit_tasks` (in a worker); returns its raw result, or
    ``error`` (one line) when the ANCF lip's solver does not get through the experiment."""
    try:
        return _fit_task(task)
    except Exception as exc:  # the ANCF lip does not converge (e.g. a thin, soft lip folding under the vacuum)
        return {"point_id": task["point_id"], "key": task["key"], "kind": task["kind"], "task": {},
                "error": f"{task['kind']} experiment: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"}


def _fit_task(task: dict) -> dict:
    from cupmech.model import lipfit as L

    kw = {"cup": task["cup"], "model": task["model"], "surface": task["surface"]}
    d = [x for x in L.TABLE_DEPTHS_MM if x > 0.0]
    k = task["kind"]
    if k == "press":
        r = L.full_lip_response(0.0, task["dp"], d, lip_elements=LIP_ELEMENTS, **kw)
    elif k == "check":
        r = L.full_lip_response(0.0, CHECK_DP, CHECK_DEPTHS_MM, lip_elements=LIP_ELEMENTS, **kw)
    elif k == "reach":
        r = L.free_reach_from_full(LIP_ELEMENTS, **kw)
    elif k == "swing":
        r = L.swing_from_full(LIP_ELEMENTS, **kw)
    elif k == "seal_first":
        r = L._seal_first_share(task["beta_deg"], task["depth_mm"], L.TABLE_DP, lip_elements=LIP_ELEMENTS, **kw)
    else:  # pragma: no cover - fit_tasks makes only the kinds above
        raise ValueError(f"unknown lip fit task {k!r}")
    return {"point_id": task["point_id"], "key": task["key"], "kind": k, "task": {x: task.get(x) for x in
            ("dp", "beta_deg", "depth_mm")}, "result": r}


def _lsq_length(dps, w, n0, ns):
    """Least-squares pressure length ``l`` with ``N_dp - N_0 = dp w l`` over the levels reached
    (``nan`` entries left out) and the rms residual [N]; ``(0, 0)`` without a level."""
    pairs = [(dp, f) for dp, f in zip(dps, ns) if f == f]
    den = sum((dp * w) ** 2 for dp, _ in pairs)
    if den <= 0.0:
        return None, 0.0
    ell = max(sum(dp * w * (f - n0) for dp, f in pairs) / den, 0.0)
    res = math.sqrt(sum((f - n0 - dp * w * ell) ** 2 for dp, f in pairs) / len(pairs))
    return ell, res


def _with_l0(d, ell):
    """Prepend the depth-0 pressure length, extrapolated from the first two depths (as lipfit)."""
    return [max(ell[0] - (ell[1] - ell[0]) * d[0] / (d[1] - d[0]), 0.0)] + list(ell)


def _press_block(res: dict, w: float, d: list) -> tuple[list, list, float]:
    from cupmech.model.lipfit import TABLE_DP

    mean = {dp: [0.5 * (a + b) for a, b in zip(r["N+"], r["N-"])] for dp, r in res.items()}
    n0 = mean[0.0]
    ell, worst = [], 0.0
    for i in range(len(d)):
        li, ri = _lsq_length(TABLE_DP, w, n0[i], [mean[dp][i] for dp in TABLE_DP])
        ell.append(li or 0.0)
        worst = max(worst, ri)
    return [0.0] + n0, _with_l0(d, ell), worst


def _seal_block(res: dict, w: float, d: list, angles) -> tuple[list, float]:
    from cupmech.model.lipfit import TABLE_DP

    rows, worst = [], 0.0
    for b in angles:
        ell = []
        for dd in d:
            f0, fs = res[(b, dd)]
            li, ri = _lsq_length(TABLE_DP, w, f0, fs)
            ell.append(li if li is not None else (ell[-1] if ell else 0.0))
            worst = max(worst, ri)
        rows.append(_with_l0(d, ell))
    return rows, worst


def assemble_fit(key: str, designs: dict, results: list[dict], path: Path) -> dict:
    """Build the table of one fit from its task results, write it to ``path`` (atomically) and
    return its ``[fitted_lip]`` record: the lip, the blocks, the least-squares residuals and the
    off-grid check (reduced lip with the new table against the ANCF lip, aligned cup at
    :data:`CHECK_DP` and :data:`CHECK_DEPTHS_MM`; ``check_max_abs_N`` is the fit's stated error)."""
    from cupmech.model import lipfit as L
    from cupmech.model.lip import lip_section

    cup, model, surface = designs["cup"], designs["model"], designs["surface"]
    blocks = needed_blocks(model)
    w = lip_section(cup).width
    d = [x for x in L.TABLE_DEPTHS_MM if x > 0.0]
    by = {}
    for r in results:
        t = r["task"]
        by.setdefault(r["kind"], {})[t["dp"] if r["kind"] == "press" else (t["beta_deg"], t["depth_mm"])
                                     if r["kind"] == "seal_first" else 0] = r["result"]
    force, ell, press_res = _press_block(by["press"], w, d)
    rdp, reach = by["reach"][0]
    tab = {"lip_elements": LIP_ELEMENTS, "width_m": w, "depth_m": [0.0] + [1e-3 * x for x in d], "force_N": force,
           "pressure_length_m": ell, "reach_dp_Pa": list(rdp), "reach_m": list(reach),
           "script": "cupmech.model.liplaw (fitted to the lip of [fitted_lip])"}
    record = {"fingerprint": lip_fingerprint(cup, model, surface), "fit": FIT_VERSION, "key": key,
              "lip_elements": LIP_ELEMENTS, "blocks": list(blocks), "press_residual_N": press_res}
    if "swing" in by:
        tab["swing"] = by["swing"][0]
        record["swing_fit_rms_m"] = float(tab["swing"]["fit_rms_m"])
    angles = _seal_angles(cup, blocks)
    if angles:
        rows, seal_res = _seal_block(by["seal_first"], w, d, angles)
        tab["seal_first_angle_rad"] = [math.radians(b) for b in angles]
        tab["seal_first_pressure_length_m"] = rows
        record["seal_first_residual_N"] = seal_res
    tab["fitted_lip"] = {**record, "lip": lip_design(cup, model, surface)}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    L.write_table(tab, tmp)
    chk = _check(by["check"][0], cup, model, surface, tmp)
    tab["fitted_lip"].update(chk)
    L.write_table(tab, tmp)
    os.replace(tmp, path)
    return {**record, **chk}


def _check(full: dict, cup, model, surface, table: Path) -> dict:
    from cupmech.design.overrides import override
    from cupmech.model.lipfit import reduced_lip_response

    m = override(model, {"reduced_lip.table": str(table)})
    red = reduced_lip_response(0.0, CHECK_DP, CHECK_DEPTHS_MM, model=m, cup=cup, surface=surface)
    nf = [0.5 * (a + b) for a, b in zip(full["N+"], full["N-"])]
    nr = [0.5 * (a + b) for a, b in zip(red["N+"], red["N-"])]
    return {"check_dp_Pa": CHECK_DP, "check_depth_m": [1e-3 * x for x in CHECK_DEPTHS_MM], "check_full_N": nf,
            "check_reduced_N": nr, "check_max_abs_N": max(abs(a - b) for a, b in zip(nf, nr))}


def designs_of(gripper, quadrotor=None, pneumatics=None, surface=None, model=None, overrides=None) -> dict:
    """``{"cup", "model", "surface"}`` of a simulation's designs and overrides (as
    :func:`cupmech.simulate.load_impact_designs` loads them)."""
    from cupmech.simulate.impact import load_impact_designs

    d = load_impact_designs(gripper, quadrotor, pneumatics, surface, model, overrides)
    return {"cup": d["gripper"].cup, "model": d["model"], "surface": d["surface"]}


def ensure_lip_laws(designs: list[dict], runner=None, progress=None, scheduler=None, workers=None) -> list[LipLaw]:
    """The lip law of each design (``{"cup", "model", "surface"}``), fitting the missing ones.

    Parameters
    ----------
    designs : list of dict
        As :func:`designs_of` returns.
    runner : cupmech.study.execute.Runner, optional
        Where the ANCF experiments run (default: a runner of ``scheduler`` / ``workers``, as
        :func:`cupmech.study.execute.make_runner`, made only when a fit runs and closed after).
    progress : bool, optional
        Progress bar on stderr (default: when stderr is a terminal).

    Returns
    -------
    list of LipLaw
        One per design, in order.
    """
    out: list[LipLaw | None] = []
    todo: dict[str, dict] = {}
    for ds in designs:
        cup, model, surface = ds["cup"], ds["model"], ds["surface"]
        if lip_fingerprint(cup, model, surface) == _table_fingerprint(model):
            out.append(LipLaw("default", model.reduced_lip.table))
            continue
        key = law_key(cup, model, surface)
        p = cached_table(key)
        if p.is_file():
            out.append(LipLaw(key, str(p), _record(str(p), p.stat().st_mtime) or {}))
        elif _failure(key):
            out.append(LipLaw(key, "", {}, failed=_failure(key)))
        else:
            todo.setdefault(key, ds)
            out.append(None)
    if todo:
        _fit_all(todo, runner, progress, scheduler, workers)
    res = []
    for ds, law in zip(designs, out):
        if law is None:
            key = law_key(ds["cup"], ds["model"], ds["surface"])
            p = cached_table(key)
            law = LipLaw(key, str(p), _record(str(p), p.stat().st_mtime) or {}, fitted_now=True) if p.is_file() \
                else LipLaw(key, "", {}, fitted_now=True, failed=_failure(key))
        res.append(law)
    return res


def _failure_path(key: str) -> Path:
    return cache_dir() / f"lip_{key}.failed.json"


def _failure(key: str) -> str:
    """Why the fit ``key`` failed ("" when it did not)."""
    p = _failure_path(key)
    return json.loads(p.read_text())["reason"] if p.is_file() else ""


def _write_failure(key: str, designs: dict, errors: list) -> None:
    """Record a fit whose ANCF experiments did not all converge (not tried again)."""
    from cupmech.study.store import atomic_write_text

    cache_dir().mkdir(parents=True, exist_ok=True)
    lip = lip_design(designs["cup"], designs["model"], designs["surface"])
    reason = (f"the ANCF lip ({_describe(designs['cup'], designs['surface'])}) does not converge in its "
              f"{'; '.join(errors)}")
    atomic_write_text(_failure_path(key), json.dumps({"key": key, "fit": FIT_VERSION, "reason": reason, "lip": lip}))


def _fit_all(todo: dict, runner, progress, scheduler, workers) -> None:
    import sys

    from tqdm import tqdm

    from cupmech.study.execute import make_runner

    tasks = [t for key, ds in todo.items() for t in fit_tasks(key, ds)]
    left = {key: sum(1 for t in tasks if t["key"] == key) for key in todo}
    got: dict[str, list] = {key: [] for key in todo}
    own = runner is None
    runner = runner or make_runner(scheduler, workers)
    bar = tqdm(total=len(tasks), desc=f"lip laws ({len(todo)})", unit="run", file=sys.stderr,
               disable=None if progress is None else not progress)

    def on_result(r):
        got[r["key"]].append(r)
        bar.update(1)
        if len(got[r["key"]]) == left[r["key"]]:
            errors = sorted({x["error"] for x in got[r["key"]] if "error" in x})
            if errors:
                _write_failure(r["key"], todo[r["key"]], errors)
            else:
                assemble_fit(r["key"], todo[r["key"]], got[r["key"]], cached_table(r["key"]))

    try:
        runner.run(tasks, on_result, fn=run_fit_task)
    finally:
        bar.close()
        if own:
            runner.close()
