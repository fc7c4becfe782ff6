"""``cupmech impact``: simulate one perch impact and print its outcome."""

from __future__ import annotations

import glob
import math
import os
import sys

from cupmech.cli._common import add_json_flag, check_impact_overrides, emit, finite_float, number_overrides

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser("impact", help="simulate one perch impact (Exudyn) and classify its outcome",
                              description="Simulate one planar perch impact and report the outcome "
                                          "(success / v_failure / a_failure / diverged) and why.")
    p.add_argument("--gripper", default="md_gripper.toml", help="gripper design file (default md_gripper.toml)")
    p.add_argument("--phi-s", type=finite_float("--phi-s", 0.0, 180.0), required=True, help="surface inclination [deg]")
    p.add_argument("--surface-speed", type=finite_float("--surface-speed", -20.0, 20.0), default=0.0,
                   help="surface velocity along global Y [m/s]")
    p.add_argument("--dv-ys", type=finite_float("--dv-ys", -10.0, 10.0), required=True,
                   help="tangential relative impact velocity [m/s]")
    p.add_argument("--dv-zs", type=finite_float("--dv-zs", -10.0, 10.0), required=True,
                   help="normal relative impact velocity [m/s] (negative = approaching)")
    p.add_argument("--phi-e", type=finite_float("--phi-e", -89.9, 89.9), required=True, help="attitude error [deg]")
    p.add_argument("--fidelity", choices=("reduced", "full"), default="reduced")
    p.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                   help="design override '<stem>:<section>.<key>=<SI number>' (repeatable), e.g. "
                        "surface:contact.mu=0.25 or md_gripper:wheel.spring_stiffness=200; the key's stem is a "
                        "design file's name (md_gripper, conv_cups, ss_cup, quadrotor, pneumatics, "
                        "surface_glass, model), the value in SI units")
    add_json_flag(p)
    p.set_defaults(func=run)


def _text(r) -> str:
    def f(x, unit, scale=1.0, fmt="{:.4g}"):
        return "-" if x is None else fmt.format(x * scale) + f" {unit}"

    lines = [
        f"outcome: {r.outcome} ({r.mode})",
        f"cup: {r.cup or '-'}",
        f"peak normal force: {f(r.peak_normal_force_N, 'N')}",
        f"activation time: {f(r.activation_time_s, 'ms', 1e3)} after first contact",
        f"seal time: {f(r.seal_time_s, 'ms', 1e3)} after first contact",
        f"perch time: {f(r.perch_time_s, 'ms', 1e3)} after first contact",
        f"stall time (motors cut, attitude hold): {f(r.stall_time_s, 'ms', 1e3)} after first contact",
        f"airframe leaning on the surface: {f(r.lean_time_s, 'ms', 1e3)} after first contact",
        f"min pressure: {f(r.min_pressure_Pa, 'kPa', 1e-3)}",
        f"slider angle max: {f(r.slider_angle_max_deg, 'deg')}",
        f"simulated {f(r.sim_time_s, 'ms', 1e3)} in {r.steps} steps, wall {f(r.wall_time_s, 'ms', 1e3)} ({r.fidelity}, {r.model_version})",
    ]
    return "\n".join(lines)


def kernels_cold(fidelity: str = "reduced") -> bool:
    """True when this impact will compile the Numba kernels (no valid on-disk cache).

    The compilation takes 10-20 s on a 2-core machine, once per machine and source version; a
    user who is not told takes the first call for a hang.
    """
    from cupmech.model import _jit

    if not _jit.JIT_ENABLED:
        return False
    here = os.path.dirname(os.path.abspath(_jit.__file__))
    module = "lip_loads" if fidelity == "full" else "impact"
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:  # Numba mirrors the source tree below NUMBA_CACHE_DIR
        return not glob.glob(os.path.join(root, "**", f"{module}.*.nbi"), recursive=True)
    cache = os.path.join(here, "__pycache__")
    try:
        with open(os.path.join(cache, "cupmech-kernels.sha256")) as f:
            if f.read().strip() != _jit.kernel_source_hash():
                return True
    except OSError:
        return True
    return not glob.glob(os.path.join(cache, f"{module}.*.nbi"))


def run(args) -> int:
    from cupmech.simulate import simulate_impact

    overrides = number_overrides(args.override)
    check_impact_overrides(args.gripper, overrides)  # before the kernels load: one line, exit 2
    if kernels_cold(args.fidelity):
        print("cupmech: compiling kernels (first run only, 10-20 s)...", file=sys.stderr, flush=True)
    r = simulate_impact(args.gripper, phi_s=math.radians(args.phi_s), surface_speed=args.surface_speed,
                        dv_ys=args.dv_ys, dv_zs=args.dv_zs, phi_e=math.radians(args.phi_e),
                        fidelity=args.fidelity, overrides=overrides or None)
    emit(r, args.json, lambda: _text(r))
    return 0
