"""The impact model's pneumatics: the shared :class:`PneumaticNetwork` (one pneumatic model).

* ``test_closed_form_*``: the lip check valve against isothermal closed forms;
* ``test_regression_*``: the fast scalar path ``advance`` against the validated ``step``;
* the reduced impact model really runs on the shared network.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cupmech.design import load_cup, load_pneumatics
from cupmech.errors import CupmechInputError
from cupmech.model.pneumatics import PneumaticNetwork

PN = load_pneumatics()
CUP = load_cup()
PA = PN.pump.ambient_pressure
VENT = 2.0 * math.pi * 0.015 * 1e-4


def _sealed(vent):
    net = PneumaticNetwork(PN, 1, 4e-6, cup=CUP, vent_area=vent)
    net.settle_line()
    return net


def test_closed_form_sealed_chamber_compression_without_vent_is_isothermal():
    """Trigger closed, no leak, no vent: the mass is kept, p V = const (isothermal)."""
    net = _sealed(0.0)
    net.advance(1e-4, [3e-6], [0.0], [0.0])
    assert net.pressures[1] == pytest.approx(PA * 4e-6 / 3e-6, rel=1e-12)


def test_closed_form_check_valve_vents_overpressure_only():
    """With the lip check valve a compressed sealed chamber vents to ambient (the lip lifts);
    an expanded one keeps its mass (the lip holds the lower inside pressure): p = p_a V0/V1."""
    net = _sealed(VENT)
    for _ in range(50):
        net.advance(1e-4, [3e-6], [0.0], [0.0])
    assert net.chamber_gauges()[0] == pytest.approx(0.0, abs=1.0)
    assert net.chamber_gauges()[0] >= -0.05        # from above, no overshoot beyond the tolerance
    net2 = _sealed(VENT)
    for _ in range(50):
        net2.advance(1e-4, [5e-6], [0.0], [0.0])
    assert net2.pressures[1] == pytest.approx(PA * 4e-6 / 5e-6, rel=1e-12)


def test_closed_form_check_valve_vent_flow_is_the_orifice_flow():
    """One implicit step from a small overpressure: the vented mass is h * mdot(p_new) through
    Cd_leak * vent_area (linear orifice branch below 100 Pa)."""
    from cupmech.model.pneumatics import orifice_mass_flow

    net = _sealed(VENT)
    v = 4e-6
    net.set_state([PA - PN.pump.max_vacuum, PA + 80.0], [v])
    m0 = net.masses[1]
    h = 1e-6
    net.advance(h, [v], [0.0], [0.0])
    p1 = net.pressures[1]
    mdot = orifice_mass_flow(p1, PA, VENT, PN.line.leak_discharge_coefficient, PN.line.temperature)
    assert m0 - net.masses[1] == pytest.approx(h * mdot, rel=1e-6)
    assert PA < p1 < PA + 80.0


def _inputs(k):
    rng = np.random.default_rng(k)
    n = 1 + k % 6
    v = rng.uniform(1e-6, 6e-6, n)
    gaps = np.where(rng.random(n) < 0.5, rng.uniform(0.0, 3e-4, n), 0.0)
    leaks = np.where(rng.random(n) < 0.5, rng.uniform(0.0, 2e-6, n), 0.0)
    return n, v, gaps, leaks


@pytest.mark.parametrize("k", range(6))
def test_regression_advance_equals_step(k):
    """The fast scalar path (end-of-step volumes, float lists) is the same backward-Euler step
    as the validated ``step`` (start volumes + rates), for 1-6 cups with open/closed triggers,
    leaks and the check valve, over a breathing-volume transient."""
    n, v0, gaps, leaks = _inputs(k)
    a = PneumaticNetwork(PN, n, v0, cup=CUP, vent_area=VENT)
    b = PneumaticNetwork(PN, n, v0, cup=CUP, vent_area=VENT)
    a.settle_line()
    b.settle_line()
    h = 2e-4
    v_prev = v0.copy()
    for i in range(200):
        v = v0 * (1.0 + 0.2 * math.sin(0.05 * i))
        a.advance(h, list(v), list(gaps), list(leaks), tol=1e-10)
        b.step(h, v_prev, (v - v_prev) / h, gaps, leaks)
        v_prev = v
    assert np.allclose(a.pressures, b.pressures, rtol=1e-9, atol=1e-6)
    assert a.chamber_gauges() == pytest.approx(list(b.chamber_gauge()), rel=1e-9, abs=1e-6)


@pytest.mark.parametrize("k", range(6))
def test_regression_fast_tolerance_stays_within_one_pascal(k):
    """The impact path uses advance's default Newton tolerance (1e-7 relative update): over
    the breathing transient its pressures stay within 1 Pa of the tight solution and the
    masses of the pump-off network are conserved to round-off."""
    n, v0, gaps, leaks = _inputs(k)
    a = PneumaticNetwork(PN, n, v0, cup=CUP, vent_area=VENT)
    b = PneumaticNetwork(PN, n, v0, cup=CUP, vent_area=VENT)
    c = PneumaticNetwork(PN, n, v0, cup=CUP, pump_on=False, p_line0=5e4)
    a.settle_line()
    b.settle_line()
    m0 = c.masses.sum()
    for i in range(200):
        v = list(v0 * (1.0 + 0.2 * math.sin(0.05 * i)))
        a.advance(2e-4, v, list(gaps), [0.0] * n)
        b.advance(2e-4, v, list(gaps), [0.0] * n, tol=1e-10)
        c.advance(2e-4, v, list(gaps), [0.0] * n)
        assert np.max(np.abs(a.pressures - b.pressures)) < 1.0
    assert c.masses.sum() / m0 - 1.0 == pytest.approx(0.0, abs=1e-12)


def test_vent_area_is_validated():
    with pytest.raises(CupmechInputError):
        PneumaticNetwork(PN, 1, 1e-6, cup=CUP, vent_area=-1.0)


def test_reduced_impact_runs_on_the_shared_network():
    from cupmech.model.impact import ImpactModel, ImpactSetup
    from cupmech.simulate.impact import load_impact_designs

    d = load_impact_designs("md_gripper.toml")
    # a floor, so that the system comes to rest on its cups within the dynamic phase (on the 70
    # deg surface the wheels roll to their stops and the neighbouring cups are still being
    # evacuated at its end)
    m = ImpactModel(ImpactSetup(phi_s=0.0, surface_speed=0.0, dv_ys=0.0, dv_zs=-0.5, phi_e=0.0, **d))
    assert isinstance(m.pneu, PneumaticNetwork)
    assert m.pneu.n == len(m.cups) == 6
    assert m.pneu.vent_area > 0.0
    assert m.pneu.line_gauge() == pytest.approx(-PN.pump.max_vacuum, rel=1e-9)
    rec = m.run()
    assert rec.held and rec.sealed_cups_end
    # the sealed cups (trigger open) follow the line: same gauge pressure, well evacuated
    gauges = dict(zip((c.name for c in m.cups), m.pneu.chamber_gauges()))
    for name in rec.sealed_cups_end:
        assert gauges[name] == pytest.approx(m.pneu.line_gauge(), abs=2e3)
        assert gauges[name] < -0.5 * PN.pump.max_vacuum


def test_stiff_unsealed_chamber_equilibrates_without_oscillation():
    """A cup lifted off the surface (leak = the whole mouth, 7e-4 m^2) after a 5 % compression:
    time constant ~1e-7 s << h; the safeguarded implicit step lands on ambient pressure at
    once, monotonically (plain Newton oscillates on the orifice's square-root law here)."""
    for comp in (0.95, 1.05, 1.5):
        net = _sealed(VENT)
        out = [net.advance(2e-4, [4e-6 / comp], [0.0], [7.07e-4])[0] for _ in range(3)]
        assert abs(out[0]) < 200.0 and abs(out[-1]) < 1.0, (comp, out)
        assert abs(out[1]) <= abs(out[0]) and abs(out[2]) <= abs(out[1])
        assert net.last_iterations < 20
