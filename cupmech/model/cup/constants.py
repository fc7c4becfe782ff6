"""Plain-float constants of one reduced cup (:class:`CupConstants`) derived from its design
and the model parameters: PRB stiffnesses (Howell), the hoop stiffness of the cone, the lip
table, the trigger lever of Eq. (1), the rim, stop and contact damping."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from cupmech.model.cup.chamber import _cone_volume, _section_volume
from cupmech.model.cup.contact import _trigger_gap
from cupmech.model.cup.lips import lip_normal_force
from cupmech.model.cup.packing import _packed
from cupmech.model.cup.table import read_lip_table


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
    tab = read_lip_table(rl.table)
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
        tab_d=tab.depth_m, tab_n=tab.force_N, tab_l=tab.pressure_length_m, tab_dp=tab.reach_dp_Pa, tab_e=tab.reach_m,
        vol_section=True,
        p_centre=rl.pressure_centre,
    )
    if tab.seal_first_angle_rad:
        consts = replace(consts, tab_la=tab.seal_first_angle_rad, tab_lr=tab.seal_first_pressure_length_m)
    sw = tab.swing
    if sw is not None:
        consts = replace(consts, sw_omega=sw.omega_rad_s, sw_zeta=sw.zeta, sw_c=sw.compliance_s2)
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
