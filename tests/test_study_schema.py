"""Study files: shipped studies load; bad study files are rejected with one line and exit code 2."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cupmech.cli.main import main
from cupmech.errors import CupmechInputError
from cupmech.study.schema import load_study
from study_helpers import study_text, write_study

import tomllib

# map studies (cupmech map) have [[sweeps]]; other commands keep their own study files in studies/
STUDIES = sorted(p for p in (Path(__file__).resolve().parents[1] / "studies").glob("*.toml")
                 if "sweeps" in tomllib.loads(p.read_text()))


@pytest.mark.parametrize("path", STUDIES, ids=[p.stem for p in STUDIES])
def test_shipped_studies_load(path):
    s = load_study(path)
    assert s.designs and s.conditions and s.sweeps
    assert s.simulator == "cupmech.simulate:simulate_impact", "shipped studies use the real simulator"
    assert len(s.fingerprint()) == 64


def test_units_converted_to_si(tmp_path):
    s = load_study(write_study(tmp_path, extra='[design_axes."md_gripper:wheel.alpha_w"]\nvalues = [20, 30]\nunit = "deg"\n',
                               designs=('"md_gripper"',)))
    c = s.conditions[0]
    assert c.phi_s == pytest.approx(math.radians(70))
    assert c.key == "70deg" and c.l_zs == 0.25 and c.surface == (0.0, 0.0, 0.0, 0.0)
    att = s.sweeps[1]
    assert att.axis_names == ("phi_e",)
    assert att.axes[0].values[0] == pytest.approx(math.radians(-45))
    assert att.fixed == {"dv_zs": -0.5, "dv_ys": 0.3}
    vel = s.sweeps[0]
    assert vel.axis_names == ("dv_zs", "dv_ys") and vel.fixed == {"phi_e": 0.0}
    assert [d.key for d in s.designs] == ["MD-Gripper [alpha_w=20deg]", "MD-Gripper [alpha_w=30deg]"]
    assert s.designs[0].overrides == {"md_gripper:wheel.alpha_w": pytest.approx(math.radians(20))}


def test_moving_condition_key_and_design_subset(tmp_path):
    conds = ['phi_s = { value = 90, unit = "deg" }\nl_zs = { value = 0.15, unit = "m" }\n'
             'surface_speed = { value = 1.07, unit = "m/s" }\ndesigns = ["md_gripper"]',
             'phi_s = { value = 70, unit = "deg" }\nl_zs = { value = 0.23, unit = "m" }\n'
             'surface_speed = { value = -1.09, unit = "m/s" }']
    s = load_study(write_study(tmp_path, conditions=conds))
    assert [c.key for c in s.conditions] == ["90deg_+1.07mps", "70deg_-1.09mps"]
    assert [(d.name, c.key) for d, c in s.cases()] == [
        ("MD-Gripper", "90deg_+1.07mps"), ("MD-Gripper", "70deg_-1.09mps"), ("Conv-Cups", "70deg_-1.09mps")]
    assert s.conditions[0].surface == (0.0, 0.0, 1.07, 0.0)


def test_fingerprint_changes_with_definition_not_description(tmp_path):
    a = load_study(write_study(tmp_path, name="a")).fingerprint()
    p = write_study(tmp_path, name="a")
    p.write_text(p.read_text().replace('name = "a"', 'name = "a"\ndescription = "other words"'))
    assert load_study(p).fingerprint() == a
    p.write_text(p.read_text().replace("num = 5", "num = 6", 1))
    assert load_study(p).fingerprint() != a


BAD = [
    # (replace old -> new in the good file, fragment that the one-line message must contain)
    ("seed = 7", "seed = -1", "seed"),
    ("seed = 7", "seed = 7\nbogus = 1", "bogus: unknown key"),
    ('phi_s = { value = 70, unit = "deg" }', 'phi_s = { value = 200, unit = "deg" }', "allowed range [0, 180] deg"),
    ('phi_s = { value = 70, unit = "deg" }', 'phi_s = { value = 70, unit = "m" }', "not a unit of rad"),
    ('l_zs = { value = 0.25, unit = "m" }', 'l_zs = { value = -0.25, unit = "m" }', "l_zs"),
    ('l_zs = { value = 0.25, unit = "m" }\n', "", "conditions[0].l_zs: required field is missing"),
    ("start = -45", "start = -120", "allowed range [-90, 90] deg"),
    ('sampling = "grid"', 'sampling = "random"', "sampling"),
    ("coarse = 2", "coarse = 3", "power of 2"),
    ("[sweeps.axes.dv_zs]", "[sweeps.axes.dv_q]", "unknown axis; allowed: dv_zs, dv_ys, phi_e"),
    ("stop = 0.0", "stop = -2.0", "strictly increasing"),
    ('designs = ["md_gripper", "conv_cups"]', 'designs = ["no_such_gripper"]', "designs[0]: design file 'no_such_gripper' not found"),
    ('designs = ["md_gripper", "conv_cups"]', 'designs = []', "designs"),
    ('[sweeps.fixed]\ndv_zs = { value = -0.5, unit = "m/s" }', "[sweeps.fixed]", "dv_zs is neither an axis nor in [sweeps.fixed]"),
    ("[outputs]", '[overrides]\n"md_gripper:wheel.alpha_w" = { value = 30, unit = "deg" }\n[outputs]', "does not use"),
    ("[outputs]", '[overrides]\n"ss_cup:trigger.nope" = { value = 3, unit = "mm" }\n[outputs]', "no numeric field"),
    ("[outputs]", '[overrides]\n"ss_cup:trigger.r_h" = { value = 3, unit = "deg" }\n[outputs]', "not a unit of m"),
    ("[outputs]", '[overrides]\n"ss_cup:trigger.r_h" = { value = 300, unit = "mm" }\n[outputs]', "r_h"),
    ("seed = 7", 'seed = 7\nfidelity = "ultra"', "fidelity"),
    ('simulator = "', 'simulator = "nocolon" #', "simulator"),
    ("num = 5", "num = 5\nvalues = [1, 2]", "either values or start/stop/num"),
    ("seed = 7", "seed = [", "invalid TOML"),
]


@pytest.mark.parametrize("old,new,fragment", BAD, ids=[b[2][:30] for b in BAD])
def test_bad_study_rejected_one_line_exit_2(tmp_path, capsys, old, new, fragment):
    p = tmp_path / "bad.toml"
    good = study_text()
    assert old in good
    p.write_text(good.replace(old, new, 1))
    with pytest.raises(CupmechInputError):
        load_study(p)
    rc = main(["map", str(p), "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("cupmech: error: ") and str(p) in lines[0]
    assert fragment in lines[0], lines[0]
    assert not (tmp_path / "out" / "points.d").exists(), "nothing is written for a bad study"


def test_missing_study_file(tmp_path, capsys):
    assert main(["map", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "study file not found" in capsys.readouterr().err


@pytest.mark.parametrize("args,fragment", [(["--workers", "0"], "--workers"), (["--scheduler", "udp://x"], "--scheduler")])
def test_bad_cli_arguments(tmp_path, capsys, args, fragment):
    p = write_study(tmp_path)
    try:
        rc = main(["map", str(p), "--out", str(tmp_path / "o"), *args])
    except SystemExit as exc:  # argparse errors exit directly
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]


def test_fingerprint_follows_design_values_and_calibration(tmp_path, monkeypatch):
    import shutil

    from cupmech.design import geometry_dir

    for f in ("md_gripper.toml", "conv_cups.toml", "ss_cup.toml"):
        shutil.copy(geometry_dir() / f, tmp_path / f)
    p = write_study(tmp_path)
    base = load_study(p).fingerprint()
    cup = tmp_path / "ss_cup.toml"
    cup.write_text("# a comment changes nothing\n" + cup.read_text())
    assert load_study(p).fingerprint() == base
    cup.write_text(cup.read_text().replace('r_h = { value = 6.5, unit = "mm"', 'r_h = { value = 6.6, unit = "mm"'))
    assert load_study(p).fingerprint() != base
    cal = tmp_path / "cal.toml"
    from cupmech.study.calibrate_campaign import version_header

    cal.write_text("\n".join(version_header(None, False))
                   + '\n[parameters]\n"md_gripper:wheel.spring_stiffness" = { value = 120.0 }\n')
    monkeypatch.setenv("CUPMECH_CALIBRATION", str(cal))
    with_cal = load_study(p).fingerprint()
    monkeypatch.setenv("CUPMECH_CALIBRATION", "none")
    assert load_study(p).fingerprint() != with_cal
