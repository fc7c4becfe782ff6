"""Step-size convergence of the impact metrics (reduced model).

The cup, airframe and pneumatic forces are computed once per step in the pre-step (explicit
coupling) and enter generalized-alpha's equilibrium at the end of the step; they are evaluated
at the predicted end state ``q + h v`` (``model.solver.load_predictor = 1``), which removes the
one-step lag of the stiff contacts (holder end stop, rim pads). The chamber
volume is the lip-section volume (``model.reduced_lip.chamber_volume = "lip_section"``), a
continuous function of the cup's pose and lip deflections. Measured at the nominal impact
(phi_e = 5 deg, steps 2e-4 / 1e-4 / 5e-5 / 2.5e-5 s, and 1.25e-5 s outside the test;
impact-0.10.0): peak force 76.08 / 76.15 / 76.34 / 76.37 (76.44) N, minimum pressure -60.37 /
-60.22 / -60.24 / -60.18 (-60.19) kPa, chamber pressure at t = 16 ms -9.91 / -10.10 / -10.14 /
-10.19 (-10.20) kPa: the production step is within 0.5 %, 0.3 % and 3 % of the finest. Times counted from the first contact carry that event's O(h) detection error
(the contact itself is found at 2.0 ms at 2e-4 s and at 1.06 ms at 1.25e-5 s), so the pressure
is compared at a fixed time of the simulation instead."""

import math

import pytest

from cupmech.simulate import simulate_impact

HS = (2e-4, 1e-4, 5e-5, 2.5e-5)


@pytest.fixture(scope="module")
def runs():
    return [simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5,
                            phi_e=math.radians(5), step_size=h, record=True) for h in HS]


def _gauge_at(r, t):
    """Gauge pressure [Pa] of the most evacuated chamber at the simulation time ``t`` [s]
    (linear interpolation in the recorded history)."""
    import numpy as np

    df = r.to_pandas()
    g = df[[c for c in df.columns if c.endswith(":gauge")]].min(axis=1)
    return float(np.interp(t, df["t"], g))


def test_outcome_is_step_independent_at_the_papers_condition():
    """The paper's nominal condition (phi_e = 0): success/held at all four steps
    (and at 1.25e-5 s, measured)."""
    out = {(r.outcome, r.mode) for r in
           (simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5,
                            phi_e=0.0, step_size=h) for h in HS)}
    assert out == {("success", "held")}, out


def test_outcome_at_phi_e_5_is_held_at_the_finer_steps(runs):
    assert {(r.outcome, r.mode) for r in runs[1:]} == {("success", "held")}


def test_outcome_at_phi_e_5_is_held_at_the_production_step(runs):
    # the dynamic phase lasts until the system is at rest (0.6 s at most): read from a moving
    # end state, with the wheel still rolling, this outcome depended on the step
    assert (runs[0].outcome, runs[0].mode) == ("success", "held")


def test_event_times_converge_within_the_step(runs):
    # event times are resolved to one step: they agree within the coarse step
    for k in ("activation_time_s", "perch_time_s"):
        v = [getattr(r, k) for r in runs]
        assert max(v) - min(v) <= 2.0 * HS[0], (k, v)


def test_peak_force_converges(runs):
    # the impact peak is sampled at the steps (max over a ~2 ms force pulse, on the holder's
    # end stop: 1e6 N/m on the 18 g slider, ~4 steps per period at 2e-4 s); with the end-of-step
    # predictor every step is within 2 % of the finest (measured 0.4 % at 2e-4 s; 12 % without)
    v = [r.peak_normal_force_N for r in runs]
    assert all(abs(x - v[-1]) <= 0.02 * v[-1] for x in v), v


def test_end_of_step_predictor_removes_the_one_step_lag(runs):
    """The same impact with the loads evaluated at the start state (load_predictor = 0): the
    stiff stop's force lags one step and the production step's peak force is off by 4.6 %,
    against 0.5 % with the predictor (finest step as reference)."""
    import cupmech

    m = cupmech.load_model_params()
    m0 = m.model_copy(update={"solver": m.solver.model_copy(update={"load_predictor": 0.0})})
    lag = simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5,
                          phi_e=math.radians(5), step_size=HS[0], model=m0)
    ref = runs[-1].peak_normal_force_N
    err_lag = abs(lag.peak_normal_force_N - ref)
    err_pred = abs(runs[0].peak_normal_force_N - ref)
    assert err_lag > 0.03 * ref and err_pred < 0.2 * err_lag, (lag.peak_normal_force_N, runs[0].peak_normal_force_N, ref)


@pytest.mark.parametrize("dv_zs, dv_ys, phi_e_deg", [(-1.385, -0.122, -27.7), (-1.449, -0.689, -32.8)])
def test_fast_impact_outcome_is_step_independent(dv_zs, dv_ys, phi_e_deg):
    """Fast, tilted MD impacts (points 19 and 28 of the fidelity set) whose outcome changed
    between 2e-4 and 5e-5 s while the loads lagged one step (peel at the coarse step, held at
    the fine one): with the predictor both steps give the same outcome."""
    out = {(r.outcome, r.mode) for r in
           (simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=dv_ys, dv_zs=dv_zs,
                            phi_e=math.radians(phi_e_deg), step_size=h) for h in (HS[0], HS[2]))}
    assert len(out) == 1, out


def test_evacuation_converges(runs):
    """Chamber pressure at t = 16 ms (mid pump-down, the trigger open since ~9 ms): the error
    against the finest step shrinks with every halving and is 3 % at the production step."""
    v = [_gauge_at(r, 0.016) for r in runs]
    err = [abs(x - v[-1]) for x in v[:-1]]
    assert all(err[i] > err[i + 1] for i in range(len(err) - 1)), (v, err)
    assert err[0] <= 0.05 * abs(v[-1]) and abs(v[-1]) > 5e3, v


def test_min_pressure_converges(runs):
    # the most negative pressure is a peak of the pump-down/decompression history: every step is
    # within 1 % of the finest (measured 0.4 % at 2e-4 s; 8.5 % with the loads lagging one step),
    # the production step farthest from it (the finer steps agree to ~0.03 %)
    v = [r.min_pressure_Pa for r in runs]
    err = [abs(x - v[-1]) for x in v[:-1]]
    assert all(e <= 0.01 * abs(v[-1]) for e in err), v
    assert err[0] == max(err), (v, err)


@pytest.mark.parametrize("gripper", ["md_gripper.toml", "conv_cups.toml"])
def test_metrics_converge_in_the_newton_tolerance(gripper):
    """Convergence in the Newton tolerance (``model.solver.reduced_newton_tolerance``, 1e-6):
    tightening it a hundredfold changes no outcome and moves the peak force and the minimum
    pressure by far less than the step-size error above (0.5 %, 0.3 %). Measured
    (MD-Gripper, 1.5 m/s at 5 deg): peak 863.0886 N at 1e-6 against 863.0884 N at
    1e-8 (2e-7); 863.1064 N at 1e-5 .. 1e-3 (2e-5, one iteration per step: caught by the
    1e-5 bound). 2048 stored fidelity-set impacts kept their outcomes when the default went
    from modified Newton at 1e-8 to full Newton at 1e-6."""
    kw = dict(phi_s=math.radians(70), dv_ys=0.3, dv_zs=-1.5, phi_e=math.radians(5))
    loose = simulate_impact(gripper, **kw)
    tight = simulate_impact(gripper, **kw, overrides={"model:solver.reduced_newton_tolerance": 1e-8})
    assert (loose.outcome, loose.mode) == (tight.outcome, tight.mode)
    assert loose.peak_normal_force_N == pytest.approx(tight.peak_normal_force_N, rel=1e-5)
    assert loose.min_pressure_Pa == pytest.approx(tight.min_pressure_Pa, rel=1e-5)

