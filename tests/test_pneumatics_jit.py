"""The compiled pneumatic step kernels give the pure-Python results (cupmech/model/pneumatics/kernels.py).

The step solver of :class:`PneumaticNetwork` is a set of kernels compiled by Numba
(:mod:`cupmech.model._jit`). Here the same network is run once through the compiled kernels
and once through their Python source (``.py_func``), on a 3-chamber network with mixed
states: an open trigger on a sealed chamber, a closed trigger with a leak, a compressed chamber
venting through the lip check valve, and an unsealed chamber with an open trigger (the
safeguarded fallback of the arrow-head Newton step).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cupmech.design import load_cup, load_pneumatics
from cupmech.model import _jit
from cupmech.model import pneumatics as P
from cupmech.model.pneumatics import kernels as K

pytestmark = pytest.mark.skipif(not _jit.JIT_ENABLED, reason="Numba unavailable or CUPMECH_NO_JIT set")

PN = load_pneumatics()
CUP = load_cup()
PA = PN.pump.ambient_pressure
VENT = 2.0 * math.pi * 0.015 * 1e-4
KERNELS = ("_orifice_scalar", "_solve_chamber", "_pump_flow", "_commit", "_arrowhead", "_step_kernel")


def _run():
    """A few steps of ``advance`` and ``step`` through mixed states; the record of each step."""
    net = P.PneumaticNetwork(PN, 3, [3e-6, 4e-6, 2.5e-6], cup=CUP, vent_area=VENT,
                             p_chambers0=[PA, PA - 2e4, PA + 3e4])
    net.settle_line()
    out = []
    for i in range(24):
        v = [3e-6 * (1.0 + 0.1 * math.sin(0.4 * i)), 4e-6, 2.5e-6 * (1.0 - 0.01 * i)]
        gaps = [2e-4, 0.0, 3e-4 if i >= 12 else 0.0]
        leaks = [0.0, 1e-6, 1e-4 if i >= 16 else 0.0]
        if i % 3 == 2:
            net.step(2e-4, net.volumes, (np.array(v) - net.volumes) / 2e-4, gaps, leaks, substeps=2)
        else:
            net.advance(2e-4, v, gaps, leaks)
        out.append((net.masses, net.pressures, net.last_iterations))
    return out


def test_compiled_kernels_equal_python_kernels(monkeypatch):
    compiled = _run()              # compiles (or loads) the kernels first
    nested = []
    solve_py = K._solve_chamber.py_func

    def solve_counted(ci, mi, h, pl, gt, *args):
        if gt > 0.0:                        # an open chamber: only the nested fallback solves it
            nested.append(1)
        return solve_py(ci, mi, h, pl, gt, *args)

    for name in KERNELS:
        monkeypatch.setattr(K, name, getattr(K, name).py_func)
    monkeypatch.setattr(K, "_solve_chamber", solve_counted)
    python = _run()
    assert nested, "the scenario should exercise the safeguarded fallback"
    for (mc, pc, itc), (mp, pp, itp) in zip(compiled, python):
        np.testing.assert_allclose(mc, mp, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(pc, pp, rtol=1e-12, atol=0.0)
        assert itc == itp
    # the states are really mixed: the line at a vacuum, chamber 3 venting its overpressure
    # (trigger closed), then at ambient behind its open lip (trigger and leak open)
    g = np.array([r[1] for r in compiled]) - PA
    assert np.all(g[:, 0] < -4e4)
    assert g[0, 3] > 1e4 and 0.0 < g[11, 3] < 1e3
    assert np.all(np.abs(g[17:, 3]) < 100.0)
