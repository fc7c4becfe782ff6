"""Binomial proportions: the project's one Wilson interval, Newcombe's difference interval, exact McNemar.

Pure functions on success counts, used by the perch Monte Carlo (:mod:`cupmech.study.perch`,
:mod:`cupmech.study.campaign`) and by the reduced-vs-full agreement statistics
(:mod:`cupmech.validate.stats`).
"""

from __future__ import annotations

import math
from statistics import NormalDist

from cupmech.errors import CupmechInputError

__all__ = ["wilson_interval", "newcombe_interval", "mcnemar_exact"]


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    ``(p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with ``p = k/n`` and ``z`` the
    two-sided normal quantile of ``confidence``; exactly 0 at ``k = 0`` and 1 at ``k = n``.

    Parameters
    ----------
    successes, trials : int
        ``0 <= successes <= trials``; ``trials = 0`` (no observation) gives ``(0, 1)``.
    confidence : float
        In (0, 1).

    Returns
    -------
    (float, float)
        Lower and upper bound in [0, 1].

    Raises
    ------
    CupmechInputError
        Counts that are not integers or not ``0 <= successes <= trials``; ``confidence`` outside (0, 1).
    """
    k, n = _counts(successes, trials, empty=True)
    if not 0.0 < confidence < 1.0:
        raise CupmechInputError(f"wilson_interval: confidence must be in (0, 1), got {confidence!r}")
    if n == 0:
        return (0.0, 1.0)
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    lo, hi = centre - half, centre + half
    if k == 0:
        lo = 0.0
    if k == n:
        hi = 1.0
    return max(0.0, lo), min(1.0, hi)


def newcombe_interval(k1: int, n1: int, k2: int, n2: int, confidence: float = 0.95) -> tuple[float, float]:
    """Newcombe's hybrid score interval of ``p1 - p2`` (two independent proportions, method 10).

    ``d - sqrt((p1 - l1)^2 + (u2 - p2)^2)``, ``d + sqrt((u1 - p1)^2 + (p2 - l2)^2)`` with
    ``(l_i, u_i)`` the Wilson intervals of ``p_i`` (Newcombe, Stat. Med. 17, 1998).

    Returns
    -------
    (float, float)
        Bounds of ``k1/n1 - k2/n2`` in [-1, 1].
    """
    k1, n1 = _counts(k1, n1)
    k2, n2 = _counts(k2, n2)
    p1, p2 = k1 / n1, k2 / n2
    l1, u1 = wilson_interval(k1, n1, confidence)
    l2, u2 = wilson_interval(k2, n2, confidence)
    d = p1 - p2
    return max(-1.0, d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)), min(1.0, d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2))


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value for paired binary outcomes.

    ``min(1, 2 P(X <= min(b, c)))`` with ``X ~ Binomial(b + c, 1/2)``, ``b``, ``c`` the discordant
    pair counts (1 when there is no discordant pair).
    """
    b, c = int(only_a), int(only_b)
    if b < 0 or c < 0:
        raise CupmechInputError(f"mcnemar_exact: counts must be >= 0, got {b}, {c}")
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def _counts(k, n, empty: bool = False) -> tuple[int, int]:
    """``(k, n)`` as ints; ``n >= 1`` (``n >= 0`` with ``empty``) and ``0 <= k <= n``."""
    ok = all(isinstance(x, int) and not isinstance(x, bool) or (hasattr(x, "is_integer") and float(x).is_integer())
             for x in (k, n))
    if not ok:
        raise CupmechInputError(f"success counts: successes and trials must be integers, got {k!r}, {n!r}")
    k, n = int(k), int(n)
    if n < (0 if empty else 1) or not 0 <= k <= n:
        need = "trials >= 0" if empty else "trials >= 1"
        raise CupmechInputError(f"success counts: need {need} and 0 <= successes <= trials, got {k}/{n}")
    return k, n
