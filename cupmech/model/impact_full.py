"""Full-fidelity perch-impact model: ANCF lips on every cup (fidelity ``full``).

The reference against which the ``reduced`` model of :mod:`cupmech.model.impact` is validated
(``cupmech validate agreement``, ``tests/test_fidelity.py``). It reuses the reduced
model's assembly (airframe, grippers, trigger lever of Eq. 1, holder rim, outline, suction) and
replaces the pseudo-rigid lips by two ANCF cables per cup (:func:`cupmech.model.lip
.add_ancf_lip`: hoop foundation, active-set penalty/friction contact; with compiled loads,
:mod:`cupmech.model.lip_loads`), integrated implicitly by Exudyn; the pneumatics are the components' :class:`cupmech.model.pneumatics.PneumaticNetwork`.

Numerics (what makes one impact take seconds instead of minutes)
    * Eigen's sparse LU (the dense solver spent 72 % of the time factorising);
    * modified Newton with Jacobian reuse, tolerances ``model.solver.full_newton_tolerance``
      relative and 1e-7 N absolute, a fixed step ``model.solver.full_step_size``;
    * active-set lip contact with Coulomb stick/slip (:mod:`cupmech.model.lip`, post-Newton
      updates; Exudyn repeats a step while the contact set changes, stick/slip changes act
      from the next step, :attr:`FullImpactModel.friction_repeats`): with the switching penalty law
      full Newton cycled between two iterates and Exudyn halved the step ~200 times per
      impact, now it does not (``step_reductions`` counts any halving that still happens; it
      is only a fallback on a real Newton failure);
    * the lips' foundation springs, contact, suction and weight are not Exudyn items but one
      ``ObjectGenericODE2`` whose forces and analytic Jacobian are compiled kernels, set before
      each Newton residual (:class:`cupmech.model.lip_loads.LipLoads`; the same residual as the
      items, whose finite-difference Jacobians and per-item overhead took ~85 % of the solve);
      read-outs, contact-set updates and suction of all lips are compiled passes too;
    * lips are built only for cups near the surface. A lip is a cantilever clamped to its
      holder that, out of contact, carries only its own inertia (0.37 g per side). A cup whose
      lowest lip point is more than :attr:`FullImpactModel.lip_build_margin` above the surface
      has rigid lips: they cannot touch anything, and their mass is part of the holder's (the
      design masses are the assembled grippers). When it comes within the margin the solver
      stops, its two ANCF lips are added undeformed in the holder's current pose and velocity,
      their mass and inertia are moved from the holder to the cables (momentum is conserved),
      the system is re-assembled and the run continues from the same state. The margin
      (1.5 mm) is 7 steps of travel at 2.2 m/s (the largest relative speed of the validation
      box), so a lip is always built before it can touch. The price: a lip built while its
      holder decelerates starts without the inertial sag it would have had, at most
      ``rho A a / k_f`` = 33 um at a = 500 m/s^2 (hoop foundation k_f), which rings at the
      lip's 390 Hz and decays with its 5 % damping within ~8 ms.

Physics added to the shared assembly (beyond replacing the lips)
    * the chamber vacuum loads the lips as a follower pressure and the holder carries the
      rest of the suction, so a sealed lip is held on the surface (:meth:`_lip_suction`);
    * (shared with the reduced model) the holder's end stop
      ``model.contact.holder_stop_depth`` below the surface, where the rim law alone would push
      the lip roots through the surface and fold the clamped ANCF lips.

Time coupling
    The pneumatics are advanced from the previous pre-step time to the current one (the time
    that really elapsed), so a step that Exudyn rejects and retries, or halves, neither
    integrates the pneumatics twice nor with the wrong step.
"""

from __future__ import annotations

import math

import numpy as np

from cupmech.model import cup as _cup
from cupmech.model._jit import njit
from cupmech.model.impact import ImpactModel
from cupmech.model.lip_loads import pressure_loads

__all__ = ["FullImpactModel"]


@njit
def cup_lip_readouts(out, rows, v_dead, S):
    """The built cups' lip read-outs into their state rows ``S[rows]`` (as
    :meth:`cupmech.model.cup.CupState.set_lip_readout`; the other cups have none): edge gaps,
    chamber volume (both sides and the dead volume ``v_dead`` [m^3]), normal force, and per side
    the normal force, the contact resultant's x-force and moment (``out``: rows 2k, 2k + 1 are
    the sides of cup ``rows[k]``, :meth:`cupmech.model.lip_loads.LipLoads.readout`)."""
    S[:, _cup.S_EXT] = 0.0
    for k in range(rows.shape[0]):
        s = S[rows[k]]
        a, b = out[2 * k], out[2 * k + 1]
        s[_cup.S_EXT] = 1.0
        s[_cup.S_EXT_GAP0], s[_cup.S_EXT_GAP1] = a[1], b[1]
        s[_cup.S_EXT_VOLUME] = a[0] + b[0] + v_dead
        s[_cup.S_EXT_FN] = a[2] + b[2]
        s[_cup.S_EXT_FN0], s[_cup.S_EXT_FX0], s[_cup.S_EXT_M0] = a[2], a[4], a[6]
        s[_cup.S_EXT_FN1], s[_cup.S_EXT_FX1], s[_cup.S_EXT_M1] = b[2], b[4], b[6]


@njit
def lip_suction(q, idx, ref, side, width, h, gauge, rate, ahead, rows, bodies, last_dp, f_press, res, B):
    """The chamber vacuum on the built cups' lips (see :meth:`FullImpactModel._lip_suction`):
    per lip ``dp = max(-p_gauge, 0)`` with the gauges extrapolated ``ahead`` [s] (``gauge``,
    ``rate`` per cup), nodal loads into ``f_press``; each cup's holder row of ``B`` gives up the
    lips' resultant force and moment. Returns False (nothing done) while no lip has or had a
    vacuum."""
    dp = np.empty(idx.shape[0])
    anything = False
    for k in range(rows.shape[0]):
        g = gauge[rows[k]] + rate[rows[k]] * ahead
        d = -g if g < 0.0 else 0.0
        dp[2 * k] = dp[2 * k + 1] = d
        if d != 0.0 or last_dp[2 * k] != 0.0:
            anything = True
    if not anything:
        return False
    last_dp[:] = dp
    pressure_loads(q, idx, ref, side, dp, width, h, f_press, res)
    for k in range(rows.shape[0]):
        b = B[bodies[k]]
        fx, fy = res[2 * k, 0] + res[2 * k + 1, 0], res[2 * k, 1] + res[2 * k + 1, 1]
        mz = res[2 * k, 2] + res[2 * k + 1, 2]
        b[_cup.B_FX] -= fx
        b[_cup.B_FY] -= fy
        b[_cup.B_M] -= mz - (b[_cup.B_X] * fy - b[_cup.B_Y] * fx)
    return True


class _TimedNetwork:
    """The full model's clock on the impact model's pneumatics: the network is advanced by the
    time that really elapsed since its last advance instead of the nominal step.

    Wraps the base model's network (:meth:`ImpactModel._make_pneumatics`), which the pre-step
    kernel advances on its own arrays: :meth:`elapsed` gives the time to advance by at a
    pre-step (0 for a step that Exudyn retries after a Newton failure: the same gauges, nothing
    integrated again), :meth:`done` takes the network's gauges after it. Read-outs
    ``chamber_gauges``/``chamber_gauge``, ``line_gauge``/``plenum_gauge``.
    """

    def __init__(self, net):
        self.net = net
        self.n = net.n
        self.t_now = 0.0
        self.t_done = 0.0
        self._g = np.zeros(net.n)            # chamber gauges [Pa] of the last advance
        self._rate = np.zeros(net.n)         # and their rate over it [Pa/s]

    def elapsed(self, t: float) -> float:
        """Time [s] from the last advance to ``t`` (set as ``t_now``); 0 when it is not
        positive (a step that Exudyn retries at the same time)."""
        self.t_now = t
        d = t - self.t_done
        return d if d > 1e-15 else 0.0

    def done(self, dt: float) -> None:
        """The network was advanced by ``dt`` [s] to ``t_now`` (by the impact pre-step's kernel,
        on the network's own arrays): take its gauges."""
        if dt > 0.0:
            g = self.net._gauge.copy()
            self._rate = (g - self._g) / dt
            self._g = g
            self.t_done = self.t_now

    def chamber_gauges(self):
        return self._g.tolist()

    def predicted_gauges(self, ahead: float):
        """Chamber gauges [Pa] extrapolated ``ahead`` [s] with the rate of the last advance."""
        return (self._g + self._rate * ahead).tolist()

    chamber_gauge = chamber_gauges

    def line_gauge(self):
        return float(self.net.line_gauge())

    plenum_gauge = line_gauge


class FullImpactModel(ImpactModel):
    """Full fidelity: both lip sides of every cup are ANCF cables (:mod:`cupmech.model.lip`).

    Trigger, holder rim, airframe outline and suction are evaluated as in the reduced model;
    the lips' contact forces act inside Exudyn, their seal gaps, chamber volume and normal
    force are read once per lip per step. See the module docstring for the numerics.

    Attributes
    ----------
    lip_build_margin : float
        Height [m] of a cup's lowest lip point above the surface below which its ANCF lips are
        built (1.5 mm).
    lips : list
        Per cup (order of ``cups``) ``(LipHandle, LipHandle)`` for the sides +1/-1, or ``None``
        while the cup has not come near the surface.
    """

    lip_build_margin = 1.5e-3
    _store_solver = False
    _with_lips = False      # the ANCF lips' read-out replaces the reduced lips in the cup states
    #: Repeat a step when a lip point's stick/slip state changes (True), or only when a point
    #: comes into or out of contact, the new friction state acting from the next step (False).
    #: Measured on the MD-Gripper at the nominal condition: the lag changed the peak force by
    #: 0.08 % and the minimum pressure by 0.2 %, saved 25 % of the run time and removed the
    #: occasional step halving.
    friction_repeats = False

    # ------------------------------------------------------------------ build
    def _add_extras(self, mbs):
        from cupmech.model.lip import lip_section
        from cupmech.model.lip_contact import Plane

        self._plane = Plane(point=(0.0, 0.0), normal=(0.0, 1.0))
        self._sec = lip_section(self.s.gripper.cup)
        self._mounts = []
        for gh in self.grippers:
            for mt in gh.mounts:
                body = self.air.body if mt.carrier < 0 else gh.body
                if mt.holder >= 0:
                    body = gh.holders[mt.holder].body
                self._mounts.append((body, mt))
        self.lips = [None] * len(self._mounts)
        self._vol_based = set()        # cups whose chamber was re-based to their new lips' volume
        self.lip_builds = []          # (time [s], cup index) of every lip build
        self.step_reductions = 0
        self._pending = []
        from cupmech.model.lip_loads import LipLoads

        self._loads = LipLoads()                 # all built lips' loads, one compiled pass
        self._loads.count_friction = self.friction_repeats
        self._built = []                       # cups with lips, in the order of self._loads.lips
        self._lip_dp = np.zeros(0)             # the lips' last pressure difference [Pa]
        self._t_last = -1.0
        self._h_nominal = None
        from cupmech.model.lip import _body_initial_state

        self.contact_set_changes = 0
        mbs.SetPostNewtonUserFunction(self._postnewton)
        for j, (body, mt) in enumerate(self._mounts):
            p, a, _, _ = _body_initial_state(mbs, body)
            if self._lowest_lip_point(p[0], p[1], a, mt) < self.lip_build_margin:
                self._build_lips(mbs, j)
                self.lip_builds.append((0.0, j))

    def _lowest_lip_point(self, bx, by, th, mt) -> float:
        """Height [m] of the lowest point of a cup's (undeformed) lips above the surface."""
        cc = self.cc
        c, s = math.cos(th), math.sin(th)
        Cy = by + s * mt.cx + c * mt.cy
        ny = s * mt.nx + c * mt.ny
        uy = s * -mt.ny + c * mt.nx           # u = perp(n), in the body frame (-ny, nx)
        tip = cc.R_tip * abs(uy)
        root = -cc.h_l * ny
        return min(Cy - tip, Cy + root - cc.r0 * abs(uy))

    def _build_lips(self, mbs, j):
        from cupmech.model.lip import add_ancf_lip, lip_mount

        s = self.s
        body, mt = self._mounts[j]
        ang = math.atan2(mt.ny, mt.nx)
        pair = []
        sec = self._sec
        m_lip = sec.rho_A * sec.length
        dm = dj = 0.0
        for side in (+1, -1):
            root, a = lip_mount(s.gripper.cup, side, axis_point_local=(mt.cx, mt.cy), axis_angle_local=ang,
                                root_axial=-self.cc.h_l)
            pair.append(add_ancf_lip(mbs, body=body, root_local=root, angle_local=a, cup=s.gripper.cup,
                                     model=s.model, surface=s.surface, plane=self._plane, side=side,
                                     active_set=True, gravity=self.gvec, compiled_loads=True))
            # inertia of the straight lip about the body's centre of mass (its node)
            r0 = np.asarray(root, dtype=float)
            dvec = np.array([math.cos(a), math.sin(a)])
            L = sec.length
            dj += sec.rho_A * (float(r0 @ r0) * L + float(r0 @ dvec) * L**2 + L**3 / 3.0)
            dm += m_lip
        # the design masses are the assembled grippers, lips included: the lips' mass and
        # inertia move from the rigid holder to the ANCF cables (momentum is conserved, both
        # move with the holder's velocity when they are built)
        m_b = float(mbs.GetObjectParameter(body, "mass"))
        j_b = float(mbs.GetObjectParameter(body, "inertia"))
        mbs.SetObjectParameter(body, "mass", max(m_b - dm, 0.5 * m_b))
        mbs.SetObjectParameter(body, "inertia", max(j_b - dj, 0.1 * j_b))
        self.lips[j] = tuple(pair)
        self._loads.add(mbs, pair)
        self._built.append(j)
        self._lip_dp = np.concatenate([self._lip_dp, np.zeros(2)])

    def _unbuilt(self) -> list:
        """Cups whose lips are still rigid (not yet near the surface)."""
        return [j for j, pair in enumerate(self.lips) if pair is None]

    def _lip_loads(self, mbs):
        """The :class:`~cupmech.model.lip_loads.LipLoads` of the built lips, indexed for the
        assembled system (``None`` before any lip is built)."""
        if not self._built:
            return None
        if not self._loads._ready:
            self._loads.finish(mbs)
            self._cup_rows = np.array(self._built, dtype=np.int64)
            self._cup_bodies = np.array([self.cups[j].body for j in self._built], dtype=np.int64)
            self._res = np.zeros((len(self._loads.lips), 3))
        return self._loads

    def _make_pneumatics(self, v0):
        # the same shared vacuum line as the reduced model, stepped by the elapsed time
        return _TimedNetwork(super()._make_pneumatics(v0))

    # ------------------------------------------------------------------ per step
    def _postnewton(self, mbs, t):
        """After each Newton solve: update the lips' contact sets; a change makes Exudyn
        repeat the step with the new set (discontinuous iteration)."""
        try:
            loads = self._lip_loads(mbs)
            if loads is None:
                return [0.0, -1.0]
            sd = mbs.systemData
            changes = loads.update_contact_sets(sd.GetODE2Coordinates(), sd.GetODE2Coordinates_t(), t)
            self.contact_set_changes += changes
            return [float(changes), -1.0]
        except Exception as exc:  # never let an exception escape into the C++ solver
            self.record.diverged = True
            self.record.diverged_reason = f"post-Newton: {type(exc).__name__}: {exc}"
            return [0.0, -1.0]

    def _step(self, mbs, t):
        sd = mbs.systemData
        q = np.asarray(sd.GetODE2Coordinates())
        if self._t_last >= 0.0 and t - self._t_last < 0.99 * self.h:
            self.step_reductions += 1          # Exudyn retried or halved the step
        self._t_last = t
        # cups coming near the surface: stop, build their lips, continue (see run())
        pending = []
        for j in (self._unbuilt() if len(self._built) < len(self.lips) else ()):
            cu = self.cups[j]
            b = self.bodies[cu.body]
            i = b.i0
            if self._lowest_lip_point(b.rx + q[i], b.ry + q[i + 1], b.rth + q[i + 2],
                                      self._mounts[j][1]) < self.lip_build_margin:
                pending.append(j)
        if pending:
            self._pending = pending
            return False
        loads = self._lip_loads(mbs)
        if loads is not None:
            self._set_lip_readouts(mbs, loads.readout(q, sd.GetODE2Coordinates_t(), t))
        ok = super()._step(mbs, t)
        if loads is not None:
            self._lip_suction(mbs, loads, q)
        return ok

    def _set_lip_readouts(self, mbs, out):
        """The built cups' lip read-outs into their states (:func:`cup_lip_readouts`)."""
        if len(self._vol_based) < len(self._built):
            vol = out[0::2, 0] + out[1::2, 0] + self.cc.v_dead
            for k, j in enumerate(self._built):
                if j not in self._vol_based:
                    # first read-out of freshly built lips, 1.5 mm from the surface and open to
                    # the atmosphere: the chamber is re-based to ambient pressure at the lips'
                    # own volume (which holds the air column down to the surface, up to 4 cm^3
                    # for a tilted cup), so a sealed chamber runs at its true volume and its
                    # pressure follows the lips.
                    self.pneu.net.reset_chamber(j, float(vol[k]))
                    self._vol_based.add(j)
        cup_lip_readouts(out, self._cup_rows, self.cc.v_dead, self._S)

    def _lip_suction(self, mbs, loads, q):
        """Suction on the lips: the chamber's vacuum ``dp = p_a - p_c`` presses each lip's outer
        face toward the chamber (follower pressure, :meth:`LipLoads.set_pressure`), which keeps a
        sealed lip on the surface while the holder moves. The load is constant over the step, so
        it is evaluated ``model.solver.full_pressure_lead`` steps ahead (0.5: the middle of the
        step) with the chamber pressure's rate over the last step
        (:meth:`_TimedNetwork.predicted_gauges`): applied from the start-of-step pressure, it lags
        the shut chamber's gas spring and feeds the lip's ringing (geometry/model.toml). The
        reduced model's suction ``dp pi R_tip^2`` on the holder (applied by the base pre-step)
        keeps its total: the lips' resultant force and moment are taken off the holder
        (:func:`lip_suction`)."""
        pn = self.pneu
        if lip_suction(q, loads.idx, loads.ref, loads.side, loads.lips[0].section.width, loads.h, pn._g, pn._rate,
                       self.s.model.solver.full_pressure_lead * self.h, self._cup_rows, self._cup_bodies, self._lip_dp,
                       loads.f_press, self._res, self._B):
            self._apply_loads(mbs)

    def _pneumatic_dt(self, t: float) -> float:
        # the time that really elapsed since the last advance (0 for a step Exudyn retries)
        return self.pneu.elapsed(t)

    def _pneumatics_done(self, dt: float) -> None:
        super()._pneumatics_done(dt)
        self.pneu.done(dt)

    # ------------------------------------------------------------------ run
    def _settings(self, t0: float, t1: float):
        from cupmech.model import _exu

        solver = self.s.model.solver
        ss = _exu.dynamic_settings(self.s.model, step_size=self.h, end_time=t1, sparse=True,
                                   newton_relative_tolerance=solver.full_newton_tolerance)
        ti = ss.timeIntegration
        ti.startTime = t0
        ti.numberOfSteps = max(1, int(round((t1 - t0) / self.h)))
        ti.generalizedAlpha.spectralRadius = solver.spectral_radius
        ti.stepInformation = 0
        # a changed contact set (any count >= 1) repeats the Newton solve, at most 5 times
        ti.discontinuous.iterationTolerance = 0.5
        ti.discontinuous.maxIterations = 5
        ss.solution.sensors.writePeriod = t1
        return ss

    def run(self):
        """Integrate up to ``model.solver.end_time`` (or until the outcome is settled); lips of
        cups that come near are built on the way (the solver is stopped, the system
        re-assembled and restarted from the same state)."""
        import time as _time

        from cupmech.model import _exu

        solver = self.s.model.solver
        n = max(1, int(round(solver.end_time / self.h)))
        t_end = n * self.h
        t0 = 0.0
        mbs = self.mbs
        tw = _time.perf_counter()
        while True:
            self._pending = []
            loads = self._lip_loads(mbs)
            if loads is not None:             # Exudyn's initial accelerations take the lips' loads
                ini = _exu.exudyn().ConfigurationType.Initial
                sd = mbs.systemData
                loads.apply(mbs, sd.GetODE2Coordinates(configuration=ini),
                            sd.GetODE2Coordinates_t(configuration=ini), t0)
            try:
                mbs.SolveDynamic(self._settings(t0, t_end), storeSolver=self._store_solver)
            except Exception as exc:  # Exudyn raises on Newton failure at the minimum step
                self.record.diverged = True
                self.record.diverged_reason = f"solver: {type(exc).__name__}: {exc}"
                break
            if not self._pending or self.record.diverged:
                break
            snap = _exu.snapshot_state(mbs)
            self._t_last = -1.0                # the restart calls the pre-step at the same time
            _exu.set_node_initial_values(mbs, snap)
            t0 = snap["t"]
            for j in self._pending:
                self._build_lips(mbs, j)
                self.lip_builds.append((t0, j))
            mbs.Assemble()
            _exu.restore_state(mbs, snap)
            for b in self.bodies:
                b.i0 = int(mbs.GetNodeODE2Index(b.node))
            if t_end - t0 < 0.5 * self.h:
                break
        self.record.solve_time = _time.perf_counter() - tw
        if not self.record.diverged:
            q = mbs.systemData.GetODE2Coordinates()
            if not all(math.isfinite(float(x)) for x in q):
                self.record.diverged = True
                self.record.diverged_reason = "non-finite final state"
        return self.record
