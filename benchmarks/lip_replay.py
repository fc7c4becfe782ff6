"""Replay the reduced lips along the full model's own cup trajectories (a cup-level fidelity check).

Outcome agreement (``fidelity_agreement.py``) says *whether* the reduced model decides an impact
as the full model does; this says *where its cup differs* once the motion is the same. Each
selected impact is run with the full model (ANCF lips), recording every step of every cup: its
mouth centre and tilt in the surface frame, its chamber vacuum and seal, and its ANCF lips'
contact (normal force, x-force and moment per side). The reduced lips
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
  chamber's passive vacuum follows ``p V = const``); beside it the same with the reduced
  volume times the ANCF lips' static collapse under the vacuum (lip table ``volume_ratio`` at
  the cup's compression and the recorded vacuum, the ratio ``chamber_volume = "vacuum_table"``
  applies to the cone).

The replay carries the reduced lip's own state (friction anchors, return branch, swing), so an
early opening is one that the reduced lip makes on the full model's motion -- not a
consequence of a different trajectory. Variants of the reduced lip are replayed with
``--override model:reduced_lip.KEY=VALUE`` on the same recorded trajectories (``--cache``)
in seconds.

Run: ``python benchmarks/lip_replay.py --from benchmarks/results/fidelity.json --select
disagreements --extra 24 --cache out/lip_replay --out benchmarks/results/lip_replay``
(records the impacts once, ~10 s each on 2 workers), then e.g. ``--override
model:reduced_lip.hysteresis=ancf_return`` to compare. Only MD-Gripper and Conv-Cups points of
the JSON's sets are used.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

#: recorded per cup (history keys ``<cup>:<key>``)
_KEYS = ("cx", "cy", "tilt", "gauge", "sealed", "lip_fn_pos", "lip_fx_pos", "lip_m0_pos", "lip_fn_neg",
         "lip_fx_neg", "lip_m0_neg", "volume")


def _points(sources, select: str, extra: int, seed: int):
    from fidelity_agreement import _stored_sets

    dis, agree = [], []
    for src in sources:
        meta, sets = _stored_sets(Path(src))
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


def _record(p, cache: str) -> str:
    """Run one point with the full model, every step recorded; returns the cache file."""
    from cupmech.simulate import simulate_impact

    out = Path(cache) / f"{_key(p)}.npz"
    if out.exists():
        return str(out)
    ov = {"model:lip.elements": p["lip_elements"]} if p["lip_elements"] else None
    a = simulate_impact(f"{p['gripper']}.toml", phi_s=math.radians(p["phi_s_deg"]), dv_ys=p["dv_ys"], dv_zs=p["dv_zs"],
                        phi_e=math.radians(p["phi_e_deg"]), fidelity="full", overrides=ov, record=True, record_every=1)
    h = a.history
    cups = sorted({k.split(":")[0] for k in h if ":" in k and not k.startswith("slider")})
    arr = {"t": np.asarray(h["t"])}
    for c in cups:
        arr[c] = np.stack([np.asarray(h[f"{c}:{k}"], dtype=float) for k in _KEYS], axis=1)
    tmp = out.with_suffix(".tmp.npz")
    np.savez(tmp, cups=np.array(cups), point=json.dumps(p), outcome=a.outcome, **{f"c_{c}": arr[c] for c in cups},
             t=arr["t"])
    tmp.replace(out)            # finished files only: an interrupted run resumes where it stopped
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


def replay(path: str, overrides=None, _cache={}) -> dict:
    """Replay every cup of one recorded impact; returns the comparison samples and openings."""
    from cupmech.model import cup as C
    from cupmech.model.cup import CupState, evaluate_cup, lip_table

    z = np.load(path)
    p = json.loads(str(z["point"]))
    key = (p["gripper"], json.dumps(overrides, sort_keys=True))
    if key not in _cache:
        _cache[key] = _replay_lips(p["gripper"], overrides)
    c, (mu, kt, ct, rough) = _cache[key]
    t = z["t"]
    tab = lip_table()
    vr_d, vr_dp, vr = np.asarray(tab[0]), np.asarray(tab[3]), np.asarray(tab[5]) if tab[5] else None
    out = {"samples": [], "edges": [], "openings": [], "volumes": [], "tangential": [], "seal_steps": 0,
           "seal_mismatch": 0}
    for cup in z["cups"]:
        B = z[f"c_{cup}"]
        cx, cy, tl, gauge, sealed = B[:, 0], B[:, 1], B[:, 2], B[:, 3], B[:, 4] > 0.5
        fn_p, fx_p, m0_p, fn_m, fx_m, m0_m = (B[:, i] for i in range(5, 11))
        vol = B[:, 11]
        if max(fn_p.max(), fn_m.max()) < 1.0:
            continue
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
            on_f = bool(sealed[i]) and dp > 5e3
            if on_f and st.sealed and vol[i] > 0.0:
                if v_seal is None:
                    v_seal = (st.volume, vol[i])
                r = 1.0
                if vr is not None:        # the static collapse ratio at this compression and vacuum
                    col = [float(np.interp(s[C.S_DEPTH], vr_d, vr[m])) for m in range(len(vr_dp))]
                    r = float(np.interp(dp, vr_dp, col))
                out["volumes"].append((st.volume / vol[i], (st.volume / v_seal[0]) / (vol[i] / v_seal[1]),
                                       r * st.volume / vol[i]))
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
                    # full side +1 is the reduced edge 0; lever arms about the axis
                    xp = (m0_p[i] - cx[i] * fn_p[i]) / fn_p[i]
                    xm = (m0_m[i] - cx[i] * fn_m[i]) / fn_m[i]
                    e = [(fn_p[i], abs(xp), s[C.S_FN_EDGE0], abs(s[C.S_XA0] - cx[i])),
                         (fn_m[i], abs(xm), s[C.S_FN_EDGE1], abs(s[C.S_XA1] - cx[i]))]
                    lo, hi = (e[0], e[1]) if fn_p[i] > fn_m[i] else (e[1], e[0])
                    out["edges"].append((abs(math.degrees(tl[i])), *lo, *hi))
            if was_f and not sealed[i] and open_f is None:
                open_f = float(t[i])
            if was_r and not st.sealed and open_r is None:
                open_r = float(t[i])
            was_f = was_f or on_f
            was_r = was_r or (st.sealed and dp > 5e3)
        if open_f is not None or open_r is not None:
            out["openings"].append({"point": _key(p), "cup": str(cup), "full_s": open_f, "reduced_s": open_r})
    return out


def summarize(results) -> dict:
    S = np.array([x for r in results for x in r["samples"]]) if any(r["samples"] for r in results) else np.zeros((0, 4))
    E = np.array([x for r in results for x in r["edges"]]) if any(r["edges"] for r in results) else np.zeros((0, 9))
    op = [o for r in results for o in r["openings"]]
    both = [o["reduced_s"] - o["full_s"] for o in op if o["full_s"] is not None and o["reduced_s"] is not None]
    out = {"impacts": len(results), "samples": int(len(S)),
           "seal_steps": int(sum(r["seal_steps"] for r in results)),
           "seal_mismatch_steps": int(sum(r["seal_mismatch"] for r in results)),
           "openings": {"both": len(both), "reduced_earlier_1ms": int(sum(d < -1e-3 for d in both)),
                        "reduced_later_1ms": int(sum(d > 1e-3 for d in both)),
                        "median_reduced_minus_full_ms": float(1e3 * np.median(both)) if both else None,
                        "only_full": int(sum(o["reduced_s"] is None for o in op)),
                        "only_reduced": int(sum(o["full_s"] is None for o in op))}}
    if len(S):
        dF, dM = S[:, 0] - S[:, 1], S[:, 2] - S[:, 3]
        big = np.abs(S[:, 3]) > 0.05
        out["force_N"] = {"full_mean": float(S[:, 1].mean()), "err_mean": float(dF.mean()), "err_rms": float(np.sqrt((dF ** 2).mean()))}
        out["moment_Nmm"] = {"full_abs_mean": float(1e3 * np.abs(S[:, 3]).mean()), "err_mean": float(1e3 * dM.mean()),
                             "err_rms": float(1e3 * np.sqrt((dM ** 2).mean())),
                             "ratio_median": float(np.median(S[big, 2] / S[big, 3])) if big.any() else None}
    T = np.array([x for r in results for x in r["tangential"]]) if any(r["tangential"] for r in results) \
        else np.zeros((0, 5))
    if len(T):
        dT = T[:, 0] - T[:, 1]
        slide = np.abs(T[:, 4]) > 0.05          # the cup sliding faster than 5 cm/s on the surface
        q = lambda a: [float(np.percentile(a, x)) for x in (10, 50, 90)] if len(a) else None      # noqa: E731
        out["tangential_N"] = {"full_abs_mean": float(np.abs(T[:, 1]).mean()), "err_mean": float(dT.mean()),
                               "err_rms": float(np.sqrt((dT ** 2).mean())),
                               "coulomb_share_reduced_p10_50_90": q(T[:, 2]), "coulomb_share_full_p10_50_90": q(T[:, 3]),
                               "sliding_coulomb_share_reduced_p10_50_90": q(T[slide, 2]),
                               "sliding_coulomb_share_full_p10_50_90": q(T[slide, 3]), "sliding_steps": int(slide.sum())}
    bands = []
    for a, b in ((3, 10), (10, 20), (20, 40)):
        m = (E[:, 0] >= a) & (E[:, 0] < b) if len(E) else np.zeros(0, bool)
        if m.any():
            r = E[m]
            bands.append({"tilt_deg": [a, b], "n": int(m.sum()),
                          "low": {"force_full": float(np.median(r[:, 1])), "force_reduced": float(np.median(r[:, 3])),
                                  "arm_full_mm": float(1e3 * np.median(r[:, 2])), "arm_reduced_mm": float(1e3 * np.median(r[:, 4]))},
                          "high": {"force_full": float(np.median(r[:, 5])), "force_reduced": float(np.median(r[:, 7])),
                                   "arm_full_mm": float(1e3 * np.median(r[:, 6])), "arm_reduced_mm": float(1e3 * np.median(r[:, 8]))}})
    out["edges_by_tilt"] = bands
    V = np.array([x for r in results for x in r["volumes"]]) if any(r["volumes"] for r in results) else np.zeros((0, 3))
    if len(V):
        q = lambda a: [float(np.percentile(a, x)) for x in (10, 50, 90)]      # noqa: E731
        out["chamber"] = {"volume_ratio_p10_50_90": q(V[:, 0]), "growth_ratio_p10_50_90": q(V[:, 1]),
                          "collapsed_volume_ratio_p10_50_90": q(V[:, 2]), "n": int(len(V))}
    return out


def _text(s: dict, label: str) -> str:
    o = s["openings"]
    med = o["median_reduced_minus_full_ms"]
    lines = [f"### {label}", "",
             f"- impacts {s['impacts']}, compared steps {s['samples']}",
             f"- seal: full sealed, replay not: {s['seal_mismatch_steps']} of {s['seal_steps']} steps",
             f"- first openings: both {o['both']} (reduced earlier by > 1 ms: {o['reduced_earlier_1ms']}, later: "
             f"{o['reduced_later_1ms']}, median reduced - full " + (f"{med:+.1f} ms" if med is not None else "-") + "), "
             f"only the full cup opens {o['only_full']}, only the replay {o['only_reduced']}"]
    if "force_N" in s:
        f, m = s["force_N"], s["moment_Nmm"]
        lines.append(f"- lip normal force: error mean {f['err_mean']:+.2f} N, rms {f['err_rms']:.2f} N (full mean {f['full_mean']:.1f} N)")
        lines.append(f"- lip moment about the mouth centre: error mean {m['err_mean']:+.1f} N mm, rms {m['err_rms']:.1f} N mm "
                     f"(full |M| mean {m['full_abs_mean']:.1f}); median ratio reduced/full {m['ratio_median']:.2f}")
    if "tangential_N" in s:
        t = s["tangential_N"]
        cr, cf = t["coulomb_share_reduced_p10_50_90"], t["coulomb_share_full_p10_50_90"]
        sr, sf = t["sliding_coulomb_share_reduced_p10_50_90"], t["sliding_coulomb_share_full_p10_50_90"]
        lines.append(f"- lip tangential force: error mean {t['err_mean']:+.2f} N, rms {t['err_rms']:.2f} N (full |F_t| mean "
                     f"{t['full_abs_mean']:.2f} N); share of the Coulomb limit |F_t| / (mu F_n), median (10-90 %): reduced "
                     f"{cr[1]:.2f} ({cr[0]:.2f}-{cr[2]:.2f}), full {cf[1]:.2f} ({cf[0]:.2f}-{cf[2]:.2f})"
                     + (f"; while the cup slides (> 5 cm/s, {t['sliding_steps']} steps): reduced {sr[1]:.2f}, full {sf[1]:.2f}"
                        if sr else ""))
    if "chamber" in s:
        v, g = s["chamber"]["volume_ratio_p10_50_90"], s["chamber"]["growth_ratio_p10_50_90"]
        lines.append(f"- chamber while both sealed: volume reduced/full {v[1]:.2f} (10-90 %: {v[0]:.2f}-{v[2]:.2f}); "
                     f"growth since the seal closed, reduced/full {g[1]:.2f} ({g[0]:.2f}-{g[2]:.2f}); with the ANCF "
                     f"lips' static collapse under the vacuum {s['chamber']['collapsed_volume_ratio_p10_50_90'][1]:.2f}")
    for b in s["edges_by_tilt"]:
        lo, hi = b["low"], b["high"]
        lines.append(f"- tilt {b['tilt_deg'][0]}-{b['tilt_deg'][1]} deg ({b['n']} steps): low edge {lo['force_reduced']:.2f} / "
                     f"{lo['force_full']:.2f} N at {lo['arm_reduced_mm']:.1f} / {lo['arm_full_mm']:.1f} mm, high edge "
                     f"{hi['force_reduced']:.2f} / {hi['force_full']:.2f} N at {hi['arm_reduced_mm']:.1f} / "
                     f"{hi['arm_full_mm']:.1f} mm (reduced / full)")
    return "\n".join(lines) + "\n"


def _parse_override(kv: str):
    k, _, v = kv.partition("=")
    if not k.startswith("model:") or not v:
        raise SystemExit(f"lip_replay: --override needs model:SECTION.KEY=VALUE, got {kv!r}")
    try:
        return k, float(v)
    except ValueError:
        return k, v


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--from", dest="sources", nargs="+", required=True, metavar="JSON", help="fidelity_agreement results")
    ap.add_argument("--select", choices=("disagreements", "all"), default="disagreements")
    ap.add_argument("--extra", type=int, default=0, help="with --select disagreements: this many agreeing points too")
    ap.add_argument("--gripper", default=None, help="only this gripper (md_gripper / conv_cups)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cache", default="out/lip_replay", help="directory of the recorded full impacts (reused)")
    ap.add_argument("--override", action="append", default=[], help="model:reduced_lip.KEY=VALUE for the replayed lips")
    ap.add_argument("--out", default=None, help="write STEM.json and STEM.md")
    a = ap.parse_args(argv)
    pts = [p for p in _points(a.sources, a.select, a.extra, a.seed) if a.gripper in (None, p["gripper"])]
    Path(a.cache).mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    todo = [p for p in pts if not (Path(a.cache) / f"{_key(p)}.npz").exists()]
    if todo:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=a.workers, mp_context=mp.get_context("spawn")) as ex:
            for k, f in enumerate(ex.map(_record, todo, [a.cache] * len(todo)), 1):
                print(f"  [{k}/{len(todo)}] recorded {Path(f).name} ({time.time() - t0:.0f} s)", flush=True)
    ov = dict(_parse_override(x) for x in a.override)
    res = [replay(str(Path(a.cache) / f"{_key(p)}.npz"), ov) for p in pts]
    s = summarize(res)
    s["overrides"], s["sources"], s["select"] = ov, a.sources, a.select
    label = "reduced lips " + (", ".join(f"{k}={v}" for k, v in ov.items()) or "as in the design files")
    print(_text(s, label))
    if a.out:
        Path(a.out).with_suffix(".json").write_text(json.dumps({"summary": s, "openings": [o for r in res for o in r["openings"]]}, indent=1))
        Path(a.out).with_suffix(".md").write_text(_text(s, label))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
