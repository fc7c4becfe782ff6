"""Reduced (pseudo-rigid) SS-Cup for the planar impact model.

The cup is drawn in its sagittal cross-section. In the *cup frame* ``(u, n)`` the origin is the
mouth centre on the lip plane, ``n`` is the cup direction n_c of paper Eq. (2) (out of the mouth,
towards the surface) and ``u`` the lateral axis. The rigid holder carries:

* **two lip edges** ``s = +1 / -1`` (the two sides of the cross-section). Each is a massless
  pseudo-rigid-body (PRB) cantilever of the cone skirt: root at ``(s r0, -h_l)``, rest direction at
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
  its friction. The edge's normal force has two laws (``model.reduced_lip.law``):

  - ``"ancf_table"`` (default): the full model's ANCF lip tabulated -- the static edge force
    ``N0(d)`` of an aligned cup at the penetration ``d`` of the rest face, and the share
    ``dp w l(d)`` of the chamber vacuum ``dp`` that the edge carries to the surface
    (``data/reduced_lip_table.toml``, written by :mod:`cupmech.model.lipfit`). The table holds
    the friction of the spreading lip, so no friction coupling is added; the lip bends past the
    holder face with the table's force until the holder rim meets it.
  - ``"prb"``: the closed-form PRB spring, by virtual work of the massless lip including the
    tip friction, ``N dT_n/dalpha + F_t dT_t/dalpha = U'(alpha) + M_p``: friction opposing the
    outward slide of a flattening tip stiffens the lip, friction opposing its return softens
    it (:func:`_lip_tip_contact`); a lip flattened onto the holder face is squeezed like the
    holder-rim pad. (impact-0.3; ~3-5x stiffer than the ANCF lip over the first 2 mm.)

  The vacuum loads the lips (both laws): the atmosphere presses a lip's outer face toward the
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

The chamber is the truncated cone between the holder root plane and the surface plus the
trigger-cup interior. Its opening: a lip edge whose face (undeformed, or steepened by the
vacuum) stays more than ``roughness_gap`` above the surface leaves a leak; the leak area is
``pi R_tip (g_+ + g_-)`` (a linearly varying gap around the mouth, mean gap g/2 over the
circumference).

All friction is Coulomb with a tangential stick spring (Cundall-Strack spring-slider), which is
unconditionally consistent with static holding (no creep) and stable with the explicit force
evaluation used by :mod:`cupmech.model.impact`.

Pure-Python scalar maths (no numpy): it runs once per time step.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CupConstants", "cup_constants", "ContactPoint", "CupState", "lip_normal_force", "evaluate_cup", "leak_area",
           "PRB_GAMMA", "PRB_K_THETA", "JAM_FLOOR", "trigger_axial_stiffness", "free_lip_angle"]

#: floor of the friction factor ``1 + sigma mu dtx/dty`` of a sliding PRB lip tip [1]: a tip
#: whose path is steeper than the friction angle jams, and the real skirt then buckles rather
#: than carrying an unbounded strut force; the floor caps the amplification at 1/JAM_FLOOR = 5
#: (assumed; see the impact-model report for its effect)
JAM_FLOOR = 0.2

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

    def rest_volume(self) -> float:
        """Chamber volume of the undeformed cup closed by a flat surface at the lip plane [m^3]."""
        return self.cone_volume(self.h_l) + self.v_dead

    def cone_volume(self, h: float) -> float:
        r0, r1 = self.r0, self.R_tip
        return math.pi * h / 3.0 * (r0 * r0 + r0 * r1 + r1 * r1)

    def gap(self, force: float) -> float:
        """Trigger gap delta [m] (>= 0) for the normal force on the trigger cup, Eq. (1) inverted."""
        r_h, r_s, k, R, r, h_c = self.eq1
        d = force * (R - r) * h_c / k - (r_h - r_s)
        return d if d > 0.0 else 0.0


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
    tab = lip_table(rl.table) if rl.law == "ancf_table" else None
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
        tab_d=tab[0] if tab else (), tab_n=tab[1] if tab else (), tab_l=tab[2] if tab else (),
        tab_dp=tab[3] if tab else (), tab_e=tab[4] if tab else (),
    )
    k_lip = lip_normal_force(consts, 1.0e-3) / 1.0e-3
    from dataclasses import replace

    ratio = model.contact.holder_stop_stiffness_ratio
    c_rim = damp(rim_k)
    return replace(consts, c_lip=damp(k_lip), c_trigger=damp(kt), c_rim=c_rim,
                   tip_offset=0.5 * t, stop_depth=model.contact.holder_stop_depth, k_stop=ratio * rim_k, c_stop=c_rim * math.sqrt(ratio))


def lip_normal_force(c: CupConstants, depth: float) -> float:
    """Static normal force [N] of one lip edge of an aligned cup pressed by ``depth`` [m], no vacuum.

    With the ``ancf_table`` law the table value; with ``prb`` the closed form of the
    pseudo-rigid lip for a cup whose axis is normal to the surface: the tip descends by
    ``depth`` below its rest height.
    """
    if depth <= 0.0:
        return 0.0
    if c.tab_d:
        return _interp(c.tab_d, c.tab_n, depth)
    rho, a0 = c.rho, c.alpha0
    ca = math.cos(a0) - depth / rho
    if ca <= 0.0:
        ca = 0.0
    a = math.acos(ca)
    dU = c.K_b * (a - a0) + c.K_h * (math.sin(a) - math.sin(a0)) * math.cos(a)
    return dU / (rho * max(math.sin(a), 0.2))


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
    return d, n, ell, dp, e


def lip_table(name: str = "reduced_lip_table.toml"):
    """``(depth [m], force [N], pressure length [m], vacuum [Pa], free reach [m])`` tuples of
    the reduced lip's edge law (the last two empty when the file has no reach table): the
    ANCF lip's static characteristic, a model parameter fitted to the full model (file in
    ``data/`` unless ``name`` is a path, written by ``python -m cupmech.model.lipfit --write``)."""
    from cupmech.design.loader import data_dir

    p = Path(name)
    if not p.is_absolute() and not p.exists():
        p = data_dir() / name
    return _lip_table_cached(str(p), p.stat().st_mtime if p.is_file() else 0.0)


def _interp(xs, ys, x):
    """Piecewise-linear interpolation of the table ``(xs, ys)`` at ``x``, linear extrapolation."""
    n = len(xs)
    i = bisect.bisect_right(xs, x) - 1
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    x0, x1 = xs[i], xs[i + 1]
    return ys[i] + (ys[i + 1] - ys[i]) * (x - x0) / (x1 - x0)


def free_lip_angle(c: CupConstants, m_p: float) -> float:
    """Deflection ``b`` [rad] (<= 0: steepened) of a free lip edge loaded by the pressure moment
    ``m_p`` [N m] about its PRB pivot: ``K_b b + K_h (sin a - sin a0) cos a + m_p = 0`` with
    ``a = a0 + b``, bounded by the cup axis (``a >= 0``). The left side increases with ``b`` on
    ``[-a0, 0]``, so a bracketed Newton iteration converges."""
    if m_p <= 0.0:
        return 0.0
    a0, sa0, Kb, Kh = c.alpha0, c.sin_a0, c.K_b, c.K_h
    lo, hi = c.b_min, 0.0
    if Kb * lo + Kh * (math.sin(a0 + lo) - sa0) * math.cos(a0 + lo) + m_p >= 0.0:
        return lo
    b = -m_p / (Kb + Kh * c.cos_a0 * c.cos_a0)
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


class ContactPoint:
    """A contact point with Coulomb friction through a tangential stick spring (state: anchor)."""

    __slots__ = ("anchor", "active")

    def __init__(self):
        self.anchor = 0.0
        self.active = False

    def friction(self, x: float, vx: float, fn: float, mu: float, kt: float, ct: float) -> float:
        """Tangential force [N] on the body at tangential position ``x`` with normal force ``fn``."""
        if not self.active:
            self.anchor = x
            self.active = True
        f = -kt * (x - self.anchor) - ct * vx
        lim = mu * fn
        if f > lim or f < -lim:
            f = lim if f > 0 else -lim
            # slip: move the anchor so the spring carries exactly the sliding force
            self.anchor = x + f / kt
        return f

    def release(self):
        self.active = False


class CupState:
    """Mutable per-cup state of the reduced model (friction anchors, seal bookkeeping)."""

    __slots__ = ("lip", "trig", "rim", "volume", "gap_edge", "sealed", "edge_in", "f_trigger",
                 "delta", "f_normal", "tilt", "tip_x", "_lip", "dp", "fn_edge")

    def __init__(self, volume0: float):
        self.lip = (ContactPoint(), ContactPoint())
        self.trig = ContactPoint()
        self.rim = (ContactPoint(), ContactPoint())
        self.volume = volume0
        self.gap_edge = [1.0, 1.0]
        self.edge_in = [False, False]
        self.sealed = False
        self.f_trigger = 0.0
        self.delta = 0.0
        self.f_normal = 0.0
        self.tilt = 0.0
        self.tip_x = [0.0, 0.0]
        self._lip = None
        #: chamber vacuum p_a - p_c >= 0 [Pa] loading the lips (set by the impact model each step)
        self.dp = 0.0
        #: normal force of each lip edge (+, -) at the last evaluation [N]
        self.fn_edge = [0.0, 0.0]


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
    ux, uy = -ny, nx
    R_tip, r0, h_l = c.R_tip, c.r0, c.h_l
    # rest heights of the two lip tips, the rims and the trigger tip
    dtip = R_tip * uy
    # heights of the lips' outer faces at the edge (half a wall below the centre line)
    off = c.tip_offset
    t0p = Cy + dtip - off
    t0m = Cy - dtip - off
    drim = r0 * uy
    rbase = Cy - h_l * ny
    qy = Cy - c.recess * ny
    gap_edge = st.gap_edge
    edge_in = st.edge_in
    gap_edge[0] = t0p
    gap_edge[1] = t0m
    # chamber: truncated cone from the root plane to the surface along the axis
    cny = -ny if ny < -1e-6 else 1e-6
    hc = rbase / cny
    if hc > h_l:
        hc = h_l
    elif hc < 0.0:
        hc = 0.0
    st.volume = c.cone_volume(hc) + c.v_dead
    st.tilt = math.atan2(nx, -ny)
    tl = c.t_lip
    # vacuum-loaded lips: free equilibrium angle b_free <= 0 (steepened) and the largest
    # distance its tip moves from the rest position, the chord 2 rho sin(|b_free| / 2)
    dp = st.dp if with_lips else 0.0
    m_p = 0.0
    if dp > 0.0:
        if c.tab_dp:
            # the ANCF lip's free axial reach under the vacuum (table), as a PRB steepening
            e = _interp(c.tab_dp, c.tab_e, dp) if dp < c.tab_dp[-1] else c.tab_e[-1]
            ca = c.cos_a0 + e / c.rho
            b_free = (math.acos(ca) if ca < 1.0 else 0.0) - c.alpha0
            if b_free < c.b_min:
                b_free = c.b_min
        else:
            # pressure moment about the PRB pivot; with an ANCF table (no reach table), the
            # one whose tip share at rest is the table's dp w l(0)
            m_p = dp * c.w_p * (c.tab_l[0] * c.rho * c.sin_a0 if c.tab_d else 0.5 * c.rho * c.rho)
            b_free = free_lip_angle(c, m_p)
        reach_p = 2.0 * c.rho * math.sin(-0.5 * b_free)
    else:
        b_free = reach_p = 0.0
    if t0p >= reach_p and t0m >= reach_p and qy >= 0.0 and rbase - abs(drim) >= tl:
        # fast path: nothing touches
        lip = st.lip
        if lip[0].active or lip[1].active or st.trig.active or st.rim[0].active or st.rim[1].active:
            for p in lip + st.rim + (st.trig,):
                p.active = False
        edge_in[0] = t0p <= rough
        edge_in[1] = t0m <= rough
        st.sealed = edge_in[0] and edge_in[1]
        st.f_trigger = 0.0
        st.delta = 0.0
        st.f_normal = 0.0
        st.fn_edge[0] = st.fn_edge[1] = 0.0
        return 0.0, 0.0, 0.0, 0.0
    Fx = Fy = M = Fn = 0.0
    fne = st.fn_edge
    fne[0] = fne[1] = 0.0
    a0, rho, L = c.alpha0, c.rho, c.L
    sa0, ca0 = c.sin_a0, c.cos_a0
    Lp = L - rho
    for k in (0, 1):
        s = 1.0 if k == 0 else -1.0
        usx, usy = s * ux, s * uy
        ry = rbase + s * drim
        t0y = t0p if k == 0 else t0m
        cp = st.lip[k]
        if not with_lips:
            pass
        elif t0y >= reach_p:
            cp.active = False
            edge_in[k] = t0y <= rough
        else:
            rx = Cx + r0 * usx - h_l * nx
            ex = sa0 * usx + ca0 * nx
            ey = sa0 * usy + ca0 * ny
            # PRB pivot
            px = rx + Lp * ex
            py = ry + Lp * ey - off             # heights of the outer face from here on
            fy = ca0 * usy - sa0 * ny
            if b_free < 0.0:
                # free, vacuum-loaded edge: steepened to b_free; out of reach -> a leak gap
                ty_free = py + rho * (ey * math.cos(b_free) + fy * math.sin(b_free))
                if ty_free >= 0.0:
                    cp.active = False
                    gap_edge[k] = ty_free
                    edge_in[k] = ty_free <= rough
                    continue
            edge_in[k] = True
            if t0y > 0.0:
                gap_edge[k] = 0.0          # a steepened edge on the surface seals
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
            bmax = c.b_max
            if b > bmax:
                b = bmax
            cb, sb = math.cos(b), math.sin(b)
            fx = ca0 * usx - sa0 * nx
            tx = px + rho * (ex * cb + fx * sb)
            ty = py + rho * (ey * cb + fy * sb)
            # tip path d(tip)/db; flattening lifts the tip (dty > 0) and moves it outwards
            dty = rho * (fy * cb - ey * sb)
            dtx = rho * (fx * cb - ex * sb)
            den = dty if dty > 0.0 else -dty
            if den < 0.2 * rho:
                den = 0.2 * rho
            sa = sa0 * cb + ca0 * sb
            ca = ca0 * cb - sa0 * sb
            # spring moment plus the pressure's (which steepens the lip: the tip carries it)
            dU = c.K_b * b + c.K_h * (sa - sa0) * ca + m_p
            t0x = Cx + s * R_tip * ux
            vty = bvy + bom * (t0x - bx)
            # virtual work of the massless PRB lip: N dty + F_t dtx = U'(b), so the tip
            # friction enters the normal force through kc = dtx/dty (none on the stop b_max,
            # where the holder face carries the lip)
            if c.tab_d:
                # force magnitude from the ANCF lip's static characteristic at the rest face's
                # penetration; a steepened (vacuum-pulled) edge short of the surface carries
                # the pressure share in proportion to how far it reaches past it
                pen_d = -t0y
                if pen_d >= 0.0:
                    n0 = _interp(c.tab_d, c.tab_n, pen_d) + dp * c.w_p * _interp(c.tab_d, c.tab_l, pen_d)
                else:
                    ext = t0y - ty_free if b_free < 0.0 else 0.0
                    n0 = dp * c.w_p * c.tab_l[0] * (1.0 - t0y / ext) if ext > 0.0 else 0.0
                n0 -= c.c_lip * vty
            else:
                n0 = dU / den - c.c_lip * vty
            # (the ANCF table already holds the friction of a spreading lip: no coupling)
            kc = dtx / den if (b < bmax and dty > 0.0 and not c.tab_d) else 0.0
            # lip flattened beyond reach: the holder squeezes the flat lip onto the surface,
            # the same silicone pad contact as the holder rim (stiffness and damping)
            # (only on the stop b_max: below it the tip lies on the surface, ty = 0 up to
            # round-off)
            # (the ANCF lip has no such stop: it bends past the holder face with the table's
            # force until the holder rim meets it)
            pen = c.k_rim * (-ty) - c.c_rim * vty if (b >= bmax and ty < 0.0 and not c.tab_d) else 0.0
            if pen < 0.0:
                pen = 0.0
            if cp.active:
                vtx = (tx - st.tip_x[k]) / dt
            else:
                vtx = bvx - bom * (0.0 - by)
            st.tip_x[k] = tx
            fn, ft = _lip_tip_contact(cp, tx, vtx, n0, kc, pen, mu, kt, ct)
            fne[k] = fn
            Fx += ft
            Fy += fn
            Fn += fn
            M += (tx - bx) * fn + by * ft
        # holder rim at the root, on the flattened lip
        rp = st.rim[k]
        if ry < tl:
            rx = Cx + r0 * usx - h_l * nx
            rrx, rry = rx - bx, ry - by
            vx = bvx - bom * rry
            vy = bvy + bom * rrx
            fn = c.k_rim * (tl - ry) - c.c_rim * vy
            if fn < 0.0:
                fn = 0.0
            ft = rp.friction(rx, vx, fn, mu, kt, ct)
            Fx += ft
            Fy += fn
            Fn += fn
            M += rrx * fn - rry * ft
            # end stop of the rigid holder face (model.contact.holder_stop_depth below the
            # surface), normal only
            if ry < -c.stop_depth:
                fs = c.k_stop * (-c.stop_depth - ry) - c.c_stop * vy
                if fs > 0.0:
                    Fy += fs
                    Fn += fs
                    M += rrx * fs
        else:
            rp.active = False
    # trigger cup tip
    tp = st.trig
    if qy < 0.0:
        qx = Cx - c.recess * nx
        rqx, rqy = qx - bx, qy - by
        vx = bvx - bom * rqy
        vy = bvy + bom * rqx
        fn = -c.k_trigger * qy - c.c_trigger * vy
        if fn < 0.0:
            fn = 0.0
        ft = tp.friction(qx, vx, fn, mu, kt, ct)
        Fx += ft
        Fy += fn
        Fn += fn
        M += rqx * fn - rqy * ft
        st.f_trigger = fn
        st.delta = c.gap(fn)
    else:
        tp.active = False
        st.f_trigger = 0.0
        st.delta = 0.0
    st.sealed = edge_in[0] and edge_in[1]
    st.f_normal = Fn
    return Fx, Fy, M, Fn


def _lip_tip_contact(cp, x, vx, n0, kc, pen, mu, kt, ct):
    """Normal and friction force ``(N, F_t)`` [N] at a PRB lip tip, consistent with the lip.

    The massless PRB lip is in equilibrium when the tip force does the virtual work of the
    spring, ``N dty/db + F_t dtx/db = U'(b)``: ``N = n0 - kc F_t`` with the frictionless
    value ``n0`` [N] (spring and damping) and ``kc = dtx/dty`` [1], plus the stiff penalty
    ``pen`` [N] of a lip flattened beyond reach. Friction is Coulomb with the contact's stick
    spring (``ContactPoint``): the trial stick force ``-kt (x - anchor) - ct vx`` sticks if it
    is inside the cone ``mu N``; otherwise the tip slides with ``F_t = sigma mu N`` and
    ``N = n0 / (1 + sigma mu kc) + pen`` (friction opposing the outward spreading of a lip
    being flattened stiffens it, friction opposing its return softens it; the denominator is
    floored at :data:`JAM_FLOOR`, a lip whose tip path is steeper than the friction angle jams).
    """
    if n0 + pen <= 0.0:
        cp.active = False
        return 0.0, 0.0
    if not cp.active:
        cp.anchor = x
        cp.active = True
    f = -kt * (x - cp.anchor) - ct * vx
    n = n0 - kc * f
    if n < 0.0:
        n = 0.0
    n += pen
    lim = mu * n
    if -lim <= f <= lim:
        return n, f
    sg = 1.0 if f > 0.0 else -1.0
    d = 1.0 + sg * mu * kc
    if d < JAM_FLOOR:
        d = JAM_FLOOR
    n = n0 / d
    if n < 0.0:
        n = 0.0
    n += pen
    f = sg * mu * n
    cp.anchor = x + f / kt
    return n, f


def leak_area(c: CupConstants, st: CupState, rough: float) -> float:
    """Leak area [m^2] of the mouth from the two edge gaps: ``pi R_tip (g_+ + g_-)``, capped."""
    g = 0.0
    for k in (0, 1):
        ge = st.gap_edge[k] - rough
        if ge > 0.0:
            g += ge
    a = math.pi * c.R_tip * g
    return a if a < c.mouth_area else c.mouth_area
