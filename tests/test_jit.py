"""The compiled per-step kernels (Numba) and the same source run as Python agree.

cupmech.model._jit compiles the cup-contact and pneumatic kernels when Numba is installed;
with ``CUPMECH_NO_JIT=1`` the same functions run as plain Python. One reduced impact at the
paper's condition (Sec. IV, Tables III-V: 70 deg, dV_Ys = 0.3, dV_Zs = -0.5 m/s, phi_e = 0) is
run both ways; the two must give the same outcome and the same metrics (a faithful
compilation: same operations in the same order, no fast-math).

The two differ in rounding only (1e-12 relative in the first step's chamber pressure), which
stays at rounding level with ``model.reduced_lip.free_edge_gap = "rest"``: there the metrics
are compared at 1e-9. With the default ``"steepened"`` the chamber's vacuum steepens the free
lip and so narrows its own leak (the self-sealing feedback of Sec. II-A), which amplifies the
rounding to 7e-5 in the largest slider angle and two steps in the run's length (measured,
impact-0.12.0): there the outcome must be the same and the metrics within 1e-3.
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
import json, math, sys
from cupmech.design import load_model_params
from cupmech.model import _jit
from cupmech.simulate import simulate_impact
m = load_model_params()
m = m.model_copy(update={"reduced_lip": m.reduced_lip.model_copy(update={"free_edge_gap": sys.argv[1]})})
r = simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, model=m)
d = r.to_dict()
d["jit"] = _jit.JIT_ENABLED
print(json.dumps(d))
"""

KEYS = ("peak_normal_force_N", "activation_time_s", "seal_time_s", "perch_time_s", "min_pressure_Pa",
        "slider_angle_max_deg", "sim_time_s")


def _run(no_jit: bool, free_edge_gap: str) -> dict:
    env = dict(os.environ)
    env.pop("CUPMECH_NO_JIT", None)
    if no_jit:
        env["CUPMECH_NO_JIT"] = "1"
    out = subprocess.run([sys.executable, "-c", _RUN, free_edge_gap], env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("free_edge_gap, rel", [("rest", 1e-9), ("steepened", 1e-3)])
def test_compiled_and_python_kernels_give_the_same_impact(free_edge_gap, rel):
    pytest.importorskip("numba")
    jit, py = _run(False, free_edge_gap), _run(True, free_edge_gap)
    assert jit["jit"] and not py["jit"]
    assert (jit["outcome"], jit["mode"], jit["cup"]) == (py["outcome"], py["mode"], py["cup"])
    if free_edge_gap == "rest":
        assert jit["steps"] == py["steps"]
    else:
        assert abs(jit["steps"] - py["steps"]) <= 0.01 * jit["steps"]
    for k in KEYS:
        # the run's length within the steps' 1 % above (it ends at rest, a threshold crossing)
        assert jit[k] == pytest.approx(py[k], rel=rel if k != "sim_time_s" or free_edge_gap == "rest" else 1e-2), k
    assert jit["outcome"] == "success"
    assert math.isfinite(jit["min_pressure_Pa"]) and jit["min_pressure_Pa"] < -10e3
