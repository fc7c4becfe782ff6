"""Every design file loads; bad input is rejected with one line naming file, field and range."""

import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import cupmech
from cupmech.cli.main import main
from cupmech.design import geometry_dir, load_design

FILES = sorted(p.name for p in geometry_dir().glob("*.toml"))


def test_all_shipped_files_are_found():
    assert {"ss_cup.toml", "md_gripper.toml", "conv_cups.toml", "quadrotor.toml", "pneumatics.toml",
            "surface_glass.toml", "model.toml"} <= set(FILES)


@pytest.mark.parametrize("name", FILES)
def test_design_file_loads_with_sources(name):
    d = load_design(geometry_dir() / name)
    assert d.name
    prov = d.provenance
    assert prov, "every quantity carries its source"
    assert all(q["source"] for q in prov.values())


def test_units_are_converted_to_si():
    cup = cupmech.load_cup()
    assert cup.dimensions.D1 == pytest.approx(0.030)
    g = cupmech.load_gripper()
    assert g.wheel.alpha_w == pytest.approx(math.radians(30))
    assert g.wheel.r_w == pytest.approx(0.0657)
    assert cupmech.load_pneumatics().pump.max_vacuum == pytest.approx(61.5e3)
    assert cupmech.load_pneumatics().pump.free_flow == pytest.approx(2e-3 / 60)


def test_models_are_frozen():
    cup = cupmech.load_cup()
    with pytest.raises(Exception):
        cup.dimensions.D1 = 1.0


def _bad(tmp_path, name, old, new):
    src = (geometry_dir() / name).read_text()
    assert old in src
    d = tmp_path / "g"
    d.mkdir(exist_ok=True)
    for f in geometry_dir().glob("*.toml"):
        shutil.copy(f, d / f.name)
    (d / name).write_text(src.replace(old, new, 1))
    return d / name


@pytest.mark.parametrize("name, old, new, expect", [
    ("ss_cup.toml", 'D1 = { value = 30.0', 'D1 = { value = -30.0', ["dimensions.D1", "allowed range (0, 0.2] m"]),
    ("ss_cup.toml", 'D1 = { value = 30.0', 'D1 = { value = nan', ["dimensions.D1", "finite"]),
    ("ss_cup.toml", 'D1 = { value = 30.0', 'D1 = { value = "thirty"', ["dimensions.D1"]),
    ("ss_cup.toml", 'D1 = { value = 30.0, unit = "mm"', 'D1 = { value = 30.0, unit = "kg"', ["dimensions.D1", "unit 'kg'"]),
    ("ss_cup.toml", '[dimensions]', '[dimensions]\nD9 = { value = 1.0, unit = "mm", source = "assumed" }', ["dimensions.D9", "unknown"]),
    ("md_gripper.toml", 'alpha_w = { value = 30.0', 'alpha_w = { value = 120.0', ["wheel.alpha_w", "allowed range"]),
    ("quadrotor.toml", 'system = { value = 0.945, unit = "kg", source = "Table II"', 'system = { value = 0.945, unit = "kg"', ["mass.system", "source"]),
    ("pneumatics.toml", '[pump]', 'colour = "red"\n[pump]', ["colour", "unknown key"]),
])
def test_bad_input_one_line(tmp_path, capsys, name, old, new, expect):
    path = _bad(tmp_path, name, old, new)
    with pytest.raises(cupmech.CupmechInputError) as ei:
        load_design(path)
    msg = str(ei.value)
    assert "\n" not in msg and str(path) in msg
    for e in expect:
        assert e in msg
    assert main(["design", "show", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_cli_bad_input_exit_code_no_traceback(tmp_path):
    path = _bad(tmp_path, "ss_cup.toml", 't1 = { value = 1.0', 't1 = { value = 0.0')
    r = subprocess.run([sys.executable, "-m", "cupmech", "design", "show", str(path)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and r.stderr.strip().count("\n") == 0
    assert "dimensions.t1" in r.stderr


def test_design_show_json_has_derived_quantities(capsys):
    import json

    assert main(["design", "show", "md_gripper.toml", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    d = obj["derived"]
    assert d["adhesion_total_N"] == pytest.approx(86.9, abs=0.05)
    assert d["friction_capacity_total_N"] == pytest.approx(26.1, abs=0.05)
    assert d["activation_force_N"] > 0 and d["E_outer_Pa"] > 1e6


def test_import_is_light():
    r = subprocess.run([sys.executable, "-c", "import cupmech, sys; "
                        "bad=[m for m in ('exudyn','matplotlib','dask','distributed','trimesh') if m in sys.modules]; "
                        "print(bad); sys.exit(1 if bad else 0)"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout


def test_design_file_edited_between_loads_is_read_again(tmp_path):
    """Design files are parsed once per version (a sweep loads the same files for every point):
    an edit, even within the same second, is seen on the next load, and a caller changing a
    loaded table does not change the next load."""
    from cupmech.design.loader import _read_toml

    src = geometry_dir() / "ss_cup.toml"
    p = tmp_path / "ss_cup.toml"
    shutil.copy(src, p)
    c0 = load_design(p)
    text = p.read_text()
    old = c0.dimensions.t1
    p.write_text(text.replace("t1 = { value = 1.0,", "t1 = { value = 1.25,", 1))
    c1 = load_design(p)
    assert "t1 = { value = 1.0," in text and c1.dimensions.t1 == pytest.approx(old * 1.25)
    raw = _read_toml(p)
    raw["dimensions"].clear()
    assert _read_toml(p)["dimensions"]
