"""Mirror symmetry and the friction sign rule of Eq. (2), both as emergent simulated behaviour."""

import math

import pytest

from cupmech.simulate import simulate_impact
from impact_helpers import wheel_tilt_after_contact

D = math.radians


def _mirror_cup(name):
    side, _, cup = name.partition("/")
    side = {"front": "rear", "rear": "front"}.get(side, side)
    cup = {"neg": "pos", "pos": "neg"}.get(cup, cup)
    return f"{side}/{cup}"


@pytest.mark.parametrize("gripper", ["md_gripper.toml", "conv_cups.toml"])
@pytest.mark.parametrize("phi_e,dv_ys,dv_zs", [(12.0, 0.4, -0.5), (25.0, -0.3, -0.8), (5.0, 0.8, -0.3)])
def test_mirror_symmetry_on_a_static_floor(gripper, phi_e, dv_ys, dv_zs):
    """(phi_e, dv_ys) -> (-phi_e, -dv_ys) on phi_s = 0: gravity and the gripper are symmetric."""
    a = simulate_impact(gripper, phi_s=0.0, dv_ys=dv_ys, dv_zs=dv_zs, phi_e=D(phi_e))
    b = simulate_impact(gripper, phi_s=0.0, dv_ys=-dv_ys, dv_zs=dv_zs, phi_e=D(-phi_e))
    assert (a.outcome, a.mode) == (b.outcome, b.mode)
    for k in ("peak_normal_force_N", "min_pressure_Pa", "slider_angle_max_deg", "sim_time_s"):
        assert getattr(a, k) == pytest.approx(getattr(b, k), rel=1e-6, abs=1e-9), k
    for k in ("activation_time_s", "seal_time_s"):
        assert (getattr(a, k) is None) == (getattr(b, k) is None)
    if a.cup:
        assert sorted(_mirror_cup(c) for c in a.cup.split(",")) == sorted(b.cup.split(","))


def _tilt_after_contact(nu, dt=0.025):
    """Tilt [rad] of the first-touching (rear) middle cup relative to the surface normal, dt after contact."""
    t0, (t1,), _ = wheel_tilt_after_contact(phi_e_deg=10.0, dv_ys=nu, dv_zs=-0.3, times=[dt])
    return t0, t1


def test_friction_sign_rule_of_eq2():
    """n_c . nu >= 0 (nu along the cup's tilt): friction turns the cup back to the surface normal;
    n_c . nu < 0: friction turns it further away (paper Fig. 4a,b). Measured 25 ms after the
    contact: -4.7 deg and +3.6 deg (the full ANCF model: -5.1 / +3.8; impact-0.7.0, springs
    241.88 N/m)."""
    # phi_e = +10 deg: n_c = (sin 10deg, -cos 10deg), so nu > 0 gives n_c . nu > 0
    t0_pos, t_pos = _tilt_after_contact(+0.6)
    t0_neg, t_neg = _tilt_after_contact(-0.6)
    assert t0_pos == pytest.approx(D(10.0), abs=D(1.0)) and t0_neg == pytest.approx(D(10.0), abs=D(1.0))
    assert t_pos < t0_pos - D(2.0)   # gains alignment
    assert t_neg > t0_neg + D(1.0)   # loses alignment
