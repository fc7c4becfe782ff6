"""Mechanisms of the reduced cup and the MD wheel (regression tests of the mechanics fixes).

* ``test_closed_form_*``: a building block against its closed form (lip equilibrium with tip
  friction, pad damping of a bottomed lip, end-stop restitution);
* ``test_mechanism_*``: an emergent behaviour of the wheel in a simulated impact, with the
  physical reason in the docstring;
* ``test_regression_*``: a diagnosed property of the model (the wheel between two cups).
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

import cupmech
from cupmech.model.cup import CupState, cup_constants, evaluate_cup, lip_normal_force
from cupmech.simulate import simulate_impact
from impact_helpers import wheel_tilt_after_contact

D = math.radians
M_REF = 0.945 / 4.0


@pytest.fixture(scope="module")
def cc():
    """The reduced cup of the design files, contact at the centre line."""
    return replace(cup_constants(cupmech.load_cup(), cupmech.load_model_params(), m_ref=M_REF), tip_offset=0.0)


@pytest.fixture(scope="module")
def ct():
    """The production lip: the ANCF edge table (law "ancf_table"), contact at the outer face."""
    return cup_constants(cupmech.load_cup(), cupmech.load_model_params(), m_ref=M_REF)


def _press(cc, depth, *, x=0.0, vx=0.0, vy=0.0, mu=0.0, st=None, ct=0.0, with_lips=True, h=2e-4):
    """One evaluation of an aligned cup whose lip plane is ``depth`` below the surface."""
    st = st or CupState(cc.rest_volume())
    out = evaluate_cup(cc, st, x, -depth, 0.0, -1.0, x, 0.05, vx, vy, 0.0, mu, 2.0e4, ct, 4.0, 2e-6, h,
                       with_lips=with_lips)
    return out, st


def _damping(cc, depth, with_lips=True, v=0.01):
    f_in = _press(cc, depth, vy=-v, with_lips=with_lips)[0][3]
    f_out = _press(cc, depth, vy=+v, with_lips=with_lips)[0][3]
    return (f_in - f_out) / (2.0 * v)


@pytest.mark.parametrize("depth", [0.3e-3, 0.8e-3, 1.6e-3])
def test_closed_form_table_lip_edge_force(ct, depth):
    """ancf_table law: each edge of an aligned cup carries the tabulated ANCF force at the
    penetration of its outer face (lip plane depth + t1/2); a sliding tip does not change it
    (the table holds the spreading lip's friction), its friction is -mu N. (Depths short of
    the trigger tip, recessed 2 mm.)"""
    from cupmech.model.cup import _interp

    pen = depth + ct.tip_offset
    n_tab = _interp(ct.tab_d, ct.tab_n, pen)
    (_, _, _, _), st = _press(ct, depth, mu=0.3)
    (fx, fy, _, fn), st = _press(ct, depth, x=1e-3, mu=0.3, st=st)
    assert st.fn_edge == pytest.approx([n_tab, n_tab], rel=1e-9)
    assert fn == pytest.approx(2.0 * n_tab, rel=1e-9)       # lip plane above the trigger tip
    assert fx == pytest.approx(-0.3 * 2.0 * n_tab, rel=1e-9)  # both tips slide along +x
    assert lip_normal_force(ct, pen) == pytest.approx(n_tab, rel=1e-12)


def test_closed_form_table_lip_carries_its_pressure_share(ct):
    """With the chamber vacuum dp the edge carries dp w l(depth) more (w the section width)."""
    from cupmech.model.cup import _interp

    depth, dp = 1.0e-3, 40e3
    pen = depth + ct.tip_offset
    st = CupState(ct.rest_volume())
    st.dp = dp
    _, st = _press(ct, depth, st=st)
    expect = _interp(ct.tab_d, ct.tab_n, pen) + dp * ct.w_p * _interp(ct.tab_d, ct.tab_l, pen)
    assert st.fn_edge == pytest.approx([expect, expect], rel=1e-9)


def test_closed_form_vacuum_pulls_a_free_edge_to_the_surface():
    """A lip edge whose rest face is short of the surface seals under vacuum if the free,
    vacuum-loaded lip reaches past it: the reach is the ANCF lip's (table ``reach_m`` at the
    chamber vacuum), taken as the PRB steepening ``rho (cos(a0 + b) - cos a0) = reach`` (at
    most rho (1 - cos a0), the link along the axis; 20 kPa stays below). With
    ``model.reduced_lip.sealed_edge = "free_reach"`` (the default) the
    pressure share falls linearly to 0 at that reach."""
    from cupmech.design.overrides import override
    from cupmech.model.cup import _interp

    m = override(cupmech.load_model_params(), {"reduced_lip.sealed_edge": "free_reach"})
    ct = cup_constants(cupmech.load_cup(), m, m_ref=M_REF)

    dp = 20e3
    reach = _interp(ct.tab_dp, ct.tab_e, dp)
    assert 1.0e-3 < reach < ct.rho * (1.0 - math.cos(ct.alpha0))
    b = math.acos(math.cos(ct.alpha0) + reach / ct.rho) - ct.alpha0
    assert ct.b_min <= b < 0.0
    for gap, sealed in ((0.5 * reach, True), (1.5 * reach, False)):
        st = CupState(ct.rest_volume())
        st.dp = dp
        _press(ct, -(gap + ct.tip_offset), st=st)          # rest face ``gap`` above the surface
        assert st.sealed is sealed
        assert (st.fn_edge[0] > 0.0) is sealed
        if sealed:      # the pressure share falls linearly to 0 at the reach
            assert st.fn_edge[0] == pytest.approx(dp * ct.w_p * ct.tab_l[0] * (1.0 - gap / reach), rel=1e-9)
        # no vacuum: the same edge stays off
        st0 = CupState(ct.rest_volume())
        _press(ct, -(gap + ct.tip_offset), st=st0)
        assert not st0.sealed and st0.fn_edge == [0.0, 0.0]


def test_closed_form_chute_end_stop_restitution():
    """Slider spun into its end stop (airframe held): the stop is a penalty spring with the
    pad damping ratio zeta, c = 2 zeta sqrt(k J), so the rebound ratio is the linear
    spring-dashpot restitution exp(-zeta pi / sqrt(1 - zeta^2)) (0.62 at zeta = 0.15; the
    return springs are made negligible, 1 N/m, so that the ratio is the stop's alone: their
    share grows with the calibrated stiffness, +8 % at 272.5 N/m); before the fix the stops
    were perfectly elastic."""
    exu = pytest.importorskip("exudyn")
    from cupmech.model.airframe import add_airframe
    from cupmech.model.gripper import add_gripper, slider_com_geometry

    g, q = cupmech.load_gripper("md_gripper.toml"), cupmech.load_quadrotor()
    g = g.model_copy(update={"wheel": g.wheel.model_copy(update={"spring_stiffness": 1.0})})
    zeta = cupmech.load_model_params().contact.pad_damping_ratio
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    air = add_airframe(mbs, mass=1e6, inertia=1e6, position=(0, 0), angle=0.0, velocity=(0, 0),
                       gravity=(0, 0), thrust=0.0)
    gh = add_gripper(mbs, gripper=g, quad=q, side=1.0, airframe=air, position=(0, 0), angle=0.0,
                     velocity=(0, 0), gravity=(0, 0), stop_damping_ratio=zeta)
    r_cm = slider_com_geometry(g)[0]
    w0 = 40.0
    mbs.SetNodeParameter(gh.node, "initialVelocities", [w0 * r_cm, 0.0, w0])
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = 2000
    ss.timeIntegration.endTime = 0.1
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    ss.solution.file.write = False
    rec = []

    def pre(mbs, t):
        rec.append((mbs.GetNodeOutput(gh.node, exu.OutputVariableType.AngularVelocity)[2],
                    mbs.GetNodeOutput(gh.node, exu.OutputVariableType.Rotation)[2]))
        return True

    mbs.SetPreStepUserFunction(pre)
    mbs.SolveDynamic(ss)
    travel = g.wheel.travel
    hit = next(i for i, (_, a) in enumerate(rec) if a > travel)
    leave = next(i for i in range(hit, len(rec)) if rec[i][1] < travel)
    ratio = -rec[leave][0] / rec[hit - 1][0]
    assert ratio == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), abs=0.04)


#: the MD-Gripper's wheel as designed before calibration (geometry/md_gripper.toml: return springs
#: 150 N/m, no chute friction): the wheel mechanisms below are shown on this free wheel, whatever
#: data/calibration.toml fits (impact-0.10.0: 510 N/m, 0.25)
FREE_WHEEL = {"md_gripper:wheel.spring_stiffness": 150.0, "md_gripper:wheel.chute_friction": 0.0}


def _with_chute(mu_c):
    g = cupmech.load_gripper("md_gripper.toml")
    return g.model_copy(update={"wheel": g.wheel.model_copy(update={"chute_friction": mu_c, "spring_stiffness": 150.0})})


def test_mechanism_chute_friction_resists_rolling():
    """Coulomb friction of the slider in its arc chute, torque mu_c r_c |F| with the slider's
    contact load |F|: a cup sliding on a floor at 1 m/s rolls the free wheel by ~18 deg and
    peels; with the chute's friction arm mu_c r_c three times the surface friction arm mu r_w
    the surface friction cannot roll it (only the bristle's elastic give remains) and it holds."""
    from cupmech.model.gripper import chute_parameters

    g = _with_chute(2.0)
    mu_c, r_c = chute_parameters(g)
    assert mu_c * r_c > 3.0 * 0.3 * g.wheel.r_w
    free = simulate_impact(_with_chute(0.0), phi_s=0.0, dv_ys=1.0, dv_zs=-0.5, phi_e=0.0)
    held = simulate_impact(g, phi_s=0.0, dv_ys=1.0, dv_zs=-0.5, phi_e=0.0)
    assert free.slider_angle_max_deg > 10.0
    assert held.slider_angle_max_deg < 0.3 * free.slider_angle_max_deg
    assert (held.outcome, held.mode) == ("success", "held")
    assert chute_parameters(_with_chute(0.0))[0] == 0.0


def _tilt_change(phi_e_deg, mu, dt=0.010):
    """Change [deg] of the rear middle cup's tilt (airframe + slider angle) ``dt`` after the
    first contact on a floor, pressed at 0.5 m/s with no tangential velocity."""
    t0, (t1,), r = wheel_tilt_after_contact(phi_e_deg=phi_e_deg, dv_ys=0.0, dv_zs=-0.5, times=[dt], mu=mu,
                                            overrides=FREE_WHEEL)
    return math.degrees(t1 - t0), r


def test_mechanism_normal_force_rolls_the_wheel_to_the_nearer_cup():
    """Without friction the lower lip edge of a cup tilted by tau touches at
    x = r_w sin(tau) - R cos(tau) from the pivot's vertical: for tau < atan(R/r_w) = 12.9 deg
    the normal force there rolls the wheel towards alignment of this cup, beyond it towards the
    neighbouring cup (at tau - alpha_w), which then seals. Measured 10 ms after the first
    contact: -0.12 deg at 8 deg and +0.04 deg at 17 deg (the full ANCF model: -0.116 / +0.054)."""
    g = cupmech.load_gripper("md_gripper.toml")
    assert math.degrees(math.atan(cupmech.load_cup().radius / g.wheel.r_w)) == pytest.approx(12.86, abs=0.05)
    d8, _ = _tilt_change(8.0, 0.0)
    d17, r17 = _tilt_change(17.0, 0.0)
    assert d8 < -0.06         # towards alignment
    assert d17 > +0.02        # away, towards the neighbour cup
    assert r17.outcome == "success" and "neg" in r17.cup


def test_regression_wheel_between_two_cups_hands_over():
    """At phi_e = 15 deg (alpha_w / 2) the inner lip edges of the two adjacent cups touch
    together, 2.5 mm either side of the pivot's vertical, and while the lips compress the
    contact torque about the pivot stays below the friction torque capacity mu N r_w (the
    normal forces nearly balance). impact-0.3 stopped there (no seal: the stiff pseudo-rigid
    lips bottomed before the wheel rolled); with the ANCF edge law (impact-0.4) the softer lips
    let the wheel roll through to its stop and the cups seal, as in the full model."""
    r = simulate_impact("md_gripper.toml", phi_s=D(70), dv_ys=0.3, dv_zs=-0.5, phi_e=D(15), record=True)
    df = r.to_pandas()
    c = df[(df["rear/mid:force"] > 0) & (df["rear/neg:force"] > 0)]
    assert len(c) > 10
    # both cups are in contact from the start, tilted +-15 deg
    assert math.degrees(c["rear/mid:tilt"].iloc[0]) == pytest.approx(15.0, abs=0.2)
    assert math.degrees(c["rear/neg:tilt"].iloc[0]) == pytest.approx(-15.0, abs=0.2)
    early = c[c["rear/mid:force"] + c["rear/neg:force"] < 10.0]        # compression, before bottoming
    capacity = 0.3 * (early["rear/mid:force"] + early["rear/neg:force"]) * 0.0657
    ratio = early["slider2:pivot_torque"].abs() / capacity
    assert ratio.median() < 1.0, ratio.tolist()
    assert r.slider_angle_max_deg > 30.0
    # a cup seals (the final outcome at exactly 15 deg sits on a peel boundary, sensitive to
    # the step and the lip model, so only the seal is asserted)
    assert r.seal_time_s is not None and r.outcome in ("success", "v_failure")


def test_mechanism_swing_after_the_thrust_cut_peels_a_lone_rear_cup():
    """Perched on one cup only (rear/neg, phi_e = 20 deg at the paper's 70 deg condition) the
    airframe hangs from it once the thrust is cut: gravity swings it about the cup and tilts
    the cup on its lips until the high edge opens (a sealed cup at 60 kPa holds to ~30-33 deg of
    rocking, tests/test_lip_rocking.py). The post-perch phase is simulated, not judged at a
    fixed time (at 0.25 s this run is mid-swing and would read as held). On the free
    wheel (150 N/m, no chute friction). The full ANCF model peels too, later: its outline comes
    down onto the surface at 0.28 s (a lean, not a collision: the perch came first) and the cup
    lets go at 0.42 s; the reduced cup, as compliant in rocking as the ANCF one within 6-24 %,
    lets go at 0.23 s, before the lean."""
    r = simulate_impact("md_gripper.toml", phi_s=D(70), dv_ys=0.3, dv_zs=-0.5, phi_e=D(20.0), overrides=FREE_WHEEL)
    assert (r.outcome, r.mode) == ("v_failure", "peel"), r.to_dict()
    assert r.perch_time_s is not None and r.perch_time_s < 0.05
    assert r.sim_time_s > r.perch_time_s + 0.1

