"""Trigger-cup lever (cupmech/model/lever.py) in Exudyn against Eq. (1) and the exact lever.

* ``test_closed_form_*``: the simulated lever vs closed forms (exact rigid-lever statics, Eq. 1
  in the small-deflection limit, the preload force);
* ``test_design_*``: design trends the paper states (activation force rises with r_h);
* ``test_dynamic_*``: the builder in a dynamic run (plane contact, caller-supplied force).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("exudyn")

from cupmech.design import load_cup, load_model_params, load_surface  # noqa: E402
from cupmech.design.overrides import override  # noqa: E402
from cupmech.errors import CupmechInputError  # noqa: E402
from cupmech.model import _exu  # noqa: E402
from cupmech.model.lever import (  # noqa: E402
    add_trigger_lever, lever_gap_curve, lever_geometry, simulated_activation_force,
)
from cupmech.model.lip_contact import Plane  # noqa: E402
from cupmech.physics.trigger import activation_force, gap_for_force  # noqa: E402

CUP = load_cup()
MODEL = load_model_params()
SURF = load_surface()


def _exact_open_gap(g, force):
    """Open-state statics of the rigid lever with the load fixed to the holder:
    k theta = F (R - r) cos(theta); gap = x_B(theta) - r_h."""
    from scipy.optimize import brentq

    th = brentq(lambda t: g.k * t - force * (g.R - g.r) * math.cos(t), 0.0, 1.0, xtol=1e-16)
    return float(g.gap(th)), th


# ----------------------------------------------------------------------------- closed forms
def test_closed_form_exact_lever_statics_in_open_state():
    """The Exudyn lever reproduces the exact rigid-lever statics (solver tolerance)."""
    g = lever_geometry(CUP, MODEL)
    forces = np.array([0.5, 0.7, 1.0, 1.5])
    sim = lever_gap_curve(CUP, forces, MODEL)
    for f, d in zip(forces, sim):
        d_ex, _ = _exact_open_gap(g, f)
        assert d_ex > 0
        assert d == pytest.approx(d_ex, rel=1e-7, abs=1e-12)


def test_closed_form_small_deflection_agrees_with_eq1():
    """Small interference and gaps (rotation ~ 3e-3 rad): simulated F_n(delta) vs Eq. (1).

    Eq. (1) linearises x_B(theta) = r + (r_s - r) cos(theta) + h_c sin(theta) and the moment arm;
    the leading neglected term makes F_sim / F_eq1 - 1 = (r_s - r) theta / (2 h_c) + O(theta^2).
    Tolerance: twice that leading term (about 3.5e-3 here).
    """
    cup = override(CUP, {"trigger.r_s": CUP.trigger.r_h - 2e-6})
    g = lever_geometry(cup, MODEL)
    deltas = np.array([1e-6, 3e-6, 6e-6])
    f_eq1 = activation_force(deltas, **cup.eq1_args())
    d_sim = lever_gap_curve(cup, f_eq1, MODEL)
    theta = (deltas + cup.trigger.r_h - cup.trigger.r_s) / g.h_c
    # compare forces: F_sim at the simulated gap, via the exact open-state statics
    for fe, ds, th in zip(f_eq1, d_sim, theta):
        f_at_ds = activation_force(ds, **cup.eq1_args())     # Eq. 1 force for the simulated gap
        tol = (g.r_s - g.r) * th / g.h_c
        assert abs(fe / f_at_ds - 1.0) < tol
    assert np.all(np.diff(d_sim) > 0)


def test_closed_form_default_design_departs_from_eq1_as_predicted():
    """Default SS-Cup: the simulated activation force exceeds Eq. (1) by what the exact lever
    kinematics predict. At the same gap, F_sim/F_eq1 = theta h_c / (cos(theta) (h_c sin(theta)
    - (r_s - r)(1 - cos(theta)))) = 1 + a theta/2 + (a theta/2)^2 + 2 theta^2/3 + O(theta^3),
    a = (r_s - r)/h_c, theta = 0.145 rad at activation: about +11 %."""
    f_sim = simulated_activation_force(CUP, MODEL)
    f_eq1 = CUP.activation_force
    g = lever_geometry(CUP, MODEL)
    th = g.theta_for_gap(CUP.trigger.gap_threshold)
    exact = th * g.h_c / (math.cos(th) * (g.h_c * math.sin(th) - (g.r_s - g.r) * (1 - math.cos(th))))
    assert f_sim / f_eq1 == pytest.approx(exact, rel=1e-6)
    a = (g.r_s - g.r) / g.h_c
    series = 1 + a * th / 2 + (a * th / 2) ** 2 + 2 * th**2 / 3
    assert abs(f_sim / f_eq1 - series) < 2 * th**3          # O(theta^3) remainder
    assert 0.05 < f_sim / f_eq1 - 1.0 < 0.2
    # and the root is the threshold gap of the simulated curve
    assert lever_gap_curve(CUP, [f_sim], MODEL)[0] == pytest.approx(CUP.trigger.gap_threshold, rel=1e-6)


def test_closed_form_closed_below_preload_force():
    """Below the preload force the belt stays on the wall (gap < 0, wall force > 0); just above
    it the gap opens. Exact preload of the lever: F_p = k theta_0 / ((R - r) cos theta_0) with
    x_B(theta_0) = r_h; Eq. (1) gives k (r_h - r_s)/((R - r) h_c)."""
    g = lever_geometry(CUP, MODEL)
    th0 = g.theta_for_gap(0.0)
    f_p = g.k * th0 / ((g.R - g.r) * math.cos(th0))
    f_p_eq1 = activation_force(0.0, **CUP.eq1_args())
    assert abs(f_p / f_p_eq1 - 1.0) < (g.r_s - g.r) * th0 / g.h_c
    forces = np.array([0.0, 0.25, 0.5, 0.9, 0.98]) * f_p
    gaps = lever_gap_curve(CUP, forces, MODEL)
    assert np.all(gaps < 0)
    assert np.all(np.diff(gaps) > 0)
    # penalty compliance: closed-state penetration below 1.5 % of the interference
    assert -gaps[0] < 0.015 * CUP.trigger.interference
    assert lever_gap_curve(CUP, [1.02 * f_p], MODEL)[0] > 0
    # gap_for_force of Eq. (1) is also negative (closed) below its preload
    assert gap_for_force(0.9 * f_p_eq1, **CUP.eq1_args()) < 0


# ----------------------------------------------------------------------------- design trend
def test_design_activation_force_rises_with_r_h():
    """Sec. II-A: the activation force is modulated by r_h (r_s fixed); Eq. (1) slope
    dF/dr_h = k / ((R - r) h_c); the lever's exact kinematics steepen it by O(theta)."""
    r_hs = CUP.trigger.r_h + np.array([-0.1e-3, 0.0, 0.1e-3])
    fa = np.array([simulated_activation_force(override(CUP, {"trigger.r_h": r}), MODEL) for r in r_hs])
    assert np.all(np.diff(fa) > 0)
    slope = np.diff(fa) / np.diff(r_hs)
    slope_eq1 = CUP.k / ((CUP.trigger.R - CUP.trigger.r) * CUP.trigger.h_c)
    assert np.all(slope / slope_eq1 > 1.0) and np.all(slope / slope_eq1 < 1.4)


# ----------------------------------------------------------------------------- dynamic
def _holder(mbs, angle=0.0):
    from exudyn.itemInterface import NodeRigidBody2D, ObjectRigidBody2D

    nb = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, 0.0, angle]))
    ob = mbs.AddObject(ObjectRigidBody2D(nodeNumber=nb, mass=0.05, inertia=1e-5))
    return nb, ob


def _fix(mbs, node):
    from exudyn.itemInterface import MarkerNodeCoordinate, NodePointGround, ObjectConnectorCoordinate

    ng = mbs.AddNode(NodePointGround())
    mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ng, coordinate=0))
    for c in range(3):
        mc = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=c))
        mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[mg, mc], offset=0.0))


def test_dynamic_supplied_force_settles_on_static_gap():
    """Rotated holder (fixed), constant F_n via set_normal_force: the transient decays to the
    static gap of lever_gap_curve (same lever, holder frame)."""
    sc, mbs = _exu.new_system()
    nb, ob = _holder(mbs, angle=0.7)
    _fix(mbs, nb)
    h = add_trigger_lever(mbs, body=ob, cup=CUP, model=MODEL, axis_angle_local=-math.pi / 2, side=-1)
    mbs.Assemble()
    assert h.gap(mbs) < 0 and h.wall_force(mbs) > 0
    f = 1.0
    h.set_normal_force(mbs, f)
    mbs.SolveDynamic(_exu.dynamic_settings(MODEL, end_time=0.3))
    d_static = lever_gap_curve(CUP, [f], MODEL)[0]
    assert h.normal_force(mbs) == f
    assert h.gap(mbs) == pytest.approx(d_static, rel=1e-3)
    assert h.is_open(mbs)
    assert h.flow_area(mbs) == pytest.approx(min(CUP.trigger.side_opening_area,
                                                 2 * math.pi * CUP.trigger.r_h * d_static), rel=1e-3)


def test_dynamic_plane_contact_opens_trigger_quasi_statically():
    """A frictionless surface pushed slowly onto the rim: the lever follows its static curve at
    the contact force it reads (2 % for the contact's damping and the lever's inertia). With
    friction the rim's sliding (it swings inward as the lever turns) would add mu tan(theta) to
    the moment, which the static curve does not contain."""
    from exudyn.itemInterface import ObjectGround

    sc, mbs = _exu.new_system()
    og = mbs.AddObject(ObjectGround())
    g = lever_geometry(CUP, MODEL)
    th0 = g.closed_equilibrium()
    # rim height at the start (axis along -y, side +1: e_r = +x, e_a = +y)
    y_rim = (g.R - g.r) * math.sin(th0)
    v = 0.01
    plane = Plane(point=(0.0, y_rim - 2e-5), normal=(0.0, 1.0), velocity=(0.0, v))
    surf = override(SURF, {"contact.mu": 0.0})
    h = add_trigger_lever(mbs, body=og, cup=CUP, model=MODEL, plane=plane, surface=surf)
    mbs.Assemble()
    ss = _exu.dynamic_settings(MODEL, end_time=0.06)
    mbs.SolveDynamic(ss)
    fn = h.normal_force(mbs)
    assert fn > CUP.activation_force
    d_static = lever_gap_curve(CUP, [fn], MODEL)[0]
    assert h.gap(mbs) == pytest.approx(d_static, rel=0.02)


def test_bad_input():
    from exudyn.itemInterface import ObjectGround

    sc, mbs = _exu.new_system()
    og = mbs.AddObject(ObjectGround())
    with pytest.raises(CupmechInputError):
        add_trigger_lever(mbs, body=og, cup=CUP, model=MODEL, side=0)
    with pytest.raises(CupmechInputError):
        lever_gap_curve(CUP, [-1.0], MODEL)
    with pytest.raises(CupmechInputError):
        add_trigger_lever(mbs, body=og, cup=CUP, model=MODEL, plane=Plane(), surface=None)
