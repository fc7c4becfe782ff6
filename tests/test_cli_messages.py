"""What the command line tells a first-time user: the binding planner limit, ``impact --override``,
the kernel-compilation notice, ``plan --help`` and readable plot labels."""

from __future__ import annotations

import json
import math

import pytest

from cupmech.cli.main import main


def _run(argv, capsys):
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap


# a terminal point below z_min: the surface at z = 0 with l_zs = 0.25 m along Z_s of a 70 deg surface
LOW = {"y0": -1.5, "z0": 0.15, "ys": 0.0, "zs": 0.0, "phi_s_deg": 70.0, "dv_ys": 0.3, "dv_zs": -0.5, "l_zs": 0.25}


def _limits():
    from cupmech.design import load_quadrotor
    from cupmech.planner import PlannerLimits

    return PlannerLimits.from_design(load_quadrotor(None))


def test_binding_limit_names_z_min_for_a_terminal_point_below_it():
    from cupmech.planner import QuadState, SurfacePrediction, TerminalConditions, plan
    from cupmech.planner.search import binding_limit

    L = _limits()
    S0 = QuadState(LOW["y0"], LOW["z0"], 0, 0, 0, 0)
    pred = SurfacePrediction(0.0, 0.0, 0.0, 0.0, math.radians(70))
    cond = TerminalConditions(0.3, -0.5, 0.25)
    assert plan(S0, pred, cond, L).status == "infeasible"
    b = binding_limit(S0, pred, cond, L)
    # the rendezvous point itself: z_T = 0.25 cos(70 deg) = 0.086 m < z_min = 0.1 m
    assert b["limit"] == "z_min" and b["bound"] == L.z_min and b["unit"] == "m"
    assert b["worst"] < L.z_min and not b["feasible"] and "z_min" in b["violated"]


def test_binding_limit_names_v_max_for_a_surface_out_of_reach():
    from cupmech.planner import QuadState, SurfacePrediction, TerminalConditions, plan
    from cupmech.planner.search import binding_limit

    L = _limits()
    S0 = QuadState(0.0, 1.2, 0, 0, 0, 0)
    pred = SurfacePrediction(400.0, 1.5, 0.0, 0.0, math.radians(70))  # 400 m in 10 s: 40 m/s > v_max
    cond = TerminalConditions(0.3, -0.5, 0.25)
    assert not plan(S0, pred, cond, L).feasible
    b = binding_limit(S0, pred, cond, L)
    assert b["limit"] == "v_max" and b["worst"] > L.v_max


def test_binding_limit_of_a_feasible_scenario_is_marked_feasible():
    from cupmech.planner import QuadState, SurfacePrediction, TerminalConditions
    from cupmech.planner.search import binding_limit

    b = binding_limit(QuadState(0.0, 1.2, 0, 0, 0, 0), SurfacePrediction(2.5, 1.5, 0, 0, math.radians(70)),
                      TerminalConditions(0.3, -0.5, 0.25), _limits())
    assert b["feasible"] and b["violated"] == []


def test_plan_infeasible_names_the_binding_limit(tmp_path, capsys):
    p = tmp_path / "low.json"
    p.write_text(json.dumps(LOW))
    code, cap = _run(["plan", "--scenario", str(p)], capsys)
    assert code == 0
    line = cap.out.strip()
    assert line.startswith("infeasible: limit z_min binds") and "z_min = 0.1 m" in line
    code, cap = _run(["plan", "--scenario", str(p), "--json"], capsys)
    out = json.loads(cap.out)
    assert out["feasible"] is False and out["binding"]["limit"] == "z_min"


def test_plan_feasible_has_no_binding(tmp_path, capsys):
    from cupmech.cli.plan import FIELDS  # noqa: F401  (the documented schema's fields)

    sc = dict(LOW, zs=1.2, z0=1.0)
    p = tmp_path / "ok.json"
    p.write_text(json.dumps(sc))
    code, cap = _run(["plan", "--scenario", str(p), "--json"], capsys)
    out = json.loads(cap.out)
    assert code == 0 and out["feasible"] and out["binding"] is None


def test_plan_help_gives_the_summary_key_and_defines_f_max(capsys):
    with pytest.raises(SystemExit) as e:
        main(["plan", "--help"])
    assert e.value.code == 0
    text = " ".join(capsys.readouterr().out.split()).replace("- ", "-")  # argparse wraps at hyphens
    assert "MD-Gripper" in text and "md_gripper" not in text
    assert "F_max [N] is the upper bound of each rotor pair's lift" in text and "9.26 N" in text
    assert "scenario_example.json" in text


def test_scenario_example_file_plans(capsys):
    from pathlib import Path

    ex = Path(__file__).resolve().parents[1] / "studies" / "scenario_example.json"
    code, cap = _run(["plan", "--scenario", str(ex), "--json"], capsys)
    assert code == 0, cap.err
    assert json.loads(cap.out)["feasible"] is True


@pytest.mark.parametrize("override, words", [
    ("surface:contact.mu=-1", ["surface:contact.mu", "allowed range [0, 3]"]),
    ("md_gripper:wheel.spring_stiffness=-3", ["wheel.spring_stiffness", "allowed range [0, 100000] N/m"]),
    ("surface:contact.foo=1", ["contact.foo", "no such field"]),
    ("surface:contact.mu=abc", ["surface:contact.mu", "finite number"]),
    ("mu=0.3", ["KEY = <stem>:<section>.<key>"]),
    ("nosuch:contact.mu=0.3", ["unknown design stem 'nosuch'"]),
])
def test_impact_override_bad_input_one_line_exit_2(capsys, monkeypatch, override, words):
    import cupmech.simulate

    def never(*a, **k):  # refused before anything is simulated
        raise AssertionError("simulated despite a bad override")

    monkeypatch.setattr(cupmech.simulate, "simulate_impact", never)
    code, cap = _run(["impact", "--phi-s", "70", "--dv-ys", "0.3", "--dv-zs", "-0.5", "--phi-e", "0",
                      "--override", override], capsys)
    assert code == 2 and cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cupmech: error:") and "Traceback" not in cap.err
    for w in words:
        assert w in lines[0]


class _Result:
    def to_dict(self):
        return {"outcome": "success"}


def test_impact_override_reaches_the_simulation_and_cold_kernels_are_announced(capsys, monkeypatch):
    import cupmech.cli.impact as cli_impact
    import cupmech.simulate

    seen = {}

    def fake(*a, **k):
        seen.update(k)
        return _Result()

    monkeypatch.setattr(cupmech.simulate, "simulate_impact", fake)
    monkeypatch.setattr(cli_impact, "kernels_cold", lambda fidelity="reduced": True)
    code, cap = _run(["impact", "--phi-s", "70", "--dv-ys", "0.3", "--dv-zs", "-0.5", "--phi-e", "0", "--json",
                      "--override", "md_gripper:wheel.spring_stiffness=200",
                      "--override", "quadrotor:mass.system=1.0"], capsys)
    assert code == 0
    assert seen["overrides"] == {"md_gripper:wheel.spring_stiffness": 200.0, "quadrotor:mass.system": 1.0}
    assert cap.err.strip() == "cupmech: compiling kernels (first run only, 10-20 s)..."
    monkeypatch.setattr(cli_impact, "kernels_cold", lambda fidelity="reduced": False)
    code, cap = _run(["impact", "--phi-s", "70", "--dv-ys", "0.3", "--dv-zs", "-0.5", "--phi-e", "0", "--json"], capsys)
    assert code == 0 and cap.err == "" and seen["overrides"] is None


def test_kernels_cold_reads_the_stamp(tmp_path, monkeypatch):
    from cupmech.cli.impact import kernels_cold
    from cupmech.model import _jit

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert kernels_cold() is _jit.JIT_ENABLED  # an empty cache folder: compiles
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "impact.prestep_kernel-1.py311.nbi").write_text("")
    assert kernels_cold() is False


def test_plot_labels_set_multi_word_units_apart():
    from cupmech.export.plots import readable

    assert readable("MD-Gripper [outer_shore_a=35Shore A], 70deg") == "MD-Gripper [outer_shore_a=35 Shore A], 70deg"
    assert readable("r_h=6.5mm") == "r_h=6.5mm" and readable(None) is None


def test_design_study_plot_shows_shore_a_apart():
    from cupmech.export.plots import plot_design_study

    entry = {"design": "MD-Gripper", "variant": {"ss_cup:materials.outer_shore_a": 35.0},
             "rectangle": {"dv_zs_min": -1.0, "dv_zs_max": 0.0, "dv_ys_min": -1.0, "dv_ys_max": 1.0}}
    summary = {"designs": {"MD-Gripper [outer_shore_a=35Shore A]": {"70deg": entry}}}
    ax = plot_design_study(summary, "ss_cup:materials.outer_shore_a", quantity="rectangle", unit="Shore A")
    assert ax.get_xlabel() == "outer_shore_a (Shore A)"
    assert all("35Shore" not in t.get_text() for t in ax.get_legend().get_texts())
