r"""Outer-cup lip of the SS-Cup as a flexible ANCF beam in the section plane.

Model
-----
The conical lip skirt (Table I: wall thickness ``t1``; design file ``[lip]``: ``root_radius`` r0,
``cone_angle`` alpha from the cup axis, ``free_length`` L) is cut by the sagittal plane of the
impact. Each side of the axis is a planar cantilever of ``ObjectANCFCable2D`` elements (cubic
Hermite, geometrically exact axial strain and curvature), clamped to the rigid holder
(``ObjectRigidBody2D``) at ``root_local`` with direction ``angle_local``.

Section properties (per side)
    * effective width ``b = pi * r_m``: half of the mean circumference of the skirt,
      ``r_m = r0 + (L/2) sin(alpha)``; each side of the planar section stands for one half of
      the axisymmetric skirt, so the two sides together carry the whole cup;
    * rectangular section ``b x t1``; bending stiffness ``EI = E/(1-nu^2) * b t1^3 / 12`` (a
      shell wall bends as a plate strip: the hoop curvature is constrained), axial stiffness
      ``EA = E b t1``; ``E = cup.E_outer`` from the silicone's Shore A by Gent's relation,
      ``nu = cup.materials.rubber_poisson``;
    * mass per length ``rho b t1`` (``cup.materials.rubber_density``).

Hoop stiffness (what the planar beam lacks)
    A planar strip bends freely, but a shell of revolution cannot move a point radially by
    ``u_r`` without stretching its hoop fibres: hoop strain ``eps_theta = u_r / r``, hoop membrane
    force ``N_theta = E t eps_theta`` and, with the hoop curvature ``1/r``, a radial restoring
    pressure ``N_theta / r = (E t / r^2) u_r``. This is the classic analogy of the axisymmetric
    shell with a beam on an elastic (Winkler) foundation (Timoshenko & Woinowsky-Krieger,
    *Theory of Plates and Shells*, 1959, Sec. 114; Hetenyi, *Beams on Elastic Foundation*,
    1946): ``D w'''' + (E t / r^2) w = q`` for the cylinder. For the cone the foundation acts
    on the *radial* component of the displacement, and its modulus per unit area varies with the
    local radius ``r(s) = r0 + s sin(alpha)``. Per unit length of the planar beam of width ``b``
    the foundation stiffness is

    .. math:: k_f(s) = \frac{E\,t_1\,b}{r(s)^2}\quad[\mathrm{N/m^2}],

    applied as discrete linear springs (``ObjectConnectorLinearSpringDamper``) between the
    beam and the holder at the Gauss points of every element (stiffness ``k_f(s_g) w_g h/2``;
    ``w_g`` Gauss weights, ``h`` element length), acting along the holder-fixed radial
    direction, so they rotate with the holder and leave rigid motion free. Gauss points
    integrate the foundation energy to O(h^4) (nodal lumping would only give O(h^2); see
    ``tests/test_lip_beam.py``). The shell's bending boundary layer ``1/beta = sqrt(r t)/1.285``
    (2.7 mm for the SS-Cup) sets the element count (``model.lip.elements``).

Structural damping
    Stiffness-proportional (Rayleigh ``beta``) damping with ``beta = 2 zeta / omega_1``
    (``zeta = model.lip.damping_ratio``) on bending, axial strain and foundation springs;
    ``omega_1`` is the estimated first bending frequency of the cantilever on its mean
    foundation, ``omega_1^2 = (1.8751^4 EI/(rho A L^4)) + cos^2(alpha) k_f_mean/(rho A)``.

Contact with the surface
    Penalty contact of the lip's outer face (the centre line offset by ``t1/2``: a lip edge of
    radius ``t1/2``) with a surface line :class:`Plane` at contact points on the nodes
    (and, for ``model.lip.contact_points_per_element = 2``, the element mid points). Normal force
    per point ``F_n = max(0, k_c p + d_c p_dot)`` for penetration ``p > 0`` (``model.contact
    .stiffness`` / ``.damping``, per contact point), regularised Coulomb friction
    ``F_t = -mu F_n v_t / sqrt(v_t^2 + v_reg^2)`` (``mu = surface.contact.mu``,
    ``v_reg = model.contact.friction_regularisation``), ``v_t`` the sliding velocity relative to
    the moving surface. The law is an Exudyn *symbolic* user function of an
    ``ObjectConnectorCartesianSpringDamper`` (evaluated in C++) for planes that are fixed, move
    at constant velocity or ride on an Exudyn marker; a plane whose motion is a Python callable
    uses the same law as a Python user function (slower).

Active-set contact (``add_ancf_lip(..., active_set=True)``, used by the full impact model)
    The law above switches inside the user function (``p > 0``, the clamp at 0, the friction
    sigmoid of width ``v_reg``), and Newton iterating across the switches of many lip points
    can cycle: in a sealed, sliding impact full Newton alternated between two iterates and
    Exudyn halved the step ~200 times. In active-set form every contact point carries a state
    (in contact or not; sticking or slipping with a sign; a stick anchor) that is frozen during
    a Newton solve, so the force is smooth in the coordinates:
    ``F_n = a (k_c p + d_c p_dot)``, stick ``F_t = -(k_t (x_t - x_a) + d_t v_t)``, slip
    ``F_t = -s mu F_n`` (``a`` in {0, 1}, ``s`` in {-1, +1}, ``x_t`` the tangential position
    relative to the moving surface). After each Newton solve :meth:`LipHandle
    .update_contact_set` (:func:`update_contact_states`) updates the states from the
    converged state -- contact where ``p > 0`` and ``k_c p + d_c p_dot > 0``; stick -> slip when the stick
    force exceeds ``mu F_n``; slip -> stick when the sliding velocity reverses, the anchor set
    so that the force is continuous -- and Exudyn repeats the step while they change
    (discontinuous iteration). A consistent set gives the law above with exact Coulomb friction
    (stick spring ``k_t = k_c``, ``d_t = d_c`` as the reduced model's friction contacts,
    ``cupmech.model.cup.contact._friction``) instead of the regularised one; this also holds a
    perched cup without the creep ``v ~ v_reg F_t/(mu F_n)`` of regularised friction.

Contract used by the assembly (``cupmech/model/impact.py``)
-----------------------------------------------------------
``add_ancf_lip(mbs, *, body, root_local, angle_local, cup, model, surface, plane,
n_elements=None, side=+1) -> LipHandle``

* ``body``: Exudyn object number of the holder (``ObjectRigidBody2D`` or ``ObjectGround``);
  its *initial* coordinates and velocities must be set before the lip is added (the lip
  nodes start in the holder's initial pose and velocity).
* ``root_local`` [m], ``angle_local`` [rad]: clamp point and lip direction in body coordinates;
  :func:`lip_mount` computes them from the cup design.
* ``side = +1``: the lip lies counter-clockwise of the cup axis (``lip = R(+alpha) axis``),
  ``-1`` clockwise. The cup axis (direction ``n_c`` of the paper, pointing out of the cup
  toward the surface) is taken as ``angle_local - side*alpha`` through the point
  ``root_local - side*r0*perp(axis)``.
* ``plane``: :class:`Plane` (point, unit normal pointing out of the surface toward the cup,
  velocity; or ``motion(t)``; or an Exudyn ``marker`` of a moving surface body).

:class:`LipHandle` read-outs (all SI, from the current Exudyn state):
``normal_force(mbs)`` [N] (sum over contact points, >= 0), ``tangential_force(mbs)`` [N]
(along the plane tangent ``perp(normal)``), ``contact_gaps(mbs)`` [m], ``tip_gap(mbs)`` [m]
(signed distance of the lip edge's outer face from the plane; <= roughness means the edge
seals), ``seal_gap(mbs)`` [m] (smallest gap along the lip: the leak height the pneumatics
sees), ``section_area(mbs)`` [m^2] and ``chamber_volume(mbs)`` [m^3] (this side's half of the
chamber, Pappus half-revolution), ``chamber_volume_rate(mbs)`` [m^3/s] (lip, holder and plane
velocities), ``chamber_state(mbs)`` (volume, rate, seal gap, projected area in one pass: the
cheap call for a pre-step function), ``projected_area(mbs)`` [m^2], ``tip_position(mbs)``,
``readout(mbs, q, qt)`` (volume, seal gap, contact forces from a shared state vector) and, for
active-set lips, ``update_contact_set(mbs, q, qt, t)`` (post-Newton). Built with
``compiled_loads=True``, a lip's foundation, contact, weight and suction are left to
:class:`cupmech.model.lip_loads.LipLoads`, which evaluates them, the read-outs and the
contact-set updates of all lips in compiled passes (the full impact model,
:mod:`cupmech.model.impact_full`).
Suction: ``set_pressure_difference(mbs, dp)`` loads the lip with ``dp = p_a - p_chamber`` [Pa]
as a follower pressure on its outer face; the holder carries ``dp (pi R^2 - sum of the two
sides' projected areas)``. :func:`cupmech.model.pneumatics.simulate_cup_press` is the
reference coupling of lips, lever and pneumatics in a pre-step function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cupmech.errors import CupmechInputError
from cupmech.model import _exu
from cupmech.model._exu import perp, rot2, unit2
from cupmech.model.lip_contact import (Plane, active_set_contact_force, add_plane_contact, plane_contact_force,
                                       update_contact_states)

__all__ = [
    "LipSection", "LipHandle", "lip_section", "lip_mount", "add_ancf_lip",
    "add_cantilever", "static_cantilever_tip",
]

#: first cantilever eigenvalue (beta_1 L) of Euler-Bernoulli theory
_BETA1L = 1.8751040687119611

#: A lip whose smallest gap at the start of a step (:meth:`LipHandle.readout`) exceeds this [m]
#: and which has no point in contact skips its contact-set update: in one step of 1e-4 s at
#: the impact speeds (< 3 m/s) it moves less than 0.3 mm.
_SKIP_GAP = 1.0e-3


# ============================================================================= section properties
@dataclass(frozen=True)
class LipSection:
    """Planar-section properties of one lip side (SI)."""

    length: float          #: free length L [m]
    thickness: float       #: wall thickness t1 [m]
    width: float           #: effective width b = pi r_m [m]
    mean_radius: float     #: r_m [m]
    root_radius: float     #: r0 [m]
    cone_angle: float      #: alpha [rad]
    E: float               #: Young's modulus [Pa]
    nu: float              #: Poisson ratio [1]
    density: float         #: [kg/m^3]

    @property
    def EI(self) -> float:
        """Bending stiffness [N m^2] = E/(1-nu^2) b t^3/12 (plate strip)."""
        return self.E / (1.0 - self.nu**2) * self.width * self.thickness**3 / 12.0

    @property
    def EA(self) -> float:
        """Axial stiffness [N] = E b t."""
        return self.E * self.width * self.thickness

    @property
    def rho_A(self) -> float:
        """Mass per length [kg/m]."""
        return self.density * self.width * self.thickness

    def radius_at(self, s):
        """Radius r(s) [m] of the reference lip at arc length ``s`` [m] from the root."""
        return self.root_radius + np.asarray(s, dtype=float) * math.sin(self.cone_angle)

    def foundation_stiffness(self, s):
        """Hoop (Winkler) foundation stiffness per unit length k_f(s) = E t b / r(s)^2 [N/m^2]."""
        return self.E * self.thickness * self.width / self.radius_at(s) ** 2

    @property
    def beta(self) -> float:
        """Inverse boundary-layer length of the shell [1/m], (k_f/(4 EI))^(1/4) at r_m."""
        return (float(self.foundation_stiffness(self.length / 2)) / (4.0 * self.EI)) ** 0.25

    def first_frequency(self) -> float:
        """Estimated first bending angular frequency [rad/s] (cantilever + mean foundation)."""
        wb2 = _BETA1L**4 * self.EI / (self.rho_A * self.length**4)
        s = np.linspace(0.0, self.length, 33)
        kf = float(np.mean(self.foundation_stiffness(s)))
        return math.sqrt(wb2 + math.cos(self.cone_angle) ** 2 * kf / self.rho_A)


def lip_section(cup) -> LipSection:
    """:class:`LipSection` of ``cup`` (``CupDesign``): width = half the mean circumference."""
    lp = cup.lip
    r_m = lp.root_radius + 0.5 * lp.free_length * math.sin(lp.cone_angle)
    return LipSection(length=lp.free_length, thickness=cup.dimensions.t1, width=math.pi * r_m,
                      mean_radius=r_m, root_radius=lp.root_radius, cone_angle=lp.cone_angle,
                      E=cup.E_outer, nu=cup.materials.rubber_poisson,
                      density=cup.materials.rubber_density)


def lip_mount(cup, side: int = +1, *, axis_point_local=(0.0, 0.0), axis_angle_local: float = -math.pi / 2,
              root_axial: float = 0.0):
    """Clamp point and lip direction in body coordinates for one side of the cup.

    Parameters
    ----------
    cup : CupDesign
    side : {+1, -1}
        +1: lip counter-clockwise of the axis, -1: clockwise.
    axis_point_local : (2,) array_like
        A point of the cup axis in body coordinates [m] (the holder face).
    axis_angle_local : float
        Direction of the cup axis n_c (out of the cup, toward the surface) in body coords [rad].
    root_axial : float
        Axial position of the lip root along n_c from ``axis_point_local`` [m].

    Returns
    -------
    (root_local, angle_local) : (ndarray (2,), float)
    """
    side = _check_side(side)
    a = np.array([math.cos(axis_angle_local), math.sin(axis_angle_local)])
    root = np.asarray(axis_point_local, dtype=float) + root_axial * a + side * cup.lip.root_radius * perp(a)
    return root, axis_angle_local + side * cup.lip.cone_angle


def _check_side(side) -> int:
    if side not in (1, -1, 1.0, -1.0):
        raise CupmechInputError(f"side: must be +1 or -1, got {side!r}")
    return int(side)


# ============================================================================= generic cantilever
def _body_initial_state(mbs, body):
    """(position, angle, velocity, omega) of the body frame at t = 0 from node parameters."""
    node = _exu.body_node(mbs, body)
    if node is None:
        ref = np.asarray(mbs.GetObject(body).get("referencePosition", [0.0, 0.0, 0.0]), dtype=float)
        return ref[:2].copy(), 0.0, np.zeros(2), 0.0
    nd = mbs.GetNode(node)
    q = np.asarray(nd["referenceCoordinates"], dtype=float) + np.asarray(nd["initialCoordinates"], dtype=float)
    v = np.asarray(nd["initialVelocities"], dtype=float)
    return q[:2], float(q[2]), v[:2], float(v[2])


@dataclass
class _Cantilever:
    nodes: list
    cables: list
    clamp: int
    element_length: float
    foundation: list = field(default_factory=list)


def add_cantilever(mbs, *, body, root_local, angle_local, length, n_elements, EI, EA, rho_A,
                   bending_damping=0.0, axial_damping=0.0, foundation_direction_local=None,
                   foundation_stiffness=None, foundation_points: int = 2,
                   foundation_damping_factor: float = 0.0, exudyn_elements: int | None = None) -> _Cantilever:
    """Straight ANCF cantilever clamped to ``body`` (the building block of the lip).

    Parameters
    ----------
    body : int
        Rigid 2D body (or ground) the beam is clamped to.
    root_local, angle_local
        Clamp point [m] and beam direction [rad] in body coordinates.
    length : float
        Beam length [m].
    n_elements : int
        Number of ``ObjectANCFCable2D`` elements (>= 1).
    EI, EA, rho_A : float
        Bending stiffness [N m^2], axial stiffness [N], mass per length [kg/m].
    bending_damping, axial_damping : float
        ANCF material damping [N m^2 s], [N s].
    foundation_direction_local : (2,) array_like, optional
        Body-fixed direction of the Winkler springs (the lip's radial direction).
    foundation_stiffness : callable or float, optional
        k_f(s) [N/m^2] per unit length as a function of arc length ``s`` [m] from the root.
    foundation_points : int
        Gauss-Legendre points per element carrying foundation springs (1..4); 0 lumps them on
        the nodes (trapezoidal rule, for the convergence comparison).
    foundation_damping_factor : float
        Stiffness-proportional damping factor beta [s] of the foundation springs.
    exudyn_elements : int, optional
        Only the first ``exudyn_elements`` elements from the root become ``ObjectANCFCable2D``
        (the root element carries the clamp); the nodes of all are added, the other elements are
        left to the caller (:class:`cupmech.model.lip_loads.LipLoads`). Default: all.
    """
    from exudyn.itemInterface import (
        MarkerBodyRigid, NodePoint2DSlope1, ObjectANCFCable2D, ObjectConnectorLinearSpringDamper,
        ObjectJointGeneric,
    )

    n_el = int(n_elements)
    if n_el < 1 or n_el > 256:
        raise CupmechInputError(f"n_elements: must be in 1..256, got {n_elements!r}")
    if not (length > 0 and EI > 0 and EA > 0 and rho_A > 0):
        raise CupmechInputError("cantilever: length, EI, EA and rho_A must be > 0")
    exu = _exu.exudyn()
    p_b, a_b, v_b, w_b = _body_initial_state(mbs, body)
    R = rot2(a_b)
    root_g = p_b + R @ np.asarray(root_local, dtype=float)
    d_loc = np.array([math.cos(angle_local), math.sin(angle_local)])
    d_g = R @ d_loc
    h = length / n_el

    nodes = []
    for i in range(n_el + 1):
        x = root_g + d_g * (i * h)
        vel = v_b + w_b * perp(x - p_b)
        # slope rate of a rigidly rotating, unstretched beam: omega x d
        dvel = w_b * perp(d_g)
        nodes.append(mbs.AddNode(NodePoint2DSlope1(
            referenceCoordinates=[x[0], x[1], d_g[0], d_g[1]],
            initialVelocities=[vel[0], vel[1], dvel[0], dvel[1]])))
    n_exu = n_el if exudyn_elements is None else max(1, min(int(exudyn_elements), n_el))
    cables = [mbs.AddObject(ObjectANCFCable2D(
        nodeNumbers=[nodes[i], nodes[i + 1]], length=h, massPerLength=rho_A, bendingStiffness=EI,
        axialStiffness=EA, bendingDamping=bending_damping, axialDamping=axial_damping))
        for i in range(n_exu)]

    m_body = _exu.rigid_marker(mbs, body, root_local, angle_local)
    m_beam = mbs.AddMarker(MarkerBodyRigid(bodyNumber=cables[0], localHT=exu.HT(translation=[0.0, 0.0, 0.0])))
    clamp = mbs.AddObject(ObjectJointGeneric(markerNumbers=[m_body, m_beam], constrainedAxes=[1, 1, 0, 0, 0, 1]))

    springs = []
    if foundation_stiffness is not None:
        e_r = unit2(foundation_direction_local, "foundation_direction_local")
        for e, xi, kk in foundation_layout(n_el, h, foundation_stiffness, foundation_points):
            p_loc = np.asarray(root_local, dtype=float) + d_loc * (e * h + xi)
            m0 = _exu.rigid_marker(mbs, body, p_loc, 0.0)
            m1 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=cables[e], localHT=exu.HT(translation=[xi, 0.0, 0.0])))
            springs.append(mbs.AddObject(ObjectConnectorLinearSpringDamper(
                markerNumbers=[m0, m1], stiffness=kk, damping=foundation_damping_factor * kk,
                axisMarker0=[float(e_r[0]), float(e_r[1]), 0.0])))
    return _Cantilever(nodes=nodes, cables=cables, clamp=clamp, element_length=h, foundation=springs)


def foundation_layout(n_el: int, h: float, foundation_stiffness, foundation_points: int = 2) -> list:
    """The foundation springs of a cantilever of ``n_el`` elements of length ``h`` [m] (see
    :func:`add_cantilever`): ``(element, xi [m], stiffness [N/m])`` each, at the Gauss points of
    every element (``foundation_points`` 1..4) or lumped on the nodes (0, trapezoidal), with the
    stiffness ``k_f(s) w`` of the arc ``w`` it stands for; springs of zero stiffness are left out."""
    kf = foundation_stiffness if callable(foundation_stiffness) else (lambda s, _k=float(foundation_stiffness): _k)
    if foundation_points == 0:           # nodal lumping (trapezoidal)
        pts = [(e, xi, w) for e in range(n_el) for xi, w in ((0.0, 0.5), (h, 0.5))]
        pts = [(e, xi, w * h) for e, xi, w in pts if not (e == 0 and xi == 0.0)]
    else:
        if not 1 <= int(foundation_points) <= 4:
            raise CupmechInputError("foundation_points: must be 0 (nodal) or 1..4 Gauss points")
        xg, wg = np.polynomial.legendre.leggauss(int(foundation_points))
        pts = [(e, 0.5 * h * (1.0 + xi), 0.5 * h * w) for e in range(n_el) for xi, w in zip(xg, wg)]
    out = []
    for e, xi, wlen in pts:
        kk = float(kf(e * h + xi)) * wlen
        if kk > 0:
            out.append((e, float(xi), kk))
    return out


# ============================================================================= the lip
@dataclass
class LipHandle:
    """Exudyn items of one lip side and its read-outs (see the module docstring)."""

    body: int
    side: int
    section: LipSection
    plane: Plane
    nodes: list
    cables: list
    clamp: int
    foundation: list
    contact_connectors: list
    contact_points: list          #: (element index, local x [m]) of each contact point
    contact_offset: float         #: t1/2 [m]
    axis_point_local: np.ndarray  #: cup axis point (holder face level of the clamp) [m]
    axis_angle_local: float       #: cup axis n_c direction in body coordinates [rad]
    _ref: np.ndarray = field(repr=False, default=None)     # node reference coords (n, 4)
    _idx: np.ndarray = field(repr=False, default=None)     # ODE2 indices (n, 4)
    pressure_loads: list = field(default_factory=list)     #: LoadForceVector per node 0..n
    _dp: float = field(repr=False, default=0.0)
    _S: np.ndarray = field(repr=False, default=None)
    _bref: np.ndarray = field(repr=False, default=None)
    _bidx: np.ndarray = field(repr=False, default=None)
    #: ``(k [N/m], d [N s/m], mu [1], v_reg [m/s])`` of the contact connectors (stick spring
    #: of the active-set form: ``k``, ``d``)
    contact_law: tuple = None
    #: connectors in active-set form (:func:`add_plane_contact`)
    active_set: bool = False
    _flags: np.ndarray = field(repr=False, default=None)
    _slip: np.ndarray = field(repr=False, default=None)
    _anchor: np.ndarray = field(repr=False, default=None)
    _last_gap: float = field(repr=False, default=-math.inf)   # seal gap of the last readout [m]
    #: loads left to :class:`cupmech.model.lip_loads.LipLoads` (``compiled_loads``; else None):
    #: foundation springs ``(element, xi [m], stiffness [N/m], damping [N s/m])``, their
    #: holder-side points (body coordinates [m]), the springs' body-fixed direction, gravity [m/s^2]
    foundation_points: list = None
    foundation_local: list = None
    foundation_direction: tuple = None
    gravity: tuple = None
    #: with compiled loads, the elements after the root's are left to LipLoads too:
    #: ``(EI [N m^2], EA [N], bending damping [N m^2 s], axial damping [N s])``
    beam: tuple = None

    # -- state access ------------------------------------------------------------------
    @property
    def edge_node(self) -> int:
        """Node number of the lip edge (tip)."""
        return self.nodes[-1]

    @property
    def n_elements(self) -> int:
        """ANCF elements of this side (``cables`` holds the Exudyn ones; with compiled loads only
        the root element's)."""
        return len(self.nodes) - 1

    def _finish(self, mbs) -> None:
        """Cache reference coordinates and ODE2 indices (call after ``mbs.Assemble()``)."""
        self._ref = np.array([mbs.GetNode(n)["referenceCoordinates"] for n in self.nodes], dtype=float)
        self._idx = np.array([[mbs.GetNodeODE2Index(n) + j for j in range(4)] for n in self.nodes])
        bnode = _exu.body_node(mbs, self.body)
        if bnode is None:
            ref = np.asarray(mbs.GetObject(self.body).get("referencePosition", [0.0, 0.0, 0.0]), dtype=float)
            self._bref = np.array([ref[0], ref[1], 0.0])
            self._bidx = None
        else:
            self._bref = np.asarray(mbs.GetNode(bnode)["referenceCoordinates"], dtype=float)[:3]
            i0 = mbs.GetNodeODE2Index(bnode)
            self._bidx = np.array([i0, i0 + 1, i0 + 2])

    def _state_vectors(self, mbs, q=None, qt=None):
        """Lip node coordinates (n, 4), their rates, holder pose (3,) and its rate (3,).

        ``q``, ``qt``: the system's ODE2 coordinates and velocities as numpy arrays (read from
        ``mbs`` when omitted)."""
        if self._idx is None:
            self._finish(mbs)
        if q is None:
            sd = mbs.systemData
            q = np.asarray(sd.GetODE2Coordinates())
            qt = np.asarray(sd.GetODE2Coordinates_t())
        if self._bidx is None:
            b, bt = self._bref, np.zeros(3)
        else:
            b, bt = self._bref + q[self._bidx], qt[self._bidx]
        return self._ref + q[self._idx], qt[self._idx], b, bt

    def node_state(self, mbs):
        """``(q, q_t)``: node coordinates (n, 4) ``[x, y, x', y']`` [m, 1] and their rates."""
        q, qt, _, _ = self._state_vectors(mbs)
        return q, qt

    def _interp(self) -> np.ndarray:
        """Matrix S (n_c, n_nodes*4) with contact point positions = S @ q (x and y separately)."""
        if getattr(self, "_S", None) is None:
            h = self.section.length / self.n_elements
            S = np.zeros((len(self.contact_points), 2 * len(self.nodes)))   # weights of (pos, slope) per node
            for k, (e, xi) in enumerate(self.contact_points):
                S[k, 2 * e:2 * e + 4] = hermite_weights(xi, h)
            self._S = S
        return self._S

    def _interpolate(self, q) -> np.ndarray:
        """Contact point positions (n_c, 2) from node coordinates q (n, 4) (or their rates)."""
        qq = q.reshape(-1, 2)            # rows: pos_0, slope_0, pos_1, slope_1, ...
        return self._interp() @ qq

    def _points(self, mbs):
        """Positions and velocities of the contact points (n_c, 2)."""
        q, qt = self.node_state(mbs)
        return self._interpolate(q), self._interpolate(qt)

    # -- read-outs -------------------------------------------------------------------------
    def tip_position(self, mbs) -> np.ndarray:
        """Global position of the lip edge (centre line end) [m]."""
        q, _ = self.node_state(mbs)
        return q[-1, :2].copy()

    def contact_gaps(self, mbs) -> np.ndarray:
        """Signed gaps [m] of the lip's outer face at the contact points (< 0: penetration)."""
        x, _ = self._points(mbs)
        return self.plane.signed_distance(x, mbs) - self.contact_offset

    def tip_gap(self, mbs) -> float:
        """Signed distance [m] of the lip edge's outer face from the plane."""
        return float(self.plane.signed_distance(self.tip_position(mbs), mbs) - self.contact_offset)

    def seal_gap(self, mbs) -> float:
        """Smallest gap [m] between lip and plane along the lip (the leak height, if > 0)."""
        return float(np.min(self.contact_gaps(mbs)))

    def _contact_kwargs(self):
        k, d, mu, vr = self.contact_law
        return dict(stiffness=k, damping=d, mu=mu, stick_stiffness=k, stick_damping=d, offset=self.contact_offset)

    def update_contact_set(self, mbs, q=None, qt=None, t=None) -> int:
        """Active-set connectors: update each contact point's state (contact, stick/slip,
        anchor; :func:`update_contact_states`) from the current state at time ``t`` [s] and
        write the changed ones to the connectors. Returns the number of points whose contact or
        stick/slip state changed (0: the set is consistent). Call from a post-Newton user
        function; 0 and no effect without ``active_set``."""
        if not self.active_set:
            return 0
        if self._last_gap > _SKIP_GAP and not self._flags.any():
            return 0       # >= 1 mm from the plane at the start of the step: cannot touch in it
        q_, qt_, _, _ = self._state_vectors(mbs, q, qt)
        x = self._interpolate(q_)
        xd = self._interpolate(qt_)
        p, n, vp = self.plane.state(mbs, t)
        a, sg, anc, changes = update_contact_states(x, xd, p, n, vp, self._flags, self._slip, self._anchor,
                                                    **self._contact_kwargs())
        k, d = self.contact_law[0], self.contact_law[1]
        moved = np.nonzero((a != self._flags) | (sg != self._slip) | ((anc != self._anchor) & (sg == 0.0) & (a > 0)))[0]
        co = self.contact_connectors
        setp = mbs.SetObjectParameter
        for i in moved.tolist():
            setp(co[i], "stiffness", [k, float(a[i]), k])
            setp(co[i], "damping", [d, float(sg[i]), d])
            setp(co[i], "offset", [0.0, 0.0, float(anc[i])])
        self._flags, self._slip, self._anchor = a, sg, anc
        return changes

    def contact_states(self):
        """``(flags, slip, anchors)`` of the active-set contact points (copies)."""
        return self._flags.copy(), self._slip.copy(), self._anchor.copy()

    def readout(self, mbs, q=None, qt=None, eps: float = 1e-6, with_rate: bool = True):
        """Everything the impact model needs from this side, in one pass over the state.

        Parameters
        ----------
        mbs : exudyn.MainSystem
        q, qt : ndarray, optional
            The system's ODE2 coordinates [m, 1, rad] and velocities (read once per step by the
            caller and shared by all lips; read from ``mbs`` when omitted).
        eps : float
            Time increment [s] of the one-sided difference of the volume rate.
        with_rate : bool
            False skips the volume rate (returned as 0.0; half the cost).

        Returns
        -------
        tuple
            ``(chamber_volume [m^3], chamber_volume_rate [m^3/s], seal_gap [m],
            projected_area [m^2], normal_force [N], tangential_force [N])``; the forces are the
            contact law at the contact points (:func:`plane_contact_force`, or
            :func:`active_set_contact_force` with the current states), i.e. what the connectors
            apply in this state (equal to :meth:`normal_force` / :meth:`tangential_force` to
            round-off, without one Exudyn call per connector).
        """
        sv = self._state_vectors(mbs, q, qt)
        ps = self.plane.state(mbs)
        g, gd = self._geometry(mbs, sv, ps)
        qn, a0, ax, p, n = g
        v0 = self._half_volume(g)
        rate = 0.0
        if with_rate:
            g1 = tuple(x + eps * xd for x, xd in zip(g, gd))
            rate = (self._half_volume(g1) - v0) / eps
        x = self._interpolate(qn)
        xd = self._interpolate(sv[1])
        gaps = (x - p) @ n - self.contact_offset
        d = qn[-1, :2] - a0
        r_edge = abs(float(d[0] * -ax[1] + d[1] * ax[0]))
        area = 0.5 * math.pi * max(r_edge**2 - self.section.root_radius**2, 0.0)
        gmin = float(np.min(gaps))
        fn = ft = 0.0
        if self.contact_law is not None:
            if self.active_set:
                if self._flags.any():
                    _, fns, fts = active_set_contact_force(x, xd, p, n, ps[2], self._flags, self._slip,
                                                           self._anchor, **self._contact_kwargs())
                    fn, ft = float(np.sum(fns)), float(np.sum(fts))
            elif gmin < 0.0:
                k, dmp, mu, vr = self.contact_law
                _, fns, fts = plane_contact_force(x, xd, p, n, ps[2], stiffness=k, damping=dmp, mu=mu, v_reg=vr,
                                                  offset=self.contact_offset)
                fn, ft = float(np.sum(fns)), float(np.sum(fts))
        self._last_gap = gmin
        return v0, rate, gmin, area, fn, ft

    def _forces(self, mbs):
        exu = _exu.exudyn()
        p, n, _ = self.plane.state(mbs)
        f = np.array([np.asarray(mbs.GetObjectOutput(c, exu.OutputVariableType.Force))[:2]
                      for c in self.contact_connectors])
        # connector output is the force on the surface; the lip receives -f
        return -f, n

    def normal_force(self, mbs) -> float:
        """Total normal contact force of the surface on this lip side [N] (>= 0)."""
        f, n = self._forces(mbs)
        return float(np.sum(f @ n))

    def tangential_force(self, mbs) -> float:
        """Total friction force of the surface on the lip along ``perp(normal)`` [N]."""
        f, n = self._forces(mbs)
        return float(np.sum(f @ perp(n)))

    def contact_force_vector(self, mbs) -> np.ndarray:
        """Total contact force of the surface on this lip side, global (2,) [N]."""
        f, _ = self._forces(mbs)
        return f.sum(axis=0)

    # -- pressure ----------------------------------------------------------------------------
    def set_pressure_difference(self, mbs, dp: float, q=None) -> tuple:
        """Load the lip with the pressure difference ``dp = p_ambient - p_chamber`` [Pa].

        The atmosphere presses the lip's outer face toward the chamber: a follower line load
        ``-dp b n_out`` (``n_out = side * perp(tangent)``, the outward normal of the current
        lip, ``b`` the section width), lumped on the nodes (``h/2`` at the root and the edge,
        ``h`` inside; the root share goes through the clamp into the holder). With
        ``b = pi r_m`` its axial resultant on the undeformed lip is exactly ``dp`` times the half
        annulus the lip covers (:meth:`projected_area`). Call from a pre-step function each step; the
        holder carries the rest of the suction force, ``dp * (pi R^2 - 2 projected_area)`` for
        the two sides of a cup (:meth:`projected_area`).

        ``q``: the system's ODE2 coordinates (numpy array; read from ``mbs`` when omitted).
        Returns the resultant ``(F_x [N], F_y [N], M_z [N m])`` of the nodal loads, the moment
        about the global origin, so that a caller can take exactly that much off the holder.
        """
        if not math.isfinite(dp):
            raise CupmechInputError("dp: must be finite [Pa]")
        q = self._state_vectors(mbs, q, q)[0] if q is not None else self.node_state(mbs)[0]
        h = self.section.length / self.n_elements
        t = q[:, 2:]
        norm = np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-300)
        c = -dp * self.section.width * h * self.side / norm
        fx = c * -t[:, 1]                         # -dp b h * side * perp(t)/|t|
        fy = c * t[:, 0]
        fx[0] *= 0.5                              # root node: its half goes through the clamp
        fy[0] *= 0.5
        fx[-1] *= 0.5
        fy[-1] *= 0.5
        for ld, a, b in zip(self.pressure_loads, fx.tolist(), fy.tolist()):
            mbs.SetLoadParameter(ld, "loadVector", [a, b, 0.0])
        self._dp = float(dp)
        return float(fx.sum()), float(fy.sum()), float(np.dot(q[:, 0], fy) - np.dot(q[:, 1], fx))

    def projected_area(self, mbs) -> float:
        """Area [m^2] the current lip covers in the mouth plane: half annulus from the root
        radius to the edge radius (distances from the cup axis)."""
        g, _ = self._geometry(mbs)
        q, a0, ax = g[0], g[1], g[2]
        r_edge = abs(float((q[-1, :2] - a0) @ perp(ax)))
        return 0.5 * math.pi * max(r_edge**2 - self.section.root_radius**2, 0.0)

    # -- chamber geometry ------------------------------------------------------------------
    def _geometry(self, mbs, sv=None, plane_state=None):
        """Chamber boundary data and their rates: ``(g, g_dot)`` with ``g = (q, a0, ax, p, n)``
        (lip node coordinates, cup-axis point and direction, plane point and normal)."""
        q, qt, b, bt = self._state_vectors(mbs) if sv is None else sv
        c, s_ = math.cos(b[2]), math.sin(b[2])
        lx, ly = self.axis_point_local
        a0 = np.array([b[0] + c * lx - s_ * ly, b[1] + s_ * lx + c * ly])
        ca, sa = math.cos(self.axis_angle_local + b[2]), math.sin(self.axis_angle_local + b[2])
        ax = np.array([ca, sa])
        w = bt[2]
        a0d = np.array([bt[0] - w * (a0[1] - b[1]), bt[1] + w * (a0[0] - b[0])])
        axd = np.array([-w * sa, w * ca])
        p, n, vp = self.plane.state(mbs) if plane_state is None else plane_state
        return (q, a0, ax, p, n), (qt, a0d, axd, vp, np.zeros(2))

    def _dense(self, q) -> np.ndarray:
        """Centre-line samples (m, 2) from the root to the edge (``_CHAMBER_SAMPLES`` per element)."""
        if getattr(self, "_Sd", None) is None:
            self._Sd = _dense_interp(self.n_elements, self.section.length / self.n_elements)
        return self._Sd @ q.reshape(-1, 2)

    def _half_volume(self, g) -> float:
        """This side's half chamber volume [m^3] (see :meth:`section_polygon`)."""
        q, a0, ax, p, n = g
        return float(_chamber_half_volumes(self._dense(q)[None], a0[None], ax[None], p, n, self.contact_offset,
                                           0.5 * self.section.thickness + self.section.length)[0])

    def _polygon(self, g) -> np.ndarray:
        """The chamber half-section without the volume cap: holder face, lip to the seal line,
        plane (or perpendicular) to the axis (repeated closure points removed)."""
        q, a0, ax, p, n = g
        pos = self._dense(q)
        gg = (pos - p) @ n - self.contact_offset
        touch = np.nonzero(gg <= 0.0)[0]
        if touch.size:
            k = int(touch[0])
            lam = 1.0 if k == 0 else gg[k - 1] / (gg[k - 1] - gg[k])
            xs = pos[max(k - 1, 0)] + lam * (pos[k] - pos[max(k - 1, 0)])
        else:
            k = int(np.argmin(gg))
            xs = pos[k]
        an = float(ax @ n)
        s_hit = float((p - a0) @ n) / an if abs(an) > 1e-12 else -1.0
        if abs(an) > 0.1 and s_hit > 0.0:
            tail = [xs - float((xs - p) @ n) * n, a0 + s_hit * ax]
        else:
            tail = [a0 + float((xs - a0) @ ax) * ax]
        return np.vstack([a0[None, :], pos[:k], xs[None, :], np.array(tail)])

    def section_polygon(self, mbs) -> np.ndarray:
        """Half-section of the chamber on this side (global points, (m, 2)) [m].

        Bounded by the holder face (axis point to clamp), the lip centre line from the clamp to
        the seal line -- where the lip's outer face first reaches the plane, going from the root
        (interpolated between centre-line samples; a lip not touching is closed at its point
        nearest to the plane) -- then the plane to where the axis meets it, and the cup axis. The
        lip beyond the seal line (an edge curled up while the lip seals further in) encloses
        outside air and is not counted. At first touch of the edge this is the frustum to the
        edge plus the disc under the mouth; pressing on, it shrinks. The volume
        (:meth:`chamber_volume`) is capped at the mouth closure plus a cylinder of height
        ``t/2 + L`` under the mouth (t lip thickness, L free length), which keeps a cup far from
        the plane bounded; it varies continuously with the lip and plane states except when a
        second contact region forms nearer the root (an air bubble is then trapped outside the
        new seal line). The closure is perpendicular to the axis when the axis is nearly parallel
        to the plane or meets it behind the holder face.
        """
        return self._polygon(self._geometry(mbs)[0])

    @staticmethod
    def _area(poly) -> float:
        x, y = poly[:, 0], poly[:, 1]
        return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))

    @staticmethod
    def _volume(poly, a0, ax) -> float:
        """pi * integral of r dA over the polygon, r = distance from the axis (a0, ax)."""
        d = poly - a0
        r = np.abs(d[:, 1] * ax[0] - d[:, 0] * ax[1])
        z = d[:, 0] * ax[0] + d[:, 1] * ax[1]
        r0, r1, z0, z1 = r[:-1], r[1:], z[:-1], z[1:]
        acc = float(np.dot(r0 + r1, r0 * z1 - r1 * z0)) + (r[-1] + r[0]) * (r[-1] * z[0] - r[0] * z[-1])
        return math.pi * abs(acc) / 6.0

    def section_area(self, mbs) -> float:
        """Area of :meth:`section_polygon` [m^2]."""
        return self._area(self.section_polygon(mbs))

    def chamber_volume(self, mbs) -> float:
        """This side's half of the chamber volume [m^3]: pi * (first moment of the half-section
        about the cup axis) (Pappus, half a revolution); the two sides make the whole chamber
        (the holder/trigger volume inside it is not subtracted)."""
        g, _ = self._geometry(mbs)
        return self._half_volume(g)

    def chamber_state(self, mbs, eps: float = 1e-6):
        """All the pneumatics needs from this side in one pass over the state:
        ``(chamber_volume [m^3], chamber_volume_rate [m^3/s], seal_gap [m], projected_area [m^2])``."""
        g, gd = self._geometry(mbs)
        q, a0, ax, p, n = g
        v0 = self._half_volume(g)
        g1 = tuple(x + eps * xd for x, xd in zip(g, gd))
        v1 = self._half_volume(g1)
        gaps = (self._interpolate(q) - p) @ n - self.contact_offset
        d = q[-1, :2] - a0
        r_edge = abs(float(d[0] * -ax[1] + d[1] * ax[0]))
        area = 0.5 * math.pi * max(r_edge**2 - self.section.root_radius**2, 0.0)
        return v0, (v1 - v0) / eps, float(np.min(gaps)), area

    def chamber_volume_rate(self, mbs, eps: float = 1e-6) -> float:
        """d(chamber_volume)/dt [m^3/s]: directional derivative along the current velocities of
        the lip nodes, the holder (axis) and the plane (one-sided difference over ``eps`` [s])."""
        g, gd = self._geometry(mbs)
        v0 = self._half_volume(g)
        g1 = tuple(x + eps * xd for x, xd in zip(g, gd))
        v1 = self._half_volume(g1)
        return float((v1 - v0) / eps)


#: centre-line samples per ANCF element for the chamber boundary (cubic Hermite interpolation)
_CHAMBER_SAMPLES = 4


def _dense_points(n_el: int, h: float, m: int = _CHAMBER_SAMPLES) -> list:
    """``(element, xi [m])`` of the chamber's centre-line samples: the root, then ``m`` per element."""
    return [(0, 0.0)] + [(e, h * (j + 1) / m) for e in range(n_el) for j in range(m)]


def _dense_interp(n_el: int, h: float, m: int = _CHAMBER_SAMPLES) -> np.ndarray:
    """Hermite weights (k, 2 (n_el+1)) of ``m`` samples per element from the root to the edge."""
    pts = _dense_points(n_el, h, m)
    S = np.zeros((len(pts), 2 * (n_el + 1)))
    for k, (e, xi) in enumerate(pts):
        S[k, 2 * e:2 * e + 4] = hermite_weights(xi, h)
    return S


def hermite_weights(xi: float, h: float) -> np.ndarray:
    """Cubic Hermite weights ``(S1, S2, S3, S4)`` of an ANCF cable element of length ``h`` [m] at
    ``xi`` in [0, h] [m]: a point is ``S1 r_0 + S2 r_0' + S3 r_1 + S4 r_1'`` (node positions
    ``r``, slopes ``r'``)."""
    z = xi / h
    return np.array([1 - 3 * z**2 + 2 * z**3, h * (z - 2 * z**2 + z**3), 3 * z**2 - 2 * z**3, h * (-z**2 + z**3)])


def _chamber_half_volumes(pos, a0, ax, p, n, offset, cap_height):
    """Half chamber volumes (L,) [m^3] of lip sides with centre-line samples ``pos`` (L, m, 2)
    from the root to the edge, cup axes (``a0`` (L, 2), ``ax`` (L, 2)) and the plane (p, n).

    The chamber is bounded by the holder face, the lip from its root to where its outer face
    first reaches the plane (linear interpolation between samples; the lip beyond that seal
    line, e.g. a curled-up edge, encloses outside air), the plane from there to the axis, and
    the axis. A lip not touching the plane is closed at its point nearest to the plane. The
    volume is capped at the mouth closure (lip to its edge, then perpendicular to the axis)
    plus a cylinder of height ``cap_height`` under the mouth, which keeps a cup far from the
    plane bounded; where the plane closure does not apply (axis nearly parallel to the plane or
    meeting it behind the holder face) the closure is perpendicular to the axis."""
    L, m = pos.shape[0], pos.shape[1]
    g = (pos - p) @ n - offset                                     # (L, m) outer-face gaps
    touch = g <= 0.0
    has = touch.any(axis=1)
    first = np.where(has, np.argmax(touch, axis=1), np.argmin(g, axis=1))
    lo = np.maximum(first - 1, 0)
    ar = np.arange(L)
    g0, g1 = g[ar, lo], g[ar, first]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(has & (first > 0), g0 / (g0 - g1), 1.0)
    lam = np.clip(np.nan_to_num(lam, nan=1.0), 0.0, 1.0)
    xs = pos[ar, lo] + lam[:, None] * (pos[ar, first] - pos[ar, lo])  # (L, 2) closure point
    idx = np.arange(m)[None, :]
    body = np.where((idx >= first[:, None])[:, :, None], xs[:, None, :], pos)   # samples, then xs
    foot = xs - ((xs - p) @ n)[:, None] * n[None, :]
    an = ax @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        s_hit = ((p - a0) @ n) / an
    use = (np.abs(an) > 0.1) & (s_hit > 0.0)
    hit = a0 + np.where(use, s_hit, 0.0)[:, None] * ax
    perp_pt = a0 + np.einsum("ld,ld->l", xs - a0, ax)[:, None] * ax
    tail = np.where(use[:, None, None], np.stack([foot, hit], axis=1), np.stack([perp_pt, perp_pt], axis=1))
    v = _volumes(np.concatenate([a0[:, None, :], body, tail], axis=1), a0, ax)
    edge = pos[:, -1, :]
    mouth = a0 + np.einsum("ld,ld->l", edge - a0, ax)[:, None] * ax
    r_edge = np.abs((edge - a0)[:, 0] * -ax[:, 1] + (edge - a0)[:, 1] * ax[:, 0])
    cap = _volumes(np.concatenate([a0[:, None, :], pos, mouth[:, None, :]], axis=1), a0, ax) \
        + 0.5 * math.pi * r_edge**2 * cap_height
    return np.minimum(v, cap)


def _volumes(poly, a0, ax) -> np.ndarray:
    """Vectorised :meth:`LipHandle._volume`: polygons (L, m, 2), axes (L, 2) -> volumes (L,)."""
    d = poly - a0[:, None, :]
    r = np.abs(d[:, :, 1] * ax[:, 0:1] - d[:, :, 0] * ax[:, 1:2])
    z = d[:, :, 0] * ax[:, 0:1] + d[:, :, 1] * ax[:, 1:2]
    r0, r1, z0, z1 = r[:, :-1], r[:, 1:], z[:, :-1], z[:, 1:]
    acc = np.einsum("lm,lm->l", r0 + r1, r0 * z1 - r1 * z0) + (r[:, -1] + r[:, 0]) * (r[:, -1] * z[:, 0] - r[:, 0] * z[:, -1])
    return math.pi * np.abs(acc) / 6.0


def add_ancf_lip(mbs, *, body, root_local, angle_local, cup, model, surface, plane: Plane,
                 n_elements: int | None = None, side: int = +1, contact_points_per_element: int | None = None,
                 foundation: bool = True, active_set: bool = False, gravity=None,
                 compiled_loads: bool = False) -> LipHandle:
    """Add one ANCF lip side clamped to ``body`` in contact with ``plane`` (see module docstring).

    Parameters
    ----------
    mbs : exudyn.MainSystem
    body : int
        Holder body (``ObjectRigidBody2D``; ``ObjectGround`` for a fixed holder).
    root_local : (2,) array_like
        Clamp point in body coordinates [m].
    angle_local : float
        Lip direction in body coordinates [rad].
    cup : CupDesign
    model : ModelParams
        ``lip.elements``, ``lip.damping_ratio``, ``lip.contact_points_per_element``,
        ``contact.stiffness/damping/friction_regularisation``.
    surface : SurfaceDesign
        ``contact.mu``.
    plane : Plane
    n_elements : int, optional
        Elements per lip side (default ``model.lip.elements``).
    side : {+1, -1}
    contact_points_per_element : {1, 2}, optional
        1: contact points on the element end nodes; 2: also on the mid points.
    foundation : bool
        Include the hoop-stiffness Winkler springs (True for the physical lip).
    active_set : bool
        Contact connectors in active-set form with Coulomb stick/slip (module docstring); the
        caller must then call :meth:`LipHandle.update_contact_set` after every Newton solve (a
        post-Newton user function returning the number of changes), otherwise the lip never
        touches.
    gravity : (2,) array_like, optional
        Gravitational acceleration [m/s^2] on the lip's own mass (mass-proportional load per
        element); none by default (0.4 g per side).
    compiled_loads : bool
        Leave the foundation, contact, weight and pressure loads, and all ANCF elements but the
        root's (which carries the clamp), out of ``mbs`` and only record them on the handle, for
        :class:`cupmech.model.lip_loads.LipLoads` (the same laws in one compiled pass; needs
        ``active_set`` and a plane fixed or moving at constant velocity).

    Returns
    -------
    LipHandle
        Call nothing else before ``mbs.Assemble()``; the read-outs work afterwards.
    """
    from exudyn.itemInterface import MarkerBodyPosition, MarkerNodePosition

    side = _check_side(side)
    if not isinstance(plane, Plane):
        raise CupmechInputError("plane: must be a cupmech.model.lip_contact.Plane")
    sec = lip_section(cup)
    n_el = int(n_elements if n_elements is not None else model.lip.elements)
    cpe = int(contact_points_per_element if contact_points_per_element is not None
              else getattr(model.lip, "contact_points_per_element", 1))
    if cpe not in (1, 2):
        raise CupmechInputError("contact_points_per_element: must be 1 or 2")

    beta_d = 2.0 * model.lip.damping_ratio / sec.first_frequency()
    axis_angle = float(angle_local) - side * sec.cone_angle
    ax = np.array([math.cos(axis_angle), math.sin(axis_angle)])
    e_r = side * perp(ax)                       # radial direction (outward) of this side
    axis_point = np.asarray(root_local, dtype=float) - sec.root_radius * e_r

    if compiled_loads and not (active_set and foundation):
        raise CupmechInputError("compiled_loads: needs active_set=True and the foundation")
    in_mbs = foundation and not compiled_loads
    cant = add_cantilever(
        mbs, body=body, root_local=root_local, angle_local=angle_local, length=sec.length,
        n_elements=n_el, EI=sec.EI, EA=sec.EA, rho_A=sec.rho_A, bending_damping=beta_d * sec.EI,
        axial_damping=beta_d * sec.EA,
        foundation_direction_local=e_r if in_mbs else None,
        foundation_stiffness=sec.foundation_stiffness if in_mbs else None,
        foundation_points=2, foundation_damping_factor=beta_d, exudyn_elements=1 if compiled_loads else None)

    h = cant.element_length
    law = (float(model.contact.stiffness), float(model.contact.damping), float(surface.contact.mu),
           float(model.contact.friction_regularisation))
    pts = []
    for e in range(n_el):
        if cpe == 2:
            pts.append((e, 0.5 * h))
        pts.append((e, h))
    handle = dict(body=body, side=side, section=sec, plane=plane, nodes=cant.nodes, cables=cant.cables,
                  clamp=cant.clamp, contact_points=pts, contact_offset=0.5 * sec.thickness, axis_point_local=axis_point,
                  axis_angle_local=axis_angle, contact_law=law, active_set=bool(active_set),
                  _flags=np.zeros(len(pts)), _slip=np.zeros(len(pts)), _anchor=np.zeros(len(pts)))
    if compiled_loads:
        if plane.motion is not None or plane.marker is not None:
            raise CupmechInputError("compiled_loads: the plane must be fixed or move at constant velocity")
        layout = foundation_layout(n_el, h, sec.foundation_stiffness, 2)
        d_loc = np.array([math.cos(angle_local), math.sin(angle_local)])
        root = np.asarray(root_local, dtype=float)
        return LipHandle(foundation=[], contact_connectors=[],
                         foundation_points=[(e, xi, kk, beta_d * kk) for e, xi, kk in layout],
                         foundation_local=[tuple(root + d_loc * (e * h + xi)) for e, xi, _ in layout],
                         foundation_direction=(float(e_r[0]), float(e_r[1])),
                         gravity=None if gravity is None else (float(gravity[0]), float(gravity[1])),
                         beam=(sec.EI, sec.EA, beta_d * sec.EI, beta_d * sec.EA), **handle)
    connectors = []
    for e, xi in pts:
        if xi == h:
            mk = mbs.AddMarker(MarkerNodePosition(nodeNumber=cant.nodes[e + 1]))
        else:
            mk = mbs.AddMarker(MarkerBodyPosition(bodyNumber=cant.cables[e], localPosition=[xi, 0.0, 0.0]))
        connectors.append(add_plane_contact(
            mbs, mk, plane, stiffness=law[0], damping=law[1], mu=law[2], v_reg=law[3],
            offset=0.5 * sec.thickness, active_set=active_set))

    from exudyn.itemInterface import LoadForceVector, LoadMassProportional, MarkerBodyMass

    if gravity is not None:
        gv = [float(gravity[0]), float(gravity[1]), 0.0]
        for cb in cant.cables:
            mbs.AddLoad(LoadMassProportional(markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=cb)), loadVector=gv))
    p_loads = [mbs.AddLoad(LoadForceVector(markerNumber=mbs.AddMarker(MarkerNodePosition(nodeNumber=nd)),
                                           loadVector=[0.0, 0.0, 0.0])) for nd in cant.nodes]
    return LipHandle(pressure_loads=p_loads, foundation=cant.foundation, contact_connectors=connectors, **handle)


def static_cantilever_tip(n_elements: int, *, EI: float, EA: float, length: float, load: float,
                          foundation_k: float | None = None, foundation_points: int = 2,
                          load_steps: int = 1, angle: float = 0.0) -> tuple[float, float]:
    """Static tip displacement of a clamped ANCF cantilever under a transverse dead tip load.

    Builds a ground-clamped beam with :func:`add_cantilever` (optionally on a uniform Winkler
    foundation ``foundation_k`` [N/m^2] acting transversely) and solves it with Exudyn's static
    solver. Returns ``(v, u)``: tip deflection along the load and shortening along the axis [m].
    """
    from exudyn.itemInterface import LoadForceVector, MarkerNodePosition, ObjectGround

    sc, mbs = _exu.new_system()
    og = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    d = np.array([math.cos(angle), math.sin(angle)])
    nrm = perp(d)
    cant = add_cantilever(mbs, body=og, root_local=(0.0, 0.0), angle_local=angle, length=length,
                          n_elements=n_elements, EI=EI, EA=EA, rho_A=1.0,
                          foundation_direction_local=nrm if foundation_k else None,
                          foundation_stiffness=foundation_k, foundation_points=foundation_points)
    mt = mbs.AddMarker(MarkerNodePosition(nodeNumber=cant.nodes[-1]))
    mbs.AddLoad(LoadForceVector(markerNumber=mt, loadVector=[load * nrm[0], load * nrm[1], 0.0]))
    mbs.Assemble()
    ss = _exu.static_settings(load_steps=load_steps, relative_tolerance=1e-10,
                              absolute_tolerance=1e-7 * abs(load) + 1e-300)
    ok = mbs.SolveStatic(ss)
    if not ok:
        raise RuntimeError("static_cantilever_tip: Exudyn static solver did not converge")
    exu = _exu.exudyn()
    x = np.asarray(mbs.GetNodeOutput(cant.nodes[-1], exu.OutputVariableType.Position))[:2]
    return float((x - d * length) @ nrm), float(length - x @ d)
