"""Test-only stand-in for ``cupmech.simulate.simulate_impact`` (never shipped, never used by a study in studies/).

Analytic outcome regions shaped like the paper's (a feasible rectangle-ish region in
(ΔV_Zs, ΔV_Ys), an attitude window, the MD-Gripper wider than the Conv-Cups), metrics with
seeded noise so that seed handling is observable. ``CUPMECH_FAKE_SLEEP`` (seconds) slows each
call down for the kill/resume and speed-up tests; ``CUPMECH_FAKE_FAIL`` makes it raise for
ΔV_Zs > -0.05 m/s.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

MODEL_VERSION = "fake-1"


class _Result(dict):
    def to_dict(self):
        return dict(self)


def fake_simulator(gripper, *, phi_s, surface_speed, dv_ys, dv_zs, phi_e, fidelity="reduced", quadrotor=None,
                   pneumatics=None, surface=None, model=None, overrides=None, seed=None):
    import numpy as np

    t0 = time.perf_counter()
    sleep = float(os.environ.get("CUPMECH_FAKE_SLEEP", "0") or 0)
    if sleep > 0:
        time.sleep(sleep)
    if os.environ.get("CUPMECH_FAKE_FAIL") and dv_zs > -0.05:
        raise ValueError("fake simulator failure (CUPMECH_FAKE_FAIL)")
    overrides = overrides or {}
    md = Path(str(gripper)).stem.startswith("md")
    alpha_w = overrides.get("md_gripper:wheel.alpha_w", math.radians(30.0))
    r_h = overrides.get("ss_cup:trigger.r_h", 0.0065)
    # attitude window [rad]: wider for MD and growing with alpha_w; shifted by r_h
    lo, hi = (math.radians(-20.0) * alpha_w / math.radians(30), math.radians(31.0)) if md else \
        (math.radians(-6.0), math.radians(22.0))
    if md and fidelity == "full":
        # the fake "reference" disagrees with its surrogate on alpha_w: its lower edge moves the
        # other way (calibration verification test)
        lo = math.radians(-20.0) * (math.radians(60.0) - alpha_w) / math.radians(30)
    shift = (r_h - 0.0065) * 10.0
    lo, hi = lo + shift, hi + shift
    # velocity region [m/s]: bounce above |dv_zs| 1.0 + 0.1 sin(phi_s), no activation below 0.15
    z_lo = -1.0 - 0.1 * math.sin(phi_s) - (r_h - 0.0065) * 20
    z_hi = -0.15
    y_lo = -0.35 if md else -0.05
    y_hi = 0.75 + 0.1 * dv_zs if md else 0.45
    rng = np.random.default_rng(seed)
    force = 20.0 * abs(dv_zs) + 0.5 * rng.standard_normal()
    if not lo <= phi_e <= hi:
        outcome, mode = "a_failure", "collision" if abs(phi_e) > math.radians(40) else "no_seal"
    elif dv_zs > z_hi:
        outcome, mode = "v_failure", "no_activation"
    elif dv_zs < z_lo:
        outcome, mode = "v_failure", "bounce"
    elif not y_lo <= dv_ys <= y_hi:
        outcome, mode = "v_failure", "peel"
    else:
        outcome, mode = "success", "held"
    held = outcome == "success"
    return _Result(
        outcome=outcome, mode=mode, cup=(1 if md else 0) if held else None,
        peak_normal_force_N=float(force), activation_time_s=0.01 + 0.001 * rng.random() if held else math.nan,
        seal_time_s=0.02 if held else math.nan, min_pressure_Pa=-61.5e3 if held else -1.0e3,
        slider_angle_max_deg=float(math.degrees(phi_e) * 0.5) if md else 0.0,
        wall_time_s=time.perf_counter() - t0, model_version=MODEL_VERSION,
    )


def pid_simulator(gripper, **kwargs):
    """Reports the worker's process id (tests of worker recycling)."""
    return {"outcome": "success", "mode": "held", "pid": os.getpid(), "dv_zs": kwargs.get("dv_zs")}
