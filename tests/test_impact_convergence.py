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
    # the most negative pressure is a peak of the pump-down/decompression history: it converges
    # at first order (successive differences shrink by ~2 under halving; measured 1.75 and 2.07),
    # the production step within 10 % of the finest (measured 6.9 %)
    v = [r.min_pressure_Pa for r in runs]
    d = [abs(v[i] - v[i + 1]) for i in range(len(v) - 1)]
    assert all(d[i] > 1.4 * d[i + 1] for i in range(len(d) - 1)), (v, d)
    assert all(abs(x - v[-1]) <= 0.10 * abs(v[-1]) for x in v), v
