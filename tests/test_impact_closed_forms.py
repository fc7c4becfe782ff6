"""Closed-form checks of the reduced impact model's building blocks (no time integration)."""

import math

import pytest

import cupmech
from cupmech.model.cup import cup_constants, lip_normal_force, trigger_axial_stiffness
from cupmech.model.impact import hold_check
from cupmech.physics.trigger import gap_for_force


@pytest.fixture(scope="module")
def cc():
    """The reduced cup of the design files."""
    return cup_constants(cupmech.load_cup(), cupmech.load_model_params())


def test_trigger_gap_is_eq1_inverted(cc):
    cup = cupmech.load_cup()
    for f in (0.0, 0.3, cup.activation_force, 2.0, 10.0):
        expect = max(0.0, gap_for_force(f, **cup.eq1_args()))
        assert cc.gap(f) == pytest.approx(expect, rel=1e-12, abs=1e-15)
    # at the Eq. (1) activation force the gap is exactly the threshold
    assert cc.gap(cup.activation_force) == pytest.approx(cup.trigger.gap_threshold, rel=1e-9)


def test_trigger_axial_stiffness_is_the_eq1_lever():
    cup = cupmech.load_cup()
    t = cup.trigger
    # rim deflection (R - r) theta with theta = F (R - r) / k
    assert trigger_axial_stiffness(cup) == pytest.approx(cup.k / (t.R - t.r) ** 2, rel=1e-12)


def test_lip_geometry_reaches_the_mouth_radius(cc):
    # root radius + free length * sin(cone angle) = D1/2 (ss_cup.toml: free_length derived so)
    assert cc.R_tip == pytest.approx(cupmech.load_cup().radius, rel=2e-3)


def test_hold_check_reproduces_sec_iv_d():
    # the paper: F_G = 2 pi R^2 61.5 kPa = 86.9 N against 9.26 N, friction 26.1 N
    fg = 2 * math.pi * 0.015**2 * 61.5e3
    assert fg == pytest.approx(86.9, abs=0.1)
    for phi in (math.radians(47), math.radians(70), math.radians(90)):
        assert hold_check(fg, 0.3, 9.26, phi)
    assert not hold_check(5.0, 0.3, 9.26, math.radians(90))  # adhesion below the weight
    # vertical wall: friction 0.3 * 31 N = 9.3 N just carries 9.26 N, 30 N does not
    assert hold_check(31.0, 0.3, 9.26, math.pi / 2)
    assert not hold_check(30.0, 0.3, 9.26, math.pi / 2)
