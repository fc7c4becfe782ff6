"""A lip edge released, a sealed edge pulled off, and the vacuum share of an edge sealed first:
the reduced lip's return branch (``model.reduced_lip.hysteresis = "ancf_return"``), sealed-edge
law (``model.reduced_lip.sealed_edge = "ancf_pull"``) and seal-first vacuum share by lip angle
(``model.reduced_lip.pressure_share = "seal_first"``) against their tables and the ANCF lip.

* ``test_closed_form_*``: pressed only, the return branch changes nothing; released by ``u``
  the edge force is the loading table's less ``(1 - exp(-u / u_s))`` times the tabulated
  deficits, exactly; the sealed edge lets go at the tabulated opening height (at the table's
  angles and vacuum levels, to one pull step) and carries the tabulated force shape; pulled at
  one of the rate table's speeds it lets go at that speed's height
  (``sealed_edge = "ancf_pull_rate"``), at the static table's speed at the static height;
  an edge pressed under the vacuum carries ``dp w l(d, beta)`` of the seal-first table more
  than without;
* ``test_validation_*``: off the tables' grids (50 kPa, 30 deg; 70 kPa, 0.6 m/s), against the ANCF lip edge in
  the same experiments (:func:`cupmech.model.lipfit._edge_cycle`,
  :func:`cupmech.model.lipfit.sealed_edge_pull`, :func:`cupmech.model.lipfit._seal_first_share`);
* ``test_bad_*``: a malformed table gets one clear line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cupmech
from cupmech.design.overrides import override
from cupmech.errors import CupmechInputError
from cupmech.model.cup import lip_return_branch, lip_seal_first_share, lip_sealed_edge, lip_sealed_rate, lip_table
from cupmech.model.lipfit import (SEALED_LIP_ELEMENTS, _edge_cycle, _seal_first_share, reduced_edge_cycle,
                                   reduced_sealed_edge_pull, sealed_edge_pull)

DEPTHS_MM = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)


def _model(**kw):
    return override(cupmech.load_model_params(), {f"reduced_lip.{k}": v for k, v in kw.items()})


def test_closed_form_return_branch_leaves_the_pressed_edge_alone():
    on, off = _model(hysteresis="ancf_return"), _model(hysteresis="none")
    li_on, _ = reduced_edge_cycle(35.0, 40e3, 5.5, DEPTHS_MM, model=on)
    li_off, lo_off = reduced_edge_cycle(35.0, 40e3, 5.5, DEPTHS_MM, model=off)
    assert li_on == pytest.approx(li_off, rel=1e-12)
    assert lo_off == pytest.approx(li_off, rel=1e-12)        # no hysteresis: the same way back


@pytest.mark.parametrize("dp", [0.0, 40e3])
def test_closed_form_released_edge_loses_the_tabulated_deficit(dp):
    depth, force, length = (np.asarray(x) for x in lip_table()[:3])
    dn, dl, u_s = (np.asarray(x) if i < 2 else x for i, x in enumerate(lip_return_branch()))
    w = cupmech.model.cup.cup_constants(cupmech.load_cup(), cupmech.load_model_params()).w_p
    dmax = 5.5
    li, lo = reduced_edge_cycle(35.0, dp, dmax, DEPTHS_MM, model=_model(hysteresis="ancf_return"))
    for d, a, b in zip(DEPTHS_MM, li, lo):
        z = 1.0 - math.exp(-1e-3 * (dmax - d) / u_s)
        expect = a - z * (float(np.interp(1e-3 * d, depth, dn)) + dp * w * float(np.interp(1e-3 * d, depth, dl)))
        assert b == pytest.approx(max(expect, 0.0), rel=1e-6, abs=1e-9), d


@pytest.mark.parametrize("beta_deg, dp", [(35.0, 60e3), (25.0, 80e3), (15.0, 40e3), (5.0, 100e3)])
def test_closed_form_sealed_edge_lets_go_at_the_tabulated_height(beta_deg, dp):
    ang, dps, h_open, _ = lip_sealed_edge()
    i, j = [round(math.degrees(a), 6) for a in ang].index(beta_deg), list(dps).index(dp)
    h, rows = reduced_sealed_edge_pull(beta_deg, dp, model=_model(sealed_edge="ancf_pull"))
    step = 0.02 * 2e-4
    assert h_open[i][j] <= h <= h_open[i][j] + 2 * step
    # without the law, the free lip's reach decides: at high vacuum it caps at the lip parallel to
    # the axis, short of the ANCF edge's opening height at these angles
    h_free, _ = reduced_sealed_edge_pull(beta_deg, dp, model=_model(sealed_edge="free_reach"))
    assert h_free != pytest.approx(h, abs=5 * step)


@pytest.mark.parametrize("beta_deg, dp, speed", [(35.0, 80e3, 0.4), (25.0, 60e3, 0.8), (15.0, 100e3, 1.2)])
def test_closed_form_fast_sealed_edge_lets_go_at_the_rate_tables_height(beta_deg, dp, speed):
    ang, dps, _, _ = lip_sealed_edge()
    speeds, rows = lip_sealed_rate()
    i, j = [round(math.degrees(a), 6) for a in ang].index(beta_deg), list(dps).index(dp)
    k = list(speeds).index(speed)
    step = 2e-5
    h, _ = reduced_sealed_edge_pull(beta_deg, dp, speed=speed, step=step, model=_model(sealed_edge="ancf_pull_rate"))
    assert rows[k * len(ang) + i][j] <= h <= rows[k * len(ang) + i][j] + 2 * speed * step


def test_closed_form_rate_table_at_the_static_speed_is_the_static_table():
    ang, _, h_open, _ = lip_sealed_edge()
    speeds, rows = lip_sealed_rate()
    assert speeds[0] == pytest.approx(0.02)                  # the static pull's speed
    assert np.asarray(rows[:len(ang)]) == pytest.approx(np.asarray(h_open), rel=1e-6)
    h_rate, _ = reduced_sealed_edge_pull(35.0, 60e3, model=_model(sealed_edge="ancf_pull_rate"))
    h_static, _ = reduced_sealed_edge_pull(35.0, 60e3, model=_model(sealed_edge="ancf_pull"))
    assert h_rate == pytest.approx(h_static, rel=1e-9)


def test_closed_form_sealed_edge_force_follows_the_tabulated_shape():
    ang, dps, h_open, shape = lip_sealed_edge()
    i, j = 3, 2                                   # 35 deg, 60 kPa
    h, rows = reduced_sealed_edge_pull(35.0, 60e3, model=_model(sealed_edge="ancf_pull"))
    hs = np.array([r[0] for r in rows])
    fs = np.array([r[1] for r in rows])
    f0 = float(np.interp(0.0, hs, fs))
    xs = np.linspace(0.0, 1.0, len(shape[0]))
    for x, phi in zip(xs[1:-1], shape[i * len(dps) + j][1:-1]):
        assert float(np.interp(x * h_open[i][j], hs, fs)) / f0 == pytest.approx(phi, abs=0.02), x


def test_validation_release_against_the_ancf_lip_off_the_fitted_vacuum_levels():
    """Pressed to 5.5 mm and released under 50 kPa (the deficits were fitted at 20/40/60 kPa):
    on the way out the reduced edge stays within 1.0 N of the ANCF edge (the ANCF forces are
    the medians of five samples 0.05 mm apart; its way-in forces scatter by ~1 N between
    neighbouring depths as its contact points switch), and it loses force as the ANCF edge
    does (way out below way in at every depth with the deficits, above the ANCF way out by
    more than 1.5 N somewhere without)."""
    dmax = 5.5
    fin, fout = _edge_cycle(35.0, 50e3, dmax, DEPTHS_MM)
    _, rout = reduced_edge_cycle(35.0, 50e3, dmax, DEPTHS_MM, model=_model(hysteresis="ancf_return"))
    _, rout0 = reduced_edge_cycle(35.0, 50e3, dmax, DEPTHS_MM, model=_model(hysteresis="none"))
    assert np.max(np.abs(np.array(rout) - fout)) < 1.0, (rout, fout)
    assert np.max(np.array(rout0) - fout) > 1.5, (rout0, fout)


def test_validation_sealed_edge_against_the_ancf_lip_off_the_grid():
    """30 deg and 50 kPa lie between the table's angles and vacuum levels: the reduced edge lets
    go within 0.3 mm (six ANCF pull steps) of the ANCF edge (8 elements: 4.44 against 4.55 mm),
    where the free-reach law is further off (4.14 mm)."""
    h_full, _ = sealed_edge_pull(30.0, 50e3, lip_elements=SEALED_LIP_ELEMENTS)
    h_red, _ = reduced_sealed_edge_pull(30.0, 50e3, model=_model(sealed_edge="ancf_pull"))
    h_free, _ = reduced_sealed_edge_pull(30.0, 50e3, model=_model(sealed_edge="free_reach"))
    assert abs(h_red - h_full) < 0.3e-3, (h_red, h_full)
    assert abs(h_red - h_full) < abs(h_free - h_full), (h_red, h_free, h_full)


def test_validation_fast_sealed_edge_against_the_ancf_lip_off_the_grid():
    """Pulled at 0.6 m/s (between the rate table's speeds) at 30 deg and 70 kPa (between its
    angles and vacuum levels): the ANCF edge lags the receding surface and lets go higher than
    when pulled slowly (8 elements: 4.80 against 4.60 mm); the rate law lets go within 0.15 mm
    (three ANCF pull steps) of it (4.74 mm) and closer than the static law (4.53 mm)."""
    h_full, _ = sealed_edge_pull(30.0, 70e3, speed=0.6, lip_elements=SEALED_LIP_ELEMENTS)
    h_rate, _ = reduced_sealed_edge_pull(30.0, 70e3, speed=0.6, step=2e-5, model=_model(sealed_edge="ancf_pull_rate"))
    h_static, _ = reduced_sealed_edge_pull(30.0, 70e3, speed=0.6, step=2e-5, model=_model(sealed_edge="ancf_pull"))
    assert abs(h_rate - h_full) < 0.15e-3, (h_rate, h_full)
    assert abs(h_rate - h_full) < abs(h_static - h_full), (h_rate, h_static, h_full)


@pytest.mark.parametrize("beta_deg", [25.0, 35.0, 45.0])
def test_closed_form_seal_first_share_is_the_tabulated_pressure_length(beta_deg):
    ang, rows = lip_seal_first_share()
    i = [round(math.degrees(a), 6) for a in ang].index(beta_deg)
    depth = np.asarray(lip_table()[0])
    m = _model(pressure_share="seal_first")
    w = cupmech.model.cup.cup_constants(cupmech.load_cup(), m).w_p
    dp = 40e3
    with_dp, _ = reduced_edge_cycle(beta_deg, dp, 5.0, DEPTHS_MM, model=m)
    without, _ = reduced_edge_cycle(beta_deg, 0.0, 5.0, DEPTHS_MM, model=m)
    for d, a, b in zip(DEPTHS_MM, with_dp, without):
        assert a - b == pytest.approx(dp * w * float(np.interp(1e-3 * d, depth, rows[i])), rel=1e-9), d


@pytest.mark.parametrize("beta_deg, depth_mm", [(30.0, 2.0), (20.0, 1.0), (50.0, 3.0)])
def test_validation_seal_first_share_against_the_ancf_lip_off_the_grid(beta_deg, depth_mm):
    """An edge sealed at ``depth_mm`` (between the table's depths for 30 deg; angles between its
    rows), then put under 50 kPa (between the fitted levels): the reduced edge's vacuum share is
    within 10 % of the ANCF edge's (9.1 / 9.3, 9.4 / 9.5, 7.4 / 7.1 N), where the aligned
    cup's table is off by 15-75 % (10.7, 7.5, 12.5 N)."""
    f0, fs = _seal_first_share(beta_deg, depth_mm, (50e3,))
    m = _model(pressure_share="seal_first")
    a, _ = reduced_edge_cycle(beta_deg, 50e3, depth_mm, [depth_mm], model=m)
    b, _ = reduced_edge_cycle(beta_deg, 0.0, depth_mm, [depth_mm], model=m)
    al, _ = reduced_edge_cycle(beta_deg, 50e3, depth_mm, [depth_mm])
    full, red, aligned = fs[0] - f0, a[0] - b[0], al[0] - b[0]
    assert abs(red - full) < 0.10 * full, (red, full)
    assert abs(aligned - full) > abs(red - full), (aligned, red, full)


@pytest.mark.parametrize("patch, field", [
    ({"return_force_deficit_N": [0.1, 0.2]}, "return_force_deficit_N"),
    ({"return_stick_m": -1.0}, "return_stick_m"),
    ({"sealed_open_height_m": [[0.003]]}, "sealed_edge_angle_rad"),
    ({"sealed_open_speed_m_s": [0.4, 0.2]}, "sealed_open_speed_m_s"),
    ({"seal_first_angle_rad": [0.1, 0.3, 0.4]}, "seal_first_angle_rad"),
])
def test_bad_lip_table_is_one_clear_line(tmp_path, patch, field):
    from cupmech.design.loader import data_dir
    from cupmech.model.cup import _lip_table_cached

    src = (data_dir() / "reduced_lip_table.toml").read_text().splitlines()
    keys = set(patch)
    lines = [ln for ln in src if ln.split("=")[0].strip() not in keys]
    for k, v in patch.items():
        lines.append(f"{k} = {v!r}".replace("'", '"'))
    p = tmp_path / "table.toml"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(CupmechInputError) as e:
        _lip_table_cached(str(p), p.stat().st_mtime)
    msg = str(e.value)
    assert "\n" not in msg and field in msg


def test_closed_form_chamber_collapse_share_scales_the_volume_ratio():
    """``chamber_collapse = s`` hands the pneumatics the lip table's volume ratios ``r`` as
    ``1 - s (1 - r)`` (none at 0, the full static collapse at 1) with the lip-section chamber."""
    from cupmech.model.cup import cup_constants

    r = np.asarray(lip_table()[5])
    cup = cupmech.load_cup()
    assert cup_constants(cup, _model(chamber_collapse=0.0)).tab_vr == ()
    for share in (0.5, 1.0):
        c = cup_constants(cup, _model(chamber_collapse=share))
        assert c.vol_section
        assert np.asarray(c.tab_vr) == pytest.approx(1.0 - share * (1.0 - r), rel=1e-12)


@pytest.mark.parametrize("beta_deg", [15.0, 25.0, 45.0, 60.0])
def test_closed_form_seal_first_steep_scales_the_aligned_length(beta_deg):
    """``pressure_share = "seal_first_steep"`` (an option, geometry/model.toml): a lip flatter
    than the aligned cup's keeps the aligned pressure length; a steeper one gets it times the
    seal-first table's ratio to its own value at the aligned angle (continuous there)."""
    from cupmech.model.cup import _packed, _pressure_length, cup_constants

    cup = cupmech.load_cup()
    cst = {k: _packed(cup_constants(cup, _model(pressure_share=k)))[:2]
           for k in ("aligned", "seal_first", "seal_first_steep")}
    c = cup_constants(cup, _model(pressure_share="aligned"))
    ey_a = -c.cos_a0                                  # the aligned cup's lip
    beta_a = math.degrees(math.asin(-ey_a))
    ey = -math.sin(math.radians(beta_deg))
    for d in (0.25e-3, 1e-3, 2.5e-3, 4e-3):
        la = _pressure_length(*cst["aligned"], ey, d)
        got = _pressure_length(*cst["seal_first_steep"], ey, d)
        if beta_deg <= beta_a:
            assert got == pytest.approx(la, rel=1e-12)
        else:
            ratio = _pressure_length(*cst["seal_first"], ey, d) / _pressure_length(*cst["seal_first"], ey_a, d)
            assert got == pytest.approx(la * ratio, rel=1e-12)
            assert ratio < 1.0                        # a steeper lip carries less of the vacuum
        # at the aligned angle the two laws meet
        assert _pressure_length(*cst["seal_first_steep"], ey_a, d) == pytest.approx(
            _pressure_length(*cst["aligned"], ey_a, d), rel=1e-12)
