"""One SS-Cup pressed onto a surface: ANCF lips, trigger lever and pneumatics coupled in Exudyn."""

from __future__ import annotations

import math

import numpy as np

from cupmech.errors import CupmechInputError
from cupmech.model.pneumatics.network import PneumaticNetwork

__all__ = ["simulate_cup_press"]


def simulate_cup_press(push: float = 1.5, t_end: float = 0.1, *, cup=None, model=None, surface=None,
                       pneumatics=None, n_elements: int | None = None, stop_offset: float = 0.5e-3,
                       stop_stiffness_factor: float = 10.0) -> dict:
    """One SS-Cup pushed onto a fixed surface: ANCF lips + trigger lever + pneumatics, coupled.

    The paper's working principle (Sec. II-A, Fig. 4) as a stand-alone Exudyn experiment and the
    reference use of :meth:`PneumaticNetwork.step` from a pre-step function. A holder (0.1 kg,
    sliding along the cup axis, which is the surface normal) carries both lip sides
    (:func:`~cupmech.model.lip.add_ancf_lip`) and the trigger lever
    (:func:`~cupmech.model.lever.add_trigger_lever`, rim ``trigger.recess`` behind the lip
    edges, in contact with the surface). Its end face, ``stop_offset`` behind the trigger rim,
    is a penalty stop on the surface (``stop_stiffness_factor`` x the contact stiffness; the
    paper gives neither). A constant ``push`` [N] presses the holder on. Each step the
    pre-step function reads the chamber volume and its rate and the seal gaps from the lips, the
    trigger gap from the lever, advances the pneumatics by one implicit step with the leak area
    ``pi R max(seal_gap, 0)`` per side (half the mouth perimeter times the gap), and applies the
    suction ``dp = p_a - p_chamber`` to the lips (follower pressure) and ``dp (pi R^2 - lip
    projected areas)`` to the holder: seal -> trigger open -> vacuum -> more compression
    emerges from the state. The line starts at the pump's shut-off vacuum (pump running).

    Returns
    -------
    dict
        Arrays over the steps: ``t`` [s], ``chamber_gauge`` [Pa], ``line_gauge`` [Pa], ``gap``
        [m] (trigger), ``rim_force`` [N], ``seal_gap`` [m] (larger of the two sides),
        ``volume`` [m^3], ``leak_area`` [m^2]; scalar ``wall_time_s``.
    """
    import time

    from exudyn.itemInterface import (
        LoadForceVector, MarkerBodyPosition, MarkerNodeCoordinate, NodePointGround, NodeRigidBody2D,
        ObjectConnectorCoordinate, ObjectRigidBody2D,
    )

    from cupmech.design import load_cup, load_model_params, load_pneumatics, load_surface
    from cupmech.model import _exu
    from cupmech.model.lever import add_trigger_lever, lever_geometry
    from cupmech.model.lip import add_ancf_lip, lip_mount, lip_section
    from cupmech.model.lip_contact import Plane, add_plane_contact

    if not (math.isfinite(push) and push >= 0 and t_end > 0):
        raise CupmechInputError("simulate_cup_press: push >= 0 N and t_end > 0 s required")
    cup = cup or load_cup()
    model = model or load_model_params()
    surface = surface or load_surface()
    pneumatics = pneumatics or load_pneumatics()
    sec = lip_section(cup)
    g = lever_geometry(cup, model)

    sc, mbs = _exu.new_system()
    edge = sec.length * math.cos(sec.cone_angle) + 0.5 * sec.thickness   # lip outer face below the root
    nb = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0.0, edge + 1e-4, 0.0]))
    ob = mbs.AddObject(ObjectRigidBody2D(nodeNumber=nb, mass=0.1, inertia=1e-5))
    ng = mbs.AddNode(NodePointGround())
    mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ng, coordinate=0))
    for c in (0, 2):                                   # slide along y only
        mc = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nb, coordinate=c))
        mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[mg, mc]))
    plane = Plane(point=(0.0, 0.0), normal=(0.0, 1.0))
    lips = []
    for side in (+1, -1):
        root, ang = lip_mount(cup, side)
        lips.append(add_ancf_lip(mbs, body=ob, root_local=root, angle_local=ang, cup=cup, model=model,
                                 surface=surface, plane=plane, side=side, n_elements=n_elements))
    th0 = g.closed_equilibrium()
    rim_level = edge - cup.trigger.recess
    lever = add_trigger_lever(mbs, body=ob, cup=cup, model=model, plane=plane, surface=surface,
                              fulcrum_axial=rim_level + (g.R - g.r) * math.sin(th0))
    for sgn in (+1, -1):
        mk = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ob, localPosition=[sgn * g.r_h, -(rim_level - stop_offset), 0.0]))
        add_plane_contact(mbs, mk, plane, stiffness=stop_stiffness_factor * model.contact.stiffness,
                          damping=model.contact.damping, mu=surface.contact.mu,
                          v_reg=model.contact.friction_regularisation)
    mh = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ob, localPosition=[0.0, 0.0, 0.0]))
    load = mbs.AddLoad(LoadForceVector(markerNumber=mh, loadVector=[0.0, -push, 0.0]))
    mbs.Assemble()

    net = PneumaticNetwork(pneumatics, 1, sum(lp.chamber_volume(mbs) for lp in lips), cup=cup)
    net.settle_line()
    h = model.solver.step_size
    R = cup.radius
    rec = []

    def prestep(mbs, t):
        st = [lp.chamber_state(mbs) for lp in lips]
        vol = st[0][0] + st[1][0]
        leak = math.pi * R * (max(st[0][2], 0.0) + max(st[1][2], 0.0))
        gap = lever.gap(mbs)
        net.step(h, max(vol, 1e-12), st[0][1] + st[1][1], gap, leak)
        dp = -float(net.chamber_gauge()[0])
        for lp in lips:
            lp.set_pressure_difference(mbs, dp)
        a_holder = math.pi * R**2 - st[0][3] - st[1][3]
        mbs.SetLoadParameter(load, "loadVector", [0.0, -push - dp * a_holder, 0.0])
        rec.append((t, -dp, net.line_gauge(), gap, lever.normal_force(mbs), max(st[0][2], st[1][2]), vol, leak))
        return True

    mbs.SetPreStepUserFunction(prestep)
    t0 = time.perf_counter()
    mbs.SolveDynamic(_exu.dynamic_settings(model, end_time=t_end))
    wall = time.perf_counter() - t0
    a = np.array(rec)
    keys = ("t", "chamber_gauge", "line_gauge", "gap", "rim_force", "seal_gap", "volume", "leak_area")
    out = {k: a[:, i] for i, k in enumerate(keys)}
    out["wall_time_s"] = wall
    return out
