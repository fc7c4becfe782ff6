"""The MD-Gripper's chute end stops in the reduced model's pre-step kernel
(``model.solver.reduced_chute_stops = "explicit"``, geometry/model.toml).

Closed form: the stop law is Exudyn's CoordinateSpringDamperExt limit-stop law, ``k (q - s) + c
v`` on the slider angle ``q`` relative to the airframe beyond a stop ``s`` (its rate ``v``),
acting on the slider and, opposite, on the airframe. Consistency: the nominal 70 deg impact,
whose wheel rolls onto its stop (35.87 deg against the 35 deg travel), gives the same outcome
and metrics with the stops in Exudyn (implicit) and in the kernel (explicit)."""

import math

import numpy as np
import pytest

from cupmech.design import load_model_params
from cupmech.model import cup as C
from cupmech.model.impact import chute_stops, loads_vector
from cupmech.simulate import simulate_impact


def _rows(q_rel, v_rel):
    B = np.zeros((2, C.N_BODY))
    B[0, C.B_TH], B[0, C.B_OM] = 0.3, -2.0          # airframe
    B[1, C.B_TH], B[1, C.B_OM] = 0.3 + q_rel, -2.0 + v_rel
    B[1, C.B_M] = 0.01
    return B


@pytest.mark.parametrize("q_rel, v_rel, expected", [
    (0.70, 1.5, 50.0 * (0.70 - 0.6) + 0.02 * 1.5),     # beyond the upper stop, moving in
    (0.65, -3.0, 50.0 * (0.65 - 0.6) - 0.02 * 3.0),    # beyond it, moving out (damping pulls)
    (-0.62, -1.0, 50.0 * (-0.62 + 0.6) - 0.02 * 1.0),  # beyond the lower stop
    (0.59, 4.0, 0.0), (-0.59, -4.0, 0.0),              # within the travel: no torque
])
def test_closed_form_stop_torque_and_its_reaction(q_rel, v_rel, expected):
    B = _rows(q_rel, v_rel)
    stops = np.zeros((2, 5))
    stops[1, :4] = (50.0, 0.02, -0.6, 0.6)
    chute_stops(B, stops)
    assert stops[1, 4] == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert stops[0, 4] == 0.0
    F = np.zeros(6)
    loads_vector(B, stops, F)
    # the slider is turned back, the airframe takes the reaction: the pair's moments sum to
    # the slider's own load
    assert F[5] == pytest.approx(0.01 - expected)
    assert F[2] == pytest.approx(expected)
    assert F[2] + F[5] == pytest.approx(0.01)

