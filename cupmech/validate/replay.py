"""Replay of the reduced lips along the full model's own cup trajectories (a cup-level fidelity check).

Outcome agreement (:mod:`cupmech.validate.agreement`) says *whether* the reduced model decides
an impact as the full model does; this says *where its cup differs* once the motion is the
same. Each selected impact is run with the full model (ANCF lips), recording every step of every
cup: its mouth centre and tilt in the surface frame, its chamber vacuum and seal, and its ANCF
lips' contact (normal force, x-force and moment per side). The reduced lips
(:func:`cupmech.model.cup.evaluate_cup`, trigger and holder rim kept out of the way) are then
driven along each recorded trajectory with the recorded vacuum, and compared step by step:

* the lips' normal force and moment about the mouth centre while the full cup is sealed under
  more than 5 kPa (mean and rms error; the median reduced/full moment ratio where
  ``|M_full| > 50 N mm``);
* per edge, for tilted cups (> 3 deg): the force and the lever arm about the axis of the low
  edge (the one with the larger full force) and the high edge, by tilt band;
* the seal: steps where the full cup is sealed and the replayed one is not, and each first
  opening after a seal, reduced against full (earlier / later by more than 1 ms, or only one
  of them opens);
* the chamber: the replayed reduced chamber volume over the full model's (ANCF lips plus the
  trigger cup) while both are sealed, and each one's growth since the seal closed (a shut
  chamber's passive vacuum follows ``p V = const``).

The replay carries the reduced lip's own state (friction anchors, swing), so an
early opening is one that the reduced lip makes on the full model's motion -- not a
consequence of a different trajectory. Variants of the reduced lip are replayed with
``model:reduced_lip.KEY=VALUE`` overrides on the same recorded trajectories (the cache) in
seconds. Only the MD-Gripper and Conv-Cups points of the agreement runs' sets are used.
"""

from __future__ import annotations

import json
import math
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from cupmech.validate._result import Result, stem_paths, table, write_json, write_text
from cupmech.validate.points import stored_sets

__all__ = ["Replay", "lip_replay", "select_points", "record", "replay", "summarize", "cache_file"]

#: recorded per cup (history keys ``<cup>:<key>``), the columns of a cache file's cup array
KEYS = ("cx", "cy", "tilt", "gauge", "sealed", "lip_fn_pos", "lip_fx_pos", "lip_m0_pos", "lip_fn_neg",
        "lip_fx_neg", "lip_m0_neg", "volume")
#: vacuum [Pa] above which a full cup counts as sealed under load
_SEALED_DP = 5e3
#: reduced lip constants per (gripper, overrides), built once per process
_LIPS: dict = {}


def select_points(sources, select: str, extra: int, seed: int) -> list:
    """The points to replay: every disagreement of the runs ``sources`` (``select="disagreements"``,
    plus ``extra`` agreeing points drawn with ``seed``), or every point (``select="all"``)."""
    dis, agree = [], []
    for src in sources:
        meta, sets = stored_sets(Path(src))
        for sd, rows in sets.items():
            for r in rows:
                p = {"set": int(sd), "gripper": r["gripper"], "index": int(r["index"]), "phi_s_deg": meta["phi_s_deg"],
                     "dv_ys": r["dv_ys"], "dv_zs": r["dv_zs"], "phi_e_deg": r["phi_e_deg"],
                     "lip_elements": meta.get("lip_elements") or 0, "full_outcome": r["full_outcome"],
                     "reduced_outcome": r["reduced_outcome"]}
                (dis if r["reduced_outcome"] != r["full_outcome"] else agree).append(p)
    pts = dis + agree if select == "all" else list(dis)
    if select != "all" and extra:
        pts += random.Random(seed).sample(agree, min(extra, len(agree)))
    return pts


def _key(p) -> str:
    return f"{p['set']}_{p['gripper']}_{p['index']:03d}"


def cache_file(p, cache) -> Path:
    """The cache file of point ``p`` (``SET_GRIPPER_INDEX.npz``)."""
    return Path(cache) / f"{_key(p)}.npz"


def record(p, cache) -> str:
    """Run one point with the full model, every step recorded, into the cache; returns the file.

    A point already in the cache is not re-run; a file appears only when complete, so an
    interrupted run resumes where it stopped.
    """
    import numpy as np

    from cupmech.simulate import simulate_impact

    out = cache_file(p, cache)
    if out.exists():
        return str(out)
    ov = {"model:lip.elements": p["lip_elements"]} if p["lip_elements"] else None
    a = simulate_impact(f"{p['gripper']}.toml", phi_s=math.radians(p["phi_s_deg"]), dv_ys=p["dv_ys"], dv_zs=p["dv_zs"],
                        phi_e=math.radians(p["phi_e_deg"]), fidelity="full", overrides=ov, record=True, record_every=1)
    h = a.history
    cups = sorted({k.split(":")[0] for k in h if ":" in k and not k.startswith("slider")})
    arr = {c: np.stack([np.asarray(h[f"{c}:{k}"], dtype=float) for k in KEYS], axis=1) for c in cups}
    tmp = out.with_suffix(".tmp.npz")
    np.savez(tmp, cups=np.array(cups), point=json.dumps(p), outcome=a.outcome, **{f"c_{c}": arr[c] for c in cups},
             t=np.asarray(h["t"]))
    tmp.replace(out)
    return str(out)


def _replay_lips(gripper: str, overrides):
    """The reduced cup of ``gripper`` (impact constants, its lips only) with the model
    ``overrides``, and its contact parameters ``(mu, kt, ct, roughness)``."""
    from cupmech.design.overrides import override
    from cupmech.model.cup import cup_constants
    from cupmech.model.lipfit import lips_only
    from cupmech.simulate.impact import load_impact_designs

    d = load_impact_designs(f"{gripper}.toml")
    model, surf = d["model"], d["surface"]
    if overrides:       # model options may be words (override() validates them against the schema)
        model = override(model, {k.split(":", 1)[1]: v for k, v in overrides.items()})
    c = lips_only(cup_constants(d["gripper"].cup, model, m_ref=d["quad"].mass.system / 4.0))
    return c, (surf.contact.mu, model.contact.stiffness, model.contact.damping, surf.contact.roughness_gap)


def _edge_sample(tilt, cx, fn_p, fn_m, m0_p, m0_m, s, C) -> tuple:
    """``(tilt [deg], low edge (F_full, arm_full, F_red, arm_red), high edge (...))``; lever arms
    about the cup axis [m]. The full model's side +1 is the reduced edge 0."""
    xp = (m0_p - cx * fn_p) / fn_p
    xm = (m0_m - cx * fn_m) / fn_m
    e = [(fn_p, abs(xp), s[C.S_FN_EDGE0], abs(s[C.S_XA0] - cx)),
         (fn_m, abs(xm), s[C.S_FN_EDGE1], abs(s[C.S_XA1] - cx))]
    lo, hi = (e[0], e[1]) if fn_p > fn_m else (e[1], e[0])
    return (abs(math.degrees(tilt)), *lo, *hi)


def _replay_cup(cup, B, t, c, contact, out: dict, point_key: str) -> None:
    """Drive the reduced lips ``c`` along one recorded cup ``B`` (columns :data:`KEYS`) and add the
    comparison samples, seal counts and first openings to ``out``."""
    from cupmech.model import cup as C
    from cupmech.model.cup import CupState, evaluate_cup

    mu, kt, ct, rough = contact
    cx, cy, tl, gauge, sealed = B[:, 0], B[:, 1], B[:, 2], B[:, 3], B[:, 4] > 0.5
    fn_p, fx_p, m0_p, fn_m, fx_m, m0_m = (B[:, i] for i in range(5, 11))
    vol = B[:, 11]
    if max(fn_p.max(), fn_m.max()) < 1.0:
        return
    st = CupState(c.open_volume())
    v_seal = None
    was_f = was_r = False
    open_f = open_r = None
    for i in range(1, len(t)):
        dt = t[i] - t[i - 1]
        if dt <= 0.0:
            continue
        dp = max(-gauge[i], 0.0)
        st.dp = dp
        vcx = (cx[i] - cx[i - 1]) / dt
        fx_r, _, m, fn = evaluate_cup(c, st, cx[i], cy[i], math.sin(tl[i]), -math.cos(tl[i]), cx[i], cy[i],
                                      vcx, (cy[i] - cy[i - 1]) / dt, (tl[i] - tl[i - 1]) / dt,
                                      mu, kt, ct, 0.0, rough, dt)
        s = st.s
        # the full lips' moment about the mouth centre: M0 - C x F (F = (fx, fn), surface normal y)
        m_full = (m0_p[i] + m0_m[i]) - cx[i] * (fn_p[i] + fn_m[i]) + cy[i] * (fx_p[i] + fx_m[i])
        f_full = fn_p[i] + fn_m[i]
        on_f = bool(sealed[i]) and dp > _SEALED_DP
        if on_f and st.sealed and vol[i] > 0.0:
            if v_seal is None:
                v_seal = (st.volume, vol[i])
            out["volumes"].append((st.volume / vol[i], (st.volume / v_seal[0]) / (vol[i] / v_seal[1])))
        elif not sealed[i]:
            v_seal = None
        if on_f:
            out["seal_steps"] += 1
            out["seal_mismatch"] += int(not st.sealed)
            if f_full > 1.0 or fn > 1.0:
                out["samples"].append((fn, f_full, m, m_full))
                # tangential: the lips' x-force on the cup and its share of the Coulomb limit
                fx_f = fx_p[i] + fx_m[i]
                out["tangential"].append((fx_r, fx_f, abs(fx_r) / max(mu * fn, 1e-9),
                                          abs(fx_f) / max(mu * f_full, 1e-9), vcx))
            if abs(math.degrees(tl[i])) > 3.0 and st.sealed and min(fn_p[i], fn_m[i]) > 0.5:
                out["edges"].append(_edge_sample(tl[i], cx[i], fn_p[i], fn_m[i], m0_p[i], m0_m[i], s, C))
        if was_f and not sealed[i] and open_f is None:
            open_f = float(t[i])
        if was_r and not st.sealed and open_r is None:
            open_r = float(t[i])
        was_f = was_f or on_f
        was_r = was_r or (st.sealed and dp > _SEALED_DP)
    if open_f is not None or open_r is not None:
        out["openings"].append({"point": point_key, "cup": str(cup), "full_s": open_f, "reduced_s": open_r})


def replay(path, overrides=None) -> dict:
    """Replay every cup of one recorded impact (a cache file); returns the comparison samples and openings."""
    import numpy as np

    z = np.load(path)
    p = json.loads(str(z["point"]))
    key = (p["gripper"], json.dumps(overrides, sort_keys=True))
    if key not in _LIPS:
        _LIPS[key] = _replay_lips(p["gripper"], overrides)
    c, contact = _LIPS[key]
    out = {"samples": [], "edges": [], "openings": [], "volumes": [], "tangential": [], "seal_steps": 0,
           "seal_mismatch": 0}
    for cup in z["cups"]:
        _replay_cup(cup, z[f"c_{cup}"], z["t"], c, contact, out, _key(p))
    return out


def _stack(results, key: str, width: int):
    import numpy as np

    return (np.array([x for r in results for x in r[key]]) if any(r[key] for r in results)
            else np.zeros((0, width)))


def _p10_50_90(a) -> list:
    import numpy as np

    return [float(np.percentile(a, x)) for x in (10, 50, 90)]


def _openings(op) -> dict:
    import numpy as np

    both = [o["reduced_s"] - o["full_s"] for o in op if o["full_s"] is not None and o["reduced_s"] is not None]
    return {"both": len(both), "reduced_earlier_1ms": int(sum(d < -1e-3 for d in both)),
            "reduced_later_1ms": int(sum(d > 1e-3 for d in both)),
            "median_reduced_minus_full_ms": float(1e3 * np.median(both)) if both else None,
            "only_full": int(sum(o["reduced_s"] is None for o in op)),
            "only_reduced": int(sum(o["full_s"] is None for o in op))}


def _force_moment(S, out: dict) -> None:
    """Normal force [N] and moment [N mm] errors of the samples ``(F_red, F_full, M_red, M_full)``."""
    import numpy as np

    dF, dM = S[:, 0] - S[:, 1], S[:, 2] - S[:, 3]
    big = np.abs(S[:, 3]) > 0.05
    out["force_N"] = {"full_mean": float(S[:, 1].mean()), "err_mean": float(dF.mean()),
                      "err_rms": float(np.sqrt((dF ** 2).mean()))}
    out["moment_Nmm"] = {"full_abs_mean": float(1e3 * np.abs(S[:, 3]).mean()), "err_mean": float(1e3 * dM.mean()),
                         "err_rms": float(1e3 * np.sqrt((dM ** 2).mean())),
                         "ratio_median": float(np.median(S[big, 2] / S[big, 3])) if big.any() else None}


def _tangential(T) -> dict:
    """Tangential force errors [N] and Coulomb shares of ``(Ft_red, Ft_full, share_red, share_full, v_x)``."""
    import numpy as np

    dT = T[:, 0] - T[:, 1]
    slide = np.abs(T[:, 4]) > 0.05          # the cup sliding faster than 5 cm/s on the surface

    def q(a):
        return _p10_50_90(a) if len(a) else None

    return {"full_abs_mean": float(np.abs(T[:, 1]).mean()), "err_mean": float(dT.mean()),
            "err_rms": float(np.sqrt((dT ** 2).mean())),
            "coulomb_share_reduced_p10_50_90": q(T[:, 2]), "coulomb_share_full_p10_50_90": q(T[:, 3]),
            "sliding_coulomb_share_reduced_p10_50_90": q(T[slide, 2]),
            "sliding_coulomb_share_full_p10_50_90": q(T[slide, 3]), "sliding_steps": int(slide.sum())}


def _edge_bands(E) -> list:
    """Median edge forces [N] and lever arms [mm] of the low and high edge per tilt band [deg]."""
    import numpy as np

    def side(r, j):
        return {"force_full": float(np.median(r[:, j])), "force_reduced": float(np.median(r[:, j + 2])),
                "arm_full_mm": float(1e3 * np.median(r[:, j + 1])), "arm_reduced_mm": float(1e3 * np.median(r[:, j + 3]))}

    bands = []
    for a, b in ((3, 10), (10, 20), (20, 40)):
        m = (E[:, 0] >= a) & (E[:, 0] < b) if len(E) else np.zeros(0, bool)
        if m.any():
            r = E[m]
            bands.append({"tilt_deg": [a, b], "n": int(m.sum()), "low": side(r, 1), "high": side(r, 5)})
    return bands


def summarize(results) -> dict:
    """Summary of the replays (:func:`replay` of each impact): seal, openings, force, moment,
    tangential force, edges by tilt and chamber volume; see the module docstring."""
    S, E = _stack(results, "samples", 4), _stack(results, "edges", 9)
    out = {"impacts": len(results), "samples": int(len(S)),
           "seal_steps": int(sum(r["seal_steps"] for r in results)),
           "seal_mismatch_steps": int(sum(r["seal_mismatch"] for r in results)),
           "openings": _openings([o for r in results for o in r["openings"]])}
    if len(S):
        _force_moment(S, out)
    T = _stack(results, "tangential", 5)
    if len(T):
        out["tangential_N"] = _tangential(T)
    out["edges_by_tilt"] = _edge_bands(E)
    V = _stack(results, "volumes", 2)
    if len(V):
        out["chamber"] = {"volume_ratio_p10_50_90": _p10_50_90(V[:, 0]), "growth_ratio_p10_50_90": _p10_50_90(V[:, 1]),
                          "n": int(len(V))}
    return out


def _text_forces(s: dict) -> list:
    lines = []
    if "force_N" in s:
        f, m = s["force_N"], s["moment_Nmm"]
        lines.append(f"- lip normal force: error mean {f['err_mean']:+.2f} N, rms {f['err_rms']:.2f} N (full mean "
                     f"{f['full_mean']:.1f} N)")
        lines.append(f"- lip moment about the mouth centre: error mean {m['err_mean']:+.1f} N mm, rms {m['err_rms']:.1f} "
                     f"N mm (full |M| mean {m['full_abs_mean']:.1f}); median ratio reduced/full {m['ratio_median']:.2f}")
    if "tangential_N" in s:
        t = s["tangential_N"]
        cr, cf = t["coulomb_share_reduced_p10_50_90"], t["coulomb_share_full_p10_50_90"]
        sr, sf = t["sliding_coulomb_share_reduced_p10_50_90"], t["sliding_coulomb_share_full_p10_50_90"]
        lines.append(f"- lip tangential force: error mean {t['err_mean']:+.2f} N, rms {t['err_rms']:.2f} N (full |F_t| "
                     f"mean {t['full_abs_mean']:.2f} N); share of the Coulomb limit |F_t| / (mu F_n), median (10-90 %): "
                     f"reduced {cr[1]:.2f} ({cr[0]:.2f}-{cr[2]:.2f}), full {cf[1]:.2f} ({cf[0]:.2f}-{cf[2]:.2f})"
                     + (f"; while the cup slides (> 5 cm/s, {t['sliding_steps']} steps): reduced {sr[1]:.2f}, full "
                        f"{sf[1]:.2f}" if sr else ""))
    return lines


def _text_chamber_edges(s: dict) -> list:
    lines = []
    if "chamber" in s:
        v, g = s["chamber"]["volume_ratio_p10_50_90"], s["chamber"]["growth_ratio_p10_50_90"]
        lines.append(f"- chamber while both sealed: volume reduced/full {v[1]:.2f} (10-90 %: {v[0]:.2f}-{v[2]:.2f}); "
                     f"growth since the seal closed, reduced/full {g[1]:.2f} ({g[0]:.2f}-{g[2]:.2f})")
    for b in s["edges_by_tilt"]:
        lo, hi = b["low"], b["high"]
        lines.append(f"- tilt {b['tilt_deg'][0]}-{b['tilt_deg'][1]} deg ({b['n']} steps): low edge "
                     f"{lo['force_reduced']:.2f} / {lo['force_full']:.2f} N at {lo['arm_reduced_mm']:.1f} / "
                     f"{lo['arm_full_mm']:.1f} mm, high edge {hi['force_reduced']:.2f} / {hi['force_full']:.2f} N at "
                     f"{hi['arm_reduced_mm']:.1f} / {hi['arm_full_mm']:.1f} mm (reduced / full)")
    return lines


def summary_text(s: dict, label: str) -> str:
    """The markdown section of a replay summary."""
    o = s["openings"]
    med = o["median_reduced_minus_full_ms"]
    lines = [f"### {label}", "",
             f"- impacts {s['impacts']}, compared steps {s['samples']}",
             f"- seal: full sealed, replay not: {s['seal_mismatch_steps']} of {s['seal_steps']} steps",
             f"- first openings: both {o['both']} (reduced earlier by > 1 ms: {o['reduced_earlier_1ms']}, later: "
             f"{o['reduced_later_1ms']}, median reduced - full " + (f"{med:+.1f} ms" if med is not None else "-") + "), "
             f"only the full cup opens {o['only_full']}, only the replay {o['only_reduced']}"]
    return "\n".join(lines + _text_forces(s) + _text_chamber_edges(s)) + "\n"


@dataclass(frozen=True)
class Replay(Result):
    """The reduced lips replayed along recorded full-model impacts (:func:`lip_replay`).

    Attributes
    ----------
    summary : dict
        :func:`summarize`, with the ``overrides``, ``sources`` and ``select`` of the replay.
    openings : list of dict
        Every cup's first opening after a seal, full and reduced [s].
    """

    summary: dict
    openings: list

    @property
    def label(self) -> str:
        ov = self.summary.get("overrides") or {}
        return "reduced lips " + (", ".join(f"{k}={v}" for k, v in ov.items()) or "as in the design files")

    def to_pandas(self):
        """One row per first opening."""
        return table(self.openings)

    def text(self) -> str:
        return summary_text(self.summary, self.label)

    def write(self, out) -> tuple[Path, Path]:
        """Write ``OUT.json`` and ``OUT.md`` (each atomically)."""
        js, md = stem_paths(out)
        write_json(js, self.to_dict())
        write_text(md, self.text())
        return js, md


def _record_all(todo, cache, workers: int, progress: bool) -> None:
    """Record the points ``todo`` with the full model in a spawned process pool."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.time()
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as ex:
        for k, f in enumerate(ex.map(record, todo, [str(cache)] * len(todo)), 1):
            if progress:
                print(f"  [{k}/{len(todo)}] recorded {Path(f).name} ({time.time() - t0:.0f} s)", file=sys.stderr,
                      flush=True)


def lip_replay(sources, select: str = "disagreements", extra: int = 0, gripper: str | None = None, seed: int = 1,
               workers: int = 2, cache="out/lip_replay", overrides=None, progress: bool = True) -> Replay:
    """Record the selected impacts with the full model (once, into ``cache``) and replay the reduced lips.

    Parameters
    ----------
    sources : sequence of path-like
        Agreement runs' JSONs.
    select : {"disagreements", "all"}
        The points replayed (:func:`select_points`).
    extra : int
        With ``"disagreements"``: this many agreeing points too.
    gripper : str, optional
        Only this gripper (``md_gripper`` / ``conv_cups``).
    seed : int
        Seed of the draw of the agreeing points.
    workers : int
        Worker processes of the recording.
    cache : path-like
        Folder of the recorded full impacts (reused; an interrupted recording resumes).
    overrides : dict, optional
        ``{"model:reduced_lip.KEY": value}`` for the replayed lips.
    progress : bool
        One line per recorded impact on stderr.
    """
    ov = dict(overrides or {})
    pts = [p for p in select_points(sources, select, extra, seed) if gripper in (None, p["gripper"])]
    Path(cache).mkdir(parents=True, exist_ok=True)
    todo = [p for p in pts if not cache_file(p, cache).exists()]
    if todo:
        _record_all(todo, cache, workers, progress)
    res = [replay(str(cache_file(p, cache)), ov) for p in pts]
    s = summarize(res)
    s["overrides"], s["sources"], s["select"] = ov, list(sources), select
    return Replay(summary=s, openings=[o for r in res for o in r["openings"]])
