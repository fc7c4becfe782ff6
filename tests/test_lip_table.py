"""The reduced lip's edge law (``data/reduced_lip_table.toml``) against the full model's ANCF lip.

The table is a model parameter fitted to the full model by ``python -m cupmech.model.lipfit
--write``; these tests check that the shipped table still is what the ANCF lip gives (it goes
stale when the lip design or the ANCF model changes) and that a broken table is refused.
"""

import math

import pytest

import cupmech
from cupmech.design import data_dir
from cupmech.errors import CupmechInputError
from cupmech.model.cup import _interp, cup_constants, lip_table
from cupmech.model.lip import lip_section
from cupmech.model.lipfit import full_lip_response


def test_table_records_its_source():
    import tomllib

    raw = tomllib.loads((data_dir() / "reduced_lip_table.toml").read_text())
    assert raw["source"] == "fitted" and "cupmech.model.lipfit" in raw["script"]
    d, n, ell = lip_table()[:3]
    assert d[0] == 0.0 and all(b > a for a, b in zip(d, d[1:]))
    assert n[0] == 0.0 and min(n) >= 0.0 and min(ell) > 0.0
    # the default model uses it
    assert cup_constants(cupmech.load_cup(), cupmech.load_model_params()).tab_d == d


@pytest.fixture(scope="module")
def ancf():
    depths = (0.5, 1.0, 2.0, 3.0)
    return depths, full_lip_response(0.0, 0.0, depths), full_lip_response(0.0, 40e3, depths)


def test_table_is_the_ancf_edge_force(ancf):
    """Validation: the tabulated force is the ANCF lip's (aligned cup, no vacuum) within 3 %
    + 5 mN (the sampled force of the discretised lip moves by a few per cent between two
    contact-point switches; the table takes a median over 0.2 mm)."""
    depths, f0, _ = ancf
    d, n, _ = lip_table()[:3]
    for i, dm in enumerate(depths):
        full = 0.5 * (f0["N+"][i] + f0["N-"][i])
        assert _interp(d, n, 1e-3 * dm) == pytest.approx(full, rel=0.03, abs=5e-3), dm


def test_table_is_the_ancf_pressure_share(ancf):
    """Validation: the vacuum share dp w l(depth) is the ANCF lip's at 40 kPa within 8 % (the
    table is a least-squares fit over 20/40/60 kPa)."""
    depths, f0, f40 = ancf
    d, n, ell = lip_table()[:3]
    w = lip_section(cupmech.load_cup()).width
    for i, dm in enumerate(depths):
        full = 0.5 * (f40["N+"][i] + f40["N-"][i]) - 0.5 * (f0["N+"][i] + f0["N-"][i])
        assert 40e3 * w * _interp(d, ell, 1e-3 * dm) == pytest.approx(full, rel=0.08), dm


def test_table_is_the_ancf_chamber_volume_under_vacuum():
    """Validation: the chamber volume ratio of a sealed cup under vacuum, V(depth, 40 kPa) /
    V(depth, 0), is the ANCF lips' (:func:`cupmech.model.lipfit.sealed_volume_ratio`: pressed,
    then the vacuum ramped) within 2 % at 1 and 3 mm (the running minimum over the vacuum
    levels is the only processing); at 40 kPa the vacuum takes about a third of the chamber at
    small compression, less as the holder bottoms out."""
    from cupmech.model.lipfit import sealed_volume_ratio

    d, _, _, dp, _, vr = lip_table()
    k = dp.index(40e3)
    for dm in (1.0, 3.0):
        full = sealed_volume_ratio(dm)[k]
        assert _interp(d, vr[k], 1e-3 * dm) == pytest.approx(full, rel=0.02), dm
    assert all(0.55 < _interp(d, vr[k], 1e-3 * dm) < 0.75 for dm in (0.5, 1.0, 2.0))
    assert _interp(d, vr[k], 5e-3) > 0.85


def test_broken_table_is_refused(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('depth_m = [0.0, 0.002, 0.001]\nforce_N = [0.0, 0.1, 0.2]\npressure_length_m = [0.003, 0.004, 0.005]\n')
    with pytest.raises(CupmechInputError, match="depth_m"):
        lip_table(str(bad))
    missing = tmp_path / "missing.toml"
    missing.write_text('depth_m = [0.0, 0.001]\n')
    with pytest.raises(CupmechInputError, match="needs numeric arrays"):
        lip_table(str(missing))
    rising = tmp_path / "rising.toml"
    rising.write_text('depth_m = [0.0, 0.001]\nforce_N = [0.0, 0.1]\npressure_length_m = [0.003, 0.004]\n'
                      'reach_dp_Pa = [0.0, 1e4]\nreach_m = [0.0, 0.001]\nvolume_ratio = [[1, 1], [0.8, 1.2]]\n')
    with pytest.raises(CupmechInputError, match="volume_ratio"):
        lip_table(str(rising))
    assert math.isfinite(lip_table()[1][-1])


# ----------------------------------------------------------------------------- force by lip angle
def _by_angle():
    m = cupmech.load_model_params()
    return m.model_copy(update={"reduced_lip": m.reduced_lip.model_copy(update={"force_by_angle": "ancf"})})


def test_default_model_uses_the_aligned_force():
    c = cup_constants(cupmech.load_cup(), cupmech.load_model_params())
    assert not c.tab_nb
    assert cup_constants(cupmech.load_cup(), _by_angle()).tab_nb


def test_force_by_angle_row_at_the_aligned_angle_is_the_aligned_table():
    """Consistency: the force-by-angle table's 35 deg row (one lip side pressed by a surface its
    lip meets at 35 deg, ``lipfit.full_edge_response``) is the aligned cup's table (both sides,
    ``force_N``) within 1e-6: the two lip sides of the ANCF cup do not interact."""
    from cupmech.model.cup import lip_force_by_angle

    ba, nb = lip_force_by_angle()
    i = min(range(len(ba)), key=lambda k: abs(ba[k] - math.radians(35.0)))
    assert ba[i] == pytest.approx(math.radians(35.0), rel=1e-5)
    assert nb[i] == pytest.approx(lip_table()[1], rel=1e-6, abs=1e-9)


def test_edge_force_interpolates_between_lip_angles():
    """Closed form: between two tabulated angles the edge force is linear in the angle; outside
    the table's angles it is the nearest row (rel 1e-5: the kernel's even grid is rebuilt from
    the angles the table stores to 6 digits)."""
    from cupmech.model.cup import _edge_force, pack_constants

    c = cup_constants(cupmech.load_cup(), _by_angle())
    cst, td, _ = pack_constants(c)
    ba, nb, d = c.tab_ba, c.tab_nb, c.tab_d
    x = 2.2e-3
    f = [_interp(d, row, x) for row in nb]
    b = 0.3 * ba[2] + 0.7 * ba[3]
    # the kernel takes the height component of the lip's rest direction, ey = -sin(beta)
    assert _edge_force(cst, td, -math.sin(b), x) == pytest.approx(0.3 * f[2] + 0.7 * f[3], rel=1e-5)
    assert _edge_force(cst, td, -math.sin(ba[0] - 0.2), x) == pytest.approx(f[0], rel=1e-12)
    assert _edge_force(cst, td, -math.sin(ba[-1] + 0.2), x) == pytest.approx(f[-1], rel=1e-12)


@pytest.mark.parametrize("tilt", [10.0, 20.0])
def test_tilted_cup_edge_force_is_the_ancf_lips(tilt):
    """Validation: a cup tilted by 10 and 20 deg, both ANCF lip sides pressed by the surface
    (``lipfit.full_lip_response``, an experiment the table was not built from), against the
    reduced cup with the force-by-angle law: the low edge's force within 3 % + 5 mN up to 5 mm.
    The aligned-cup law (``force_by_angle = "aligned"``, the default) is off by up to 2.5x at
    4 mm."""
    from cupmech.model.lipfit import full_lip_response, reduced_lip_response

    depths = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)
    full = full_lip_response(tilt, 0.0, depths)
    red = reduced_lip_response(tilt, 0.0, depths, model=_by_angle())
    old = reduced_lip_response(tilt, 0.0, depths)
    for i, dm in enumerate(depths):
        assert red["N+"][i] == pytest.approx(full["N+"][i], rel=0.03, abs=5e-3), dm
    assert max(abs(a - b) / b for a, b in zip(old["N+"], full["N+"])) > 0.5


def test_broken_force_by_angle_is_refused(tmp_path):
    from cupmech.model.cup import lip_force_by_angle

    base = 'depth_m = [0.0, 0.001]\nforce_N = [0.0, 0.1]\npressure_length_m = [0.003, 0.004]\n'
    bad = tmp_path / "bad.toml"
    bad.write_text(base + 'edge_angle_rad = [0.2, 0.5, 0.6]\nforce_by_angle_N = [[0.0, 0.1], [0.0, 0.2], [0.0, 0.3]]\n')
    with pytest.raises(CupmechInputError, match="edge_angle_rad"):
        lip_force_by_angle(str(bad))
