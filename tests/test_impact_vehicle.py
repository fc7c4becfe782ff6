"""The vehicle during the impact: the attitude hold of Sec. IV-B and how a perch ends.

* ``test_closed_form_*``: :class:`cupmech.model.airframe.AttitudeHold` against the cascade
  loop, the mixer's limits and the motor lag; the end-of-run rule of the classifier;
* ``test_design_*``: the impact model flies the flight simulation's vehicle;
* ``test_validation_*`` (slow): reduced against full with the attitude hold.
"""

from __future__ import annotations

import math

import pytest

import cupmech
from cupmech.model.airframe import AttitudeHold
from cupmech.model.impact import ImpactRecord
from cupmech.simulate import simulate_impact
from cupmech.simulate.outcome import classify


def _quad(**control):
    q = cupmech.load_quadrotor()
    return q.model_copy(update={"control": q.control.model_copy(update=control)})


def test_design_attitude_loop_is_the_flight_simulations():
    """quadrotor.toml's attitude loop and motor lag are the defaults of the flight simulation's
    loop (cupmech.planner.controller.AttitudeLoop): impact and flight fly one vehicle."""
    from cupmech.planner.controller import AttitudeLoop

    ctl, loop = cupmech.load_quadrotor().control, AttitudeLoop()
    assert (ctl.attitude_omega_n, ctl.attitude_zeta, ctl.motor_time_constant) == (
        loop.omega_n, loop.zeta, loop.tau_motor)


def test_closed_form_hold_without_lag_is_the_cascade_moment():
    """No motor lag, small error: the collective stays m g and the moment is
    J k_omega (k_phi (0 - phi) - omega), k_omega = 2 zeta omega_n, k_phi = omega_n / (2 zeta)."""
    q = _quad(motor_time_constant=0.0)
    h = AttitudeHold(q)
    phi, om = math.radians(0.5), -0.2
    f, m = h.step(phi, om, 1e-4)
    wn, z = q.control.attitude_omega_n, q.control.attitude_zeta
    assert f == pytest.approx(q.mass.system * q.mass.gravity, rel=1e-12)
    assert m == pytest.approx(q.mass.inertia_J * 2 * z * wn * (wn / (2 * z) * -phi - om), rel=1e-12)


def test_closed_form_hold_saturates_at_the_lift_limits():
    """A large error asks more than the rotors give: one pair at F_max, the other at 0 (the
    collective m g = F_max is kept), the moment d_s F_max, against the error."""
    q = _quad(motor_time_constant=0.0)
    assert q.mass.system * q.mass.gravity == pytest.approx(q.limits.F_max, rel=1e-2)
    f, m = AttitudeHold(q).step(math.radians(30.0), 0.0, 1e-4)
    d = min(q.limits.F_max, q.mass.system * q.mass.gravity)
    assert m == pytest.approx(-q.geometry.d_s * d, rel=1e-12)


def test_closed_form_motor_lag_and_stall():
    """The lifts follow a constant command as 1 - exp(-t / tau) (exact per step, any step);
    after the stall they decay as exp(-t / tau) from where they were."""
    q = _quad()
    tau = q.control.motor_time_constant
    a, b = AttitudeHold(q), AttitudeHold(q)
    fa = [a.step(math.radians(2.0), 0.0, 1e-3)[1] for _ in range(10)][-1]
    fb = [b.step(math.radians(2.0), 0.0, 5e-3)[1] for _ in range(2)][-1]
    ideal = AttitudeHold(_quad(motor_time_constant=0.0)).step(math.radians(2.0), 0.0, 1e-3)[1]
    assert fa == pytest.approx(fb, rel=1e-12)
    assert fa == pytest.approx(ideal * (1.0 - math.exp(-0.01 / tau)), rel=1e-12)
    f0 = a.F1 + a.F2
    a.stall()
    f, _ = a.step(0.0, 0.0, 0.02)
    assert f == pytest.approx(f0 * math.exp(-0.02 / tau), rel=1e-12)


@pytest.mark.parametrize("final_rest, expect", [(True, ("success", "held")), (False, ("v_failure", "peel"))])
def test_closed_form_a_perch_still_moving_at_the_end_is_not_held(final_rest, expect):
    """Perched and attached when the dynamic phase ends: held with only a slow residual
    motion left, torn along (peel) when still carried along the surface faster than the rest
    speed (the vehicle sliding down on one cup with its motors running)."""
    rec = ImpactRecord(t_contact=0.001, t_activation=0.004, t_seal=0.003, t_perch=0.01,
                       ever_sealed=["rear/mid"], final_adhesion=30.0, final_rest=final_rest)
    assert classify(rec) == expect


def test_attitude_hold_is_stalled_at_the_perch():
    """With the attitude hold and stall = "at_perch" the nominal 70 deg MD-Gripper impact is
    held and the vehicle stalled at the perch; the design's vehicle cuts its thrust at the
    perch (no stall time)."""
    kw = dict(phi_s=math.radians(70.0), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0)
    r = simulate_impact("md_gripper.toml", quadrotor=_quad(contact_thrust="attitude_hold", stall="at_perch"), **kw)
    assert (r.outcome, r.mode) == ("success", "held")
    assert r.stall_time_s == r.perch_time_s
    d = simulate_impact("md_gripper.toml", **kw)
    assert cupmech.load_quadrotor().control.contact_thrust == "cut_at_perch"
    assert d.stall_time_s is None and (d.outcome, d.mode) == ("success", "held")


def test_attitude_hold_stalls_the_resting_perch():
    """MD-Gripper, the nominal 70 deg impact with the stall once at rest: perched, at rest with
    the motors running, stalled, at rest again: held, the stall after the perch."""
    r = simulate_impact("md_gripper.toml", phi_s=math.radians(70.0), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0,
                        quadrotor=_quad(contact_thrust="attitude_hold", stall="at_rest"))
    assert (r.outcome, r.mode) == ("success", "held")
    assert r.stall_time_s is not None and r.stall_time_s > r.perch_time_s


@pytest.mark.slow
@pytest.mark.parametrize("phi_e_deg", [-20.0, 10.0])
def test_validation_attitude_hold_reduced_against_full(phi_e_deg):
    """With the attitude hold the reduced model gives the full model's outcome: held at -20 deg,
    at +10 deg the perch on one rear cup slides down under the collective and is torn along
    (both: v_failure / peel)."""
    quad = _quad(contact_thrust="attitude_hold", stall="at_rest")
    out = [simulate_impact("md_gripper.toml", phi_s=math.radians(70.0), dv_ys=0.3, dv_zs=-0.5,
                           phi_e=math.radians(phi_e_deg), fidelity=fid, quadrotor=quad,
                           overrides={"model:lip.elements": 4} if fid == "full" else None)
           for fid in ("reduced", "full")]
    assert (out[0].outcome, out[0].mode) == (out[1].outcome, out[1].mode)
