"""The reduced lip's edge law as a table file (``data/reduced_lip_table.toml``, written by
``python -m cupmech.model.lipfit --write``): reading and validating it, and the piecewise-linear
interpolation the kernels use on it."""

from __future__ import annotations

import functools
from pathlib import Path

from cupmech.model._jit import njit


@functools.lru_cache(maxsize=8)
def _lip_table_cached(path: str, mtime: float):
    from cupmech.design.loader import _read_toml
    from cupmech.errors import CupmechInputError

    raw = _read_toml(Path(path))
    try:
        d = tuple(float(x) for x in raw["depth_m"])
        n = tuple(float(x) for x in raw["force_N"])
        ell = tuple(float(x) for x in raw["pressure_length_m"])
    except (KeyError, TypeError, ValueError):
        raise CupmechInputError(f"{path}: needs numeric arrays depth_m, force_N, pressure_length_m") from None
    if not (len(d) == len(n) == len(ell) >= 2) or any(b <= a for a, b in zip(d, d[1:])) or d[0] != 0.0:
        raise CupmechInputError(f"{path}: depth_m must start at 0 and increase, arrays of equal length >= 2")
    if any(x < 0.0 for x in n + ell):
        raise CupmechInputError(f"{path}: force_N and pressure_length_m must be >= 0")
    # optional: free axial reach [m] of a lip edge under the vacuum [Pa]
    dp = tuple(float(x) for x in raw.get("reach_dp_Pa", ()))
    e = tuple(float(x) for x in raw.get("reach_m", ()))
    if len(dp) != len(e) or (dp and (len(dp) < 2 or dp[0] != 0.0 or any(b <= a for a, b in zip(dp, dp[1:])))):
        raise CupmechInputError(f"{path}: reach_dp_Pa must start at 0 and increase, reach_m of the same length")
    # optional: the free lip's swing mode (omega [rad/s], zeta [1], static compliance [s^2] in
    # the side frame (u_s, n), row-major)
    sw = None
    if "swing_omega_rad_s" in raw:
        try:
            w, z = float(raw["swing_omega_rad_s"]), float(raw["swing_zeta"])
            cm = tuple(float(x) for row in raw["swing_compliance_s2"] for x in row)
        except (KeyError, TypeError, ValueError):
            raise CupmechInputError(f"{path}: swing needs swing_omega_rad_s, swing_zeta and a 2 x 2 swing_compliance_s2") from None
        if not (w > 0.0 and 0.0 <= z < 1.0 and len(cm) == 4 and cm[0] > 0.0 and cm[3] > 0.0):
            raise CupmechInputError(f"{path}: swing_omega_rad_s must be > 0, swing_zeta in [0, 1), "
                                    "swing_compliance_s2 a 2 x 2 array with a positive diagonal")
        sw = (w, z, cm)
    # optional: the seal-first pressure length by lip angle (uniform angles, one row per angle
    # over depth_m)
    la, lr = _angle_rows(raw, path, "seal_first_angle_rad", "seal_first_pressure_length_m", len(d), "lengths >= 0")
    return d, n, ell, dp, e, sw, (la, lr)


def _angle_rows(raw, path, angle_key: str, rows_key: str, n: int, what: str):
    """``(angles, rows)`` of an optional lip-table block: >= 2 increasing, evenly spaced angles
    [rad] and one row of ``n`` values >= 0 per angle; both empty when the table has neither."""
    from cupmech.errors import CupmechInputError

    try:
        ang = tuple(float(x) for x in raw.get(angle_key, ()))
        rows = tuple(tuple(float(x) for x in row) for row in raw.get(rows_key, ()))
    except (TypeError, ValueError):
        raise CupmechInputError(f"{path}: {angle_key} and {rows_key} must be numeric arrays") from None
    if ang or rows:
        steps = [b - a for a, b in zip(ang, ang[1:])]
        if (len(ang) < 2 or len(rows) != len(ang) or any(len(r) != n or any(x < 0.0 for x in r) for r in rows)
                or any(x <= 0.0 or abs(x - steps[0]) > 1e-4 * steps[0] for x in steps)):
            raise CupmechInputError(f"{path}: {angle_key} needs >= 2 increasing, evenly spaced angles and "
                                    f"{rows_key} one row of len(depth_m) {what} per angle")
    return ang, rows


def lip_seal_first_share(name: str = "reduced_lip_table.toml"):
    """``(angles [rad], pressure lengths [m] (one tuple per angle, over the depths))`` of the
    reduced lip table's seal-first vacuum share (both empty when it has none):
    :func:`cupmech.model.lipfit.seal_first_pressure_length`."""
    return _lip_table_file(name)[6]


def lip_swing(name: str = "reduced_lip_table.toml"):
    """``(omega [rad/s], zeta [1], compliance [s^2] (uu, un, nu, nn))`` of the free lip's swing
    mode from the reduced lip table (fitted to the ANCF lip by ``python -m cupmech.model.lipfit
    --write``, :func:`cupmech.model.lipfit.swing_from_full`), or ``None`` when the table has none."""
    return _lip_table_file(name)[5]


def lip_table(name: str = "reduced_lip_table.toml"):
    """``(depth [m], force [N], pressure length [m], vacuum [Pa], free reach [m])`` tuples of
    the reduced lip's edge law (the last two empty when the file has no reach table): the
    ANCF lip's static characteristic, a model parameter fitted to the full model (file in
    ``data/`` unless ``name`` is a path, written by ``python -m cupmech.model.lipfit --write``)."""
    return _lip_table_file(name)[:5]


def _lip_table_file(name: str):
    from cupmech.design.loader import data_dir

    p = Path(name)
    if not p.is_absolute() and not p.exists():
        p = data_dir() / name
    return _lip_table_cached(str(p), p.stat().st_mtime if p.is_file() else 0.0)


@njit
def _interp(xs, ys, x):
    """Piecewise-linear interpolation of the table ``(xs, ys)`` at ``x``, linear extrapolation."""
    n = len(xs)
    # i = (number of xs <= x) - 1, clipped to the table's intervals (bisect_right)
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < xs[mid]:
            hi = mid
        else:
            lo = mid + 1
    i = lo - 1
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    x0, x1 = xs[i], xs[i + 1]
    return ys[i] + (ys[i + 1] - ys[i]) * (x - x0) / (x1 - x0)
