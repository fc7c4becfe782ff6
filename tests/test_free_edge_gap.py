"""Leak height of a free lip edge under the chamber vacuum (``model.reduced_lip.free_edge_gap``).

A free edge is steepened by the vacuum to its free equilibrium (the ANCF lip's free axial reach,
lip table ``reach_m``). With ``"steepened"`` (the model's law) its leak height is that steepened
face's, not the rest face's.

* ``test_closed_form_*``: an aligned cup hovering above the surface: without vacuum the gap is
  the rest face's; under the vacuum ``"steepened"`` lowers the gap by exactly the
  tabulated free reach (the PRB steepening is fitted to move the tip along the axis by it);
  a tilted cup whose low edge is pressed: the high, free edge's gap drops the same way, the
  pressed edge is untouched.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cupmech
from cupmech.model.cup import CupState, cup_constants, evaluate_cup, lip_table


def _cup():
    return cup_constants(cupmech.load_cup(), cupmech.load_model_params())


def _gaps(c, Cy, tilt_deg, dp):
    a = math.radians(tilt_deg)
    st = CupState(c.open_volume())
    st.dp = dp
    evaluate_cup(c, st, 0.0, Cy, math.sin(a), -math.cos(a), 0.0, Cy + 0.02, 0.0, 0.0, 0.0,
                 0.3, 2e4, 4.0, 4.0, 2e-6, 1e-4)
    return st.gap_edge


def _reach(dp):
    tab = lip_table()
    return float(np.interp(dp, tab[3], tab[4]))


@pytest.mark.parametrize("dp", [0.0, 5e3, 10e3])
def test_closed_form_aligned_free_edge_drops_by_the_reach(dp):
    steep = _cup()
    Cy = 6e-3 + steep.tip_offset                 # rest faces 6 mm above the surface
    g_steep = _gaps(steep, Cy, 0.0, dp)
    assert g_steep == pytest.approx([6e-3 - _reach(dp)] * 2, abs=1e-9)


def test_closed_form_tilted_cup_high_edge_only():
    steep = _cup()
    tilt, dp = 15.0, 3e3
    # the low (-) edge's rest face 1 mm into the surface, the high (+) edge well above its reach
    a = math.radians(tilt)
    Cy = -1e-3 + steep.tip_offset + steep.R_tip * math.sin(a)
    g_steep = _gaps(steep, Cy, tilt, dp)
    assert g_steep[1] == pytest.approx(-1e-3)                     # pressed: its rest face
    # the high edge's rest face, 2 R_tip sin(tilt) above the low one's, less the steepening
    g_rest = -1e-3 + 2.0 * steep.R_tip * math.sin(a)
    assert 0.5 * _reach(dp) < g_rest - g_steep[0] < 1.2 * _reach(dp)
