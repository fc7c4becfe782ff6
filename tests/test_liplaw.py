"""The reduced lip's edge law per lip design (cupmech.model.liplaw).

* refusal: a reduced impact of a lip other than its table's, with no fit of that lip cached,
  is refused with one line naming the lip (before any simulation);
* identity: the design files' lip resolves to the model's own table, a trigger parameter
  (not the lip) too;
* validation against the full model: a 1.6 mm lip (the default 1.0 mm) gets its own table,
  which differs from the default's and matches a fresh ANCF run of that lip at a vacuum and
  depths that neither the fit nor its recorded check used, within the fit's stated error (its
  check's largest difference) times 1.5 -- the margin for other interpolation intervals of the
  same table; the fitted lip then simulates, and a map study over t1 lists the law it used.
"""

from __future__ import annotations

import math

import pytest

from cupmech.errors import CupmechInputError
from cupmech.model import liplaw

THICK = {"ss_cup:dimensions.t1": 1.6e-3}


def test_unfitted_lip_is_refused_in_one_line(tmp_path, monkeypatch):
    from cupmech.simulate import simulate_impact

    monkeypatch.setenv("CUPMECH_LIP_CACHE", str(tmp_path))
    with pytest.raises(CupmechInputError) as e:
        simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0,
                        overrides={"ss_cup:materials.outer_shore_a": 55.0})
    msg = str(e.value)
    assert "\n" not in msg and "55 Shore A" in msg and "not the lip" in msg


def test_default_lip_and_non_lip_parameters_keep_the_table(tmp_path, monkeypatch):
    monkeypatch.setenv("CUPMECH_LIP_CACHE", str(tmp_path))
    for ovr in (None, {"ss_cup:trigger.r_h": 6.7e-3}, {"md_gripper:wheel.alpha_w": 0.6}):
        d = liplaw.designs_of("md_gripper.toml", overrides=ovr)
        m = liplaw.resolve_model(d["cup"], d["model"], d["surface"])
        assert m.reduced_lip.table == "reduced_lip_table.toml"
    d = liplaw.designs_of("md_gripper.toml", overrides={"surface_glass:contact.mu": 0.4})
    assert liplaw.lip_fingerprint(d["cup"], d["model"], d["surface"]) != \
        liplaw.lip_fingerprint(*[liplaw.designs_of("md_gripper.toml")[k] for k in ("cup", "model", "surface")])


def test_thicker_lip_gets_its_own_fitted_table(tmp_path, monkeypatch):
    from cupmech.design.overrides import override
    from cupmech.model.cup import lip_table
    from cupmech.model.lipfit import full_lip_response, reduced_lip_response
    from cupmech.simulate import simulate_impact
    from cupmech.study.execute import make_runner

    monkeypatch.setenv("CUPMECH_LIP_CACHE", str(tmp_path))
    d = liplaw.designs_of("md_gripper.toml", overrides=THICK)
    with make_runner(None, 2) as r:
        law, = liplaw.ensure_lip_laws([d], runner=r, progress=False)
    assert law.fitted_now and law.record["fingerprint"] == liplaw.lip_fingerprint(d["cup"], d["model"], d["surface"])
    assert law.record["lip"]["cup:dimensions.t1"] == pytest.approx(1.6e-3)
    for k in ("press_residual_N", "seal_first_residual_N", "swing_fit_rms_m", "check_max_abs_N"):
        assert law.record[k] >= 0.0
    thick, default = lip_table(law.table), lip_table("reduced_lip_table.toml")
    assert thick[0] == default[0]                                   # the same depths
    i = thick[0].index(2e-3)
    assert abs(thick[1][i] / default[1][i] - 1.0) > 0.2             # a stiffer lip's force differs
    # a fresh ANCF run of the thick lip, off the fit's vacuum levels and its check's depths
    depths = (1.75, 2.75)
    full = full_lip_response(0.0, 50e3, depths, lip_elements=liplaw.LIP_ELEMENTS, cup=d["cup"], model=d["model"],
                             surface=d["surface"])
    m = override(d["model"], {"reduced_lip.table": law.table})
    red = reduced_lip_response(0.0, 50e3, depths, cup=d["cup"], model=m, surface=d["surface"])
    tol = 1.5 * law.record["check_max_abs_N"]
    for k in range(len(depths)):
        nf = 0.5 * (full["N+"][k] + full["N-"][k])
        nr = 0.5 * (red["N+"][k] + red["N-"][k])
        assert abs(nr - nf) <= tol, (depths[k], nr, nf, tol)
    # the fitted lip simulates with its own law (and the default table would be refused)
    assert liplaw.resolve_model(d["cup"], d["model"], d["surface"]).reduced_lip.table == law.table
    res = simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, overrides=THICK)
    assert res.outcome in ("success", "v_failure", "a_failure")
    # a map study over t1 (the trap: it ran with the 1.0 mm table for every lip) lists the law it used
    from cupmech.study.run import run_study

    study = tmp_path / "t1.toml"
    study.write_text(_T1_STUDY)
    summ = run_study(study, tmp_path / "map", workers=1, progress=False, plots=False).summary
    (key, rec), = summ["lip_laws"].items()
    assert "t1=1.6mm" in key and rec["key"] == law.key and rec["table"] == law.table and not rec["fitted_now"]


_T1_STUDY = """name = "t1_axis"
seed = 1
designs = ["md_gripper"]
[design_axes."ss_cup:dimensions.t1"]
values = [1.0, 1.6]
unit = "mm"
[[conditions]]
phi_s = { value = 70, unit = "deg" }
l_zs = { value = 0.25, unit = "m" }
[[sweeps]]
name = "attitude"
[sweeps.axes.phi_e]
values = [0]
unit = "deg"
[sweeps.fixed]
dv_zs = { value = -0.5, unit = "m/s" }
dv_ys = { value = 0.3, unit = "m/s" }
"""


def test_a_lip_that_cannot_be_fitted_is_recorded_and_refused(tmp_path, monkeypatch):
    """An ANCF experiment that does not converge: the fit is recorded as failed (not tried again),
    a simulation of that lip is refused in one line naming the experiment."""
    from cupmech.simulate import simulate_impact
    from cupmech.study.execute import Runner

    monkeypatch.setenv("CUPMECH_LIP_CACHE", str(tmp_path))
    calls = []

    def no_convergence(task):
        calls.append(task["kind"])
        raise RuntimeError("SolveDynamic terminated")

    monkeypatch.setattr(liplaw, "_fit_task", no_convergence)
    d = liplaw.designs_of("md_gripper.toml", overrides={"ss_cup:dimensions.t1": 0.6e-3})
    law, = liplaw.ensure_lip_laws([d], runner=Runner(1), progress=False)
    assert law.failed and "SolveDynamic terminated" in law.failed and not law.table
    n = len(calls)
    law2, = liplaw.ensure_lip_laws([d], runner=Runner(1), progress=False)
    assert law2.failed == law.failed and len(calls) == n          # not tried again
    with pytest.raises(CupmechInputError) as e:
        simulate_impact("md_gripper.toml", phi_s=math.radians(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0,
                        overrides={"ss_cup:dimensions.t1": 0.6e-3})
    assert "\n" not in str(e.value) and "no lip law can be fitted" in str(e.value)
