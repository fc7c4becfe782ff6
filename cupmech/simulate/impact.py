"""Simulate one perch impact and report its outcome (``cupmech.simulate_impact``).

Every model is built inside the calling process from plain parameters (design files or frozen
design objects and floats), so the function can be called from process-pool or Dask workers;
its arguments and its result pickle.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from cupmech.errors import CupmechInputError

__all__ = ["MODEL_VERSION", "ImpactResult", "simulate_impact", "FIDELITIES", "load_impact_designs"]

#: Version of the impact physics; bump whenever a change can alter an outcome or a metric.
MODEL_VERSION = "impact-0.19.1"

FIDELITIES = ("reduced", "full")


@dataclass(frozen=True)
class ImpactResult:
    """Outcome and metrics of one simulated impact (SI units; angles in degrees where named).

    Times ``activation_time_s``, ``seal_time_s`` and ``perch_time_s`` are counted from the first
    contact with the surface; ``None`` when the event did not happen. ``peak_normal_force_N`` is
    the largest total normal contact force from the first contact to the end of the compression
    (the airframe's normal velocity turning non-negative).
    """

    outcome: str
    mode: str
    cup: str | None
    peak_normal_force_N: float
    activation_time_s: float | None
    seal_time_s: float | None
    perch_time_s: float | None
    min_pressure_Pa: float
    slider_angle_max_deg: float
    wall_time_s: float
    model_version: str
    fidelity: str
    phi_s: float
    surface_speed: float
    dv_ys: float
    dv_zs: float
    phi_e: float
    sim_time_s: float
    steps: int
    step_size_s: float
    detail: str = ""
    lean_time_s: float | None = None
    #: with the attitude hold (quadrotor.control.contact_thrust): when the vehicle was stalled
    stall_time_s: float | None = None
    history: dict | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        """All scalar fields (no history), JSON-ready."""
        d = asdict(self)
        d.pop("history", None)
        return d

    def to_pandas(self):
        """Recorded time histories as a ``pandas.DataFrame`` (needs ``record=True``)."""
        if self.history is None:
            raise CupmechInputError("ImpactResult.to_pandas: no history; call simulate_impact(..., record=True)")
        import pandas as pd

        return pd.DataFrame(self.history)


def _finite(name, value, lo, hi):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise CupmechInputError(f"simulate_impact: {name} must be a number in [{lo:g}, {hi:g}], got {value!r}") from None
    if not math.isfinite(v) or v < lo or v > hi:
        raise CupmechInputError(f"simulate_impact: {name} must be finite in [{lo:g}, {hi:g}], got {value!r}")
    return v


def load_impact_designs(gripper="md_gripper.toml", quadrotor=None, pneumatics=None, surface=None,
                        model=None, overrides=None):
    """Load (or pass through) the five designs and apply ``overrides``.

    ``overrides``: ``{"<file stem>:<section>.<key>": SI value}``; the stem names the design file
    (``md_gripper``/``conv_cups`` or the gripper's own stem, ``ss_cup`` for its cup,
    ``quadrotor``, ``pneumatics``, the surface's stem, ``model``).
    """
    from cupmech.design import (load_gripper, load_model_params, load_pneumatics, load_quadrotor,
                                load_surface)
    from cupmech.design.overrides import override, split_key

    def get(obj, loader):
        if obj is None or isinstance(obj, (str, Path)):
            return loader(obj)
        return obj

    d = {
        "gripper": get(gripper, load_gripper),
        "quad": get(quadrotor, load_quadrotor),
        "pneumatics": get(pneumatics, load_pneumatics),
        "surface": get(surface, load_surface),
        "model": get(model, load_model_params),
    }
    if overrides:
        if not isinstance(overrides, dict):
            raise CupmechInputError("simulate_impact: overrides must be a dict {'<file stem>:<section>.<key>': value}")

        def stem(obj, default):
            p = getattr(obj, "path", None)
            return Path(p).stem if p else default

        stems = {
            stem(d["gripper"], "md_gripper" if d["gripper"].kind == "wheel" else "conv_cups"): ("gripper", ""),
            stem(d["gripper"].cup, "ss_cup"): ("gripper", "cup."),
            stem(d["quad"], "quadrotor"): ("quad", ""),
            stem(d["pneumatics"], "pneumatics"): ("pneumatics", ""),
            stem(d["surface"], "surface_glass"): ("surface", ""),
            stem(d["model"], "model"): ("model", ""),
        }
        # generic aliases
        stems.setdefault("gripper", ("gripper", ""))
        stems.setdefault("cup", ("gripper", "cup."))
        stems.setdefault("surface", ("surface", ""))
        per: dict[str, dict] = {}
        for key, value in overrides.items():
            st, parts = split_key(key)
            if st not in stems:
                raise CupmechInputError(f"override {key!r}: unknown design stem {st!r}; one of {sorted(stems)}")
            target, prefix = stems[st]
            try:
                val = float(value)
            except (TypeError, ValueError):
                raise CupmechInputError(f"override {key!r}: value must be a number (SI), got {value!r}") from None
            if float(val).is_integer() and parts[-1] in ("cups", "elements"):
                val = int(val)
            per.setdefault(target, {})[prefix + ".".join(parts)] = val
        for target, fields in per.items():
            d[target] = override(d[target], fields)
    return d


def simulate_impact(gripper="md_gripper.toml", *, phi_s, surface_speed=0.0, dv_ys, dv_zs, phi_e,
                    fidelity="reduced", quadrotor=None, pneumatics=None, surface=None, model=None,
                    overrides=None, seed=None, record=False, step_size=None, record_every: int = 5,
                    lip_law: str = "own") -> ImpactResult:
    """Simulate one planar perch impact and classify its outcome from the mechanics.

    Parameters
    ----------
    gripper : str, Path or GripperDesign
        Gripper design file (``md_gripper.toml``, ``conv_cups.toml``) or object.
    phi_s : float
        Surface inclination [rad], in [0, pi].
    surface_speed : float
        Surface velocity along global Y [m/s] (paper nu_s). The surface moves at constant velocity,
        so the mechanics are simulated in its (inertial) frame and only the relative velocity
        matters; the value is recorded.
    dv_ys, dv_zs : float
        Relative impact velocity in the surface frame [m/s] (``dv_zs < 0`` approaches).
    phi_e : float
        Attitude error at impact [rad], counter-clockwise positive about X, in (-pi/2, pi/2).
    fidelity : {"reduced", "full"}
        ``reduced``: pseudo-rigid-body lips (sweeps); ``full``: ANCF lips on every cup.
    quadrotor, pneumatics, surface, model : path, design object or None
        Other designs (defaults from ``geometry/``).
    overrides : dict, optional
        ``{"<file stem>:<section>.<key>": SI value}``.
    seed : int, optional
        Accepted for the study interface; the simulation is deterministic.
    record : bool
        Keep time histories (``ImpactResult.to_pandas()``).
    record_every : int
        With ``record``: keep every ``record_every``-th step (1: every step, as
        ``cupmech validate replay`` needs), 1 .. 1000.
    step_size : float, optional
        Time step [s]; default ``model.solver.reduced_step_size`` (``reduced``) or
        ``model.solver.full_step_size`` (``full``; ``step_size`` when unset).
    lip_law : {"own", "table"}
        Reduced model: ``own`` (default) -- the lip table fitted to this lip
        (:func:`cupmech.model.liplaw.resolve_model`; refused when no fit of it is cached);
        ``table`` -- the model's table whatever the lip, for experiments that isolate one
        mechanism (e.g. a frictionless surface at the contacts with the lip law unchanged).

    Returns
    -------
    ImpactResult
    """
    t_wall = time.perf_counter()
    phi_s = _finite("phi_s", phi_s, 0.0, math.pi)
    surface_speed = _finite("surface_speed", surface_speed, -20.0, 20.0)
    dv_ys = _finite("dv_ys", dv_ys, -10.0, 10.0)
    dv_zs = _finite("dv_zs", dv_zs, -10.0, 10.0)
    phi_e = _finite("phi_e", phi_e, -math.pi / 2 + 1e-9, math.pi / 2 - 1e-9)
    if fidelity not in FIDELITIES:
        raise CupmechInputError(f"simulate_impact: fidelity must be one of {FIDELITIES}, got {fidelity!r}")
    if step_size is not None:
        step_size = _finite("step_size", step_size, 1e-6, 1e-3)
    if isinstance(record_every, bool) or not isinstance(record_every, int) or not 1 <= record_every <= 1000:
        raise CupmechInputError(f"simulate_impact: record_every must be an integer in 1 .. 1000, got {record_every!r}")
    designs = load_impact_designs(gripper, quadrotor, pneumatics, surface, model, overrides)
    if lip_law not in ("own", "table"):
        raise CupmechInputError(f"simulate_impact: lip_law must be 'own' or 'table', got {lip_law!r}")
    if fidelity == "reduced" and lip_law == "own":  # the reduced lip's table fitted to this lip (cupmech.model.liplaw)
        from cupmech.model.liplaw import resolve_model

        designs["model"] = resolve_model(designs["gripper"].cup, designs["model"], designs["surface"])
    from cupmech.model.impact import ImpactModel, ImpactSetup
    from cupmech.simulate.outcome import classify

    setup = ImpactSetup(phi_s=phi_s, surface_speed=surface_speed, dv_ys=dv_ys, dv_zs=dv_zs, phi_e=phi_e,
                        fidelity=fidelity, record=bool(record), step_size=step_size,
                        record_every=record_every, **designs)
    if fidelity == "full":
        from cupmech.model.impact_full import FullImpactModel

        m = FullImpactModel(setup)
    else:
        m = ImpactModel(setup)
    rec = m.run()
    outcome, mode = classify(rec)
    t0 = rec.t_contact

    def since(t):
        if t is None or t0 is None:
            return None
        return float(t - t0)

    cup = rec.perch_cup or (rec.ever_sealed[0] if rec.ever_sealed else None)
    if outcome == "success" and rec.sealed_cups_end:
        cup = ",".join(rec.sealed_cups_end)
    res = ImpactResult(
        outcome=outcome, mode=mode, cup=cup,
        peak_normal_force_N=float(rec.peak_normal_force),
        activation_time_s=since(rec.t_activation), seal_time_s=since(rec.t_seal),
        perch_time_s=since(rec.t_perch),
        min_pressure_Pa=float(rec.min_pressure),
        slider_angle_max_deg=math.degrees(rec.slider_angle_max),
        wall_time_s=time.perf_counter() - t_wall,
        model_version=MODEL_VERSION, fidelity=fidelity,
        phi_s=phi_s, surface_speed=surface_speed, dv_ys=dv_ys, dv_zs=dv_zs, phi_e=phi_e,
        sim_time_s=float(rec.t_end), steps=int(rec.steps), step_size_s=float(m.h),
        detail=rec.diverged_reason, lean_time_s=since(rec.t_lean), stall_time_s=since(rec.t_stall),
        history=rec.history if record else None,
    )
    for k in ("peak_normal_force_N", "min_pressure_Pa", "slider_angle_max_deg"):
        if not math.isfinite(getattr(res, k)):
            return ImpactResult(**{**asdict(res), "outcome": "diverged", "mode": "solver",
                                   "peak_normal_force_N": 0.0, "min_pressure_Pa": 0.0,
                                   "slider_angle_max_deg": 0.0, "detail": f"non-finite {k}",
                                   "history": res.history})
    return res
