"""``report.md`` of a perch study, from its ``summary.json`` content (:func:`~cupmech.study.perch.statistics.summarize`).

Sections: success rates beside the paper's, the gripper comparison on identical flights, the
paper's analysis of the campaign (:func:`cupmech.study.campaign.campaign_markdown`), the
nominal flights, the spread of the state at contact, the disturbances and the run.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["write_report"]

_DEG = 180.0 / math.pi


def write_report(summary: dict, path) -> Path:
    """Write ``report.md`` from a :func:`~cupmech.study.perch.statistics.summarize` result; return its path."""
    from cupmech.study.store import atomic_write_text

    L = _header(summary["study"]) + _rates(summary) + _paired(summary)
    if summary.get("campaign"):
        from cupmech.study.campaign import campaign_markdown

        L += campaign_markdown(summary["campaign"], [Path(path).parent / p for p in summary.get("plots", [])],
                               Path(path).parent)
    L += _nominal(summary) + _spread(summary) + _disturbances(summary) + _run(summary)
    path = Path(path)
    atomic_write_text(path, "\n".join(L) + "\n")
    return path


def _pct(x):
    return "–" if x is None else f"{100 * x:.0f} %"


def _header(s: dict) -> list[str]:
    L = [f"# Perch Monte Carlo: {s['name']}", ""]
    if s["description"]:
        L += [s["description"], ""]
    return L + [
        f"Study `{s['path']}`, seed {s['seed']}, impact fidelity `{s['fidelity']}`, planner offset l_zs: "
        f"`{s['l_zs_mode']}`" + (f" minus {1e3 * s['l_zs_margin']:.0f} mm" if s.get("l_zs_margin") else "")
        + f", model version `{s['model_version']}`, {s['trials']} trials"
        + (f" ({s['trials_scale']} times each configuration's count)" if s.get("trials_scale", 1) > 1 else "") + ".", ""]


def _rates(summary: dict) -> list[str]:
    L = ["## Success rates", "",
         "Model: closed-loop flight with the declared disturbances -> state at contact -> simulated impact. "
         "Paper: Tables III-V. 95 % intervals: Wilson (rates), Newcombe hybrid score (difference).", "",
         "| configuration | ΔV_Ys, ΔV_Zs [m/s] | l_Zs paper / used [m] | ν_s [m/s] | paper | model [95 % CI] | model − paper [95 % CI] | failures (mode) | kind |",
         "|---|---|---|---|---|---|---|---|---|"]
    for k, e in summary["configurations"].items():
        L.append(_rate_row(k, e))
    tot = summary["total"]
    return L + ["", f"All configurations: {tot['successes']}/{tot['trials']} successes. Failures: `flight` = the flight "
                "never touched the surface (miss: no contact within hold_time after T; crash: fell below z = 0 first), "
                "counted as v_failure / no_activation; `impact` = the mode of the simulated impact.", ""]


def _rate_row(k: str, e: dict) -> str:
    m = e["model"]
    p = e.get("paper_rate")
    ptxt = f"{p['successes']}/{p['trials']} ({_pct(p['rate'])})" if p else "–"
    mtxt = (f"{m['successes']}/{m['trials']} ({_pct(m['rate'])}) [{_pct(m['wilson95'][0])}, {_pct(m['wilson95'][1])}]"
            if m["trials"] else "–")
    d = e.get("difference")
    dtxt = (f"{100 * d['model_minus_paper']:+.0f} pts [{100 * d['newcombe95'][0]:+.0f}, {100 * d['newcombe95'][1]:+.0f}]"
            + ("" if d["consistent"] else " **differs**")) if d else "–"
    fl = {k2: v for k2, v in m.get("flight_status", {}).items() if k2 != "contact"}
    im = dict(m.get("impact_modes", {}))
    parts = []
    if fl:
        parts.append("flight " + ", ".join(f"{a} {b}" for a, b in fl.items()))
    if im:
        parts.append("impact " + ", ".join(f"{a} {b}" for a, b in im.items()))
    fails = "; ".join(parts) or "none"
    return (f"| {k} | {e['dv_ys']:.2g}, {e['dv_zs']:.2g} | {e['l_zs_paper']:.3g} / {e['l_zs_used']:.3g} | "
            f"{e['surface_speed']:+.2f} | {ptxt} | {mtxt} | {dtxt} | {fails} | {e.get('kind', 'predicted')} |")


def _paired(summary: dict) -> list[str]:
    if not summary.get("paired"):
        return []
    L = ["### Gripper comparison on identical flights", "",
         "Trial i of both configurations flies the same disturbances to the same state at contact.", "",
         "| a | b | pairs | both succeed | only a | only b | neither | exact McNemar p |", "|---|---|---|---|---|---|---|---|"]
    for pc in summary["paired"]:
        flag = "" if pc["identical_flights"] else " (flights differ!)"
        L.append(f"| {pc['a']} | {pc['b']}{flag} | {pc['pairs']} | {pc['both']} | {pc['only_a']} | {pc['only_b']} | "
                 f"{pc['neither']} | {pc['mcnemar_p']:.3g} |")
    return L + [""]


def _nominal(summary: dict) -> list[str]:
    L = ["## Nominal flights (no disturbance)", "",
         "Tracking errors at the planned rendezvous time T with respect to the desired terminal state of the true "
         "surface (position along Y_s / Z_s, tangential / normal relative velocity, attitude), then the state reached "
         "at contact (the input of the impact) and the impact outcome.", "",
         "| configuration | l_Zs used [m] | flight | e_Ys, e_Zs [mm] | e_ΔV_Ys, e_ΔV_Zs [m/s] | φ_e at T [deg] | "
         "at contact: ΔV_Ys, ΔV_Zs [m/s], φ_e [deg] | impact | with the paper's l_Zs |",
         "|---|---|---|---|---|---|---|---|---|"]
    for k, e in summary["configurations"].items():
        n = e.get("nominal") or {}
        r = n.get("record") or {}

        def g(key, scale=1.0, fmt="{:+.0f}"):
            v = r.get(key)
            return "–" if v is None else fmt.format(v * scale)

        pap = n.get("paper_l_zs_flight") or {}
        ptxt = "–" if not pap else f"{pap.get('flight_status')} ({pap.get('outcome')})"
        L.append(f"| {k} | {n.get('l_zs_used', float('nan')):.3f} | {r.get('flight_status', '–')} | "
                 f"{g('e_ys', 1e3)}, {g('e_zs', 1e3)} | {g('e_dv_ys', 1, '{:+.2f}')}, {g('e_dv_zs', 1, '{:+.2f}')} | "
                 f"{g('e_phi_e', _DEG, '{:+.1f}')} | {g('dv_ys', 1, '{:+.2f}')}, {g('dv_zs', 1, '{:+.2f}')}, "
                 f"{g('phi_e', _DEG, '{:+.1f}')} | {r.get('outcome', '–')} / {r.get('mode', '–')} | {ptxt} |")
    return L


def _spread(summary: dict) -> list[str]:
    L = ["", "## Spread of the state at contact (trials that touched the surface)", "",
         "| configuration | n | ΔV_Ys mean ± sd [m/s] | ΔV_Zs mean ± sd [m/s] | φ_e mean ± sd [deg] | ν_s at contact [m/s] |",
         "|---|---|---|---|---|---|"]
    for k, e in summary["configurations"].items():
        a = e["at_contact"]

        def ms(x, fmt="{:+.2f}"):
            return "–" if not x else f"{fmt.format(x['mean'])} ± {abs(x['std']):.2f}"

        L.append(f"| {k} | {a['n']} | {ms(a['dv_ys'])} | {ms(a['dv_zs'])} | {ms(a['phi_e_deg'], '{:+.1f}')} | "
                 f"{ms(a['surface_speed'])} |")
    return L


def _disturbances(summary: dict) -> list[str]:
    L = ["", "## Disturbances", "", "| target | distribution | applies to | source |", "|---|---|---|---|"]
    for name, d in summary["disturbances"].items():
        p = ", ".join(f"{a}={b:g}" for a, b in d["params"].items() if math.isfinite(b))
        L.append(f"| {name} ({d['meaning']}) | {d['dist']}({p}) {d['unit']} | {d['applies_to']} | {d['source']} |")
    fl = summary["flight"]
    return L + ["", f"Flight: {', '.join(f'{k}={v}' for k, v in fl.items())}; start (y, z) = "
                f"({summary['start']['y']:.3g}, {summary['start']['z']:.3g}) m; surface geometry "
                + "; ".join(f"{m}: y={g['surface_y']:.3g} m, z={g['surface_z']:.3g} m, t_start={g['t_start']:.3g} s"
                            for m, g in summary["geometry"].items()) + ".", ""]


def _run(summary: dict) -> list[str]:
    run = summary.get("run") or {}
    if not run:
        return []
    return [f"Run: {run.get('n_simulated', 0)} trials simulated now, {run.get('n_reused', 0)} reused, on "
            f"{run.get('runner', '?')}, {run.get('wall_time_s', 0):.1f} s.", ""]
