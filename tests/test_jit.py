"""The compiled per-step kernels (Numba) and the same source run as Python agree.

cupmech.model._jit compiles the cup-contact and pneumatic kernels when Numba is installed;
with ``CUPMECH_NO_JIT=1`` the same functions run as plain Python. One reduced impact at the
paper's condition (Sec. IV, Tables III-V: 70 deg, dV_Ys = 0.3, dV_Zs = -0.5 m/s, phi_e = 0) is
run both ways; the two must give the same outcome and the same metrics (a faithful
compilation: same operations in the same order, no fast-math).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

pytest.importorskip("exudyn")

_RUN = """
import json, math
from cupmech.model import _jit
from cupmech.simulate import simulate_impact
r = simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0)
d = r.to_dict()
d["jit"] = _jit.JIT_ENABLED
print(json.dumps(d))
"""

KEYS = ("peak_normal_force_N", "activation_time_s", "seal_time_s", "perch_time_s", "min_pressure_Pa",
        "slider_angle_max_deg", "sim_time_s")


def _run(no_jit: bool) -> dict:
    env = dict(os.environ)
    env.pop("CUPMECH_NO_JIT", None)
    if no_jit:
        env["CUPMECH_NO_JIT"] = "1"
    out = subprocess.run([sys.executable, "-c", _RUN], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_compiled_and_python_kernels_give_the_same_impact():
    pytest.importorskip("numba")
    jit, py = _run(False), _run(True)
    assert jit["jit"] and not py["jit"]
    assert (jit["outcome"], jit["mode"], jit["cup"], jit["steps"]) == (py["outcome"], py["mode"], py["cup"], py["steps"])
    for k in KEYS:
        assert jit[k] == pytest.approx(py[k], rel=1e-9), k
    assert jit["outcome"] == "success"
    assert math.isfinite(jit["min_pressure_Pa"]) and jit["min_pressure_Pa"] < -10e3
