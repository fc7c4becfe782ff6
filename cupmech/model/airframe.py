"""Planar airframe of the perching quadrotor for the impact model (Exudyn ``RigidBody2D``).

Frames. The impact is simulated in the inertial frame that moves with the surface (the surface
moves at constant velocity, so this frame is inertial and the mechanics are the same). Its
Exudyn x axis is the surface tangent Y_s, its y axis the surface normal Z_s, the surface is the
line y = 0 and the quadrotor is on the y > 0 side. A body angle theta is the rotation about X
(counter-clockwise positive); the quadrotor's Z_q is ``(-sin theta, cos theta)``, so the attitude
error phi_e of ``docs/ARCHITECTURE.md`` is the airframe angle in this frame.

Gravity, global -Z, is ``g (-sin phi_s, -cos phi_s)`` in this frame. The thrust is the terminal
thrust of Eq. (16): aligned with Z_q, collective F1 + F2 = m g. During the impact the vehicle
holds the surface's attitude (Sec. IV-B: "at the end of the trajectories, the quadrotor is
commanded to hold the attitude consistent with the surface"; :class:`AttitudeHold`, the flight
simulation's attitude loop and mixer, :mod:`cupmech.planner.controller`) until it is stalled;
``quadrotor.control.contact_thrust = "cut_at_perch"`` keeps F1 = F2 (no moment) and cuts the
thrust at the perch instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cupmech.model._jit import njit
from cupmech.model.cup.contact import _friction
from cupmech.model.cup.slots import (B_C, B_FX, B_FY, B_M, B_OM, B_S, B_VX, B_VY, B_X, B_Y, P_C_AIR, P_CN,
                                     P_K_AIR, P_KT, P_MU, P_OUT_REACH)

__all__ = ["AirframeHandle", "AttitudeHold", "add_airframe", "gravity_in_surface_frame", "outline_points",
           "outline_contact"]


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


class AttitudeHold:
    """The rotor-pair lifts of a vehicle holding the surface's attitude on contact.

    The commanded attitude is the surface's (airframe angle 0 in the surface frame), the
    collective is the terminal thrust of Eq. (16) (``m g``, the middle of the lift range). The
    attitude loop and the mixer are the flight simulation's
    (:class:`cupmech.planner.controller.AttitudeLoop`,
    :func:`~cupmech.planner.controller.mix_and_saturate`: lifts in [0, F_max] with attitude
    priority), the lifts follow their commands through the first-order motor lag (exact over a
    step, as :func:`cupmech.planner.closedloop.plant_step`). :meth:`stall` stops the motors.

    Parameters
    ----------
    quad : QuadrotorDesign
        ``mass`` (system mass, inertia J), ``geometry.d_s``, ``limits.F_max``, ``control``.
    """

    def __init__(self, quad):
        from cupmech.planner.controller import AttitudeLoop, mix_and_saturate

        self._mix = mix_and_saturate
        ctl = quad.control
        self.loop = AttitudeLoop(omega_n=ctl.attitude_omega_n, zeta=ctl.attitude_zeta,
                                 tau_motor=ctl.motor_time_constant)
        self.collective = quad.mass.system * quad.mass.gravity
        self.f_max = quad.limits.F_max
        self.d_s = quad.geometry.d_s
        self.J = quad.mass.inertia_J
        #: rotor-pair lifts [N] (front +Y_q, rear -Y_q); at impact the terminal state, F1 = F2
        self.F1 = self.F2 = 0.5 * self.collective
        self.running = True
        self._dt = self._a = -1.0          # the lag factor of the last step (cached)

    def step(self, phi: float, omega: float, dt: float) -> tuple[float, float]:
        """Advance the lifts by ``dt`` [s] from the airframe angle ``phi`` [rad] (surface frame)
        and rate ``omega`` [rad/s]; return the collective lift [N] along Z_q and the roll moment
        ``d_s (F1 - F2)`` [N m]."""
        if self.running:
            alpha = self.loop.angular_acceleration_command(0.0, phi, omega)
            F1c, F2c = self._mix(self.collective, alpha * self.J / self.d_s, self.f_max)
        else:
            F1c = F2c = 0.0
        tau = self.loop.tau_motor
        if dt != self._dt:
            self._dt, self._a = dt, (1.0 if tau <= 0.0 else 1.0 - math.exp(-dt / tau))
        a = self._a
        self.F1 += (F1c - self.F1) * a
        self.F2 += (F2c - self.F2) * a
        return self.F1 + self.F2, self.d_s * (self.F1 - self.F2)

    def stall(self) -> None:
        """Stop the motors (Sec. IV-B: "the quadrotor is stalled if its height doesn't change
        for a period"); the lifts decay with the motor lag."""
        self.running = False


@njit
def outline_contact(B, prm, outline, O):
    """Contact of the airframe outline with the surface (kernel of the impact pre-step, after
    the cups' suction): the outline points ``outline`` (airframe frame) that penetrate the
    surface get a penalty force (``prm[P_K_AIR]``, ``prm[P_C_AIR]``) with stick-spring friction
    (anchors in ``O``) on the airframe's body row ``B[0]``. Returns the outline's normal force
    [N]."""
    a = B[0]
    c, sn = a[B_C], a[B_S]
    f_air = 0.0
    if a[B_Y] < prm[P_OUT_REACH]:
        mu, kt = prm[P_MU], prm[P_KT]
        ct = prm[P_CN]
        k_air, c_air = prm[P_K_AIR], prm[P_C_AIR]
        for i in range(outline.shape[0]):
            px, py = outline[i, 0], outline[i, 1]
            ry = sn * px + c * py
            y = a[B_Y] + ry
            if y < 0.0:
                rx = c * px - sn * py
                vx = a[B_VX] - a[B_OM] * ry
                vy = a[B_VY] + a[B_OM] * rx
                fn = -k_air * y - c_air * vy
                if fn < 0.0:
                    fn = 0.0
                ft = _friction(O[i], 0, a[B_X] + rx, vx, fn, mu, kt, ct)
                a[B_FX] += ft
                a[B_FY] += fn
                a[B_M] += rx * fn - ry * ft
                f_air += fn
            else:
                O[i, 1] = 0.0
    return f_air
