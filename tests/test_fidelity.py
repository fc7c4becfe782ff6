"""Reduced vs full (ANCF-lip) impact model: full-model numerics, agreement.

Kinds of test (kept apart by name):
* ``test_full_*``         - the full model's numerics and bookkeeping (no step reductions,
  lips built when needed with mass conserved, pneumatics stepped by elapsed time);
* ``test_agreement_*``    - slow: reduced vs full on a subset of the validation set.

The validation tools themselves are tested in ``test_validate.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from impact_helpers import wheel_tilt_after_contact


# ----------------------------------------------------------------------------- full model
pytest.importorskip("exudyn")


def _full_model(gripper="conv_cups.toml", **kw):
    from cupmech.model.impact import ImpactSetup
    from cupmech.model.impact_full import FullImpactModel
    from cupmech.simulate.impact import load_impact_designs

    d = load_impact_designs(gripper, overrides={"model:lip.elements": 4})
    c = dict(phi_s=math.radians(70), surface_speed=0.0, dv_ys=0.3, dv_zs=-0.5, phi_e=0.0) | kw
    return FullImpactModel(ImpactSetup(fidelity="full", **c, **d)), d


def test_full_timed_network_integrates_elapsed_time_once():
    """The pneumatics wrapper advances by the time since its last advance: a retried step (same
    start time) and the first call integrate nothing, a halved step integrates half; the gauges
    are those of the last advance, and the predicted ones extrapolate its rate."""
    from cupmech.model.impact_full import _TimedNetwork

    class Net:
        n = 1

        def __init__(self):
            self._gauge = np.zeros(1)

        def line_gauge(self):
            return -1.0

    net = Net()
    w = _TimedNetwork(net)
    steps = []
    for t in (0.0, 1e-4, 1e-4, 1.5e-4, 2.5e-4):
        dt = w.elapsed(t)
        if dt > 0.0:
            steps.append(dt)                     # what the pre-step kernel integrates
            net._gauge[0] = -float(len(steps))
        w.done(dt)
    assert steps == pytest.approx([1e-4, 0.5e-4, 1e-4])
    assert w.chamber_gauges() == [-3.0] and w.line_gauge() == -1.0
    # the lips' load is taken ahead with the last advance's rate: -2 -> -3 Pa over 1e-4 s
    assert w.predicted_gauges(0.5e-4) == pytest.approx([-3.5])
    assert w.predicted_gauges(0.0) == [-3.0]


def test_full_builds_lips_only_near_the_surface_and_keeps_the_mass():
    """MD-Gripper at phi_e = 0: only the middle cups start within the build margin (the side
    cups' lowest lip points are 2.29 mm up); the holders give their lips' mass to the ANCF
    cables (the root elements in Exudyn, the others in the lips' loads object), so the Exudyn
    mass of the system is the design's."""
    from exudyn.itemInterface import ObjectANCFCable2D  # noqa: F401  (Exudyn present)

    m, d = _full_model("md_gripper.toml")
    built = [m.cups[j].name for j, p in enumerate(m.lips) if p is not None]
    assert sorted(built) == ["front/mid", "rear/mid"]
    mbs = m.mbs
    total = 0.0
    for i in range(mbs.systemData.NumberOfObjects()):
        o = mbs.GetObject(i)
        if o["objectType"] == "RigidBody2D":
            total += o["mass"]
        elif o["objectType"] == "ANCFCable2D":
            total += o["massPerLength"] * o["length"]
    loads = m._lip_loads(mbs)
    M = np.asarray(mbs.GetObject(loads.obj)["massMatrix"].Convert2DenseMatrix())
    x_dofs = loads.lidx[:, :, 0].ravel()                 # a unit x-translation of every lip node
    total += float(M[np.ix_(x_dofs, x_dofs)].sum())
    assert total == pytest.approx(d["quad"].mass.system, rel=1e-12)


def test_full_conv_nominal_impact_no_step_reduction():
    """Conv-Cups at the paper's nominal condition (70 deg, dv = (0.3, -0.5) m/s, phi_e = 0):
    the full model perches and holds with a fixed step (Exudyn never halved it), both cups
    sealed and evacuated through the open trigger (the lips' volume changes alone move the
    pressure by a few kPa; beyond half the pump's shut-off vacuum takes the line), no NaN."""
    from cupmech.simulate.outcome import classify

    m, d = _full_model("conv_cups.toml")
    rec = m.run()
    assert classify(rec) == ("success", "held")
    assert m.step_reductions == 0 and not rec.diverged
    assert sorted(rec.sealed_cups_end) == ["front/fixed", "rear/fixed"]
    assert rec.min_pressure < -0.5 * d["pneumatics"].pump.max_vacuum
    assert all(math.isfinite(x) for x in m.mbs.systemData.GetODE2Coordinates())


def test_full_metrics_converge_in_the_newton_tolerance():
    """The full model's Newton tolerance (``model.solver.full_newton_tolerance``, 1e-4) is not
    what limits its accuracy: Conv-Cups at the nominal condition gives the same outcome, run
    length and seal with a hundredfold tighter tolerance, and its peak force and minimum
    pressure move by < 1e-4 relative (measured 1.3e-5 and 1.2e-5; the step-size error of the
    full model is ~0.5 % on the peak force). A tenfold looser tolerance is not enough for every
    outcome (geometry/model.toml)."""
    from cupmech.design import load_model_params
    from cupmech.simulate import simulate_impact

    model = load_model_params()
    assert model.solver.full_newton_tolerance == 1e-4
    tight = model.model_copy(update={"solver": model.solver.model_copy(update={"full_newton_tolerance": 1e-6})})
    kw = dict(phi_s=math.radians(70.0), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, fidelity="full")
    a = simulate_impact("conv_cups.toml", **kw)
    b = simulate_impact("conv_cups.toml", **kw, model=tight)
    assert (a.outcome, a.mode, a.cup, a.steps) == (b.outcome, b.mode, b.cup, b.steps)
    assert a.peak_normal_force_N == pytest.approx(b.peak_normal_force_N, rel=1e-4)
    assert a.min_pressure_Pa == pytest.approx(b.min_pressure_Pa, rel=1e-4)


def test_full_chamber_is_based_on_its_new_lips_and_sealed_at_their_volume():
    """Conv-Cups at the nominal condition: when a cup's ANCF lips are built (1.5 mm from the
    surface, open to the atmosphere), its chamber is re-based to ambient pressure at the lips'
    own volume, so no pressure jump rings the new lips (the step after a build, its gauge is
    within 10 Pa of ambient; approaching, the air squeezed out of the narrowing gap raises it
    by up to ~1.5 kPa); when it seals, the chamber holds the ANCF lips' volume, within -10/+25 %
    of the reduced cone's rest chamber (2.83 cm^3; measured +13 %), not the third of it that
    the read-out relative to the build-time volume gave in impact-0.5.0; pressed flat by the
    impact it keeps at least the trigger cup's interior."""
    from cupmech.model import cup as C

    m, d = _full_model("conv_cups.toml")
    seen = {"pre": [], "sealed": []}
    orig = m._bookkeeping
    known = set(m._vol_based)

    def bk(mbs, t):
        gauge = m.pneu.chamber_gauges()
        for j in m._vol_based - known:
            seen["pre"].append(abs(gauge[j]))
            known.add(j)
        for j, cu in enumerate(m.cups):
            if m._S[j, C.S_SEALED]:
                seen.setdefault(j, m._vols[j])        # at sealing
                seen["sealed"].append(m._vols[j])
        return orig(mbs, t)

    m._bookkeeping = bk
    m.run()
    assert seen["pre"] and max(seen["pre"]) < 10.0
    assert seen["sealed"]
    v_rest = m.cc.rest_volume()
    first = [v for k, v in seen.items() if isinstance(k, int)]
    assert len(first) == 2 and all(0.9 * v_rest < v < 1.25 * v_rest for v in first), first
    assert min(seen["sealed"]) >= m.cc.v_dead


def _chamber_ripple(result, cup: str, t0: float = 0.02, t1: float = 0.05) -> float:
    """Largest deviation of a cup's chamber volume from its 2 ms running mean over ``t0 .. t1``,
    relative to the volume (a history recorded at every step)."""
    t = np.asarray(result.history["t"])
    v = np.asarray(result.history[f"{cup}:volume"])
    n = max(int(round(2e-3 / float(np.median(np.diff(t))))), 3) | 1
    mean = np.convolve(v, np.ones(n) / n, "same")
    sel = (t > t0) & (t < t1)
    return float(np.max(np.abs(v[sel] - mean[sel]) / v[sel]))


@pytest.mark.slow
def test_full_slow_sealed_approach_converges_in_the_step():
    """Conv-Cups and MD-Gripper at 90 deg, dv_zs = -0.2 m/s: the cups seal at first touch with
    their triggers shut, and the rebound pulls them off the surface, so they make passive vacuum.

    With the lips' follower pressure taken at the start of the step (``full_pressure_lead`` 0) at
    1e-4 s, the ANCF lips and the shut chamber's gas spring ring at ~800 Hz with +-16 % of the
    volume, and the lip check valve rectifies the ringing into a -30 kPa vacuum that opens the
    trigger at 60 ms: a numerical success. With the mid-step pressure (``full_pressure_lead``
    0.5) the volume rises smoothly (below 2 % ripple) at the production step and at half of it,
    and the outcomes agree for both grippers (docs/validation.md, Model settings)."""
    import cupmech
    from cupmech.simulate import simulate_impact

    h = cupmech.load_model_params().solver.full_step

    def run(gripper, step, lead=None):
        ov = {"model:lip.elements": 4}
        if lead is not None:
            ov["model:solver.full_pressure_lead"] = lead
        return simulate_impact(gripper, phi_s=math.radians(90.0), dv_ys=0.0, dv_zs=-0.2, phi_e=0.0,
                               fidelity="full", overrides=ov, record=True, record_every=1, step_size=step)

    lagged = run("conv_cups.toml", 2.0 * h, lead=0.0)
    assert _chamber_ripple(lagged, "front/fixed") > 0.10          # the test sees the ringing
    for gripper, cup in (("conv_cups.toml", "front/fixed"), ("md_gripper.toml", "front/mid")):
        prod, fine = run(gripper, h), run(gripper, 0.5 * h)
        assert _chamber_ripple(prod, cup) < 0.02
        assert _chamber_ripple(fine, cup) < 0.02
        assert (prod.outcome, prod.mode) == (fine.outcome, fine.mode), gripper


def test_full_model_at_design_elements_survives_a_tilted_crash():
    """Seed-47 Conv-Cups #3 of the fresh validation set: a 1.5 m/s crash at 32 deg attitude error.
    The full model at the design file's element count must not fail in its solver; the 4-element
    full model and the reduced model both give a_failure/no_seal here. Failed up to impact-0.10.0
    (holder stop 1 mm below the surface: the lip root sank 1.7 mm below it, the 1.2 mm root
    element of the 8-element lip folded over and Newton diverged at ~9 ms; 11 of 384 fresh-set
    impacts, geometry/model.toml holder_stop_depth)."""
    from cupmech import simulate_impact

    res = simulate_impact("conv_cups.toml", phi_s=math.radians(70.0), dv_ys=0.5273219729719933,
                          dv_zs=-1.5044810013697207, phi_e=math.radians(-32.24122277485482),
                          fidelity="full")
    assert res.outcome != "diverged", res.detail
    assert (res.outcome, res.mode) == ("a_failure", "no_seal")


# ----------------------------------------------------------------------------- agreement (slow)
@pytest.mark.slow
def test_agreement_reduced_reproduces_full_on_validation_subset():
    """The reduced model reproduces the full model's outcome on >= 97 % of impacts spread over
    (dv_zs, dv_ys, phi_e). Subset: a 16-point Latin hypercube per gripper (the documented
    2 x 64-point run is ``cupmech validate agreement``). With 32 impacts one
    disagreement already gives 96.9 %, so this asserts that all of them agree; the measured
    figures on the larger sets are in docs/validation.md."""
    from cupmech.validate.agreement import pair_rows
    from cupmech.validate.points import GRIPPERS, make_tasks, run_tasks, validation_set
    from cupmech.validate.stats import REQUIRED_AGREEMENT, agreement, summarise

    pts = validation_set(16, seed=11)
    tasks = make_tasks(pts, GRIPPERS, lip_elements=4)
    results = run_tasks(tasks, workers=2, progress=False)
    rows = pair_rows(tasks, results)
    a = agreement(rows)
    assert all(r["full_outcome"] != "diverged" for r in rows)
    assert a["outcome_fraction"] >= REQUIRED_AGREEMENT, summarise(rows)["disagreements"]


@pytest.mark.slow
@pytest.mark.parametrize("phi_e_deg, dv_ys, mu, dv_zs, dt", [
    (8.0, 0.0, 0.0, -0.5, 0.010),     # normal force rolls the wheel towards alignment
    (17.0, 0.0, 0.0, -0.5, 0.010),    # ... beyond atan(R / r_w) towards the neighbour cup
    (10.0, 0.6, 0.3, -0.3, 0.025),    # Eq. (2): n_c . nu > 0, friction restores alignment
    (10.0, -0.6, 0.3, -0.3, 0.025),   # Eq. (2): n_c . nu < 0, friction turns the cup away
])
def test_agreement_wheel_roll_matches_the_full_model(phi_e_deg, dv_ys, mu, dv_zs, dt):
    """The reduced lip's velocity resistance is the lip's own structural damping (impact-0.6.0):
    the MD wheel then rolls as with the ANCF lips. Measured (reduced / full, impact-0.7.0,
    springs 241.88 N/m): -0.121 / -0.115 and +0.039 / +0.053 deg after 10 ms; -4.7 / -5.1 and
    +3.6 / +3.8 deg after 25 ms (with the pad damping on the lip before: -0.64, +0.20 deg after
    10 ms). Tolerance: the same sign and 40 %
    of the full model's turn, the spread of the small early turns between the lip models."""
    turn = {}
    for fid in ("reduced", "full"):
        t0, (t1,), _ = wheel_tilt_after_contact(phi_e_deg=phi_e_deg, dv_ys=dv_ys, dv_zs=dv_zs, times=[dt], mu=mu,
                                                fidelity=fid)
        turn[fid] = math.degrees(t1 - t0)
    red, full = turn["reduced"], turn["full"]
    assert red * full > 0.0 and abs(red - full) <= 0.4 * abs(full), (red, full)


def _first_seal(result, cup):
    df = result.to_pandas()
    on = df[df[f"{cup}:sealed"] > 0.5]
    return float(on["t"].iloc[0]) if len(on) else math.inf


@pytest.mark.slow
def test_agreement_neighbour_cup_seals_by_the_lip_swing():
    """The lip swing (``model.reduced_lip.swing``, impact-0.8.0). MD impact of the fidelity set
    (seed 3, #42: dv_zs -1.537, dv_ys 0.968 m/s, phi_e -9.1 deg): the middle front cup hits
    first and stops the slider; the neighbouring front/pos cup, tilted ~17 deg to the surface,
    has its high edge 0.2 mm short of it, and the ANCF lip's swing closes that gap (its tip
    moves 0.47 mm along the cup axis within 1 ms): the cup seals at 7.2 ms. The reduced lip with
    its swing mode seals it at 8.0 ms; the massless lip (swing = "none", impact-0.7.0) not before
    12 ms. Tolerance 1 ms: the swing closes the gap over a deceleration pulse of ~1.5 ms, and
    the linear mode is fitted at 1000 m/s^2 while the ANCF lip stiffens with the amplitude
    (compliance -10 % at 3000 m/s^2)."""
    import cupmech
    from cupmech.simulate import simulate_impact

    kw = dict(phi_s=math.radians(70), dv_ys=0.968310, dv_zs=-1.537049, phi_e=math.radians(-9.077167), record=True)
    m = cupmech.load_model_params()
    none = m.model_copy(update={"reduced_lip": m.reduced_lip.model_copy(update={"swing": "none"})})
    t_full = _first_seal(simulate_impact("md_gripper.toml", fidelity="full", overrides={"model:lip.elements": 4}, **kw), "front/pos")
    t_red = _first_seal(simulate_impact("md_gripper.toml", **kw), "front/pos")
    t_none = _first_seal(simulate_impact("md_gripper.toml", model=none, **kw), "front/pos")
    assert 5e-3 < t_full < 10e-3, t_full
    assert abs(t_red - t_full) <= 1e-3, (t_red, t_full)
    assert t_none > 12e-3, t_none


