"""Planar airframe of the perching quadrotor for the impact model (Exudyn ``RigidBody2D``).

Frames. The impact is simulated in the inertial frame that moves with the surface (the surface
moves at constant velocity, so this frame is inertial and the mechanics are the same). Its
Exudyn x axis is the surface tangent Y_s, its y axis the surface normal Z_s, the surface is the
line y = 0 and the quadrotor is on the y > 0 side. A body angle theta is the rotation about X
(counter-clockwise positive); the quadrotor's Z_q is ``(-sin theta, cos theta)``, so the attitude
error phi_e of ``docs/ARCHITECTURE.md`` is the airframe angle in this frame.

Gravity, global -Z, is ``g (-sin phi_s, -cos phi_s)`` in this frame. The thrust is the terminal
thrust of Eq. (16): aligned with Z_q, F1 + F2 = m g, no moment (F1 = F2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["AirframeHandle", "add_airframe", "gravity_in_surface_frame", "outline_points"]


def gravity_in_surface_frame(phi_s: float, g: float) -> tuple[float, float]:
    """Gravity vector [m/s^2] in the surface frame (x = Y_s, y = Z_s)."""
    return (-g * math.sin(phi_s), -g * math.cos(phi_s))


def outline_points(quad) -> list[tuple[float, float]]:
    """Airframe outline points (y_q, z_q) [m] in the body frame, from ``QuadGeometry.outline``."""
    return [(float(p[0]), float(p[1])) for p in quad.geometry.outline()]


@dataclass
class AirframeHandle:
    """Exudyn indices of the airframe: node, body, COM marker, thrust load (the contact loads of
    the impact pre-step act on the node, :func:`cupmech.model._exu.add_generalized_forces`)."""

    node: int
    body: int
    marker: int
    load_thrust: int
    mass: float
    inertia: float
    thrust: float


def add_airframe(mbs, *, mass: float, inertia: float, position, angle: float, velocity,
                 gravity, thrust: float) -> AirframeHandle:
    """Add the airframe rigid body with gravity and thrust (the contact loads: the impact model's
    generalized force on the node).

    Parameters
    ----------
    mbs : exudyn.MainSystem
    mass : float
        Airframe mass [kg] (system mass minus the separately modelled sliders).
    inertia : float
        Roll inertia about the COM [kg m^2].
    position : (float, float)
        Initial COM position in the surface frame [m].
    angle : float
        Initial angle [rad] (= phi_e).
    velocity : (float, float)
        Initial COM velocity relative to the surface [m/s].
    gravity : (float, float)
        Gravity vector [m/s^2].
    thrust : float
        Collective thrust [N] along the body y axis (Z_q).
    """
    import exudyn as exu
    from exudyn.itemInterface import (LoadForceVector, LoadMassProportional,
                                      MarkerBodyMass, MarkerBodyRigid, NodeRigidBody2D,
                                      ObjectRigidBody2D)

    node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[position[0], position[1], angle],
                                       initialVelocities=[velocity[0], velocity[1], 0.0]))
    body = mbs.AddObject(ObjectRigidBody2D(nodeNumber=node, mass=mass, inertia=inertia))
    mm = mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
    mbs.AddLoad(LoadMassProportional(markerNumber=mm, loadVector=[gravity[0], gravity[1], 0.0]))
    mk = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    lth = mbs.AddLoad(LoadForceVector(markerNumber=mk, loadVector=[0.0, thrust, 0.0], bodyFixed=True))
    del exu
    return AirframeHandle(int(node), int(body), int(mk), int(lth), mass, inertia, thrust)
