"""Calibration machinery: fit declared parameters to declared targets, write calibration.toml,
keep targets apart from predictions. Uses the test-only fake simulator (analytic windows) so the
fitted value is known in closed form: the fake's MD lower window edge is -20 deg * alpha_w / 30 deg."""

import math
import tomllib
from pathlib import Path

import pytest

from cupmech.cli.main import main
from cupmech.design import calibration_overrides
from cupmech.study.calibrate import calibrate, load_calibration_spec

HERE = Path(__file__).resolve().parent
SPEC = f'''
name = "fake_fit"
simulator = "{HERE / 'fake_simulator.py'}:fake_simulator"
max_evaluations = 30
scan_step_deg = 5.0
scan_limit_deg = 45.0
resolution_deg = 0.05

[[parameters]]
key = "md_gripper:wheel.alpha_w"
lower = 20.0
upper = 40.0
unit = "deg"

[[targets]]
name = "md_window_lower"
kind = "window_lower"
gripper = "md_gripper.toml"
phi_s_deg = 70.0
dv_ys = 0.3
dv_zs = -0.5
table = "attitude_windows"
row = {{ gripper = "MD" }}
column = "phi_e_min_deg"
scale = 1.0
'''


@pytest.fixture
def spec(tmp_path):
    p = tmp_path / "cal.toml"
    p.write_text(SPEC)
    return p


def test_fit_recovers_the_closed_form_parameter(spec, tmp_path, monkeypatch):
    out = tmp_path / "calibration.toml"
    res = calibrate(spec, out=out, workers=1, progress=False)
    alpha = res.parameters["md_gripper:wheel.alpha_w"]["fitted"]
    # -20 deg * alpha / 30 deg = -19.5 deg  ->  alpha = 29.25 deg; the edge is resolved to 0.05 deg
    assert math.degrees(alpha) == pytest.approx(29.25, abs=0.2)
    t = res.targets["md_window_lower"]
    assert t["paper"] == -19.5 and abs(t["residual"]) < 0.2
    assert t["initial_model"] == pytest.approx(-20.0, abs=0.1)  # design value alpha_w = 30 deg
    raw = tomllib.loads(out.read_text())
    assert raw["parameters"]["md_gripper:wheel.alpha_w"]["value"] == pytest.approx(alpha)
    assert raw["targets"]["md_window_lower"]["kind"] == "window_lower"
    assert raw["model_version"] == "fake-1"
    # the loaders apply the fit when pointed at the file, and ignore it when disabled
    monkeypatch.setenv("CUPMECH_CALIBRATION", str(out))
    assert calibration_overrides("md_gripper") == {"wheel.alpha_w": pytest.approx(alpha)}
    from cupmech.design import load_gripper

    assert load_gripper().wheel.alpha_w == pytest.approx(alpha)
    assert load_gripper().provenance["wheel.alpha_w"]["source"] == "calibration"
    monkeypatch.setenv("CUPMECH_CALIBRATION", "none")
    assert load_gripper().wheel.alpha_w == pytest.approx(math.radians(30))


def test_verification_at_the_reference_fidelity_keeps_the_better_point(tmp_path):
    """``verify_fidelity = "full"``: the fit's best point and the start point are evaluated again
    at the reference fidelity. The fake's reference moves the lower edge the other way in
    alpha_w (edge -20 deg (60 deg - alpha) / 30 deg), so the surrogate's optimum (29.25 deg,
    reference edge -20.5 deg, cost 1.0) loses to the start (30 deg: -20 deg, cost 0.25)."""
    p = tmp_path / "cal.toml"
    p.write_text(SPEC.replace('max_evaluations = 30', 'max_evaluations = 30\nverify_fidelity = "full"'))
    out = tmp_path / "calibration.toml"
    res = calibrate(p, out=out, workers=1, progress=False)
    v = res.verification
    assert v["kept"] == "initial"
    assert v["fitted"]["values"]["md_window_lower"] == pytest.approx(-20.5, abs=0.2)
    assert v["initial"]["values"]["md_window_lower"] == pytest.approx(-20.0, abs=0.1)
    assert res.parameters["md_gripper:wheel.alpha_w"]["fitted"] == pytest.approx(math.radians(30.0))
    assert res.targets["md_window_lower"]["model"] == pytest.approx(-20.0, abs=0.1)   # surrogate, kept point
    raw = tomllib.loads(out.read_text())
    assert raw["verification"]["kept"] == "initial" and raw["verification"]["fidelity"] == "full"
    assert raw["parameters"]["md_gripper:wheel.alpha_w"]["value"] == pytest.approx(math.radians(30.0))


def test_shipped_calibration_targets_only_the_md_campaign_window():
    """The fit sees the MD-Gripper's pooled window alone (the paper's (-19.5, 31.6) deg read in
    cupmech's sign), never a Conv-Cups number or a rate; its parameters start inside their bounds."""
    from cupmech.design.units import UNITS
    from cupmech.study.calibrate import _paper_value
    from cupmech.study.calibrate_campaign import perch_parameter_value

    s = load_calibration_spec(HERE.parent / "studies" / "calibration.toml")
    assert {t.kind for t in s.targets} == {"campaign_window_lower", "campaign_window_upper"}
    assert {t.gripper for t in s.targets} == {"MD"}
    assert sorted(_paper_value(t) for t in s.targets) == [-31.6, 19.5]
    for p in s.parameters:
        f = UNITS[p.unit][1]
        assert p.lower * f <= perch_parameter_value(p.key) <= p.upper * f


@pytest.mark.parametrize("old, new, expect", [
    ('kind = "window_lower"', 'kind = "window_middle"', "targets.0.kind"),
    ("lower = 20.0", "lower = 50.0", "lower must be < upper"),
    ('key = "md_gripper:wheel.alpha_w"', 'key = "alpha_w"', "override 'alpha_w'"),
    ("scale = 1.0", "scale = 0", "targets.0.scale"),
])
def test_bad_calibration_file_one_line_exit_2(tmp_path, capsys, old, new, expect):
    p = tmp_path / "bad.toml"
    p.write_text(SPEC.replace(old, new))
    assert main(["calibrate", str(p), "--out", str(tmp_path / "c.toml")]) == 2
    err = capsys.readouterr().err
    assert expect in err and err.count("\n") == 1
    assert not (tmp_path / "c.toml").exists()


def test_target_in_the_paper_sign_is_converted(tmp_path):
    """A target read with ``convert = "paper_phi_e"`` enters in cupmech's sign: the paper's upper
    limit of the MD window (31.6 deg, its failure edge) is cupmech's lower edge -31.6 deg."""
    from cupmech.study.calibrate import _paper_value

    p = tmp_path / "cal.toml"
    p.write_text(SPEC.replace('column = "phi_e_min_deg"', 'column = "phi_e_max_deg"\nconvert = "paper_phi_e"'))
    t = load_calibration_spec(p).targets[0]
    assert _paper_value(t) == -31.6
    p.write_text(SPEC)
    assert _paper_value(load_calibration_spec(p).targets[0]) == -19.5  # as printed without convert


def test_a_calibration_of_another_model_version_is_refused(tmp_path, monkeypatch, capsys):
    """A fit is only valid for the model it was made with: a file recording another version is
    refused with one line that names the command refitting it (CLI: exit code 2)."""
    from cupmech.design import load_gripper
    from cupmech.errors import CupmechInputError

    cal = tmp_path / "calibration.toml"
    cal.write_text('simulator = "cupmech.simulate:simulate_impact"\nmodel_version = "impact-0.0.1"\n'
                   '[parameters]\n"md_gripper:wheel.spring_stiffness" = { value = 120.0 }\n')
    monkeypatch.setenv("CUPMECH_CALIBRATION", str(cal))
    with pytest.raises(CupmechInputError, match=r"impact-0\.0\.1.*cupmech calibrate studies/calibration\.toml"):
        load_gripper()
    assert main(["design", "show", "md_gripper.toml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "refit with" in err[0]
    # a file without fitted values for the design is not consulted
    cal.write_text('model_version = "impact-0.0.1"\n[parameters]\n')
    assert load_gripper().wheel.spring_stiffness == pytest.approx(150.0)
