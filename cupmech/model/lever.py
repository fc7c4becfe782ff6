r"""Trigger-cup lever of the SS-Cup in Exudyn (paper Sec. II-A, Eq. 1).

Model
-----
The trigger cup's sealing belt and rim form one rigid lever (``ObjectRigidBody2D``) hinged
to the holder at the thin neck (the fulcrum F, ``ObjectJointRevolute2D``). In the section
plane, with the cup axis direction ``n_c`` (out of the cup, toward the surface), the radial
direction ``e_r`` of the chosen side and ``e_a = -n_c``:

* F lies on the neck at radius ``r`` (``d2/2``);
* the rim point T, where the surface pushes with F_n along ``e_a``, is at ``F + (R - r) e_r``
  (lever arm ``R - r``, ``R = D2/2``);
* the belt point B, facing the lower edge of the side opening, is at
  ``F + (r_s - r) e_r + h_c n_c`` in the *free* state (rotation ``theta = 0``), i.e. at the free
  belt radius ``r_s`` and ``h_c`` from the fulcrum.

A rotation ``theta`` (positive from ``e_r`` toward ``e_a``: the rim moves toward the holder)
moves B to the radius ``x_B(theta) = r + (r_s - r) cos(theta) + h_c sin(theta)``. The holder
wall at the side opening is the line at radius ``r_h``; the gap is

.. math:: \delta(\theta) = x_B(\theta) - r_h ,

negative while the belt presses on the wall (closed). The neck is a torsional spring
``k = cup.k`` with its free angle at ``theta = 0``, so the interference ``r_h - r_s`` preloads the
belt on the wall. The wall is a unilateral penalty contact on B,
``F_c = k_w max(0, -delta)`` with ``k_w = model.lever.wall_stiffness_ratio * k / h_c^2``.
Because both bodies are rigid and hinged at F, the belt's position relative to the wall depends
on the relative rotation alone, so spring and wall act as one nonlinear rotational connector
(``ObjectConnectorCoordinateSpringDamper`` on the relative rotation with a *symbolic* user
function) with the generalised force

.. math:: M(\theta) = k\,\theta - F_c(\theta)\, x_B'(\theta) + d\,\dot\theta ,

``d = 2 zeta sqrt(k I_F)`` (``zeta = model.lever.damping_ratio``, ``I_F`` the lever's inertia
about F). With F_n at T the moment balance in the open state is
``F_n (R - r) = k theta``; to first order in theta, ``delta = h_c theta - (r_h - r_s)``, which is
Eq. (1): ``F_n = (delta + r_h - r_s) k / ((R - r) h_c)``. The simulated lever keeps the exact
kinematics ``x_B(theta)`` and the load direction fixed to the holder, so at equal gap
``F_sim / F_eq1 = 1 + a theta/2 + (a theta/2)^2 + 2 theta^2/3 + O(theta^3)``, ``a = (r_s - r)/h_c``:
Eq. (1) is its small-rotation limit, and at the default design's activation (theta = 0.145 rad)
the simulated activation force is 11 % above Eq. (1) (``tests/test_lever.py``).

The lever's mass is estimated from the trigger cup as a rubber cup of diameter ``D2``, height
``l2`` and wall ``t2`` (``rho t2 (pi D2 l2 + pi D2^2/4)``), its inertia about F as that mass on a
radius of gyration ``sqrt(((R - r)^2 + h_c^2)/3)``; both only shape the transient.

Contract used by the assembly
-----------------------------
``add_trigger_lever(mbs, *, body, cup, model=None, axis_point_local=(0, 0),
axis_angle_local=-pi/2, fulcrum_axial=0.0, side=+1, plane=None, surface=None,
rim_axial=0.0) -> LeverHandle`` (one lever per cup; one rotational DOF relative to the holder).
F_n either comes from a penalty contact of the rim point T with a :class:`~cupmech.model.lip_contact.Plane`
(``plane=...``: emergent from the impact) or is supplied by the caller through
``LeverHandle.set_normal_force(mbs, F_n)`` (e.g. from a pre-step function). Read-outs:
``gap(mbs)`` [m], ``rotation(mbs)`` [rad], ``normal_force(mbs)`` [N], ``wall_force(mbs)`` [N],
``flow_area(mbs)`` [m^2] = ``min(side_opening_area, 2 pi r_h max(delta, 0))``,
``rim_position(mbs)`` [m].

Stand-alone functions (holder fixed, Exudyn static solves): :func:`lever_gap_curve`,
:func:`simulated_activation_force`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cupmech.errors import CupmechInputError
from cupmech.model import _exu
from cupmech.model._exu import perp, rot2

__all__ = [
    "LeverGeometry", "LeverHandle", "lever_geometry", "add_trigger_lever", "lever_gap_curve",
    "simulated_activation_force", "trigger_flow_area",
]


def trigger_flow_area(gap, r_h: float, side_opening_area: float):
    """Flow area [m^2] through the trigger: ``min(side_opening_area, 2 pi r_h max(gap, 0))``."""
    g = np.maximum(np.asarray(gap, dtype=float), 0.0)
    a = np.minimum(side_opening_area, 2.0 * math.pi * r_h * g)
    return float(a) if np.ndim(a) == 0 else a


@dataclass(frozen=True)
class LeverGeometry:
    """Lever data of one trigger cup (SI)."""

    r_h: float          #: holder radius at the side opening [m]
    r_s: float          #: free belt radius [m]
    R: float            #: trigger-cup radius (rim) [m]
    r: float            #: neck radius (fulcrum) [m]
    h_c: float          #: fulcrum to lower edge of the side opening [m]
    k: float            #: neck rotational stiffness [N m/rad]
    k_wall: float       #: belt/wall penalty stiffness [N/m]
    mass: float         #: lever mass [kg]
    inertia: float      #: inertia about the fulcrum [kg m^2]
    damping: float      #: rotational damping [N m s/rad]
    side_opening_area: float  #: [m^2]
    gap_threshold: float      #: [m]

    def belt_radius(self, theta):
        """x_B(theta) [m]: radius of the belt point at lever rotation ``theta`` [rad]."""
        th = np.asarray(theta, dtype=float)
        return self.r + (self.r_s - self.r) * np.cos(th) + self.h_c * np.sin(th)

    def gap(self, theta):
        """delta(theta) = x_B(theta) - r_h [m] (< 0: belt pressed on the wall)."""
        return self.belt_radius(theta) - self.r_h

    def dbelt(self, theta):
        """x_B'(theta) [m/rad]."""
        th = np.asarray(theta, dtype=float)
        return -(self.r_s - self.r) * np.sin(th) + self.h_c * np.cos(th)

    def theta_for_gap(self, delta: float) -> float:
        """Rotation [rad] at which the gap equals ``delta`` [m] (exact kinematics)."""
        from scipy.optimize import brentq

        th_max = math.atan2(self.h_c, self.r_s - self.r)      # x_B is largest here
        if delta > float(self.gap(th_max)) or delta < float(self.gap(th_max - 0.5 * math.pi)):
            raise CupmechInputError(f"delta: {delta} m is outside the lever's reachable gap range")
        return float(brentq(lambda t: float(self.gap(t)) - delta, th_max - 0.5 * math.pi, th_max, xtol=1e-15))

    def moment(self, theta):
        """Elastic moment M(theta) [N m] of spring and wall (no damping)."""
        pen = np.maximum(-self.gap(theta), 0.0)
        return self.k * np.asarray(theta) - self.k_wall * pen * self.dbelt(theta)

    def closed_equilibrium(self) -> float:
        """Rotation [rad] of the unloaded lever resting on the wall (M = 0)."""
        from scipy.optimize import brentq

        th_hi = self.theta_for_gap(0.0)
        return float(brentq(lambda t: float(self.moment(t)), 0.0, th_hi, xtol=1e-16))


def lever_geometry(cup, model=None) -> LeverGeometry:
    """:class:`LeverGeometry` of ``cup`` (``CupDesign``) with the penalty/damping of ``model``."""
    if model is None:
        from cupmech.design import load_model_params

        model = load_model_params()
    t = cup.trigger
    dim = cup.dimensions
    if t.R <= t.r:
        raise CupmechInputError("trigger.R: must exceed trigger.r (lever arm R - r > 0)")
    if t.r_s <= t.r:
        raise CupmechInputError("trigger.r_s: must exceed trigger.r (belt outside the neck)")
    k = cup.k
    rho = cup.materials.rubber_density
    mass = rho * dim.t2 * (math.pi * dim.D2 * dim.l2 + math.pi * dim.D2**2 / 4.0)
    inertia = mass * ((t.R - t.r) ** 2 + t.h_c**2) / 3.0
    damping = 2.0 * model.lever.damping_ratio * math.sqrt(k * inertia)
    k_wall = model.lever.wall_stiffness_ratio * k / t.h_c**2
    return LeverGeometry(r_h=t.r_h, r_s=t.r_s, R=t.R, r=t.r, h_c=t.h_c, k=k, k_wall=k_wall, mass=mass,
                         inertia=inertia, damping=damping, side_opening_area=t.side_opening_area,
                         gap_threshold=t.gap_threshold)


@dataclass
class LeverHandle:
    """Exudyn items of one trigger lever and its read-outs (see module docstring)."""

    body: int
    geometry: LeverGeometry
    side: int
    sense: int                  #: +1 if positive theta is counter-clockwise in the plane
    node: int                   #: lever NodeRigidBody2D
    lever_body: int             #: lever ObjectRigidBody2D
    hinge: int                  #: ObjectJointRevolute2D
    spring: int                 #: ObjectConnectorCoordinateSpringDamper (neck + wall)
    rim_marker: int
    e_a_local: np.ndarray       #: load direction (toward the holder) in holder coordinates
    load: int | None = None     #: LoadForceVector (caller-supplied F_n)
    contact: int | None = None  #: rim/plane contact connector
    plane: object = None
    holder_node: int | None = None
    _force: float = field(default=0.0, repr=False)

    def rotation(self, mbs) -> float:
        """Lever rotation theta relative to the holder [rad] (0 = free spring angle)."""
        exu = _exu.exudyn()
        th_l = float(mbs.GetNodeOutput(self.node, exu.OutputVariableType.Coordinates)[2])
        th_h = 0.0
        if self.holder_node is not None:
            th_h = float(mbs.GetNodeOutput(self.holder_node, exu.OutputVariableType.Coordinates)[2])
        return self.sense * (th_l - th_h)

    def gap(self, mbs) -> float:
        """Gap delta between belt and side opening [m] (< 0: closed, pressed on the wall)."""
        return float(self.geometry.gap(self.rotation(mbs)))

    def flow_area(self, mbs) -> float:
        """Open flow area of the trigger [m^2]."""
        g = self.geometry
        return trigger_flow_area(self.gap(mbs), g.r_h, g.side_opening_area)

    def is_open(self, mbs) -> bool:
        """Gap at or above ``trigger.gap_threshold``."""
        return self.gap(mbs) >= self.geometry.gap_threshold

    def wall_force(self, mbs) -> float:
        """Contact force of the holder wall on the belt [N] (>= 0)."""
        return float(self.geometry.k_wall * max(0.0, -self.gap(mbs)))

    def rim_position(self, mbs) -> np.ndarray:
        """Global position of the rim point T [m]."""
        exu = _exu.exudyn()
        return np.asarray(mbs.GetMarkerOutput(self.rim_marker, exu.OutputVariableType.Position))[:2]

    def _e_a_global(self, mbs) -> np.ndarray:
        _, a = _exu.body_frame(mbs, self.body)
        return rot2(a) @ self.e_a_local

    def set_normal_force(self, mbs, force: float) -> None:
        """Set the caller-supplied normal force F_n [N] on the rim (along the holder's e_a)."""
        if self.load is None:
            raise CupmechInputError("set_normal_force: this lever was built with a plane contact")
        if not math.isfinite(force):
            raise CupmechInputError("force: must be finite [N]")
        e = self._e_a_global(mbs) * float(force)
        mbs.SetLoadParameter(self.load, "loadVector", [float(e[0]), float(e[1]), 0.0])
        self._force = float(force)

    def normal_force(self, mbs) -> float:
        """Normal force F_n on the rim [N]: the plane contact's, or the supplied one."""
        if self.contact is None:
            return self._force
        exu = _exu.exudyn()
        f = -np.asarray(mbs.GetObjectOutput(self.contact, exu.OutputVariableType.Force))[:2]
        _, n, _ = self.plane.state(mbs)
        return float(f @ n)


def add_trigger_lever(mbs, *, body, cup, model=None, axis_point_local=(0.0, 0.0),
                      axis_angle_local: float = -math.pi / 2, fulcrum_axial: float = 0.0, side: int = +1,
                      plane=None, surface=None, rim_axial: float = 0.0) -> LeverHandle:
    """Add the trigger lever of one cup to ``mbs``, hinged to the holder ``body``.

    Parameters
    ----------
    mbs : exudyn.MainSystem
    body : int
        Holder (``ObjectRigidBody2D``; ``ObjectGround`` for a fixed holder). Its initial
        coordinates and velocities must be set before the lever is added.
    cup : CupDesign
    model : ModelParams, optional
        ``lever.*``; ``contact.*`` for the rim contact (default: ``load_model_params()``).
    axis_point_local : (2,) array_like
        A point of the cup axis in body coordinates [m].
    axis_angle_local : float
        Direction n_c of the cup axis (toward the surface) in body coordinates [rad].
    fulcrum_axial : float
        Axial position of the fulcrum along n_c from ``axis_point_local`` [m].
    side : {+1, -1}
        Side of the axis on which the lever section is drawn (e_r = side * perp(n_c)).
    plane : Plane, optional
        Surface line: the rim point T gets a penalty contact with friction (``surface`` needed
        for mu). Without a plane a force load is added, set by ``set_normal_force``.
    rim_axial : float
        Axial offset of the rim point T from the fulcrum along n_c [m] (its contact face).

    Returns
    -------
    LeverHandle
    """
    from exudyn.itemInterface import (
        LoadForceVector, MarkerBodyPosition, MarkerNodeCoordinate, NodePointGround, NodeRigidBody2D,
        ObjectConnectorCoordinateSpringDamper, ObjectJointRevolute2D, ObjectRigidBody2D,
    )

    if side not in (1, -1):
        raise CupmechInputError(f"side: must be +1 or -1, got {side!r}")
    if model is None:
        from cupmech.design import load_model_params

        model = load_model_params()
    g = lever_geometry(cup, model)
    exu = _exu.exudyn()

    n_c = np.array([math.cos(axis_angle_local), math.sin(axis_angle_local)])
    e_r = side * perp(n_c)
    e_a = -n_c
    sense = 1 if float(e_r[0] * e_a[1] - e_r[1] * e_a[0]) > 0 else -1
    f_loc = np.asarray(axis_point_local, dtype=float) + fulcrum_axial * n_c + g.r * e_r
    t_rel_loc = (g.R - g.r) * e_r + rim_axial * n_c          # rim point relative to F, holder coords

    # holder initial state
    hnode = _exu.body_node(mbs, body)
    if hnode is None:
        ref = np.asarray(mbs.GetObject(body).get("referencePosition", [0.0, 0.0, 0.0]), dtype=float)
        p_b, a_b, a_ref, v_b, w_b = ref[:2], 0.0, 0.0, np.zeros(2), 0.0
    else:
        nd = mbs.GetNode(hnode)
        qr = np.asarray(nd["referenceCoordinates"], dtype=float)
        qi = np.asarray(nd["initialCoordinates"], dtype=float)
        vi = np.asarray(nd["initialVelocities"], dtype=float)
        p_b, a_b, a_ref, v_b, w_b = qr[:2] + qi[:2], qr[2] + qi[2], qr[2], vi[:2], vi[2]
    th0 = g.closed_equilibrium()
    f_glob = p_b + rot2(a_b) @ f_loc
    v_f = v_b + w_b * perp(f_glob - p_b)

    # lever node at the fulcrum; its frame coincides with the holder frame at theta = 0
    node = mbs.AddNode(NodeRigidBody2D(
        referenceCoordinates=[float(f_glob[0]), float(f_glob[1]), float(a_ref)],
        initialCoordinates=[0.0, 0.0, float(a_b - a_ref + sense * th0)],
        initialVelocities=[float(v_f[0]), float(v_f[1]), float(w_b)]))
    lever = mbs.AddObject(ObjectRigidBody2D(nodeNumber=node, mass=g.mass, inertia=g.inertia))

    m_h = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body, localPosition=[float(f_loc[0]), float(f_loc[1]), 0.0]))
    m_l = mbs.AddMarker(MarkerBodyPosition(bodyNumber=lever, localPosition=[0.0, 0.0, 0.0]))
    hinge = mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_h, m_l]))

    if hnode is None:
        gnode = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
        mc_h = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=gnode, coordinate=0))
    else:
        mc_h = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=hnode, coordinate=2))
    mc_l = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=2))
    spring = mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
        markerNumbers=[mc_h, mc_l], stiffness=g.k, damping=g.damping, offset=0.0))

    esym = exu.symbolic
    k, kw, d = float(g.k), float(g.k_wall), float(g.damping)
    r, rs, hc, rh, s = float(g.r), float(g.r_s), float(g.h_c), float(g.r_h), float(sense)

    def lever_uf(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):
        th = s * displacement
        xb = r + (rs - r) * esym.cos(th) + hc * esym.sin(th)
        dxb = -(rs - r) * esym.sin(th) + hc * esym.cos(th)
        pen = rh - xb
        fc = esym.IfThenElse(pen > 0, kw * pen, esym.Real(0.0))
        return s * (stiffness * th - fc * dxb) + damping * velocity

    from exudyn.advancedUtilities import CreateSymbolicUserFunction

    uf = CreateSymbolicUserFunction(mbs, lever_uf, "springForceUserFunction", spring)
    mbs.SetObjectParameter(spring, "springForceUserFunction", uf)
    _exu.keep_alive(mbs, uf)

    # rim point T in lever coordinates: the lever frame is the holder frame turned by
    # sense*theta (same reference angle), so the holder-frame offset from F applies
    m_rim = mbs.AddMarker(MarkerBodyPosition(bodyNumber=lever,
                                             localPosition=[float(t_rel_loc[0]), float(t_rel_loc[1]), 0.0]))
    handle = LeverHandle(body=body, geometry=g, side=side, sense=sense, node=node, lever_body=lever,
                         hinge=hinge, spring=spring, rim_marker=m_rim, e_a_local=e_a, holder_node=hnode)
    if plane is not None:
        from cupmech.model.lip_contact import add_plane_contact

        if surface is None:
            raise CupmechInputError("add_trigger_lever: a plane contact needs surface (for mu)")
        handle.contact = add_plane_contact(
            mbs, m_rim, plane, stiffness=model.contact.stiffness, damping=model.contact.damping,
            mu=surface.contact.mu, v_reg=model.contact.friction_regularisation, offset=0.0)
        handle.plane = plane
    else:
        handle.load = mbs.AddLoad(LoadForceVector(markerNumber=m_rim, loadVector=[0.0, 0.0, 0.0]))
    return handle


# ============================================================================= stand-alone
class _StandaloneLever:
    """Lever on a fixed holder with a caller-set F_n, solved statically in Exudyn."""

    def __init__(self, cup, model=None):
        from exudyn.itemInterface import ObjectGround

        self.sc, self.mbs = _exu.new_system()
        og = self.mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
        self.h = add_trigger_lever(self.mbs, body=og, cup=cup, model=model)
        self.mbs.Assemble()
        self.ss = _exu.static_settings(load_steps=1, relative_tolerance=1e-10,
                                       absolute_tolerance=1e-12 * max(self.h.geometry.k, 1e-12))
        self.q0 = np.asarray(self.mbs.systemData.GetODE2Coordinates())

    def gap(self, force: float, *, restart: bool = True) -> float:
        mbs = self.mbs
        if restart:
            mbs.systemData.SetODE2Coordinates(self.q0, configuration=_exu.exudyn().ConfigurationType.Initial)
        self.h.set_normal_force(mbs, force)
        ok = mbs.SolveStatic(self.ss, updateInitialValues=True)
        if not ok:
            raise RuntimeError(f"lever static solve failed at F_n = {force} N")
        return self.h.gap(mbs)


def lever_gap_curve(cup, forces, model=None) -> np.ndarray:
    """Gap delta(F_n) [m] of the simulated lever for each normal force in ``forces`` [N].

    Exudyn static solves of the lever on a fixed holder (each from the previous solution, in
    the given order); negative values mean the belt is still pressed on the wall (closed).
    """
    f = np.asarray(forces, dtype=float).reshape(-1)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise CupmechInputError("forces: must be finite and >= 0 N")
    sl = _StandaloneLever(cup, model)
    out = np.empty_like(f)
    for i, fi in enumerate(f):
        out[i] = sl.gap(float(fi), restart=False)
    return out


def simulated_activation_force(cup, model=None, *, rtol: float = 1e-8) -> float:
    """Activation force [N]: F_n at which the simulated gap reaches ``trigger.gap_threshold``.

    Root of ``delta_sim(F_n) - gap_threshold`` (Brent) over Exudyn static solves of the lever.
    """
    from scipy.optimize import brentq

    sl = _StandaloneLever(cup, model)
    thr = cup.trigger.gap_threshold
    from cupmech.physics.trigger import activation_force

    f_eq1 = activation_force(thr, **cup.eq1_args())
    lo, hi = 0.0, 1.5 * f_eq1
    while sl.gap(hi) < thr:
        hi *= 2.0
        if hi > 1e6 * f_eq1:
            raise RuntimeError("simulated_activation_force: no force opens the trigger")
    return float(brentq(lambda F: sl.gap(F) - thr, lo, hi, rtol=rtol, xtol=1e-14))
