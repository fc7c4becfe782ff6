"""The real vehicle's departures from the planner's model (cupmech.planner.vehicle) and the
simulated pre-experiment of l_zs: closed forms of each law, then their effect in the closed loop."""

import math

import numpy as np
import pytest

from cupmech.errors import CupmechInputError
from cupmech.planner import (
    AttitudeLoop, ClosedLoopConfig, FlightErrors, GustTorque, PlannerLimits, QuadState, SurfaceMotion,
    TerminalConditions, rotor_pair_ground_effect, simulate_closed_loop,
)
from cupmech.planner.closedloop import _Flight, PlantParams


# ----------------------------------------------------------------------------- closed forms
def test_ground_effect_closed_form_level_and_tilted():
    """Cheeseman-Bennett: 1 / (1 - (R/4h)^2) at the rotor's distance h along its axis."""
    R, hr, ds = 0.0635, 0.015, 0.0792
    # horizontal floor (phi_s = 0), level vehicle with its COM 0.1 m up: both rotors 0.115 m up
    k1, k2 = rotor_pair_ground_effect(0.0, 0.1, 0.0, (0.0, 0.0), 0.0, ds, hr, R)
    assert k1 == pytest.approx(1.0 / (1.0 - (R / (4 * 0.115)) ** 2), rel=1e-12) and k2 == pytest.approx(k1, rel=1e-12)
    # tilted by +10 deg: the rotor at +d_s Y_q rises, the other sinks; the axial distance is the
    # normal distance over cos(10 deg)
    e = math.radians(10.0)
    k1, k2 = rotor_pair_ground_effect(0.0, 0.1, e, (0.0, 0.0), 0.0, ds, hr, R)
    h1 = (0.1 + ds * math.sin(e) + hr * math.cos(e)) / math.cos(e)
    h2 = (0.1 - ds * math.sin(e) + hr * math.cos(e)) / math.cos(e)
    assert k1 == pytest.approx(1.0 / (1.0 - (R / (4 * h1)) ** 2), rel=1e-12)
    assert k2 == pytest.approx(1.0 / (1.0 - (R / (4 * h2)) ** 2), rel=1e-12)
    assert k2 > k1 > 1.0
    # closer than R/2 the factor is held at 4/3; a wake pointing away from the surface sees none
    assert rotor_pair_ground_effect(0.0, -0.01, 0.0, (0.0, 0.0), 0.0, ds, hr, R) == pytest.approx((4 / 3, 4 / 3))
    assert rotor_pair_ground_effect(0.0, 0.1, math.pi, (0.0, 0.0), 0.0, ds, hr, R) == (1.0, 1.0)


def test_gust_torque_is_stationary_with_the_declared_spread_and_correlation():
    """Exact OU discretisation: sd sigma and lag-k autocorrelation exp(-k dt / tau) for any dt."""
    sigma, tau, dt, n = 0.02, 0.05, 1e-3, 200_000
    g = GustTorque(sigma, tau, dt, np.random.default_rng(3))
    x = np.array([g.step() for _ in range(n)])
    # the effective sample count of a correlated series is ~ n dt / (2 tau): sd of the estimates
    n_eff = n * dt / (2 * tau)
    assert x.std() == pytest.approx(sigma, rel=4 / math.sqrt(2 * n_eff))
    k = 25
    r = np.corrcoef(x[:-k], x[k:])[0, 1]
    assert r == pytest.approx(math.exp(-k * dt / tau), abs=4 / math.sqrt(n_eff))
    assert GustTorque(0.0, tau, dt, np.random.default_rng(0)).step() == 0.0


def test_attitude_rate_limit_caps_the_commanded_rate():
    a = AttitudeLoop(25.0, 1.0, 0.03, rate_max=math.radians(220.0))
    # a 60 deg error asks for k_phi * 60 deg = 750 deg/s; the limit leaves 220 deg/s
    cmd = a.angular_acceleration_command(math.radians(60.0), 0.0, 0.0)
    assert cmd == pytest.approx(a.k_omega * math.radians(220.0), rel=1e-12)
    free = AttitudeLoop(25.0, 1.0, 0.03)
    assert free.angular_acceleration_command(math.radians(60.0), 0.0, 0.0) == pytest.approx(
        a.k_omega * a.k_phi * math.radians(60.0), rel=1e-12)
    with pytest.raises(CupmechInputError, match="rate_max"):
        AttitudeLoop(rate_max=0.0)


@pytest.mark.parametrize("field,value", [("state_latency", -1e-3), ("command_latency", 2.0), ("gust_time", 0.0),
                                         ("roll_bias", 1.0), ("gust_torque", -0.1)])
def test_bad_flight_errors_name_the_field(field, value):
    with pytest.raises(CupmechInputError, match=f"FlightErrors.{field}"):
        FlightErrors(**{field: value})


# ----------------------------------------------------------------------------- in the closed loop
def _setup(speed=0.0):
    from cupmech.design import load_quadrotor

    quad = load_quadrotor()
    limits = PlannerLimits.from_design(quad)
    cfg = ClosedLoopConfig.from_design(quad, log=True, planner="fast")
    surface = SurfaceMotion(2.0, 1.2, math.radians(70.0), speed=speed)
    return limits, cfg, surface, TerminalConditions(0.3, -0.5, 0.14)


def test_state_latency_delays_what_the_station_sees_of_the_surface():
    """A surface at constant speed v seen tau late is estimated v tau behind (closed form)."""
    limits, cfg, surface, cond = _setup(speed=1.0)
    tau = 0.02
    fl = _Flight(QuadState(0.0, 1.0), surface, cond, limits, cfg, PlantParams.from_limits(limits), 0,
                 FlightErrors(state_latency=tau), 0)
    pred = fl.est.predict(0.0)
    assert pred.y == pytest.approx(surface.state(0.0)[0] - 1.0 * tau, abs=1e-9)
    assert pred.vy == pytest.approx(1.0, abs=1e-9)


def test_command_latency_shifts_the_first_response_by_whole_steps():
    """The vehicle acts on a command n = latency / dt steps after the station computed it."""
    limits, cfg, surface, cond = _setup()
    init = QuadState(0.0, 1.0)
    base = simulate_closed_loop(init, surface, cond, limits, cfg).to_pandas()
    late = simulate_closed_loop(init, surface, cond, limits, cfg, errors=FlightErrors(command_latency=0.012)).to_pandas()

    def first_move(h):
        return int(np.argmax(np.abs(h["phi"].to_numpy()) > 1e-9))

    assert first_move(late) - first_move(base) == 12


def test_roll_bias_is_held_in_the_hold_phase():
    """With an estimate offset b the autopilot holds phi_c - b: after T the vehicle settles
    b below the surface attitude (a miss: the offset is large enough to keep it off the surface)."""
    limits, cfg, surface, cond = _setup()
    b = math.radians(3.0)
    from dataclasses import replace

    cfg = replace(cfg, hold_time=1.5)
    far = TerminalConditions(0.3, -0.5, 0.6)  # rendezvous 0.6 m off: no contact
    r = simulate_closed_loop(QuadState(0.0, 1.0), surface, far, limits, cfg, errors=FlightErrors(roll_bias=b))
    h = r.to_pandas()
    hold = h[h["t"] > r.errors["T_end"] + 0.5]
    assert r.status in ("miss", "crash") and len(hold) > 50
    assert hold["phi"].iloc[-1] == pytest.approx(surface.phi_s - b, abs=math.radians(0.2))


def test_no_errors_is_the_planners_model():
    limits, cfg, surface, cond = _setup()
    a = simulate_closed_loop(QuadState(0.0, 1.0), surface, cond, limits, cfg)
    b = simulate_closed_loop(QuadState(0.0, 1.0), surface, cond, limits, cfg, errors=FlightErrors())
    assert a.terminal == b.terminal and a.status == b.status


# ----------------------------------------------------------------------------- pre-experiment, calibration
def _study(tmp_path, extra="", top=""):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from perch_helpers import study_text, write

    text = study_text(trials=(2, 2), extra=extra)
    if top:
        text = text.replace('l_zs = "calibrated"', top)
    return write(tmp_path, text)


def test_pre_experiment_offset_is_the_largest_that_reaches(tmp_path):
    """The bisected offset lets the declared share of pre-experiment flights touch, and an
    offset one tolerance higher does not (unless the undisturbed offset already does)."""
    from cupmech.study.perch import (
        _pre_index, _trial, calibrated_l_zs, draw_disturbances, fly, load_perch_study, pre_experiment_l_zs,
    )

    p = _study(tmp_path, extra='''
        [disturbances.command_latency]
        dist = "uniform"
        low = 10
        high = 60
        unit = "ms"
        source = "assumed: test"
        ''', top='l_zs = "pre_experiment"\npre_experiment = { flights = 6, reach = 0.8 }')
    st = load_perch_study(p)
    c = st.configurations[0]
    cal = calibrated_l_zs(st, c)
    pre = cal["pre_experiment"]
    assert cal["l_zs"] == pre["l_zs"] <= cal["nominal_l_zs"]

    def share(lz):
        return np.mean([fly(_trial(st, c, _pre_index(j), draw_disturbances(st, c, _pre_index(j)), lz)).status == "contact"
                        for j in range(6)])

    assert share(pre["l_zs"]) == pytest.approx(pre["reached"]) and pre["reached"] >= 0.8
    if pre["l_zs"] < cal["nominal_l_zs"]:
        assert share(pre["l_zs"] + 5e-3) < 0.8
    # the pre-experiment's flights are not the campaign's: trial 0 draws differ from pre-flight 0
    assert draw_disturbances(st, c, 0) != draw_disturbances(st, c, _pre_index(0))


def test_fitted_disturbance_parameters_replace_the_study_values(tmp_path, monkeypatch):
    from cupmech.study.calibrate_campaign import version_header
    from cupmech.study.perch import load_perch_study

    p = _study(tmp_path)
    cal = tmp_path / "cal.toml"
    cal.write_text("\n".join(version_header(None, True))
                   + '\n[parameters]\n"study:disturbances.surface_accel.high" = { value = 3.0 }\n')
    monkeypatch.setenv("CUPMECH_CALIBRATION", str(cal))
    d = load_perch_study(p).disturbance("surface_accel")
    assert d.params == {"low": 1.5, "high": 3.0} and "fitted" in d.source
    assert load_perch_study(p, calibrated=False).disturbance("surface_accel").params["high"] == 2.5
    cal.write_text("\n".join(version_header(None, True))
                   + '\n[parameters]\n"study:disturbances.surface_accel.high" = { value = 1.0 }\n')
    with pytest.raises(CupmechInputError, match="surface_accel.high = 1 leaves disturbances.surface_accel"):
        load_perch_study(p)


def test_pooled_window_statistic_closed_form():
    """With as many trials as the paper's the window is that of all successes; with twice as
    many it is the mean over draws of the paper's count (here: one of {-10, 20} deg, so both edges
    average 5 deg)."""
    import pandas as pd
    from types import SimpleNamespace

    from cupmech.study.calibrate_campaign import pooled_window

    study = SimpleNamespace(configurations=[SimpleNamespace(key="a", trials=1, gripper_label="MD"),
                                            SimpleNamespace(key="b", trials=2, gripper_label="Conv")])
    tr = pd.DataFrame({"config": ["a", "b", "b"], "trial": [0, 0, 1], "outcome": ["success"] * 3,
                       "phi_e": np.radians([-10.0, 40.0, 50.0])})
    assert pooled_window(tr, study, "MD") == pytest.approx((-10.0, -10.0))
    tr2 = pd.DataFrame({"config": ["a", "a"], "trial": [0, 1], "outcome": ["success", "success"],
                        "phi_e": np.radians([-10.0, 20.0])})
    lo, hi = pooled_window(tr2, study, "MD", subsamples=4000)
    assert lo == pytest.approx(5.0, abs=1.0) and hi == pytest.approx(5.0, abs=1.0)
    # failures never enter the window
    tr3 = tr2.assign(outcome=["success", "v_failure"])
    assert pooled_window(tr3, study, "MD", subsamples=100) == pytest.approx((-10.0, -10.0))
