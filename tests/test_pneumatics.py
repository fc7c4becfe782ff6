"""Lumped pneumatics (cupmech/model/pneumatics/, cupmech/physics/pneumatic_laws.py).

* ``test_closed_form_*``: orifice flow vs the textbook, pump curve;
* ``test_validation_*``: pump-down to the shut-off vacuum (the calibration target -61.5 kPa of
  Sec. IV-A), its time constant;
* ``test_conservation_*``: mass bookkeeping without pump;
* ``test_convergence_*``: step-size convergence of ``step`` with the rate asserted;
* ``test_stiff_*``: robustness of the implicit step for stiff small volumes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cupmech.design import load_cup, load_pneumatics
from cupmech.errors import CupmechInputError
from cupmech.model.pneumatics import (
    CRITICAL_RATIO, GAMMA_AIR, R_AIR, PneumaticNetwork, orifice_mass_flow,
    orifice_mass_flow_derivatives, pump_volume_flow, trigger_area,
)

PN = load_pneumatics()
CUP = load_cup()
T = PN.line.temperature
PA = PN.pump.ambient_pressure


# ----------------------------------------------------------------------------- closed forms
def test_closed_form_choked_flow_matches_textbook_constant():
    """Choked air flow: mdot = 0.0404 A p0 / sqrt(T0) (SI; Anderson, Modern Compressible Flow)."""
    A, p0 = 1e-6, 2e5
    m = orifice_mass_flow(p0, 0.3 * p0, A, 1.0, T)
    # the textbook gives the constant to 3 digits (0.0404 s K^0.5 / m for air)
    assert m == pytest.approx(0.0404 * A * p0 / math.sqrt(T), rel=1e-3)
    g = GAMMA_AIR
    exact = math.sqrt(g / R_AIR * (2 / (g + 1)) ** ((g + 1) / (g - 1)))
    assert m == pytest.approx(exact * A * p0 / math.sqrt(T), rel=1e-12)
    # independent of the downstream pressure below the critical ratio
    for x in (0.0, 0.2, 0.5, CRITICAL_RATIO):
        assert orifice_mass_flow(p0, x * p0, A, 1.0, T) == pytest.approx(m, rel=1e-12)
    assert CRITICAL_RATIO == pytest.approx(0.52828, abs=1e-5)


def test_closed_form_subsonic_flow_matches_energy_equation():
    """Unchoked: mdot = Cd A rho_e u_e with isentropic exit state T_e = T0 x^((g-1)/g),
    u_e = sqrt(2 cp (T0 - T_e)), rho_e = p_e / (R T_e) (derived independently here)."""
    cd, A, p0 = 0.6, 1.5e-6, PA
    g = GAMMA_AIR
    cp = g * R_AIR / (g - 1)
    for x in (0.6, 0.8, 0.95, 0.99):
        pe = x * p0
        te = T * x ** ((g - 1) / g)
        ue = math.sqrt(2 * cp * (T - te))
        ref = cd * A * pe / (R_AIR * te) * ue
        assert orifice_mass_flow(p0, pe, A, cd, T) == pytest.approx(ref, rel=1e-10)
        # reverse flow is antisymmetric
        assert orifice_mass_flow(pe, p0, A, cd, T) == pytest.approx(-ref, rel=1e-10)
    # continuous at the critical ratio
    lo = orifice_mass_flow(p0, (CRITICAL_RATIO - 1e-9) * p0, A, cd, T)
    hi = orifice_mass_flow(p0, (CRITICAL_RATIO + 1e-9) * p0, A, cd, T)
    assert hi == pytest.approx(lo, rel=1e-6)


def test_closed_form_orifice_derivatives_match_finite_differences():
    A, cd = 1e-6, 0.6
    for p1, p2 in [(1e5, 4e4), (1e5, 8e4), (6e4, 1e5), (1e5, 0.99995e5)]:
        m, d1, d2 = orifice_mass_flow_derivatives(p1, p2, A, cd, T)
        e = 1e-3
        fd1 = (orifice_mass_flow(p1 + e, p2, A, cd, T) - orifice_mass_flow(p1 - e, p2, A, cd, T)) / (2 * e)
        fd2 = (orifice_mass_flow(p1, p2 + e, A, cd, T) - orifice_mass_flow(p1, p2 - e, A, cd, T)) / (2 * e)
        assert d1 == pytest.approx(fd1, rel=1e-5, abs=1e-18)
        assert d2 == pytest.approx(fd2, rel=1e-5, abs=1e-18)


def test_closed_form_pump_curve_and_trigger_area():
    q0, vmax = PN.pump.free_flow, PN.pump.max_vacuum
    assert pump_volume_flow(PA, q0, vmax, PA) == pytest.approx(q0)
    assert pump_volume_flow(PA - vmax / 2, q0, vmax, PA) == pytest.approx(q0 / 2)
    assert pump_volume_flow(PA - vmax, q0, vmax, PA) == pytest.approx(0.0, abs=1e-18)
    assert pump_volume_flow(PA - 1.2 * vmax, q0, vmax, PA) == 0.0      # no back-flow
    r_h, a_s = CUP.trigger.r_h, CUP.trigger.side_opening_area
    assert trigger_area(-1e-4, r_h, a_s) == 0.0
    assert trigger_area(1e-6, r_h, a_s) == pytest.approx(2 * math.pi * r_h * 1e-6)
    assert trigger_area(1e-3, r_h, a_s) == a_s


# ----------------------------------------------------------------------------- validation
def test_validation_pump_down_reaches_shut_off_vacuum():
    """Sealed chamber, trigger open, pump running: the chamber gauge pressure converges to
    -max_vacuum. The paper's -61.5 kPa (Sec. IV-A) is the calibration target of max_vacuum,
    reproduced by construction of the pump curve, not predicted. Near the end the approach is
    exponential with tau = dp_max V_tot / (p_eq Q0) (linearised pump curve)."""
    v_cup = 3.5e-6
    net = PneumaticNetwork(PN, 1, v_cup, cup=CUP)
    dt = 2e-3
    vmax = PN.pump.max_vacuum
    p_eq = PA - vmax
    tau = vmax * (PN.line.plenum_volume + v_cup) / (p_eq * PN.pump.free_flow)
    hist = []
    t = 0.0
    while t < 12 * tau:
        net.step(dt, v_cup, 0.0, 1e-3, 0.0)
        t += dt
        hist.append((t, net.pressures[1]))
    assert net.chamber_gauge()[0] == pytest.approx(-vmax, rel=1e-3)
    assert net.line_gauge() == pytest.approx(-vmax, rel=1e-3)
    assert -vmax == pytest.approx(-61.5e3)
    # decay rate over 6..9 tau (implicit Euler with dt = tau/220: rate error ~ dt/(2 tau))
    hist = np.array(hist)
    sel = (hist[:, 0] > 6 * tau) & (hist[:, 0] < 9 * tau)
    slope = np.polyfit(hist[sel, 0], np.log(hist[sel, 1] - p_eq), 1)[0]
    assert -1.0 / slope == pytest.approx(tau, rel=0.02)


def test_validation_closed_trigger_keeps_chamber_at_ambient_while_line_pumps_down():
    net = PneumaticNetwork(PN, 2, [3e-6, 3e-6], cup=CUP)
    for _ in range(500):
        net.step(2e-3, [3e-6, 3e-6], [0.0, 0.0], [-1e-4, 2e-4], [0.0, 0.0])
    g = net.chamber_gauge()
    assert g[0] == pytest.approx(0.0, abs=1e-9)           # closed trigger: isolated
    assert g[1] < -0.5 * PN.pump.max_vacuum              # open trigger: pumped down


# ----------------------------------------------------------------------------- conservation
def _scenario(t):
    v0 = np.array([3e-6, 2e-6, 1e-6])
    v = v0 * (1 + 0.3 * np.sin(60 * t))
    vd = v0 * 0.3 * 60 * np.cos(60 * t)
    return v, vd


def test_conservation_mass_without_pump_step_and_ode():
    net = PneumaticNetwork(PN, 3, _scenario(0.0)[0], cup=CUP, pump_on=False, p_line0=5e4,
                           p_chambers0=[1e5, 6e4, 4e4])
    m0 = net.masses.sum()
    dt = 1e-4
    gaps = [1e-4, 3e-5, 0.0]
    for i in range(1000):
        v, vd = _scenario(i * dt)
        net.step(dt, v, vd, gaps, 0.0)
    assert net.masses.sum() / m0 - 1.0 == pytest.approx(0.0, abs=1e-12)
    # the pressure-form ODE conserves mass to its tolerance
    from scipy.integrate import solve_ivp

    net2 = PneumaticNetwork(PN, 3, _scenario(0.0)[0], cup=CUP, pump_on=False, p_line0=5e4,
                            p_chambers0=[1e5, 6e4, 4e4])
    p0 = net2.pressures
    sol = solve_ivp(net2.ode(_scenario, gaps, 0.0), (0.0, 0.1), p0, method="Radau", rtol=1e-10, atol=1e-6)
    v_end = np.concatenate([[PN.line.plenum_volume], _scenario(0.1)[0]])
    v_0 = np.concatenate([[PN.line.plenum_volume], _scenario(0.0)[0]])
    assert np.sum(sol.y[:, -1] * v_end) / np.sum(p0 * v_0) - 1.0 == pytest.approx(0.0, abs=1e-7)


# ----------------------------------------------------------------------------- convergence
def test_convergence_step_size_first_order():
    """Transient with pump, leak, trigger flow and breathing volume: the error of ``step`` at
    t = 0.05 s against a tight Radau reference halves with the step (backward Euler)."""
    from scipy.integrate import solve_ivp

    gaps = [2e-5, 1e-4, -1e-4]
    leaks = [2e-7, 0.0, 1e-6]

    def make():
        return PneumaticNetwork(PN, 3, _scenario(0.0)[0], cup=CUP, p_line0=PA - 5e4)

    t_end = 0.05
    ref_net = make()
    sol = solve_ivp(ref_net.ode(_scenario, gaps, leaks), (0.0, t_end), ref_net.pressures, method="Radau",
                    rtol=1e-12, atol=1e-8)
    p_ref = sol.y[:, -1]
    errs = []
    for dt in (1e-3, 5e-4, 2.5e-4, 1.25e-4):
        net = make()
        n = int(round(t_end / dt))
        for i in range(n):
            v, vd = _scenario(i * dt)
            net.step(dt, v, vd, gaps, leaks)
        errs.append(np.max(np.abs(net.pressures - p_ref)))
    errs = np.array(errs)
    rates = np.log2(errs[:-1] / errs[1:])
    assert np.all(rates > 0.85) and np.all(rates < 1.15), rates
    assert errs[-1] < 200.0          # Pa, at dt = 1.25e-4 s


def test_reset_chamber_rebases_one_chamber():
    net = PneumaticNetwork(load_pneumatics(), 2, [2e-6, 3e-6], p_chambers0=[60e3, 70e3])
    net.reset_chamber(1, 4e-6)
    assert net.pressures[2] == pytest.approx(net.pa, rel=1e-12) and net.volumes[1] == 4e-6
    assert net.pressures[1] == pytest.approx(60e3, rel=1e-12)
    with pytest.raises(CupmechInputError, match="i: must be in 0..1"):
        net.reset_chamber(2, 1e-6)


def test_stiff_unsealed_tiny_chamber_is_stable():
    """A 0.1 cm^3 chamber open to the atmosphere through 20 mm^2 (an unsealed lip) and to the
    evacuated line through the full side opening, at h = 1e-4 s: time constant ~1e-6 s, so an
    explicit step would explode; the implicit step stays bounded, positive and converges to the
    steady throttled pressure between ambient and line."""
    net = PneumaticNetwork(PN, 1, 1e-7, cup=CUP)
    net.settle_line()
    ps = []
    for _ in range(3000):
        net.step(1e-4, 1e-7, 0.0, 1e-3, 2e-5)
        ps.append(net.pressures.copy())
    ps = np.array(ps)
    assert np.all(np.isfinite(ps)) and np.all(ps > 0)
    # chamber between line and ambient; the leak dominates (area 20 vs 1.5 mm^2)
    assert np.all(ps[:, 1] <= PA + 1e-6) and np.all(ps[:, 1] >= ps[:, 0] - 1e-6)
    assert PA - ps[-1, 1] < 0.05 * PN.pump.max_vacuum
    # steady at the end: no oscillation
    assert np.ptp(ps[-100:, 1]) < 1.0


def test_bad_input():
    with pytest.raises(CupmechInputError):
        PneumaticNetwork(PN, 0, 1e-6)
    with pytest.raises(CupmechInputError):
        PneumaticNetwork(PN, 1, -1e-6)
    net = PneumaticNetwork(PN, 1, 1e-6, cup=CUP)
    with pytest.raises(CupmechInputError):
        net.step(-1e-4, 1e-6, 0.0, 0.0, 0.0)
    with pytest.raises(CupmechInputError):
        net.step(1e-4, 1e-6, 0.0, 0.0, -1.0)
    with pytest.raises(CupmechInputError):
        net.step(1e-4, float("nan"), 0.0, 0.0, 0.0)


# ----------------------------------------------------------------------------- coupled (Exudyn)
def test_coupled_cup_press_seals_opens_and_evacuates():
    """One SS-Cup pushed (1.5 N) onto a surface, pneumatics stepped from the Exudyn pre-step at
    h = 1e-4 s (simulate_cup_press): the sealed chamber is first compressed (no path to the
    line), the trigger opens near the lever's preload force, the chamber then follows the line
    vacuum through the open trigger and the suction presses the cup harder (rim force rises)."""
    pytest.importorskip("exudyn")
    from cupmech.design import load_model_params
    from cupmech.model.lever import lever_geometry
    from cupmech.model.pneumatics import simulate_cup_press

    r = simulate_cup_press(push=1.5, t_end=0.08)
    arr = np.column_stack([r[k] for k in ("t", "chamber_gauge", "line_gauge", "gap", "rim_force",
                                          "seal_gap", "volume", "leak_area")])
    assert np.all(np.isfinite(arr))
    closed = r["gap"] <= 0.0
    i_open = int(np.argmax(~closed))
    assert 0 < i_open < len(closed) - 1
    # nothing flows to the line before the trigger opens: the line stays at the pump's shut-off
    # vacuum (the chamber pressure itself may dip when the flexible lip rebounds and the sealed
    # chamber expands - a volume effect, not an evacuation)
    from cupmech.design import load_pneumatics

    assert np.all(np.abs(r["line_gauge"][:i_open] + load_pneumatics().pump.max_vacuum) < 50.0)
    assert r["chamber_gauge"][:i_open].max() > 100.0               # sealed and compressed
    g = lever_geometry(CUP, load_model_params())
    th0 = g.theta_for_gap(0.0)
    f_pre = g.k * th0 / ((g.R - g.r) * math.cos(th0))
    # rim friction (mu tan(theta)) and contact damping shift the opening force by a few %
    assert r["rim_force"][i_open] == pytest.approx(f_pre, rel=0.15)
    assert r["gap"][-1] >= CUP.trigger.gap_threshold
    assert r["seal_gap"][-1] < 0.0
    assert r["chamber_gauge"][-1] < -30e3
    assert abs(r["chamber_gauge"][-1] - r["line_gauge"][-1]) < 500.0
    assert r["rim_force"][-1] > r["rim_force"][i_open]
