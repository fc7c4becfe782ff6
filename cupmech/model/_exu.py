"""Small shared Exudyn helpers of the model builders (private module).

Everything here imports Exudyn lazily, so that ``import cupmech`` stays light.

Conventions shared by :mod:`cupmech.model.lip`, :mod:`cupmech.model.lever` and the assembly:

* planar models live in the Exudyn x-y plane; rigid bodies are ``ObjectRigidBody2D`` on a
  ``NodeRigidBody2D`` (coordinates ``[x, y, theta]``, theta counter-clockwise) or the ground;
* "body coordinates" of a point are its coordinates in the rigid body's reference frame;
* every symbolic user function must outlive the system that uses it; :func:`keep_alive` stores
  it in ``mbs.variables["cupmech_keepalive"]`` so that a caller that drops a handle cannot
  leave a dangling expression tree behind.
"""

from __future__ import annotations

import math

import numpy as np

from cupmech.errors import CupmechInputError

__all__ = [
    "exudyn", "new_system", "dynamic_settings", "static_settings", "rot2", "perp", "unit2",
    "body_node", "body_frame", "keep_alive", "rigid_marker", "body_point_global",
    "snapshot_state", "restore_state", "set_node_initial_values", "add_generalized_forces",
]


def exudyn():
    """Import and return the ``exudyn`` module (lazy; clear error if it is missing)."""
    try:
        import exudyn as exu  # noqa: PLC0415
    except ImportError as exc:  # pragma: no cover - environment problem
        raise ImportError("cupmech.model needs Exudyn: pip install exudyn") from exc
    return exu


def new_system():
    """Return ``(SC, mbs)``: a fresh Exudyn ``SystemContainer`` and its main system."""
    exu = exudyn()
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    return sc, mbs


def _base_settings():
    exu = exudyn()
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.timeIntegration.verboseMode = 0
    ss.staticSolver.verboseMode = 0
    if hasattr(ss, "show"):
        ss.show.computationTime = False
        ss.show.statistics = False
    else:  # pragma: no cover - older Exudyn
        ss.displayComputationTime = False
        ss.displayStatistics = False
    return ss


def dynamic_settings(model=None, *, step_size: float | None = None, end_time: float | None = None,
                     spectral_radius: float | None = None, modified_newton: bool = True,
                     newton_relative_tolerance: float = 1e-5, newton_absolute_tolerance: float = 1e-7,
                     sparse: bool = False, adaptive_step: bool = True):
    """Generalized-alpha settings from ``model.solver`` (``ModelParams``), overridable.

    Parameters
    ----------
    model : ModelParams, optional
        Source of ``solver.step_size`` [s], ``solver.end_time`` [s], ``solver.spectral_radius``.
    step_size, end_time : float, optional
        Override [s].
    spectral_radius : float, optional
        Generalized-alpha rho_inf in [0, 1].
    modified_newton : bool
        Use the modified Newton method (Jacobian kept while it converges).
    newton_relative_tolerance, newton_absolute_tolerance : float
        Newton tolerances (relative to the initial residual; absolute in N or N m). The
        defaults halve the cost of a lip impact against Exudyn's 1e-8/1e-10 while the contact
        forces agree to 5 digits (measured on the lip compression of ``benchmarks/bench_lip.py``).
    sparse : bool
        Eigen's sparse LU instead of Exudyn's dense solver. The dense factorisation grows with
        the cube of the coordinate count: on an impact with four ANCF lips (147 coordinates) it
        took 72 % of the solve and the sparse solver made the solve 5x faster; below ~50
        coordinates (a lip test) dense is as fast.
    adaptive_step : bool
        Let Exudyn halve the step when Newton fails (a real convergence failure; the run then
        continues instead of stopping). Keep True: with the contact law of
        :mod:`cupmech.model.lip` it does not trigger in a normal impact.
    """
    h = step_size if step_size is not None else (model.solver.step_size if model is not None else 1e-4)
    te = end_time if end_time is not None else (model.solver.end_time if model is not None else 0.25)
    rho = spectral_radius if spectral_radius is not None else (
        model.solver.spectral_radius if model is not None else 0.8)
    if not (h > 0 and te > 0):
        raise CupmechInputError("solver: step_size and end_time must be > 0 s")
    exu = exudyn()
    ss = _base_settings()
    ss.timeIntegration.endTime = float(te)
    ss.timeIntegration.numberOfSteps = max(1, int(round(te / h)))
    ss.timeIntegration.generalizedAlpha.spectralRadius = float(rho)
    ss.timeIntegration.newton.useModifiedNewton = bool(modified_newton)
    ss.timeIntegration.newton.relativeTolerance = float(newton_relative_tolerance)
    ss.timeIntegration.newton.absoluteTolerance = float(newton_absolute_tolerance)
    ss.timeIntegration.adaptiveStep = bool(adaptive_step)
    if sparse:
        ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    return ss


def static_settings(*, load_steps: int = 1, relative_tolerance: float = 1e-8,
                    absolute_tolerance: float = 1e-12, max_iterations: int = 50):
    """Nonlinear static solver settings (Newton, ``load_steps`` equal load increments)."""
    ss = _base_settings()
    ss.staticSolver.numberOfLoadSteps = int(load_steps)
    ss.staticSolver.newton.relativeTolerance = float(relative_tolerance)
    ss.staticSolver.newton.absoluteTolerance = float(absolute_tolerance)
    ss.staticSolver.newton.maxIterations = int(max_iterations)
    return ss


# ----------------------------------------------------------------------------- planar geometry
def rot2(angle: float) -> np.ndarray:
    """2x2 rotation matrix of ``angle`` [rad] (counter-clockwise)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def perp(v) -> np.ndarray:
    """``v`` rotated by +90 deg (counter-clockwise)."""
    v = np.asarray(v, dtype=float)
    return np.array([-v[1], v[0]])


def unit2(v, name: str = "vector") -> np.ndarray:
    """Unit 2-vector of ``v``; raises :class:`CupmechInputError` for a zero or non-finite one."""
    v = np.asarray(v, dtype=float).reshape(-1)[:2]
    n = float(np.hypot(v[0], v[1])) if v.size == 2 else 0.0
    if v.size != 2 or not np.all(np.isfinite(v)) or n < 1e-300:
        raise CupmechInputError(f"{name}: must be a finite, non-zero 2-vector")
    return v / n


# ----------------------------------------------------------------------------- bodies and markers
def body_node(mbs, body):
    """Node number of a rigid 2D ``body``, or ``None`` when ``body`` is the ground."""
    obj = mbs.GetObject(body)
    typ = obj["objectType"]
    if typ == "Ground":
        return None
    if typ != "RigidBody2D":
        raise CupmechInputError(f"body {int(body)}: must be an ObjectRigidBody2D or ObjectGround, got {typ}")
    return obj["nodeNumber"]


def body_frame(mbs, body, configuration=None):
    """Current ``(position [m], angle [rad])`` of the frame of ``body`` (ground: its reference)."""
    exu = exudyn()
    node = body_node(mbs, body)
    if node is None:
        ref = np.asarray(mbs.GetObject(body).get("referencePosition", [0.0, 0.0, 0.0]), dtype=float)
        return ref[:2].copy(), 0.0
    cfg = configuration if configuration is not None else exu.ConfigurationType.Current
    pos = np.asarray(mbs.GetNodeOutput(node, exu.OutputVariableType.Position, cfg))[:2]
    ang = float(mbs.GetNodeOutput(node, exu.OutputVariableType.Rotation, cfg)[2]) if _has_rot(mbs, node) else 0.0
    return pos, ang


def _has_rot(mbs, node) -> bool:
    return mbs.GetNode(node)["nodeType"] == "RigidBody2D"


def body_point_global(mbs, body, local, configuration=None) -> np.ndarray:
    """Global position [m] of a point given in body coordinates."""
    p, a = body_frame(mbs, body, configuration)
    return p + rot2(a) @ np.asarray(local, dtype=float)[:2]


def rigid_marker(mbs, body, local=(0.0, 0.0), angle: float = 0.0):
    """``MarkerBodyRigid`` on ``body`` at ``local`` [m] with its x-axis at ``angle`` [rad] (body coords)."""
    exu = exudyn()
    from exudyn.itemInterface import MarkerBodyRigid  # noqa: PLC0415

    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    ht = exu.HT(rotation=rot, translation=[float(local[0]), float(local[1]), 0.0])
    return mbs.AddMarker(MarkerBodyRigid(bodyNumber=body, localHT=ht))


def keep_alive(mbs, *objs) -> None:
    """Store symbolic user functions (or other objects) for the lifetime of ``mbs``."""
    store = mbs.variables.setdefault("cupmech_keepalive", [])
    store.extend(objs)


# ----------------------------------------------------------------------------- re-assembly
def snapshot_state(mbs) -> dict:
    """Current ODE2 coordinates and velocities of every node (by node number), the data
    coordinates and the time: what :func:`restore_state` needs to continue a simulation after
    items were added to ``mbs`` and it was assembled again."""
    sd = mbs.systemData
    q = np.asarray(sd.GetODE2Coordinates(), dtype=float)
    v = np.asarray(sd.GetODE2Coordinates_t(), dtype=float)
    nodes = {}
    for n in range(sd.NumberOfNodes()):
        k = len(mbs.GetNode(n).get("referenceCoordinates", []))
        if k == 0 or mbs.GetNode(n)["nodeType"] == "GenericData":
            continue
        i = int(mbs.GetNodeODE2Index(n))
        nodes[n] = (q[i:i + k].copy(), v[i:i + k].copy())
    return {"t": float(sd.GetTime()), "nodes": nodes,
            "data": np.asarray(sd.GetDataCoordinates(), dtype=float).copy()}


def set_node_initial_values(mbs, snap: dict) -> None:
    """Write the snapshot's coordinates and velocities into the nodes' ``initialCoordinates``
    / ``initialVelocities`` parameters, so that items added next (e.g. a lip, which starts in
    its holder's initial pose and velocity) see the current state of their bodies."""
    for n, (qn, vn) in snap["nodes"].items():
        mbs.SetNodeParameter(n, "initialCoordinates", qn.tolist())
        mbs.SetNodeParameter(n, "initialVelocities", vn.tolist())


def restore_state(mbs, snap: dict) -> None:
    """After ``mbs.Assemble()``, make the snapshot's state the initial state of the nodes it
    knows (nodes added since keep their own initial values); data coordinates are restored as
    the leading part of the new data vector (items append their data coordinates)."""
    exu = exudyn()
    sd = mbs.systemData
    ini = exu.ConfigurationType.Initial
    q = np.asarray(sd.GetODE2Coordinates(configuration=ini), dtype=float).copy()
    v = np.asarray(sd.GetODE2Coordinates_t(configuration=ini), dtype=float).copy()
    for n, (qn, vn) in snap["nodes"].items():
        i = int(mbs.GetNodeODE2Index(n))
        q[i:i + qn.size] = qn
        v[i:i + vn.size] = vn
    sd.SetODE2Coordinates(q.tolist(), configuration=ini)
    sd.SetODE2Coordinates_t(v.tolist(), configuration=ini)
    d_old = snap["data"]
    if d_old.size:
        d = np.asarray(sd.GetDataCoordinates(configuration=ini), dtype=float).copy()
        if d.size < d_old.size:
            raise RuntimeError("restore_state: data coordinates were removed by the re-assembly")
        d[:d_old.size] = d_old
        sd.SetDataCoordinates(d.tolist(), configuration=ini)


def add_generalized_forces(mbs, nodes) -> int:
    """Add one settable generalized force on the coordinates ``[x, y, theta]`` of each of the
    ``NodeRigidBody2D`` ``nodes``; return its object number.

    It is an ``ObjectGenericODE2`` with no mass and no stiffness whose ``forceVector`` (length
    ``3 len(nodes)``: ``fx, fy, m`` per node, [N, N, N m]) enters the right-hand side, the same
    as a ``LoadForceVector`` at the body's centre of mass (the node) plus a
    ``LoadTorqueVector``. One ``SetObjectParameter(obj, "forceVector", f)`` per step sets the
    loads of all bodies (a ``float64`` array of the right length): the impact pre-step's
    explicit loads cost one Python-to-Exudyn call instead of two per body.
    """
    exu = exudyn()
    from exudyn.itemInterface import ObjectGenericODE2

    n = 3 * len(nodes)
    zero = exu.MatrixContainer(np.zeros((n, n)))
    return int(mbs.AddObject(ObjectGenericODE2(nodeNumbers=[int(k) for k in nodes], massMatrix=zero,
                                                stiffnessMatrix=zero, forceVector=[0.0] * n)))

