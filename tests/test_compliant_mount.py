"""Compliant cup mounts (gripper ``mount.bending_stiffness > 0``): the cup's holder on a hinge.

* ``test_closed_form_*``: the wheel slider's mass bookkeeping when its cups become bodies;
* ``test_convergence_*``: a stiff mount tends to the rigid one;
* ``test_mechanism_*``: paper Eq. (2) on a fixed cup that can turn: friction with n_c . nu > 0
  helps an under-rotated cup seal, with n_c . nu < 0 it does not;
* ``test_validation_*`` (slow): reduced (at ``model.solver.mount_step_size``) against full.
"""

from __future__ import annotations

import math

import pytest

import cupmech
from cupmech.model.gripper import _slider_without_holders, slider_com_geometry
from cupmech.simulate import simulate_impact


def test_closed_form_slider_keeps_mass_centre_and_pivot_inertia():
    """The holders' mass, first moment and inertia about the pivot come off the assembled
    slider: slider + holders have the design's mass, centre of mass and inertia about the
    pivot."""
    g = cupmech.load_gripper("md_gripper.toml")
    mp, w = g.mount, g.wheel
    r_cm, j_cm = slider_com_geometry(g)
    y, j, m = _slider_without_holders(g, r_cm, j_cm)
    d = w.r_w - mp.holder_com_offset
    n = len(g.cup_angles)
    ys = [d * math.cos(b) for b in g.cup_angles]
    assert m + n * mp.holder_mass == pytest.approx(w.slider_mass, rel=1e-12)
    assert m * y + mp.holder_mass * sum(ys) == pytest.approx(w.slider_mass * r_cm, rel=1e-12)
    j_pivot = j + m * y * y + n * (mp.holder_inertia + mp.holder_mass * d * d)
    assert j_pivot == pytest.approx(j_cm + w.slider_mass * r_cm**2, rel=1e-12)


def _conv(phi_e_deg, dv_ys, k, fidelity="reduced", step_size=None):
    ov = {"conv_cups:mount.bending_stiffness": k} if k else {}
    if fidelity == "full":
        ov["model:lip.elements"] = 4
    return simulate_impact("conv_cups.toml", phi_s=math.radians(70.0), dv_ys=dv_ys, dv_zs=-0.5,
                           phi_e=math.radians(phi_e_deg), fidelity=fidelity, overrides=ov or None,
                           step_size=step_size)


def test_convergence_stiff_mount_is_the_rigid_mount():
    """A mount 1000 times stiffer than the lips' rocking (1e3 N m/rad) gives the rigid mount's
    impact at the same step: outcome, and peak force and minimum pressure within 2 %."""
    h = cupmech.load_model_params().solver.mount_step_size
    stiff, rigid = _conv(-8.0, 0.3, 1.0e3), _conv(-8.0, 0.3, 0.0, step_size=h)
    assert stiff.step_size_s == pytest.approx(h)
    assert (stiff.outcome, stiff.mode) == (rigid.outcome, rigid.mode) == ("success", "held")
    assert stiff.peak_normal_force_N == pytest.approx(rigid.peak_normal_force_N, rel=0.02)
    assert stiff.min_pressure_Pa == pytest.approx(rigid.min_pressure_Pa, rel=0.02)


def test_mechanism_tangential_velocity_decides_an_under_rotated_compliant_cup():
    """Conv-Cups under-rotated by 22 deg (the up-slope lip edge meets the surface first), mount
    1 N m/rad: moving down-slope (dv_ys = -1 m/s, n_c . nu > 0) the lip friction turns the cup
    onto the surface and it perches; moving up-slope (+0.3 m/s, n_c . nu < 0) it turns away and
    no seal forms; the rigid cup has no seal either way."""
    down, up = _conv(-22.0, -1.0, 1.0), _conv(-22.0, 0.3, 1.0)
    assert (down.outcome, down.mode) == ("success", "held")
    assert (up.outcome, up.mode) == ("a_failure", "no_seal")
    assert _conv(-22.0, -1.0, 0.0).mode == "no_seal"


@pytest.mark.slow
@pytest.mark.parametrize("dv_ys, expect", [(-1.0, "held"), (0.3, "no_seal")])
def test_validation_compliant_mount_reduced_against_full(dv_ys, expect):
    """The full model (ANCF lips on the hinged holders) shows the same dichotomy."""
    assert _conv(-22.0, dv_ys, 1.0, fidelity="full").mode == expect


def test_wheel_with_compliant_mounts_is_full_fidelity_only():
    """The reduced wheel with hinged holders is not validated (it peels at phi_e -4 and -28 deg
    where the full model holds): the reduced model refuses it in one line."""
    with pytest.raises(cupmech.CupmechInputError, match="fidelity 'full'"):
        simulate_impact("md_gripper.toml", phi_s=math.radians(70.0), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0,
                        overrides={"md_gripper:mount.bending_stiffness": 1.0})
