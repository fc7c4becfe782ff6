"""cupmech explore: closed forms of its pieces, bad input, the resumed search, the smoke study.

* closed forms: the window's edges in the paper's sign, design ids, the mass's linearity in the
  densities, the D1 -> free-length relation, the front's ranking;
* bad input: one line naming the field, exit 2, nothing written;
* resume: a search killed between two asks of a generation (trials left running in the optuna
  storage) and started again ends with the front of an uninterrupted search of the same seed
  (test simulator, exact equality);
* the shipped smoke study end to end (CI): the outputs and their keys, and the paper design's
  re-simulated campaign share equal to the campaign's own recorded impact outcomes (same model).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from cupmech.cli.main import main
from cupmech.errors import CupmechInputError

ROOT = Path(__file__).resolve().parents[1]
FAKE = ROOT / "tests" / "fake_simulator.py"


def _study_text(extra: str = "", params: str | None = None, sim: bool = True) -> str:
    p = params if params is not None else """
[parameters."md_gripper:wheel.alpha_w"]
low = 20
high = 40
unit = "deg"
source = "test"

[parameters."ss_cup:trigger.r_h"]
low = 6.3
high = 6.8
unit = "mm"
source = "test"
"""
    return ('name = "explore_test"\nseed = 3\ndesigns = ["md_gripper"]\n'
            + (f'simulator = "{FAKE}:fake_simulator"\n' if sim else "") + """
[[conditions]]
phi_s = { value = 70, unit = "deg" }
l_zs = { value = 0.25, unit = "m" }

[[sweeps]]
name = "velocity"
[sweeps.axes.dv_zs]
values = [-1.5, -1.0, -0.5, -0.1]
unit = "m/s"
[sweeps.axes.dv_ys]
values = [-1.0, 0.0, 1.0]
unit = "m/s"

[[sweeps]]
name = "attitude"
[sweeps.axes.phi_e]
values = [-40, -25, -10, 0, 10, 25, 40]
unit = "deg"
[sweeps.fixed]
dv_zs = { value = -0.5, unit = "m/s" }
dv_ys = { value = 0.3, unit = "m/s" }

[mass]
holder_density = { value = 1175, unit = "kg/m^3", source = "test" }
wheel_density = { value = 1175, unit = "kg/m^3", source = "test" }
sections = 16
""" + p + extra)


# ----------------------------------------------------------------------------- closed forms
def test_window_edges_in_the_papers_sign():
    """cupmech's window [-44, 16] deg is the paper's [-16, 44] deg (the sign of phi_e flips)."""
    from cupmech.explore.evaluate import objectives_of

    o = objectives_of({"attitude_window": {"lower": math.radians(-44.0), "upper": math.radians(16.0)},
                       "rectangle": {"dv_zs_min": -1.3, "dv_zs_max": 0.0, "dv_ys_min": -1.5, "dv_ys_max": 1.8}})
    assert o["window_lower_paper"] == pytest.approx(-16.0)
    assert o["window_upper_paper"] == pytest.approx(44.0)
    assert o["window_width"] == pytest.approx(60.0)
    assert o["rectangle_dv_zs"] == pytest.approx(1.3) and o["rectangle_dv_ys"] == pytest.approx(3.3)
    assert o["rectangle_area"] == pytest.approx(1.3 * 3.3)
    none = objectives_of({"attitude_window": None, "rectangle": None})
    assert none["window_width"] == 0.0 and none["rectangle_area"] == 0.0 and math.isnan(none["window_lower_paper"])


def test_design_id_depends_on_values_only():
    from cupmech.explore.evaluate import design_id

    a = design_id({"x:a.b": 0.1, "x:a.c": 2.0})
    assert a == design_id({"x:a.c": 2.0, "x:a.b": 0.1 + 1e-18})
    assert a != design_id({"x:a.b": 0.1, "x:a.c": 2.0000001})


def test_mass_is_linear_in_the_densities():
    """Each solid's mass is its mesh volume times its material's density."""
    from cupmech.design import load_gripper
    from cupmech.explore.mass import solid_masses

    g = load_gripper("md_gripper.toml")
    m1 = solid_masses(g, 1000.0, 1000.0, 16)
    m2 = solid_masses(g, 2000.0, 3000.0, 16)
    for k in m1:
        part = k.rpartition("/")[2]
        f = 1.0 if part in ("outer", "trigger") else (2.0 if part == "holder" else 3.0)
        assert m2[k] == pytest.approx(f * m1[k], rel=1e-12)


def test_d1_sets_the_lip_free_length(tmp_path):
    """A D1 parameter moves the mouth along the cone: the free length by dD1 / (2 sin(cone angle))."""
    from cupmech.explore.schema import parse_explore_study
    import tomllib

    raw = tomllib.loads(_study_text(params='[parameters."ss_cup:dimensions.D1"]\nlow = 26\nhigh = 34\nunit = "mm"\n'
                                    'source = "test"\n'))
    st = parse_explore_study(raw, tmp_path / "s.toml")
    # the design files' D1 (30 mm) gives their own lip (free length 9.8 mm, the relation's 9.77 rounded)
    assert st.overrides({"ss_cup:dimensions.D1": 0.030})["ss_cup:lip.free_length"] == pytest.approx(0.0098, rel=1e-12)
    ovr = st.overrides({"ss_cup:dimensions.D1": 0.034})
    assert ovr["ss_cup:lip.free_length"] == pytest.approx(0.0098 + 0.002 / math.sin(math.radians(55.0)), rel=1e-9)


def test_parameter_grid(tmp_path):
    """A step puts values on low + k step (clamped to the bounds); the search asks on the grid."""
    import tomllib

    from cupmech.explore.optimise import search
    from cupmech.explore.schema import parse_explore_study

    txt = _study_text('[optimise]\npopulation = 3\ngenerations = 2\nobjectives = ["window_width", "mass"]\n',
                      '[parameters."md_gripper:wheel.alpha_w"]\nlow = 20\nhigh = 40\nunit = "deg"\nstep = 5\n'
                      'source = "t"\n')
    st = parse_explore_study(tomllib.loads(txt), tmp_path / "s.toml")
    p = st.parameters[0]
    assert p.step == pytest.approx(math.radians(5.0))
    assert p.snap(math.radians(27.4)) == pytest.approx(math.radians(25.0))
    assert p.snap(math.radians(41.0)) == pytest.approx(math.radians(40.0))
    asked = []

    def evaluate(designs, batch):
        asked.extend(d[p.key] for d in designs)
        return [{"design_id": str(i), "window_width": 1.0, "mass": 1.0} for i, _ in enumerate(designs)]

    search(st, tmp_path, evaluate)
    assert len(asked) == 6
    for v in asked:
        k = (v - p.low) / p.step
        assert abs(k - round(k)) < 1e-9
    bad = txt.replace("step = 5", "step = 3")
    with pytest.raises(CupmechInputError, match="step: must divide"):
        parse_explore_study(tomllib.loads(bad), tmp_path / "s.toml")


def test_best_designs_by_mean_rank(tmp_path):
    import tomllib

    from cupmech.explore.run import best_designs
    from cupmech.explore.schema import parse_explore_study

    st = parse_explore_study(tomllib.loads(_study_text('[optimise]\nobjectives = ["window_width", "mass"]\n')),
                             tmp_path / "s.toml")
    front = [{"trial": 0, "window_width": 50.0, "mass": 30.0}, {"trial": 1, "window_width": 40.0, "mass": 10.0},
             {"trial": 2, "window_width": 45.0, "mass": 20.0}]
    # ranks (width desc, mass asc): 0 -> 0 + 2, 1 -> 2 + 0, 2 -> 1 + 1: all 2, ties by trial
    assert [r["trial"] for r in best_designs(st, front, 2)] == [0, 1]


@pytest.mark.parametrize("name", ["explore_smoke", "explore_md_gripper"])
def test_shipped_explore_studies_load(name):
    from cupmech.explore.schema import load_explore_study

    st = load_explore_study(name)
    assert st.base.simulator == "cupmech.simulate:simulate_impact", "shipped studies use the real simulator"
    for p in st.parameters:
        assert p.low < p.high and p.source
    assert len(st.fingerprint()) == 64


def test_the_real_search_declares_the_issues_parameters():
    from cupmech.explore.schema import load_explore_study

    keys = set(load_explore_study("explore_md_gripper").keys)
    assert {"md_gripper:wheel.alpha_w", "md_gripper:wheel.r_w", "md_gripper:wheel.spring_stiffness",
            "md_gripper:wheel.travel", "ss_cup:dimensions.t1", "ss_cup:materials.outer_shore_a", "ss_cup:dimensions.D1",
            "ss_cup:trigger.r_h", "pneumatics:pump.max_vacuum", "surface_glass:contact.mu"} <= keys


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("extra, params, needle", [
    ("", '[parameters."md_gripper:wheel.alpha_w"]\nlow = 40\nhigh = 20\nunit = "deg"\nsource = "t"\n', "low < high"),
    ("", '[parameters."md_gripper:wheel.nope"]\nlow = 1\nhigh = 2\nunit = "1"\nsource = "t"\n', "no numeric field"),
    ("", '[parameters."md_gripper:wheel.alpha_w"]\nlow = 20\nhigh = 40\nunit = "m"\nsource = "t"\n', "unit"),
    ('[optimise]\nobjectives = ["speed"]\n', None, "unknown objective"),
    ('[sensitivity]\nsobol_n = 3\n', None, "power of 2"),
    ('[optimise]\nobjectives = ["campaign_success"]\n', None, "campaign_success needs"),
])
def test_bad_study_one_line_exit_2_nothing_written(tmp_path, capsys, extra, params, needle):
    f = tmp_path / "bad.toml"
    f.write_text(_study_text(extra, params))
    out = tmp_path / "out"
    assert main(["explore", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err
    assert not out.exists()


def test_other_study_in_dir_refused(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(_study_text())
    out = tmp_path / "out"
    out.mkdir()
    (out / "explore.json").write_text(json.dumps({"study": "other", "fingerprint": "x", "model_version": "y"}))
    assert main(["explore", str(f), "--out", str(out)]) == 2
    assert "--fresh" in capsys.readouterr().err


# ----------------------------------------------------------------------------- resume
def _front(out: Path):
    s = json.loads((out / "summary.json").read_text())
    return [{k: v for k, v in r.items()} for r in s["pareto"]["designs"]]


def test_killed_search_resumes_to_the_same_front(tmp_path, monkeypatch):
    from cupmech.explore import optimise
    from cupmech.explore.run import run_explore

    f = tmp_path / "s.toml"
    f.write_text(_study_text('[optimise]\npopulation = 4\ngenerations = 3\nobjectives = ["window_width", '
                             '"rectangle_area", "mass"]\n'))
    a = run_explore(f, tmp_path / "a", workers=1, progress=False, quiet=True)
    n_a = len(a.to_pandas())

    def kill(number):
        if number == 6:          # the third ask of the second generation: trials 4-6 left running
            raise KeyboardInterrupt

    monkeypatch.setattr(optimise, "_after_ask", kill)
    with pytest.raises(KeyboardInterrupt):
        run_explore(f, tmp_path / "b", workers=1, progress=False, quiet=True)
    import optuna

    st = optuna.load_study(study_name=None, storage=f"sqlite:///{tmp_path / 'b' / 'optuna.db'}")
    assert [t.state.name for t in st.trials] == ["COMPLETE"] * 4 + ["RUNNING"] * 3
    monkeypatch.setattr(optimise, "_after_ask", lambda number: None)
    b = run_explore(f, tmp_path / "b", workers=1, progress=False, quiet=True)
    assert _front(tmp_path / "a") == _front(tmp_path / "b")
    assert len(_front(tmp_path / "a")) >= 1
    assert len(b.to_pandas()) == n_a


def test_designs_whose_lip_cannot_be_fitted_are_infeasible(tmp_path, monkeypatch):
    """The real simulator, a t1 parameter and lip fits that never converge: the designs of other
    lips are recorded as infeasible (zero window, rectangle and campaign share, their reason),
    told to the search as failed trials (an empty front), and the run completes."""
    from cupmech.explore.run import run_explore
    from cupmech.model import liplaw

    monkeypatch.setenv("CUPMECH_LIP_CACHE", str(tmp_path / "lips"))
    monkeypatch.setattr(liplaw, "_fit_task", lambda task: (_ for _ in ()).throw(RuntimeError("SolveDynamic terminated")))
    f = tmp_path / "s.toml"
    f.write_text(_study_text('[optimise]\npopulation = 2\ngenerations = 1\nobjectives = ["window_width", "mass"]\n',
                             '[parameters."ss_cup:dimensions.t1"]\nlow = 0.6\nhigh = 1.6\nunit = "mm"\nsource = "t"\n',
                             sim=False).replace("values = [-1.5, -1.0, -0.5, -0.1]", "values = [-0.5]")
                 .replace("values = [-40, -25, -10, 0, 10, 25, 40]", "values = [0]"))
    run = run_explore(f, tmp_path / "out", workers=1, progress=False, quiet=True)
    s = run.summary
    assert len(s["infeasible"]) == 2 and all("SolveDynamic terminated" in r["infeasible"] for r in s["infeasible"])
    assert s["pareto"]["designs"] == []
    d = run.to_pandas().set_index("design_id")
    assert d.loc[s["paper_design"]["design_id"], "infeasible"] == ""          # the paper's lip is the table's
    bad = d[d["infeasible"] != ""]
    assert (bad["window_width"] == 0).all() and (bad["campaign_success"] == 0).all() and (bad["mass"] > 0).all()


# ----------------------------------------------------------------------------- smoke study (CI)
def test_smoke_study(tmp_path):
    """studies/explore_smoke.toml end to end on the reduced model (and one full-model point)."""
    out = tmp_path / "smoke"
    assert main(["explore", "explore_smoke", "--out", str(out), "--no-progress", "--workers", "2"]) == 0
    s = json.loads((out / "summary.json").read_text())
    for k in ("sensitivity", "pareto", "verified", "study", "model_version"):
        assert k in s
    assert len(s["study"]["fingerprint"]) == 64
    assert set(s["sensitivity"]) == {"morris", "sobol"}
    m = s["sensitivity"]["morris"]["indices"]["window_width"]
    assert set(m) == {"md_gripper:wheel.alpha_w", "md_gripper:wheel.spring_stiffness", "ss_cup:trigger.r_h"}
    assert s["pareto"]["designs"] and len(s["verified"]) == 1 and s["verified"][0]["n_points"] == 1
    # the paper's design re-simulated at the campaign's contact states gives the campaign's own impact outcomes
    assert s["paper_design"]["campaign_success"] == pytest.approx(s["campaign"]["recorded_success"], abs=1e-12)
    assert 10.0 < s["paper_design"]["mass"] < 60.0          # grams; the paper: 52 g for both grippers
    import pandas as pd

    d = pd.read_parquet(out / "designs.parquet")
    assert len(d) == s["run"]["n_designs"] >= 20
    for p in ("morris", "sobol", "pareto"):
        assert (out / "plots" / f"{p}.png").is_file()
    assert "## Pareto front" in (out / "report.md").read_text()
