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


def test_every_compiled_module_is_in_the_cache_key():
    """Modules that use ``njit`` are hashed into the cache key (a stale callee is never run)."""
    from pathlib import Path

    from cupmech.model import _jit

    here = Path(_jit.__file__).parent
    users = {p.relative_to(here).as_posix() for p in here.rglob("*.py")
             if "@njit" in p.read_text() or p.name == "_jit.py" or p.parent.name == "cup"}
    assert users <= set(_jit.KERNEL_MODULES)


def test_cache_with_a_stale_stamp_is_emptied(tmp_path, monkeypatch):
    from cupmech.model import _jit

    monkeypatch.setattr(_jit, "_checked", set())
    kept = tmp_path / "other.f-1.py311.nbi"
    stale = [tmp_path / "evaluate._evaluate-1.py311.nbi", tmp_path / "impact.prestep_kernel-2.py311.1.nbc"]
    for f in stale + [kept]:
        f.write_text("x")
    (tmp_path / _jit._STAMP).write_text("0" * 64)
    _jit._validate_cache(str(tmp_path))
    assert not any(f.exists() for f in stale) and kept.exists()
    assert (tmp_path / _jit._STAMP).read_text().strip() == _jit.kernel_source_hash()
    # a matching stamp leaves the cache alone (checked once per process and directory)
    monkeypatch.setattr(_jit, "_checked", set())
    stale[0].write_text("x")
    _jit._validate_cache(str(tmp_path))
    assert stale[0].exists()
