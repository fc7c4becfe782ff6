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
(:mod:`cupmech.model._jit`): they run once per time step.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from pathlib import Path

from cupmech.model._jit import njit

__all__ = ["CupConstants", "cup_constants", "CupState", "lip_normal_force", "evaluate_cup", "leak_area",
           "PRB_GAMMA", "PRB_K_THETA", "trigger_axial_stiffness", "free_lip_angle", "pack_constants",
           "cups_step", "suction_and_outline", "N_STATE", "N_BODY", "N_PARAM"]

#: Howell's pseudo-rigid-body characteristic radius factor and stiffness coefficient
#: (cantilever with a tip force, Howell 2001, "Compliant Mechanisms", Sec. 5.1).
PRB_GAMMA = 0.85
PRB_K_THETA = 2.65


def trigger_axial_stiffness(cup) -> float:
    """Axial stiffness of the trigger-cup rim [N/m]: ``k / (R - r)^2`` (the Eq. 1 lever about the neck)."""
    t = cup.trigger
    return cup.k / (t.R - t.r) ** 2


@dataclass(frozen=True)
class CupConstants:
    """Plain-float constants of one reduced cup (SI units).

    Attributes
    ----------
    r0, R_tip, h_l : float
        Lip root radius, mouth (tip) radius and axial lip depth [m].
    alpha0 : float
        Cone angle of the skirt from the cup axis [rad].
    L, rho : float
        Free length of the skirt and PRB link length gamma L [m].
    K_b, K_h : float
        PRB bending stiffness [N m/rad] and hoop coefficient [N m] of one edge.
    k_trigger : float
        Trigger-cup axial stiffness [N/m].
    recess : float
        Trigger set-back behind the lip plane [m].
    k_rim : float
        Holder-rim penalty stiffness [N/m].
    t_lip : float
        Lip wall thickness t1 [m]: the holder rim meets the flattened lip at this height.
    mouth_area : float
        pi R_tip^2 [m^2], the area the chamber pressure acts on.
    v_dead : float
        Trigger-cup interior volume [m^3].
    eq1 : tuple
        ``(r_h, r_s, k, R, r, h_c)`` of Eq. (1).
    gap_threshold : float
        delta at which the trigger counts as open [m].
    """

    r0: float
    R_tip: float
    h_l: float
    alpha0: float
    L: float
    rho: float
    K_b: float
    K_h: float
    k_trigger: float
    recess: float
    k_rim: float
    t_lip: float
    mouth_area: float
    v_dead: float
    eq1: tuple
    gap_threshold: float
    sin_a0: float = 0.0
    cos_a0: float = 0.0
    b_max: float = 0.0
    c_lip: float = 0.0
    c_trigger: float = 0.0
    c_rim: float = 0.0
    w_p: float = 0.0
    b_min: float = 0.0
    tip_offset: float = 0.0
    tab_d: tuple = ()
    tab_n: tuple = ()
    tab_l: tuple = ()
    tab_dp: tuple = ()
    tab_e: tuple = ()
    stop_depth: float = 1.0e-3
    k_stop: float = 0.0
    c_stop: float = 0.0
    vol_section: bool = False
    sw_omega: float = 0.0
    sw_zeta: float = 0.0
    sw_c: tuple = ()
    p_centre: float = 0.0
    tab_la: tuple = ()
    tab_lr: tuple = ()

    def rest_volume(self) -> float:
        """Chamber volume of the undeformed cup closed by a flat surface at the lip plane [m^3]
        (with ``vol_section``: the lip section's volume, the surface at the lips' outer faces)."""
        if self.vol_section:
            return float(_section_volume(_packed(self)[0], 0.0, self.tip_offset, 0.0, -1.0, 0.0, 0.0))
        return self.cone_volume(self.h_l) + self.v_dead

    def open_volume(self) -> float:
        """Chamber volume [m^3] of the undeformed cup far from any surface: with ``vol_section``
        the cap of the section volume (mouth closure plus the cylinder under it, which the
        section volume of an approaching cup meets without a jump), else :meth:`rest_volume`."""
        if self.vol_section:
            return float(_section_volume(_packed(self)[0], 0.0, 1.0, 0.0, -1.0, 0.0, 0.0))
        return self.rest_volume()

    def cone_volume(self, h: float) -> float:
        """Volume [m^3] of the truncated cone from the lip root plane over the axial height ``h`` [m]."""
        return float(_cone_volume(_packed(self)[0], float(h)))

    def gap(self, force: float) -> float:
        """Trigger gap delta [m] (>= 0) for the normal force on the trigger cup, Eq. (1) inverted."""
        return float(_trigger_gap(_packed(self)[0], float(force)))


def cup_constants(cup, model, m_ref: float = 0.0) -> CupConstants:
    """Derive :class:`CupConstants` from a :class:`~cupmech.design.models.CupDesign` and model params.

    ``m_ref`` [kg] is the mass behind one contact (system mass / 4); the silicone contacts get
    the damping ``2 zeta sqrt(k m_ref)`` with ``zeta = model.contact.pad_damping_ratio``; with
    ``m_ref = 0`` they get ``model.contact.damping``.
    """
    lip = cup.lip
    d = cup.dimensions
    E = cup.E_outer
    t = d.t1
    L = lip.free_length
    a0 = lip.cone_angle
    r0 = lip.root_radius
    R_tip = r0 + L * math.sin(a0)
    h_l = L * math.cos(a0)
    w = math.pi * (r0 + R_tip) / 2.0
    K_b = PRB_GAMMA * PRB_K_THETA * E * (w * t**3 / 12.0) / L
    sa = math.sin(a0)
    # int_0^L s^2 / (r0 + s sa) ds in closed form
    if sa > 1e-9:
        a, b = r0, sa
        x = L
        integ = (((a + b * x) ** 2) / 2.0 - 2.0 * a * (a + b * x) + a * a * math.log((a + b * x) / a) + 1.5 * a * a) / b**3
    else:
        integ = L**3 / (3.0 * r0)
    K_h = math.pi * E * t * integ
    rl = model.reduced_lip
    tab = lip_table(rl.table)
    rim_k = model.contact.airframe_stiffness
    t2 = d.t2
    v_dead = math.pi * max(d.D2 / 2.0 - t2, 0.0) ** 2 * d.l2
    tr = cup.trigger
    kt = trigger_axial_stiffness(cup)
    zeta = model.contact.pad_damping_ratio

    def damp(k):
        return 2.0 * zeta * math.sqrt(k * m_ref) if m_ref > 0.0 else model.contact.damping

    consts = CupConstants(
        r0=r0, R_tip=R_tip, h_l=h_l, alpha0=a0, L=L, rho=PRB_GAMMA * L, K_b=K_b, K_h=K_h,
        k_trigger=trigger_axial_stiffness(cup), recess=tr.recess, k_rim=rim_k, t_lip=t,
        mouth_area=math.pi * R_tip**2, v_dead=v_dead,
        eq1=(tr.r_h, tr.r_s, cup.k, tr.R, tr.r, tr.h_c), gap_threshold=tr.gap_threshold,
        sin_a0=math.sin(a0), cos_a0=math.cos(a0), b_max=0.5 * math.pi - a0,
        w_p=w, b_min=-a0,
        tab_d=tab[0], tab_n=tab[1], tab_l=tab[2], tab_dp=tab[3], tab_e=tab[4],
        vol_section=True,
        p_centre=rl.pressure_centre,
    )
    la, lr = lip_seal_first_share(rl.table)
    if la:
        consts = replace(consts, tab_la=la, tab_lr=lr)
    sw = lip_swing(rl.table)
    if sw is not None:
        consts = replace(consts, sw_omega=sw[0], sw_zeta=sw[1], sw_c=sw[2])
    k_lip = lip_normal_force(consts, 1.0e-3) / 1.0e-3
    # the lip's own velocity resistance: the silicone's structural damping, the ANCF lip's
    # stiffness-proportional (Rayleigh) beta = 2 zeta_lip / omega_1 (cupmech.model.lip) on the
    # reduced lip's stiffness, c_lip = beta k_lip: so the reduced lip dissipates as the ANCF lip
    # does (the pad damping 2 zeta sqrt(k_lip m_ref) would be ~300x beta k_lip and stall slow
    # approaches that the ANCF lip lets through).
    from cupmech.model.lip import lip_section

    c_lip = 2.0 * model.lip.damping_ratio / lip_section(cup).first_frequency() * k_lip

    ratio = model.contact.holder_stop_stiffness_ratio
    c_rim = damp(rim_k)
    return replace(consts, c_lip=c_lip, c_trigger=damp(kt), c_rim=c_rim,
                   tip_offset=0.5 * t, stop_depth=model.contact.holder_stop_depth, k_stop=ratio * rim_k, c_stop=c_rim * math.sqrt(ratio))


def lip_normal_force(c: CupConstants, depth: float) -> float:
    """Static normal force [N] of one lip edge of an aligned cup pressed by ``depth`` [m], no
    vacuum: the lip table's."""
    if depth <= 0.0:
        return 0.0
    return _interp(c.tab_d, c.tab_n, depth)


@functools.lru_cache(maxsize=8)
def _lip_table_cached(path: str, mtime: float):
    from cupmech.design.loader import _read_toml
    from cupmech.errors import CupmechInputError

    raw = _read_toml(Path(path))
    try:
        d = tuple(float(x) for x in raw["depth_m"])
        n = tuple(float(x) for x in raw["force_N"])
        ell = tuple(float(x) for x in raw["pressure_length_m"])
    except (KeyError, TypeError, ValueError):
        raise CupmechInputError(f"{path}: needs numeric arrays depth_m, force_N, pressure_length_m") from None
    if not (len(d) == len(n) == len(ell) >= 2) or any(b <= a for a, b in zip(d, d[1:])) or d[0] != 0.0:
        raise CupmechInputError(f"{path}: depth_m must start at 0 and increase, arrays of equal length >= 2")
    if any(x < 0.0 for x in n + ell):
        raise CupmechInputError(f"{path}: force_N and pressure_length_m must be >= 0")
    # optional: free axial reach [m] of a lip edge under the vacuum [Pa]
    dp = tuple(float(x) for x in raw.get("reach_dp_Pa", ()))
    e = tuple(float(x) for x in raw.get("reach_m", ()))
    if len(dp) != len(e) or (dp and (len(dp) < 2 or dp[0] != 0.0 or any(b <= a for a, b in zip(dp, dp[1:])))):
        raise CupmechInputError(f"{path}: reach_dp_Pa must start at 0 and increase, reach_m of the same length")
    # optional: the free lip's swing mode (omega [rad/s], zeta [1], static compliance [s^2] in
    # the side frame (u_s, n), row-major)
    sw = None
    if "swing_omega_rad_s" in raw:
        try:
            w, z = float(raw["swing_omega_rad_s"]), float(raw["swing_zeta"])
            cm = tuple(float(x) for row in raw["swing_compliance_s2"] for x in row)
        except (KeyError, TypeError, ValueError):
            raise CupmechInputError(f"{path}: swing needs swing_omega_rad_s, swing_zeta and a 2 x 2 swing_compliance_s2") from None
        if not (w > 0.0 and 0.0 <= z < 1.0 and len(cm) == 4 and cm[0] > 0.0 and cm[3] > 0.0):
            raise CupmechInputError(f"{path}: swing_omega_rad_s must be > 0, swing_zeta in [0, 1), "
                                    "swing_compliance_s2 a 2 x 2 array with a positive diagonal")
        sw = (w, z, cm)
    # optional: the seal-first pressure length by lip angle (uniform angles, one row per angle
    # over depth_m)
    la, lr = _angle_rows(raw, path, "seal_first_angle_rad", "seal_first_pressure_length_m", len(d), "lengths >= 0")
    return d, n, ell, dp, e, sw, (la, lr)


def _angle_rows(raw, path, angle_key: str, rows_key: str, n: int, what: str):
    """``(angles, rows)`` of an optional lip-table block: >= 2 increasing, evenly spaced angles
    [rad] and one row of ``n`` values >= 0 per angle; both empty when the table has neither."""
    from cupmech.errors import CupmechInputError

    try:
        ang = tuple(float(x) for x in raw.get(angle_key, ()))
        rows = tuple(tuple(float(x) for x in row) for row in raw.get(rows_key, ()))
    except (TypeError, ValueError):
        raise CupmechInputError(f"{path}: {angle_key} and {rows_key} must be numeric arrays") from None
    if ang or rows:
        steps = [b - a for a, b in zip(ang, ang[1:])]
        if (len(ang) < 2 or len(rows) != len(ang) or any(len(r) != n or any(x < 0.0 for x in r) for r in rows)
                or any(x <= 0.0 or abs(x - steps[0]) > 1e-4 * steps[0] for x in steps)):
            raise CupmechInputError(f"{path}: {angle_key} needs >= 2 increasing, evenly spaced angles and "
                                    f"{rows_key} one row of len(depth_m) {what} per angle")
    return ang, rows


def lip_seal_first_share(name: str = "reduced_lip_table.toml"):
    """``(angles [rad], pressure lengths [m] (one tuple per angle, over the depths))`` of the
    reduced lip table's seal-first vacuum share (both empty when it has none):
    :func:`cupmech.model.lipfit.seal_first_pressure_length`."""
    return _lip_table_file(name)[6]


def lip_swing(name: str = "reduced_lip_table.toml"):
    """``(omega [rad/s], zeta [1], compliance [s^2] (uu, un, nu, nn))`` of the free lip's swing
    mode from the reduced lip table (fitted to the ANCF lip by ``python -m cupmech.model.lipfit
    --write``, :func:`cupmech.model.lipfit.swing_from_full`), or ``None`` when the table has none."""
    return _lip_table_file(name)[5]


def lip_table(name: str = "reduced_lip_table.toml"):
    """``(depth [m], force [N], pressure length [m], vacuum [Pa], free reach [m])`` tuples of
    the reduced lip's edge law (the last two empty when the file has no reach table): the
    ANCF lip's static characteristic, a model parameter fitted to the full model (file in
    ``data/`` unless ``name`` is a path, written by ``python -m cupmech.model.lipfit --write``)."""
    return _lip_table_file(name)[:5]


def _lip_table_file(name: str):
    from cupmech.design.loader import data_dir

    p = Path(name)
    if not p.is_absolute() and not p.exists():
        p = data_dir() / name
    return _lip_table_cached(str(p), p.stat().st_mtime if p.is_file() else 0.0)


@njit
def _interp(xs, ys, x):
    """Piecewise-linear interpolation of the table ``(xs, ys)`` at ``x``, linear extrapolation."""
    n = len(xs)
    # i = (number of xs <= x) - 1, clipped to the table's intervals (bisect_right)
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < xs[mid]:
            hi = mid
        else:
            lo = mid + 1
    i = lo - 1
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    x0, x1 = xs[i], xs[i + 1]
    return ys[i] + (ys[i + 1] - ys[i]) * (x - x0) / (x1 - x0)


# ------------------------------------------------------------------ packed constants and state
# The per-step kernels below take the constants as one float64 array (indices _C_*) and the
# lip tables as two 2-D arrays; a cup's mutable state is one float64 row (indices S_*). Module
# level integer constants are compile-time constants for Numba.
_C_R_TIP, _C_R0, _C_H_L, _C_ALPHA0, _C_L, _C_RHO, _C_K_B, _C_K_H = 0, 1, 2, 3, 4, 5, 6, 7
_C_SIN_A0, _C_COS_A0, _C_B_MIN, _C_B_MAX, _C_TIP_OFF, _C_RECESS, _C_T_LIP, _C_V_DEAD = 8, 9, 10, 11, 12, 13, 14, 15
_C_W_P, _C_C_LIP, _C_K_RIM, _C_C_RIM, _C_K_STOP, _C_C_STOP, _C_STOP_D = 16, 17, 18, 19, 20, 21, 22
_C_K_TRIG, _C_C_TRIG, _C_EQ_RH, _C_EQ_RS, _C_EQ_K, _C_EQ_R_, _C_EQ_r, _C_EQ_HC = 23, 24, 25, 26, 27, 28, 29, 30
_C_MOUTH, _C_HAS_TDP, _C_VOL_SECTION = 31, 32, 33
_C_SW_W, _C_SW_Z, _C_SW_UU, _C_SW_UN, _C_SW_NU, _C_SW_NN = 34, 35, 36, 37, 38, 39
_C_P_CENTRE = 40
_C_LB_ROW, _C_LB_N, _C_LB_B0, _C_LB_DB = 41, 42, 43, 44
_N_C = 45

#: indices of a cup's state row (float64; flags are 0.0 / 1.0): friction anchors and flags of
#: the two lip tips, the trigger tip and the two holder rims; chamber volume; edge gaps; edge
#: flags; seal; trigger force and gap; normal force; tilt; tip positions; vacuum; edge forces;
#: the ANCF lip read-out of the full model (flag, gaps, volume, force); the mouth centre; the
#: compression of the lip along the axis (rest face to surface, the volume table's depth)
S_LIP_A0, S_LIP_ON0, S_LIP_A1, S_LIP_ON1, S_TRIG_A, S_TRIG_ON = 0, 1, 2, 3, 4, 5
S_RIM_A0, S_RIM_ON0, S_RIM_A1, S_RIM_ON1, S_VOLUME, S_GAP0, S_GAP1 = 6, 7, 8, 9, 10, 11, 12
S_EDGE0, S_EDGE1, S_SEALED, S_F_TRIG, S_DELTA, S_F_NORMAL, S_TILT = 13, 14, 15, 16, 17, 18, 19
S_TIPX0, S_TIPX1, S_DP, S_FN_EDGE0, S_FN_EDGE1 = 20, 21, 22, 23, 24
S_EXT, S_EXT_GAP0, S_EXT_GAP1, S_EXT_VOLUME, S_EXT_FN, S_CX, S_CY = 25, 26, 27, 28, 29, 30, 31
S_DEPTH = 32
S_SW_V, S_SW_INIT, S_SW_E0, S_SW_E1 = 33, 36, 37, 41
#: per edge: where its normal force acts along the surface [m] (the edge, or inside it by the
#: vacuum share's inset)
S_XA0, S_XA1 = 45, 46
#: the full model's ANCF lips, per side (+, -): normal force [N], and the contact resultant's
#: x-force [N] and moment about the surface frame's origin [N m] (read-outs for the history)
S_EXT_FN0, S_EXT_FX0, S_EXT_M0, S_EXT_FN1, S_EXT_FX1, S_EXT_M1 = 47, 48, 49, 50, 51, 52
N_STATE = 53


def pack_constants(c: CupConstants):
    """``(cst, tab_d, tab_p)``: the constants of ``c`` as the kernels' float64 arrays.

    ``tab_d`` is ``(3, n)``: depth [m], force [N], pressure length [m] (with the seal-first
    table ``(3 + n_b, n)``: row ``3 + i`` the pressure length at the angle ``tab_la[i]``);
    ``tab_p`` is ``(2, m)``: vacuum [Pa], free reach [m] (``m`` = 0 without the reach table; at
    least one column is kept so that the arrays are never empty)."""
    import numpy as np

    r_h, r_s, k, R, r, h_c = c.eq1
    v = [0.0] * _N_C
    v[_C_R_TIP], v[_C_R0], v[_C_H_L], v[_C_ALPHA0], v[_C_L], v[_C_RHO] = c.R_tip, c.r0, c.h_l, c.alpha0, c.L, c.rho
    v[_C_K_B], v[_C_K_H], v[_C_SIN_A0], v[_C_COS_A0] = c.K_b, c.K_h, c.sin_a0, c.cos_a0
    v[_C_B_MIN], v[_C_B_MAX], v[_C_TIP_OFF], v[_C_RECESS] = c.b_min, c.b_max, c.tip_offset, c.recess
    v[_C_T_LIP], v[_C_V_DEAD], v[_C_W_P], v[_C_C_LIP] = c.t_lip, c.v_dead, c.w_p, c.c_lip
    v[_C_K_RIM], v[_C_C_RIM], v[_C_K_STOP], v[_C_C_STOP], v[_C_STOP_D] = c.k_rim, c.c_rim, c.k_stop, c.c_stop, c.stop_depth
    v[_C_K_TRIG], v[_C_C_TRIG] = c.k_trigger, c.c_trigger
    v[_C_EQ_RH], v[_C_EQ_RS], v[_C_EQ_K], v[_C_EQ_R_], v[_C_EQ_r], v[_C_EQ_HC] = r_h, r_s, k, R, r, h_c
    v[_C_MOUTH] = c.mouth_area
    v[_C_HAS_TDP] = 1.0 if c.tab_dp else 0.0
    v[_C_VOL_SECTION] = 1.0 if c.vol_section else 0.0
    v[_C_P_CENTRE] = c.p_centre
    if c.sw_c:
        v[_C_SW_W], v[_C_SW_Z] = c.sw_omega, c.sw_zeta
        v[_C_SW_UU], v[_C_SW_UN], v[_C_SW_NU], v[_C_SW_NN] = c.sw_c
    td = np.array([c.tab_d, c.tab_n, c.tab_l], dtype=np.float64)
    if c.tab_la:
        # rows of tab_d from _C_LB_ROW: the pressure length [m] over the depths at the lip
        # angles b0 + i db
        v[_C_LB_ROW], v[_C_LB_N], v[_C_LB_B0] = float(td.shape[0]), float(len(c.tab_la)), c.tab_la[0]
        v[_C_LB_DB] = (c.tab_la[-1] - c.tab_la[0]) / (len(c.tab_la) - 1)
        td = np.vstack([td, np.array(c.tab_lr, dtype=np.float64)])
    tp = np.array([c.tab_dp, c.tab_e], dtype=np.float64) if c.tab_dp else np.zeros((2, 1))
    return np.array(v, dtype=np.float64), td, tp


_PACKED: dict = {}


def _packed(c: CupConstants):
    """:func:`pack_constants` cached per constants object (the Python entry points)."""
    key = id(c)
    hit = _PACKED.get(key)
    if hit is None or hit[0] is not c:
        if len(_PACKED) > 64:
            _PACKED.clear()
        hit = _PACKED[key] = (c, pack_constants(c))
    return hit[1]


@njit
def _cone_volume(cst, h):
    r0, r1 = cst[_C_R0], cst[_C_R_TIP]
    return math.pi * h / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)


@njit
def _pappus_edge(ax0, ay0, nx, ny, x0, y0, x1, y1):
    """One edge's term of pi * integral of r dA over a polygon (times 6 / pi), r the distance
    from the axis through (ax0, ay0) along (nx, ny) (the kernel of
    :func:`cupmech.model.lip._volumes`)."""
    dxi, dyi = x0 - ax0, y0 - ay0
    dxj, dyj = x1 - ax0, y1 - ay0
    ri = abs(dxi * ny - dyi * nx)
    rj = abs(dxj * ny - dyj * nx)
    return (ri + rj) * (ri * (dxj * nx + dyj * ny) - rj * (dxi * nx + dyi * ny))


#: samples of a lip side's centre line in the section volume
_N_SEC = 8


@njit
def _bezier(u, x0, y0, x1, y1, x2, y2):
    """Point at ``u`` in [0, 1] of the quadratic Bezier with control points 0, 1, 2."""
    w0, w1, w2 = (1.0 - u) * (1.0 - u), 2.0 * u * (1.0 - u), u * u
    return w0 * x0 + w1 * x1 + w2 * x2, w0 * y0 + w1 * y1 + w2 * y2


@njit
def _section_volume(cst, Cx, Cy, nx, ny, b0, b1):
    """Chamber volume [m^3] of a reduced cup from its pseudo-rigid lip sections, defined as the
    full model's (:func:`cupmech.model.lip._chamber_half_volumes`): per side the half-section
    bounded by the holder face (axis to root), the lip centre line (the quadratic Bezier from
    the root to the tip at the deflection ``b0`` / ``b1`` [rad] with the PRB pivot as control
    point) to where its outer face first reaches the surface y = 0 (found exactly on the
    quadratic; a lip not touching is closed at its edge, where the full model takes its lowest
    sample), the surface to the axis and the axis, revolved by half a
    turn (Pappus); capped at the mouth closure plus a cylinder of height t/2 + L under the
    mouth; plus the trigger-cup interior. Mouth centre (Cx, Cy), outward axis (nx, ny)."""
    ux, uy = -ny, nx
    r0, h_l, rho, off = cst[_C_R0], cst[_C_H_L], cst[_C_RHO], cst[_C_TIP_OFF]
    sa0, ca0 = cst[_C_SIN_A0], cst[_C_COS_A0]
    Lp = cst[_C_L] - rho
    cap_h = off + cst[_C_L]
    a0x, a0y = Cx - h_l * nx, Cy - h_l * ny
    s_hit = -a0y / ny if abs(ny) > 0.1 else -1.0
    vol = cst[_C_V_DEAD]
    for k in range(2):
        sg = 1.0 if k == 0 else -1.0
        usx, usy = sg * ux, sg * uy
        ex, ey = sa0 * usx + ca0 * nx, sa0 * usy + ca0 * ny
        fx, fy = ca0 * usx - sa0 * nx, ca0 * usy - sa0 * ny
        rx, ry = a0x + r0 * usx, a0y + r0 * usy
        pvx, pvy = rx + Lp * ex, ry + Lp * ey
        b = b0 if k == 0 else b1
        cb, sb = math.cos(b), math.sin(b)
        tx, ty = pvx + rho * (ex * cb + fx * sb), pvy + rho * (ey * cb + fy * sb)
        # the lip's centre line: the quadratic Bezier root -> tip with the PRB pivot as control
        # point (clamped along the undeformed lip at the root, along the pivot-tip link at the
        # tip). Its outer-face gap g(u) = A u^2 + B u + G0 is quadratic in the parameter u: the
        # seal line is its first root in [0, 1] (it moves continuously with the lip)
        qa = ry - 2.0 * pvy + ty
        qb = 2.0 * (pvy - ry)
        g0 = ry - off
        u_end = -1.0
        if g0 <= 0.0:
            u_end = 0.0
        elif abs(qa) < 1e-12:
            if qb < 0.0 and -g0 / qb <= 1.0:
                u_end = -g0 / qb
        else:
            disc = qb * qb - 4.0 * qa * g0
            if disc >= 0.0:
                sq = math.sqrt(disc)
                u1, u2 = (-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)
                if u1 > u2:
                    u1, u2 = u2, u1
                if 0.0 <= u1 <= 1.0:
                    u_end = u1
                elif 0.0 <= u2 <= 1.0:
                    u_end = u2
        if u_end < 0.0:
            # not touching: closed at the edge (the ANCF read-out closes at the lowest sample,
            # which jumps between root and edge when a lip lies parallel to the surface, as the
            # high side of a cup tilted by the lip's cone angle complement does)
            u_end = 1.0
        # cap: the whole lip closed on the axis at the mouth plus the cylinder under the mouth
        zt = (tx - a0x) * nx + (ty - a0y) * ny
        mx, my = a0x + zt * nx, a0y + zt * ny
        r_e = abs((tx - a0x) * ny - (ty - a0y) * nx)
        acc_cap = _pappus_edge(a0x, a0y, nx, ny, a0x, a0y, rx, ry)
        acc = acc_cap
        lx, ly = rx, ry
        kx, ky = rx, ry
        for i in range(1, _N_SEC + 1):
            qx, qy = _bezier(i / _N_SEC, rx, ry, pvx, pvy, tx, ty)
            acc_cap += _pappus_edge(a0x, a0y, nx, ny, lx, ly, qx, qy)
            lx, ly = qx, qy
            # the chamber's lip: the same number of samples up to u_end
            qx, qy = _bezier(u_end * i / _N_SEC, rx, ry, pvx, pvy, tx, ty)
            acc += _pappus_edge(a0x, a0y, nx, ny, kx, ky, qx, qy)
            kx, ky = qx, qy
        acc_cap += _pappus_edge(a0x, a0y, nx, ny, tx, ty, mx, my) + _pappus_edge(a0x, a0y, nx, ny, mx, my, a0x, a0y)
        cap = math.pi * abs(acc_cap) / 6.0 + 0.5 * math.pi * r_e * r_e * cap_h
        xsx, xsy = kx, ky
        if s_hit > 0.0:
            hx, hy = a0x + s_hit * nx, a0y + s_hit * ny
            acc += _pappus_edge(a0x, a0y, nx, ny, xsx, xsy, xsx, 0.0)
            acc += _pappus_edge(a0x, a0y, nx, ny, xsx, 0.0, hx, hy)
            acc += _pappus_edge(a0x, a0y, nx, ny, hx, hy, a0x, a0y)
        else:
            z = (xsx - a0x) * nx + (xsy - a0y) * ny
            hx, hy = a0x + z * nx, a0y + z * ny
            acc += _pappus_edge(a0x, a0y, nx, ny, xsx, xsy, hx, hy)
            acc += _pappus_edge(a0x, a0y, nx, ny, hx, hy, a0x, a0y)
        v = math.pi * abs(acc) / 6.0
        vol += v if v < cap else cap
    return vol


@njit
def _trigger_gap(cst, force):
    d = force * (cst[_C_EQ_R_] - cst[_C_EQ_r]) * cst[_C_EQ_HC] / cst[_C_EQ_K] - (cst[_C_EQ_RH] - cst[_C_EQ_RS])
    return d if d > 0.0 else 0.0


@njit
def _free_lip_angle(cst, m_p):
    if m_p <= 0.0:
        return 0.0
    a0, sa0, Kb, Kh = cst[_C_ALPHA0], cst[_C_SIN_A0], cst[_C_K_B], cst[_C_K_H]
    lo, hi = cst[_C_B_MIN], 0.0
    if Kb * lo + Kh * (math.sin(a0 + lo) - sa0) * math.cos(a0 + lo) + m_p >= 0.0:
        return lo
    b = -m_p / (Kb + Kh * cst[_C_COS_A0] * cst[_C_COS_A0])
    if b < lo:
        b = 0.5 * lo
    for _ in range(30):
        a = a0 + b
        sa, ca = math.sin(a), math.cos(a)
        f = Kb * b + Kh * (sa - sa0) * ca + m_p
        if f > 0.0:
            hi = b
        else:
            lo = b
        d = Kb + Kh * (ca * ca - (sa - sa0) * sa)
        bn = b - f / d if d > 0.0 else 0.5 * (lo + hi)
        if not (lo < bn < hi):
            bn = 0.5 * (lo + hi)
        if abs(bn - b) < 1e-10:
            return bn
        b = bn
    return b


def free_lip_angle(c: CupConstants, m_p: float) -> float:
    """Deflection ``b`` [rad] (<= 0: steepened) of a free lip edge loaded by the pressure moment
    ``m_p`` [N m] about its PRB pivot: ``K_b b + K_h (sin a - sin a0) cos a + m_p = 0`` with
    ``a = a0 + b``, bounded by the cup axis (``a >= 0``). The left side increases with ``b`` on
    ``[-a0, 0]``, so a bracketed Newton iteration converges."""
    return float(_free_lip_angle(_packed(c)[0], float(m_p)))


@njit
def _friction(s, ia, x, vx, fn, mu, kt, ct):
    """Coulomb friction through a tangential stick spring, anchor ``s[ia]``, flag ``s[ia + 1]``:
    the tangential force [N] on the body at tangential position ``x`` with normal force ``fn``."""
    if s[ia + 1] == 0.0:
        s[ia] = x
        s[ia + 1] = 1.0
    f = -kt * (x - s[ia]) - ct * vx
    lim = mu * fn
    if f > lim or f < -lim:
        f = lim if f > 0 else -lim
        # slip: move the anchor so the spring carries exactly the sliding force
        s[ia] = x + f / kt
    return f


class CupState:
    """Mutable per-cup state of the reduced model: a view of one float64 row (indices ``S_*``).

    ``CupState(volume0)`` owns its row; the impact model passes ``row=`` (a row of its
    ``(n_cups, N_STATE)`` array) so that its kernel and the Python side share the state. The
    attributes read as Python floats, bools and lists (copies: assign whole values)."""

    __slots__ = ("s",)

    def __init__(self, volume0: float, row=None):
        import numpy as np

        self.s = np.zeros(N_STATE) if row is None else row
        self.s[:] = 0.0
        self.s[S_VOLUME] = volume0
        self.s[S_GAP0] = self.s[S_GAP1] = 1.0

    def _get(i):
        return property(lambda self: float(self.s[i]))

    def _getset(i):
        def setter(self, v):
            self.s[i] = v
        return property(lambda self: float(self.s[i]), setter)

    def _flag(i):
        return property(lambda self: bool(self.s[i]))

    def _pair(i, kind=float):
        return property(lambda self: [kind(self.s[i]), kind(self.s[i + 1])])

    volume = _get(S_VOLUME)
    f_trigger = _get(S_F_TRIG)
    delta = _get(S_DELTA)
    f_normal = _get(S_F_NORMAL)
    tilt = _get(S_TILT)
    sealed = _flag(S_SEALED)
    #: chamber vacuum p_a - p_c >= 0 [Pa] loading the lips (set by the impact model each step)
    dp = _getset(S_DP)
    #: heights [m] of the two lip edges' faces above the surface (+, -) (0 on the surface)
    gap_edge = _pair(S_GAP0)
    #: edge on the surface (within the roughness gap) (+, -)
    edge_in = _pair(S_EDGE0, bool)
    #: normal force of each lip edge (+, -) at the last evaluation [N]
    fn_edge = _pair(S_FN_EDGE0)
    #: tip positions [m] (+, -)
    tip_x = _pair(S_TIPX0)
    del _get, _getset, _flag, _pair

    def set_lip_readout(self, gap_pos, gap_neg, volume, force, sides=()):
        """Lips modelled elsewhere (the full model's ANCF lips): their edge gaps [m], chamber
        volume [m^3] and normal force [N] for the next evaluation (``None``: no lips built);
        ``sides``: per side (+, -) the normal force [N], the contact resultant's x-force [N] and
        its moment about the surface frame's origin [N m] (read-outs for the history)."""
        s = self.s
        if gap_pos is None:
            s[S_EXT] = 0.0
            return
        s[S_EXT], s[S_EXT_GAP0], s[S_EXT_GAP1], s[S_EXT_VOLUME], s[S_EXT_FN] = 1.0, gap_pos, gap_neg, volume, force
        for m, (fn, fx, m0) in enumerate(sides):
            s[S_EXT_FN0 + 3 * m], s[S_EXT_FX0 + 3 * m], s[S_EXT_M0 + 3 * m] = fn, fx, m0


@njit
def _release_contacts(s):
    s[S_LIP_ON0] = s[S_LIP_ON1] = s[S_TRIG_ON] = s[S_RIM_ON0] = s[S_RIM_ON1] = 0.0


@njit
def _pressure_length(cst, tab_d, ey, d):
    """Pressure length [m] of a lip edge at the penetration ``d`` [m] of its rest face whose lip
    meets the surface at ``beta = asin(-ey)``: the aligned cup's ``pressure_length_m``, for a lip
    steeper than the aligned cup's scaled by the seal-first table's ratio (its rows by angle,
    :func:`_by_angle`) to the aligned angle's row; unscaled without the seal-first table."""
    nb = int(cst[_C_LB_N])
    la = _interp(tab_d[0], tab_d[2], d)
    if nb == 0:
        return la
    ey_a = -cst[_C_COS_A0]
    if ey >= ey_a:
        return la
    ref = _by_angle(tab_d, int(cst[_C_LB_ROW]), nb, cst[_C_LB_B0], cst[_C_LB_DB], ey_a, d)
    if ref <= 0.0:
        return la
    return la * _by_angle(tab_d, int(cst[_C_LB_ROW]), nb, cst[_C_LB_B0], cst[_C_LB_DB], ey, d) / ref


@njit
def _free_angle(cst, tab_d, tab_p, dp):
    """``(b_free, m_p)``: the free equilibrium angle [rad] (<= 0, steepened) of a lip edge under
    the chamber vacuum ``dp`` [Pa] and the pressure moment [N m] about the PRB pivot (0 with
    the ANCF reach table)."""
    if dp <= 0.0:
        return 0.0, 0.0
    rho, a0, b_min = cst[_C_RHO], cst[_C_ALPHA0], cst[_C_B_MIN]
    if cst[_C_HAS_TDP] != 0.0:
        # the ANCF lip's free axial reach under the vacuum (table), as a PRB steepening
        np_ = tab_p.shape[1]
        e = _interp(tab_p[0], tab_p[1], dp) if dp < tab_p[0, np_ - 1] else tab_p[1, np_ - 1]
        ca = cst[_C_COS_A0] + e / rho
        b_free = (math.acos(ca) if ca < 1.0 else 0.0) - a0
        if b_free < b_min:
            b_free = b_min
        return b_free, 0.0
    # without a reach table: the pressure moment about the PRB pivot whose tip share at rest is
    # the table's dp w l(0)
    m_p = dp * cst[_C_W_P] * (tab_d[2, 0] * rho * cst[_C_SIN_A0])
    return _free_lip_angle(cst, m_p), m_p


@njit
def _by_angle(tab_d, r0, nb, b0, db, ey, d):
    """Rows ``r0 .. r0 + nb - 1`` of ``tab_d`` (a quantity over the depths at the lip angles
    ``b0 + i db``) at the depth ``d`` [m] and the angle ``beta = asin(-ey)`` at which the lip
    meets the surface: linear between the angles, clamped at their ends."""
    x = (math.asin(min(max(-ey, -1.0), 1.0)) - b0) / db
    if x <= 0.0:
        return _interp(tab_d[0], tab_d[r0], d)
    if x >= nb - 1:
        return _interp(tab_d[0], tab_d[r0 + nb - 1], d)
    i = int(x)
    f = x - i
    return (1.0 - f) * _interp(tab_d[0], tab_d[r0 + i], d) + f * _interp(tab_d[0], tab_d[r0 + i + 1], d)


@njit
def _lip_swing(cst, s, ox, oy, nx, ny, vx, vy, om, dt):
    """Advance the inertial swing of a cup's two lip edges by ``dt`` [s].

    The massless PRB lip sits where its spring puts it; the ANCF lip has mass and swings when
    its holder is decelerated by an impact (a free edge of a tilted cup can reach the surface
    that way: 0.3-0.5 mm at 1500 m/s^2, the MD-Gripper's neighbouring cup). Each edge's tip
    deviation ``e`` from where the massless lip puts it (side frame: ``u_s`` radial out, ``n``
    axial towards the surface) is one mode of the lip,
    ``e'' + 2 zeta w e' + w^2 (e - C a_l) = 0``, with the ANCF lip's frequency ``w``, damping
    ``zeta`` and static compliance ``C`` [s^2] under a uniform acceleration load ``a_l = -a_P``
    (:func:`cupmech.model.lipfit.swing_from_full`); ``a_P`` is the acceleration of the lip's mid
    point carried rigidly by the holder, ``a_B + alpha x r - om^2 r`` (``r``: from the body's
    centre, ``(ox, oy)`` to the mouth centre plus the mid point's offset; global). The call at
    time t gets the holder's velocity ``(vx, vy, om)`` at t and advances the mode over the step
    ``dt`` that ends at t with that step's mean acceleration (the difference quotient of the
    velocities), exactly for a load held over the step: second order in ``dt``. Gravity on the
    lip (4 um of sag) is left out, as in the lip tables. Edges in contact reset their mode
    (:func:`_swing_reset`): the contact law holds them."""
    w = cst[_C_SW_W]
    if w <= 0.0:
        return
    if s[S_SW_INIT] == 0.0:
        s[S_SW_V], s[S_SW_V + 1], s[S_SW_V + 2] = vx, vy, om
        s[S_SW_INIT] = 1.0
        return
    ax = (vx - s[S_SW_V]) / dt
    ay = (vy - s[S_SW_V + 1]) / dt
    al = (om - s[S_SW_V + 2]) / dt
    s[S_SW_V], s[S_SW_V + 1], s[S_SW_V + 2] = vx, vy, om
    z = cst[_C_SW_Z]
    sig = z * w
    wd = w * math.sqrt(1.0 - z * z)
    ex = math.exp(-sig * dt)
    co = math.cos(wd * dt)
    si = math.sin(wd * dt)
    ux, uy = -ny, nx
    r_m = 0.5 * (cst[_C_R0] + cst[_C_R_TIP])
    h_m = 0.5 * cst[_C_H_L]
    for k in range(2):
        sg = 1.0 if k == 0 else -1.0
        rx = ox + sg * r_m * ux - h_m * nx
        ry = oy + sg * r_m * uy - h_m * ny
        apx = ax - al * ry - om * om * rx
        apy = ay + al * rx - om * om * ry
        lu = -(apx * sg * ux + apy * sg * uy)
        ln = -(apx * nx + apy * ny)
        i = S_SW_E0 + 4 * k
        for m in range(2):
            xs = (cst[_C_SW_UU] * lu + cst[_C_SW_UN] * ln) if m == 0 else (cst[_C_SW_NU] * lu + cst[_C_SW_NN] * ln)
            d0 = s[i + m] - xs
            v0 = s[i + 2 + m]
            s[i + m] = xs + ex * (d0 * co + (v0 + sig * d0) / wd * si)
            s[i + 2 + m] = ex * (v0 * co - (sig * v0 + w * w * d0) / wd * si)


@njit
def _swing_dy(s, k, au, an):
    """Height change [m] of lip edge ``k``'s tip by its swing (``(au, an)``: the heights of the
    side frame's unit vectors)."""
    i = S_SW_E0 + 4 * k
    return au * s[i] + an * s[i + 1]


@njit
def _swing_touch(s, k, au, an, deficit):
    """A swinging edge meets the surface: move it up by ``deficit`` [m] and stop its motion into
    the surface (an inelastic touch)."""
    i = S_SW_E0 + 4 * k
    s[i] += deficit * au
    s[i + 1] += deficit * an
    vn = au * s[i + 2] + an * s[i + 3]
    if vn < 0.0:
        s[i + 2] -= vn * au
        s[i + 3] -= vn * an


@njit
def _lip_heights(cst, Cy, nx, ny, sg):
    """Heights of lip side ``sg`` (+1 / -1) of a cup with mouth centre height ``Cy`` and outward
    axis (nx, ny): ``(ry, ey, fy, py)`` = the root's height [m], the height components of the
    undeformed lip's direction e and of its normal f = de/dalpha [1], and the height [m] of the
    outer face at the PRB pivot. The lip tip's outer face at deflection b stands at
    ``py + rho (ey cos b + fy sin b)``."""
    usy = sg * nx                      # u = (-ny, nx): its height component is nx
    sa0, ca0 = cst[_C_SIN_A0], cst[_C_COS_A0]
    ry = Cy - cst[_C_H_L] * ny + cst[_C_R0] * usy
    ey = sa0 * usy + ca0 * ny
    fy = ca0 * usy - sa0 * ny
    py = ry + (cst[_C_L] - cst[_C_RHO]) * ey - cst[_C_TIP_OFF]
    return ry, ey, fy, py


@njit
def _steep_face_height(cst, Cy, nx, ny, k, b):
    """Height [m] above the surface y = 0 of the outer face at lip edge ``k``'s tip when the
    lip is turned by ``b`` [rad] about its PRB pivot (``b < 0``: steepened by the vacuum, the
    free equilibrium of :func:`_free_angle`); ``b = 0`` gives the rest face height."""
    _, ey, fy, py = _lip_heights(cst, Cy, nx, ny, 1.0 if k == 0 else -1.0)
    return py + cst[_C_RHO] * (ey * math.cos(b) + fy * math.sin(b))


@njit
def _free_face_height(cst, Cy, nx, ny, k, b_free, h_rest):
    """Leak height [m] of a free lip edge ``k`` whose rest face stands ``h_rest`` above the
    surface: with a vacuum-steepened lip (``b_free < 0``) its steepened face's
    (:func:`_steep_face_height`, as the ANCF lip's lowest point), else ``h_rest``."""
    if b_free < 0.0:
        return _steep_face_height(cst, Cy, nx, ny, k, b_free)
    return h_rest


@njit
def _free_edge(s, k, h, au, an, rough):
    """Lip edge ``k`` off the contact law at the height ``h`` [m] of its (rest or steepened) face:
    its swing added, a swing reaching the surface touching it (:func:`_swing_touch`); sets the
    edge's gap and flag and returns whether it is on the surface (within ``rough``)."""
    g = h + _swing_dy(s, k, au, an)
    if g < 0.0:
        _swing_touch(s, k, au, an, -g)
        g = 0.0
    s[S_GAP0 + k] = g
    on = g <= rough
    s[S_EDGE0 + k] = 1.0 if on else 0.0
    return on


@njit
def _swing_reset(s, k):
    i = S_SW_E0 + 4 * k
    s[i] = s[i + 1] = s[i + 2] = s[i + 3] = 0.0


@njit
def _evaluate(cst, tab_d, tab_p, s, Cx, Cy, nx, ny, bx, by, bvx, bvy, bom, mu, kt, ct, cn, rough, dt, with_lips):
    """The kernel of :func:`evaluate_cup` on the packed constants and the state row ``s``."""
    ux, uy = -ny, nx
    R_tip, r0, h_l = cst[_C_R_TIP], cst[_C_R0], cst[_C_H_L]
    # rest heights of the two lip tips, the rims and the trigger tip
    dtip = R_tip * uy
    # heights of the lips' outer faces at the edge (half a wall below the centre line)
    off = cst[_C_TIP_OFF]
    t0p = Cy + dtip - off
    t0m = Cy - dtip - off
    drim = r0 * uy
    rbase = Cy - h_l * ny
    recess = cst[_C_RECESS]
    qy = Cy - recess * ny
    s[S_GAP0] = t0p
    s[S_GAP1] = t0m
    # chamber: truncated cone from the root plane to the surface along the axis
    cny = -ny if ny < -1e-6 else 1e-6
    hc = rbase / cny
    if hc > h_l:
        hc = h_l
    elif hc < 0.0:
        hc = 0.0
    s[S_VOLUME] = _cone_volume(cst, hc) + cst[_C_V_DEAD]
    s[S_DEPTH] = h_l - hc + cst[_C_TIP_OFF]
    s[S_TILT] = math.atan2(nx, -ny)
    tl = cst[_C_T_LIP]
    rho = cst[_C_RHO]
    sa0, ca0 = cst[_C_SIN_A0], cst[_C_COS_A0]
    w_p = cst[_C_W_P]
    # vacuum-loaded lips: free equilibrium angle b_free <= 0 (steepened) and the largest
    # distance its tip moves from the rest position, the chord 2 rho sin(|b_free| / 2)
    dp = s[S_DP] if with_lips else 0.0
    b_free, _ = _free_angle(cst, tab_d, tab_p, dp)
    reach_p = 2.0 * rho * math.sin(-0.5 * b_free) if dp > 0.0 else 0.0
    vol_section = with_lips and cst[_C_VOL_SECTION] != 0.0
    if t0p >= reach_p and t0m >= reach_p and qy >= 0.0 and rbase - abs(drim) >= tl:
        # fast path: nothing touches
        if vol_section:
            s[S_VOLUME] = _section_volume(cst, Cx, Cy, nx, ny, b_free, b_free)
        _release_contacts(s)
        e0 = _free_edge(s, 0, _free_face_height(cst, Cy, nx, ny, 0, b_free, t0p), uy, ny, rough)
        e1 = _free_edge(s, 1, _free_face_height(cst, Cy, nx, ny, 1, b_free, t0m), -uy, ny, rough)
        s[S_SEALED] = 1.0 if (e0 and e1) else 0.0
        s[S_F_TRIG] = s[S_DELTA] = s[S_F_NORMAL] = 0.0
        s[S_FN_EDGE0] = s[S_FN_EDGE1] = 0.0
        return 0.0, 0.0, 0.0, 0.0
    Fx = Fy = M = Fn = 0.0
    s[S_FN_EDGE0] = s[S_FN_EDGE1] = 0.0
    L = cst[_C_L]
    Lp = L - rho
    b_max = cst[_C_B_MAX]
    k_rim, c_rim = cst[_C_K_RIM], cst[_C_C_RIM]
    b_side0 = b_side1 = b_free         # the lips' deflections for the section volume
    for k in range(2):
        sg = 1.0 if k == 0 else -1.0
        usx = sg * ux
        ry = rbase + sg * drim
        t0y = t0p if k == 0 else t0m
        ia = S_LIP_A0 + 2 * k
        if not with_lips:
            pass
        elif t0y >= reach_p:
            s[ia + 1] = 0.0
            _free_edge(s, k, _free_face_height(cst, Cy, nx, ny, k, b_free, t0y), sg * uy, ny, rough)
        else:
            rx = Cx + r0 * usx - h_l * nx
            ex = sa0 * usx + ca0 * nx
            # PRB pivot (heights of the outer face from here on)
            px = rx + Lp * ex
            _, ey, fy, py = _lip_heights(cst, Cy, nx, ny, sg)
            ty_free = 0.0
            if b_free < 0.0:
                # free, vacuum-loaded edge: steepened to b_free
                ty_free = py + rho * (ey * math.cos(b_free) + fy * math.sin(b_free))
            if b_free < 0.0 and ty_free >= 0.0:
                # out of reach -> a leak gap
                s[ia + 1] = 0.0
                _free_edge(s, k, ty_free, sg * uy, ny, rough)
                continue
            _swing_reset(s, k)
            s[S_EDGE0 + k] = 1.0
            if t0y > 0.0:
                s[S_GAP0 + k] = 0.0          # a steepened edge on the surface seals
            # deflection b >= b_free (b > 0 flattens, b < 0 steepens) that puts the tip on the
            # surface: py + rho (ey cos b + fy sin b) = 0, f = de/dalpha; the root nearest b_free
            chi = math.atan2(fy, ey)
            cc = -py / rho
            if cc > 1.0:
                cc = 1.0
            elif cc < -1.0:
                cc = -1.0
            ac = math.acos(cc)
            lo = b_free - 1e-12
            b1 = (chi - ac + math.pi) % (2.0 * math.pi) - math.pi
            b2 = (chi + ac + math.pi) % (2.0 * math.pi) - math.pi
            if b1 < lo:
                b = b2 if b2 >= lo else b_free
            elif b2 < lo:
                b = b1
            else:
                b = b1 if b1 < b2 else b2
            if b < b_free:
                b = b_free
            if b > b_max:
                b = b_max
            if k == 0:
                b_side0 = b
            else:
                b_side1 = b
            cb, sb = math.cos(b), math.sin(b)
            fx = ca0 * usx - sa0 * nx
            tx = px + rho * (ex * cb + fx * sb)
            t0x = Cx + sg * R_tip * ux
            vty = bvy + bom * (t0x - bx)
            inset = 0.0
            # force magnitude from the ANCF lip's static characteristic at the rest face's
            # penetration; a steepened (vacuum-pulled) edge short of the surface carries the
            # pressure share in proportion to how far it reaches past it
            pen_d = -t0y
            if pen_d >= 0.0:
                l_p = _pressure_length(cst, tab_d, ey, pen_d)
                n_el = _interp(tab_d[0], tab_d[1], pen_d)
                n_p = dp * w_p * l_p
                n0 = n_el + n_p
            else:
                l_p = _pressure_length(cst, tab_d, ey, 0.0)
                ext = t0y - ty_free if b_free < 0.0 else 0.0
                n_p = dp * w_p * l_p * (1.0 - t0y / ext) if ext > 0.0 else 0.0
                n0 = n_p
            # the vacuum share acts on the lip's outer face along the pressure length l_p from
            # the edge inwards: its resultant sits p_centre * l_p inside the edge
            if n_p > 0.0 and n0 > 0.0:
                inset = cst[_C_P_CENTRE] * l_p * (n_p / n0)
            n0 -= cst[_C_C_LIP] * vty
            # (the ANCF lip has no flattening stop: it bends past the holder face with the
            # table's force until the holder rim meets it)
            if s[ia + 1] != 0.0:
                vtx = (tx - s[S_TIPX0 + k]) / dt
            else:
                vtx = bvx - bom * (0.0 - by)
            s[S_TIPX0 + k] = tx
            fn, ft = _lip_tip_contact(s, ia, tx, vtx, n0, mu, kt, ct)
            s[S_FN_EDGE0 + k] = fn
            Fx += ft
            Fy += fn
            Fn += fn
            # the normal force's line of action: the edge, or inside it by the vacuum share's
            # inset (towards the cup axis along the surface)
            xa = tx
            if inset > 0.0:
                xa = tx - inset if tx > Cx else tx + inset
            s[S_XA0 + k] = xa
            M += (xa - bx) * fn + by * ft
        # holder rim at the root, on the flattened lip
        ir = S_RIM_A0 + 2 * k
        if ry < tl:
            rx = Cx + r0 * usx - h_l * nx
            rrx, rry = rx - bx, ry - by
            vx = bvx - bom * rry
            vy = bvy + bom * rrx
            fn = k_rim * (tl - ry) - c_rim * vy
            if fn < 0.0:
                fn = 0.0
            ft = _friction(s, ir, rx, vx, fn, mu, kt, ct)
            Fx += ft
            Fy += fn
            Fn += fn
            M += rrx * fn - rry * ft
            # end stop of the rigid holder face (model.contact.holder_stop_depth below the
            # surface), normal only
            sd = cst[_C_STOP_D]
            if ry < -sd:
                fs = cst[_C_K_STOP] * (-sd - ry) - cst[_C_C_STOP] * vy
                if fs > 0.0:
                    Fy += fs
                    Fn += fs
                    M += rrx * fs
        else:
            s[ir + 1] = 0.0
    # trigger cup tip
    if qy < 0.0:
        qx = Cx - recess * nx
        rqx, rqy = qx - bx, qy - by
        vx = bvx - bom * rqy
        vy = bvy + bom * rqx
        fn = -cst[_C_K_TRIG] * qy - cst[_C_C_TRIG] * vy
        if fn < 0.0:
            fn = 0.0
        ft = _friction(s, S_TRIG_A, qx, vx, fn, mu, kt, ct)
        Fx += ft
        Fy += fn
        Fn += fn
        M += rqx * fn - rqy * ft
        s[S_F_TRIG] = fn
        s[S_DELTA] = _trigger_gap(cst, fn)
    else:
        s[S_TRIG_ON] = 0.0
        s[S_F_TRIG] = 0.0
        s[S_DELTA] = 0.0
    s[S_SEALED] = 1.0 if (s[S_EDGE0] != 0.0 and s[S_EDGE1] != 0.0) else 0.0
    s[S_F_NORMAL] = Fn
    if vol_section:
        s[S_VOLUME] = _section_volume(cst, Cx, Cy, nx, ny, b_side0, b_side1)
    return Fx, Fy, M, Fn


def evaluate_cup(c: CupConstants, st: CupState, Cx, Cy, nx, ny, bx, by, bvx, bvy, bom,
                 mu, kt, ct, cn, rough, dt, with_lips: bool = True):
    """Contact forces of one reduced cup on its carrying body; the surface is the line y = 0.

    Parameters
    ----------
    c, st : CupConstants, CupState
    Cx, Cy : float
        Mouth centre (cup-frame origin) in the surface frame [m] (x tangential, y normal).
    nx, ny : float
        Cup direction n_c (unit) in the surface frame.
    bx, by, bvx, bvy, bom : float
        Position [m], velocity [m/s] and angular velocity [rad/s] of the carrying body's COM.
    mu : float
        Friction coefficient. kt [N/m], ct [N s/m]: stick-spring stiffness and damping.
    cn : float
        Normal contact damping [N s/m]. rough: roughness gap [m]. dt: time step [s].
    with_lips : bool
        False when the lips are modelled elsewhere (the ANCF lips of the full model): only the
        trigger and the holder rim are evaluated here.

    Returns
    -------
    (Fx, Fy, M, Fn) : floats
        Resultant force [N] and moment about the body COM [N m] on the body, and the total
        normal contact force [N]. Also updates ``st`` (seal flags, gaps, trigger force, volume).
    """
    cst, td, tp = _packed(c)
    out = _evaluate(cst, td, tp, st.s, float(Cx), float(Cy), float(nx), float(ny), float(bx), float(by),
                    float(bvx), float(bvy), float(bom), float(mu), float(kt), float(ct), float(cn),
                    float(rough), float(dt), bool(with_lips))
    return float(out[0]), float(out[1]), float(out[2]), float(out[3])


@njit
def _lip_tip_contact(s, ia, x, vx, n0, mu, kt, ct):
    """``(N, F_t)`` of a lip tip on the surface at ``x`` [m] moving at ``vx`` [m/s] along it, with
    the normal force ``n0`` [N] of the lip law (the ANCF table holds the friction of the
    spreading lip, so friction does not feed back into the normal force). Friction is Coulomb
    with the contact's stick spring (anchor ``s[ia]``, flag ``s[ia + 1]``): the trial stick
    force ``-kt (x - anchor) - ct vx`` sticks if it is inside the cone ``mu N``; otherwise the
    tip slides with ``F_t = sigma mu N``.
    """
    if n0 <= 0.0:
        s[ia + 1] = 0.0
        return 0.0, 0.0
    if s[ia + 1] == 0.0:
        s[ia] = x
        s[ia + 1] = 1.0
    f = -kt * (x - s[ia]) - ct * vx
    n = n0
    lim = mu * n
    if -lim <= f <= lim:
        return n, f
    sg = 1.0 if f > 0.0 else -1.0
    f = sg * mu * n
    s[ia] = x + f / kt
    return n, f


@njit
def _leak_area(cst, s, rough):
    g = 0.0
    for k in range(2):
        ge = s[S_GAP0 + k] - rough
        if ge > 0.0:
            g += ge
    a = math.pi * cst[_C_R_TIP] * g
    return a if a < cst[_C_MOUTH] else cst[_C_MOUTH]


def leak_area(c: CupConstants, st: CupState, rough: float) -> float:
    """Leak area [m^2] of the mouth from the two edge gaps: ``pi R_tip (g_+ + g_-)``, capped."""
    return float(_leak_area(_packed(c)[0], st.s, float(rough)))


# ------------------------------------------------------------------ the impact pre-step kernels
#: columns of a body row of :func:`cups_step` (float64): ODE2 index and reference coordinates,
#: then the state of the step (position, angle, velocities), the loads it accumulates and
#: (cos, sin) of the angle
B_I0, B_RX, B_RY, B_RTH, B_X, B_Y, B_TH, B_VX, B_VY, B_OM, B_FX, B_FY, B_M, B_C, B_S = range(15)
N_BODY = 15
#: columns of a cup mount row: carrying body, mouth centre and cup direction in the body frame
G_BODY, G_CX, G_CY, G_NX, G_NY = range(5)
#: entries of the parameter vector of :func:`cups_step`
P_MU, P_ROUGH, P_KT, P_CN, P_H, P_REACH, P_REACH_VAC, P_REST_V, P_WITH_LIPS, P_K_AIR, P_C_AIR, P_OUT_REACH, P_LAG = range(13)
N_PARAM = 13


@njit
def cups_step(q, v, B, G, S, cst, tab_d, tab_p, prm, vols, gaps, leaks):
    """The cup contacts of one impact step (the reduced model's pre-step, kernel).

    Updates the body rows ``B`` from the ODE2 coordinates ``q`` and velocities ``v`` (reference
    coordinates added; positions predicted to the end of the step, ``q + prm[P_LAG] v`` with
    ``prm[P_LAG] = theta h``: the loads computed here enter the integrator's equilibrium at
    ``t + h``, so evaluating them at the start state would lag them one step), evaluates every cup of ``G``/``S`` whose mouth centre is within reach
    (``prm[P_REACH]``, under a vacuum ``prm[P_REACH_VAC]``) with :func:`evaluate_cup`'s kernel,
    accumulates the contact loads on the bodies (``B_FX``, ``B_FY``, ``B_M``, reset here) and
    fills the pneumatic inputs ``vols``, ``gaps`` and ``leaks``. With
    ``prm[P_WITH_LIPS] = 0`` (full model) the lips are read from each row's ANCF read-out
    (``S_EXT*``).

    Returns ``(status, fn_tot, any_edge)``: status 1 when a body state is not finite (nothing
    else is evaluated), else 0; the total normal contact force [N]; whether a lip edge is on
    the surface.
    """
    lag = prm[P_LAG]
    for i in range(B.shape[0]):
        b = B[i]
        i0 = int(b[B_I0])
        vx, vy, om = v[i0], v[i0 + 1], v[i0 + 2]
        x = b[B_RX] + q[i0] + lag * vx
        y = b[B_RY] + q[i0 + 1] + lag * vy
        th = b[B_RTH] + q[i0 + 2] + lag * om
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th) and math.isfinite(vx + vy + om)):
            return 1, 0.0, False
        b[B_X], b[B_Y], b[B_TH], b[B_VX], b[B_VY], b[B_OM] = x, y, th, vx, vy, om
        b[B_FX] = b[B_FY] = b[B_M] = 0.0
        b[B_C] = math.cos(th)
        b[B_S] = math.sin(th)
    mu, rough, kt, cn, h = prm[P_MU], prm[P_ROUGH], prm[P_KT], prm[P_CN], prm[P_H]
    ct = cn
    with_lips = prm[P_WITH_LIPS] != 0.0
    reach, reach_vac, rest_v = prm[P_REACH], prm[P_REACH_VAC], prm[P_REST_V]
    mouth = cst[_C_MOUTH]
    fn_tot = 0.0
    any_edge = False
    for j in range(G.shape[0]):
        g = G[j]
        s = S[j]
        b = B[int(g[G_BODY])]
        c, sn = b[B_C], b[B_S]
        Cx = b[B_X] + c * g[G_CX] - sn * g[G_CY]
        Cy = b[B_Y] + sn * g[G_CX] + c * g[G_CY]
        s[S_CX], s[S_CY] = Cx, Cy
        nx = c * g[G_NX] - sn * g[G_NY]
        ny = sn * g[G_NX] + c * g[G_NY]
        if with_lips:
            _lip_swing(cst, s, c * g[G_CX] - sn * g[G_CY], sn * g[G_CX] + c * g[G_CY], nx, ny,
                       b[B_VX], b[B_VY], b[B_OM], h)
        # a cup whose mouth centre is farther than this cannot touch: the mouth radius and the
        # lip's outer face plus 1 mm, and under a vacuum the largest extension of a lip pulled
        # straight along the axis (L - h_l, as the vacuum can pull the ANCF lip)
        if Cy > (reach if s[S_DP] == 0.0 else reach_vac):
            if (s[S_F_NORMAL] != 0.0 or s[S_EDGE0] != 0.0 or s[S_EDGE1] != 0.0 or s[S_LIP_ON0] != 0.0
                    or s[S_LIP_ON1] != 0.0):
                _release_contacts(s)
                s[S_EDGE0] = s[S_EDGE1] = s[S_SEALED] = 0.0
                s[S_F_TRIG] = s[S_DELTA] = s[S_F_NORMAL] = 0.0
            s[S_GAP0] = s[S_GAP1] = Cy
            v_far = rest_v
            if with_lips and cst[_C_VOL_SECTION] != 0.0:
                # the section volume is the mouth cap here for an aligned cup, but a tilted
                # cup's air column can be shorter: the same formula on both sides of the reach
                bf = _free_angle(cst, tab_d, tab_p, s[S_DP])[0]
                v_far = _section_volume(cst, Cx, Cy, nx, ny, bf, bf)
            s[S_VOLUME] = v_far
            vols[j] = v_far
            gaps[j] = 0.0
            leaks[j] = mouth
            continue
        fx, fy, mz, fn = _evaluate(cst, tab_d, tab_p, s, Cx, Cy, nx, ny, b[B_X], b[B_Y], b[B_VX], b[B_VY],
                                   b[B_OM], mu, kt, ct, cn, rough, h, with_lips)
        if not with_lips:
            if s[S_EXT] == 0.0:
                # lips not built or far: rigid lips in the air, nothing touches them
                s[S_EDGE0] = s[S_EDGE1] = s[S_SEALED] = 0.0
            else:
                gp, gm = s[S_EXT_GAP0], s[S_EXT_GAP1]
                s[S_GAP0], s[S_GAP1] = gp, gm
                s[S_EDGE0] = 1.0 if gp <= rough else 0.0
                s[S_EDGE1] = 1.0 if gm <= rough else 0.0
                s[S_SEALED] = 1.0 if (gp <= rough and gm <= rough) else 0.0
                vd = cst[_C_V_DEAD]
                s[S_VOLUME] = s[S_EXT_VOLUME] if s[S_EXT_VOLUME] > vd else vd
                s[S_F_NORMAL] += s[S_EXT_FN]
                fn += s[S_EXT_FN]
        if fn != 0.0:
            b[B_FX] += fx
            b[B_FY] += fy
            b[B_M] += mz
            fn_tot += fn
        if s[S_EDGE0] != 0.0 or s[S_EDGE1] != 0.0:
            any_edge = True
        vols[j] = s[S_VOLUME]
        gaps[j] = s[S_DELTA]
        leaks[j] = _leak_area(cst, s, rough)
    return 0, fn_tot, any_edge


@njit
def suction_and_outline(B, G, S, cst, prm, gauge, outline, O):
    """Suction of the chamber gauges ``gauge`` [Pa] on the cups' bodies and the airframe
    outline's contact (kernel, after :func:`cups_step` and the pneumatic step).

    The vacuum ``-gauge`` loads the lips from the next step on (``S_DP``, explicit coupling);
    the suction ``gauge * mouth area`` acts along the surface normal at the mouth centre. The
    outline points ``outline`` (airframe frame) that penetrate the surface get a penalty force
    (``prm[P_K_AIR]``, ``prm[P_C_AIR]``) with stick-spring friction (anchors in ``O``). Returns
    the outline's normal force [N]."""
    area = cst[_C_MOUTH]
    for j in range(G.shape[0]):
        gp = gauge[j]
        s = S[j]
        s[S_DP] = -gp if gp < 0.0 else 0.0
        if gp < 0.0:
            b = B[int(G[j, G_BODY])]
            f = gp * area
            b[B_FY] += f
            b[B_M] += (s[S_CX] - b[B_X]) * f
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
