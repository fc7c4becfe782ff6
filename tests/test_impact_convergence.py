"""Step-size convergence of the impact metrics (reduced model): observed order and Cauchy ratios.

The cup, airframe and pneumatic forces are evaluated once per step from the state at its start
(explicit coupling), so the metrics converge at first order; with h halved three times the
successive differences of a smooth metric (the chamber pressure at a fixed time) must shrink by
a factor near 2."""

import math

import pytest

from cupmech.simulate import simulate_impact

HS = (2e-4, 1e-4, 5e-5, 2.5e-5)


@pytest.fixture(scope="module")
def runs():
    return [simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5,
                            phi_e=math.radians(5), step_size=h, record=True) for h in HS]


def _gauge_after_contact(r, dt):
    """Gauge pressure [Pa] of the most evacuated chamber ``dt`` after the first contact
    (linear interpolation in the recorded history)."""
    import numpy as np

    df = r.to_pandas()
    t0 = df["t"][df["normal_force"] > 0].iloc[0]
    g = df[[c for c in df.columns if c.endswith(":gauge")]].min(axis=1)
    return float(np.interp(t0 + dt, df["t"], g))


def test_outcome_is_step_independent(runs):
    assert {(r.outcome, r.mode) for r in runs} == {("success", "held")}


def test_event_times_converge_within_the_step(runs):
    # event times are resolved to one step: they agree within the coarse step
    for k in ("activation_time_s", "perch_time_s"):
        v = [getattr(r, k) for r in runs]
        assert max(v) - min(v) <= 2.0 * HS[0], (k, v)


def test_peak_force_converges(runs):
    # the impact peak is sampled at the steps (max over a ~2 ms force pulse, on the holder's
    # end stop: 1e6 N/m on the 18 g slider, ~4 steps per period at 2e-4 s): the finer pairs
    # agree within 2 %, the production step within 15 % of the finest
    v = [r.peak_normal_force_N for r in runs]
    assert abs(v[1] - v[2]) <= 0.02 * v[-1] and abs(v[2] - v[3]) <= 0.02 * v[-1], v
    assert abs(v[0] - v[-1]) <= 0.15 * v[-1], v


def test_evacuation_converges_at_first_order(runs):
    """Chamber pressure 10 ms after the first contact (mid pump-down): the successive
    differences under halving of h shrink by ~2 (observed order near 1)."""
    v = [_gauge_after_contact(r, 0.010) for r in runs]
    d = [abs(v[i] - v[i + 1]) for i in range(len(v) - 1)]
    assert d[-1] > 0.0
    ratios = [d[i] / d[i + 1] for i in range(len(d) - 1)]
    assert all(q > 1.0 for q in ratios), (v, ratios)
    order = math.log2(ratios[-1])
    assert 0.5 < order < 2.0, (v, ratios)


def test_min_pressure_converges(runs):
    """The most negative chamber pressure (a peak of the pump-down/decompression history, with
    the chamber giving way to its vacuum, model.reduced_lip.chamber_volume): the production
    step within 2 % of the finest, and refining once takes the error below 0.2 %, where it
    stays (measured: 0.7 %, then 0.05 %; below h/4 the value moves by ~20 Pa, 0.05 %, with
    the step at which the seal and the trigger events fall)."""
    v = [r.min_pressure_Pa for r in runs]
    ref = abs(v[-1])
    err = [abs(x - v[-1]) for x in v[:-1]]
    assert err[0] <= 0.02 * ref, v
    assert all(e <= 0.002 * ref for e in err[1:]), v
    assert err[0] > 3.0 * max(err[1:]), v
