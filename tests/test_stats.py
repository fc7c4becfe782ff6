"""Closed forms of the project's binomial-proportion intervals (cupmech.stats)."""

import math

import pytest

from cupmech.errors import CupmechInputError
from cupmech.stats import mcnemar_exact, newcombe_interval, wilson_interval


def test_closed_form_wilson_published_values():
    """8/10 at 95 %: (0.490, 0.943) (Wilson 1927; e.g. Newcombe, Stat. Med. 17:857, 1998, Table I)."""
    assert wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    # 15/148 at 95 %: (0.0624, 0.1605), Newcombe 1998 Table I, method 3
    assert wilson_interval(15, 148) == pytest.approx((0.0624, 0.1605), abs=1e-4)


def test_closed_form_wilson_symmetric_at_one_half():
    """k = n/2: centred on 1/2 with half width z sqrt(n/4 + z^2/4) / (n + z^2)."""
    z = 1.959963984540054
    lo, hi = wilson_interval(50, 100)
    h = z * math.sqrt(100 / 4 + z * z / 4) / (100 + z * z)
    assert (lo, hi) == pytest.approx((0.5 - h, 0.5 + h), rel=1e-12)


def test_closed_form_wilson_bounds_at_the_edges():
    """k = n: lower bound n / (n + z^2), upper 1; k = 0: upper bound z^2 / (n + z^2)."""
    z2 = 1.959963984540054**2
    assert wilson_interval(64, 64)[0] == pytest.approx(64 / (64 + z2), rel=1e-12)
    assert wilson_interval(64, 64)[1] == 1.0
    assert wilson_interval(0, 20)[1] == pytest.approx(z2 / (20 + z2), rel=1e-12)


def test_wilson_edges_and_empty():
    """Exactly 0 at k = 0 and 1 at k = n; no observation gives the whole [0, 1]."""
    assert wilson_interval(0, 7)[0] == 0.0 and wilson_interval(7, 7)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(CupmechInputError, match="success counts"):
        wilson_interval(1, 0)
    with pytest.raises(CupmechInputError, match="confidence"):
        wilson_interval(1, 2, 1.0)


def test_one_wilson_interval_everywhere():
    """The perch study, the campaign and the validation statistics use the same function."""
    from cupmech.study import perch
    from cupmech.validate import stats

    assert perch.wilson_interval is wilson_interval and stats.wilson_interval is wilson_interval


def test_closed_form_newcombe_and_mcnemar():
    """Newcombe (1998) Table II method 10: 56/70 - 48/80 -> (0.0524, 0.3339); McNemar 1 vs 5 discordant."""
    assert newcombe_interval(56, 70, 48, 80) == pytest.approx((0.0524, 0.3339), abs=1e-4)
    assert mcnemar_exact(1, 5) == pytest.approx(2 * (1 + 6) / 2**6, rel=1e-12)
