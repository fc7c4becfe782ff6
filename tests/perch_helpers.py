"""Helpers of the perch tests: a tiny perch study on a test-only analytic impact (fake_impact.py)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pandas as pd

FAKE_IMPACT = '''
MODEL_VERSION = "fake-perch-1"

def impact(gripper, *, phi_s, surface_speed, dv_ys, dv_zs, phi_e, fidelity="reduced", quadrotor=None,
           pneumatics=None, surface=None, model=None, overrides=None, seed=None):
    import math
    ok_v = -1.3 <= dv_zs <= -0.2 and -0.2 <= dv_ys <= 0.9
    ok_a = abs(phi_e) < math.radians(15)
    outcome, mode = ("success", "held") if ok_v and ok_a else (("a_failure", "no_seal") if not ok_a else ("v_failure", "bounce"))
    return {"outcome": outcome, "mode": mode, "peak_normal_force_N": 10.0 * abs(dv_zs), "wall_time_s": 0.0,
            "model_version": MODEL_VERSION, "mass": (overrides or {}).get("quadrotor:mass.system")}
'''


TEMPLATE = textwrap.dedent('''
    name = "@NAME@"
    seed = @SEED@
    l_zs = "calibrated"
    impact = "@IMPACT@"

    [flight]
    hold_time = { value = 0.5, unit = "s" }
    surface_noise = { value = 1, unit = "mm" }

    [start]
    y = { value = 0.0, unit = "m" }
    z = { value = 1.0, unit = "m" }

    [geometry.static]
    surface_y = { value = 2.0, unit = "m" }
    surface_z = { value = 1.2, unit = "m" }

    [geometry.backward]
    surface_y = { value = 4.0, unit = "m" }
    surface_z = { value = 1.2, unit = "m" }
    t_start = { value = -0.3, unit = "s" }

    [disturbances.start_y]
    dist = "normal"
    mean = 0.0
    std = 3.0
    unit = "cm"
    source = "assumed: start test"

    [disturbances.mass_scale]
    dist = "normal"
    mean = 1.0
    std = 0.01
    min = 0.95
    max = 1.05
    unit = "1"
    source = "assumed: test"

    [disturbances.surface_accel]
    dist = "uniform"
    low = 1.5
    high = 2.5
    unit = "m/s^2"
    source = "assumed: test"
    @EXTRA@

    [[configurations]]
    paper = "III:70:MD"
    gripper = "md_gripper"
    trials = @T0@

    [[configurations]]
    paper = "V:70:Conv"
    gripper = "conv_cups"
    trials = @T1@
''')


def study_text(name="tiny", seed=3, trials=(2, 2), impact="fake_impact.py:impact", extra=""):
    return (TEMPLATE.replace("@NAME@", name).replace("@SEED@", str(seed)).replace("@IMPACT@", impact)
            .replace("@EXTRA@", textwrap.dedent(extra)).replace("@T0@", str(trials[0])).replace("@T1@", str(trials[1])))


def write(tmp: Path, text: str, fname="study.toml") -> Path:
    (tmp / "fake_impact.py").write_text(FAKE_IMPACT)
    p = tmp / fname
    p.write_text(text)
    return p


def content(df: pd.DataFrame) -> pd.DataFrame:
    drop = [c for c in df.columns if c.endswith("wall_s") or c == "wall_time_s"]
    return df.drop(columns=drop).reset_index(drop=True)
