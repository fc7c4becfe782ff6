"""The paper's analysis of a simulated perch campaign (cupmech.study.campaign, ``cupmech perch``).

Kinds, by name prefix:
- ``test_closed_form_*``: hand-made trial tables whose windows, A/V split, rectangles, rates,
  lost counts and Avg ν_s spread are known by construction;
- ``test_regression_*``: the shipped smoke study (studies/perch_smoke.toml, the impact model)
  against pinned numbers with relative tolerances;
- ``test_integration_*``: ``cupmech reproduce`` with a small map study and a small campaign;
- ``test_*`` (others): behaviour: --trials-scale reuse and the first-n property, bad input
  (one line, exit 2, nothing written), calibrated/predicted marking, the figures.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from cupmech.cli.main import main
from cupmech.study.campaign import (
    analyse_campaign, classify_impacts, lost_before_contact, nu_s_spread, parse_calibration_targets, pooled_windows,
    rate_rows,
)
from cupmech.study.perch import load_perch_study, make_trials, run_perch_study, wilson_interval

from perch_helpers import content, study_text, write  # noqa: E402
from study_helpers import study_text as map_study_text  # noqa: E402

R = math.radians


def _row(config, gripper, outcome, phi_e_deg, dv_zs=-0.5, dv_ys=0.3, status="contact", mode=None, trial=0,
         motion="static", phi_s_deg=70.0, speed=0.0):
    mode = mode or {"success": "held", "v_failure": "bounce", "a_failure": "collision", "diverged": "solver"}[outcome]
    return {"config": config, "gripper": gripper, "outcome": outcome, "mode": mode, "phi_e": R(phi_e_deg),
            "dv_zs": dv_zs if status == "contact" else np.nan, "dv_ys": dv_ys if status == "contact" else np.nan,
            "flight_status": status, "trial": trial, "motion": motion, "phi_s_deg": phi_s_deg, "surface_speed": speed}


def _conf(key, gripper, motion="static", phi_s_deg=70.0, paper=None):
    return {"key": key, "gripper": gripper, "motion": motion, "phi_s_deg": phi_s_deg, "paper": paper}


@pytest.fixture
def window_table():
    """MD successes at -10, 5, 20 deg over three configurations; failures at -15, 0, 20, 25 deg; a lost
    flight at -40 deg and a diverged impact at 60 deg (neither may count)."""
    rows = [_row("a", "MD", "success", -10), _row("b", "MD", "success", 5), _row("c", "MD", "success", 20),
            _row("a", "MD", "v_failure", -15), _row("b", "MD", "v_failure", 0), _row("c", "MD", "a_failure", 20),
            _row("c", "MD", "v_failure", 25, mode="peel"), _row("a", "MD", "v_failure", -40, status="crash",
                                                                  mode="no_activation"),
            _row("b", "MD", "diverged", 60), _row("d", "Conv", "success", 2), _row("d", "Conv", "v_failure", -3)]
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- closed forms
def test_closed_form_pooled_window_is_the_range_of_the_successes(window_table):
    md, conv = pooled_windows(window_table, paper_windows={"MD": (R(-31.6), R(19.5))}, grippers=["MD", "Conv"])
    assert (md.n_successes, math.degrees(md.lower), math.degrees(md.upper)) == pytest.approx((3, -10.0, 20.0))
    assert (math.degrees(conv.lower), math.degrees(conv.upper)) == pytest.approx((2.0, 2.0))
    d = md.to_dict()
    assert d["sign"] == "cupmech" and d["difference_lower_deg"] == pytest.approx(-10 + 31.6)
    assert d["paper_sign"]["model"] == pytest.approx({"lower_deg": -20.0, "upper_deg": 10.0})
    assert d["paper_sign"]["paper"] == pytest.approx({"lower_deg": -19.5, "upper_deg": 31.6})
    assert d["band_deg"] == 5.0 and d["within_lower"] is False and d["within_upper"] is True  # |20 - 19.5| <= 5
    assert conv.paper_lower is None and conv.to_dict()["within_lower"] is None


def test_closed_form_a_v_split_at_a_known_window(window_table):
    imp = classify_impacts(window_table, {"MD": (R(-10), R(20)), "Conv": None})
    assert len(imp) == len(window_table) - 1  # the lost flight is not an impact
    md = imp[imp["gripper"] == "MD"].set_index(np.round(np.degrees(imp.loc[imp["gripper"] == "MD", "phi_e"]), 6))
    cls = md["paper_class"]
    assert cls[-15.0] == "a_failure" and cls[25.0] == "a_failure" and cls[0.0] == "v_failure"
    # the closed window holds its edge: the model's a_failure at exactly 20 deg is a V-failure by the paper's rule
    assert list(md.loc[20.0, "paper_class"]) == ["success", "v_failure"]
    assert cls[60.0] == "diverged"
    assert list(imp.loc[imp["gripper"] == "Conv", "paper_class"]) == ["success", "v_failure"]  # no window: all V


def test_closed_form_rectangle_known_by_construction():
    """Successes on the four sides of [-1.0, -0.3] x [-0.2, 0.8] m/s and inside; V-failures just outside;
    an A-failure inside (ignored at the pooled window, a V-failure at the paper's window)."""
    cs = [(-1.0, 0.3), (-0.3, 0.3), (-0.6, -0.2), (-0.6, 0.8), (-0.7, 0.4)]
    rows = [_row("m", "MD", "success", 0.0, z, y, trial=i) for i, (z, y) in enumerate(cs)]
    rows += [_row("m", "MD", "success", -10.0, -0.5, 0.1), _row("m", "MD", "success", 10.0, -0.5, 0.2)]
    rows += [_row("m", "MD", "v_failure", 0.0, z, y) for z, y in [(-1.1, 0.3), (-0.2, 0.3), (-0.6, -0.3), (-0.6, 0.9)]]
    rows.append(_row("m", "MD", "v_failure", -25.0, -0.65, 0.35))  # A at the pooled (-10, 10), V at the paper's
    rows.append(_row("m", "MD", "v_failure", 0.0, status="miss", mode="no_activation"))  # lost: no velocity
    cc = [(-0.9, 0.0), (-0.4, 0.0), (-0.6, -0.1), (-0.6, 0.4)]
    rows += [_row("c", "Conv", "success", 0.0, z, y) for z, y in cc]
    df = pd.DataFrame(rows)
    confs = [_conf("m", "MD"), _conf("c", "Conv")]
    c = analyse_campaign(df, confs, paper_windows={"MD": (R(-31.6), R(19.5)), "Conv": (R(-21.7), R(6.1))})
    md, conv = c.rectangles
    r = md.rectangle
    assert (r.dv_zs_min, r.dv_zs_max, r.dv_ys_min, r.dv_ys_max) == pytest.approx((-1.0, -0.3, -0.2, 0.8))
    d = md.to_dict()["rectangle"]
    assert (d["dv_ys_width"], d["dv_zs_width"], d["area"]) == pytest.approx((1.0, 0.7, 0.7))
    assert md.counts == {"success": 7, "v_failure": 4, "a_failure": 1, "diverged": 0}
    assert md.modes["a_failure"] == {"bounce": 1}
    assert md.a_failures_paper_window == 0 and md.rectangle_paper_window.area < r.area  # the point blocks it
    assert conv.rectangle.height == pytest.approx(0.5)
    cmp_ = c.rectangle_comparison
    assert cmp_.md_wider and (cmp_.md_dv_ys_width, cmp_.conv_dv_ys_width) == pytest.approx((1.0, 0.5))
    assert c.lost[0].lost == 1 and c.lost[0].by_status == {"miss": 1}


def test_closed_form_rates_inside_the_papers_wilson_interval():
    """17/20 lies in Wilson(18, 20) = [0.699, 0.972]; 5/10 does not lie in Wilson(9, 10) = [0.596, 0.982]."""
    rows = [_row("s", "MD", "success" if i < 17 else "v_failure", 0, trial=i) for i in range(20)]
    rows += [_row("f", "MD", "success" if i < 5 else "v_failure", 0, trial=i, motion="forward") for i in range(10)]
    confs = [_conf("s", "MD", paper={"successes": 18, "trials": 20}),
             _conf("f", "MD", "forward", paper={"successes": 9, "trials": 10})]
    s, f = rate_rows(pd.DataFrame(rows), confs, targets=("rate:f",))
    assert s.paper_wilson95 == pytest.approx(wilson_interval(18, 20)) and s.wilson95 == pytest.approx(wilson_interval(17, 20))
    assert s.inside_paper_wilson95 is True and f.inside_paper_wilson95 is False
    assert (s.kind, f.kind) == ("predicted", "calibrated")
    assert f.to_dict()["rate"] == 0.5 and f.to_dict()["paper_rate"] == 0.9


def test_closed_form_lost_before_contact_counts():
    rows = [_row("a", "MD", "success", 0), _row("a", "MD", "v_failure", 0, status="crash", mode="no_activation"),
            _row("a", "MD", "v_failure", 0, status="crash", mode="no_activation"),
            _row("a", "MD", "v_failure", 0, status="miss", mode="no_activation"), _row("a", "MD", "diverged", 0),
            _row("b", "MD", "success", 0)]
    a, b = lost_before_contact(pd.DataFrame(rows), ["a", "b"])
    assert (a.trials, a.touched, a.lost, a.diverged, a.by_status) == (5, 2, 3, 1, {"crash": 2, "miss": 1})
    assert (b.lost, b.by_status) == (0, {})


def test_closed_form_nu_s_spread_of_the_papers_values():
    """The paper's Avg nu_s about their motion means: sqrt(0.047375 / 6) = 0.08886 m/s."""
    st = load_perch_study("studies/perch_paper.toml")
    offs = {"forward": 0.1, "backward": -0.2}
    rows = []
    for c in st.configurations:
        if c.motion != "static":  # model successes at the paper's speed + a per-motion offset (spread unchanged)
            v = c.paper["avg_nu_s"] + offs[c.motion]
            rows += [_row(c.key, c.gripper_label, "success", 0, motion=c.motion, speed=v + d) for d in (-0.05, 0.05)]
    rows.append(_row(st.configurations[4].key, "MD", "v_failure", 0, motion="forward", speed=5.0))  # not a success
    nu = nu_s_spread(pd.DataFrame(rows), st.configurations, targets=["nu_s_spread"])
    assert nu.paper_spread == pytest.approx(math.sqrt(0.047375 / 6), rel=1e-9)
    assert nu.model_spread == pytest.approx(nu.paper_spread, rel=1e-9) and nu.kind == "calibrated"
    assert nu.rows[0]["model_avg_nu_s"] == pytest.approx(0.96 + 0.1) and nu.rows[0]["n_successes"] == 2


def test_calibration_target_vocabulary():
    keys = ["III_static_70deg_MD"]
    assert parse_calibration_targets(None, keys) == ()
    assert parse_calibration_targets(["window:MD", "rate:III_static_70deg_MD", "window:MD"], keys) == \
        ("window:MD", "rate:III_static_70deg_MD")
    from cupmech.errors import CupmechInputError

    with pytest.raises(CupmechInputError, match=r"calibration_targets\[0\]: 'rate:nope' is not allowed; allowed: "
                                                r"window:MD, window:Conv, nu_s_spread, rate:<configuration key>"):
        parse_calibration_targets(["rate:nope"], keys)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("line,match", [
    ('calibration_targets = ["window:XY"]', r"calibration_targets\[0\]: 'window:XY' is not allowed; allowed: window:MD"),
    ('calibration_targets = ["window:MD", "rate:IV_forward_70deg_MD"]', r"calibration_targets\[1\]: .*rate:<configuration key> \(III_static_70deg_MD, V_backward_70deg_Conv\)"),
    ('calibration_targets = "window:MD"', "calibration_targets: must be a list of strings; allowed"),
    ('calibration_targets = [1]', "calibration_targets: must be a list of strings"),
])
def test_bad_calibration_targets_one_line_exit_2(tmp_path, capsys, line, match):
    import re

    p = write(tmp_path, study_text().replace('impact = "fake_impact.py:impact"', f'impact = "fake_impact.py:impact"\n{line}'))
    assert main(["perch", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cupmech: error: ") and re.search(match, err), err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("k", ["0", "-1", "1.5", "abc", "1001"])
def test_bad_trials_scale_one_line_exit_2(tmp_path, capsys, k):
    p = write(tmp_path, study_text())
    with pytest.raises(SystemExit) as ex:  # argparse's one-line error (cupmech.cli.main._Parser)
        main(["perch", str(p), "--out", str(tmp_path / "out"), "--trials-scale", k])
    assert ex.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--trials-scale: must be an integer in [1, 1000]" in err, err
    assert not (tmp_path / "out").exists()
    from cupmech.errors import CupmechInputError

    with pytest.raises(CupmechInputError, match="--trials-scale"):
        run_perch_study(p, tmp_path / "lib", trials_scale=0)
    assert not (tmp_path / "lib").exists()


# ----------------------------------------------------------------------------- --trials-scale
def test_trials_scale_draws_do_not_depend_on_k(tmp_path):
    st = load_perch_study(write(tmp_path, study_text(trials=(2, 3))))
    one, three = make_trials(st), make_trials(st, trials_scale=3)
    assert [len([t for t in x if t.config["key"] == c.key]) for x in (one, three) for c in st.configurations] == [2, 3, 6, 9]
    by = {(t.config["key"], t.index): t for t in three}
    for t in one:
        assert by[(t.config["key"], t.index)].draws == t.draws and by[(t.config["key"], t.index)].noise_seed == t.noise_seed


@pytest.fixture(scope="module")
def scaled_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("scale")
    p = write(tmp, study_text(trials=(2, 2)).replace('impact = "fake_impact.py:impact"',
                                                     'impact = "fake_impact.py:impact"\ncalibration_targets = ["window:MD"]'))
    one = run_perch_study(p, tmp / "out", workers=1, progress=False)
    df1 = pd.read_parquet(tmp / "out" / "trials.parquet")
    three = run_perch_study(p, tmp / "out", workers=2, progress=False, trials_scale=3)
    df3 = pd.read_parquet(tmp / "out" / "trials.parquet")
    return tmp, p, one, df1, three, df3


def test_trials_scale_reuses_the_finished_run_and_keeps_the_first_n(scaled_runs):
    tmp, p, one, df1, three, df3 = scaled_runs
    assert (one.n_simulated, three.n_simulated, three.n_reused) == (4, 8, 4)
    assert len(df3) == 12
    first = df3.groupby("config", sort=False).head(2)
    pd.testing.assert_frame_equal(content(first), content(df1))
    again = run_perch_study(p, tmp / "out", workers=1, progress=False)  # back to K = 1: all reused, the first n
    assert again.n_simulated == 0
    pd.testing.assert_frame_equal(content(pd.read_parquet(tmp / "out" / "trials.parquet")), content(df1))


def test_trials_scale_rates_against_the_papers_counts(scaled_runs):
    tmp, p, one, df1, three, df3 = scaled_runs
    s = three.summary
    assert s["study"]["trials_scale"] == 3 and s["study"]["trials"] == 12 and s["campaign"]["trials_scale"] == 3
    for r in s["campaign"]["rates"]:
        sub = df3[df3["config"] == r["config"]]
        k = int((sub["outcome"] == "success").sum())
        assert (r["successes"], r["trials"]) == (k, 6)
        assert r["wilson95"] == pytest.approx(list(wilson_interval(k, 6)))
        assert r["paper_wilson95"] == pytest.approx(list(wilson_interval(r["paper_successes"], r["paper_trials"])))
        assert r["paper_trials"] in (10, 20)
    e = s["configurations"]["III_static_70deg_MD"]
    assert e["paper_rate"]["trials"] == 20 and e["model"]["trials"] == 6


def test_calibrated_and_predicted_marking(scaled_runs):
    tmp, p, one, df1, three, df3 = scaled_runs
    s = json.loads((tmp / "out" / "summary.json").read_text())
    c = s["campaign"]
    assert c["calibration_targets"] == ["window:MD"] == s["study"]["calibration_targets"]
    kinds = {w["gripper"]: (w["kind"], w["band_deg"]) for w in c["windows"]}
    assert kinds == {"MD": ("calibrated", 3.0), "Conv": ("predicted", 5.0)}
    assert {r["kind"] for r in c["rates"]} == {"predicted"} and c["nu_s"]["kind"] == "predicted"
    assert {e["kind"] for e in s["configurations"].values()} == {"predicted"}
    rep = (tmp / "out" / "report.md").read_text()
    assert "Calibration targets of the study (`calibration_targets`): `window:MD`" in rep
    assert "| MD |" in rep and "calibrated" in rep and "cupmech's sign" in rep


# ----------------------------------------------------------------------------- figures
def test_figures_boxes_diamonds_and_panels(window_table):
    pytest.importorskip("matplotlib")
    from cupmech.export.plots import MOTION_COLOR, plot_campaign_phi_e, plot_campaign_velocities

    imp = classify_impacts(window_table, {"MD": (R(-10), R(20)), "Conv": None})
    imp.loc[imp["config"] == "b", "motion"] = "forward"
    ax = plot_campaign_phi_e(imp, {"MD": (R(-10), R(20))}, {"MD": (R(-31.6), R(19.5))})
    boxes = [p for p in ax.patches if p.get_facecolor()[:3] in
             [tuple(int(c[i:i + 2], 16) / 255 for i in (1, 3, 5)) for c in MOTION_COLOR.values()]]
    assert len(boxes) == 4  # configurations a, b, c (MD) and d (Conv) each have successes
    diamonds = [c for c in ax.collections if len(c.get_offsets()) and c.get_offsets().shape[0] >= 1
                and c.get_facecolor().shape[0] and tuple(np.round(c.get_facecolor()[0][:3], 3)) == (0.839, 0.153, 0.157)]
    assert sorted(y for c in diamonds for _, y in c.get_offsets()) == pytest.approx([-15.0, 25.0])
    assert [t.get_text() for t in ax.get_xticklabels()][-1].endswith("Conv")  # Conv on the right
    assert "cupmech sign" in ax.get_ylabel()
    axes = plot_campaign_velocities(imp, {"MD": None, "Conv": None})
    assert len(axes) == 2 and axes[0].get_title() == "(a) MD-Gripper" and axes[1].get_title() == "(b) Conv-Cups"
    assert axes[0].get_xlim() == axes[1].get_xlim()


# ----------------------------------------------------------------------------- regression
#: the smoke study with the impact model (impact-0.18.0, perch-0.1.0): pinned campaign numbers
SMOKE = {"successes": 5, "lost": 0, "counts": {"success": 5, "v_failure": 1, "a_failure": 0, "diverged": 0},
         "modes": {"success": {"held": 5}, "v_failure": {"peel": 1}}, "window_deg": (-2.657, -0.795),
         "rect": (-0.985, -0.742, 0.239, 0.383)}


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke") / "o"
    run_perch_study("studies/perch_smoke.toml", out, workers=2, progress=False)
    return out, json.loads((out / "summary.json").read_text())["campaign"]


def test_regression_smoke_campaign(smoke):
    out, c = smoke
    assert sum(r["successes"] for r in c["rates"]) == SMOKE["successes"]
    assert sum(x["lost"] for x in c["lost_before_contact"]) == SMOKE["lost"]
    (w,) = c["windows"]
    assert (w["lower_deg"], w["upper_deg"]) == pytest.approx(SMOKE["window_deg"], rel=0.02)
    (g,) = c["rectangles"]
    assert (g["counts"], g["modes"]) == (SMOKE["counts"], SMOKE["modes"])
    r = g["rectangle"]
    assert (r["dv_zs_min"], r["dv_zs_max"], r["dv_ys_min"], r["dv_ys_max"]) == pytest.approx(SMOKE["rect"], rel=0.02)
    assert (out / "plots" / "campaign_phi_e.png").is_file() and (out / "plots" / "campaign_impact_velocities.svg").is_file()


# ----------------------------------------------------------------------------- reproduce
def test_integration_reproduce_includes_the_campaign(tmp_path, monkeypatch):
    from cupmech.study.reproduce import reproduce

    monkeypatch.setenv("CUPMECH_CALIBRATION", "none")
    maps = tmp_path / "paper_small.toml"
    maps.write_text(map_study_text(name="paper_small", sampling="grid", n_z=5, n_y=5, n_phi=7))
    perch = write(tmp_path, study_text(name="perch_small", trials=(3, 2)).replace(
        'impact = "fake_impact.py:impact"', 'impact = "fake_impact.py:impact"\ncalibration_targets = ["window:MD"]'),
        "perch_small.toml")
    res = reproduce(tmp_path / "out", workers=2, studies=[str(maps)], perch_study=perch, progress=False)
    text = res.report.read_text()
    rows = json.loads((tmp_path / "out" / "report.json").read_text())["rows"]
    camp = [r for r in rows if r["section"].startswith("campaign_")]
    assert {r["kind"] for r in camp} <= {"calibrated", "predicted"} and all("kind" in r for r in camp)
    rates = [r for r in camp if r["section"] == "campaign_rate"]
    assert len(rates) == 2 and {r["config"] for r in rates} == {"III_static_70deg_MD", "V_backward_70deg_Conv"}
    inside = next(r for r in camp if r["section"] == "campaign_rates_inside")
    assert inside["inside"] == sum(bool(r["inside_paper_wilson95"]) for r in rates) and inside["of"] == 2
    win = {r["gripper"]: r for r in camp if r["section"] == "campaign_window"}
    assert win["MD"]["kind"] == "calibrated" and win["MD"]["band_deg"] == 3.0 and win["Conv"]["band_deg"] == 5.0
    assert "## The paper's analysis of the simulated campaign" in text and "Flights lost before contact" in text
    assert "![campaign_phi_e](perch_small/plots/campaign_phi_e.png)" in text
    assert (tmp_path / "out" / "perch_small" / "plots" / "campaign_phi_e.png").is_file()
    stamp = {f.name: f.stat().st_mtime_ns for f in (tmp_path / "out" / "perch_small" / "points.d").glob("*.json")}
    reproduce(tmp_path / "out", workers=1, studies=[str(maps)], perch_study=perch, progress=False)  # resumes
    assert {f.name: f.stat().st_mtime_ns for f in (tmp_path / "out" / "perch_small" / "points.d").glob("*.json")} == stamp


def test_mechanism_checks_on_a_hand_made_campaign():
    """Each of the paper's explanations counted on flights whose outcome is known by construction."""
    import math

    import pandas as pd

    from cupmech.study.mechanisms import check_mechanisms, n_dot_nu_sign

    r = math.radians
    imp = pd.DataFrame({
        "gripper": ["Conv"] * 4 + ["MD"] * 5,
        "outcome": ["v_failure", "v_failure", "success", "success", "success", "success", "v_failure",
                    "v_failure", "a_failure"],
        "mode": ["no_seal", "peel", "held", "held", "held", "held", "peel", "bounce", "collision"],
        "dv_ys": [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, -0.5, 0.3, 0.3],
        "dv_zs": [-0.5, -0.5, -0.5, -0.5, -0.5, -0.5, -0.5, -2.0, -0.5],
        "phi_e": [r(-10), r(-5), r(-3), r(4), r(-20), r(5), r(-2), r(1), r(-40)]})
    assert list(n_dot_nu_sign([0.3, 0.3, -0.3], [r(-10), r(10), r(-10)])) == [-1.0, 1.0, 1.0]
    rect = {"dv_zs_min": -1.5, "dv_zs_max": -0.2, "dv_ys_min": -0.2, "dv_ys_max": 1.0}
    checks = {(c.gripper, c.mechanism): c for c in check_mechanisms(imp, {"Conv": rect, "MD": rect},
                                                                     {"MD": (r(-30), r(20)), "Conv": None})}
    conv = checks[("Conv", "fixed_cup_friction")]
    assert (conv.n, conv.count) == (3, 2)  # three Conv flights with n.nu < 0, two of them failed
    md = checks[("MD", "wheel_rolls")]
    assert (md.n, md.count) == (2, 1)  # n.nu < 0 at -20 deg (held) and -40 deg (collision); at -2 deg dv_ys < 0
    assert checks[("MD", "bounce_fast")].count == 1 and checks[("MD", "peel_low_dv_ys")].count == 1
    assert checks[("MD", "airframe_collision")].count == 1
