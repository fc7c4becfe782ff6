"""Rocking of a sealed, vacuum-held cup: where the reduced lip's edge force acts.

* ``test_closed_form_*``: ``model.reduced_lip.pressure_centre`` moves the line of action of the
  vacuum share of each edge force by ``pressure_centre * l(d) * (share / force)`` towards the
  cup axis and changes nothing else (forces, seal state);
* ``test_validation_*``: the restoring moment of the reduced cup rocked on the surface against
  the ANCF lips' in the same quasi-static experiment (:func:`cupmech.model.lipfit.sealed_rock_moments`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cupmech
from cupmech.model.cup import CupState, cup_constants, evaluate_cup, lip_table
from cupmech.model.lipfit import sealed_rock_moments


def _model(pressure_centre, **kw):
    m = cupmech.load_model_params()
    return m.model_copy(update={"reduced_lip": m.reduced_lip.model_copy(update={"pressure_centre": pressure_centre,
                                                                                **kw})})


def _tilted_cup(pressure_centre, dp, tilt_deg=12.0, depth=1.2e-3):
    """One static evaluation of a reduced cup tilted by ``tilt_deg``, its mouth centre ``depth``
    below the first touch of an aligned cup, under the vacuum ``dp`` [Pa], at rest."""
    cup, surface = cupmech.load_cup(), cupmech.load_surface()
    model = _model(pressure_centre)
    c = cup_constants(cup, model)
    st = CupState(c.rest_volume())
    st.dp = dp
    th = math.radians(tilt_deg)
    cx, cy = 0.0, c.tip_offset - depth
    nx, ny = math.sin(th), -math.cos(th)
    out = evaluate_cup(c, st, cx, cy, nx, ny, cx, cy + 0.02, 0.0, 0.0, 0.0, surface.contact.mu,
                       model.contact.stiffness, model.contact.damping, 0.0, surface.contact.roughness_gap, 2e-4)
    return c, st, out, (cx, cy, nx, ny)


@pytest.mark.parametrize("dp", [20e3, 60e3])
def test_closed_form_pressure_centre_moves_only_the_line_of_action(dp):
    c0, s0, (fx0, fy0, m0, fn0), _ = _tilted_cup(0.0, dp)
    c1, s1, (fx1, fy1, m1, fn1), (cx, cy, nx, ny) = _tilted_cup(0.5, dp)
    assert (fx1, fy1, fn1) == pytest.approx((fx0, fy0, fn0), rel=1e-12)
    assert list(s1.fn_edge) == pytest.approx(list(s0.fn_edge), rel=1e-12)
    assert s0.sealed and s1.sealed
    # expected shift: per edge the vacuum share dp w l(d) of the static force N0(d) + dp w l(d)
    # acts 0.5 l(d) (share / force) inside the edge, towards the axis
    from cupmech.model.cup import _packed, _pressure_length

    depth, force, _ = (np.asarray(x) for x in lip_table()[:3])
    uy = nx                                   # the cup's lateral direction u = (-ny, nx)
    sa0, ca0 = c1.sin_a0, c1.cos_a0
    dm = 0.0
    for k, sg in enumerate((1.0, -1.0)):
        pen = -(cy + sg * c1.R_tip * uy - c1.tip_offset)
        ey = sa0 * sg * uy + ca0 * ny             # the lip's rest direction, height component
        ell = float(_pressure_length(*_packed(c1)[:2], ey, max(pen, 0.0)))
        share = dp * c1.w_p * ell
        inset = 0.5 * ell * share / (float(np.interp(pen, depth, force)) + share)
        dm += -sg * inset * s1.fn_edge[k]     # side +1's edge lies at larger x (cos(tilt) > 0)
    assert m1 - m0 == pytest.approx(dm, rel=1e-9)
    assert abs(m1 - m0) > 0.05 * abs(m0)


def test_closed_form_no_vacuum_no_shift():
    _, _, (fx0, fy0, m0, _), _ = _tilted_cup(0.0, 0.0)
    _, _, (fx1, fy1, m1, _), _ = _tilted_cup(0.5, 0.0)
    assert (fx1, fy1, m1) == pytest.approx((fx0, fy0, m0), rel=1e-12)


@pytest.fixture(scope="module")
def rocked():
    pytest.importorskip("exudyn")
    dp = 60e3
    return {"full": sealed_rock_moments(dp, fidelity="full"),
            "reduced": sealed_rock_moments(dp, fidelity="reduced"),
            "reduced_at_edge": sealed_rock_moments(dp, fidelity="reduced", model=_model(0.0))}


def test_validation_rocking_moment_of_a_sealed_cup_near_the_ancf_lips(rocked):
    """A cup sealed at 1 mm compression and held at 60 kPa, rocked about the surface point on
    its axis. The ANCF lips carry the vacuum share spread along the lip from the edge inwards
    (its force centroid 12.1-12.9 mm from the axis at 40 kPa, the reduced tip 15.2-16.5 mm).
    With the share at the middle of its strip and the low edge's share by the seal-first table
    (``pressure_share = "seal_first_steep"``) the reduced moment
    is within 15 % of the ANCF's at 10-25 deg (ratios 1.03, 1.01, 0.92, 0.86), stiffer with the
    whole force at the edge; the tilt at which
    the high edge opens stays within 5 deg (ANCF 30-35 deg)."""
    full, red, edge = rocked["full"], rocked["reduced"], rocked["reduced_at_edge"]
    fm = dict(zip(full["tilt_deg"], full["moment_Nm"]))
    dev = []
    for tilt in (10.0, 15.0, 20.0, 25.0):
        i = red["tilt_deg"].index(tilt)
        ratio = red["moment_Nm"][i] / fm[tilt]
        ratio_edge = edge["moment_Nm"][edge["tilt_deg"].index(tilt)] / fm[tilt]
        dev.append(abs(ratio - 1.0))
        assert dev[-1] <= 0.15, (tilt, ratio)
        assert ratio < ratio_edge, (tilt, ratio, ratio_edge)

    def opening(r):
        return next(t for t, s in zip(r["tilt_deg"], r["sealed"]) if not s)

    assert abs(opening(red) - opening(full)) <= 5.0
