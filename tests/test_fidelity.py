"""Reduced vs full (ANCF-lip) impact model: validation-set tools, full-model numerics, agreement.

Kinds of test (kept apart by name):
* ``test_closed_form_*``  - statistics of the agreement report against hand-computed values;
* ``test_set_*``          - the validation set's design (Latin hypercube, box, determinism);
* ``test_full_*``         - the full model's numerics and bookkeeping (no step reductions,
  lips built when needed with mass conserved, pneumatics stepped by elapsed time);
* ``test_agreement_*``    - slow: reduced vs full on a subset of the validation set.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import fidelity_agreement as fa  # noqa: E402
from impact_helpers import wheel_tilt_after_contact  # noqa: E402

from cupmech.errors import CupmechInputError  # noqa: E402


# ----------------------------------------------------------------------------- closed forms
def _row(red, full, red_mode="m", full_mode="m", **metrics):
    r = {"gripper": "g", "index": 0, "dv_zs": -0.5, "dv_ys": 0.0, "phi_e_deg": 0.0,
         "reduced_outcome": red, "full_outcome": full, "reduced_mode": red_mode, "full_mode": full_mode}
    for k in fa.METRICS:
        r[f"reduced_{k}"] = metrics.get(f"reduced_{k}")
        r[f"full_{k}"] = metrics.get(f"full_{k}")
    return r


def test_closed_form_wilson_interval():
    # k = n: lower bound n / (n + z^2); k = 0: upper bound z^2 / (n + z^2)
    z2 = 1.959963984540054**2
    assert fa.wilson(64, 64)[0] == pytest.approx(64 / (64 + z2), rel=1e-12)
    assert fa.wilson(64, 64)[1] == 1.0
    assert fa.wilson(0, 20)[1] == pytest.approx(z2 / (20 + z2), rel=1e-12)
    # k = n/2: symmetric about 1/2 with half width z sqrt(n/4 + z^2/4) / (n + z^2)
    lo, hi = fa.wilson(50, 100)
    h = math.sqrt(z2) * math.sqrt(100 / 4 + z2 / 4) / (100 + z2)
    assert (lo, hi) == pytest.approx((0.5 - h, 0.5 + h), rel=1e-12)


def test_closed_form_robust_agreement_keeps_points_stable_under_refinement():
    rows = [dict(_row("success", "success"), index=0), dict(_row("success", "v_failure"), index=1),
            dict(_row("v_failure", "v_failure"), index=2), dict(_row("a_failure", "success"), index=3)]
    # point 1 flips under the full model's refinement, point 3 under the reduced model's
    ec = {"rows": [{"gripper": "g", "index": i, "coarse_outcome": o, "fine_outcome": f}
                   for i, o, f in ((0, "success", "success"), (1, "v_failure", "success"),
                                   (2, "v_failure", "v_failure"), (3, "success", "success"))]}
    sc = {"rows": [{"gripper": "g", "index": i, "coarse_outcome": o, "fine_outcome": f}
                   for i, o, f in ((0, "success", "success"), (1, "success", "success"),
                                   (2, "v_failure", "v_failure"), (3, "a_failure", "success"))]}
    r = fa.robust_agreement(rows, ec, sc)
    assert (r["points"], r["of"]) == (2, 4)
    assert (r["overall"]["n"], r["overall"]["outcome_agree"]) == (2, 2)
    assert fa.robust_agreement(rows, None, sc) is None


def test_closed_form_refinement_rows_pair_coarse_and_fine():
    rows = [dict(_row("success", "v_failure", reduced_peak_normal_force_N=1.0, full_peak_normal_force_N=2.0),
                 index=i, reduced_wall_time_s=0.1, full_wall_time_s=1.0) for i in (0, 1)]
    tasks = [{"_gripper": "g", "_index": 1, "point_id": "p1"}]
    results = {"p1": {"outcome": "a_failure", "mode": "no_seal", "peak_normal_force_N": 3.0}}
    (c,) = fa.refinement_rows(rows, tasks, results, "reduced", keep_full=True)
    assert (c["index"], c["coarse_outcome"], c["fine_outcome"], c["full_outcome"]) == (1, "success", "a_failure", "v_failure")
    assert (c["coarse_peak_normal_force_N"], c["fine_peak_normal_force_N"]) == (1.0, 3.0)
    (c,) = fa.refinement_rows(rows, tasks, results, "full")
    assert c["coarse_outcome"] == "v_failure" and "full_outcome" not in c


def test_closed_form_agreement_confusion_and_metrics():
    rows = [_row("success", "success", reduced_peak_normal_force_N=110.0, full_peak_normal_force_N=100.0,
                 reduced_min_pressure_Pa=-50e3, full_min_pressure_Pa=-40e3),
            _row("success", "v_failure", "held", "peel"),
            _row("a_failure", "a_failure", "no_seal", "collision", reduced_peak_normal_force_N=90.0,
                 full_peak_normal_force_N=100.0),
            _row("v_failure", "v_failure", "bounce", "bounce")]
    a = fa.agreement(rows)
    assert (a["n"], a["outcome_agree"], a["mode_agree"]) == (4, 3, 2)
    cm = fa.confusion(rows)
    assert cm["success"]["success"] == 1 and cm["success"]["v_failure"] == 1
    assert cm["a_failure"]["a_failure"] == 1 and cm["v_failure"]["v_failure"] == 1
    assert sum(sum(r.values()) for r in cm.values()) == 4
    m = fa.metric_differences(rows)
    assert m["peak_normal_force_N"]["n"] == 2                      # the disagreeing row is left out
    assert m["peak_normal_force_N"]["median_abs"] == pytest.approx(0.1)
    assert m["peak_normal_force_N"]["median_signed"] == pytest.approx(0.0)
    assert m["min_pressure_Pa"]["median_signed"] == pytest.approx(-10e3)
    assert m["seal_time_s"]["n"] == 0 and m["seal_time_s"]["median_abs"] is None


def test_closed_form_map_fidelity_windows_rectangles_and_differing_cells():
    # synthetic outcomes on the lattice of benchmarks/map_fidelity.py: the full model's window is 5 deg
    # wider below and its velocity lattice has one peel in the corner (-1.6, -1.5) m/s
    import map_fidelity as mf

    points = mf.lattice()
    results = {}
    for g in mf.GRIPPERS:
        st = Path(g).stem
        for i, (kind, vz, vy, pe) in enumerate(points):
            for fid in mf.FIDELITIES:
                lo = -10.0 if fid == "reduced" else -15.0
                ok = (lo <= pe <= 10.0) if kind == "attitude" else not (fid == "full" and vz == -1.6 and vy == -1.5)
                bad = ("a_failure", "collision") if kind == "attitude" else ("v_failure", "peel")
                results[mf._key(st, i, fid)] = dict(zip(("outcome", "mode"), ("success", "held") if ok else bad))
    s = mf.summarise(points, results)["md_gripper"]
    assert s["n"] == len(points) == 17 + 9 * 13 and s["agree"] == s["n"] - 2
    assert s["reduced"]["attitude_window_deg"] == pytest.approx([-10.0, 10.0])
    assert s["full"]["attitude_window_deg"] == pytest.approx([-15.0, 10.0])
    assert s["reduced"]["rectangle"] == pytest.approx({"dv_zs_min": -1.6, "dv_zs_max": 0.0, "dv_ys_min": -1.5,
                                                        "dv_ys_max": 1.5})
    # without the corner: dv_ys -1.25 .. 1.5 over the whole dv_zs range (2.75 x 1.6 > 3.0 x 1.4)
    assert s["full"]["rectangle"] == pytest.approx({"dv_zs_min": -1.6, "dv_zs_max": 0.0, "dv_ys_min": -1.25,
                                                     "dv_ys_max": 1.5})
    assert sorted(d["kind"] for d in s["differing"]) == ["attitude", "velocity"]


# ----------------------------------------------------------------------------- validation set
def test_set_is_a_latin_hypercube_in_the_box():
    n = 64
    pts = np.array(fa.validation_set(n, seed=3))
    lo, hi = np.array(fa.BOX_LO), np.array(fa.BOX_HI)
    assert pts.shape == (n, 3)
    assert np.all(pts >= lo) and np.all(pts <= hi)
    strata = np.floor((pts - lo) / (hi - lo) * n).astype(int)
    for d in range(3):                     # one point in each of the n strata of every dimension
        assert sorted(strata[:, d].tolist()) == list(range(n))
    assert np.array_equal(pts, np.array(fa.validation_set(n, seed=3)))
    assert not np.array_equal(pts, np.array(fa.validation_set(n, seed=4)))
    with pytest.raises(CupmechInputError):
        fa.validation_set(1)


def test_set_tasks_carry_the_full_models_element_count():
    tasks = fa.make_tasks(fa.validation_set(4), ("conv_cups.toml",), lip_elements=4)
    assert len(tasks) == 8 and len({t["point_id"] for t in tasks}) == 8
    for t in tasks:
        if t["fidelity"] == "full":
            assert t["overrides"] == {"model:lip.elements": 4}
        else:
            assert t["overrides"] is None
        assert t["phi_s"] == pytest.approx(math.radians(70.0))


# ----------------------------------------------------------------------------- full model
pytest.importorskip("exudyn")


def test_reduced_recheck_compares_the_reduced_model_with_stored_full_outcomes(tmp_path):
    """``--reduced-against``: the reduced model is re-run on an earlier run's points (main set
    and independent sets) and compared with the *stored* full outcomes, which are not re-run.
    Two points of the paper's nominal condition (the MD-Gripper succeeds) and a very slow
    approach (no activation): one stored full outcome agrees with the reduced model, one is
    made to disagree, and one stored reduced outcome is stale."""
    def row(i, dvz, full, stored_red):
        return {"gripper": "md_gripper", "index": i, "dv_zs": dvz, "dv_ys": 0.3, "phi_e_deg": 0.0,
                "full_outcome": full, "full_mode": None, "reduced_outcome": stored_red, "reduced_mode": None}
    src = tmp_path / "fid.json"
    src.write_text(json.dumps({
        "meta": {"seed": 3, "phi_s_deg": 70.0, "model_version": "stored"},
        "rows": [row(0, -0.5, "success", "success"), row(1, -0.5, "v_failure", "success")],
        "summary": {"holdout": {"sets": [{"seed": 5, "rows": [row(0, -0.01, "v_failure", "success")]}]}}}))
    rc = fa.reduced_recheck(src, workers=1)
    main, ind = rc["sets"]
    assert main["main"] and not ind["main"]
    assert main["agreement"]["n"] == 2 and main["agreement"]["outcome_agree"] == 1
    assert [r["index"] for r in main["disagreements"]] == [1] and main["changed"] == []
    assert ind["agreement"]["outcome_agree"] == 1
    assert [r["reduced_outcome"] for r in ind["changed"]] == ["v_failure"]
    assert rc["independent"] == {"n": 1, "outcome_agree": 1}
    assert rc["source_model_version"] == "stored" and rc["model_version"].startswith("impact-")


def _short_dynamic_phase_model(tmp_path):
    """A copy of ``geometry/model.toml`` whose dynamic phase ends 5 ms after the start (no impact
    can be held in it), written to ``tmp_path``."""
    import re

    from cupmech.design.loader import geometry_dir

    text = (geometry_dir() / "model.toml").read_text()
    short, n = re.subn(r"^end_time = \{ value = [0-9.]+", "end_time = { value = 0.005", text, flags=re.M)
    assert n == 1
    model = tmp_path / "model.toml"
    model.write_text(short)
    return model


def test_reduced_recheck_runs_the_reduced_model_with_another_model_file(tmp_path):
    """``--reduced-against --model TOML``: the reduced runs use the given model design file. A copy
    of ``geometry/model.toml`` whose dynamic phase ends 5 ms after the start cannot hold the
    paper's nominal MD-Gripper impact, which the design file's model holds; a missing file is
    one line and exit code 2."""
    model = _short_dynamic_phase_model(tmp_path)
    src = tmp_path / "fid.json"
    src.write_text(json.dumps({"meta": {"seed": 3, "phi_s_deg": 70.0, "model_version": "stored"},
                               "rows": [{"gripper": "md_gripper", "index": 0, "dv_zs": -0.5, "dv_ys": 0.3,
                                         "phi_e_deg": 0.0, "full_outcome": "success", "full_mode": "held",
                                         "reduced_outcome": "success", "reduced_mode": "held"}],
                               "summary": {}}))
    assert fa.reduced_recheck(src, workers=1)["sets"][0]["agreement"]["outcome_agree"] == 1
    rc = fa.reduced_recheck(src, workers=1, model=model)
    assert rc["sets"][0]["agreement"]["outcome_agree"] == 0 and rc["reduced_model_file"] == str(model)
    assert fa.main(["--reduced-against", str(src), "--model", str(tmp_path / "missing.toml")]) == 2


def test_refine_disagreements_reruns_only_the_disagreeing_points_refined(tmp_path):
    """``--refine-disagreements``: only a disagreeing point is re-run, with the full model at the
    design file's element count and at half its step; a stored full outcome the refined runs
    keep is a reduced-model error, one they change is reference noise (here the stored full
    outcome is made wrong on purpose, so the refined runs must contradict it)."""
    def row(i, full, red):
        return {"gripper": "conv_cups", "index": i, "dv_zs": -0.5, "dv_ys": 0.3, "phi_e_deg": 0.0,
                "full_outcome": full, "reduced_outcome": red}
    src = tmp_path / "fid.json"
    src.write_text(json.dumps({"meta": {"seed": 3, "phi_s_deg": 70.0, "lip_elements": 4},
                               "rows": [row(0, "success", "success"), row(1, "a_failure", "success")],
                               "summary": {}}))
    (r,) = fa.refine_disagreements(src, workers=1)
    assert r["index"] == 1
    assert r["design_elements_outcome"] == r["half_step_outcome"] == "success"
    assert r["reference_robust"] is False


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
    cables, so the Exudyn mass of the system is the design's."""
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


def test_full_does_not_depend_on_the_reduced_chamber_option():
    """The full model's chambers are its ANCF lips' (and the cone's before they are built):
    the reduced model's chamber option must not reach it. impact-0.7.0 first built the full
    model's far chambers with the lip-section cap (10.1 cm^3, the cone is 2.8): a cup coming
    within reach then dropped to the cone's volume, and the open chamber's pressure pulse
    turned the airframe by 0.2 deg before the first contact."""
    import cupmech
    from cupmech.simulate import simulate_impact

    m = cupmech.load_model_params()
    out = []
    for cv in ("cone", "lip_section"):
        mm = m.model_copy(update={"reduced_lip": m.reduced_lip.model_copy(update={"chamber_volume": cv})})
        r = simulate_impact("md_gripper.toml", phi_s=0.0, dv_ys=0.6, dv_zs=-0.3, phi_e=math.radians(10.0),
                            fidelity="full", model=mm, overrides={"model:lip.elements": 4})
        out.append((r.outcome, r.peak_normal_force_N, r.min_pressure_Pa, r.sim_time_s))
    assert out[0][0] == out[1][0]
    assert out[0][1:] == pytest.approx(out[1][1:], rel=1e-9)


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

    With the lips' follower pressure taken at the start of the step (``full_pressure_lead`` 0,
    impact-0.16.0 and before) at 1e-4 s (the production step up to impact-0.15.0), the ANCF lips
    and the shut chamber's gas spring ring at ~800 Hz with +-16 % of the volume, and the lip check
    valve rectifies the ringing into a -30 kPa vacuum that opens the trigger at 60 ms: a numerical
    success. With the mid-step pressure (impact-0.17.0) the volume rises smoothly (below 2 %
    ripple) at the production step and at half of it, and the outcomes agree for both grippers
    (at 5e-5 s with the start-of-step pressure the MD-Gripper was still held, at 2.5e-5 s not)."""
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
    """Issue 3: the reduced model reproduces the full model's outcome on >= 97 % of impacts
    spread over (dv_zs, dv_ys, phi_e). Subset: a 16-point Latin hypercube per gripper (the
    documented 2 x 64-point run is benchmarks/fidelity_agreement.py). With 32 impacts one
    disagreement already gives 96.9 %, so this asserts that all of them agree; see
    benchmarks/results/fidelity.md for the measured figures. Fails on impact-0.9.0: 29/32, three
    MD impacts (as on impact-0.8.0; the benchmark's independent sets, 3 x 128 impacts: 95.8 %,
    94.0 % on impact-0.8.0)."""
    pts = fa.validation_set(16, seed=11)
    tasks = fa.make_tasks(pts, fa.GRIPPERS, lip_elements=4)
    results = fa.run_tasks(tasks, workers=2, progress=False)
    rows = fa.pair_rows(tasks, results)
    a = fa.agreement(rows)
    assert all(r["full_outcome"] != "diverged" for r in rows)
    assert a["outcome_fraction"] >= fa.REQUIRED_AGREEMENT, fa.summarise(rows)["disagreements"]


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


def test_lip_replay_records_the_full_cup_and_replays_the_reduced_lips(tmp_path):
    """``benchmarks/lip_replay.py``: one Conv-Cups impact at the paper's nominal condition (both
    fidelities hold it) is recorded with the full model (every step, into the cache) and the
    reduced lips are replayed along both cups' trajectories. Both seal in the replay as in the
    full model, the lips' normal force stays within 3 N rms of the ANCF lips' (mean 10-30 N while
    sealed), and a second call reuses the recording (nothing is re-run)."""
    import lip_replay as lr

    def row(i):
        return {"gripper": "conv_cups", "index": i, "dv_zs": -0.5, "dv_ys": 0.3, "phi_e_deg": 0.0,
                "full_outcome": "v_failure", "full_mode": None, "reduced_outcome": "success", "reduced_mode": None}
    src = tmp_path / "fid.json"
    src.write_text(json.dumps({"meta": {"seed": 3, "phi_s_deg": 70.0, "lip_elements": 4}, "rows": [row(0)],
                               "summary": {}}))
    cache, out = tmp_path / "cache", tmp_path / "replay"
    assert lr.main(["--from", str(src), "--cache", str(cache), "--workers", "1", "--out", str(out)]) == 0
    files = sorted(cache.glob("*.npz"))
    assert [f.name for f in files] == ["3_conv_cups_000.npz"]
    s = json.loads(out.with_suffix(".json").read_text())["summary"]
    assert s["impacts"] == 1 and s["samples"] > 100
    assert s["seal_mismatch_steps"] <= 0.02 * s["seal_steps"]
    assert 10.0 < s["force_N"]["full_mean"] < 30.0 and s["force_N"]["err_rms"] < 3.0
    t0 = files[0].stat().st_mtime_ns
    assert lr.main(["--from", str(src), "--cache", str(cache), "--workers", "1",
                    "--override", "model:reduced_lip.hysteresis=ancf_return"]) == 0
    assert files[0].stat().st_mtime_ns == t0


def test_full_sensitivity_counts_outcomes_that_move_under_a_perturbation(tmp_path):
    """``benchmarks/full_sensitivity.py``: the full model is re-run at every stored point with the
    override applied; an override that changes nothing (mu at its design value) flips nothing
    where the stored full outcome is the model's, and a stored outcome made wrong on purpose
    counts as one flip, reported with the stored reduced outcome beside it."""
    import full_sensitivity as fs

    def row(i, full):
        return {"gripper": "conv_cups", "index": i, "dv_zs": -0.5, "dv_ys": 0.3, "phi_e_deg": 0.0,
                "full_outcome": full, "full_mode": None, "reduced_outcome": "success", "reduced_mode": None}
    src = tmp_path / "fid.json"
    src.write_text(json.dumps({"meta": {"seed": 3, "phi_s_deg": 70.0, "lip_elements": 4},
                               "rows": [row(0, "success"), row(1, "v_failure")], "summary": {}}))
    out = tmp_path / "sens"
    assert fs.main(["--from", str(src), "--override", "surface:contact.mu=0.3", "--workers", "1", "--out", str(out)]) == 0
    d = json.loads(out.with_suffix(".json").read_text())
    assert d["n"] == 2 and d["flips"] == 1
    (f,) = d["sets"][0]["flips"]
    assert f["index"] == 1 and f["stored"] == "v_failure" and f["perturbed"] == "success" and f["reduced"] == "success"


def test_reference_convergence_counts_the_three_way_agreement(tmp_path):
    """``benchmarks/reference_convergence.py`` on two hand-made runs over the same four points:
    the fine and coarse references differ at one point, the reduced model at another; the
    counts, the split point and the side the reduced model takes follow by hand."""
    import reference_convergence as rcv

    def run(path, full, reduced=("success", "success", "v_failure", "success")):
        rows = [{"gripper": "md_gripper", "index": i, "dv_zs": -0.1 * i, "dv_ys": 0.2, "phi_e_deg": 1.0,
                 "full_outcome": f, "full_mode": "m", "reduced_outcome": r, "reduced_mode": "m"}
                for i, (f, r) in enumerate(zip(full, reduced))]
        path.write_text(json.dumps({"meta": {"seed": 47, "phi_s_deg": 70.0, "lip_elements": 0},
                                    "rows": rows, "summary": {}}))
        return path
    fine = run(tmp_path / "fine.json", ("success", "success", "success", "success"))
    coarse = run(tmp_path / "coarse.json", ("success", "success", "success", "v_failure"))
    out = tmp_path / "rc"
    assert rcv.main(["--fine", str(fine), "--coarse", str(coarse), "--out", str(out)]) == 0
    g = json.loads(out.with_suffix(".json").read_text())["groups"]["overall"]
    assert (g["reduced_vs_fine"]["agree"], g["reduced_vs_coarse"]["agree"], g["coarse_vs_fine"]["agree"]) == (3, 2, 3)
    assert g["reduced_vs_fine_where_references_agree"] == {**g["reduced_vs_fine_where_references_agree"], "agree": 2, "n": 3}
    assert (g["split_points"], g["reduced_sides_with_fine"], g["reduced_sides_with_coarse"]) == (1, 1, 0)
    assert "| 47 | md_gripper | 3 |" in out.with_suffix(".md").read_text()
    assert rcv.main(["--fine", str(tmp_path / "missing.json"), "--coarse", str(coarse)]) == 2


def test_rerun_full_logs_resumes_and_judges_a_variant_against_the_new_reference(tmp_path):
    """``--rerun-full``: both fidelities re-run at every stored row into an append-only log, the
    stored disagreement's full impact first; a re-start runs nothing more, a torn last line is
    skipped, a log of another model version is refused. The stored full outcome of row 1 is
    wrong on purpose (the same nominal Conv-Cups impact as row 0, which holds), so the re-run must
    change it and count the stored disagreement as agreeing now. ``--model`` with a dynamic phase
    ended after 5 ms judges a variant that cannot hold: 0 of 2 against the default's 2."""
    def row(i, full):
        return {"gripper": "conv_cups", "index": i, "dv_zs": -0.5, "dv_ys": 0.3, "phi_e_deg": 0.0,
                "full_outcome": full, "full_mode": "?", "reduced_outcome": "success", "reduced_mode": "held"}
    src = tmp_path / "fid.json"
    src.write_text(json.dumps({"meta": {"seed": 3, "phi_s_deg": 70.0, "lip_elements": 4},
                               "rows": [row(0, "success"), row(1, "a_failure")], "summary": {}}))
    log = tmp_path / "log.jsonl"
    done = fa.rerun_full([src], log, workers=1, progress=False)
    ids = [json.loads(line)["point_id"] for line in log.read_text().splitlines()]
    assert ids == ["conv_cups/000/reduced-seed3", "conv_cups/001/reduced-seed3", "conv_cups/001/full-seed3",
                   "conv_cups/000/full-seed3"]
    assert {done[i]["outcome"] for i in ids} == {"success"}
    rs = fa.rerun_summary([src], done)
    (st,) = rs["sources"]
    assert (st["dis_n"], st["dis_now_agree"], st["agree_done"], st["agree_now_disagree"]) == (1, 1, 1, 0)
    assert st["estimate"] == 2 and rs["sample"] == 1 and rs["flip_rate"] == 0.0 and rs["classes"] == {}
    assert [(c["index"], c["full_stored"], c["full_now"]) for c in rs["changed"]] == [(1, "a_failure", "success")]

    with open(log, "a") as fh:
        fh.write('{"point_id": "torn')                              # a killed run's last line
    assert fa._read_log(log) == done
    fa.rerun_full([src], log, workers=1, progress=False)
    assert len(log.read_text().splitlines()) == 5                     # nothing re-run

    model = _short_dynamic_phase_model(tmp_path)
    v = fa.variant_against_rerun([src], done, model, workers=1)
    assert (v["n"], v["default"], v["variant"], v["rerun_n"]) == (2, 2, 0, 2)
    assert len(v["changed"]) == 2 and all(c["full"] == "success" for c in v["changed"])

    other = tmp_path / "other.jsonl"
    other.write_text(json.dumps(dict(done[ids[0]], model_version="impact-0.0.0")) + "\n")
    with pytest.raises(SystemExit):
        fa.rerun_full([src], other, workers=1, progress=False)
