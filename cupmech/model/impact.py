"""Assembly of the planar perch-impact model in Exudyn (airframe, grippers, cups, pneumatics).

One :class:`ImpactModel` is one impact: it builds an Exudyn system from plain design objects,
runs generalized-alpha time integration and records what happened (contact, trigger opening,
seal, vacuum, perch, collision, separation). The classification into the paper's outcomes is
done from this record by :mod:`cupmech.simulate.outcome`.

Frame: the inertial frame moving with the surface (see :mod:`cupmech.model.airframe`), x = Y_s,
y = Z_s, surface y = 0. A surface moving at constant velocity therefore only enters through the
relative impact velocity; ``surface_speed`` is kept in the record for traceability.

Coupling. Bodies, the wheel joint, the return springs/stops and gravity/thrust are Exudyn items
integrated implicitly. The cup contacts (lip edges, trigger, holder rim), the airframe outline
contact, the trigger lever (Eq. 1) and the pneumatic network are evaluated once per step in a
pre-step function and applied as resultant loads on each body (explicit force coupling). The
loads enter generalized-alpha's equilibrium at the end of the step, so they are evaluated at the
predicted end state ``q + theta h v`` (``model.solver.load_predictor``, theta = 1 since
impact-0.6.0): with the start state (theta = 0) they lagged one step, which on the stiff holder
end stop added energy and changed fast MD impacts from held to peeled at the production step;
with the predictor the outcome at 2e-4 s agrees with 5e-5 s on 128 of 128 fidelity points (115
without) and the peak force and the minimum pressure are within 1 % of the converged values;
quantities driven by the trigger gap converge at first order. The
pre-step is one compiled kernel over float64 arrays (:func:`prestep_kernel`: the cups'
contacts of :func:`cupmech.model.cup.cups_step`, the pneumatic step, the suction of
:func:`cupmech.model.cup.suction`, the airframe outline of
:func:`cupmech.model.airframe.outline_contact`, the loads vector and the reductions
the bookkeeping needs; the cups' states are rows of one array, viewed by
:class:`~cupmech.model.cup.CupState`), the loads handed to Exudyn in one call and a few
comparisons in Python (the bookkeeping).

Pneumatics: one model for both fidelities, the shared vacuum line of
:class:`cupmech.model.pneumatics.PneumaticNetwork` (implicit, compressible orifices with choking,
pump curve, lip check valve), advanced once per step by its fast scalar path ``advance`` with the
chamber volumes, trigger gaps and lip leak areas of the cups.

The suction force ``(p_c - p_atm) * pi R_tip^2`` of every cup acts along the surface normal on
the cup's holder, so the seal -> vacuum -> compression -> wider delta feedback of Sec. II-A is
simulated, not scripted.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from cupmech.model.airframe import AttitudeHold, add_airframe, gravity_in_surface_frame, outline_contact, outline_points
from cupmech.model import cup as _cup
from cupmech.model.cup import CupState, cup_constants
from cupmech.model.gripper import add_gripper, gripper_sides
from cupmech.model._jit import njit
from cupmech.model import pneumatics as _pn

__all__ = ["ImpactSetup", "ImpactRecord", "ImpactModel", "hold_check", "STANDOFF", "VENT_LIFT"]


#: initial clearance of the lowest point of the system above the surface [m]
STANDOFF = 1.0e-3
#: lift of the mouth perimeter under a chamber overpressure [m]: the lip check valve's vent is
#: ``2 pi R_tip VENT_LIFT`` (a lip edge lifts 0.1 mm under ~0.1 N, i.e. ~150 Pa on the mouth,
#: so venting an overpressure is effectively free)
VENT_LIFT = 1.0e-4


def hold_check(adhesion: float, mu: float, weight: float, phi_s: float) -> bool:
    """Sec. IV-D load check with the simulated adhesion ``F_G = sum |p_i| pi R^2`` [N].

    The perch must hold the full weight against pull-off in any direction (the paper's
    conservative check, F_G > m g) and, on the inclined surface with the thrust cut, friction on
    the available normal force ``F_G + m g cos(phi_s)`` must carry the tangential weight
    ``m g |sin(phi_s)|``.
    """
    if adhesion < weight:
        return False
    n_avail = adhesion + weight * math.cos(phi_s)
    return n_avail > 0.0 and mu * n_avail >= weight * abs(math.sin(phi_s))


#: per-cup time histories of a recorded impact (``record=True``): the cup's chamber gauge
#: pressure [Pa], trigger gap [m], seal, normal force [N], trigger force [N], edge gaps [m],
#: tilt [rad], the chamber volume the pneumatics sees [m^3]; the mouth centre in the surface frame [m]; and, for the full model, its ANCF lips'
#: contact per side (+, -): normal force [N], x-force [N] and moment about the surface frame's
#: origin [N m] (zero in the reduced model) -- what ``cupmech validate replay``
#: (:mod:`cupmech.validate.replay`) replays the reduced lips along
_CUP_HISTORY_ROW = (("cx", _cup.S_CX), ("cy", _cup.S_CY),
                    ("lip_fn_pos", _cup.S_EXT_FN0), ("lip_fx_pos", _cup.S_EXT_FX0), ("lip_m0_pos", _cup.S_EXT_M0),
                    ("lip_fn_neg", _cup.S_EXT_FN1), ("lip_fx_neg", _cup.S_EXT_FX1), ("lip_m0_neg", _cup.S_EXT_M1))
_CUP_HISTORY = ("gauge", "delta", "sealed", "force", "trigger_force", "gap_pos", "gap_neg", "tilt", "volume") + tuple(
    k for k, _ in _CUP_HISTORY_ROW)


@dataclass
class ImpactSetup:
    """Plain inputs of one impact (design objects are frozen pydantic models, picklable)."""

    gripper: object
    quad: object
    pneumatics: object
    surface: object
    model: object
    phi_s: float
    surface_speed: float
    dv_ys: float
    dv_zs: float
    phi_e: float
    fidelity: str = "reduced"
    record: bool = False
    step_size: float | None = None
    record_every: int = 5


@dataclass
class ImpactRecord:
    """What one simulated impact did (times in s from the start, forces in N, pressures in Pa)."""

    t_end: float = 0.0
    steps: int = 0
    diverged: bool = False
    diverged_reason: str = ""
    t_contact: float | None = None
    t_activation: float | None = None
    t_seal: float | None = None
    t_perch: float | None = None
    t_collision: float | None = None
    t_lean: float | None = None
    t_stall: float | None = None
    separated: bool = False
    never_contacted: bool = False
    held: bool = False
    perch_cup: str = ""
    sealed_cups_end: list = field(default_factory=list)
    ever_sealed: list = field(default_factory=list)
    peak_normal_force: float = 0.0
    min_pressure: float = 0.0
    slider_angle_max: float = 0.0
    seal_losses: list = field(default_factory=list)
    final_adhesion: float = 0.0
    final_speed: float = 0.0
    #: the airframe slower than ``model.solver.rest_speed`` at the last step
    final_rest: bool = False
    build_time: float = 0.0
    solve_time: float = 0.0
    history: dict | None = None


class _Body:
    """A body of the pre-step: Exudyn node, ODE2 index, reference coordinates, mass. Its state
    and loads of the step are its row of ``ImpactModel._B`` (``cupmech.model.cup.B_*``)."""
    __slots__ = ("node", "i0", "rx", "ry", "rth", "mass")


class _Cup:
    __slots__ = ("name", "body", "cx", "cy", "nx", "ny", "state")

    @property
    def Cx(self) -> float:
        """Mouth centre, tangential [m] (surface frame), at the last step."""
        return float(self.state.s[_cup.S_CX])

    @property
    def Cy(self) -> float:
        """Mouth centre height above the surface [m] at the last step."""
        return float(self.state.s[_cup.S_CY])


#: entries of the pre-step kernel's output vector (:func:`prestep_kernel`)
(O_FN_TOT, O_F_AIR, O_ANY_EDGE, O_MIN_GAUGE, O_MAX_DELTA, O_SEALED_MASK, O_ADHESION, O_SLIDER_REL,
 O_VX, O_VY, O_MIN_GAP, O_PN_ITER) = range(12)
N_OUT = 12


@njit
def prestep_kernel(q, v, B, G, S, cst, tab_d, tab_p, prm, vols, gaps, leaks,
                   pn_par, pn_m, pn_vol, pn_mdot, pn_wk, pn_iw, pn_gauge, dt, rebase,
                   outline, O, stops, F, out):
    """One pre-step of the impact model (kernel): cups, pneumatics, suction, loads, reductions.

    In this order: the cup contacts of :func:`cupmech.model.cup.cups_step` (bodies ``B`` from
    ``q``, ``v``; pneumatic inputs ``vols``, ``gaps``, ``leaks``); with ``rebase`` each
    chamber re-based to ambient pressure at its first volume (as
    :meth:`~cupmech.model.pneumatics.PneumaticNetwork.reset_chamber`); one backward-Euler step
    of ``dt`` [s] of the network whose arrays are ``pn_*`` (as
    :meth:`~cupmech.model.pneumatics.PneumaticNetwork.advance`, skipped when ``dt <= 0``: the
    gauges ``pn_gauge`` stay); the suction (:func:`cupmech.model.cup.suction`) and the airframe
    outline (:func:`cupmech.model.airframe.outline_contact`); the chute end stops of ``stops`` (per body
    row ``k, c, lower, upper``: the torque ``k (q - s) + c v`` of the slider angle ``q``
    relative to the airframe beyond a stop ``s``, its rate ``v``; Exudyn's
    CoordinateSpringDamperExt law, at the predicted end state; into column 4); the bodies'
    loads into ``F`` (``fx, fy, m`` per body row, the stop torques included); and in ``out`` (``O_*``) the total normal force [N], the outline's share [N],
    whether a lip edge touches, the lowest chamber gauge [Pa], the widest trigger gap [m], the
    sealed cups as a bit mask (bit j = cup j), the adhesion ``sum -p_j A`` of the sealed cups
    below ambient [N], the largest slider angle relative to the airframe [rad], the airframe's
    velocity [m/s], the lowest lip edge gap [m] and the network's Newton iterations.

    Returns 0; 1 when a body state is not finite (nothing after the bodies is evaluated), 2 when
    the pneumatic Newton iteration diverged, 3 when the pneumatic inputs are short.
    """
    status, fn_tot, any_edge = _cup.cups_step(q, v, B, G, S, cst, tab_d, tab_p, prm, vols, gaps, leaks)
    if status != 0:
        return 1
    n = G.shape[0]
    if rebase:
        RT, pa = pn_par[_pn._P_RT], pn_par[_pn._P_PA]
        for j in range(n):
            _pn._rebase_chamber(pn_m, pn_vol, pn_mdot, j + 1, vols[j], pa, RT)
    it = 0
    if dt > 0.0:
        it = _pn._step_kernel(pn_par, pn_m, pn_vol, pn_mdot, vols, gaps, leaks, dt, _pn.ADVANCE_TOL,
                              _pn.ADVANCE_MAX_ITER, _pn.ADVANCE_V_MIN, pn_wk, pn_iw, pn_gauge)
        if it == -2:
            return 3
        if it < 0:
            return 2
    _cup.suction(B, G, S, cst, pn_gauge)
    f_air = outline_contact(B, prm, outline, O)
    chute_stops(B, stops)
    loads_vector(B, stops, F)
    area = cst[_cup._C_MOUTH]
    g_min = 0.0
    d_max = -math.inf
    gap_min = math.inf
    mask = 0
    adhesion = 0.0
    for j in range(n):
        s = S[j]
        gp = pn_gauge[j]
        if gp < g_min:
            g_min = gp
        if s[_cup.S_DELTA] > d_max:
            d_max = s[_cup.S_DELTA]
        if s[_cup.S_GAP0] < gap_min:
            gap_min = s[_cup.S_GAP0]
        if s[_cup.S_GAP1] < gap_min:
            gap_min = s[_cup.S_GAP1]
        if s[_cup.S_SEALED] != 0.0:
            mask |= 1 << j
            if gp < 0.0:
                adhesion -= gp * area
    rel = 0.0
    th0 = B[0, _cup.B_TH]
    for i in range(1, B.shape[0]):
        if stops[i, 5] == 0.0:
            continue
        r = abs(B[i, _cup.B_TH] - th0)
        if r > rel:
            rel = r
    out[O_FN_TOT] = fn_tot + f_air
    out[O_F_AIR] = f_air
    out[O_ANY_EDGE] = 1.0 if any_edge else 0.0
    out[O_MIN_GAUGE] = g_min
    out[O_MAX_DELTA] = d_max
    out[O_SEALED_MASK] = mask
    out[O_ADHESION] = adhesion
    out[O_SLIDER_REL] = rel
    out[O_VX] = B[0, _cup.B_VX]
    out[O_VY] = B[0, _cup.B_VY]
    out[O_MIN_GAP] = gap_min
    out[O_PN_ITER] = it
    return 0


@njit
def chute_stops(B, stops):
    """The chute end-stop torques [N m] of the body rows ``B`` into ``stops[:, 4]`` (see
    :func:`prestep_kernel`); positive turns the slider back (negative about its axis)."""
    th0, om0 = B[0, _cup.B_TH], B[0, _cup.B_OM]
    for i in range(1, B.shape[0]):
        k = stops[i, 0]
        tau = 0.0
        if k > 0.0:
            q = B[i, _cup.B_TH] - th0
            v = B[i, _cup.B_OM] - om0
            if q > stops[i, 3]:
                tau = k * (q - stops[i, 3]) + stops[i, 1] * v
            elif q < stops[i, 2]:
                tau = k * (q - stops[i, 2]) + stops[i, 1] * v
        stops[i, 4] = tau


@njit
def loads_vector(B, stops, F):
    """Exudyn's loads vector ``F`` (``fx, fy, m`` per body row) from the rows' loads and the
    chute end-stop torques ``stops[:, 4]`` (on the slider and, opposite, on the airframe)."""
    for i in range(B.shape[0]):
        F[3 * i] = B[i, _cup.B_FX]
        F[3 * i + 1] = B[i, _cup.B_FY]
        F[3 * i + 2] = B[i, _cup.B_M] - stops[i, 4]
        F[2] += stops[i, 4]


class ImpactModel:
    """Build and run one planar perch impact.

    Parameters
    ----------
    setup : ImpactSetup
        Designs, impact conditions (phi_s, dv_ys, dv_zs, phi_e in SI) and fidelity.
    """

    def __init__(self, setup: ImpactSetup):
        self.s = setup
        t0 = time.perf_counter()
        self._build()
        self.record = ImpactRecord()
        self.record.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ build
    def _build(self):
        import exudyn as exu

        s = self.s
        quad, grip, model = s.quad, s.gripper, s.model
        g = quad.mass.gravity
        self.gvec = gravity_in_surface_frame(s.phi_s, g)
        if s.step_size:
            self.h = float(s.step_size)
        elif s.fidelity == "reduced":
            self.h = float(model.solver.reduced_step_size)
            if grip.mount.compliant:
                if grip.kind == "wheel":
                    # not reproduced: the reduced wheel with hinged holders peels where the full
                    # model holds (70 deg, (0.3, -0.5) m/s, 1 N m/rad: phi_e -4 and -28 deg)
                    from cupmech.errors import CupmechInputError

                    raise CupmechInputError(f"{grip.name}: mount.bending_stiffness > 0 on a wheel gripper needs "
                                            "fidelity 'full' (the reduced model does not reproduce it)")
                # the light holders on their hinges under the explicit contact loads
                self.h = min(self.h, float(model.solver.mount_step_size))
        else:
            self.h = float(model.solver.full_step)
        self.cc = cup_constants(grip.cup, model, m_ref=quad.mass.system / 4.0)
        if not self._with_lips:
            # the lips' chambers are read out (full model): no reduced section volume, the cone
            # until the ANCF lips are built
            self.cc = replace(self.cc, vol_section=False)
        sides = gripper_sides(quad)
        m_sys = quad.mass.system
        m_sl = grip.wheel.slider_mass if grip.kind == "wheel" else 0.0
        m_air = m_sys - len(sides) * m_sl
        self.m_sys = m_sys
        self.weight = m_sys * g
        thrust = m_sys * g  # Eq. (16): F1 + F2 = m g, aligned with Z_q
        # the vehicle holding the surface's attitude (its lifts enter the pre-step loads) or the
        # constant thrust load cut at the perch (quadrotor.control.contact_thrust)
        self._hold = AttitudeHold(quad) if quad.control.contact_thrust == "attitude_hold" else None
        if self._hold is not None:
            thrust = 0.0

        # initial placement: angle phi_e, lowest point STANDOFF above the surface
        ang = s.phi_e
        c, sn = math.cos(ang), math.sin(ang)
        pts = self._body_points(quad, grip, sides)
        ymin = min(sn * px + c * py for px, py in pts)
        pos = (0.0, STANDOFF - ymin)
        vel = (s.dv_ys, s.dv_zs)
        self.y0 = pos[1]

        self.SC = exu.SystemContainer()
        mbs = self.mbs = self.SC.AddSystem()
        self.air = add_airframe(mbs, mass=m_air, inertia=quad.mass.inertia_J, position=pos, angle=ang,
                                velocity=vel, gravity=self.gvec, thrust=thrust)
        self.grippers = [add_gripper(mbs, gripper=grip, quad=quad, side=sd, airframe=self.air, position=pos,
                                     angle=ang, velocity=vel, gravity=self.gvec,
                                     stop_damping_ratio=model.contact.pad_damping_ratio,
                                     explicit_stops=s.fidelity == "reduced")
                         for sd in sides]
        self.outline = outline_points(quad)
        # the pre-step's loads on every body (fx, fy, m at the COM), one object for all
        from cupmech.model._exu import add_generalized_forces

        # the fixed cups' holders on compliant mounts take their mass off the airframe
        m_hold_air = sum(hd.mass for gh in self.grippers if gh.node < 0 for hd in gh.holders)
        if m_hold_air > 0.0:
            m_air -= m_hold_air
            mbs.SetObjectParameter(self.air.body, "mass", m_air)
        holder_nodes = [(hd.node, hd.mass) for gh in self.grippers for hd in gh.holders]
        load_nodes = ([self.air.node] + [gh.node for gh in self.grippers if gh.node >= 0]
                      + [nd for nd, _ in holder_nodes])
        self._load_obj = add_generalized_forces(mbs, load_nodes)
        self._F = np.zeros(3 * len(load_nodes))
        self._add_extras(mbs)
        mbs.Assemble()
        # bodies for the pre-step
        bodies = []
        b = _Body()
        b.node, b.mass = self.air.node, m_air
        bodies.append(b)
        for gh in self.grippers:
            if gh.node >= 0:
                b = _Body()
                b.node, b.mass = gh.node, gh.mass
                bodies.append(b)
        #: sliders are rows 1 .. n_sliders of the body table, the cups' holders follow
        self._n_sliders = len(bodies) - 1
        for nd, m in holder_nodes:
            b = _Body()
            b.node, b.mass = nd, m
            bodies.append(b)
        for b in bodies:
            b.i0 = int(mbs.GetNodeODE2Index(b.node))
            ref = mbs.GetNodeOutput(b.node, exu.OutputVariableType.Coordinates, exu.ConfigurationType.Reference)
            b.rx, b.ry, b.rth = float(ref[0]), float(ref[1]), float(ref[2])
        self.bodies = bodies
        # chute end stops applied by the pre-step kernel (reduced model):
        # per body row (k, c, lower, upper, torque of the step, slider flag), k = 0: none
        self._stops = np.zeros((len(bodies), 6))
        ib = 1
        for gh in self.grippers:
            if gh.node >= 0:
                if gh.stops is not None:
                    self._stops[ib, :4] = gh.stops
                self._stops[ib, 5] = 1.0
                ib += 1
        self.cups = []
        ib = 1
        # far cups' chamber volume as the step kernel evaluates it: the lip-section cap, or the
        # cone at rest
        v0 = self.cc.open_volume()
        n_cups = sum(len(gh.mounts) for gh in self.grippers)
        # the state of all cups, one row each, shared by the step kernel and the CupState views
        self._S = np.zeros((n_cups, _cup.N_STATE))
        ih = 1 + self._n_sliders
        self._carrier = {}                   # holder body row -> its carrier's row
        for gh in self.grippers:
            carrier = 0
            if gh.node >= 0:
                carrier = ib
                ib += 1
            for mt in gh.mounts:
                cu = _Cup()
                cu.name, cu.body = mt.name, (0 if mt.carrier < 0 else carrier)
                if mt.holder >= 0:
                    self._carrier[ih + mt.holder] = cu.body
                    cu.body = ih + mt.holder
                cu.cx, cu.cy, cu.nx, cu.ny = mt.cx, mt.cy, mt.nx, mt.ny
                cu.state = CupState(v0, row=self._S[len(self.cups)])
                cu.state.s[_cup.S_CY] = 1.0
                self.cups.append(cu)
            ih += len(gh.holders)
        self.springs = [gh.spring for gh in self.grippers if gh.spring >= 0]
        self._r_cm = next((gh.r_cm for gh in self.grippers if gh.node >= 0), 0.0)
        # chute friction: (body index, connector, mu_c r_c) of every slider with a frictional chute
        self._chutes = []
        ib = 1
        for gh in self.grippers:
            if gh.node >= 0:
                if gh.chute_friction_arm > 0.0:
                    self._chutes.append((ib, gh.spring, gh.chute_friction_arm))
                ib += 1
        self.pneu = self._make_pneumatics(v0)
        n = len(self.cups)
        self._vols, self._gaps, self._leaks = np.zeros(n), np.zeros(n), np.zeros(n)
        # the step kernels' arrays (cupmech.model.cup.cups_step / suction, airframe.outline_contact)
        self._cst, self._tab_d, self._tab_p = _cup.pack_constants(self.cc)
        B = self._B = np.zeros((len(bodies), _cup.N_BODY))
        for i, b in enumerate(bodies):
            B[i, _cup.B_I0], B[i, _cup.B_RX], B[i, _cup.B_RY], B[i, _cup.B_RTH] = b.i0, b.rx, b.ry, b.rth
        self._G = np.array([[cu.body, cu.cx, cu.cy, cu.nx, cu.ny] for cu in self.cups], dtype=np.float64)
        cc, ct = self.cc, model.contact
        self._mu = mu = s.surface.contact.mu
        # a cup farther than this cannot touch: mouth radius, the lip's outer face and 1 mm; under
        # a vacuum plus the lip pulled straight along the axis (L - h_l, as the ANCF lip can be)
        reach = cc.R_tip + cc.tip_offset + 1e-3
        k_air = ct.airframe_stiffness
        prm = self._prm = np.zeros(_cup.N_PARAM)
        prm[_cup.P_MU], prm[_cup.P_ROUGH], prm[_cup.P_KT], prm[_cup.P_CN], prm[_cup.P_H] = (
            mu, s.surface.contact.roughness_gap, ct.stiffness, ct.damping, self.h)
        prm[_cup.P_REACH], prm[_cup.P_REACH_VAC], prm[_cup.P_REST_V] = reach, reach + (cc.L - cc.h_l), v0
        prm[_cup.P_WITH_LIPS] = 1.0 if self._with_lips else 0.0
        prm[_cup.P_K_AIR] = k_air
        prm[_cup.P_C_AIR] = 2.0 * ct.pad_damping_ratio * math.sqrt(k_air * quad.mass.system / 4.0)
        prm[_cup.P_OUT_REACH] = max(math.hypot(px, py) for px, py in self.outline)
        # the pre-step loads enter the step's equilibrium at its end (generalized-alpha solves
        # at t + h): the kernels evaluate them at the predicted end state q + theta h v
        prm[_cup.P_LAG] = model.solver.load_predictor * self.h
        self._outline = np.array(self.outline, dtype=np.float64).reshape(-1, 2)
        self._O = np.zeros((len(self.outline), 2))      # outline contacts' (anchor, active)
        self._prev_mask = 0                  # sealed cups of the previous step (bit mask)
        self._mask_names = {}
        self._out = np.zeros(N_OUT)          # the pre-step kernel's reductions (O_*)
        # the network whose arrays the pre-step kernel advances (the full model wraps it)
        self._net = getattr(self.pneu, "net", self.pneu)
        self._peak_done = False
        self._t_rest = None
        self._t_unsealed = None              # since when no cup is sealed (after the perch)
        self._cup_names = [cu.name for cu in self.cups]
        self._rebase = self.cc.vol_section
        mbs.SetPreStepUserFunction(self._prestep)

    #: the reduced lips act (False: the lips are modelled elsewhere and read out into the cup
    #: states, :meth:`cupmech.model.cup.CupState.set_lip_readout`)
    _with_lips = True

    def _add_extras(self, mbs):
        """Hook for items added before ``Assemble`` (the ANCF lips of the full model)."""

    def _make_pneumatics(self, v0):
        """The shared vacuum line of all cups: :class:`~cupmech.model.pneumatics.PneumaticNetwork`.

        One chamber per cup (initial volume ``v0`` [m^3], ambient pressure), the line at the
        pump's shut-off vacuum (the pump runs all the time, every trigger closed before the
        impact) and the lip check valve with the vent ``2 pi R_tip VENT_LIFT``. The returned
        object must provide ``advance(dt, volumes, gaps, leak_areas) -> gauges``,
        ``chamber_gauges()`` and ``line_gauge()``.
        """
        from cupmech.model.pneumatics import PneumaticNetwork

        s = self.s
        n = len(self.cups)
        pu = s.pneumatics.pump
        return PneumaticNetwork(s.pneumatics, n, [v0] * n, cup=s.gripper.cup,
                                p_line0=pu.ambient_pressure - pu.max_vacuum,
                                vent_area=2.0 * math.pi * self.cc.R_tip * VENT_LIFT)

    def _body_points(self, quad, grip, sides):
        """Candidate lowest points (airframe frame, undeformed, slider centred) for the placement."""
        cc = cup_constants(grip.cup, self.s.model)
        pts = list(outline_points(quad))
        g = quad.geometry
        for sd in sides:
            yg = sd * g.d_l2
            if grip.kind == "wheel":
                pv = (yg, -g.d_l1 + grip.wheel.r_w)
                for beta in grip.cup_angles:
                    nx, ny = math.sin(beta), -math.cos(beta)
                    cx, cy = pv[0] + grip.wheel.r_w * nx, pv[1] + grip.wheel.r_w * ny
                    ux, uy = -ny, nx
                    for su in (1.0, -1.0):
                        pts.append((cx + su * cc.R_tip * ux, cy + su * cc.R_tip * uy))
                    pts.append((cx - cc.recess * nx, cy - cc.recess * ny))
            else:
                cx, cy = yg, -g.d_l1
                for su in (1.0, -1.0):
                    pts.append((cx + su * cc.R_tip, cy))
                pts.append((cx, cy + cc.recess))
        return pts

    # ------------------------------------------------------------------ per step
    def _prestep(self, mbs, t):
        try:
            return self._step(mbs, t)
        except Exception as exc:  # never let an exception escape into the C++ solver
            self.record.diverged = True
            self.record.diverged_reason = f"pre-step: {type(exc).__name__}: {exc}"
            return False

    def _pneumatic_dt(self, t: float) -> float:
        """Time [s] by which the pre-step at ``t`` advances the pneumatics (the step; the full
        model: the time elapsed since its last advance, 0 for a retried step)."""
        return self.h

    def _pneumatics_done(self, dt: float) -> None:
        """After the pre-step kernel advanced the network by ``dt`` [s]."""
        net = self._net
        net.time += dt
        net.last_iterations = int(self._out[O_PN_ITER])

    def _step(self, mbs, t):
        sd = mbs.systemData
        net = self._net
        dt = self._pneumatic_dt(t)
        # lip-section chambers start at ambient pressure at their own first volume (it depends
        # on the cup's pose; the network was built with the undeformed cap): re-based by the
        # first step's kernel (_rebase)
        code = prestep_kernel(sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), self._B, self._G, self._S,
                              self._cst, self._tab_d, self._tab_p, self._prm, self._vols, self._gaps, self._leaks,
                              net._par, net._m, net._vol, net._mdot, net._wk, net._iw, net._gauge,
                              dt, self._rebase, self._outline, self._O, self._stops, self._F,
                              self._out)
        if code:
            rec = self.record
            rec.diverged = True
            rec.diverged_reason = ("non-finite state" if code == 1 else
                                   "pre-step: RuntimeError: PneumaticNetwork.step: Newton diverged" if code == 2 else
                                   "pre-step: pneumatic inputs short")
            return False
        self._rebase = False
        self._pneumatics_done(dt)
        if self._hold is not None:
            self._vehicle_loads(dt)
        mbs.SetObjectParameter(self._load_obj, "forceVector", self._F)
        B = self._B
        for ib, conn, arm in self._chutes:
            mbs.SetObjectParameter(conn, "dynamicFrictionForce", arm * math.hypot(B[ib, _cup.B_FX], B[ib, _cup.B_FY]))
        return self._bookkeeping(mbs, t)

    def _vehicle_loads(self, dt: float):
        """The rotor lifts of the attitude-holding vehicle (:class:`AttitudeHold`), advanced by
        ``dt`` [s] (the pneumatics' clock: 0 for a step the solver retries), on the airframe's
        row of the pre-step loads: the collective along Z_q at the predicted angle, as the
        contact loads, and the roll moment; the loop reads the angle at the start of the step."""
        a = self._B[0]
        f, m = self._hold.step(a[_cup.B_TH] - self._prm[_cup.P_LAG] * a[_cup.B_OM], a[_cup.B_OM], dt)
        fx, fy = -a[_cup.B_S] * f, a[_cup.B_C] * f
        a[_cup.B_FX] += fx
        a[_cup.B_FY] += fy
        a[_cup.B_M] += m
        self._F[0] += fx
        self._F[1] += fy
        self._F[2] += m

    def _apply_loads(self, mbs):
        """Hand the bodies' loads (``fx, fy, m`` of every row of ``_B``, the chute end stops'
        torques of the step) to Exudyn (one call)."""
        loads_vector(self._B, self._stops, self._F)
        mbs.SetObjectParameter(self._load_obj, "forceVector", self._F)

    def _sealed_names(self, mask: int) -> list:
        """Names of the cups whose bit is set in ``mask`` (cup order), cached per mask."""
        names = self._mask_names.get(mask)
        if names is None:
            names = self._mask_names[mask] = [nm for j, nm in enumerate(self._cup_names) if mask >> j & 1]
        return names

    def _bookkeeping(self, mbs, t):
        rec = self.record
        rec.steps += 1
        rec.t_end = t
        (fn_tot, f_air, any_edge, g_min, d_max, mask, adhesion, rel, vx, vy, gap_min,
         _) = self._out.tolist()
        # impact peak: from the first contact to the end of the compression (the airframe's
        # normal velocity turns non-negative), i.e. the maximum-compression force
        if not self._peak_done:
            if fn_tot > rec.peak_normal_force:
                rec.peak_normal_force = fn_tot
            if rec.t_contact is not None and vy >= 0.0:
                self._peak_done = True
        if g_min < rec.min_pressure:
            rec.min_pressure = g_min
        if rel > rec.slider_angle_max:
            rec.slider_angle_max = rel
        in_contact = fn_tot > 0.0 or any_edge != 0.0
        if in_contact and rec.t_contact is None:
            rec.t_contact = t
        if f_air > 0.0:
            # the airframe touching the surface before any perch is the paper's attitude failure
            # (Sec. IV-D, Fig. 13c: the collision keeps the cups from sealing); once perched,
            # the airframe leaning on the surface under its weight is part of hanging on the
            # cups, and whether the seal survives it is simulated on
            if rec.t_perch is None:
                if rec.t_collision is None:
                    rec.t_collision = t
            elif rec.t_lean is None:
                rec.t_lean = t
        if rec.t_activation is None and d_max >= self.cc.gap_threshold:
            rec.t_activation = t
        mask = int(mask)
        sealed_names = self._sealed_names(mask)
        if mask != self._prev_mask:
            # seals made (first seal, cups ever sealed) and lost since the previous step
            for name in sealed_names:
                if name not in rec.ever_sealed:
                    rec.ever_sealed.append(name)
            if mask and rec.t_seal is None:
                rec.t_seal = t
            for name in self._sealed_names(self._prev_mask & ~mask):
                rec.seal_losses.append((t, name, vx, vy))
            self._prev_mask = mask
        if self.s.record:
            self._record_history(t, fn_tot, self._net._gauge.tolist())
        ok = mask != 0 and hold_check(adhesion, self._mu, self.weight, self.s.phi_s)
        if rec.t_perch is None and ok:
            rec.t_perch = t
            rec.perch_cup = ",".join(sealed_names)
            if self._hold is None:
                mbs.SetLoadParameter(self.air.load_thrust, "loadVector", [0.0, 0.0, 0.0])
            elif self.s.quad.control.stall == "at_perch":
                self._hold.stall()
                rec.t_stall = t
        speed = math.hypot(vx, vy)
        rec.final_adhesion = adhesion
        rec.final_speed = speed
        rec.final_rest = speed < self.s.model.solver.rest_speed
        rec.sealed_cups_end = sealed_names
        solver = self.s.model.solver
        # at rest on the cups: a sealed cup below ambient and the airframe slower than
        # rest_speed, continuously (a swing's turning point is at rest for an instant only; a
        # small rocking on the cups' silicone about the centre of mass is rest)
        if adhesion > 0.0 and speed < solver.rest_speed:
            if self._t_rest is None:
                self._t_rest = t
        else:
            self._t_rest = None
        if rec.t_collision is not None:
            return False
        if rec.t_perch is not None:
            if sealed_names:
                self._t_unsealed = None
            elif self._t_unsealed is None:
                self._t_unsealed = t
            if t - rec.t_perch >= solver.hold_time:
                if self._stall_due(t):
                    # at rest on its cups with the motors running: the height does not change,
                    # the vehicle is stalled, and the perch must then come to rest again
                    self._hold.stall()
                    rec.t_stall = t
                    self._t_rest = t
                elif self._t_rest is not None and t - self._t_rest >= solver.hold_time:
                    rec.held = True
                    return False
                if not sealed_names and t - self._t_unsealed >= solver.hold_time:
                    return False
            # (an unsealed cup that left the surface after the perch ends the run only through
            # the general separation test below: the airframe may be rotating onto another cup)
        if rec.t_contact is not None and not in_contact and vy > 0.0:
            if gap_min > 5e-3:
                rec.separated = True
                return False
        if rec.t_contact is None and vy > 0.0:
            rec.never_contacted = True
            return False
        return True

    def _stall_due(self, t: float) -> bool:
        """Whether the attitude-holding vehicle is stalled now: its motors run and it has been
        at rest on its cups (its height unchanged) for ``quadrotor.control.stall_period``."""
        hold = self._hold
        return (hold is not None and hold.running and self._t_rest is not None
                and t - self._t_rest >= self.s.quad.control.stall_period)

    def pivot_torque(self, i: int) -> float:
        """Moment [N m] of the contact and suction loads on slider body ``i`` (``bodies[i]``,
        i >= 1) about the virtual pivot, counter-clockwise positive (positive rolls the cups
        towards +tilt), from the loads of the current step."""
        _, _, _, _, _, _, _, _, _, _, fx, fy, m, c, sn = self._B[i].tolist()
        r_cm = self._r_cm
        rpx, rpy = -sn * r_cm, c * r_cm      # pivot - COM = R(theta) (0, r_cm)
        return m - (rpx * fy - rpy * fx)

    def _record_history(self, t, fn_tot, gauge):
        rec = self.record
        if rec.steps % self.s.record_every:
            return
        hst = rec.history
        if hst is None:
            hst = rec.history = {"t": [], "y": [], "z": [], "phi": [], "vy": [], "vz": [], "omega": [],
                                 "normal_force": [], "plenum_gauge": []}
            for cu in self.cups:
                for k in _CUP_HISTORY:
                    hst[f"{cu.name}:{k}"] = []
            for i in range(1, 1 + self._n_sliders):
                for k in ("", ":pivot_torque", ":fx", ":fy"):
                    hst[f"slider{i}{k}"] = []
            for cu in self.cups:
                if cu.body > self._n_sliders:
                    hst[f"{cu.name}:bend"] = []
        B = self._B
        a = B[0].tolist()
        hst["t"].append(t)
        hst["y"].append(a[_cup.B_X])
        hst["z"].append(a[_cup.B_Y])
        hst["phi"].append(a[_cup.B_TH])
        hst["vy"].append(a[_cup.B_VX])
        hst["vz"].append(a[_cup.B_VY])
        hst["omega"].append(a[_cup.B_OM])
        hst["normal_force"].append(fn_tot)
        hst["plenum_gauge"].append(self.pneu.line_gauge())
        for j, (cu, gp) in enumerate(zip(self.cups, gauge)):
            st = cu.state
            hst[f"{cu.name}:gauge"].append(gp)
            hst[f"{cu.name}:delta"].append(st.delta)
            hst[f"{cu.name}:sealed"].append(bool(st.sealed))
            hst[f"{cu.name}:force"].append(st.f_normal)
            hst[f"{cu.name}:trigger_force"].append(st.f_trigger)
            hst[f"{cu.name}:gap_pos"].append(st.gap_edge[0])
            hst[f"{cu.name}:gap_neg"].append(st.gap_edge[1])
            hst[f"{cu.name}:tilt"].append(st.tilt)
            hst[f"{cu.name}:volume"].append(float(self._vols[j]))
            row = st.s
            for k, i in _CUP_HISTORY_ROW:
                hst[f"{cu.name}:{k}"].append(float(row[i]))
        for cu in self.cups:
            if cu.body > self._n_sliders:
                # the holder's bend relative to its carrier (airframe, or the slider of its gripper)
                hst[f"{cu.name}:bend"].append(B[cu.body, _cup.B_TH] - B[self._carrier[cu.body], _cup.B_TH])
        for i in range(1, 1 + self._n_sliders):
            b = B[i].tolist()
            hst[f"slider{i}"].append(b[_cup.B_TH] - a[_cup.B_TH])
            hst[f"slider{i}:pivot_torque"].append(self.pivot_torque(i))
            hst[f"slider{i}:fx"].append(b[_cup.B_FX])
            hst[f"slider{i}:fy"].append(b[_cup.B_FY])

    # ------------------------------------------------------------------ run
    def run(self) -> ImpactRecord:
        """Integrate up to ``model.solver.end_time`` (or until the outcome is settled)."""
        import exudyn as exu

        s = self.s
        solver = s.model.solver
        ss = exu.SimulationSettings()
        T = solver.end_time
        n = max(1, int(round(T / self.h)))
        ti = ss.timeIntegration
        ti.numberOfSteps = n
        ti.endTime = n * self.h
        ti.verboseMode = 0
        # the reduced model's Newton (the full model's run has its own settings): the cup, lip,
        # stop and suction loads are explicit (pre-step), so a step's residual is nearly linear
        # in the increment and full Newton meets the tolerance in ~1 iteration; the reused
        # Jacobian of modified Newton lags the slider joints' rotation (4.2 iterations per step
        # on the MD-Gripper at 1e-8, geometry/model.toml)
        ti.newton.useModifiedNewton = False
        ti.newton.relativeTolerance = solver.reduced_newton_tolerance
        # the connectors' Jacobian derivative left out: the Jacobian is approximate in the slider
        # joints' geometric terms, the residual is not, so Newton stops on the same solution
        ti.newton.numericalDifferentiation.jacobianConnectorDerivative = False
        ti.generalizedAlpha.spectralRadius = solver.spectral_radius
        ti.stepInformation = 0
        ss.solution.file.write = False
        ss.solution.sensors.writePeriod = T
        ss.show.computationTime = False
        ss.show.statistics = False
        ss.linearSolver.solverType = exu.LinearSolverType.EXUdense
        t0 = time.perf_counter()
        try:
            ok = self.mbs.SolveDynamic(ss, storeSolver=False)
        except Exception as exc:  # Exudyn raises on Newton failure
            self.record.diverged = True
            self.record.diverged_reason = f"solver: {type(exc).__name__}: {exc}"
            ok = False
        self.record.solve_time = time.perf_counter() - t0
        if not ok and not self.record.diverged and self.record.t_end < 0.999 * ti.endTime:
            # stopped by the pre-step function (outcome settled) or by the solver
            pass
        if not self.record.diverged:
            q = self.mbs.systemData.GetODE2Coordinates()
            if not all(math.isfinite(float(x)) for x in q):
                self.record.diverged = True
                self.record.diverged_reason = "non-finite final state"
        return self.record
