"""The reduced lip's edge law as a table file (``data/reduced_lip_table.toml``, written by
``python -m cupmech.model.lipfit --write``): :class:`LipTable`, its reader (validating) and
writer, and the piecewise-linear interpolation the kernels use on it."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from cupmech.model._jit import njit

#: the vacuum levels [Pa] over which the pressure lengths are fitted (least squares)
TABLE_DP = (20e3, 40e3, 60e3)


@dataclass(frozen=True)
class LipSwing:
    """The free lip's inertial swing mode: ``omega_rad_s`` [rad/s], ``zeta`` [1] and the static
    tip compliance ``compliance_s2`` [s^2] in the side frame (u_s, n), row-major (uu, un, nu, nn).
    The fit's notes (``accel_m_s2``, ``fit_rms_m``, ``omega_lateral_rad_s``) are the file's
    comments: known from a fit, ``None`` when read from a file."""

    omega_rad_s: float
    zeta: float
    compliance_s2: tuple
    accel_m_s2: float | None = None
    fit_rms_m: float | None = None
    omega_lateral_rad_s: float | None = None


@dataclass(frozen=True)
class LipTable:
    """The reduced lip table: edge force and pressure length by depth, free reach by vacuum, the
    swing mode, the seal-first pressure lengths by lip angle (one row per angle over
    ``depth_m``), and the fit's provenance (``lip_elements``, ``width_m`` [m], ``script``, the
    ``fitted_lip`` record of :mod:`cupmech.model.liplaw`). SI units as the field names say."""

    depth_m: tuple
    force_N: tuple
    pressure_length_m: tuple
    reach_dp_Pa: tuple = ()
    reach_m: tuple = ()
    swing: LipSwing | None = None
    seal_first_angle_rad: tuple = ()
    seal_first_pressure_length_m: tuple = ()
    lip_elements: int | None = None
    width_m: float | None = None
    script: str = ""
    fitted_lip: dict | None = None

    @classmethod
    def from_fit(cls, tab: dict) -> "LipTable":
        """The table of a fit's dictionary (:func:`cupmech.model.lipfit.lip_table_from_full`,
        extended by :mod:`cupmech.model.liplaw`); the values are kept as given."""
        sw = tab.get("swing")
        swing = None if not sw else LipSwing(
            sw["omega_rad_s"], sw["zeta"], sw["compliance_s2"], accel_m_s2=sw.get("accel_m_s2"),
            fit_rms_m=sw.get("fit_rms_m"), omega_lateral_rad_s=sw.get("omega_lateral_rad_s"))
        return cls(depth_m=tab["depth_m"], force_N=tab["force_N"], pressure_length_m=tab["pressure_length_m"],
                   reach_dp_Pa=tab["reach_dp_Pa"], reach_m=tab["reach_m"], swing=swing,
                   seal_first_angle_rad=tab.get("seal_first_angle_rad") or (),
                   seal_first_pressure_length_m=tab.get("seal_first_pressure_length_m") or (),
                   lip_elements=tab["lip_elements"], width_m=tab["width_m"], script=tab.get("script") or "",
                   fitted_lip=tab.get("fitted_lip"))

    def write(self, path) -> None:
        """Write the table as TOML (SI arrays with their source; 6 significant digits)."""
        Path(path).write_text(self.to_toml(path))

    def to_toml(self, path="reduced_lip_table.toml") -> str:
        """The file's text; ``path`` names the table in the command that rewrites it."""
        lines = ["# Edge law of the reduced (pseudo-rigid) lip of cupmech/model/cup/, model.reduced_lip.law = \"ancf_table\".",
                 "# source = fitted: the static characteristic of the full model's ANCF lip (cupmech/model/lip.py), one edge of an",
                 "# aligned SS-Cup pressed by a flat surface at 0.02 m/s (active-set contact, friction from surface_glass.toml);",
                 "# pressure_length_m = l(depth): the edge carries dp * w * l of the chamber vacuum dp (w = section width), least",
                 f"# squares over dp = {', '.join(f'{x / 1e3:g}' for x in TABLE_DP)} kPa.",
                 (f"# Written by {self.script}." if self.script else
                  "# Written by `python -m cupmech.model.lipfit --write`; rerun it when the lip design or the ANCF lip changes."),
                 'name = "reduced lip edge table"',
                 'source = "fitted"',
                 f'script = "{self.script or self._write_command(path)}"',
                 f"lip_elements = {self.lip_elements}",
                 f"width_m = {self.width_m:.6g}",
                 f"depth_m = {_arr(self.depth_m)}",
                 f"force_N = {_arr(self.force_N)}",
                 f"pressure_length_m = {_arr(self.pressure_length_m)}",
                 "# free axial reach of an unsupported lip edge under the vacuum (pressure ramped quasi-statically)",
                 f"reach_dp_Pa = {_arr(self.reach_dp_Pa)}",
                 f"reach_m = {_arr(self.reach_m)}"]
        if self.seal_first_pressure_length_m:
            lines += ["# pressure length of an edge sealed first, then put under the vacuum (the order of a perch), by the angle",
                      "# at which its lip meets the surface (scales the pressure length of lips steeper than the aligned cup's;",
                      "# seal_first_pressure_length): one lip side pressed to depth_m without vacuum, then the vacuum ramped through",
                      f"# {', '.join(f'{x / 1e3:g}' for x in TABLE_DP)} kPa, least squares; one row per angle, one column per depth_m",
                      "seal_first_angle_rad = [" + ", ".join(f"{x:.15g}" for x in self.seal_first_angle_rad) + "]",
                      "seal_first_pressure_length_m = [" + ", ".join(_arr(r) for r in self.seal_first_pressure_length_m) + "]"]
        sw = self.swing
        if sw is not None:
            lines += ["# inertial swing of a free lip edge (model.reduced_lip.swing; swing_from_full): one lip side clamped to a fixed",
                      f"# holder under a step acceleration load of {sw.accel_m_s2:g} m/s^2, along the cup axis and along the side's radial",
                      "# direction; the tip's displacement in the side frame (u_s radial out, n axial towards the mouth) fitted to one",
                      f"# damped mode (rms {1e6 * sw.fit_rms_m:.2g} um; the radial experiment's own frequency is "
                      f"{sw.omega_lateral_rad_s:.0f} rad/s). compliance[i][j]: static tip",
                      "# displacement along (u_s, n)[i] per unit acceleration load along (u_s, n)[j]. The lip stiffens with the",
                      "# amplitude: at 100 / 3000 m/s^2 the fit gives omega 1815 / 2198 rad/s and compliance[1][1] 3.32e-7 / 2.52e-7 s^2",
                      f"swing_omega_rad_s = {sw.omega_rad_s:.6g}",
                      f"swing_zeta = {sw.zeta:.6g}",
                      "swing_compliance_s2 = [" + ", ".join(_arr(r) for r in sw.compliance_s2) + "]"]
        if self.fitted_lip:
            lines += _fitted_lip_lines(self.fitted_lip)
        lines.append("")
        return "\n".join(lines)

    def _write_command(self, path) -> str:
        """The command that writes ``path`` (the defaults: 4 elements into ``reduced_lip_table.toml``)."""
        cmd = "python -m cupmech.model.lipfit --write"
        if int(self.lip_elements) != 4:
            cmd += f" --lip-elements {int(self.lip_elements)}"
        if Path(path).name != "reduced_lip_table.toml":
            cmd += f" --table {Path(path).name}"
        return cmd


def _arr(xs) -> str:
    """A TOML array of the table's numbers (6 significant digits)."""
    return "[" + ", ".join(f"{x:.6g}" for x in xs) + "]"


def _toml_value(v) -> str:
    """A TOML value of a record entry (numbers, strings, booleans and flat lists of them)."""
    import json

    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, (int, float)):
        return repr(v) if isinstance(v, int) else f"{float(v):.15g}"
    return json.dumps(str(v))


def _fitted_lip_lines(rec: dict) -> list:
    """The ``[fitted_lip]`` record (cupmech.model.liplaw): the lip the table was fitted to, its
    fingerprint, the fit's residuals and check, as TOML lines at the end of the table."""
    lines = ["# the lip this table was fitted to (cupmech.model.liplaw: a design with another lip gets its own fit)",
             "[fitted_lip]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in rec.items() if not isinstance(v, dict)]
    for k, v in rec.items():
        if isinstance(v, dict):
            lines += [f"[fitted_lip.{k}]"] + [f"{_toml_value(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
    return lines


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
        sw = LipSwing(w, z, cm)
    # optional: the seal-first pressure length by lip angle (uniform angles, one row per angle
    # over depth_m)
    la, lr = _angle_rows(raw, path, "seal_first_angle_rad", "seal_first_pressure_length_m", len(d), "lengths >= 0")
    return LipTable(depth_m=d, force_N=n, pressure_length_m=ell, reach_dp_Pa=dp, reach_m=e, swing=sw,
                    seal_first_angle_rad=la, seal_first_pressure_length_m=lr,
                    lip_elements=raw.get("lip_elements"), width_m=raw.get("width_m"),
                    script=str(raw.get("script", "")), fitted_lip=raw.get("fitted_lip"))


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
    t = read_lip_table(name)
    return t.seal_first_angle_rad, t.seal_first_pressure_length_m


def lip_swing(name: str = "reduced_lip_table.toml"):
    """``(omega [rad/s], zeta [1], compliance [s^2] (uu, un, nu, nn))`` of the free lip's swing
    mode from the reduced lip table (fitted to the ANCF lip by ``python -m cupmech.model.lipfit
    --write``, :func:`cupmech.model.lipfit.swing_from_full`), or ``None`` when the table has none."""
    sw = read_lip_table(name).swing
    return None if sw is None else (sw.omega_rad_s, sw.zeta, sw.compliance_s2)


def lip_table(name: str = "reduced_lip_table.toml"):
    """``(depth [m], force [N], pressure length [m], vacuum [Pa], free reach [m])`` tuples of
    the reduced lip's edge law (the last two empty when the file has no reach table): the
    ANCF lip's static characteristic, a model parameter fitted to the full model (file in
    ``data/`` unless ``name`` is a path, written by ``python -m cupmech.model.lipfit --write``)."""
    t = read_lip_table(name)
    return t.depth_m, t.force_N, t.pressure_length_m, t.reach_dp_Pa, t.reach_m


def read_lip_table(name: str = "reduced_lip_table.toml") -> "LipTable":
    """The reduced lip table ``name`` (in ``data/`` unless a path), validated; cached per file
    and modification time."""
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
