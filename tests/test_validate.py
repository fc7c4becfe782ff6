"""The validation tools (cupmech.validate, ``cupmech validate``): agreement statistics, the
validation set, re-checks and re-runs of stored runs, maps, reference convergence, the full
model's sensitivity and the lip replay.

Kinds of test (kept apart by name):
* ``test_closed_form_*`` - statistics of the agreement report against hand-computed values;
* ``test_set_*``         - the validation set's design (Latin hypercube, box, determinism);
* ``test_cli_*``         - one ``cupmech validate`` run per tool on tiny inputs (the test-only
  fake simulator where an impact is needed) and the bad-input contract;
* the rest run the impact model on a few stored points.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from study_helpers import FAKE_SPEC

from cupmech.cli.main import main
from cupmech.errors import CupmechInputError
from cupmech.validate import maps, points, stats
from cupmech.validate.recheck import reduced_recheck, refine_disagreements
from cupmech.validate.rerun import rerun_full, rerun_summary, variant_against_rerun


# ----------------------------------------------------------------------------- closed forms
def _row(red, full, red_mode="m", full_mode="m", **metrics):
    r = {"gripper": "g", "index": 0, "dv_zs": -0.5, "dv_ys": 0.0, "phi_e_deg": 0.0,
         "reduced_outcome": red, "full_outcome": full, "reduced_mode": red_mode, "full_mode": full_mode}
    for k in stats.METRICS:
        r[f"reduced_{k}"] = metrics.get(f"reduced_{k}")
        r[f"full_{k}"] = metrics.get(f"full_{k}")
    return r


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
    r = stats.robust_agreement(rows, ec, sc)
    assert (r["points"], r["of"]) == (2, 4)
    assert (r["overall"]["n"], r["overall"]["outcome_agree"]) == (2, 2)
    assert stats.robust_agreement(rows, None, sc) is None


def test_closed_form_refinement_rows_pair_coarse_and_fine():
    rows = [dict(_row("success", "v_failure", reduced_peak_normal_force_N=1.0, full_peak_normal_force_N=2.0),
                 index=i, reduced_wall_time_s=0.1, full_wall_time_s=1.0) for i in (0, 1)]
    tasks = [{"_gripper": "g", "_index": 1, "point_id": "p1"}]
    results = {"p1": {"outcome": "a_failure", "mode": "no_seal", "peak_normal_force_N": 3.0}}
    (c,) = stats.refinement_rows(rows, tasks, results, "reduced", keep_full=True)
    assert (c["index"], c["coarse_outcome"], c["fine_outcome"], c["full_outcome"]) == (1, "success", "a_failure", "v_failure")
    assert (c["coarse_peak_normal_force_N"], c["fine_peak_normal_force_N"]) == (1.0, 3.0)
    (c,) = stats.refinement_rows(rows, tasks, results, "full")
    assert c["coarse_outcome"] == "v_failure" and "full_outcome" not in c


def test_closed_form_agreement_confusion_and_metrics():
    rows = [_row("success", "success", reduced_peak_normal_force_N=110.0, full_peak_normal_force_N=100.0,
                 reduced_min_pressure_Pa=-50e3, full_min_pressure_Pa=-40e3),
            _row("success", "v_failure", "held", "peel"),
            _row("a_failure", "a_failure", "no_seal", "collision", reduced_peak_normal_force_N=90.0,
                 full_peak_normal_force_N=100.0),
            _row("v_failure", "v_failure", "bounce", "bounce")]
    a = stats.agreement(rows)
    assert (a["n"], a["outcome_agree"], a["mode_agree"]) == (4, 3, 2)
    cm = stats.confusion(rows)
    assert cm["success"]["success"] == 1 and cm["success"]["v_failure"] == 1
    assert cm["a_failure"]["a_failure"] == 1 and cm["v_failure"]["v_failure"] == 1
    assert sum(sum(r.values()) for r in cm.values()) == 4
    m = stats.metric_differences(rows)
    assert m["peak_normal_force_N"]["n"] == 2                      # the disagreeing row is left out
    assert m["peak_normal_force_N"]["median_abs"] == pytest.approx(0.1)
    assert m["peak_normal_force_N"]["median_signed"] == pytest.approx(0.0)
    assert m["min_pressure_Pa"]["median_signed"] == pytest.approx(-10e3)
    assert m["seal_time_s"]["n"] == 0 and m["seal_time_s"]["median_abs"] is None


def test_closed_form_map_fidelity_windows_rectangles_and_differing_cells():
    # synthetic outcomes on the lattice of cupmech.validate.maps: the full model's window is 5 deg
    # wider below and its velocity lattice has one peel in the corner (-1.6, -1.5) m/s
    mf = maps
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


def test_closed_form_quantile_is_linear_between_order_statistics():
    assert stats.quantile([4.0, 1.0, 3.0, 2.0], 0.25) == pytest.approx(1.75)
    assert stats.quantile([4.0, 1.0, 3.0, 2.0], 0.5) == pytest.approx(2.5)
    assert stats.quantile([7.0], 0.9) == 7.0
    assert stats.quantile([], 0.5) is None


def test_closed_form_categories_and_summary_of_a_hand_made_table():
    # MD: 3 peels the full model has where the reduced one holds, 1 the other way round, 2 agreeing;
    # Conv: 2 bounces where the reduced model holds, 1 agreeing
    def row(g, red, full, wall):
        (ro, rm), (fo, fm) = red.split("/"), full.split("/")
        return dict(_row(ro, fo, rm, fm), gripper=g, reduced_wall_time_s=wall, full_wall_time_s=10 * wall)
    rows = ([row("md", "success/held", "v_failure/peel", 1.0)] * 3 + [row("md", "a_failure/no_seal", "success/held", 2.0)]
            + [row("md", "success/held", "success/held", 3.0)] * 2
            + [row("conv", "success/held", "v_failure/bounce", 4.0)] * 2 + [row("conv", "v_failure/peel", "v_failure/bounce", 5.0)])
    assert stats.categories(rows) == [
        {"gripper": "md", "reduced": "success/held", "full": "v_failure/peel", "count": 3},
        {"gripper": "conv", "reduced": "success/held", "full": "v_failure/bounce", "count": 2},
        {"gripper": "md", "reduced": "a_failure/no_seal", "full": "success/held", "count": 1}]
    s = stats.summarise(rows)
    assert stats.summary_grippers(s) == ["conv", "md"]
    assert (s["overall"]["agreement"]["n"], s["overall"]["agreement"]["outcome_agree"]) == (9, 3)
    assert (s["md"]["agreement"]["outcome_agree"], s["conv"]["agreement"]["outcome_agree"]) == (2, 1)
    assert s["conv"]["agreement"]["mode_agree"] == 0                   # the outcome agrees, the mode not
    assert s["md"]["outcomes"]["full"] == {"success": 3, "v_failure": 3, "a_failure": 0, "diverged": 0}
    # md reduced wall times 1, 1, 1, 2, 3, 3 s: median 1.5, quartiles 1 and 2.75
    w = s["md"]["wall_time_s"]["reduced"]
    assert (w["median"], w["q1"], w["q3"], w["max"]) == pytest.approx((1.5, 1.0, 2.75, 3.0))
    assert s["md"]["wall_time_s"]["full"]["median"] == pytest.approx(15.0)
    assert len(s["disagreements"]) == 6
    assert stats.pct(s["overall"]["agreement"]) == "3/9 (33.3 %)"


def _stored_run(tmp_path, full, reduced=None, gripper="conv_cups", name="fid.json", holdout=None):
    """An agreement run's JSON with one row per stored full outcome (seed 3, phi_s 70 deg)."""
    reduced = reduced or ["success"] * len(full)
    rows = [{"gripper": gripper, "index": i, "dv_zs": -0.5, "dv_ys": 0.3, "phi_e_deg": 0.0, "full_outcome": f,
             "full_mode": "m", "reduced_outcome": r, "reduced_mode": "m"} for i, (f, r) in enumerate(zip(full, reduced))]
    summary = {"holdout": {"sets": [{"seed": 5, "rows": holdout}]}} if holdout else {}
    p = tmp_path / name
    p.write_text(json.dumps({"meta": {"seed": 3, "phi_s_deg": 70.0, "lip_elements": 4}, "rows": rows,
                             "summary": summary}))
    return p


def test_closed_form_rerun_summary_estimates_from_the_finished_prefix_of_the_random_order(tmp_path):
    """Rows 0-2 agree as stored, row 3 is a stored disagreement (re-run reduced: success against
    the stored full v_failure). The stored disagreement is re-run and now agrees; of the agreeing
    rows, taken in the re-run's fixed random order (seed 0), the first is re-run and flipped and
    the third is re-run too (prioritised) while the second is not: the sample is the prefix
    before the first missing row, 1 row with 1 flip, so the one agreeing row not re-run is
    expected to flip too: estimate = (1 + 2 - 1) + 1 * (1 - 1) = 2 of 4."""
    import random

    from cupmech.validate.rerun import rerun_summary

    src = _stored_run(tmp_path, ["success", "success", "success", "v_failure"])
    rec = lambda pid, outcome: {"point_id": pid, "outcome": outcome, "mode": "m"}  # noqa: E731
    done = {f"conv_cups/{i:03d}/reduced-seed3": rec(f"conv_cups/{i:03d}/reduced-seed3", "success") for i in range(4)}
    order = [f"conv_cups/{i:03d}/full-seed3" for i in range(3)]
    random.Random(0).shuffle(order)
    done[order[0]] = rec(order[0], "v_failure")
    done[order[2]] = rec(order[2], "success")
    done["conv_cups/003/full-seed3"] = rec("conv_cups/003/full-seed3", "success")
    rs = rerun_summary([src], done)
    (st,) = rs.sources
    assert (st["n"], st["finished"], st["dis_n"], st["dis_done"], st["dis_now_agree"]) == (4, 3, 1, 1, 1)
    assert (st["agree_done"], st["agree_now_disagree"]) == (2, 1)
    assert (rs.sample, rs.sample_flips, rs.flip_rate) == (1, 1, 1.0)
    assert st["estimate"] == pytest.approx(2.0)
    assert rs.classes == {"conv_cups: full v_failure/m, reduced success/m": 1}
    assert [c["full_now"] for c in rs.changed] == ["v_failure", "success"]
    assert len(rs.to_pandas()) == 1
    del done["conv_cups/001/reduced-seed3"]
    with pytest.raises(CupmechInputError, match="lacks reduced rows"):
        rerun_summary([src], done)


def test_closed_form_full_rerun_comparison_counts_the_changed_full_rows(tmp_path):
    """The re-run full model against the stored full rows, at the rows re-run: of the stored
    full outcomes success, success, success, v_failure (rows 0-3), rows 0, 2 and 3 are re-run
    as success, success (mode changed), success: 2 of 3 outcomes agree, 1 of 3 with the mode;
    row 3 changed outcome, row 2 only its mode; the peak force moved by 1 % on the two agreeing
    rows."""
    from cupmech.validate.rerun import full_rerun_comparison

    src = _stored_run(tmp_path, ["success", "success", "success", "v_failure"])
    d = json.loads(src.read_text())
    for r in d["rows"]:
        r["full_peak_normal_force_N"] = 100.0
    src.write_text(json.dumps(d))
    done = {}
    for i, mode in ((0, "m"), (2, "other"), (3, "held")):
        pid = f"conv_cups/{i:03d}/full-seed3"
        done[pid] = {"point_id": pid, "outcome": "success", "mode": mode, "wall_time_s": 1.0,
                     "peak_normal_force_N": 101.0}
    fc = full_rerun_comparison([src], done)
    assert fc.n == 3 and (fc.agreement["outcome_agree"], fc.agreement["mode_agree"]) == (2, 1)
    assert [r["index"] for r in fc.changed] == [3] and [r["index"] for r in fc.mode_changed] == [2]
    assert fc.confusion["v_failure"]["success"] == 1 and fc.confusion["success"]["success"] == 2
    m = fc.metrics["peak_normal_force_N"]
    assert m["n"] == 2 and m["median_abs"] == pytest.approx(0.01)
    assert len(fc.to_pandas()) == 3 and "re-run full model" in fc.text()


def _count_runs(monkeypatch) -> list:
    """The point ids of every call of :func:`cupmech.validate.points.run_tasks` from now on, one list a call."""
    ran, run_tasks = [], points.run_tasks

    def counting(todo, *a, **kw):
        ran.append([t["point_id"] for t in todo])
        return run_tasks(todo, *a, **kw)

    monkeypatch.setattr(points, "run_tasks", counting)
    return ran


def test_closed_form_logged_run_resumes_from_a_tiny_log(tmp_path, monkeypatch):
    """A log holding one of three finished impacts and a torn last line (a killed run's): the
    resumed run simulates the two others only, appends them, and the log then holds all three."""
    tasks = points.make_tasks([(-0.5, 0.3, 0.0), (-0.6, 0.0, 5.0), (-0.7, 0.1, -5.0)], ("md_gripper.toml",),
                              fidelities=("reduced",), simulator=FAKE_SPEC)
    first = points.run_tasks(tasks[:1], workers=1, progress=False)
    log = tmp_path / "log.jsonl"
    log.write_text(json.dumps(first["md_gripper/000/reduced"]) + "\n" + '{"point_id": "md_gri')
    done = points.read_log(log)
    assert list(done) == ["md_gripper/000/reduced"]
    ran = _count_runs(monkeypatch)
    points.run_logged(tasks, log, done, workers=1, progress=False)
    assert ran == [["md_gripper/001/reduced", "md_gripper/002/reduced"]]
    assert sorted(points.read_log(log)) == ["md_gripper/000/reduced", "md_gripper/001/reduced", "md_gripper/002/reduced"]
    assert points.read_log(log) == done
    points.run_logged(tasks, log, done, workers=1, progress=False)
    assert len(ran) == 1                                                  # nothing left to run


# ----------------------------------------------------------------------------- validation set
def test_set_is_a_latin_hypercube_in_the_box():
    n = 64
    pts = np.array(points.validation_set(n, seed=3))
    lo, hi = np.array(points.BOX_LO), np.array(points.BOX_HI)
    assert pts.shape == (n, 3)
    assert np.all(pts >= lo) and np.all(pts <= hi)
    strata = np.floor((pts - lo) / (hi - lo) * n).astype(int)
    for d in range(3):                     # one point in each of the n strata of every dimension
        assert sorted(strata[:, d].tolist()) == list(range(n))
    assert np.array_equal(pts, np.array(points.validation_set(n, seed=3)))
    assert not np.array_equal(pts, np.array(points.validation_set(n, seed=4)))
    with pytest.raises(CupmechInputError):
        points.validation_set(1)


def test_set_tasks_carry_the_full_models_element_count():
    tasks = points.make_tasks(points.validation_set(4), ("conv_cups.toml",), lip_elements=4)
    assert len(tasks) == 8 and len({t["point_id"] for t in tasks}) == 8
    for t in tasks:
        if t["fidelity"] == "full":
            assert t["overrides"] == {"model:lip.elements": 4}
        else:
            assert t["overrides"] is None
        assert t["phi_s"] == pytest.approx(math.radians(70.0))


# ----------------------------------------------------------------------------- command line
def _cli(argv, capsys):
    """``cupmech validate ARGV --json``: (exit code, parsed stdout or None, stderr)."""
    code = main(["validate", *argv, "--json"])
    cap = capsys.readouterr()
    return code, (json.loads(cap.out) if code == 0 else None), cap.err


def test_cli_agreement_runs_renders_and_rechecks_a_tiny_set(tmp_path, capsys):
    """Two points per gripper with the fake simulator: the rows are the validation set's points,
    the agreement is the count of equal outcomes in them; ``--render`` rewrites the report of the
    stored run, ``--reduced-against`` re-runs the reduced model against it (the same fake model:
    nothing changes) and ``--refine-disagreements`` finds nothing to refine."""
    out = tmp_path / "fid"
    code, d, _ = _cli(["agreement", "--n", "2", "--seed", "4", "--workers", "1", "--no-characteristic",
                       "--element-check", "1", "--simulator", FAKE_SPEC, "--out", str(out)], capsys)
    assert code == 0 and d["files"] == [str(out.with_suffix(".json")), str(out.with_suffix(".md"))]
    assert [(r["gripper"], r["dv_zs"]) for r in d["rows"]] == [
        (g, p[0]) for g in ("conv_cups", "md_gripper") for p in points.validation_set(2, 4)]
    agree = sum(r["reduced_outcome"] == r["full_outcome"] for r in d["rows"])
    assert d["summary"]["overall"]["agreement"]["outcome_agree"] == agree
    assert d["element_check"]["agreement"]["n"] == 2 and d["meta"]["model_version"] == "fake-1"
    stored = json.loads(out.with_suffix(".json").read_text())
    assert [r["full_outcome"] for r in stored["rows"]] == [r["full_outcome"] for r in d["rows"]]
    out.with_suffix(".md").unlink()
    code, r, _ = _cli(["agreement", "--render", str(out.with_suffix(".json"))], capsys)
    assert code == 0 and "## Outcome agreement" in out.with_suffix(".md").read_text()
    assert out.with_suffix(".json").read_text() == json.dumps(stored, indent=1)
    code, rc, _ = _cli(["agreement", "--reduced-against", str(out.with_suffix(".json")), "--workers", "1",
                        "--simulator", FAKE_SPEC], capsys)
    assert code == 0 and rc["sets"][0]["agreement"]["outcome_agree"] == agree and rc["sets"][0]["changed"] == []
    code, rf, _ = _cli(["agreement", "--refine-disagreements", str(out.with_suffix(".json")), "--workers", "1",
                        "--simulator", FAKE_SPEC], capsys)
    assert code == 0 and len(rf["rows"]) == 4 - agree


def _no_walls(rows):
    return [{k: v for k, v in r.items() if "wall" not in k} for r in rows]


def test_cli_agreement_resumes_an_interrupted_run(tmp_path, capsys, monkeypatch):
    """Point 3 of the seed-6 set (dv_zs -0.049 m/s) makes the fake simulator fail
    (``CUPMECH_FAKE_FAIL``): the run stops there with the six impacts before it in
    ``OUT.partial.jsonl`` and no ``OUT.json``. The re-run simulates point 3's two impacts and the
    one whose logged record has another task fingerprint (never reused), writes the rows of an
    uninterrupted run and removes the log."""
    argv = ["agreement", "--n", "4", "--seed", "6", "--grippers", "conv_cups.toml", "--workers", "1",
            "--no-characteristic", "--simulator", FAKE_SPEC]
    out = tmp_path / "fid"
    monkeypatch.setenv("CUPMECH_FAKE_FAIL", "1")
    with pytest.raises(RuntimeError, match="conv_cups/003/reduced"):
        main(["validate", *argv, "--out", str(out)])
    log = points.partial_log(out)
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    assert [x["point_id"] for x in lines] == [f"conv_cups/{i:03d}/{f}" for i in range(3) for f in ("reduced", "full")]
    assert not out.with_suffix(".json").exists()
    lines[0]["task_key"] = "0" * 16
    log.write_text("".join(json.dumps(x) + "\n" for x in lines))
    monkeypatch.delenv("CUPMECH_FAKE_FAIL")
    ran = _count_runs(monkeypatch)
    code, d, err = _cli([*argv, "--out", str(out)], capsys)
    assert code == 0 and ran == [["conv_cups/000/reduced", "conv_cups/003/reduced", "conv_cups/003/full"]]
    assert "resuming: 5 of 8 impacts already in" in err and not log.exists()
    code, clean, _ = _cli([*argv, "--out", str(tmp_path / "clean")], capsys)
    assert _no_walls(d["rows"]) == _no_walls(clean["rows"])


@pytest.mark.parametrize("argv, field", [
    (["--n", "1"], "--n: must be an integer in [2, 100000]"),
    (["--lip-elements", "1"], "--lip-elements: must be 0 (design file) or an integer in [2, 64]"),
    (["--phi-s", "200"], "--phi-s"),
    (["--workers", "0"], "--workers: must be an integer in [1, 1024]"),
    (["--render", "missing.json"], "--render: no such file"),
])
def test_cli_agreement_bad_argument_one_line_exit_2(tmp_path, capsys, argv, field):
    with pytest.raises(SystemExit) as ex:
        main(["validate", "agreement", *argv, "--out", str(tmp_path / "fid")])
    err = capsys.readouterr().err
    assert ex.value.code == 2 and field in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, field", [
    (["--holdout-seeds", "3"], "--holdout-seeds: 3 is the main set's seed"),
    (["--element-check", "5", "--n", "4"], "--element-check: must be in [0, --n = 4]"),
    (["--log", "x.jsonl"], "--log: only with --rerun-full"),
    (["--grippers", "nope.toml"], "--grippers: no such design file nope.toml"),
])
def test_cli_agreement_bad_combination_one_line_exit_2(tmp_path, capsys, argv, field):
    code = main(["validate", "agreement", *argv, "--out", str(tmp_path / "fid")])
    err = capsys.readouterr().err
    assert code == 2 and field in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_cli_maps_and_scan_give_the_fake_models_windows_and_rectangles(tmp_path, capsys):
    """The fake simulator's regions at phi_s = 70 deg, (dv_ys, dv_zs) = (0.3, -0.5) m/s: MD-Gripper
    succeeds for phi_e in [-20, 31] deg (scan: -20..30), Conv-Cups in [-6, 22] deg (-5..20); on the
    velocity lattice the MD-Gripper holds for dv_zs in [-1.094, -0.15] m/s and dv_ys in [-0.35,
    0.75 + 0.1 dv_zs] m/s: dv_zs -1.0..-0.2 x dv_ys -0.25..0.5. Its full model is its reduced one at
    the design's alpha_w, so the maps agree on every cell; ``--reduced-against`` keeps them."""
    code, d, _ = _cli(["maps", "--workers", "1", "--simulator", FAKE_SPEC, "--out", str(tmp_path / "map")], capsys)
    md = d["summary"]["md_gripper"]
    assert code == 0 and md["agree"] == md["n"] == 134 and d["summary"]["conv_cups"]["agree"] == 134
    assert md["full"]["attitude_window_deg"] == pytest.approx([-20.0, 30.0])
    assert d["summary"]["conv_cups"]["reduced"]["attitude_window_deg"] == pytest.approx([-5.0, 20.0])
    assert md["reduced"]["rectangle"] == pytest.approx({"dv_zs_min": -1.0, "dv_zs_max": -0.2, "dv_ys_min": -0.25,
                                                         "dv_ys_max": 0.5})
    assert "cupmech validate maps --phi-s 70" in (tmp_path / "map.md").read_text()
    assert sorted(f.name for f in tmp_path.iterdir()) == ["map.json", "map.md"]           # the resume log removed
    code, r, _ = _cli(["maps", "--workers", "1", "--simulator", FAKE_SPEC, "--reduced-against",
                       str(tmp_path / "map.json")], capsys)
    assert code == 0 and r["summary"]["md_gripper"]["agree"] == 134 and r["files"] == []
    code, s, _ = _cli(["scan", "--simulator", FAKE_SPEC, "--out", str(tmp_path / "scan.json")], capsys)
    assert code == 0 and s["summary"]["md_gripper.toml"]["attitude_window_deg"] == pytest.approx([-20.0, 30.0])
    assert s["summary"]["md_gripper.toml"]["rectangle"] == md["reduced"]["rectangle"]
    assert len(s["attitude"]) == 2 * 17 and len(s["velocity"]) == 2 * 117
    assert json.loads((tmp_path / "scan.json").read_text())["summary"] == s["summary"]
    with pytest.raises(SystemExit) as ex:
        main(["validate", "maps", "--phi-s", "95"])
    assert ex.value.code == 2 and "--phi-s" in capsys.readouterr().err
    assert main(["validate", "maps", "--model", str(tmp_path / "map.json")]) == 2
    assert "--model: only with --reduced-against" in capsys.readouterr().err


def test_cli_sensitivity_counts_the_fake_full_models_flips(tmp_path, capsys):
    """The fake full model's lower MD attitude edge is -20 deg (60 deg - alpha_w) / 30 deg: at
    alpha_w = 0.9 rad (51.6 deg) -5.6 deg, so the stored full success at phi_e = -10 deg flips to
    an attitude failure and the one at 0 deg does not."""
    src = _stored_run(tmp_path, ["success", "success"], gripper="md_gripper")
    d = json.loads(src.read_text())
    d["rows"][0]["phi_e_deg"] = -10.0
    src.write_text(json.dumps(d))
    code, r, _ = _cli(["sensitivity", "--from", str(src), "--override", "md_gripper:wheel.alpha_w=0.9",
                       "--workers", "1", "--simulator", FAKE_SPEC, "--out", str(tmp_path / "sens")], capsys)
    assert code == 0 and (r["n"], r["flips"]) == (2, 1)
    (f,) = r["sets"][0]["flips"]
    assert (f["index"], f["stored"], f["perturbed"]) == (0, "success", "a_failure")
    assert r["overrides"] == {"md_gripper:wheel.alpha_w": 0.9, "model:lip.elements": 4}
    assert "1/2 = 50.0 % flip" in (tmp_path / "sens.md").read_text()
    assert main(["validate", "sensitivity", "--from", str(src), "--override", "surface:contact.mu"]) == 2
    assert "--override: needs KEY=NUMBER" in capsys.readouterr().err


def test_reference_convergence_counts_the_three_way_agreement(tmp_path):
    """``cupmech validate convergence`` on two hand-made runs over the same four points:
    the fine and coarse references differ at one point, the reduced model at another; the
    counts, the split point and the side the reduced model takes follow by hand."""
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
    assert main(["validate", "convergence", "--fine", str(fine), "--coarse", str(coarse), "--out", str(out)]) == 0
    g = json.loads(out.with_suffix(".json").read_text())["groups"]["overall"]
    assert (g["reduced_vs_fine"]["agree"], g["reduced_vs_coarse"]["agree"], g["coarse_vs_fine"]["agree"]) == (3, 2, 3)
    assert g["reduced_vs_fine_where_references_agree"] == {**g["reduced_vs_fine_where_references_agree"], "agree": 2, "n": 3}
    assert (g["split_points"], g["reduced_sides_with_fine"], g["reduced_sides_with_coarse"]) == (1, 1, 0)
    assert "| 47 | md_gripper | 3 |" in out.with_suffix(".md").read_text()
    with pytest.raises(SystemExit) as ex:
        main(["validate", "convergence", "--fine", str(tmp_path / "missing.json"), "--coarse", str(coarse)])
    assert ex.value.code == 2



# ----------------------------------------------------------------------------- impact model on stored points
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
    rc = reduced_recheck(src, workers=1)
    main_set, ind = rc.sets
    assert main_set["main"] and not ind["main"]
    assert main_set["agreement"]["n"] == 2 and main_set["agreement"]["outcome_agree"] == 1
    assert [r["index"] for r in main_set["disagreements"]] == [1] and main_set["changed"] == []
    assert ind["agreement"]["outcome_agree"] == 1
    assert [r["reduced_outcome"] for r in ind["changed"]] == ["v_failure"]
    assert rc.independent == {"n": 1, "outcome_agree": 1}
    assert rc.source_model_version == "stored" and rc.model_version.startswith("impact-")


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
    assert reduced_recheck(src, workers=1).sets[0]["agreement"]["outcome_agree"] == 1
    rc = reduced_recheck(src, workers=1, model=model)
    assert rc.sets[0]["agreement"]["outcome_agree"] == 0 and rc.reduced_model_file == str(model)
    with pytest.raises(SystemExit) as ex:
        main(["validate", "agreement", "--reduced-against", str(src), "--model", str(tmp_path / "missing.toml")])
    assert ex.value.code == 2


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
    (r,) = refine_disagreements(src, workers=1).rows
    assert r["index"] == 1
    assert r["design_elements_outcome"] == r["half_step_outcome"] == "success"
    assert r["reference_robust"] is False



def test_lip_replay_records_the_full_cup_and_replays_the_reduced_lips(tmp_path):
    """``cupmech validate replay``: one Conv-Cups impact at the paper's nominal condition (both
    fidelities hold it) is recorded with the full model (every step, into the cache) and the
    reduced lips are replayed along both cups' trajectories. Both seal in the replay as in the
    full model, the lips' normal force stays within 3 N rms of the ANCF lips' (mean 10-30 N while
    sealed), and a second call reuses the recording (nothing is re-run)."""
    def row(i):
        return {"gripper": "conv_cups", "index": i, "dv_zs": -0.5, "dv_ys": 0.3, "phi_e_deg": 0.0,
                "full_outcome": "v_failure", "full_mode": None, "reduced_outcome": "success", "reduced_mode": None}
    src = tmp_path / "fid.json"
    src.write_text(json.dumps({"meta": {"seed": 3, "phi_s_deg": 70.0, "lip_elements": 4}, "rows": [row(0)],
                               "summary": {}}))
    cache, out = tmp_path / "cache", tmp_path / "replay"
    assert main(["validate", "replay", "--from", str(src), "--cache", str(cache), "--workers", "1",
                 "--out", str(out)]) == 0
    files = sorted(cache.glob("*.npz"))
    assert [f.name for f in files] == ["3_conv_cups_000.npz"]
    s = json.loads(out.with_suffix(".json").read_text())["summary"]
    assert s["impacts"] == 1 and s["samples"] > 100
    assert s["seal_mismatch_steps"] <= 0.02 * s["seal_steps"]
    assert 10.0 < s["force_N"]["full_mean"] < 30.0 and s["force_N"]["err_rms"] < 3.0
    t0 = files[0].stat().st_mtime_ns
    assert main(["validate", "replay", "--from", str(src), "--cache", str(cache), "--workers", "1",
                    "--override", "model:reduced_lip.pressure_centre=0.6"]) == 0
    assert files[0].stat().st_mtime_ns == t0


def test_cli_replay_of_a_recorded_aligned_sealed_cup(tmp_path, capsys):
    """A recorded cup (the cache file the recording writes) held still, aligned, 1 mm past the
    surface, sealed under 20 kPa for 50 steps, its ANCF lips pushing 5 N each with 0.1 N m about
    their origins: every step after the first is compared (49), the full lips' mean force is 10 N
    and their moment about the mouth centre 200 N mm, the aligned reduced cup's moment is zero
    by symmetry, it stays sealed, and the chamber of neither grows. The cache is used as it is
    (nothing is recorded)."""
    from cupmech.validate import replay as rp

    src = _stored_run(tmp_path, ["success"])
    p = rp.select_points([src], "all", 0, 1)[0]
    cache = tmp_path / "cache"
    cache.mkdir()
    n, col = 50, {k: i for i, k in enumerate(rp.KEYS)}
    B = np.zeros((n, len(rp.KEYS)))
    B[:, col["cy"]], B[:, col["gauge"]], B[:, col["sealed"]], B[:, col["volume"]] = -1e-3, -20e3, 1.0, 2e-6
    B[:, col["lip_fn_pos"]] = B[:, col["lip_fn_neg"]] = 5.0
    B[:, col["lip_m0_pos"]] = B[:, col["lip_m0_neg"]] = 0.1
    f = rp.cache_file(p, cache)
    np.savez(f, cups=np.array(["front/fixed"]), point=json.dumps(p), outcome="success", t=np.arange(n) * 1e-4,
             **{"c_front/fixed": B})
    t0 = f.stat().st_mtime_ns
    code, d, _ = _cli(["replay", "--from", str(src), "--select", "all", "--cache", str(cache), "--out",
                       str(tmp_path / "replay")], capsys)
    s = d["summary"]
    assert code == 0 and (s["impacts"], s["samples"], s["seal_steps"], s["seal_mismatch_steps"]) == (1, 49, 49, 0)
    assert s["force_N"]["full_mean"] == pytest.approx(10.0) and s["moment_Nmm"]["full_abs_mean"] == pytest.approx(200.0)
    assert s["moment_Nmm"]["err_mean"] == pytest.approx(-200.0)
    assert s["chamber"]["growth_ratio_p10_50_90"] == pytest.approx([1.0, 1.0, 1.0])
    assert set(s["chamber"]) == {"volume_ratio_p10_50_90", "growth_ratio_p10_50_90", "n"}
    assert d["openings"] == [] and f.stat().st_mtime_ns == t0 and sorted(cache.iterdir()) == [f]
    assert "- impacts 1, compared steps 49" in (tmp_path / "replay.md").read_text()
    assert main(["validate", "replay", "--from", str(src), "--cache", str(cache), "--override", "reduced_lip.x=1"]) == 2
    assert "--override: needs model:SECTION.KEY=VALUE" in capsys.readouterr().err


def test_full_sensitivity_counts_outcomes_that_move_under_a_perturbation(tmp_path):
    """``cupmech validate sensitivity``: the full model is re-run at every stored point with the
    override applied; an override that changes nothing (mu at its design value) flips nothing
    where the stored full outcome is the model's, and a stored outcome made wrong on purpose
    counts as one flip, reported with the stored reduced outcome beside it."""
    def row(i, full):
        return {"gripper": "conv_cups", "index": i, "dv_zs": -0.5, "dv_ys": 0.3, "phi_e_deg": 0.0,
                "full_outcome": full, "full_mode": None, "reduced_outcome": "success", "reduced_mode": None}
    src = tmp_path / "fid.json"
    src.write_text(json.dumps({"meta": {"seed": 3, "phi_s_deg": 70.0, "lip_elements": 4},
                               "rows": [row(0, "success"), row(1, "v_failure")], "summary": {}}))
    out = tmp_path / "sens"
    assert main(["validate", "sensitivity", "--from", str(src), "--override", "surface:contact.mu=0.3",
                 "--workers", "1", "--out", str(out)]) == 0
    d = json.loads(out.with_suffix(".json").read_text())
    assert d["n"] == 2 and d["flips"] == 1
    (f,) = d["sets"][0]["flips"]
    assert f["index"] == 1 and f["stored"] == "v_failure" and f["perturbed"] == "success" and f["reduced"] == "success"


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
    done = rerun_full([src], log, workers=1, progress=False)
    ids = [json.loads(line)["point_id"] for line in log.read_text().splitlines()]
    assert ids == ["conv_cups/000/reduced-seed3", "conv_cups/001/reduced-seed3", "conv_cups/001/full-seed3",
                   "conv_cups/000/full-seed3"]
    assert {done[i]["outcome"] for i in ids} == {"success"}
    rs = rerun_summary([src], done)
    (st,) = rs.sources
    assert (st["dis_n"], st["dis_now_agree"], st["agree_done"], st["agree_now_disagree"]) == (1, 1, 1, 0)
    assert st["estimate"] == 2 and rs.sample == 1 and rs.flip_rate == 0.0 and rs.classes == {}
    assert [(c["index"], c["full_stored"], c["full_now"]) for c in rs.changed] == [(1, "a_failure", "success")]

    with open(log, "a") as fh:
        fh.write('{"point_id": "torn')                              # a killed run's last line
    assert points.read_log(log) == done
    rerun_full([src], log, workers=1, progress=False)
    assert len(log.read_text().splitlines()) == 5                     # nothing re-run

    model = _short_dynamic_phase_model(tmp_path)
    v = variant_against_rerun([src], done, model, workers=1)
    assert (v.n, v.default, v.variant, v.rerun_n) == (2, 2, 0, 2)
    assert len(v.changed) == 2 and all(c["full"] == "success" for c in v.changed)

    other = tmp_path / "other.jsonl"
    other.write_text(json.dumps(dict(done[ids[0]], model_version="impact-0.0.0")) + "\n")
    with pytest.raises(CupmechInputError, match="model version"):
        rerun_full([src], other, workers=1, progress=False)
