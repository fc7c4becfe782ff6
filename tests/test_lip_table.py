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


def test_broken_table_is_refused(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('depth_m = [0.0, 0.002, 0.001]\nforce_N = [0.0, 0.1, 0.2]\npressure_length_m = [0.003, 0.004, 0.005]\n')
    with pytest.raises(CupmechInputError, match="depth_m"):
        lip_table(str(bad))
    missing = tmp_path / "missing.toml"
    missing.write_text('depth_m = [0.0, 0.001]\n')
    with pytest.raises(CupmechInputError, match="needs numeric arrays"):
        lip_table(str(missing))
    falling = tmp_path / "falling.toml"
    falling.write_text('depth_m = [0.0, 0.001]\nforce_N = [0.0, 0.1]\npressure_length_m = [0.003, 0.004]\n'
                       'reach_dp_Pa = [0.0, 1e4, 5e3]\nreach_m = [0.0, 0.001, 0.002]\n')
    with pytest.raises(CupmechInputError, match="reach_dp_Pa"):
        lip_table(str(falling))
    assert math.isfinite(lip_table()[1][-1])



def test_table_type_reads_named_fields_and_writes_what_it_reads(tmp_path):
    """:class:`LipTable` reads the shipped file into named fields, and a table written from them
    reads back to the same arrays (to the file's 6 significant digits)."""
    import tomllib

    from cupmech.model.cup import LipTable, read_lip_table

    raw = tomllib.loads((data_dir() / "reduced_lip_table.toml").read_text())
    t = read_lip_table()
    assert t.depth_m == tuple(raw["depth_m"]) and t.force_N == tuple(raw["force_N"])
    assert t.reach_m == tuple(raw["reach_m"]) and t.lip_elements == raw["lip_elements"]
    assert (t.swing.omega_rad_s, t.swing.zeta) == (raw["swing_omega_rad_s"], raw["swing_zeta"])
    assert lip_table() == (t.depth_m, t.force_N, t.pressure_length_m, t.reach_dp_Pa, t.reach_m)
    fit = {"depth_m": t.depth_m, "force_N": t.force_N, "pressure_length_m": t.pressure_length_m,
           "reach_dp_Pa": t.reach_dp_Pa, "reach_m": t.reach_m, "lip_elements": 4, "width_m": t.width_m,
           "seal_first_angle_rad": t.seal_first_angle_rad,
           "seal_first_pressure_length_m": t.seal_first_pressure_length_m,
           "swing": {"omega_rad_s": t.swing.omega_rad_s, "zeta": t.swing.zeta,
                     "compliance_s2": [t.swing.compliance_s2[:2], t.swing.compliance_s2[2:]],
                     "accel_m_s2": 1000.0, "fit_rms_m": 1e-6, "omega_lateral_rad_s": 2000.0}}
    p = tmp_path / "table.toml"
    LipTable.from_fit(fit).write(p)
    back = read_lip_table(str(p))
    for f in ("depth_m", "force_N", "pressure_length_m", "reach_dp_Pa", "reach_m", "seal_first_angle_rad"):
        assert getattr(back, f) == pytest.approx(getattr(t, f), rel=1e-5, abs=1e-12), f
    assert back.swing.compliance_s2 == pytest.approx(t.swing.compliance_s2, rel=1e-5)
    assert "--table table.toml" in back.script
