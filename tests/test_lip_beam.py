"""ANCF outer-cup lip (cupmech/model/lip.py) against beam theory, and its read-outs.

Kinds of test (kept apart by name):
* ``test_closed_form_*``   - the reference solutions themselves (literature values, limits);
* ``test_beam_*``          - ANCF cantilever vs Euler-Bernoulli / elastica / Winkler beam;
* ``test_convergence_*``   - error under element refinement, the *rate* asserted;
* ``test_lip_*``           - the assembled lip (contact, symmetry, volume, equilibrium).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("exudyn")

from cupmech.design import load_cup, load_model_params, load_surface  # noqa: E402
from cupmech.errors import CupmechInputError  # noqa: E402
from cupmech.model import _exu  # noqa: E402
from cupmech.model.lip import add_ancf_lip, lip_mount, lip_section, static_cantilever_tip  # noqa: E402
from cupmech.model.lip_contact import Plane, plane_contact_force  # noqa: E402
from cupmech.physics.beam import (  # noqa: E402
    elastica_tip, euler_bernoulli_tip_deflection, winkler_cantilever_tip_deflection,
)

CUP = load_cup()
MODEL = load_model_params()
SURF = load_surface()
SEC = lip_section(CUP)
N_EL = MODEL.lip.elements


# ----------------------------------------------------------------------------- closed forms
def test_closed_form_elastica_matches_bisshopp_drucker():
    # Bisshopp & Drucker (1945), PL^2/EI = 1: tip deflection 0.30172 L, shortening 0.05643 L
    v, u, th0 = elastica_tip(1.0, 1.0, 1.0)
    assert v == pytest.approx(0.30172, abs=2e-5)
    assert u == pytest.approx(0.05643, abs=2e-5)
    assert th0 == pytest.approx(0.46135, abs=1e-4)


def test_closed_form_elastica_matches_bvp_and_small_load_limit():
    from scipy.integrate import solve_bvp

    P = 3.0  # PL^2/EI = 3, L = EI = 1

    def rhs(s, y):  # theta, theta', y, x
        return np.vstack([y[1], -P * np.cos(y[0]), np.sin(y[0]), np.cos(y[0])])

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    s = np.linspace(0, 1, 41)
    y0 = np.zeros((4, s.size))
    y0[3] = s
    sol = solve_bvp(rhs, bc, s, y0, tol=1e-10, max_nodes=100000)
    v, u, _ = elastica_tip(P, 1.0, 1.0)
    assert sol.success
    assert v == pytest.approx(sol.y[2, -1], rel=1e-8)
    assert u == pytest.approx(1.0 - sol.y[3, -1], rel=1e-8)
    # small load: elastica -> P L^3 / (3 EI)
    assert elastica_tip(1e-6, 1.0, 1.0)[0] == pytest.approx(1e-6 / 3.0, rel=1e-6)


def test_closed_form_winkler_limits():
    L, EI = 0.01, 7.7e-6
    P = 1e-3
    # weak foundation (beta L = 0.01; correction O((beta L)^4)): Euler-Bernoulli
    k_weak = 4.0 * EI * (0.01 / L) ** 4
    assert winkler_cantilever_tip_deflection(P, L, EI, k_weak) == pytest.approx(
        euler_bernoulli_tip_deflection(P, L, EI), rel=1e-6)
    # long beam (beta L = 12): free end of a semi-infinite beam, w = 2 P beta / k (Hetenyi)
    k = 4.0 * EI * (12.0 / L) ** 4
    beta = (k / (4 * EI)) ** 0.25
    assert winkler_cantilever_tip_deflection(P, L, EI, k) == pytest.approx(2 * P * beta / k, rel=1e-6)


# ----------------------------------------------------------------------------- beam vs theory
def test_beam_tip_load_matches_euler_bernoulli_with_model_elements():
    """Small tip load on the lip section (no foundation): delta = P L^3 / 3EI within 1 %.

    At delta/L = 1e-3 the geometric nonlinearity is O((delta/L)^2) = 1e-6 and cubic Hermite
    elements contain the exact cubic deflection, so the error is far below the 1 % budget.
    """
    P = 1e-3 * 3 * SEC.EI / SEC.length**2
    v, _ = static_cantilever_tip(N_EL, EI=SEC.EI, EA=SEC.EA, length=SEC.length, load=P, angle=0.3)
    ref = euler_bernoulli_tip_deflection(P, SEC.length, SEC.EI)
    assert abs(v / ref - 1.0) < 1e-2
    assert abs(v / ref - 1.0) < 1e-5       # the figure behind model.toml's choice


def test_beam_lip_section_on_hoop_foundation_within_one_percent():
    """The lip's hoop stiffness (Winkler k = E t b / r_m^2) on the model's element count."""
    k = float(SEC.foundation_stiffness(SEC.length / 2))
    P = 1e-4
    v, _ = static_cantilever_tip(N_EL, EI=SEC.EI, EA=SEC.EA, length=SEC.length, load=P, foundation_k=k)
    ref = winkler_cantilever_tip_deflection(P, SEC.length, SEC.EI, k)
    assert abs(v / ref - 1.0) < 1e-2


def test_beam_large_deflection_vs_elastica():
    """PL^2/EI = 1 (tip deflection 0.3 L): the lip section against the inextensible elastica.

    The ANCF beam is extensible (EA = E b t); its axial strain P sin(theta)/EA lengthens the
    beam by less than P/EA = 1/876 of L, which bounds the difference to the elastica.
    """
    P = 1.0 * SEC.EI / SEC.length**2
    v_e, u_e, _ = elastica_tip(P, SEC.length, SEC.EI)
    v8, _ = static_cantilever_tip(N_EL, EI=SEC.EI, EA=SEC.EA, length=SEC.length, load=P, load_steps=4)
    v32, _ = static_cantilever_tip(32, EI=SEC.EI, EA=SEC.EA, length=SEC.length, load=P, load_steps=4)
    assert 0.0 < v8 / v_e - 1.0 < P / SEC.EA
    assert abs(v8 / v32 - 1.0) < 1e-4          # discretisation converged at the model's count


# ----------------------------------------------------------------------------- convergence
def _winkler_errors(ns, points):
    k = float(SEC.foundation_stiffness(SEC.length / 2))
    P = 1e-4
    ref = winkler_cantilever_tip_deflection(P, SEC.length, SEC.EI, k)
    return np.array([abs(static_cantilever_tip(n, EI=SEC.EI, EA=SEC.EA, length=SEC.length, load=P,
                                               foundation_k=k, foundation_points=points)[0] / ref - 1.0)
                     for n in ns])


def test_convergence_rate_gauss_foundation_is_fourth_order():
    """Foundation springs at 2 Gauss points per element: error ~ h^4 (cubic Hermite)."""
    ns = [8, 16, 32]
    err = _winkler_errors(ns, 2)
    rates = np.log2(err[:-1] / err[1:])
    assert np.all(rates > 3.5) and np.all(rates < 4.5), rates
    assert err[0] < 1e-3


def test_convergence_rate_nodal_foundation_is_second_order():
    """Lumping the same springs on the nodes (trapezoidal rule) only gives h^2."""
    ns = [8, 16, 32]
    err = _winkler_errors(ns, 0)
    rates = np.log2(err[:-1] / err[1:])
    assert np.all(rates > 1.7) and np.all(rates < 2.3), rates


# ----------------------------------------------------------------------------- assembled lip
def _two_lips(plane, *, body=None, n_elements=N_EL):
    from exudyn.itemInterface import ObjectGround

    sc, mbs = _exu.new_system()
    og = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0])) if body is None else body
    hs = []
    for side in (+1, -1):
        root, ang = lip_mount(CUP, side)
        hs.append(add_ancf_lip(mbs, body=og, root_local=root, angle_local=ang, cup=CUP, model=MODEL,
                               surface=SURF, plane=plane, side=side, n_elements=n_elements))
    mbs.Assemble()
    return sc, mbs, hs


def _tip_level():
    return -SEC.length * math.cos(SEC.cone_angle)


def test_lip_undeformed_chamber_volume_is_the_frustum():
    """Plane through the lip edges (outer face), undeformed: the two halves make the cone
    frustum to the lip-centre-line edge plus the flat disc of height t/2 under it."""
    z = _tip_level() - 0.5 * SEC.thickness
    sc, mbs, hs = _two_lips(Plane(point=(0.0, z), normal=(0.0, 1.0)))
    r1 = SEC.root_radius
    r2 = SEC.root_radius + SEC.length * math.sin(SEC.cone_angle)
    h1 = SEC.length * math.cos(SEC.cone_angle)
    v_ref = math.pi * h1 / 3 * (r1**2 + r1 * r2 + r2**2) + math.pi * r2**2 * 0.5 * SEC.thickness
    vol = hs[0].chamber_volume(mbs) + hs[1].chamber_volume(mbs)
    assert vol == pytest.approx(v_ref, rel=1e-9)
    assert hs[0].tip_gap(mbs) == pytest.approx(0.0, abs=1e-12)
    assert hs[0].normal_force(mbs) == 0.0


def test_lip_chamber_volume_bounded_and_continuous_far_from_the_plane():
    """Undeformed lips with the plane moving away from the edges' outer face in 0.1 mm steps:
    the volume is the plane closure (frustum + cylinder down to the plane) up to a plane t/2 + L
    below the edge's centre line, then stays at that cap; it never jumps."""
    r1 = SEC.root_radius
    r2 = SEC.root_radius + SEC.length * math.sin(SEC.cone_angle)
    h1 = SEC.length * math.cos(SEC.cone_angle)
    frustum = math.pi * h1 / 3 * (r1**2 + r1 * r2 + r2**2)
    depth_cap = 0.5 * SEC.thickness + SEC.length
    below = 0.5 * SEC.thickness + np.arange(0.0, depth_cap + 5e-3, 1e-4)
    vols = []
    for b in below:
        sc, mbs, hs = _two_lips(Plane(point=(0.0, _tip_level() - b), normal=(0.0, 1.0)))
        vols.append(hs[0].chamber_volume(mbs) + hs[1].chamber_volume(mbs))
    vols = np.array(vols)
    expect = frustum + math.pi * r2**2 * np.minimum(below, depth_cap)
    assert np.allclose(vols, expect, rtol=1e-9)
    assert np.max(np.abs(np.diff(vols))) <= math.pi * r2**2 * 1e-4 * (1 + 1e-9)


def test_lip_compression_symmetric_equilibrium_and_sealed():
    """A plane pushed slowly onto both lips: mirror-symmetric forces, contact balanced by the
    clamps, edges sealed (gap <= roughness), chamber volume decreasing, friction pointing
    inward (the edges slide outward as the skirt flattens)."""
    v = 0.05
    z0 = _tip_level() - 0.5 * SEC.thickness - 1e-4
    plane = Plane(point=(0.0, z0), normal=(0.0, 1.0), velocity=(0.0, v))
    sc, mbs, hs = _two_lips(plane)
    vol0 = hs[0].chamber_volume(mbs) + hs[1].chamber_volume(mbs)
    ss = _exu.dynamic_settings(MODEL, end_time=0.03)
    mbs.SolveDynamic(ss)
    fn = [h.normal_force(mbs) for h in hs]
    ft = [h.tangential_force(mbs) for h in hs]
    assert fn[0] > 0.1
    assert fn[0] == pytest.approx(fn[1], rel=1e-6)
    assert ft[0] == pytest.approx(-ft[1], rel=1e-6)
    # the +1 lip lies at +x (lip_mount with the axis along -y); its edge slides outward (+x),
    # so friction on it points to -x, which is +tau for tau = perp(n) = (-1, 0)
    assert ft[0] > 0.0
    for h in hs:
        assert h.tip_gap(mbs) <= SURF.contact.roughness_gap
        assert h.seal_gap(mbs) <= 0.0
    vol = hs[0].chamber_volume(mbs) + hs[1].chamber_volume(mbs)
    assert vol < vol0
    # static balance of each lip (slow loading: inertia and damping of the 0.4 g lip at
    # 0.05 m/s are negligible): contact force = clamp reaction + hoop (foundation) springs
    exu = _exu.exudyn()
    for h, side in zip(hs, (+1, -1)):
        _, ang = lip_mount(CUP, side)
        fc = h.contact_force_vector(mbs)
        f_clamp = _exu.rot2(ang) @ np.asarray(mbs.GetObjectOutput(h.clamp, exu.OutputVariableType.ForceLocal))[:2]
        e_r = np.array([float(side), 0.0])
        f_hoop = sum(float(mbs.GetObjectOutput(c, exu.OutputVariableType.ForceLocal)) for c in h.foundation) * e_r
        assert np.linalg.norm(fc - f_clamp - f_hoop) < 1e-3 * np.linalg.norm(fc)
        assert np.linalg.norm(f_hoop) > 0.5 * np.linalg.norm(fc)     # the hoop stiffness carries most


def test_lip_readouts_match_reference_law():
    v = 0.05
    z0 = _tip_level() - 0.5 * SEC.thickness - 1e-4
    plane = Plane(point=(0.0, z0), normal=(0.0, 1.0), velocity=(0.0, v))
    sc, mbs, hs = _two_lips(plane)
    mbs.SolveDynamic(_exu.dynamic_settings(MODEL, end_time=0.02))
    h = hs[0]
    x, xd = h._points(mbs)
    p, n, vs = plane.state(mbs)
    f, fn, ft = plane_contact_force(x, xd, p, n, vs, stiffness=MODEL.contact.stiffness,
                                    damping=MODEL.contact.damping, mu=SURF.contact.mu,
                                    v_reg=MODEL.contact.friction_regularisation, offset=h.contact_offset)
    assert np.sum(fn) > 0
    assert h.normal_force(mbs) == pytest.approx(float(np.sum(fn)), rel=1e-9)
    assert h.tangential_force(mbs) == pytest.approx(float(np.sum(ft)), rel=1e-9)
    assert h.seal_gap(mbs) == pytest.approx(float(np.min(h.contact_gaps(mbs))))


def test_lip_volume_rate_matches_time_difference():
    """chamber_volume_rate (lip, holder and plane velocities) vs a central time difference."""
    v = 0.05
    z0 = _tip_level() - 0.5 * SEC.thickness - 1e-4
    sc, mbs, hs = _two_lips(Plane(point=(0.0, z0), normal=(0.0, 1.0), velocity=(0.0, v)))
    mbs.SolveDynamic(_exu.dynamic_settings(MODEL, end_time=0.03), updateInitialValues=True)
    h = MODEL.solver.step_size
    ss = _exu.dynamic_settings(MODEL, end_time=h)
    vols, rates = [], []
    for _ in range(3):
        vols.append(hs[0].chamber_volume(mbs))
        rates.append(hs[0].chamber_volume_rate(mbs))
        t = mbs.systemData.GetTime()
        ss.timeIntegration.startTime, ss.timeIntegration.endTime = t, t + h
        ss.timeIntegration.numberOfSteps = 1
        mbs.SolveDynamic(ss, updateInitialValues=True)
    fd = (vols[2] - vols[0]) / (2 * h)
    assert rates[1] < 0.0                       # the chamber shrinks under compression
    assert rates[1] == pytest.approx(fd, rel=1e-3)


def test_lip_moving_holder_starts_with_holder_velocity():
    """Lip nodes inherit the holder's initial velocity (no start-up transient)."""
    from exudyn.itemInterface import NodeRigidBody2D, ObjectRigidBody2D

    sc, mbs = _exu.new_system()
    nb = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, 0.05, 0.2], initialVelocities=[0.3, -0.5, 1.0]))
    ob = mbs.AddObject(ObjectRigidBody2D(nodeNumber=nb, mass=0.01, inertia=1e-6))
    root, ang = lip_mount(CUP, +1)
    h = add_ancf_lip(mbs, body=ob, root_local=root, angle_local=ang, cup=CUP, model=MODEL, surface=SURF,
                     plane=Plane(point=(0.0, -1.0), normal=(0.0, 1.0)), side=+1)
    mbs.Assemble()
    exu = _exu.exudyn()
    tip = h.tip_position(mbs)
    v_tip = np.asarray(mbs.GetNodeOutput(h.edge_node, exu.OutputVariableType.Velocity))[:2]
    p_b = np.array([0.0, 0.05])
    expect = np.array([0.3, -0.5]) + 1.0 * np.array([-(tip - p_b)[1], (tip - p_b)[0]])
    assert np.allclose(v_tip, expect, rtol=1e-12, atol=1e-12)
    # free flight (no contact, no gravity): the lip moves rigidly with the holder - clamp and
    # hoop springs leave rigid motion free, and nothing starts vibrating
    tip_local0 = _exu.rot2(-0.2) @ (tip - p_b)
    mbs.SolveDynamic(_exu.dynamic_settings(MODEL, end_time=0.02))
    pb, ab = _exu.body_frame(mbs, ob)
    tip_local = _exu.rot2(-ab) @ (h.tip_position(mbs) - pb)
    assert ab == pytest.approx(0.2 + 0.02, rel=1e-6)
    # centrifugal load at 1 rad/s on the 0.4 g lip bends it by far less than 1 nm
    assert np.linalg.norm(tip_local - tip_local0) < 1e-9


def test_lip_plane_on_marker_equals_fixed_plane():
    """The plane may ride on an Exudyn marker (a surface body): same contact as a fixed plane."""
    from exudyn.itemInterface import MarkerBodyPosition, ObjectGround

    z0 = _tip_level() - 0.5 * SEC.thickness + 5e-5
    out = []
    for use_marker in (False, True):
        sc, mbs = _exu.new_system()
        og = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
        if use_marker:
            s_body = mbs.AddObject(ObjectGround(referencePosition=[0.0, z0 - 0.01, 0.0]))
            mk = mbs.AddMarker(MarkerBodyPosition(bodyNumber=s_body, localPosition=[0.0, 0.0, 0.0]))
            plane = Plane(point=(0.0, 0.01), normal=(0.0, 1.0), marker=mk)
        else:
            plane = Plane(point=(0.0, z0), normal=(0.0, 1.0))
        root, ang = lip_mount(CUP, +1)
        h = add_ancf_lip(mbs, body=og, root_local=root, angle_local=ang, cup=CUP, model=MODEL, surface=SURF,
                         plane=plane, side=+1, n_elements=4)
        mbs.Assemble()
        mbs.SolveDynamic(_exu.dynamic_settings(MODEL, end_time=0.05))     # settles on the plane
        out.append((h.normal_force(mbs), h.tip_gap(mbs)))
    assert out[0][0] > 0
    assert out[1][0] == pytest.approx(out[0][0], rel=1e-9)
    assert out[1][1] == pytest.approx(out[0][1], rel=1e-9)


def test_lip_callable_plane_equals_symbolic_plane():
    """A plane given as motion(t) (Python user function) reproduces the symbolic path."""
    v = 0.05
    z0 = _tip_level() - 0.5 * SEC.thickness - 1e-4
    p_sym = Plane(point=(0.0, z0), normal=(0.0, 1.0), velocity=(0.0, v))
    p_py = Plane(normal=(0.0, 1.0), motion=lambda t: ((0.0, z0 + v * t), (0.0, v)))
    out = []
    for pl in (p_sym, p_py):
        sc, mbs, hs = _two_lips(pl, n_elements=4)
        mbs.SolveDynamic(_exu.dynamic_settings(MODEL, end_time=0.01))
        out.append(hs[0].normal_force(mbs))
    assert out[0] > 0
    assert out[1] == pytest.approx(out[0], rel=1e-6)


def test_lip_bad_input():
    from exudyn.itemInterface import ObjectGround

    sc, mbs = _exu.new_system()
    og = mbs.AddObject(ObjectGround())
    with pytest.raises(CupmechInputError):
        add_ancf_lip(mbs, body=og, root_local=(0, 0), angle_local=0.0, cup=CUP, model=MODEL,
                     surface=SURF, plane=Plane(), side=0)
    with pytest.raises(CupmechInputError):
        Plane(normal=(0.0, 0.0))
    with pytest.raises(CupmechInputError):
        add_ancf_lip(mbs, body=og, root_local=(0, 0), angle_local=0.0, cup=CUP, model=MODEL,
                     surface=SURF, plane=Plane(), n_elements=0)


def test_lip_suction_load_equals_pressure_on_projected_annulus():
    """With b = pi r_m the planar follower pressure on the undeformed lip pushes along the axis
    with exactly dp times the half annulus it covers: dp b L sin(alpha) = dp pi/2 (r_2^2 - r_0^2)."""
    z = _tip_level() - 0.5 * SEC.thickness - 1e-3
    sc, mbs, hs = _two_lips(Plane(point=(0.0, z), normal=(0.0, 1.0)))
    dp = 4.0e4
    total = np.zeros(2)
    for h in hs:
        h.set_pressure_difference(mbs, dp)
        for ld in h.pressure_loads:
            total += np.asarray(mbs.GetLoadParameter(ld, "loadVector"))[:2]
    area = sum(h.projected_area(mbs) for h in hs)
    r2 = SEC.root_radius + SEC.length * math.sin(SEC.cone_angle)
    assert area == pytest.approx(math.pi * (r2**2 - SEC.root_radius**2), rel=1e-12)
    # axis along -y: the atmosphere pushes the skirt toward the surface (-y), no net side force
    assert total[1] == pytest.approx(-dp * area, rel=1e-12)
    assert abs(total[0]) < 1e-12 * dp * area


@pytest.mark.slow
def test_convergence_lip_compression_force_model_elements_vs_32():
    """Quasi-static compression of both lips to 1, 2, 3 mm: the model's element count gives the
    contact force within 0.5 % of 32 elements, and the chamber volume within 2 %: the volume is
    closed at the seal line, where the lip's contact surface first reaches the plane, and the
    coarse lip touches only at its contact points (1.2 mm apart at 8 elements), so the seal
    line moves with the discretisation (measured at 8 elements: 0.02 % at 1-2 mm, 1.5 % at
    3 mm, where the lip lies flat over several points)."""
    def run(n):
        z0 = _tip_level() - 0.5 * SEC.thickness - 1e-4
        sc, mbs, hs = _two_lips(Plane(point=(0.0, z0), normal=(0.0, 1.0), velocity=(0.0, 0.05)), n_elements=n)
        ss = _exu.dynamic_settings(MODEL, end_time=0.01)
        out, t0 = [], 0.0
        for t1 in (0.022, 0.042, 0.062):
            ss.timeIntegration.startTime, ss.timeIntegration.endTime = t0, t1
            ss.timeIntegration.numberOfSteps = int(round((t1 - t0) / MODEL.solver.step_size))
            mbs.SolveDynamic(ss, updateInitialValues=True)
            out.append((sum(h.normal_force(mbs) for h in hs), sum(h.chamber_volume(mbs) for h in hs)))
            t0 = t1
        return np.array(out)

    a, b = run(N_EL), run(32)
    assert np.all(np.abs(a[:, 0] / b[:, 0] - 1) < 5e-3), a[:, 0] / b[:, 0]
    assert np.all(np.abs(a[:, 1] / b[:, 1] - 1) < 2e-2), a[:, 1] / b[:, 1]


# ----------------------------------------------------------------------------- active-set contact
_LAW = dict(stiffness=2.0e4, damping=4.0, mu=0.3, stick_stiffness=2.0e4, stick_damping=4.0, offset=5e-4)
_N = np.array([0.0, 1.0])          # plane y = 0, tau = perp(n) = (-1, 0)


def _states(x, v, flags, slip, anchors):
    from cupmech.model.lip_contact import update_contact_states

    return update_contact_states(np.atleast_2d(x), np.atleast_2d(v), np.zeros(2), _N, np.zeros(2),
                                 np.atleast_1d(flags), np.atleast_1d(slip), np.atleast_1d(anchors), **_LAW)


def test_contact_states_transitions_closed_form():
    """The active-set rules of update_contact_states, case by case (tau = -x here)."""
    off = _LAW["offset"]
    # above the plane, approaching: stays out
    a, s, x_a, n = _states([0.01, off + 1e-5], [0.0, -0.1], 0, 0, 0.0)
    assert (a[0], s[0], n) == (0.0, 0.0, 0)
    # penetrating 0.1 mm: in contact, sticking where it touched (x_t = -x)
    a, s, x_a, n = _states([0.01, off - 1e-4], [0.0, -0.1], 0, 0, 0.0)
    assert (a[0], s[0], n) == (1.0, 0.0, 1) and x_a[0] == pytest.approx(-0.01)
    # stick spring beyond mu F_n: F_n = 2e4*1e-4 + 4*0.1 = 2.4 N, spring 2e4*1e-4 = 2 N > 0.72 N
    a, s, x_a, n = _states([0.01, off - 1e-4], [0.0, -0.1], 1, 0, -0.01 - 1e-4)
    assert (a[0], s[0], n) == (1.0, 1.0, 1)
    # slipping in +tau (moving to -x) and now moving to +x: sticks, anchor keeps the force mu F_n
    a, s, x_a, n = _states([0.01, off - 1e-4], [0.05, 0.0], 1, 1, 0.0)
    fn = 2e4 * 1e-4
    assert (a[0], s[0], n) == (1.0, 0.0, 1)
    assert -2e4 * (-0.01 - x_a[0]) == pytest.approx(-_LAW["mu"] * fn, rel=1e-12)
    # penetrating but leaving faster than the spring pushes (k p + d p_dot < 0): out of contact
    a, s, x_a, n = _states([0.01, off - 1e-5], [0.0, 0.1], 1, 0, -0.01)
    assert (a[0], s[0], n) == (0.0, 0.0, 1)
    # touching while sliding: the stick force at the point is the damper's, d_t v_t (v_t = -vx);
    # F_n = 2.4 N, mu F_n = 0.72 N. At 0.5 m/s: -2 N, beyond it: starts slipping (its reaction
    # the sign of that force, as a sticking point that breaks away); at 0.1 m/s: -0.4 N, sticks
    a, s, x_a, n = _states([0.01, off - 1e-4], [0.5, -0.1], 0, 0, 0.0)
    assert (a[0], s[0], n) == (1.0, -1.0, 1) and x_a[0] == pytest.approx(-0.01)
    a, s, x_a, n = _states([0.01, off - 1e-4], [-0.5, -0.1], 0, 0, 0.0)
    assert (a[0], s[0]) == (1.0, 1.0)
    a, s, x_a, n = _states([0.01, off - 1e-4], [0.1, -0.1], 0, 0, 0.0)
    assert (a[0], s[0], n) == (1.0, 0.0, 1)


def test_contact_active_set_force_equals_switching_law_on_consistent_set():
    """With the set the rules give, the active-set normal force is the switching law's
    (penalty clamped at 0), and a slipping point carries exactly mu F_n against its motion."""
    from cupmech.model.lip_contact import active_set_contact_force, plane_contact_force

    rng = np.random.default_rng(1)
    off = _LAW["offset"]
    x = np.column_stack([rng.uniform(-0.01, 0.01, 200), off + rng.uniform(-3e-4, 2e-4, 200)])
    v = np.column_stack([rng.uniform(-0.5, 0.5, 200), rng.uniform(-0.3, 0.3, 200)])
    a, s, anc, _ = _states(x, v, np.zeros(200), np.zeros(200), np.zeros(200))
    _, fn_a, _ = active_set_contact_force(x, v, np.zeros(2), _N, np.zeros(2), a, s, anc, **_LAW)
    _, fn_s, _ = plane_contact_force(x, v, np.zeros(2), _N, np.zeros(2), stiffness=2e4, damping=4.0, mu=0.3,
                                     v_reg=0.01, offset=off)
    assert np.allclose(fn_a, fn_s, rtol=1e-12, atol=1e-12)
    assert np.count_nonzero(a) > 20
    s_slip = np.where(a > 0, np.sign(-(v @ np.array([-1.0, 0.0]))), 0.0)
    _, fn, ft = active_set_contact_force(x, v, np.zeros(2), _N, np.zeros(2), a, -s_slip, anc, **_LAW)
    slip = a > 0
    assert np.allclose(np.abs(ft[slip]), 0.3 * fn[slip], rtol=1e-12)


def _active_lips(plane, n_elements=4):
    """Two active-set lips on the ground with the post-Newton update installed."""
    from exudyn.itemInterface import ObjectGround

    sc, mbs = _exu.new_system()
    og = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    hs = []
    for side in (+1, -1):
        root, ang = lip_mount(CUP, side)
        hs.append(add_ancf_lip(mbs, body=og, root_local=root, angle_local=ang, cup=CUP, model=MODEL,
                               surface=SURF, plane=plane, side=side, n_elements=n_elements, active_set=True))

    def post_newton(mbs, t):
        return [float(sum(h.update_contact_set(mbs, t=t) for h in hs)), -1.0]

    mbs.SetPostNewtonUserFunction(post_newton)
    mbs.Assemble()
    return sc, mbs, hs


def _active_settings(t_end):
    ss = _exu.dynamic_settings(MODEL, end_time=t_end)
    ss.timeIntegration.discontinuous.iterationTolerance = 0.5
    return ss


def test_lip_active_set_compression_close_to_switching_law_with_exact_coulomb():
    """Slow compression of both lips: the active-set lip carries the switching law's normal
    force within 3 % (the difference is friction: Coulomb mu F_n on the outward-sliding edges
    instead of the regularised, lower force at sliding speeds ~ v_reg) and its friction is
    exactly mu times its normal force; mirror symmetric."""
    v = 0.05
    z0 = _tip_level() - 0.5 * SEC.thickness - 1e-4
    plane = Plane(point=(0.0, z0), normal=(0.0, 1.0), velocity=(0.0, v))
    sc, mbs, hs = _active_lips(plane)
    mbs.SolveDynamic(_active_settings(0.03))
    fn = [h.normal_force(mbs) for h in hs]
    ft = [h.tangential_force(mbs) for h in hs]
    sc2, mbs2, hs2 = _two_lips(plane, n_elements=4)
    mbs2.SolveDynamic(_exu.dynamic_settings(MODEL, end_time=0.03))
    fn_ref = hs2[0].normal_force(mbs2)
    assert fn[0] > 0.1
    assert fn[0] == pytest.approx(fn[1], rel=1e-6) and ft[0] == pytest.approx(-ft[1], rel=1e-6)
    assert fn[0] == pytest.approx(fn_ref, rel=0.03)
    assert abs(ft[0]) == pytest.approx(SURF.contact.mu * fn[0], rel=1e-6)
    r = hs[0].readout(mbs)
    assert r[4] == pytest.approx(fn[0], rel=1e-9) and r[5] == pytest.approx(ft[0], rel=1e-9)


def _pressed_point(active: bool, f_n: float, f_t: float, t_end: float):
    """A 1 g point on the plane y = 0 through one contact connector, pressed by ``f_n`` [N] and
    pulled along x by ``f_t`` [N] from t = 0; returns its x position [m] at 5 ms and ``t_end``."""
    from exudyn.itemInterface import LoadForceVector, MarkerNodePosition, MassPoint2D, NodePoint2D

    from cupmech.model.lip_contact import add_plane_contact

    sc, mbs = _exu.new_system()
    k = MODEL.contact.stiffness
    nd = mbs.AddNode(NodePoint2D(referenceCoordinates=[0.0, -f_n / k]))      # at its static penetration
    mbs.AddObject(MassPoint2D(nodeNumber=nd, mass=1e-3))
    mk = mbs.AddMarker(MarkerNodePosition(nodeNumber=nd))
    co = add_plane_contact(mbs, mk, Plane(point=(0.0, 0.0), normal=(0.0, 1.0)), stiffness=k,
                           damping=MODEL.contact.damping, mu=SURF.contact.mu,
                           v_reg=MODEL.contact.friction_regularisation, active_set=active)
    mbs.AddLoad(LoadForceVector(markerNumber=mk, loadVector=[f_t, -f_n, 0.0]))
    if active:
        from cupmech.model.lip_contact import update_contact_states

        st = {"a": np.zeros(1), "s": np.zeros(1), "x": np.zeros(1)}

        def post_newton(mbs, t):
            x = np.asarray(mbs.GetNodeOutput(nd, _exu.exudyn().OutputVariableType.Position))[:2]
            v = np.asarray(mbs.GetNodeOutput(nd, _exu.exudyn().OutputVariableType.Velocity))[:2]
            a, sg, anc, n = update_contact_states(x[None], v[None], np.zeros(2), np.array([0.0, 1.0]), np.zeros(2),
                                                  st["a"], st["s"], st["x"], stiffness=k, damping=MODEL.contact.damping,
                                                  mu=SURF.contact.mu, stick_stiffness=k,
                                                  stick_damping=MODEL.contact.damping)
            st.update(a=a, s=sg, x=anc)
            mbs.SetObjectParameter(co, "stiffness", [k, float(a[0]), k])
            mbs.SetObjectParameter(co, "damping", [MODEL.contact.damping, float(sg[0]), MODEL.contact.damping])
            mbs.SetObjectParameter(co, "offset", [0.0, 0.0, float(anc[0])])
            return [float(n), -1.0]

        mbs.SetPostNewtonUserFunction(post_newton)
    mbs.Assemble()
    ss = _active_settings(0.005) if active else _exu.dynamic_settings(MODEL, end_time=0.005)
    out, t0 = [], 0.0
    for t1 in (0.005, t_end):
        ss.timeIntegration.startTime, ss.timeIntegration.endTime = t0, t1
        ss.timeIntegration.numberOfSteps = int(round((t1 - t0) / MODEL.solver.step_size))
        mbs.SolveDynamic(ss, updateInitialValues=True)
        out.append(float(mbs.GetNodeOutput(nd, _exu.exudyn().OutputVariableType.Position)[0]))
        t0 = t1
    return out


def test_contact_active_set_holds_where_regularised_friction_creeps():
    """One contact point pressed with 1 N and pulled with half the friction limit (0.15 N).
    Regularised friction cannot carry a tangential force without sliding: it creeps at
    v = v_reg r / sqrt(1 - r^2), r = F_t / (mu F_n) (5.8 mm/s here). The active set sticks it:
    after its stick spring has taken the load (F_t / k_t = 7.5 um) it does not move. A perched
    cup needs the latter."""
    f_n, f_t, t_end = 1.0, 0.15, 0.025
    r = f_t / (SURF.contact.mu * f_n)
    v_creep = MODEL.contact.friction_regularisation * r / math.sqrt(1.0 - r * r)
    x5, x_end = _pressed_point(False, f_n, f_t, t_end)
    assert (x_end - x5) / (t_end - 0.005) == pytest.approx(v_creep, rel=0.02)
    x5, x_end = _pressed_point(True, f_n, f_t, t_end)
    # the suddenly applied pull overshoots the stick spring (and slips briefly at 2 F_t = mu F_n)
    assert f_t / MODEL.contact.stiffness < x5 < 2.0 * f_t / MODEL.contact.stiffness
    assert abs(x_end - x5) < 1e-8


def test_lip_compiled_readouts_equal_lip_readouts():
    """LipLoads (the compiled pass over all lips) reproduces LipHandle.readout, the contact-set
    update and the suction loads of each lip, on lips clamped to a tilted, moving holder and
    pressed into the plane (the state of an Exudyn run with the loads as items)."""
    from exudyn.itemInterface import NodeRigidBody2D, ObjectRigidBody2D

    from cupmech.model.lip_loads import LipLoads

    plane = Plane(point=(0.0, 0.0), normal=(0.0, 1.0))
    systems = []
    for compiled in (False, True):
        sc, mbs = _exu.new_system()
        nb = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, -_tip_level() + 0.3e-3, 0.15],
                                         initialVelocities=[0.2, -0.4, 0.5]))
        ob = mbs.AddObject(ObjectRigidBody2D(nodeNumber=nb, mass=0.02, inertia=2e-6))
        hs = []
        for side in (+1, -1):
            root, ang = lip_mount(CUP, side)
            hs.append(add_ancf_lip(mbs, body=ob, root_local=root, angle_local=ang, cup=CUP, model=MODEL,
                                   surface=SURF, plane=plane, side=side, n_elements=4, active_set=True,
                                   compiled_loads=compiled))
        loads = LipLoads() if compiled else None
        if compiled:
            loads.add(mbs, hs)
        else:
            mbs.SetPostNewtonUserFunction(lambda mbs, t, hs=hs: [float(sum(h.update_contact_set(mbs, t=t) for h in hs)),
                                                                 -1.0])
        mbs.Assemble()
        if compiled:
            loads.finish(mbs)
        systems.append((sc, mbs, hs, loads))
    sc, mbs, hs, _ = systems[0]
    ss = _active_settings(0.0005)
    for k in range(20):                       # advance in 0.5 ms pieces until a lip touches
        ss.timeIntegration.startTime, ss.timeIntegration.endTime = 5e-4 * k, 5e-4 * (k + 1)
        mbs.SolveDynamic(ss, updateInitialValues=True)
        if any(h._flags.any() for h in hs):
            break
    assert any(h._flags.any() for h in hs)
    q = np.asarray(mbs.systemData.GetODE2Coordinates())
    qt = np.asarray(mbs.systemData.GetODE2Coordinates_t())
    t = float(mbs.systemData.GetTime())
    _, mbs_c, _, loads = systems[1]
    for i, h in enumerate(hs):
        loads.flags[i], loads.slip[i], loads.anchor[i] = h.contact_states()
    out = loads.readout(q, qt, t)
    for i, h in enumerate(hs):
        r = h.readout(mbs, q, qt)
        assert out[i, 0] == pytest.approx(r[0], rel=1e-12)
        assert out[i, 1] == pytest.approx(r[2], rel=1e-12, abs=1e-15)
        assert out[i, 2] == pytest.approx(r[4], rel=1e-12, abs=1e-12)
        assert out[i, 3] == pytest.approx(r[5], rel=1e-12, abs=1e-12)
    # the converged set is consistent: neither path changes it; a state pushed into the plane
    # changes both alike
    assert loads.update_contact_sets(q, qt, t) == sum(h.update_contact_set(mbs, q, qt, t) for h in hs) == 0
    loads.count_friction = True
    q2, qt2 = q.copy(), qt.copy()
    q2[hs[0]._idx[1:, 1]] -= 2e-4
    qt2[hs[1]._idx[1:, 0]] += 0.3
    n_items = sum(h.update_contact_set(mbs, q2, qt2, t) for h in hs)
    assert n_items > 0 and loads.update_contact_sets(q2, qt2, t) == n_items
    for i, h in enumerate(hs):
        for a, b in zip(h.contact_states(), (loads.flags[i], loads.slip[i], loads.anchor[i])):
            assert np.asarray(b) == pytest.approx(np.asarray(a), rel=1e-12, abs=1e-15)
    # suction loads: same nodal loads and resultants
    ref = [h.set_pressure_difference(mbs, 3.0e4 * (i + 1), q) for i, h in enumerate(hs)]
    nodal = [[np.asarray(mbs.GetLoadParameter(ld, "loadVector"))[:2] for ld in h.pressure_loads] for h in hs]
    res = loads.set_pressure(q, [3.0e4, 6.0e4])
    for i in range(2):
        assert res[i] == pytest.approx(np.array(ref[i]), rel=1e-12, abs=1e-15)
        assert loads.f_press[i] == pytest.approx(np.array(nodal[i]), rel=1e-12, abs=1e-15)


def test_lip_chamber_excludes_air_beyond_the_seal_line():
    """A chamber closed by the plane where the lip's outer face first reaches it: with the plane
    raised through the undeformed lips (the edges 'inside' the plane), the seal line moves from
    the edge toward the root and the volume falls monotonically to the holder-face-to-plane
    frustum inside it; the edge region beyond the seal line (outside air) is not counted."""
    vols = []
    for up in np.arange(0.0, 3e-3 + 1e-12, 2e-4):
        z = _tip_level() - 0.5 * SEC.thickness + up
        sc, mbs, hs = _two_lips(Plane(point=(0.0, z), normal=(0.0, 1.0)))
        vols.append(hs[0].chamber_volume(mbs) + hs[1].chamber_volume(mbs))
    vols = np.array(vols)
    assert np.all(np.diff(vols) < 0.0)
    # plane 3 mm up, h below the holder face: the seal line is where the contact surface (the
    # centre line offset by t/2 along the plane normal, as in the contact law) meets it, at
    # depth h - t/2 on the straight lip; the chamber is the frustum to that depth plus the
    # cylinder of height t/2 under the seal line (exact: the undeformed lip is straight)
    h = SEC.length * math.cos(SEC.cone_angle) + 0.5 * SEC.thickness - 3e-3
    h_s = h - 0.5 * SEC.thickness
    r1, r_s = SEC.root_radius, SEC.root_radius + h_s * math.tan(SEC.cone_angle)
    v_ref = math.pi * h_s / 3 * (r1**2 + r1 * r_s + r_s**2) + math.pi * r_s**2 * (h - h_s)
    assert vols[-1] == pytest.approx(v_ref, rel=1e-9)


def _lips_on_a_moving_holder(compiled: bool, plane):
    """Two active-set ANCF lips (4 elements, with their weight) on a tilted rigid holder, their
    loads as Exudyn items or as :class:`~cupmech.model.lip_loads.LipLoads`."""
    from exudyn.itemInterface import NodeRigidBody2D, ObjectRigidBody2D

    from cupmech.model.lip_loads import LipLoads

    sc, mbs = _exu.new_system()
    nb = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, 0.02, 0.15], initialVelocities=[0.2, -0.4, 0.5]))
    ob = mbs.AddObject(ObjectRigidBody2D(nodeNumber=nb, mass=0.02, inertia=2e-6))
    hs = []
    for side in (+1, -1):
        root, ang = lip_mount(CUP, side)
        hs.append(add_ancf_lip(mbs, body=ob, root_local=root, angle_local=ang, cup=CUP, model=MODEL, surface=SURF,
                               plane=plane, side=side, n_elements=4, active_set=True, gravity=(1.0, -9.81),
                               compiled_loads=compiled))
    loads = None
    if compiled:
        loads = LipLoads()
        loads.add(mbs, hs)
    mbs.Assemble()
    if compiled:
        loads.finish(mbs)
    return mbs, hs, loads


def test_lip_compiled_loads_equal_the_exudyn_items():
    """The lips' foundation, contact (every contact/stick/slip state), suction, weight and the
    ANCF elements after the root's as one compiled LipLoads object give the residual and the
    mass matrix of the Exudyn items (LinearSpringDamper, symbolic CartesianSpringDamper,
    LoadForceVector, LoadMassProportional, ObjectANCFCable2D) to round-off, at a random state of
    a tilted, moving holder against an inclined plane moving at constant velocity, and their
    analytic Jacobian is Exudyn's (finite differences for the connectors, automatic
    differentiation for the cables) to the differences' truncation error (relative 1e-6 in the
    stiffness, 1e-4 in the damping part)."""
    import exudyn as exu

    plane = Plane(point=(0.0, 0.0), normal=(math.sin(0.2), math.cos(0.2)), velocity=(0.3, 0.0))
    rng = np.random.default_rng(1)
    built = [_lips_on_a_moving_holder(False, plane), _lips_on_a_moving_holder(True, plane)]
    n = len(built[0][0].systemData.GetODE2Coordinates())
    q, v, t = 1e-3 * rng.standard_normal(n), 0.1 * rng.standard_normal(n), 0.01
    nc = len(built[0][1][0].contact_points)
    flags = rng.integers(0, 2, (2, nc)).astype(float)
    slip = rng.integers(-1, 2, (2, nc)).astype(float)
    anchor = 1e-3 * rng.standard_normal((2, nc))
    dps = [3.0e4, 5.0e4]
    ss = _exu.dynamic_settings(MODEL)
    out = []
    for mbs, hs, loads in built:
        sd = mbs.systemData
        if loads is None:
            k, d, _, _ = hs[0].contact_law
            for i, h in enumerate(hs):
                for c, co in enumerate(h.contact_connectors):
                    mbs.SetObjectParameter(co, "stiffness", [k, flags[i, c], k])
                    mbs.SetObjectParameter(co, "damping", [d, slip[i, c], d])
                    mbs.SetObjectParameter(co, "offset", [0.0, 0.0, anchor[i, c]])
                h.set_pressure_difference(mbs, dps[i], q)
        else:
            loads.flags[:], loads.slip[:], loads.anchor[:] = flags, slip, anchor
            loads.set_pressure(q, np.array(dps))
        solver = exu.MainSolverImplicitSecondOrder()
        solver.InitializeSolver(mbs, ss)
        sd.SetODE2Coordinates(q.tolist())
        sd.SetODE2Coordinates_t(v.tolist())
        sd.SetTime(t)
        if loads is not None:
            loads.apply(mbs, q, v, t)
        solver.ComputeODE2RHS(mbs)
        res = np.asarray(solver.GetSystemResidual())[:n].copy()
        solver.ComputeMassMatrix(mbs)
        mass = np.asarray(solver.GetSystemMassMatrix())[:n, :n].copy()
        jac = []
        for fq, fv in ((1.0, 0.0), (0.0, 1.0)):
            solver.ComputeJacobianODE2RHS(mbs, fq, fv, 0.0)
            jac.append(np.asarray(solver.GetSystemJacobian())[:n, :n].copy())
        out.append((res, jac, mass))
    (r_items, j_items, m_items), (r_comp, j_comp, m_comp) = out
    assert np.max(np.abs(r_comp - r_items)) <= 1e-12 * np.max(np.abs(r_items))
    assert np.max(np.abs(m_comp - m_items)) <= 1e-12 * np.max(np.abs(m_items))
    for a, b, tol in zip(j_items, j_comp, (1e-6, 1e-4)):
        assert np.max(np.abs(b - a)) <= tol * np.max(np.abs(a))


def test_lip_compiled_cable_jacobian_equals_central_differences():
    """The compiled ANCF cable element's analytic Jacobian (axial and bending terms, with their
    strain-rate damping) equals central differences of its left-hand side, entry by entry
    (relative 1e-6 per column), at a strongly bent and stretched element state."""
    from cupmech.model import lip_loads as LL

    h = SEC.length / N_EL
    ca, cb = LL._cable_points(h)
    beam = np.array([SEC.EI, SEC.EA, 1e-3 * SEC.EI, 1e-3 * SEC.EA])
    rng = np.random.default_rng(3)
    qe = np.array([0.0, 0.0, 1.0, 0.0, h, 0.0, 1.0, 0.0]) + 0.05 * h * rng.standard_normal(8)
    qe[[2, 3, 6, 7]] += 0.1 * rng.standard_normal(4)
    ve = rng.standard_normal(8)
    jac, fp, fm = np.empty((8, 8)), np.empty(8), np.empty(8)
    for fq, fv in ((1.0, 0.0), (0.0, 1.0)):
        LL._cable_jacobian(qe, ve, ca, cb, beam, fq, fv, jac)
        num = np.empty((8, 8))
        for k in range(8):
            eps = 1e-7 * (h if k % 4 < 2 else 1.0) if fq else 1e-2     # the lhs is linear in v
            d = np.zeros(8)
            d[k] = eps
            if fq:
                LL._cable_lhs(qe + d, ve, ca, cb, beam, fp)
                LL._cable_lhs(qe - d, ve, ca, cb, beam, fm)
            else:
                LL._cable_lhs(qe, ve + d, ca, cb, beam, fp)
                LL._cable_lhs(qe, ve - d, ca, cb, beam, fm)
            num[:, k] = (fp - fm) / (2.0 * eps)
        assert np.all(np.max(np.abs(jac - num), axis=0) <= 1e-6 * np.max(np.abs(num), axis=0))
