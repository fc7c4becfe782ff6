"""The reproduction report: every paper quantity beside the model's, marked calibrated or predicted.

Runs on the test-only fake simulator (analytic outcome regions) so the report logic is checked
against values known in closed form; the shipped studies use the Exudyn model."""

import json
import math

import pytest

from cupmech.study.reproduce import PAPER_STUDIES, build_report, reproduce
from study_helpers import study_text


@pytest.fixture
def studies(tmp_path):
    p = tmp_path / "paper_small.toml"
    p.write_text(study_text(name="paper_small", sampling="grid", n_z=8, n_y=9, n_phi=19))
    return [str(p)]


def test_report_rows_and_kinds(tmp_path, studies, monkeypatch):
    cal = tmp_path / "calibration.toml"
    cal.write_text('[parameters]\n[targets]\nmd_window_lower = { kind = "window_lower", phi_s_deg = 70, paper = -19.5, model = -20.0 }\n')
    monkeypatch.setenv("CUPMECH_CALIBRATION", str(cal))
    res = reproduce(tmp_path / "out", workers=1, studies=studies, progress=False, perch_study=None)
    text = res.report.read_text()
    rows = json.loads((tmp_path / "out" / "report.json").read_text())["rows"]
    win = {(r["gripper"], r["edge"]): r for r in rows if r["section"] == "window"}
    # the calibration file lists only the MD lower edge as a target
    assert win[("MD", "lower")]["kind"] == "calibrated"
    assert win[("MD", "upper")]["kind"] == "predicted" and win[("Conv", "lower")]["kind"] == "predicted"
    # fake MD window is [-20, 31] deg, sampled every 5 deg -> [-20, 30]
    assert win[("MD", "lower")]["model"] == pytest.approx(-20.0)
    assert win[("MD", "upper")]["model"] == pytest.approx(30.0)
    # the paper's MD window (-19.5, 31.6) in its sign is (-31.6, 19.5) in cupmech's
    assert win[("MD", "lower")]["paper"] == pytest.approx(-31.6) and win[("MD", "upper")]["paper"] == pytest.approx(19.5)
    assert win[("MD", "lower")]["difference"] == pytest.approx(11.6)
    assert win[("MD", "lower")]["failure_edge"] and not win[("MD", "upper")]["failure_edge"]
    assert win[("MD", "lower")]["band"] == 3.0 and win[("Conv", "upper")]["band"] == 5.0
    cmp_row = next(r for r in rows if r["section"] == "rectangle")
    assert cmp_row["within"] is True  # fake MD region is wider in dv_ys than Conv's
    cond = [r for r in rows if r["section"] == "conditions"]
    assert len(cond) == 12  # every column of Tables III-V is listed
    seventy = [r for r in cond if r["phi_s_deg"] == 70 and r["gripper"] == "MD" and r["motion"] == "static"][0]
    assert seventy["model"] is True  # (0.3, -0.5) lies inside the fake MD region
    assert all(r["model"] is None for r in cond if r["phi_s_deg"] != 70)  # not mapped in this small study
    assert "| MD | 70deg | lower (failure edge) | -31.6 | -20.0 | +11.6 | calibrated |" in text
    assert "cupmech's sign" in text
    assert "predicted" in text and "Load check" in text


def test_report_without_calibration_marks_everything_predicted(tmp_path, studies, monkeypatch):
    monkeypatch.setenv("CUPMECH_CALIBRATION", "none")
    res = reproduce(tmp_path / "out", workers=1, studies=studies, progress=False, perch_study=None)
    rows = res.rows
    assert not any(r.get("kind") == "calibrated" for r in rows if r["section"] == "window")
    # a second run resumes: nothing is simulated again
    res2 = reproduce(tmp_path / "out", workers=1, studies=studies, progress=False, perch_study=None)
    assert res2.report.read_text().split("\n", 3)[3] == res.report.read_text().split("\n", 3)[3]


def test_paper_studies_exist():
    from cupmech.study.perch import load_perch_study
    from cupmech.study.reproduce import PERCH_STUDY, _studies_dir
    from cupmech.study.schema import load_study

    for name in PAPER_STUDIES:
        s = load_study(_studies_dir() / name)
        assert {d.name for d in s.designs} >= {"MD-Gripper", "Conv-Cups"}
    assert len(load_perch_study(_studies_dir() / PERCH_STUDY).configurations) == 12
