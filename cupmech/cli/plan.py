"""``cupmech plan``: minimum terminal time and terminal state of a perch (paper Sec. III).

    cupmech plan --scenario FILE.json [--json]
    cupmech plan --batch FILE.csv [--json]

A scenario is the quadrotor state now and the surface state now; the surface moves at constant
velocity. Fields (JSON keys / CSV columns), SI units except the inclination:

    y0, z0 [m], vy0, vz0 [m/s], ay0, az0 [m/s^2]      quadrotor state (velocities and
                                                       accelerations default to 0 in JSON)
    ys, zs [m], vys, vzs [m/s]                         surface state (velocities default to 0)
    phi_s_deg [deg]                                    surface inclination, in [0, 180]
    dv_ys, dv_zs [m/s], l_zs [m]                       perching conditions (Eqs. 17-19); may be
                                                       omitted (JSON) or left empty (CSV) when
                                                       --summary/--design give them

Output per scenario: ``T`` [s] (null when infeasible), ``terminal`` (y, z, vy, vz, ay, az),
``feasible``, ``solve_time_s``, ``limits`` (m, J, d_s, F_max, z_min, z_max, v_min, v_max, g as
used), plus ``status`` (``found``, ``stopped`` = T below --t-stop, ``infeasible``) and
``method``; an infeasible scenario also gets ``binding`` (:func:`cupmech.planner.search.binding_limit`:
the limit that keeps the closest trajectory of the search range infeasible). ``--batch`` prints a JSON array in input order. All rows are validated before any
output; a bad field gives one line naming it and its range, exit code 2.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from cupmech.cli._common import add_json_flag, emit, finite_float
from cupmech.errors import CupmechInputError

__all__ = ["register", "run", "FIELDS", "solve_scenario"]

#: scenario fields: (allowed range, unit, default when omitted in JSON or None = required)
FIELDS = {
    "y0": ((-1000.0, 1000.0), "m", None),
    "z0": ((-1000.0, 1000.0), "m", None),
    "vy0": ((-20.0, 20.0), "m/s", 0.0),
    "vz0": ((-20.0, 20.0), "m/s", 0.0),
    "ay0": ((-50.0, 50.0), "m/s^2", 0.0),
    "az0": ((-50.0, 50.0), "m/s^2", 0.0),
    "ys": ((-1000.0, 1000.0), "m", None),
    "zs": ((-1000.0, 1000.0), "m", None),
    "vys": ((-10.0, 10.0), "m/s", 0.0),
    "vzs": ((-10.0, 10.0), "m/s", 0.0),
    "phi_s_deg": ((0.0, 180.0), "deg", None),
    "dv_ys": ((-5.0, 5.0), "m/s", None),
    "dv_zs": ((-5.0, 5.0), "m/s", None),
    "l_zs": ((0.0, 2.0), "m", None),
}
_CONDITION_FIELDS = ("dv_ys", "dv_zs", "l_zs")

#: what the planner's limits are (``--help`` epilog; the same text is in the README)
LIMITS_HELP = (
    "Limits (the quadrotor design file, geometry/quadrotor.toml [limits], as used in the output's 'limits'): "
    "F_max [N] is the upper bound of each rotor pair's lift F1, F2 (paper Eq. 12; the lower bound is 0). "
    "It is derived, not printed in the paper: Sec. III-D puts the terminal thrust m g (Eq. 16) in the middle "
    "of the collective range, so F1 + F2 in [0, 2 m g] and F_max = m g = 0.945 kg x 9.8 m/s^2 = 9.26 N "
    "(collective 0-18.5 N). z_min, z_max [m] bound the height and v_min, v_max [m/s] both velocity "
    "components (Eq. 11). An infeasible scenario names the limit that binds (z_min, z_max, v_min, v_max, "
    "F_min = a lift below 0, F_max) on the trajectory of the search range that comes closest to feasible."
)


def register(sub) -> None:
    p = sub.add_parser(
        "plan", help="minimum-time perching trajectory for one scenario or a batch",
        description="Minimum terminal time T and terminal state of a perch (paper Sec. III, Algorithm 1). "
                    "A scenario is a JSON object of the fields " + ", ".join(FIELDS) + " (SI units, phi_s_deg in "
                    "degrees; example studies/scenario_example.json); dv_ys, dv_zs, l_zs may come from a map's "
                    "summary.json instead (--summary, --design).",
        epilog=LIMITS_HELP)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--scenario", metavar="FILE.json", help="one scenario as a JSON object")
    src.add_argument("--batch", metavar="FILE.csv", help="CSV with columns " + ",".join(FIELDS))
    p.add_argument("--quadrotor", metavar="FILE", default=None,
                   help="quadrotor design (default geometry/quadrotor.toml)")
    p.add_argument("--method", choices=("fast", "alg1"), default="fast",
                   help="fast batched search (default) or the literal Algorithm 1")
    p.add_argument("--t-stop", type=finite_float("--t-stop", 0.0, 10.0), default=0.4, metavar="S",
                   help="stop threshold [s] of Algorithm 1 (default 0.4); a smaller T gives status 'stopped'")
    p.add_argument("--summary", metavar="FILE", default=None,
                   help="summary.json of 'cupmech map' giving dv_ys, dv_zs, l_zs when not in the scenario")
    p.add_argument("--design", metavar="NAME", default=None,
                   help="design key in --summary: the gripper's name, e.g. MD-Gripper or Conv-Cups "
                        "(the keys under \"designs\" in summary.json)")
    add_json_flag(p)
    p.set_defaults(func=run)


def _validate(raw: dict, where: str, allow_missing_conditions: bool, is_csv: bool) -> dict:
    unknown = sorted(set(raw) - set(FIELDS))
    if unknown:
        raise CupmechInputError(f"{where}: unknown field {unknown[0]!r} (allowed: {', '.join(FIELDS)})")
    out = {}
    for name, ((lo, hi), unit, default) in FIELDS.items():
        v = raw.get(name)
        if isinstance(v, str):
            v = v.strip()
            if v == "":
                v = None
        if v is None:
            if name in _CONDITION_FIELDS and allow_missing_conditions:
                out[name] = None
                continue
            if default is None or is_csv:
                hint = " (or give --summary and --design)" if name in _CONDITION_FIELDS else ""
                raise CupmechInputError(f"{where}: field {name!r} missing; a number in [{lo}, {hi}] {unit}{hint}")
            v = default
        if isinstance(v, bool):
            raise CupmechInputError(f"{where}: field {name!r} must be a number in [{lo}, {hi}] {unit}, got {v!r}")
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise CupmechInputError(f"{where}: field {name!r} must be a number in [{lo}, {hi}] {unit}, got {v!r}") from None
        if not (math.isfinite(x) and lo <= x <= hi):
            raise CupmechInputError(f"{where}: field {name!r} must be a finite number in [{lo}, {hi}] {unit}, got {v!r}")
        out[name] = x
    return out


def _read_scenario(path: str, allow_missing: bool) -> list[dict]:
    p = Path(path)
    try:
        raw = json.loads(p.read_text())
    except FileNotFoundError:
        raise CupmechInputError(f"{p}: scenario file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CupmechInputError(f"{p}: not a JSON scenario ({str(exc).splitlines()[0]})") from None
    if not isinstance(raw, dict):
        raise CupmechInputError(f"{p}: a scenario must be a JSON object with the fields {', '.join(FIELDS)}")
    return [_validate(raw, str(p), allow_missing, is_csv=False)]


def _read_batch(path: str, allow_missing: bool) -> list[dict]:
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise CupmechInputError(f"{p}: batch file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CupmechInputError(f"{p}: not a readable CSV ({str(exc).splitlines()[0]})") from None
    reader = csv.DictReader(text.splitlines())
    cols = [c.strip() for c in (reader.fieldnames or [])]
    if not cols:
        raise CupmechInputError(f"{p}: empty CSV; header must be {','.join(FIELDS)}")
    missing = [c for c in FIELDS if c not in cols]
    if missing:
        raise CupmechInputError(f"{p}: missing column {missing[0]!r} (header must contain {','.join(FIELDS)})")
    rows = []
    for i, row in enumerate(reader, start=1):
        if None in row:
            raise CupmechInputError(f"{p} row {i} (line {i + 1}): more cells than columns")
        clean = {k.strip(): v for k, v in row.items()}
        if any(v is None for v in clean.values()):
            raise CupmechInputError(f"{p} row {i} (line {i + 1}): fewer cells than columns")
        rows.append(_validate(clean, f"{p} row {i} (line {i + 1})", allow_missing, is_csv=True))
    if not rows:
        raise CupmechInputError(f"{p}: no data rows")
    return rows


def solve_scenario(sc: dict, limits, method: str = "fast", t_stop: float = 0.4, conditions_for=None) -> dict:
    """Plan one validated scenario; returns the output object of ``cupmech plan``.

    ``conditions_for(phi_s)`` supplies :class:`TerminalConditions` for missing conditions.
    """
    from cupmech.planner import QuadState, SurfacePrediction, TerminalConditions, plan

    phi_s = math.radians(sc["phi_s_deg"])
    if any(sc[k] is None for k in _CONDITION_FIELDS):
        base = conditions_for(phi_s)
        cond = TerminalConditions(*(base.to_dict()[k] if sc[k] is None else sc[k] for k in _CONDITION_FIELDS))
    else:
        cond = TerminalConditions(sc["dv_ys"], sc["dv_zs"], sc["l_zs"])
    S0 = QuadState(sc["y0"], sc["z0"], sc["vy0"], sc["vz0"], sc["ay0"], sc["az0"])
    pred = SurfacePrediction(sc["ys"], sc["zs"], sc["vys"], sc["vzs"], phi_s)
    res = plan(S0, pred, cond, limits, method=method, t_stop=t_stop)
    binding = None
    if not res.feasible:
        from cupmech.planner.search import binding_limit

        binding = binding_limit(S0, pred, cond, limits)
    return {
        "T": res.T if res.feasible else None,
        "terminal": res.terminal.to_dict() if (res.feasible and res.terminal is not None) else None,
        "feasible": res.feasible,
        "solve_time_s": res.solve_time_s,
        "limits": limits.to_dict(),
        "status": res.status,
        "method": res.method,
        "conditions": cond.to_dict(),
        "binding": binding,
    }


def infeasible_text(b: dict | None) -> str:
    """One line: why no T was found, naming the binding limit of :func:`binding_limit`'s result."""
    if b is None:
        return "infeasible (no T in the search range)"
    if b["feasible"]:  # the search's own test missed a T that the dense scan passes
        return f"infeasible for the search (no T on its grid passes; T = {b['T']:.2f} s passes on a finer scan)"
    what = {"z_min": ("z falls to", "below"), "z_max": ("z rises to", "above"),
            "v_min": ("a velocity reaches", "below"), "v_max": ("a velocity reaches", "above"),
            "F_min": ("a rotor-pair lift falls to", "below"), "F_max": ("a rotor-pair lift reaches", "above")}
    verb, side = what[b["limit"]]
    lim = "0 (lift >= 0)" if b["limit"] == "F_min" else f"{b['limit']} = {b['bound']:g} {b['unit']}"
    others = [k for k in b["violated"] if k != b["limit"]]
    also = f"; also violated there: {', '.join(others)}" if others else ""
    return (f"infeasible: limit {b['limit']} binds (no T in 0-10 s passes; closest at T = {b['T']:.2f} s, where "
            f"{verb} {b['worst']:.3g} {b['unit']}, {side} {lim}{also})")


def _text_one(o: dict) -> str:
    if not o["feasible"]:
        return f"{infeasible_text(o.get('binding'))}  solve {o['solve_time_s'] * 1e3:.2f} ms"
    t = o["terminal"]
    return (f"T = {o['T']:.3f} s  [{o['status']}, {o['method']}]  solve {o['solve_time_s'] * 1e3:.2f} ms\n"
            f"terminal: y {t['y']:.4f} m, z {t['z']:.4f} m, vy {t['vy']:.4f} m/s, vz {t['vz']:.4f} m/s, "
            f"ay {t['ay']:.4f} m/s^2, az {t['az']:.4f} m/s^2")


def run(args) -> int:
    from cupmech.design import load_quadrotor
    from cupmech.planner import PlannerLimits, terminal_conditions_from_summary

    if (args.summary is None) != (args.design is None):
        raise CupmechInputError("--summary and --design must be given together")
    allow_missing = args.summary is not None
    scenarios = _read_scenario(args.scenario, allow_missing) if args.scenario else _read_batch(args.batch, allow_missing)
    limits = PlannerLimits.from_design(load_quadrotor(args.quadrotor))

    cache: dict = {}

    def conditions_for(phi_s):
        if phi_s not in cache:
            cache[phi_s] = terminal_conditions_from_summary(args.summary, args.design, phi_s)
        return cache[phi_s]

    if allow_missing:  # resolve every summary lookup before planning: nothing half-written
        for sc in scenarios:
            if any(sc[k] is None for k in _CONDITION_FIELDS):
                conditions_for(math.radians(sc["phi_s_deg"]))
    out = [solve_scenario(sc, limits, args.method, args.t_stop, conditions_for) for sc in scenarios]
    if args.scenario:
        emit(out[0], args.json, text=lambda: _text_one(out[0]))
    else:
        def table():
            lines = [f"{'#':>4} {'T [s]':>8} {'status':>10} {'solve [ms]':>10}"]
            for i, o in enumerate(out, start=1):
                T = f"{o['T']:.3f}" if o["T"] is not None else "-"
                why = f"  {o['binding']['limit']} binds" if o.get("binding") else ""
                lines.append(f"{i:>4} {T:>8} {o['status']:>10} {o['solve_time_s'] * 1e3:>10.2f}{why}")
            return "\n".join(lines)
        emit(out, args.json, text=table)
    return 0
