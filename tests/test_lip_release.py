"""The vacuum share of a reduced lip edge by the angle at which its lip meets the surface: the
aligned cup's pressure length, scaled for lips steeper than the aligned cup's by the seal-first
table's ratio (``model.reduced_lip.pressure_share = "seal_first_steep"``, geometry/model.toml).

* ``test_closed_form_*``: the kernel's pressure length against the lip table's rows;
* ``test_bad_*``: a malformed table gets one clear line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cupmech
from cupmech.errors import CupmechInputError
from cupmech.model.cup import lip_seal_first_share, lip_table


def _by_angle(ang, rows, depth, beta, d):
    """The seal-first rows at the lip angle ``beta`` [rad] and depth ``d`` [m], linear between
    the angles, clamped at their ends."""
    vals = [float(np.interp(d, depth, r)) for r in rows]
    return float(np.interp(beta, ang, vals))


@pytest.mark.parametrize("beta_deg", [15.0, 25.0, 45.0, 60.0])
def test_closed_form_seal_first_steep_scales_the_aligned_length(beta_deg):
    """A lip flatter than the aligned cup's keeps the aligned pressure length; a steeper one
    gets it times the seal-first table's ratio to its own value at the aligned angle
    (continuous there)."""
    from cupmech.model.cup import _packed, _pressure_length, cup_constants

    c = cup_constants(cupmech.load_cup(), cupmech.load_model_params())
    cst = _packed(c)[:2]
    depth, _, length = (np.asarray(x) for x in lip_table()[:3])
    ang, rows = lip_seal_first_share()
    ey_a = -c.cos_a0                                  # the aligned cup's lip
    beta_a = math.asin(-ey_a)
    beta = math.radians(beta_deg)
    ey = -math.sin(beta)
    for d in (0.25e-3, 1e-3, 2.5e-3, 4e-3):
        la = float(np.interp(d, depth, length))
        got = _pressure_length(*cst, ey, d)
        if beta <= beta_a:
            assert got == pytest.approx(la, rel=1e-12)
        else:
            ratio = _by_angle(ang, rows, depth, beta, d) / _by_angle(ang, rows, depth, beta_a, d)
            assert got == pytest.approx(la * ratio, rel=1e-9)
            assert ratio < 1.0                        # a steeper lip carries less of the vacuum
        assert _pressure_length(*cst, ey_a, d) == pytest.approx(la, rel=1e-12)


@pytest.mark.parametrize("patch, field", [
    ({"seal_first_angle_rad": [0.1, 0.3, 0.4]}, "seal_first_angle_rad"),
    ({"swing_omega_rad_s": -1.0}, "swing_omega_rad_s"),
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
