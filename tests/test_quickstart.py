"""The README's designer quick start, step by step, at reduced size (the README's own commands
with smaller grids where a step runs a study)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from cupmech.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _run(argv, capsys):
    code = main(argv)
    return code, capsys.readouterr()


def test_readme_keeps_the_ci_command():
    assert 'python3 -m venv .venv && .venv/bin/pip install -q -e ".[test]" && .venv/bin/python -m pytest' in README
    assert ".venv/bin/cupmech reproduce --out out/reproduce" in README


def test_readme_files_exist():
    for rel in re.findall(r"\((docs/[^)\s]+)\)", README) + ["studies/design_outer_shore_a.toml",
                                                           "studies/scenario_example.json", "studies/smoke.toml",
                                                           "studies/readme_figure.toml"]:
        assert (ROOT / rel).exists(), rel


def test_step1_one_impact_with_an_override(capsys):
    code, cap = _run(["impact", "--gripper", "md_gripper.toml", "--phi-s", "70", "--dv-ys", "0.3", "--dv-zs", "-0.5",
                      "--phi-e", "0", "--override", "md_gripper:wheel.spring_stiffness=200", "--json"], capsys)
    assert code == 0, cap.err
    r = json.loads(cap.out)
    assert r["outcome"] in ("success", "v_failure", "a_failure") and r["fidelity"] == "reduced"


def test_step1_python_example_and_to_pandas_columns():
    from cupmech.simulate import simulate_impact

    r = simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, record=True,
                        record_every=50)
    assert (r.outcome, r.mode) == ("success", "held") and "front/neg" in r.cup
    df = r.to_pandas()
    documented = (ROOT / "docs" / "impact_output.md").read_text()
    for col in df.columns:  # every column is documented, by name or by its <cup>:/slider<i>: pattern
        key = re.sub(r"^(front|rear)/(neg|mid|pos|fixed):", "<cup>:", col)
        key = re.sub(r"^slider\d:", "slider<i>:", key)
        assert f"`{key}`" in documented or f"`{key.split(':')[-1]}" in documented or col in documented, col


def test_step2_a_reduced_impact_of_another_lip_is_refused_in_one_line(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("CUPMECH_LIP_CACHE", str(tmp_path))  # no cached fits
    code, cap = _run(["impact", "--phi-s", "70", "--dv-ys", "0.3", "--dv-zs", "-0.5", "--phi-e", "0",
                      "--override", "ss_cup:materials.outer_shore_a=35"], capsys)
    assert code == 2 and len(cap.err.strip().splitlines()) == 1 and "35 Shore A" in cap.err
    assert "Traceback" not in cap.err


def test_step2_study_declares_one_lip_per_shore_a():
    from cupmech.study.schema import load_study

    s = load_study(ROOT / "studies" / "design_outer_shore_a.toml")
    assert s.fidelity == "reduced"
    assert [d.key for d in s.designs] == ["MD-Gripper [outer_shore_a=35Shore A]", "MD-Gripper [outer_shore_a=45Shore A]"]
    assert [d.overrides["ss_cup:materials.outer_shore_a"] for d in s.designs] == [35.0, 45.0]


@pytest.mark.slow
def test_step2_the_shore_a_study_fits_a_lip_per_design(tmp_path, capsys, monkeypatch):
    """The whole step 2 (a lip law fitted to the 35 A lip: minutes on 2 cores), marked slow."""
    monkeypatch.setenv("CUPMECH_LIP_CACHE", str(tmp_path / "lips"))
    code, cap = _run(["map", str(ROOT / "studies" / "design_outer_shore_a.toml"), "--out", str(tmp_path / "shore"),
                      "--no-progress"], capsys)
    assert code == 0, cap.err
    s = json.loads((tmp_path / "shore" / "summary.json").read_text())
    assert set(s["designs"]) == {"MD-Gripper [outer_shore_a=35Shore A]", "MD-Gripper [outer_shore_a=45Shore A]"}


def test_step3_map_terminal_plan(tmp_path, capsys):
    study = tmp_path / "mini.toml"  # studies/smoke.toml's velocity sweep only
    text = (ROOT / "studies" / "smoke.toml").read_text()
    study.write_text(text[:text.index('[[sweeps]]\nname = "attitude"')])
    code, cap = _run(["map", str(study), "--out", str(tmp_path / "smoke"), "--no-progress"], capsys)
    assert code == 0, cap.err
    summary = tmp_path / "smoke" / "summary.json"
    term = json.loads(summary.read_text())["designs"]["MD-Gripper"]["70deg"]["terminal"]
    assert {"dv_ys", "dv_zs", "margin", "l_zs", "states"} <= set(term)
    code, cap = _run(["plan", "--scenario", str(ROOT / "studies" / "scenario_example.json"), "--json"], capsys)
    assert code == 0 and json.loads(cap.out)["feasible"]
    sc = json.loads((ROOT / "studies" / "scenario_example.json").read_text())
    for k in ("dv_ys", "dv_zs", "l_zs"):
        sc.pop(k)
    mine = tmp_path / "my_scenario.json"
    mine.write_text(json.dumps(sc))
    code, cap = _run(["plan", "--scenario", str(mine), "--summary", str(summary), "--design", "MD-Gripper", "--json"],
                     capsys)
    assert code == 0, cap.err
    out = json.loads(cap.out)
    assert out["feasible"] and out["conditions"]["dv_zs"] == pytest.approx(term["dv_zs"])


def _run_readme_block(text: str, name: str, tmp_path, monkeypatch) -> dict:
    """Run the first Python block of ``text`` in ``tmp_path`` with the smoke study's velocity
    sweep as ``studies/smoke.toml``; returns its namespace."""
    code = text[text.index("```python") + 9:text.index("```", text.index("```python") + 9)]
    study = tmp_path / "studies" / "smoke.toml"
    study.parent.mkdir()
    smoke = (ROOT / "studies" / "smoke.toml").read_text()
    study.write_text(smoke[:smoke.index('[[sweeps]]\nname = "attitude"')])
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, name, "exec"), ns)
    return ns


def test_first_screen_python_example(tmp_path, monkeypatch):
    """The README's first Python block runs as printed (on the smoke study's velocity sweep)."""
    ns = _run_readme_block(README, "README first screen", tmp_path, monkeypatch)
    assert (tmp_path / "out" / "smoke" / "summary.json").exists()
    assert ns["r"].outcome in ("success", "v_failure", "a_failure") and len(ns["df"]) > 0


def test_step4_python_api(tmp_path, monkeypatch):
    ns = _run_readme_block(README[README.index("### 4. The Python API"):], "README step 4", tmp_path, monkeypatch)
    assert ns["res"].status == "found" and ns["r"].outcome in ("success", "v_failure", "a_failure")
