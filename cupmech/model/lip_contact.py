"""Contact of the ANCF lip with the surface line: the :class:`Plane` (fixed, moving or on a
marker), the penalty law with regularised or active-set Coulomb friction, the contact-set update
and the Exudyn connectors that apply it (:func:`add_plane_contact`). The model is described in
:mod:`cupmech.model.lip`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from cupmech.errors import CupmechInputError
from cupmech.model import _exu
from cupmech.model._exu import perp, unit2

__all__ = ["Plane", "plane_contact_force", "active_set_contact_force", "update_contact_states",
           "add_plane_contact", "STICK_VELOCITY"]

#: Sliding speed [m/s] below which a slipping contact point sticks again (active-set
#: friction, :func:`update_contact_states`): at 1 mm/s a point moves 0.1 um per step of 1e-4 s,
#: far inside the elastic range mu F_n / k_t of its stick spring (a few um at the lip's contact
#: forces), so sticking it changes the force by less than the step's own sliding would; it is a
#: tenth of the friction regularisation velocity of the switching law.
STICK_VELOCITY = 1.0e-3


# ============================================================================= surface line
@dataclass(frozen=True)
class Plane:
    """A surface line in the section plane (the perched surface), possibly moving.

    Parameters
    ----------
    point : (2,) array_like
        A point of the line at ``t = 0`` [m] (global); with ``marker`` it is the offset of the
        line from the marker position.
    normal : (2,) array_like
        Normal of the line pointing out of the surface toward the cup (normalised here) [1].
    velocity : (2,) array_like
        Constant translation velocity of the surface [m/s] (ignored with ``motion``/``marker``).
    motion : callable, optional
        ``motion(t) -> (point, velocity)`` or ``(point, normal, velocity)`` [m, 1, m/s]: a
        prescribed motion; contact then uses a Python user function.
    marker : int, optional
        Exudyn position marker of a body carrying the surface (the line moves with it and keeps
        ``normal``); contact stays symbolic and the reaction acts on that body.
    """

    point: tuple = (0.0, 0.0)
    normal: tuple = (0.0, 1.0)
    velocity: tuple = (0.0, 0.0)
    motion: Callable | None = None
    marker: int | None = None

    def __post_init__(self):
        p = np.asarray(self.point, dtype=float).reshape(-1)
        v = np.asarray(self.velocity, dtype=float).reshape(-1)
        if p.size != 2 or not np.all(np.isfinite(p)):
            raise CupmechInputError("plane.point: must be a finite 2-vector [m]")
        if v.size != 2 or not np.all(np.isfinite(v)):
            raise CupmechInputError("plane.velocity: must be a finite 2-vector [m/s]")
        object.__setattr__(self, "point", tuple(p))
        object.__setattr__(self, "velocity", tuple(v))
        object.__setattr__(self, "normal", tuple(unit2(self.normal, "plane.normal")))
        if self.motion is not None and not callable(self.motion):
            raise CupmechInputError("plane.motion: must be a callable t -> (point, velocity)")
        if self.motion is not None and self.marker is not None:
            raise CupmechInputError("plane: give either motion or marker, not both")

    @classmethod
    def inclined(cls, phi_s: float, point=(0.0, 0.0), speed: float = 0.0, **kw) -> "Plane":
        """Surface through ``point`` inclined by ``phi_s`` [rad] from the horizontal x-axis,
        facing up-left for ``0 < phi_s < pi/2``, moving along x at ``speed`` [m/s]."""
        n = (-math.sin(phi_s), math.cos(phi_s))
        return cls(point=point, normal=n, velocity=(speed, 0.0), **kw)

    def state(self, mbs=None, t: float | None = None):
        """``(point [m], normal [1], velocity [m/s])`` of the line at time ``t`` (default: mbs time)."""
        if t is None:
            t = float(mbs.systemData.GetTime()) if mbs is not None else 0.0
        n = np.asarray(self.normal)
        if self.motion is not None:
            out = self.motion(t)
            if len(out) == 3:
                p, n, v = out
                n = unit2(n, "plane.motion normal")
            else:
                p, v = out
            return np.asarray(p, dtype=float)[:2], n, np.asarray(v, dtype=float)[:2]
        if self.marker is not None:
            exu = _exu.exudyn()
            pm = np.asarray(mbs.GetMarkerOutput(self.marker, exu.OutputVariableType.Position))[:2]
            vm = np.asarray(mbs.GetMarkerOutput(self.marker, exu.OutputVariableType.Velocity))[:2]
            return pm + np.asarray(self.point), n, vm
        v = np.asarray(self.velocity)
        return np.asarray(self.point) + v * t, n, v

    def signed_distance(self, x, mbs=None, t=None) -> np.ndarray:
        """Signed distance [m] of points ``x`` (..., 2) from the line (> 0 on the normal side)."""
        p, n, _ = self.state(mbs, t)
        return (np.asarray(x, dtype=float) - p) @ n


# ============================================================================= point contact law
def plane_contact_force(x, v, plane_point, plane_normal, plane_velocity, *, stiffness, damping,
                        mu, v_reg, offset=0.0):
    """Penalty + regularised Coulomb force [N] on a point at ``x`` [m] moving at ``v`` [m/s].

    Same law as the Exudyn contact connectors (reference implementation for tests and
    read-outs): ``p = offset - n.(x - p0)``, ``F_n = max(0, k p + d p_dot)`` if ``p > 0``;
    ``F_t = -mu F_n v_t / sqrt(v_t^2 + v_reg^2)`` along ``tau = perp(n)``. Returns
    ``(force_vector, F_n, F_t)``.
    """
    n = np.asarray(plane_normal, dtype=float)
    tau = perp(n)
    r = np.asarray(x, dtype=float) - np.asarray(plane_point, dtype=float)
    w = np.asarray(v, dtype=float) - np.asarray(plane_velocity, dtype=float)
    pen = offset - r @ n
    pen_rate = -(w @ n)
    fn = np.where(pen > 0, np.maximum(stiffness * pen + damping * pen_rate, 0.0), 0.0)
    vt = w @ tau
    ft = -mu * fn * vt / np.sqrt(vt * vt + v_reg * v_reg)
    f = np.multiply.outer(fn, n) + np.multiply.outer(ft, tau)
    return f, fn, ft


def active_set_contact_force(x, v, plane_point, plane_normal, plane_velocity, flags, slip, anchors, *,
                             stiffness, damping, mu, stick_stiffness, stick_damping, offset=0.0):
    """Contact force of the active-set law (see the module docstring) at points ``x`` [m]
    moving at ``v`` [m/s] with frozen states.

    Parameters
    ----------
    flags : array_like (n,)
        1 in contact, 0 not [1].
    slip : array_like (n,)
        0 sticking, +1/-1 slipping in the +tau / -tau direction [1] (``tau = perp(n)``).
    anchors : array_like (n,)
        Stick anchors: tangential positions [m] relative to the moving plane.
    stiffness, damping : float
        Normal penalty [N/m], [N s/m]. stick_stiffness, stick_damping: tangential stick
        spring [N/m], [N s/m]. mu: Coulomb coefficient [1]. offset: contact offset [m].

    Returns
    -------
    (force_vector (n, 2), F_n (n,), F_t (n,)) [N]
    """
    n = np.asarray(plane_normal, dtype=float)
    tau = perp(n)
    r = np.asarray(x, dtype=float) - np.asarray(plane_point, dtype=float)
    w = np.asarray(v, dtype=float) - np.asarray(plane_velocity, dtype=float)
    a = np.asarray(flags, dtype=float)
    sg = np.asarray(slip, dtype=float)
    fn = a * (stiffness * (offset - r @ n) - damping * (w @ n))
    stick = a * (1.0 - np.abs(sg))
    ft = -stick * (stick_stiffness * (r @ tau - np.asarray(anchors, dtype=float)) + stick_damping * (w @ tau)) \
        - sg * mu * fn
    f = np.multiply.outer(fn, n) + np.multiply.outer(ft, tau)
    return f, fn, ft


def update_contact_states(x, v, plane_point, plane_normal, plane_velocity, flags, slip, anchors, *,
                          stiffness, damping, mu, stick_stiffness, stick_damping, offset=0.0,
                          stick_velocity=None):
    """New active-set states from the state of a converged Newton solve.

    * contact: ``a = [p > 0 and k p + d p_dot > 0]`` (penetrating and not leaving faster than
      the spring pushes: exactly where the switching law of :func:`plane_contact_force` gives a
      force);
    * a point coming into contact sticks at its current tangential position, unless its stick
      force there, the damper's ``d_t v_t`` (the anchor at the point), already exceeds ``mu F_n``:
      then it starts in slip in the direction of that force's reaction (Coulomb at the first
      touch too: a point touching while sliding and started in stick would have its damper push
      it sideways by up to 10x the Coulomb limit for that step);
    * stick -> slip when ``|k_t (x_t - x_a) + d_t v_t| > mu F_n``, slipping in the direction
      of that force's reaction (the force is then capped at ``mu F_n``);
    * slip -> stick when ``s v_t < v_stick`` (the point has stopped sliding, or moves against
      its slip direction), with the anchor ``x_a = x_t - s mu F_n / k_t`` so that the force is
      continuous; ``v_stick =`` :data:`STICK_VELOCITY` by default. Without it a point whose
      sliding decays to zero would keep the sliding force and creep.

    Returns ``(flags, slip, anchors, n_changes)``; ``n_changes`` counts the points whose
    contact flag or stick/slip state changed (anchor moves alone do not count).
    """
    n = np.asarray(plane_normal, dtype=float)
    tau = perp(n)
    r = np.asarray(x, dtype=float) - np.asarray(plane_point, dtype=float)
    w = np.asarray(v, dtype=float) - np.asarray(plane_velocity, dtype=float)
    a0 = np.asarray(flags, dtype=float)
    s0 = np.asarray(slip, dtype=float)
    anc = np.array(anchors, dtype=float)
    xt, vt = r @ tau, w @ tau
    pen = offset - r @ n
    fn_lin = stiffness * pen - damping * (w @ n)
    a = ((pen > 0.0) & (fn_lin > 0.0)).astype(float)
    sg = np.where(a > 0.0, s0, 0.0)
    new = (a > 0.0) & (a0 <= 0.0)
    anc = np.where(new, xt, anc)
    sg = np.where(new, 0.0, sg)
    cont = (a > 0.0) & (a0 > 0.0)
    fn = np.maximum(fn_lin, 0.0)
    # stick -> slip (a new point: its anchor is at the point, the damper alone)
    spring = stick_stiffness * (xt - anc) + stick_damping * vt
    to_slip = ((cont & (s0 == 0.0)) | new) & (np.abs(spring) > mu * fn)
    sg = np.where(to_slip, np.sign(spring), sg)
    # slip -> stick
    vs = STICK_VELOCITY if stick_velocity is None else float(stick_velocity)
    to_stick = cont & (s0 != 0.0) & (s0 * vt < vs)
    anc = np.where(to_stick, xt - s0 * mu * fn / stick_stiffness, anc)
    sg = np.where(to_stick, 0.0, sg)
    changes = int(np.count_nonzero((a != a0) | (sg != np.where(a0 > 0.0, s0, 0.0))))
    return a, sg, anc, changes


def add_plane_contact(mbs, marker, plane: Plane, *, stiffness: float, damping: float, mu: float,
                      v_reg: float, offset: float = 0.0, active_set: bool = False,
                      stick_stiffness: float | None = None, stick_damping: float | None = None):
    """Penalty contact with friction of one position ``marker`` against ``plane``.

    Adds an ``ObjectConnectorCartesianSpringDamper`` whose spring force is a symbolic user
    function (Python user function for a ``plane.motion`` callable) implementing
    :func:`plane_contact_force`. Returns the connector's object number. The connector's output
    ``Force`` is the force on the *surface* (minus the force on the contact point).

    Parameters
    ----------
    stiffness : float
        Penalty stiffness [N/m] per contact point.
    damping : float
        Penalty damping [N s/m], active only while in contact and never pulling.
    mu : float
        Coulomb friction coefficient [1].
    v_reg : float
        Friction regularisation velocity [m/s] (> 0).
    offset : float
        Contact offset [m] of the surface of the point (e.g. half the lip thickness).
    active_set : bool
        Active-set form with Coulomb stick/slip (module docstring): the connector's
        ``stiffness = [k, a, k_t]``, ``damping = [d, s, d_t]``, ``offset = [0, 0, x_a]``
        hold the contact flag ``a`` (initially 0), the slip sign ``s`` and the stick anchor
        ``x_a`` (Exudyn subtracts ``offset`` from the displacement it passes to the user
        function; x and y are kept at 0 and the contact offset is a constant of the law), which
        the caller updates after each Newton solve
        (:meth:`LipHandle.update_contact_set`); ``v_reg`` is then unused.
    stick_stiffness, stick_damping : float, optional
        Tangential stick spring of the active-set form [N/m], [N s/m] (default ``stiffness``,
        ``damping``).
    """
    from exudyn.itemInterface import MarkerBodyPosition, ObjectConnectorCartesianSpringDamper

    if not (stiffness > 0 and damping >= 0 and mu >= 0 and v_reg > 0):
        raise CupmechInputError("contact: need stiffness > 0 N/m, damping >= 0 N s/m, mu >= 0, "
                                "friction_regularisation > 0 m/s")
    n = [float(c) for c in plane.normal]
    tau = [-n[1], n[0]]
    k, d, m, vr, off = float(stiffness), float(damping), float(mu), float(v_reg), float(offset)
    kt = float(stick_stiffness) if stick_stiffness is not None else k
    ct = float(stick_damping) if stick_damping is not None else d
    if active_set and not (kt > 0 and ct >= 0):
        raise CupmechInputError("contact: stick_stiffness must be > 0 N/m and stick_damping >= 0 N s/m")

    if plane.marker is not None:
        m0 = plane.marker
        p0 = [float(c) for c in plane.point]
        vs = [0.0, 0.0]
    else:
        m0 = _ground_marker(mbs)
        p0 = [float(c) for c in plane.point]
        vs = [float(c) for c in plane.velocity]

    co = mbs.AddObject(ObjectConnectorCartesianSpringDamper(
        markerNumbers=[m0, marker], stiffness=[k, 0.0, kt if active_set else 0.0],
        damping=[d, 0.0, ct if active_set else 0.0], offset=[0.0, 0.0, 0.0]))

    if plane.motion is None:
        esym = _exu.exudyn().symbolic

        def contact_uf(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):
            rx = displacement[0] - (p0[0] + vs[0] * t)
            ry = displacement[1] - (p0[1] + vs[1] * t)
            wx = velocity[0] - vs[0]
            wy = velocity[1] - vs[1]
            pen = off - (n[0] * rx + n[1] * ry)
            pen_rate = -(n[0] * wx + n[1] * wy)
            vt = tau[0] * wx + tau[1] * wy
            if active_set:
                fn = stiffness[1] * (stiffness[0] * pen + damping[0] * pen_rate)
                xt = tau[0] * rx + tau[1] * ry
                stick = stiffness[1] * (1.0 - esym.abs(damping[1]))
                ft = -stick * (stiffness[2] * (xt - offset[2]) + damping[2] * vt) - damping[1] * m * fn
            else:
                fn = esym.IfThenElse(pen > 0, esym.max(stiffness[0] * pen + damping[0] * pen_rate,
                                                       esym.Real(0.0)), esym.Real(0.0))
                ft = -m * fn * vt / esym.sqrt(vt * vt + vr * vr)
            return [-(n[0] * fn + tau[0] * ft), -(n[1] * fn + tau[1] * ft), 0.0]

        from exudyn.advancedUtilities import CreateSymbolicUserFunction

        uf = CreateSymbolicUserFunction(mbs, contact_uf, "springForceUserFunction", co)
    else:
        motion = plane.motion

        def uf(mbs, t, itemNumber, displacement, velocity, stiffness, damping, offset):
            out = motion(t)
            if len(out) == 3:
                p, nn, vv = out
                nn = unit2(nn, "plane.motion normal")
            else:
                (p, vv), nn = out, np.asarray(n)
            if active_set:
                f, _, _ = active_set_contact_force(
                    np.asarray(displacement[:2]), np.asarray(velocity[:2]), np.asarray(p, dtype=float)[:2], nn,
                    np.asarray(vv, dtype=float)[:2], stiffness[1], damping[1], offset[2], stiffness=stiffness[0],
                    damping=damping[0], mu=m, stick_stiffness=stiffness[2], stick_damping=damping[2],
                    offset=off)
            else:
                f, _, _ = plane_contact_force(np.asarray(displacement[:2]), np.asarray(velocity[:2]),
                                              np.asarray(p, dtype=float)[:2], nn,
                                              np.asarray(vv, dtype=float)[:2], stiffness=stiffness[0],
                                              damping=damping[0], mu=m, v_reg=vr, offset=off)
            return [-float(f[0]), -float(f[1]), 0.0]

    mbs.SetObjectParameter(co, "springForceUserFunction", uf)
    _exu.keep_alive(mbs, uf)
    return co


def _ground_marker(mbs):
    """A position marker on a (shared) ground object at the origin."""
    from exudyn.itemInterface import MarkerBodyPosition, ObjectGround

    key = "cupmech_ground_marker"
    if key not in mbs.variables:
        og = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
        mbs.variables[key] = mbs.AddMarker(MarkerBodyPosition(bodyNumber=og, localPosition=[0.0, 0.0, 0.0]))
    return mbs.variables[key]
