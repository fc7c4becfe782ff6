"""Perch Monte Carlo (cupmech.study.perch, ``cupmech perch``).

Kinds, by name prefix:
- ``test_closed_form_*``: Wilson and Newcombe intervals against independent formulations / published values;
- ``test_validation_*``: the paper study file against data/perching_conditions.csv;
- ``test_stat_*``: sampled disturbances against their declared distributions (statistical tolerances);
- ``test_*`` (others): behaviour: aggregation vs hand counts, seeds, end-to-end run, resume, bad input.
"""

from __future__ import annotations

import json
import math
import os
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cupmech.cli.main import main
from cupmech.errors import CupmechInputError
from cupmech.paperdata import load_table
from cupmech.study.perch import (
    Disturbance, aggregate, draw_disturbances, load_perch_study, make_trials, newcombe_interval, parse_perch_study,
    run_perch_study, stream_seed, wilson_interval,
)

from perch_helpers import content, study_text, write  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
Z95 = 1.959963984540054


# ----------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("k,n", [(0, 10), (1, 10), (7, 10), (10, 10), (17, 20), (19, 20), (2, 10), (180, 200)])
def test_closed_form_wilson_is_root_of_score_equation(k, n):
    """Wilson bounds are the roots p of (k/n - p)^2 = z^2 p (1 - p) / n (score test inversion)."""
    ph = k / n
    roots = np.sort(np.roots([1 + Z95**2 / n, -(2 * ph + Z95**2 / n), ph**2]).real)
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(max(roots[0], 0.0), rel=1e-9, abs=1e-12)
    assert hi == pytest.approx(min(roots[1], 1.0), rel=1e-9, abs=1e-12)


def test_closed_form_wilson_edges():
    """k = 0: upper = z^2 / (n + z^2); k = n: lower = n / (n + z^2)."""
    for n in (1, 10, 20, 1000):
        assert wilson_interval(0, n) == pytest.approx((0.0, Z95**2 / (n + Z95**2)), rel=1e-12)
        assert wilson_interval(n, n) == pytest.approx((n / (n + Z95**2), 1.0), rel=1e-12)
    # other confidence levels use their own quantile: 90 % -> z = 1.6448536
    z90 = 1.6448536269514722
    assert wilson_interval(0, 10, 0.90)[1] == pytest.approx(z90**2 / (10 + z90**2), rel=1e-12)


def test_closed_form_newcombe_published_examples():
    """Newcombe (Stat. Med. 17:873, 1998), Table II, method 10 (hybrid score), 95 %."""
    assert newcombe_interval(56, 70, 48, 80) == pytest.approx((0.0524, 0.3339), abs=1e-4)
    assert newcombe_interval(9, 10, 3, 10) == pytest.approx((0.1705, 0.8090), abs=1e-4)
    lo, hi = newcombe_interval(5, 10, 5, 10)  # symmetric about 0
    assert lo == pytest.approx(-hi, rel=1e-12)


@pytest.mark.parametrize("bad", [(3, 2), (-1, 5), (1, 0), (1.5, 4)])
def test_interval_bad_counts(bad):
    with pytest.raises(CupmechInputError, match="success counts"):
        wilson_interval(*bad)


# ----------------------------------------------------------------------------- aggregation
def test_aggregation_matches_hand_counts():
    outcomes = {"a": ["success"] * 7 + ["v_failure"] * 2 + ["a_failure"],
                "b": ["success", "diverged", "v_failure", "v_failure"]}
    rows = [{"config": k, "outcome": o, "mode": {"success": "held", "v_failure": "bounce", "a_failure": "no_seal",
                                                  "diverged": "solver"}[o], "flight_status": "contact"}
            for k, os_ in outcomes.items() for o in os_]
    rows[-1]["flight_status"] = "miss"
    agg = aggregate(pd.DataFrame(rows), ["b", "a"])
    assert list(agg) == ["b", "a"]
    assert (agg["a"]["successes"], agg["a"]["trials"], agg["a"]["rate"]) == (7, 10, 0.7)
    assert agg["a"]["outcomes"] == {"a_failure": 1, "success": 7, "v_failure": 2}
    assert (agg["b"]["successes"], agg["b"]["trials"], agg["b"]["diverged"]) == (1, 4, 1)
    assert agg["b"]["flight_status"] == {"contact": 3, "miss": 1}
    assert agg["a"]["wilson95"] == pytest.approx(list(wilson_interval(7, 10)))


# ----------------------------------------------------------------------------- paper study file
def test_validation_paper_study_matches_data():
    st = load_perch_study(REPO / "studies" / "perch_paper.toml")
    data = load_table("perching_conditions")
    assert len(st.configurations) == len(data) == 12
    for c, (_, r) in zip(st.configurations, data.iterrows()):
        assert c.table == r["table"] and c.gripper_label == r["gripper"] and c.motion == r["surface_motion"]
        assert math.degrees(c.phi_s) == pytest.approx(r["phi_s_deg"], rel=1e-12)
        assert (c.dv_ys, c.dv_zs, c.l_zs) == (r["dv_ys"], r["dv_zs"], r["l_zs"])
        assert c.trials == r["trials"] and c.paper["successes"] == r["successes"]
        assert c.surface_speed == (0.0 if r["surface_motion"] == "static" else r["avg_nu_s"])
        assert Path(c.gripper).stem == ("md_gripper" if r["gripper"] == "MD" else "conv_cups")
        assert c.overridden == ()
    for d in st.disturbances:  # every magnitude says where it comes from
        assert d.source.split(":")[0] in ("assumed", "derived", "literature", "calibration")
    # only the error sources fitted by studies/calibration.toml say "calibration", and those are
    # exactly the disturbance parameters that calibration declares
    import tomllib

    spec = tomllib.loads((REPO / "studies" / "calibration.toml").read_text())
    fitted = {p["key"].split(".")[1] for p in spec["parameters"] if p["key"].startswith("perch_paper:")}
    assert fitted == {d.name for d in st.disturbances if d.source.startswith("calibration")}


# ----------------------------------------------------------------------------- sampling
def test_same_seed_same_trials_and_common_random_numbers(tmp_path):
    st = load_perch_study(write(tmp_path, study_text(trials=(4, 4))))
    a, b = make_trials(st), make_trials(load_perch_study(write(tmp_path, study_text(trials=(4, 4)))))
    assert [t.draws for t in a] == [t.draws for t in b]
    s_md, s_conv = st.configurations
    for i in range(4):  # trial i draws the same shared disturbances in every configuration
        d_md, d_conv = draw_disturbances(st, s_md, i), draw_disturbances(st, s_conv, i)
        assert d_md["start_y"] == d_conv["start_y"] and d_md["mass_scale"] == d_conv["mass_scale"]
        assert "surface_accel" not in d_md and "surface_accel" in d_conv  # moving-only target
    other = load_perch_study(write(tmp_path, study_text(seed=4, trials=(4, 4)), "other.toml"))
    assert [t.draws for t in make_trials(other)] != [t.draws for t in a]
    # adding a disturbance leaves the draws of the others unchanged
    extra = textwrap.dedent('''
        [disturbances.thrust_scale]
        dist = "normal"
        mean = 1.0
        std = 0.03
        min = 0.9
        max = 1.1
        unit = "1"
        source = "assumed: test"
    ''')
    more = load_perch_study(write(tmp_path, study_text(trials=(4, 4), extra=extra), "more.toml"))
    for t0, t1 in zip(a, make_trials(more)):
        assert {k: t1.draws[k] for k in t0.draws} == t0.draws and "thrust_scale" in t1.draws


def test_stat_draws_follow_declared_distributions():
    n = 4000
    norm = Disturbance("start_y", "normal", {"mean": 0.01, "std": 0.03}, "m", 1.0, "assumed: t")
    x = np.array([norm.draw(np.random.default_rng(stream_seed(1, i, "start_y"))) for i in range(n)])
    assert abs(x.mean() - 0.01) < 4 * 0.03 / math.sqrt(n)          # 4 standard errors
    assert abs(x.std(ddof=1) / 0.03 - 1) < 4 / math.sqrt(2 * n)      # sd of the sd estimate ~ 1/sqrt(2n)
    trunc = Disturbance("thrust_scale", "normal", {"mean": 1.0, "std": 0.05, "min": 0.95, "max": 1.1}, "1", 1.0, "assumed: t")
    y = np.array([trunc.draw(np.random.default_rng(stream_seed(2, i, "thrust_scale"))) for i in range(n)])
    assert y.min() >= 0.95 and y.max() <= 1.1
    # truncated normal on [mean - sigma, mean + 2 sigma]: mean = mu + sigma (phi(-1) - phi(2)) / (Phi(2) - Phi(-1))
    from statistics import NormalDist

    N = NormalDist()
    m_th = 1.0 + 0.05 * (N.pdf(-1) - N.pdf(2)) / (N.cdf(2) - N.cdf(-1))
    assert abs(y.mean() - m_th) < 4 * 0.05 / math.sqrt(n)
    uni = Disturbance("motor_lag", "uniform", {"low": 0.02, "high": 0.04}, "ms", 1e-3, "assumed: t")
    u = np.array([uni.draw(np.random.default_rng(stream_seed(3, i, "motor_lag"))) for i in range(n)])
    assert u.min() >= 0.02 and u.max() <= 0.04
    assert abs(u.mean() - 0.03) < 4 * (0.02 / math.sqrt(12)) / math.sqrt(n)
    assert norm.nominal == 0.01 and uni.nominal == pytest.approx(0.03) and trunc.nominal == 1.0


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("old,new,match", [
    ('name = "tiny"', 'name = "tiny"\nbogus = 1', "bogus: unknown key"),
    ("[disturbances.start_y]", "[disturbances.start_q]", "unknown disturbance target 'start_q'"),
    ('std = 3.0\nunit = "cm"', 'std = 3.0\nunit = "kg"', "disturbances.start_y.unit: unit 'kg'"),
    ('std = 3.0\nunit = "cm"', 'std = -3.0\nunit = "cm"', "disturbances.start_y.std: must be > 0"),
    ('low = 1.5\nhigh = 2.5', 'low = 2.5\nhigh = 1.5', "low must be < high"),
    ('source = "assumed: start test"', 'source = "trust me"', "start_y.source: must start with"),
    ('paper = "III:70:MD"', 'paper = "III:60:MD"', "no row 'III:60:MD'"),
    ('paper = "III:70:MD"', 'paper = "VI:70:MD"', "expected 'TABLE:PHI_S_DEG:GRIPPER'"),
    ('paper = "V:70:Conv"', 'paper = "IV:70:Conv"', "motion 'forward' has no \\[geometry.forward\\]"),
    ('gripper = "conv_cups"', 'gripper = "no_such_gripper"', "design file 'no_such_gripper' not found"),
    ('trials = 2\n\n[[configurations]]', 'trials = 0\n\n[[configurations]]', r"configurations\[0\]\.trials: .*greater than or equal to 1"),
    ('hold_time = { value = 0.5, unit = "s" }', 'hold_time = { value = 50, unit = "s" }', "flight.hold_time"),
    ('[disturbances.mass_scale]', '[disturbances.surface_speed]\ndist = "normal"\nmean = 0.0\nstd = 0.1\nunit = "m/s"\n'
     'source = "assumed: t"\n\n[disturbances.mass_scale]', "surface_speed: offsets in .* can reverse the surface"),
    ('l_zs = "calibrated"', 'l_zs = "paper"\nl_zs_margin = { value = 1, unit = "cm" }', "l_zs_margin: only with"),
])
def test_bad_study_file_one_line_exit_2(tmp_path, capsys, old, new, match):
    import re

    text = study_text()
    assert old in text, old
    text = text.replace(old, new, 1)
    p = write(tmp_path, text)
    assert main(["perch", str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cupmech: error: ")
    assert re.search(match, err), err
    assert not (tmp_path / "out").exists()


def test_missing_study_file_exit_2(tmp_path, capsys):
    assert main(["perch", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "study file not found" in capsys.readouterr().err


# ----------------------------------------------------------------------------- end to end
@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("perch")
    p = write(tmp, study_text(trials=(3, 2)))
    res = run_perch_study(p, tmp / "out", workers=1, progress=False)
    return tmp, p, res


def test_end_to_end_outputs(tiny_run):
    tmp, p, res = tiny_run
    out = tmp / "out"
    df = pd.read_parquet(out / "trials.parquet")
    assert len(df) == 5 and res.n_simulated == 5 and res.n_reused == 0
    assert list(df["config"]) == ["III_static_70deg_MD"] * 3 + ["V_backward_70deg_Conv"] * 2
    assert list(df["trial"]) == [0, 1, 2, 0, 1]
    for col in ("d_start_y", "d_mass_scale", "flight_status", "dv_ys", "dv_zs", "phi_e", "e_ys", "e_zs",
                "e_dv_ys", "e_dv_zs", "outcome", "mode", "l_zs", "surface_speed"):
        assert col in df, col
    assert df["d_surface_accel"].isna().iloc[:3].all() and df["d_surface_accel"].notna().iloc[3:].all()
    # the impact got the state reached in flight, and the flown vehicle's mass
    hit = df[df["impact_simulated"]]
    assert len(hit) >= 1
    assert np.allclose(hit["impact_mass"], 0.945 * hit["d_mass_scale"], rtol=1e-12)
    summ = json.loads((out / "summary.json").read_text())
    for key, e in summ["configurations"].items():  # summary counts == hand counts from trials.parquet
        sub = df[df["config"] == key]
        assert e["model"]["successes"] == int((sub["outcome"] == "success").sum())
        assert e["model"]["trials"] == len(sub)
        assert e["paper_rate"]["trials"] in (10, 20)
        assert e["difference"]["model_minus_paper"] == pytest.approx(
            e["model"]["rate"] - e["paper_rate"]["rate"], rel=1e-12, abs=1e-12)
        nom = e["nominal"]
        assert nom["record"]["trial"] == -1 and nom["calibration"]["converged"]
        assert nom["l_zs_used"] == pytest.approx(df[df["config"] == key]["l_zs"].iloc[0], rel=1e-12)
    rep = (out / "report.md").read_text()
    assert "| III_static_70deg_MD |" in rep and "18/20" in rep and "Nominal flights" in rep


def test_resume_without_recomputation(tiny_run):
    tmp, p, res = tiny_run
    out = tmp / "out"
    before = content(pd.read_parquet(out / "trials.parquet"))
    files = sorted((out / "points.d").glob("*.json"))
    mtimes = {f.name: f.stat().st_mtime_ns for f in files}
    again = run_perch_study(p, out, workers=1, progress=False)
    assert again.n_simulated == 0 and again.n_reused == 5
    assert {f.name: f.stat().st_mtime_ns for f in sorted((out / "points.d").glob("*.json"))} == mtimes
    pd.testing.assert_frame_equal(content(pd.read_parquet(out / "trials.parquet")), before)
    # a trial lost (killed run) is the only one simulated again, with the same result
    files[1].unlink()
    third = run_perch_study(p, out, workers=1, progress=False)
    assert third.n_simulated == 1 and third.n_reused == 4
    pd.testing.assert_frame_equal(content(pd.read_parquet(out / "trials.parquet")), before)


def test_refuses_other_study_in_same_dir(tiny_run, capsys):
    tmp, p, res = tiny_run
    q = write(tmp, study_text(seed=99, trials=(3, 2)), "other.toml")
    assert main(["perch", str(q), "--out", str(tmp / "out"), "--no-progress"]) == 2
    assert "different study definition" in capsys.readouterr().err


def test_workers_do_not_change_results(tiny_run):
    tmp, p, res = tiny_run
    two = run_perch_study(p, tmp / "out2", workers=2, progress=False)
    assert two.n_simulated == 5 and "pool" in two.runner
    pd.testing.assert_frame_equal(content(pd.read_parquet(tmp / "out2" / "trials.parquet")),
                                  content(pd.read_parquet(tmp / "out" / "trials.parquet")))


def test_cli_json(tiny_run, capsys):
    tmp, p, res = tiny_run
    assert main(["perch", str(p), "--out", str(tmp / "out"), "--json", "--no-progress"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["n_trials"] == 5 and obj["n_simulated"] == 0
    assert set(obj["summary"]["configurations"]) == {"III_static_70deg_MD", "V_backward_70deg_Conv"}


def test_smoke_study_with_the_impact_model(tmp_path):
    """studies/perch_smoke.toml end to end with cupmech.simulate.simulate_impact."""
    res = run_perch_study(REPO / "studies" / "perch_smoke.toml", tmp_path / "o", workers=1, progress=False)
    df = pd.read_parquet(tmp_path / "o" / "trials.parquet")
    assert len(df) == 6 and set(df["outcome"]) <= {"success", "v_failure", "a_failure", "diverged"}
    assert (df["impact_simulated"] == (df["flight_status"] == "contact")).all()
    assert df.loc[df["impact_simulated"], "impact_model_version"].str.startswith("impact-").all()
    assert res.summary["study"]["model_version"].count("+") == 2


def test_closed_form_mcnemar_exact():
    """Exact McNemar: 2 * Binomial(n, 1/2) lower tail at min(b, c), capped at 1."""
    from cupmech.study.perch import mcnemar_exact

    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(3, 3) == 1.0
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32, rel=1e-12)
    assert mcnemar_exact(7, 1) == pytest.approx(2 * (1 + 8) / 256, rel=1e-12)
    assert mcnemar_exact(1, 7) == mcnemar_exact(7, 1)


def test_paired_comparison_hand_counts(tiny_run):
    """Two grippers on the same flights: pair counts equal the hand counts of trials.parquet."""
    from cupmech.study.perch import paired_comparisons

    tmp, p, res = tiny_run
    text = study_text(trials=(4, 4)).replace('paper = "V:70:Conv"', 'paper = "III:70:Conv"')
    st = load_perch_study(write(tmp, text, "paired.toml"))
    r = run_perch_study(st, tmp / "paired", workers=1, progress=False)
    df = pd.read_parquet(tmp / "paired" / "trials.parquet")
    a = df[df["config"] == "III_static_70deg_MD"].set_index("trial")["outcome"] == "success"
    b = df[df["config"] == "III_static_70deg_Conv"].set_index("trial")["outcome"] == "success"
    (pc,) = r.summary["paired"]
    assert (pc["both"], pc["only_a"], pc["only_b"], pc["neither"]) == \
        (int((a & b).sum()), int((a & ~b).sum()), int((~a & b).sum()), int((~a & ~b).sum()))
    assert pc["pairs"] == 4 and pc["identical_flights"]
    assert paired_comparisons(st, df, {"III_static_70deg_MD": 0.1, "III_static_70deg_Conv": 0.2}) == []


@pytest.mark.slow
def test_dask_local_cluster_same_results(tiny_run):
    """--scheduler local (Dask LocalCluster) gives the trials of the serial run."""
    pytest.importorskip("distributed")
    tmp, p, res = tiny_run
    d = run_perch_study(p, tmp / "dask", scheduler="local", workers=2, progress=False)
    assert d.n_simulated == 5 and "dask" in d.runner
    pd.testing.assert_frame_equal(content(pd.read_parquet(tmp / "dask" / "trials.parquet")),
                                  content(pd.read_parquet(tmp / "out" / "trials.parquet")))
