"""Quasi-static response of one cup's two lip edges: the reduced (pseudo-rigid) lip against the
full (ANCF) lip, and the tabulation of the ANCF lip that the reduced lip uses.

Both lips are pressed by a flat surface tilted by ``tilt`` from the mouth plane, moving slowly
(``speed``, default 0.02 m/s) along its own normal towards a fixed cup, with a constant chamber
vacuum ``dp`` loading the lips (the ANCF lips as the follower pressure of the impact model, the
reduced lips through :attr:`cupmech.model.cup.CupState.dp`). At each sampled depth -- the
distance the surface has moved past the first touch of a lip's outer face -- both report per edge
(``+`` / ``-``, the edge the tilt lowers first is ``-`` for ``tilt > 0``) the normal force [N]
and the seal gap [m] (> 0: the edge is off the surface).

``python -m cupmech.model.lipfit [--write] [--out FILE]`` tabulates the ANCF lip's edge law
(:func:`lip_table_from_full`) -- with ``--write`` into ``data/reduced_lip_table.toml``, the
table the reduced lip uses (``model.reduced_lip``) -- and prints checks of the reduced lip against
the ANCF lip on tilted and vacuum-loaded cases that the table was not built from.
"""

from __future__ import annotations

import math

# the vacuum levels of the pressure share: the table file's writer states them in its header
from cupmech.model.cup.table import TABLE_DP

__all__ = ["full_lip_response", "reduced_lip_response", "lip_table_from_full", "swing_from_full",
           "sealed_pull_volumes", "write_table"]

def _designs(model=None, cup=None, surface=None):
    from cupmech.design import load_cup, load_model_params, load_surface

    return cup or load_cup(), model or load_model_params(), surface or load_surface()


def _lip_tips(cup):
    """Undeformed centre-line tip positions [m] of both lip sides of a cup fixed at the origin
    (axis along -y, lip roots on y = 0), sides +1 then -1."""
    import numpy as np

    from cupmech.model.lip import lip_mount, lip_section

    length = lip_section(cup).length
    tips = []
    for side in (+1, -1):
        root, ang = lip_mount(cup, side)
        tips.append(np.asarray(root) + length * np.array([math.cos(ang), math.sin(ang)]))
    return tips


def _ground_lips(mbs, cup, model, surface, plane, lip_elements, sides=(+1, -1), **lip_kw):
    """The ANCF lip ``sides`` (both by default) of a cup fixed to the ground as in
    :func:`_lip_tips`, in active-set contact with ``plane`` (``lip_kw``: more arguments of
    :func:`cupmech.model.lip.add_ancf_lip`); returns their handles."""
    from exudyn.itemInterface import ObjectGround

    from cupmech.model.lip import add_ancf_lip, lip_mount

    og = mbs.AddObject(ObjectGround())
    hs = []
    for side in sides:
        root, ang = lip_mount(cup, side)
        hs.append(add_ancf_lip(mbs, body=og, root_local=root, angle_local=ang, cup=cup, model=model, surface=surface,
                               plane=plane, side=side, n_elements=lip_elements, active_set=True, **lip_kw))
    return hs


def _press_samples(mbs, ss, model, hs, depths_mm, speed):
    """Drive a pressing experiment (a surface moving at ``speed`` along its normal, first touch
    0.1 mm ahead) through ``depths_mm``; per lip of ``hs`` the median normal force [N] and seal
    gap [m] (>= 0) at each depth. Each value is the median of five samples 0.05 mm apart around
    the depth: the contact points of the discretised lip switch one by one, which makes a
    single sample jump."""
    import numpy as np

    forces = [[] for _ in hs]
    gaps = [[] for _ in hs]
    t0 = 0.0
    for d in depths_mm:
        fs = [[] for _ in hs]
        gs = [[] for _ in hs]
        for dd in (-0.1, -0.05, 0.0, 0.05, 0.1):
            t0 = _solve_span(mbs, ss, model, t0, (1e-3 * max(d + dd, 0.0) + 1e-4) / speed)
            for i, h in enumerate(hs):
                fs[i].append(float(h.normal_force(mbs)))
                gs[i].append(max(float(h.seal_gap(mbs)), 0.0))
        for i in range(len(hs)):
            forces[i].append(float(np.median(fs[i])))
            gaps[i].append(float(np.median(gs[i])))
    return forces, gaps


def _press_settings(mbs, hs, model, pressure=None):
    """Make the lips ``hs`` of a pressing experiment ready to run: the vacuum ``pressure(t)``
    [Pa] on them before each step (none if ``None``), their active contact sets updated after
    each Newton solve (as in the impact), the system assembled; returns the dynamic settings
    (the spans are set by :func:`_solve_span`)."""
    from cupmech.model import _exu

    if pressure is not None:
        def pre(mbs, t):
            dp = pressure(t)
            for h in hs:
                h.set_pressure_difference(mbs, dp)
            return True

        mbs.SetPreStepUserFunction(pre)
    mbs.SetPostNewtonUserFunction(lambda mbs, t: [float(sum(h.update_contact_set(mbs, t=t) for h in hs)), -1.0])
    mbs.Assemble()
    ss = _exu.dynamic_settings(model, end_time=0.01)
    ss.timeIntegration.discontinuous.iterationTolerance = 0.5
    return ss


def _solve_span(mbs, ss, model, t0: float, t1: float) -> float:
    """Integrate from ``t0`` to ``t1`` [s] at ``model.solver.step_size`` (nothing if ``t1 <= t0``);
    returns the time reached."""
    if t1 <= t0:
        return t0
    ti = ss.timeIntegration
    ti.startTime, ti.endTime = t0, t1
    ti.numberOfSteps = max(1, int(round((t1 - t0) / model.solver.step_size)))
    mbs.SolveDynamic(ss, updateInitialValues=True)
    return t1


def _plane_normal(tilt):
    """Unit normal of the surface tilted by ``tilt`` [rad] (pointing at the cup, which looks along -y)."""
    return (-math.sin(tilt), math.cos(tilt))


def full_lip_response(tilt_deg: float = 0.0, dp: float = 0.0, depths_mm=(0.5, 1.0, 2.0, 3.0, 4.0), *,
                      lip_elements: int | None = 4, speed: float = 0.02, model=None, cup=None, surface=None):
    """ANCF lips (:func:`cupmech.model.lip.add_ancf_lip`, active-set contact as in the impact)
    of a fixed cup pressed by the tilted surface; returns ``{"depth_mm", "N+", "N-", "gap+",
    "gap-"}`` (lists, N and m)."""
    import numpy as np

    from cupmech.model import _exu
    from cupmech.model.lip import lip_section
    from cupmech.model.lip_contact import Plane

    cup, model, surface = _designs(model, cup, surface)
    sec = lip_section(cup)
    n = _plane_normal(math.radians(tilt_deg))
    # plane through the first outer-face touch, 0.1 mm short of it
    lam = min(float(tp @ np.asarray(n)) for tp in _lip_tips(cup)) - 0.5 * sec.thickness - 1e-4
    plane = Plane(point=(lam * n[0], lam * n[1]), normal=n, velocity=(speed * n[0], speed * n[1]))
    sc, mbs = _exu.new_system()
    hs = _ground_lips(mbs, cup, model, surface, plane, lip_elements)
    ss = _press_settings(mbs, hs, model, (lambda t: dp) if dp else None)
    (fp, fm), (gp, gm) = _press_samples(mbs, ss, model, hs, depths_mm, speed)
    return {"depth_mm": list(depths_mm), "N+": fp, "N-": fm, "gap+": gp, "gap-": gm}


def _edge_lip(beta_deg: float, travel, pressure=None, lip_elements: int | None = 4, model=None, cup=None, surface=None):
    """One ANCF lip side (+1) of a fixed cup and a surface that its lip meets at the angle
    ``beta_deg`` (35 deg: the aligned cup; larger: the low edge of a tilted cup, smaller: the
    high one), moving along its own normal. ``travel``: a speed [m/s] -- the surface comes at it
    from 0.1 mm short of the first touch of the lip's rest face (a constant-velocity plane, no
    Python callback) -- or ``travel(t) -> (d, v)``, the surface's position past that first touch
    [m] and its speed. ``pressure(t)``: the chamber vacuum [Pa] on the lip (``None``: none).
    Returns ``(mbs, handles, settings, model)``, nothing solved yet."""
    import numpy as np

    from cupmech.model import _exu
    from cupmech.model.lip import lip_section
    from cupmech.model.lip_contact import Plane

    cup, model, surface = _designs(model, cup, surface)
    sec = lip_section(cup)
    # tilting the plane by tau steepens side +1 (the lowered edge) by tau
    n = np.asarray(_plane_normal(math.radians(beta_deg) - (0.5 * math.pi - cup.lip.cone_angle)))
    lam = float(_lip_tips(cup)[0] @ n) - 0.5 * sec.thickness         # the rest face touches here
    if callable(travel):
        def motion(t):
            d, v = travel(t)
            return (lam + d) * n, n, v * n

        plane = Plane(motion=motion)
    else:
        p0 = lam - 1e-4
        plane = Plane(point=(p0 * n[0], p0 * n[1]), normal=n, velocity=(travel * n[0], travel * n[1]))
    sc, mbs = _exu.new_system()
    hs = _ground_lips(mbs, cup, model, surface, plane, lip_elements, sides=(+1,))
    return mbs, hs, _press_settings(mbs, hs, model, pressure), model


def lips_only(c):
    """The reduced cup constants ``c`` with only the lips responding: the trigger and the holder
    rim and stop kept out of the way (the lip experiments here, :mod:`cupmech.validate.replay`)."""
    from dataclasses import replace

    return replace(c, recess=1.0, t_lip=-1.0, stop_depth=1.0)


def _reduced_lips(cup, model, surface, consts=None):
    """The reduced cup (:func:`cupmech.model.cup.evaluate_cup`) with only its lips responding
    (trigger and holder rim kept out of the way) for the quasi-static lip experiments: returns
    ``(constants, state, at)``; ``at(Cy, nx, ny, vy, dt)`` evaluates the cup with its mouth
    centre at height ``Cy`` [m] above the surface y = 0, its axis ``(nx, ny)``, moving at ``vy``
    [m/s] along y, over the step ``dt`` [s]."""
    from dataclasses import replace

    from cupmech.model.cup import CupState, cup_constants, evaluate_cup

    c0 = consts or cup_constants(cup, model)
    st = CupState(c0.rest_volume())
    c = replace(lips_only(c0), c_lip=0.0)        # quasi-static: no lip damping
    mu, rough = surface.contact.mu, surface.contact.roughness_gap
    kt, ct = model.contact.stiffness, model.contact.damping

    def at(Cy, nx, ny, vy, dt):
        evaluate_cup(c, st, 0.0, Cy, nx, ny, 0.0, Cy + 0.02, 0.0, vy, 0.0, mu, kt, ct, 0.0, rough, dt)

    return c, st, at


def reduced_lip_response(tilt_deg: float = 0.0, dp: float = 0.0, depths_mm=(0.5, 1.0, 2.0, 3.0, 4.0), *,
                         speed: float = 0.02, step: float = 2e-4, model=None, cup=None, surface=None,
                         consts=None):
    """The reduced cup (:func:`cupmech.model.cup.evaluate_cup`, lips only: trigger and rim are
    left out) under the same loading as :func:`full_lip_response`; same return value."""
    cup, model, surface = _designs(model, cup, surface)
    c, st, at = _reduced_lips(cup, model, surface, consts)
    # surface frame: the cup looks along (-sin tilt, -cos tilt) (the full model's plane tilted
    # by +tilt); mouth centre at height Cy
    nx, ny = _plane_normal(math.radians(tilt_deg))
    ny = -ny
    uy = nx
    first = c.R_tip * abs(uy) + c.tip_offset      # Cy at which the lower face touches
    st.dp = dp
    out = {"depth_mm": list(depths_mm), "N+": [], "N-": [], "gap+": [], "gap-": []}
    d = -1e-4
    for dm in depths_mm:
        target = 1e-3 * dm
        while d < target - 1e-12:
            d = min(d + speed * step, target)
            at(first - d, nx, ny, -speed, step)
        out["N+"].append(st.fn_edge[0])
        out["N-"].append(st.fn_edge[1])
        out["gap+"].append(max(st.gap_edge[0], 0.0) if not st.edge_in[0] else 0.0)
        out["gap-"].append(max(st.gap_edge[1], 0.0) if not st.edge_in[1] else 0.0)
    return out


#: depths [mm] of the tabulated characteristic and the vacuum levels [Pa] of its pressure share
TABLE_DEPTHS_MM = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5)
#: (tilt [deg], dp [Pa]) cases reported beside the table (checks, not fitted)
CHECK_CASES = ((10.0, 0.0), (20.0, 0.0), (0.0, 30e3))


def _reduced_edge_pose(beta_deg: float, model=None):
    """The reduced cup (lips only) tilted so that the lip of its edge 0 meets the surface at
    ``beta_deg`` (35: aligned): ``(constants, state, ev)`` with ``ev(h, vh, dt)`` evaluating
    it with edge 0's rest face at the height ``h`` [m] above the surface, moving at ``vh``."""
    from cupmech.model.cup import evaluate_cup

    cup, model, surface = _designs(model)
    c, st, _ = _reduced_lips(cup, model, surface)
    th = math.radians(35.0 - beta_deg)          # tilting by +th raises edge 0 and flattens its lip's angle
    nx, ny = math.sin(th), -math.cos(th)
    mu, rough = surface.contact.mu, surface.contact.roughness_gap
    kt, ct = model.contact.stiffness, model.contact.damping
    off = c.tip_offset - c.R_tip * math.sin(th)

    def ev(h, vh, dt):
        evaluate_cup(c, st, 0.0, h + off, nx, ny, 0.0, h + off + 0.02, 0.0, vh, 0.0, mu, kt, ct, 0.0, rough, dt)

    return c, st, ev


def reduced_edge_cycle(beta_deg: float, dp: float, dmax_mm: float, depths_mm, *, speed: float = 0.02,
                       step: float = 2e-4, model=None):
    """The reduced counterpart of :func:`_edge_cycle`: edge 0 of the reduced lip (its lip at
    ``beta_deg`` to the surface, the vacuum ``dp`` on from the start) pressed at ``speed`` to
    ``dmax_mm`` and released; its normal force [N] at each of ``depths_mm`` on the way in and
    out."""
    c, st, ev = _reduced_edge_pose(beta_deg, model)
    st.dp = dp
    ds = sorted(float(x) for x in depths_mm if x <= dmax_mm + 1e-9)
    load, unload, h = {}, {}, 1e-4
    for d in ds:
        while -h < 1e-3 * d - 1e-12:
            h = max(h - speed * step, -1e-3 * d)
            ev(h, -speed, step)
        load[d] = st.fn_edge[0]
    while -h < 1e-3 * dmax_mm - 1e-12:
        h = max(h - speed * step, -1e-3 * dmax_mm)
        ev(h, -speed, step)
    for d in reversed(ds):
        while -h > 1e-3 * d + 1e-12:
            h = min(h + speed * step, -1e-3 * d)
            ev(h, speed, step)
        unload[d] = st.fn_edge[0]
    return [load[d] for d in ds], [unload[d] for d in ds]


#: lip angles [deg] of the seal-first pressure-length table (:func:`seal_first_pressure_length`;
#: at 75 deg the lip folds under the vacuum and the solver stops short of the higher levels)
SEAL_FIRST_ANGLES_DEG = (5.0, 15.0, 25.0, 35.0, 45.0, 55.0, 65.0)


def _seal_first_share(beta_deg: float, depth_mm: float, dps=TABLE_DP, *, lip_elements: int = 4, speed: float = 0.02,
                      ramp: float = 0.02, model=None, cup=None, surface=None):
    """One ANCF lip side pressed without vacuum by a surface its lip meets at ``beta_deg`` to
    ``depth_mm``, then the vacuum ramped through ``dps`` (``ramp`` s per 60 kPa): the edge's
    normal force [N] before the vacuum and at each level (``nan`` from a level the solver did
    not reach)."""
    t_press = (1e-3 * depth_mm + 1e-4) / speed
    t_vac = t_press + 0.005
    dp_max = max(dps)
    t_ramp = ramp * dp_max / 60e3

    def travel(t):
        if t < t_press:
            return speed * t - 1e-4, speed
        return speed * t_press - 1e-4, 0.0

    mbs, hs, ss, model = _edge_lip(beta_deg, travel, lambda t: dp_max * min(max(t - t_vac, 0.0) / t_ramp, 1.0),
                                   lip_elements, model, cup, surface)
    t = _solve_span(mbs, ss, model, 0.0, t_vac)
    f0, out = float(hs[0].normal_force(mbs)), []
    for dp in dps:
        try:
            t = _solve_span(mbs, ss, model, t, t_vac + t_ramp * dp / dp_max)
        except Exception:       # the lip folds under the vacuum: no value from here on
            out += [math.nan] * (len(dps) - len(out))
            break
        out.append(float(hs[0].normal_force(mbs)))
    return f0, out


def seal_first_pressure_length(lip_elements: int = 4, depths_mm=TABLE_DEPTHS_MM, dps=TABLE_DP,
                               angles_deg=SEAL_FIRST_ANGLES_DEG, *, model=None, cup=None, surface=None) -> list:
    """Pressure length [m] of a lip edge sealed first and then put under the vacuum -- the order
    of a perch -- by the angle at which its lip meets the surface: per angle (rows) and depth
    (columns) the least-squares ``l`` with which the edge carries ``dp w l`` more than before the
    vacuum, over ``dps`` (levels the solver did not reach left out; depth 0 extrapolates the
    first two depths). The aligned cup's ``pressure_length_m`` is measured the other way round
    (the vacuum on while the surface presses) and is 20-25 % longer at 1-3 mm."""
    from cupmech.model.lip import lip_section

    cup, model, surface = _designs(model, cup, surface)
    w = lip_section(cup).width
    d = [float(x) for x in depths_mm if x > 0.0]
    rows = []
    for b in angles_deg:
        ell = []
        for dd in d:
            f0, fs = _seal_first_share(b, dd, dps, lip_elements=lip_elements, model=model, cup=cup, surface=surface)
            num = sum(dp * w * (f - f0) for dp, f in zip(dps, fs) if f == f)
            den = sum((dp * w) ** 2 for dp, f in zip(dps, fs) if f == f)
            ell.append(max(num / den, 0.0) if den > 0.0 else (ell[-1] if ell else 0.0))
        l0 = max(ell[0] - (ell[1] - ell[0]) * d[0] / (d[1] - d[0]), 0.0)
        rows.append([l0] + ell)
    return rows


def lip_table_from_full(lip_elements: int = 4, depths_mm=TABLE_DEPTHS_MM, dps=TABLE_DP):
    """The reduced lip's edge law from the ANCF lip of an aligned cup: the static edge force
    without vacuum ``force_N(depth)`` and the pressure length ``l(depth)`` [m] with which the
    edge carries ``dp w l`` of the vacuum (least squares over ``dps``: ``sum(dp w (N_dp - N_0)) /
    sum((dp w)^2)``; ``w`` the section width)."""
    from cupmech.model.lip import lip_section

    cup, _, _ = _designs()
    w = lip_section(cup).width
    d = [x for x in depths_mm if x > 0.0]
    f0 = full_lip_response(0.0, 0.0, d, lip_elements=lip_elements)
    n0 = [0.5 * (a + b) for a, b in zip(f0["N+"], f0["N-"])]
    num = [0.0] * len(d)
    den = 0.0
    fulls = {}
    for dp in dps:
        f = full_lip_response(0.0, dp, d, lip_elements=lip_elements)
        fulls[dp] = f
        for i in range(len(d)):
            num[i] += dp * w * (0.5 * (f["N+"][i] + f["N-"][i]) - n0[i])
        den += (dp * w) ** 2
    ell = [max(x / den, 0.0) for x in num]
    # depth 0: the force vanishes, the pressure length extrapolates the first two points
    l0 = max(ell[0] - (ell[1] - ell[0]) * d[0] / (d[1] - d[0]), 0.0)
    rdp, reach = free_reach_from_full(lip_elements)
    sw = swing_from_full(lip_elements)
    sf = seal_first_pressure_length(lip_elements, [0.0] + d, dps)
    return {"seal_first_angle_rad": [math.radians(b) for b in SEAL_FIRST_ANGLES_DEG], "seal_first_pressure_length_m": sf,
            "swing": sw, "depth_m": [0.0] + [1e-3 * x for x in d], "force_N": [0.0] + n0, "pressure_length_m": [l0] + ell,
            "reach_dp_Pa": rdp, "reach_m": reach,
            "width_m": w, "lip_elements": lip_elements, "full": {"0": f0, **{f"{k:g}": v for k, v in fulls.items()}}}


#: vacuum levels [Pa] of the free-reach table
REACH_DP = (0.0, 5e3, 10e3, 20e3, 30e3, 40e3, 50e3, 60e3)


def free_reach_from_full(lip_elements: int = 4, dps=REACH_DP, ramp: float = 0.03, *, model=None, cup=None, surface=None):
    """Axial reach [m] of a free (unsupported) ANCF lip edge under the vacuum ``dp``: the
    pressure ramps up quasi-statically (over ``ramp`` s per 60 kPa) on a fixed cup with no
    surface in reach; the edge's displacement along the cup axis at each level."""
    from cupmech.model import _exu
    from cupmech.model.lip_contact import Plane

    cup, model, surface = _designs(model, cup, surface)
    sc, mbs = _exu.new_system()
    hs = _ground_lips(mbs, cup, model, surface, Plane(point=(0.0, -0.05), normal=(0.0, 1.0)), lip_elements)
    dp_max = max(dps)
    t_end = ramp * dp_max / 60e3
    state = {"dp": 0.0}

    def pre(mbs, t):
        state["dp"] = dp_max * min(t / t_end, 1.0)
        for h in hs:
            h.set_pressure_difference(mbs, state["dp"])
        return True

    mbs.SetPreStepUserFunction(pre)
    mbs.Assemble()
    tip0 = hs[0].tip_position(mbs)
    ss = _exu.dynamic_settings(model, end_time=t_end)
    t0, out = 0.0, []
    for dp in dps:
        t0 = _solve_span(mbs, ss, model, t0, t_end * dp / dp_max)
        # the cup looks along -y: reach = how far the edge moved along -y
        out.append(max(float(tip0[1] - hs[0].tip_position(mbs)[1]), 0.0))
    return list(dps), out


def _sealed_lips(depth_mm: float, dp: float, *, speed: float, ramp: float, lip_elements: int, pull: bool = False,
                 rock: float = 0.0, model=None):
    """The ANCF lips of a fixed, aligned cup sealed as in a perch: a flat surface presses them
    at ``speed`` to ``depth_mm`` without vacuum (the edges seal and stick where they land) and
    stops; from ``t_hold`` (5 ms later) the vacuum on the lips ramps to ``dp`` [Pa] over
    ``ramp`` s; from ``t_pull`` (5 ms after the ramp) on, with ``pull`` the surface recedes at
    ``speed``, with ``rock`` [rad/s] it turns at that rate about its point on the cup axis.
    Returns ``(mbs, handles, settings, model, t_hold, t_pull)`` (nothing solved yet; ``t_pull``
    is ``inf`` without ``pull`` or ``rock``)."""
    import numpy as np

    from cupmech.model import _exu
    from cupmech.model.lip import lip_section
    from cupmech.model.lip_contact import Plane

    cup, model, surface = _designs(model)
    lam = min(float(tp[1]) for tp in _lip_tips(cup)) - 0.5 * lip_section(cup).thickness - 1e-4
    t_press = (1e-3 * depth_mm + 1e-4) / speed
    t_hold = t_press + 0.005
    t_pull = t_hold + ramp + 0.005 if (pull or rock) else math.inf
    y0 = lam + speed * t_press

    def motion(t):
        if t < t_press:
            return np.array([0.0, lam + speed * t]), np.array([0.0, speed])
        if t < t_pull:
            return np.array([0.0, y0]), np.array([0.0, 0.0])
        if rock:
            th = rock * (t - t_pull)
            return np.array([0.0, y0]), np.array([-math.sin(th), math.cos(th)]), np.array([0.0, 0.0])
        return np.array([0.0, lam + speed * (t_press - (t - t_pull))]), np.array([0.0, -speed])

    sc, mbs = _exu.new_system()
    hs = _ground_lips(mbs, cup, model, surface, Plane(motion=motion), lip_elements)
    ss = _press_settings(mbs, hs, model, lambda t: dp * min(max(t - t_hold, 0.0) / ramp, 1.0))
    return mbs, hs, ss, model, t_hold, t_pull


def _sealed_reduced_lips(depth_mm: float, dp: float, *, speed: float, ramp: float, step: float, model=None):
    """The reduced counterpart of :func:`_sealed_lips` (lips only, :func:`_reduced_lips`): the
    aligned cup pressed at ``speed`` to ``depth_mm``, then the vacuum ramped to ``dp`` over
    ``ramp``, in steps of ``step`` s. Returns ``(constants, state, at, d, model, surface)`` with
    ``d`` [m] the compression reached (the mouth centre stands at ``tip_offset - d``)."""
    cup, model, surface = _designs(model)
    c, st, at = _reduced_lips(cup, model, surface)
    d = -1e-4
    while d < 1e-3 * depth_mm:
        d += speed * step
        at(c.tip_offset - d, 0.0, -1.0, -speed, step)
    n_ramp = max(1, int(round(ramp / step)))
    for k in range(1, n_ramp + 1):
        st.dp = dp * k / n_ramp
        at(c.tip_offset - d, 0.0, -1.0, 0.0, step)
    return c, st, at, d, model, surface


#: holder lifts [mm] of :func:`sealed_pull_volumes` (surface past the first touch of the rest
#: face; negative: pressed)
PULL_LIFTS_MM = (0.0, 0.5, 1.0, 1.5, 2.0)


def sealed_pull_volumes(dp: float, lifts_mm=PULL_LIFTS_MM, *, fidelity: str = "full", depth_mm: float = 1.0,
                        speed: float = 0.02, ramp: float = 0.03, lip_elements: int = 4, step: float = 2e-4,
                        model=None) -> list:
    """Chamber volume [m^3] of a sealed, vacuum-held aligned cup pulled off the surface.

    The lips of a fixed cup are pressed by a flat surface at ``speed`` to ``depth_mm`` without
    vacuum, the vacuum ``dp`` [Pa] ramps up over ``ramp`` s (the order of a perch), and the
    surface then recedes at ``speed``; at each holder lift of ``lifts_mm`` (the surface past the
    rest face's first touch) the chamber volume of both lips, ``nan`` once an edge has let go.
    ``fidelity``: ``"full"`` the ANCF lips (:meth:`cupmech.model.lip.LipHandle.chamber_volume`),
    ``"reduced"`` the pseudo-rigid lip (:func:`cupmech.model.cup.evaluate_cup`, its chamber as
    ``model.reduced_lip.chamber_volume`` defines it; trigger and rim kept out of the way).
    A pulled sealed cup makes its own vacuum from this growth (the passive suction that keeps a
    cup whose trigger is shut on the surface). ``model``: model parameters of the reduced lip
    (default the design file's)."""
    out = [math.nan] * len(lifts_mm)
    if fidelity == "full":
        mbs, hs, ss, model, _, t_pull = _sealed_lips(depth_mm, dp, speed=speed, ramp=ramp,
                                                      lip_elements=lip_elements, pull=True)
        t = _solve_span(mbs, ss, model, 0.0, t_pull)
        for i, lift in enumerate(lifts_mm):
            t = _solve_span(mbs, ss, model, t, t_pull + (1e-3 * (depth_mm + lift)) / speed)
            if max(float(h.seal_gap(mbs)) for h in hs) > 1e-5:
                break
            out[i] = sum(float(h.chamber_volume(mbs)) for h in hs)
        return out
    if fidelity != "reduced":
        raise ValueError(f"sealed_pull_volumes: fidelity must be 'full' or 'reduced', got {fidelity!r}")
    c, st, at, d, _, _ = _sealed_reduced_lips(depth_mm, dp, speed=speed, ramp=ramp, step=step, model=model)
    first = c.tip_offset
    for i, lift in enumerate(lifts_mm):
        while -d < 1e-3 * lift - 1e-12:
            d -= speed * step
            at(first - d, 0.0, -1.0, speed, step)
        if not (st.edge_in[0] and st.edge_in[1]):
            break
        out[i] = st.volume
    return out


#: tilts [deg] of the rocking experiment (:func:`sealed_rock_moments`)
ROCK_TILTS_DEG = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)


def sealed_rock_moments(dp: float, tilts_deg=ROCK_TILTS_DEG, *, fidelity: str = "full", depth_mm: float = 1.0,
                        speed: float = 0.02, ramp: float = 0.03, omega: float = 1.0, lip_elements: int = 4,
                        step: float = 2e-4, model=None) -> dict:
    """A sealed, vacuum-held aligned cup rocked on the surface: the restoring moment of its lips.

    The lips of a fixed cup are pressed by a flat surface at ``speed`` to ``depth_mm`` without
    vacuum, the vacuum ``dp`` [Pa] ramps up over ``ramp`` s, and then the cup turns relative to
    the surface at ``omega`` [rad/s] about the surface point on its axis (the holder stays at its
    height; trigger and holder rim are kept out of the way). At each tilt of ``tilts_deg``:
    the moment [N m] of the surface's contact forces on the lips about that point (its
    magnitude; the sign convention differs between the fidelities), both edges' normal forces
    [N] and whether both are still sealed; the run stops at the first tilt with an edge open.
    ``fidelity``: ``"full"`` the ANCF lips (the surface turns), ``"reduced"`` the pseudo-rigid
    lip of :func:`cupmech.model.cup.evaluate_cup` (the cup turns); ``model``: model parameters
    (default the design file's). Returns ``{"tilt_deg", "moment_Nm", "N", "sealed"}`` (lists)."""
    import numpy as np

    out = {"tilt_deg": [], "moment_Nm": [], "N": [], "sealed": []}
    if fidelity == "full":
        mbs, hs, ss, model, _, t_rock = _sealed_lips(depth_mm, dp, speed=speed, ramp=ramp,
                                                      lip_elements=lip_elements, rock=omega, model=model)
        t = _solve_span(mbs, ss, model, 0.0, t_rock)
        y0 = float(hs[0].plane.state(mbs, t_rock)[0][1])     # the pivot: the plane's point on the axis
        for tl in tilts_deg:
            t = _solve_span(mbs, ss, model, t, t_rock + math.radians(tl) / omega)
            m = 0.0
            for h in hs:
                f, _ = h._forces(mbs)
                x, _ = h._points(mbs)
                m += float(np.sum(x[:, 0] * f[:, 1] - (x[:, 1] - y0) * f[:, 0]))
            sealed = max(float(h.seal_gap(mbs)) for h in hs) <= 1e-5
            out["tilt_deg"].append(tl)
            out["moment_Nm"].append(abs(m))
            out["N"].append([float(h.normal_force(mbs)) for h in hs])
            out["sealed"].append(sealed)
            if not sealed:
                break
        return out
    if fidelity != "reduced":
        raise ValueError(f"sealed_rock_moments: fidelity must be 'full' or 'reduced', got {fidelity!r}")
    from cupmech.model.cup import evaluate_cup

    c, st, _, d, model, surface = _sealed_reduced_lips(depth_mm, dp, speed=speed, ramp=ramp, step=step, model=model)
    mu, rough = surface.contact.mu, surface.contact.roughness_gap
    kt, ct = model.contact.stiffness, model.contact.damping
    hc = c.tip_offset - d      # mouth centre height over the pivot (the surface point on the axis)
    th, m = 0.0, 0.0
    for tl in tilts_deg:
        while th < math.radians(tl) - 1e-12:
            th = min(th + omega * step, math.radians(tl))
            sn, cs = math.sin(th), math.cos(th)
            cx, cy = -hc * sn, hc * cs
            bx, by = cx - 0.02 * sn, cy + 0.02 * cs          # a body point on the axis, behind the mouth
            fx, fy, mb, _ = evaluate_cup(c, st, cx, cy, sn, -cs, bx, by, -omega * by, omega * bx, omega,
                                         mu, kt, ct, 0.0, rough, step)
            m = mb + bx * fy - by * fx
        sealed = bool(st.edge_in[0] and st.edge_in[1])
        out["tilt_deg"].append(tl)
        out["moment_Nm"].append(abs(m))
        out["N"].append([float(x) for x in st.fn_edge])
        out["sealed"].append(sealed)
        if not sealed:
            break
    return out


#: acceleration [m/s^2] of the swing experiments (a 150 g deceleration; the lip answers linearly)
SWING_ACCEL = 1000.0


def _damped_fit(t, x):
    """Least-squares fit of ``x(t)`` (rows: samples, columns: components) to one damped mode,
    ``x_c = xs_c + exp(-sigma t) (a_c cos(wd t) + b_c sin(wd t))``, all components sharing
    ``(sigma, wd)`` (variable projection: the linear coefficients are solved for each trial).
    Returns ``(sigma [1/s], wd [rad/s], xs (components,), rms residual)``."""
    import numpy as np
    from scipy.optimize import least_squares

    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)

    def basis(p):
        sig, wd = p
        e = np.exp(-sig * t)
        return np.column_stack([np.ones_like(t), e * np.cos(wd * t), e * np.sin(wd * t)])

    def resid(p):
        A = basis(p)
        coef, *_ = np.linalg.lstsq(A, x, rcond=None)
        return (A @ coef - x).ravel()

    # start: the period from the zero crossings of the dominant component about its mean
    k = int(np.argmax(np.ptp(x, axis=0)))
    y = x[:, k] - x[len(t) // 2:, k].mean()
    zc = t[np.where(np.diff(np.sign(y)) != 0)[0]]
    wd0 = math.pi / np.mean(np.diff(zc)) if len(zc) > 2 else 2000.0
    sol = least_squares(resid, x0=[0.03 * wd0, wd0], bounds=([0.0, 0.2 * wd0], [wd0, 5.0 * wd0]))
    A = basis(sol.x)
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    return float(sol.x[0]), float(sol.x[1]), coef[0], float(np.sqrt(np.mean(sol.fun ** 2)))


def swing_from_full(lip_elements: int = 4, accel: float = SWING_ACCEL, duration: float = 0.04, step: float = 1e-5,
                    foundation: bool = True, *, model=None, cup=None, surface=None):
    """The free ANCF lip's inertial swing, for the reduced lip's swing mode (``model.reduced_lip
    .swing``): one lip side clamped to a fixed holder (no surface in reach) under a uniform
    acceleration load ``accel`` [m/s^2] applied as a step at t = 0, once along the cup axis ``n``
    (towards the mouth) and once along the side's radial direction ``u_s``; the tip's
    displacement in the side frame ``(u_s, n)`` is fitted to one damped mode
    (:func:`_damped_fit`).

    Returns ``{"omega_rad_s", "zeta", "compliance_s2", "fit_rms_m", "lip_elements"}``:
    ``compliance_s2[i][j]`` [s^2] is the static tip displacement along ``(u_s, n)[i]`` per unit
    acceleration load along ``(u_s, n)[j]``; ``omega``, ``zeta`` of the axial experiment (the
    load of an impact's deceleration). ``foundation=False`` leaves out the lip's hoop springs
    (a plain cantilever, for the beam-theory test)."""
    import numpy as np

    from cupmech.model import _exu
    from cupmech.model.lip_contact import Plane

    cup, model, surface = _designs(model, cup, surface)
    # lipfit's frame: cup axis along -y, side +1 radial along +x
    frames = {"u": (1.0, 0.0), "n": (0.0, -1.0)}
    cols, fits = {}, {}
    for name, (gx, gy) in frames.items():
        sc, mbs = _exu.new_system()
        h, = _ground_lips(mbs, cup, model, surface, Plane(point=(0.0, -0.05), normal=(0.0, 1.0)), lip_elements,
                          sides=(+1,), gravity=(accel * gx, accel * gy), foundation=foundation)
        mbs.SetPostNewtonUserFunction(lambda mbs, t: [float(h.update_contact_set(mbs, t=t)), -1.0])
        mbs.Assemble()
        tip0 = np.asarray(h.tip_position(mbs), dtype=float)[:2]
        rec = []

        def pre(mbs, t):
            rec.append((t, *np.asarray(h.tip_position(mbs), dtype=float)[:2]))
            return True

        mbs.SetPreStepUserFunction(pre)
        ss = _exu.dynamic_settings(model, step_size=step, end_time=duration, adaptive_step=False)
        mbs.SolveDynamic(ss)
        a = np.array(rec)
        d = a[:, 1:3] - tip0
        disp = np.column_stack([d[:, 0], -d[:, 1]])          # (u_s, n) = (x, -y)
        fits[name] = _damped_fit(a[:, 0], disp)
        cols[name] = fits[name][2] / accel
    sig, wd, _, _ = fits["n"]
    w = math.hypot(sig, wd)
    C = [[float(cols["u"][0]), float(cols["n"][0])], [float(cols["u"][1]), float(cols["n"][1])]]
    return {"omega_rad_s": w, "zeta": sig / w, "compliance_s2": C,
            "fit_rms_m": max(fits["n"][3], fits["u"][3]), "omega_lateral_rad_s": math.hypot(*fits["u"][:2]),
            "lip_elements": lip_elements, "accel_m_s2": accel}


def write_table(tab: dict, path) -> None:
    """Write the fitted table ``tab`` (``data/reduced_lip_table.toml``: SI arrays with their
    source) through :class:`cupmech.model.cup.table.LipTable`."""
    from cupmech.model.cup.table import LipTable

    LipTable.from_fit(tab).write(path)


def main(argv=None):
    import argparse
    import json
    from pathlib import Path

    from cupmech.design import data_dir

    ap = argparse.ArgumentParser(prog="python -m cupmech.model.lipfit",
                                 description="Tabulate the ANCF lip's edge law for the reduced lip and compare both.")
    ap.add_argument("--lip-elements", type=int, default=4)
    ap.add_argument("--write", action="store_true", help="write the table into data/ (name: --table)")
    ap.add_argument("--table", default="reduced_lip_table.toml",
                    help="file name in data/ that --write writes (model.reduced_lip.table selects it)")
    ap.add_argument("--out", default=None, help="write the comparison (JSON) here")
    a = ap.parse_args(argv)
    tab = lip_table_from_full(a.lip_elements)
    if a.write:
        write_table(tab, data_dir() / a.table)
    print("depth [mm]  force [N]  pressure length [mm]")
    for d, n, ell in zip(tab["depth_m"], tab["force_N"], tab["pressure_length_m"]):
        print(f"  {1e3 * d:5.2f}  {n:7.3f}  {1e3 * ell:6.2f}")
    checks = []
    depths = (0.25, 0.5, 1.0, 2.0, 3.0, 4.0)
    for tilt, dp in CHECK_CASES:
        fr = full_lip_response(tilt, dp, depths, lip_elements=a.lip_elements)
        rr = reduced_lip_response(tilt, dp, depths)
        checks.append({"tilt_deg": tilt, "dp_Pa": dp, "full": fr, "reduced": rr})
        print(f"check: tilt {tilt:g} deg, dp {dp:g} Pa (reduced / full)")
        for i, d in enumerate(depths):
            print(f"  {d:5.2f} mm  N+ {rr['N+'][i]:7.3f} / {fr['N+'][i]:7.3f}   N- {rr['N-'][i]:7.3f} / {fr['N-'][i]:7.3f}")
    if a.out:
        Path(a.out).write_text(json.dumps({"table": tab, "checks": checks}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
