"""Outcome of one simulated impact, read from the simulated state only.

No rule here looks at the impact conditions (phi_e, dv_ys, dv_zs): every decision uses what the
mechanics did, recorded in :class:`cupmech.model.impact.ImpactRecord`:

``diverged`` / ``solver``
    the integrator failed or a non-finite state appeared (never reported as success).
``a_failure`` / ``collision``
    the airframe outline touched the surface before any cup perched (paper Fig. 13c: the
    collision keeps the cups from sealing). After the perch the airframe may lean on the surface
    while it hangs on its cups; that is no failure by itself (the paper's success is "attached
    over 2 s"), the run goes on and the seal decides.
``success`` / ``held``
    a cup sealed and its simulated vacuum passed the Sec. IV-D load check (the perch), and then
    the system came to rest on its cups: a sealed cup below ambient pressure and the airframe's
    centre of mass slower than ``model.solver.rest_speed``, continuously for
    ``model.solver.hold_time`` (the paper's success is "attached over 2 s"; at rest, attached,
    the simulated forces balance, so nothing is left to change); with the vehicle holding its
    attitude (``quadrotor.control.contact_thrust``) it is stalled once at rest and must then come
    to rest again. A run that reaches ``model.solver.end_time`` perched, still attached and
    slower than the rest speed counts as held too; one still moving faster is ``peel``.
``a_failure`` / ``no_seal``
    the cups touched the surface but no cup ever had both lip edges on it: the angle could not
    be accommodated.
``v_failure`` / ``no_activation``
    no contact at all, or a cup lay flat on the surface but its trigger never opened / no
    vacuum formed (contact too weak).
``v_failure`` / ``bounce`` or ``peel``
    a cup sealed (and possibly perched) but lost its seal. At the last seal loss the airframe's
    velocity relative to the surface tells the mechanism: moving away along the normal faster
    than along the surface is a rebound (``bounce``); otherwise the cup was torn off by the
    tangential momentum (``peel``).
"""

from __future__ import annotations

__all__ = ["classify", "OUTCOMES", "MODES"]

OUTCOMES = ("success", "v_failure", "a_failure", "diverged")
MODES = ("held", "no_activation", "bounce", "peel", "collision", "no_seal", "solver")


def classify(rec) -> tuple[str, str]:
    """``(outcome, mode)`` from an :class:`~cupmech.model.impact.ImpactRecord`."""
    if rec.diverged:
        return "diverged", "solver"
    if rec.t_collision is not None:
        return "a_failure", "collision"
    if rec.held:
        return "success", "held"
    if rec.t_perch is not None and rec.final_adhesion > 0.0:
        # perched and still attached (a sealed cup below ambient) when the dynamic phase ended:
        # held if only a slow residual motion is left; a perch still carried along the surface
        # faster than the rest speed (e.g. sliding down on one cup with the motors running) is
        # torn along by its momentum
        return ("success", "held") if rec.final_rest else ("v_failure", "peel")
    if rec.t_contact is None or rec.never_contacted:
        return "v_failure", "no_activation"
    if not rec.ever_sealed:
        return "a_failure", "no_seal"
    if rec.t_activation is None or (rec.t_perch is None and not rec.seal_losses):
        return "v_failure", "no_activation"
    if rec.seal_losses:
        _, _, vt, vn = rec.seal_losses[-1]
        return ("v_failure", "bounce") if vn > abs(vt) else ("v_failure", "peel")
    return "v_failure", "no_activation"
