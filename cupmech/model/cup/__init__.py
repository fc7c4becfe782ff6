"""Reduced (pseudo-rigid) SS-Cup for the planar impact model.

The cup is drawn in its sagittal cross-section. In the *cup frame* ``(u, n)`` the origin is the
mouth centre on the lip plane, ``n`` is the cup direction n_c of paper Eq. (2) (out of the mouth,
towards the surface) and ``u`` the lateral axis. The rigid holder carries:

* **two lip edges** ``s = +1 / -1`` (the two sides of the cross-section). Each is a massless
  pseudo-rigid-body (PRB) cantilever of the cone skirt (a free edge adds the inertial swing of
  the ANCF lip's first mode, ``model.reduced_lip.swing``, :func:`_lip_swing`): root at ``(s r0, -h_l)``, rest direction at
  the cone angle ``alpha0`` from ``n``, tip at ``(s R_tip, 0)``. The skirt rotates about the
  characteristic pivot at ``(1 - gamma) L`` from the root (Howell's PRB model, gamma = 0.85,
  K_Theta = 2.65) against

  - the bending spring ``K_b = gamma K_Theta E (w t^3 / 12) / L`` of the half circumference
    ``w = pi (r0 + R_tip) / 2`` the edge stands for, and
  - the hoop (membrane) stiffness of the cone: flattening the skirt by ``alpha`` stretches the
    ring at arc length s by ``s (sin alpha - sin alpha0)``, hoop strain over radius
    ``r(s) = r0 + s sin alpha0``; the half ring's energy is
    ``U_h = (pi/2) E t (sin alpha - sin alpha0)^2 int_0^L s^2 / r(s) ds``.

  The contact is at the lip's outer face, half a wall thickness (t1/2) beyond the centre-line
  tip, as in the ANCF lip. When the undeformed face would penetrate the surface, the skirt
  deflects (PRB angle ``b``) so that its tip lies on the surface; that fixes the tip's path and
  its friction. The edge's normal force is the full model's ANCF lip tabulated
  (``model.reduced_lip.law = "ancf_table"``): the static edge force ``N0(d)`` of an aligned cup
  at the penetration ``d`` of the rest face, at every angle of the lip to the surface, and the
  share ``dp w l(d)`` of the chamber vacuum ``dp`` that the edge carries to the surface
  (``data/reduced_lip_table.toml``, written by :mod:`cupmech.model.lipfit`); a lip steeper than
  the aligned cup's (the low edge of a tilted cup) carries ``l(d)`` times the ratio
  ``l_sf(beta, d) / l_sf(beta_aligned, d)`` of the lip sealed first, then evacuated
  (:func:`_pressure_length`). The table holds
    the friction of the spreading lip, so no friction coupling is added; the lip bends past the
    holder face with the table's force until the holder rim meets it. ``N0`` acts at the tip;
    the vacuum share is the atmosphere pressing the lip's outer face onto the surface along
    ``l(d)`` from the edge inwards, so it acts ``model.reduced_lip.pressure_centre * l(d)``
    (0.5: the strip's middle) inside the edge, towards the axis (impact-0.10.0; at the tip, a
    sealed, vacuum-held cup resisted rocking 1.3-2.3x more than the ANCF cup).

  The vacuum loads the lips: the atmosphere presses a lip's outer face toward the
  chamber, a moment ``M_p`` about the PRB pivot that steepens a free edge (``b < 0``, bounded by
  the cup axis; :func:`free_lip_angle`). An edge whose rest face is short of the surface but
  whose steepened lip reaches it stays on it -- it seals and carries the pressure share in
  proportion to how far it reaches past -- which is how a sealed, vacuum-loaded cup keeps its
  high edge down while it tilts (the ANCF lip holds to ~22-25 deg, the impact-0.3 lip, which
  could only flatten, opened at ~12 deg).
* **the trigger cup tip** at ``(0, -recess)``: the surface loads it only after the lip has
  deflected by ``recess``. The trigger cup is the lever of Eq. (1): a force F_n on its rim
  turns the sealing belt about the thin neck by ``theta = F_n (R - r) / k``, so its rim gives
  axially by ``(R - r) theta`` -- an axial stiffness ``k_t = k / (R - r)^2`` -- and the belt
  opens ``delta = h_c theta - (r_h - r_s)`` (:func:`cupmech.physics.trigger.gap_for_force`).
* **the holder rim** at the lip roots: a stiff penalty contact (``model.contact
  .airframe_stiffness``) once the holder presses the flattened lip (thickness t1) on the surface,
  and the holder's end stop ``model.contact.holder_stop_depth`` below the surface (``k_stop``,
  frictionless), shared with the full model.

The chamber (``model.reduced_lip.chamber_volume = "lip_section"``, :func:`_section_volume`) is defined as the full model's ANCF chamber, on the
pseudo-rigid lip: per side the half-section bounded by the holder face, the lip centre line (a
quadratic Bezier from root to tip with the PRB pivot as control point) to its seal line and the
surface, revolved by half a turn (Pappus), capped at the mouth closure, plus the trigger-cup
interior. It holds the slab between the lips' centre line and the surface and the splayed lips
of a pressed, tilted cup as the ANCF chamber does. Figures in ``geometry/model.toml``.

Its opening: a lip edge whose face (undeformed, or steepened by the
vacuum) stays more than ``roughness_gap`` above the surface leaves a leak; the leak area is
``pi R_tip (g_+ + g_-)`` (a linearly varying gap around the mouth, mean gap g/2 over the
circumference).

All friction is Coulomb with a tangential stick spring (Cundall-Strack spring-slider), which is
unconditionally consistent with static holding (no creep) and stable with the explicit force
evaluation used by :mod:`cupmech.model.impact`.

Scalar kernels over float64 arrays (:func:`cups_step` for the whole set of cups of an impact
step, :func:`evaluate_cup` for one), compiled by Numba when available
(:mod:`cupmech.model._jit`): they run once per time step. The modules, by concept:
:mod:`~cupmech.model.cup.constants` (:class:`CupConstants` from the design),
:mod:`~cupmech.model.cup.slots` and :mod:`~cupmech.model.cup.packing` (the kernels' arrays),
:mod:`~cupmech.model.cup.table` (the lip table file), :mod:`~cupmech.model.cup.lips` (lip laws),
:mod:`~cupmech.model.cup.swing` (the free edges' swing), :mod:`~cupmech.model.cup.chamber`
(volumes, leak area), :mod:`~cupmech.model.cup.contact` (friction, tip and trigger contacts),
:mod:`~cupmech.model.cup.evaluate` (one cup), :mod:`~cupmech.model.cup.step` (all cups of a
step, suction) and :mod:`~cupmech.model.cup.state` (:class:`CupState`). The airframe outline's
contact is :func:`cupmech.model.airframe.outline_contact`.
"""

from cupmech.model.cup.slots import *  # noqa: F401,F403  (the kernels' slot indices)
from cupmech.model.cup.slots import _C_MOUTH  # noqa: F401
from cupmech.model.cup.chamber import _section_volume, leak_area  # noqa: F401
from cupmech.model.cup.constants import PRB_GAMMA, PRB_K_THETA, CupConstants, cup_constants, trigger_axial_stiffness
from cupmech.model.cup.evaluate import Body, Contact, Pose, evaluate_cup
from cupmech.model.cup.lips import _pressure_length, free_lip_angle, lip_normal_force  # noqa: F401
from cupmech.model.cup.packing import _packed, pack_constants  # noqa: F401
from cupmech.model.cup.state import CupState
from cupmech.model.cup.step import cups_step, suction
from cupmech.model.cup.swing import _lip_swing  # noqa: F401
from cupmech.model.cup.table import (  # noqa: F401
    LipSwing, LipTable, _interp, _lip_table_cached, lip_seal_first_share, lip_swing, lip_table, read_lip_table,
)

__all__ = ["CupConstants", "cup_constants", "CupState", "lip_normal_force", "evaluate_cup", "leak_area",
           "PRB_GAMMA", "PRB_K_THETA", "trigger_axial_stiffness", "free_lip_angle", "pack_constants",
           "cups_step", "suction", "Pose", "Body", "Contact", "lip_table", "lip_swing", "lip_seal_first_share",
           "LipTable", "LipSwing", "read_lip_table",
           "N_STATE", "N_BODY", "N_PARAM"]
