"""Outcomes of simulated impacts (reduced fidelity): the paper's conditions and the failure modes.

These are validation checks of emergent behaviour: every outcome below comes from the simulated
mechanics (classification reads the simulated record only)."""

import math
import pickle

import pytest

from cupmech.errors import CupmechInputError
from cupmech.simulate import MODEL_VERSION, ImpactResult, simulate_impact

D = math.radians
KEYS = ("outcome", "mode", "cup", "peak_normal_force_N", "activation_time_s", "seal_time_s",
        "min_pressure_Pa", "slider_angle_max_deg", "wall_time_s", "model_version")


@pytest.fixture(scope="module")
def nominal():
    # Table III, 70 deg static surface: (dv_ys, dv_zs) = (0.3, -0.5) m/s, phi_e = 0
    return simulate_impact("md_gripper.toml", phi_s=D(70), surface_speed=0.0, dv_ys=0.3, dv_zs=-0.5, phi_e=0.0)


def test_md_gripper_succeeds_on_paper_condition(nominal):
    r = nominal
    assert (r.outcome, r.mode) == ("success", "held")
    # the cups sealed and the simulated vacuum passed the Sec. IV-D check: F_G >= m g
    assert r.min_pressure_Pa < -9.26 / (math.pi * 0.015**2)
    assert r.activation_time_s is not None and r.activation_time_s > 0.0
    # the middle cups seal first; on the 70 deg surface the system slides and rolls the wheels
    # to their stops, and the neighbouring cups hold at the end (the full model does the same)
    assert r.cup


@pytest.mark.parametrize("phi_s,phi_e", [(47, 0.0), (90, 0.0), (70, 10.0)])
def test_md_gripper_succeeds_on_other_paper_conditions(phi_s, phi_e):
    r = simulate_impact("md_gripper.toml", phi_s=D(phi_s), dv_ys=0.3, dv_zs=-0.5, phi_e=D(phi_e))
    assert r.outcome == "success", r.to_dict()


@pytest.mark.parametrize("phi_s", [0.0, 70.0])
def test_very_slow_normal_approach_gives_no_activation(phi_s):
    r = simulate_impact("md_gripper.toml", phi_s=D(phi_s), dv_ys=0.0, dv_zs=-0.02, phi_e=0.0)
    assert (r.outcome, r.mode) == ("v_failure", "no_activation")
    assert r.activation_time_s is None


@pytest.mark.parametrize("gripper", ["md_gripper.toml", "conv_cups.toml"])
@pytest.mark.parametrize("phi_e", [-70.0, 70.0])
def test_attitude_error_far_outside_gives_a_failure(gripper, phi_e):
    r = simulate_impact(gripper, phi_s=D(70), dv_ys=0.3, dv_zs=-0.5, phi_e=D(phi_e))
    assert r.outcome == "a_failure"
    assert r.mode in ("collision", "no_seal")


def test_fast_impact_bounces():
    r = simulate_impact("md_gripper.toml", phi_s=D(70), dv_ys=0.3, dv_zs=-2.5, phi_e=0.0)
    assert (r.outcome, r.mode) == ("v_failure", "bounce")


def test_result_record_and_keys(nominal):
    d = nominal.to_dict()
    for k in KEYS:
        assert k in d
    assert d["model_version"] == MODEL_VERSION
    assert "history" not in d
    assert isinstance(pickle.loads(pickle.dumps(nominal)), ImpactResult)
    with pytest.raises(CupmechInputError):
        nominal.to_pandas()


def test_record_gives_time_histories():
    r = simulate_impact("conv_cups.toml", phi_s=D(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, record=True)
    df = r.to_pandas()
    assert len(df) > 10 and {"t", "y", "z", "phi", "normal_force"} <= set(df.columns)
    assert df["t"].is_monotonic_increasing


def test_surface_speed_only_changes_the_frame():
    a = simulate_impact("md_gripper.toml", phi_s=D(70), surface_speed=0.0, dv_ys=0.3, dv_zs=-0.6, phi_e=D(5))
    b = simulate_impact("md_gripper.toml", phi_s=D(70), surface_speed=-1.0, dv_ys=0.3, dv_zs=-0.6, phi_e=D(5))
    assert a.outcome == b.outcome
    assert a.peak_normal_force_N == pytest.approx(b.peak_normal_force_N, rel=1e-9)


def test_overrides_reach_the_mechanics():
    # a gentle landing on a floor: the trigger force rises slowly
    base = simulate_impact("md_gripper.toml", phi_s=0.0, dv_ys=0.0, dv_zs=-0.4, phi_e=0.0)
    assert base.activation_time_s is not None
    # a larger holder radius r_h means a larger interference: the trigger opens later (Sec. II-A)
    stiff = simulate_impact("md_gripper.toml", phi_s=0.0, dv_ys=0.0, dv_zs=-0.4, phi_e=0.0,
                            overrides={"ss_cup:trigger.r_h": 0.0075})
    assert stiff.activation_time_s is not None and stiff.activation_time_s > base.activation_time_s
    with pytest.raises(CupmechInputError):
        simulate_impact("md_gripper.toml", phi_s=D(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0,
                        overrides={"nosuch:trigger.r_h": 0.007})


@pytest.mark.parametrize("kw", [dict(phi_s=4.0), dict(phi_e=2.0), dict(dv_zs=float("nan")), dict(fidelity="medium")])
def test_bad_input_raises(kw):
    args = dict(phi_s=D(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0)
    args.update(kw)
    with pytest.raises(CupmechInputError):
        simulate_impact("md_gripper.toml", **args)


@pytest.mark.parametrize("args", [
    dict(phi_s=D(90), dv_ys=-2.0, dv_zs=-3.0, phi_e=D(40)),
    dict(phi_s=D(0), dv_ys=2.0, dv_zs=-4.0, phi_e=D(-30)),
    dict(phi_s=D(135), dv_ys=0.0, dv_zs=-1.0, phi_e=D(15)),
    dict(phi_s=D(70), dv_ys=0.3, dv_zs=0.5, phi_e=0.0),
])
def test_no_nan_leaves_a_run(args):
    for g in ("md_gripper.toml", "conv_cups.toml"):
        r = simulate_impact(g, **args)
        for k, v in r.to_dict().items():
            if isinstance(v, float):
                assert math.isfinite(v), (k, v)
        assert r.outcome in ("success", "v_failure", "a_failure", "diverged")
        if r.outcome == "diverged":
            assert r.mode == "solver"


def test_cli_json(capsys):
    import json

    from cupmech.cli.main import main

    rc = main(["impact", "--gripper", "conv_cups.toml", "--phi-s", "70", "--dv-ys", "0.3", "--dv-zs", "-0.5",
               "--phi-e", "0", "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["outcome"] in ("success", "v_failure", "a_failure", "diverged")
    with pytest.raises(SystemExit) as exc:
        main(["impact", "--phi-s", "200", "--dv-ys", "0", "--dv-zs", "-1", "--phi-e", "0"])
    assert exc.value.code == 2
    assert "--phi-s" in capsys.readouterr().err


def test_held_means_at_rest_on_the_cups():
    """``success``/``held`` ends the run once the system has been at rest on its cups for
    ``hold_time`` continuously (one instant at rest would take a swing's turning point for rest).
    The last ``hold_time`` of the recorded history is at rest, and the run ended before
    ``end_time``."""
    import numpy as np

    from cupmech.design import load_model_params

    m = load_model_params()
    r = simulate_impact("md_gripper.toml", phi_s=D(70), dv_ys=0.3, dv_zs=-0.5, phi_e=0.0, record=True)
    assert (r.outcome, r.mode) == ("success", "held")
    assert r.sim_time_s < m.solver.end_time - 1e-9
    df = r.to_pandas()
    tail = df[df.t >= r.sim_time_s - m.solver.hold_time + 2 * r.step_size_s]
    speed = np.hypot(tail.vy, tail.vz)
    assert len(tail) >= 10 and speed.max() < m.solver.rest_speed
    # a sealed cup holds the airframe by its vacuum at the end
    gauges = [c for c in df.columns if c.endswith(":gauge")]
    assert tail[gauges].min(axis=1).max() < -10e3


def test_airframe_touching_the_surface_is_a_collision_only_before_the_perch():
    """The outcome reads the record: an outline contact before any perch is the paper's
    attitude failure; after the perch the airframe leaning on the surface is not, the seal
    decides (held, or peel when it is lost)."""
    from cupmech.model.impact import ImpactRecord
    from cupmech.simulate.outcome import classify

    base = dict(t_contact=0.001, t_activation=0.005, t_seal=0.006, ever_sealed=["rear/neg"])
    assert classify(ImpactRecord(**base, t_collision=0.01)) == ("a_failure", "collision")
    perched = dict(base, t_perch=0.02, t_lean=0.3, sealed_cups_end=["rear/neg"])
    assert classify(ImpactRecord(**perched, held=True)) == ("success", "held")
    lost = dict(perched, sealed_cups_end=[], seal_losses=[(0.4, "rear/neg", -0.4, -0.1)])
    assert classify(ImpactRecord(**lost)) == ("v_failure", "peel")

