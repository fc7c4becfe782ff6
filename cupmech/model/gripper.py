"""Grippers of the impact model: the MD-Gripper slider-chute wheel and the fixed Conv-Cups.

Layout (Table II, ``geometry/quadrotor.toml``, assumed meaning written there): two grippers at
``y_q = +-d_l2`` from the COM; the lip plane of the (middle) cup at ``z_q = -d_l1``.

*Wheel* (Sec. II-B, Fig. 4c): the slider runs in an arc chute, i.e. it rotates about the virtual
pivot at ``r_w`` above the middle cup's lip plane. It is a ``RigidBody2D`` joined to the airframe
by a ``JointRevolute2D`` at the pivot; the two return springs, the chute friction (viscous) and the
end stops at +-travel act on the relative angle through one ``CoordinateSpringDamperExt``. Cup i
sits at angle ``beta_i`` (``GripperDesign.cup_angles``) with its mouth centre at
``pivot + r_w (sin beta_i, -cos beta_i)`` and direction n_c = ``(sin beta_i, -cos beta_i)``.
The slider's mass is concentrated near the cups: its COM lies ``r_cm = r_g * mean(cos beta_i)``
below the pivot with ``r_g = sqrt(slider_inertia / slider_mass)`` (the radius of gyration about
the pivot), and its inertia about the COM is ``slider_inertia - m r_cm^2``.

End stops carry the silicone-pad damping ratio of the model (not perfectly elastic), and the
chute has load-proportional Coulomb friction (bristle stick/slip of the connector, friction
torque ``mu_c r_c |F|``, see :func:`chute_parameters`; ``mu_c = 0`` unless the design gives it).

*Fixed* (Conv-Cups, Sec. IV-B): the cups are rigidly part of the airframe at the same lip plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["CupMount", "HolderHandle", "GripperHandle", "gripper_sides", "add_gripper", "slider_com_geometry", "chute_parameters"]


@dataclass
class CupMount:
    """Where a cup sits: carrying body (``-1`` airframe, else gripper index), local mouth centre
    ``(cx, cy)`` [m] relative to that body's COM and local cup direction ``(nx, ny)``."""

    name: str
    carrier: int
    cx: float
    cy: float
    nx: float
    ny: float
    #: index of the cup's own holder body in ``GripperHandle.holders`` (compliant mount), -1:
    #: the cup is part of its carrier
    holder: int = -1


@dataclass
class HolderHandle:
    """A cup's holder on a compliant mount: Exudyn node and body, the hinge connector, mass."""

    node: int
    body: int
    spring: int
    mass: float


@dataclass
class GripperHandle:
    """Exudyn indices of one gripper and its cup mounts."""

    side: float
    pivot_b: tuple
    node: int = -1
    body: int = -1
    spring: int = -1
    mass: float = 0.0
    com_b: tuple = (0.0, 0.0)
    mounts: list = field(default_factory=list)
    #: chute Coulomb friction torque per newton of slider load, ``mu_c r_c`` [N m/N] (0: none)
    chute_friction_arm: float = 0.0
    #: chute end stops left to the caller (``explicit_stops``): ``(k [N m/rad], c [N m s/rad],
    #: lower, upper [rad])`` of the slider angle relative to the airframe; None: in Exudyn
    stops: tuple | None = None
    #: the cups' holders on compliant mounts (``GripperDesign.mount``), in mount order
    holders: list = field(default_factory=list)
    #: slider COM below the pivot [m] (after the holders took their mass)
    r_cm: float = 0.0


def gripper_sides(quad) -> tuple[float, ...]:
    """Gripper positions along Y_q: ``(+1, -1)`` (front, rear) when d_l2 > 0, else one central."""
    return (1.0, -1.0) if quad.geometry.d_l2 > 0 else (0.0,)


def slider_com_geometry(gripper) -> tuple[float, float]:
    """``(r_cm, J_cm)``: slider COM distance below the pivot [m] and inertia about it [kg m^2]."""
    w = gripper.wheel
    rg = math.sqrt(w.slider_inertia / w.slider_mass)
    ang = gripper.cup_angles
    r_cm = rg * sum(math.cos(b) for b in ang) / len(ang)
    j = w.slider_inertia - w.slider_mass * r_cm**2
    return r_cm, max(j, 0.05 * w.slider_inertia)


def _side_name(side: float) -> str:
    return "front" if side > 0 else ("rear" if side < 0 else "centre")


def chute_parameters(gripper) -> tuple[float, float]:
    """``(mu_c, r_c)``: Coulomb friction coefficient of the slider in its arc chute [1] and the
    chute's bearing radius about the virtual pivot [m].

    Read from ``wheel.chute_friction`` / ``wheel.chute_radius`` when the design provides them;
    otherwise ``mu_c = 0`` (a frictionless chute, the behaviour before the mechanism existed)
    and ``r_c = r_w - L`` (the slider rides behind the cups, ``L`` the SS-Cup length).
    """
    w = gripper.wheel
    mu_c = float(getattr(w, "chute_friction", 0.0) or 0.0)
    r_c = getattr(w, "chute_radius", None)
    if r_c is None:
        r_c = max(w.r_w - gripper.cup.dimensions.L, 0.25 * w.r_w)
    return mu_c, float(r_c)


def add_gripper(mbs, *, gripper, quad, side: float, airframe, position, angle, velocity, gravity,
                stop_damping_ratio: float = 0.0, explicit_stops: bool = False):
    """Add one gripper at ``y_q = side * d_l2``; return a :class:`GripperHandle`.

    ``position``, ``angle``, ``velocity``: initial airframe COM state in the surface frame; the
    slider starts at the middle position moving rigidly with the airframe.

    ``stop_damping_ratio``: damping ratio of the chute end stops (``c = 2 zeta sqrt(k_stop J)``
    with the slider's inertia J about the pivot); 0 gives perfectly elastic stops.

    The chute is the connector's bristle (stick/slip) friction: the impact model sets its
    dynamic friction torque every step to ``mu_c r_c |F|`` with the slider's current contact
    load ``|F|`` (:func:`chute_parameters`, ``GripperHandle.chute_friction_arm``); the bristle
    stiffness is the end-stop stiffness.

    ``explicit_stops`` (a frictionless chute only): the return spring is a plain
    ``ObjectConnectorCoordinateSpringDamper`` and the end stops' law is returned in
    ``GripperHandle.stops`` for the caller to apply (the reduced impact model's pre-step
    kernel); with chute friction the bristle connector is kept.
    """
    from exudyn.itemInterface import (LoadMassProportional,
                                      MarkerBodyMass, MarkerBodyRigid, MarkerNodeCoordinate, NodeGenericData,
                                      NodeRigidBody2D, ObjectConnectorCoordinateSpringDamper,
                                      ObjectConnectorCoordinateSpringDamperExt,
                                      ObjectJointRevolute2D, ObjectRigidBody2D)

    g = quad.geometry
    y_g = side * g.d_l2
    n_cups = len(gripper.cup_angles)
    # cups named by the sign of their angle beta on the wheel (neg / mid / pos)
    names = ["neg", "mid", "pos"] if n_cups == 3 else [f"{i}" for i in range(n_cups)]
    mp = gripper.mount
    if gripper.kind == "fixed":
        h = GripperHandle(side=side, pivot_b=(y_g, -g.d_l1))
        h.mounts.append(CupMount(f"{_side_name(side)}/fixed", -1, y_g, -g.d_l1, 0.0, -1.0))
        if mp.compliant:
            _add_holders(mbs, h, mp, airframe.body, airframe.node, position, angle, velocity, gravity)
        return h
    w = gripper.wheel
    pivot_b = (y_g, -g.d_l1 + w.r_w)
    r_cm, j_cm = slider_com_geometry(gripper)
    m_slider = w.slider_mass
    if mp.compliant:
        r_cm, j_cm, m_slider = _slider_without_holders(gripper, r_cm, j_cm)
    c, s = math.cos(angle), math.sin(angle)
    com_b = (pivot_b[0], pivot_b[1] - r_cm)
    px = position[0] + c * com_b[0] - s * com_b[1]
    py = position[1] + s * com_b[0] + c * com_b[1]
    node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[px, py, angle],
                                       initialVelocities=[velocity[0], velocity[1], 0.0]))
    body = mbs.AddObject(ObjectRigidBody2D(nodeNumber=node, mass=m_slider, inertia=j_cm))
    mm = mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
    mbs.AddLoad(LoadMassProportional(markerNumber=mm, loadVector=[gravity[0], gravity[1], 0.0]))
    m_air = mbs.AddMarker(MarkerBodyRigid(bodyNumber=airframe.body, localPosition=[pivot_b[0], pivot_b[1], 0.0]))
    m_sl = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, r_cm, 0.0]))
    mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_air, m_sl]))
    c0 = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=airframe.node, coordinate=2))
    c1 = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=2))
    c_stop = 2.0 * stop_damping_ratio * math.sqrt(w.stop_stiffness * w.slider_inertia)
    mu_c, r_c = chute_parameters(gripper)
    stops = None
    if explicit_stops and mu_c == 0.0:
        spring = mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
            markerNumbers=[c0, c1], stiffness=w.rotational_stiffness, damping=w.chute_damping))
        stops = (w.stop_stiffness, c_stop, -w.travel, w.travel)
    else:
        # data node: contact/limit-stop state of the connector (required with limit stops)
        dnode = mbs.AddNode(NodeGenericData(numberOfDataCoordinates=3, initialCoordinates=[0.0, 0.0, 0.0]))
        spring = mbs.AddObject(ObjectConnectorCoordinateSpringDamperExt(
            markerNumbers=[c0, c1], nodeNumber=dnode, stiffness=w.rotational_stiffness, damping=w.chute_damping,
            useLimitStops=True, limitStopsUpper=w.travel, limitStopsLower=-w.travel,
            limitStopsStiffness=w.stop_stiffness, limitStopsDamping=c_stop,
            stickingStiffness=w.stop_stiffness if mu_c > 0.0 else 0.0,
            stickingDamping=c_stop if mu_c > 0.0 else 0.0))
    h = GripperHandle(side=side, pivot_b=pivot_b, node=int(node), body=int(body), spring=int(spring),
                      mass=m_slider, com_b=com_b, chute_friction_arm=mu_c * r_c, stops=stops, r_cm=r_cm)
    for i, beta in enumerate(gripper.cup_angles):
        nx, ny = math.sin(beta), -math.cos(beta)
        # mouth centre relative to the slider COM (which is r_cm below the pivot)
        h.mounts.append(CupMount(f"{_side_name(side)}/{names[i]}", 0, w.r_w * nx, w.r_w * ny + r_cm, nx, ny))
    if mp.compliant:
        _add_holders(mbs, h, mp, int(body), int(node), (px, py), angle, velocity, gravity)
    return h


def _slider_without_holders(gripper, r_cm: float, j_cm: float) -> tuple[float, float, float]:
    """``(r_cm, J_cm, mass)`` of a wheel slider whose cups' holders are bodies of their own
    (compliant mounts): the design's slider mass and inertia are the assembled slider, so the
    holders' mass and inertia come off it (the cups are symmetric about the middle one, so
    its centre of mass stays on the axis, ``r_cm`` below the pivot)."""
    w, mp = gripper.wheel, gripper.mount
    d = w.r_w - mp.holder_com_offset           # holder COM from the pivot
    n = len(gripper.cup_angles)
    m = w.slider_mass - n * mp.holder_mass
    if m <= 0.1 * w.slider_mass:
        from cupmech.errors import CupmechInputError

        raise CupmechInputError(f"{gripper.name}: mount.holder_mass x {n} leaves less than 10 % of wheel.slider_mass")
    # moments about the pivot (y down positive): slider r_cm, holders d cos(beta)
    ys = [d * math.cos(b) for b in gripper.cup_angles]
    y_new = (w.slider_mass * r_cm - mp.holder_mass * sum(ys)) / m
    j_pivot = j_cm + w.slider_mass * r_cm**2
    j_pivot -= n * (mp.holder_inertia + mp.holder_mass * d * d)
    j_new = j_pivot - m * y_new**2
    return y_new, max(j_new, 0.05 * w.slider_inertia), m


def _add_holders(mbs, h: GripperHandle, mp, carrier_body: int, carrier_node: int, position, angle: float,
                 velocity, gravity) -> None:
    """Give every cup mount of ``h`` its own holder body on a compliant mount: a revolute joint
    at the hinge, ``mp.hinge_offset`` behind the mouth centre on the cup axis, and a rotational
    spring-damper ``mp.bending_stiffness`` / ``mp.bending_damping`` between the carrier's and
    the holder's angle. The holder's centre of mass is ``mp.holder_com_offset`` behind the
    mouth centre; the mounts are re-written relative to it. ``position``, ``angle``,
    ``velocity``: the carrier's initial COM state (every body starts at rest relative to it)."""
    from exudyn.itemInterface import (LoadMassProportional, MarkerBodyMass, MarkerBodyRigid, MarkerNodeCoordinate,
                                      NodeRigidBody2D, ObjectConnectorCoordinateSpringDamper, ObjectJointRevolute2D,
                                      ObjectRigidBody2D)

    c, s = math.cos(angle), math.sin(angle)
    k, damp = mp.bending_stiffness, mp.bending_damping
    c_car = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=carrier_node, coordinate=2))
    for i, mt in enumerate(h.mounts):
        # holder COM and hinge in the carrier's frame
        gx, gy = mt.cx - mp.holder_com_offset * mt.nx, mt.cy - mp.holder_com_offset * mt.ny
        hx, hy = mt.cx - mp.hinge_offset * mt.nx, mt.cy - mp.hinge_offset * mt.ny
        px, py = position[0] + c * gx - s * gy, position[1] + s * gx + c * gy
        node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[px, py, angle],
                                           initialVelocities=[velocity[0], velocity[1], 0.0]))
        body = mbs.AddObject(ObjectRigidBody2D(nodeNumber=node, mass=mp.holder_mass, inertia=mp.holder_inertia))
        mm = mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
        mbs.AddLoad(LoadMassProportional(markerNumber=mm, loadVector=[gravity[0], gravity[1], 0.0]))
        m_car = mbs.AddMarker(MarkerBodyRigid(bodyNumber=carrier_body, localPosition=[hx, hy, 0.0]))
        m_hol = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body, localPosition=[hx - gx, hy - gy, 0.0]))
        mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_car, m_hol]))
        c_hol = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=2))
        spring = mbs.AddObject(ObjectConnectorCoordinateSpringDamper(markerNumbers=[c_car, c_hol], stiffness=k,
                                                                     damping=damp))
        h.holders.append(HolderHandle(int(node), int(body), int(spring), mp.holder_mass))
        h.mounts[i] = CupMount(mt.name, mt.carrier, mp.holder_com_offset * mt.nx, mp.holder_com_offset * mt.ny,
                               mt.nx, mt.ny, holder=i)
