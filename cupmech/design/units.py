"""Unit conversion for design files: every quantity is stored as ``{value, unit, source}``.

Only the units below are accepted; each maps to its SI unit and a factor.
"""

from __future__ import annotations

__all__ = ["UNITS", "to_si"]

#: unit string -> (SI unit, factor to SI)
UNITS: dict[str, tuple[str, float]] = {
    "1": ("1", 1.0),
    "m": ("m", 1.0), "mm": ("m", 1e-3), "cm": ("m", 1e-2), "um": ("m", 1e-6),
    "mm^2": ("m^2", 1e-6), "m^2": ("m^2", 1.0),
    "cm^3": ("m^3", 1e-6), "mL": ("m^3", 1e-6), "m^3": ("m^3", 1.0),
    "rad": ("rad", 1.0), "deg": ("rad", 3.141592653589793 / 180.0),
    "kg": ("kg", 1.0), "g": ("kg", 1e-3),
    "kg*m^2": ("kg*m^2", 1.0),
    "kg/m^3": ("kg/m^3", 1.0),
    "N": ("N", 1.0), "N/m": ("N/m", 1.0), "N/mm": ("N/m", 1e3),
    "N*s/m": ("N*s/m", 1.0),
    "N*m": ("N*m", 1.0), "N*m/rad": ("N*m/rad", 1.0), "N*m*s/rad": ("N*m*s/rad", 1.0),
    "Pa": ("Pa", 1.0), "kPa": ("Pa", 1e3), "MPa": ("Pa", 1e6), "GPa": ("Pa", 1e9),
    "s": ("s", 1.0), "ms": ("s", 1e-3),
    "m/s": ("m/s", 1.0), "m/s^2": ("m/s^2", 1.0),
    "rad/s": ("rad/s", 1.0), "deg/s": ("rad/s", 3.141592653589793 / 180.0),
    "L/min": ("m^3/s", 1e-3 / 60.0), "m^3/s": ("m^3/s", 1.0),
    "K": ("K", 1.0),
    "Shore A": ("Shore A", 1.0),
}


def to_si(value: float, unit: str, expected_si: str, where: str) -> float:
    """Convert ``value`` in ``unit`` to SI, checking that it has the dimension ``expected_si``."""
    from cupmech.errors import CupmechInputError

    if unit not in UNITS:
        raise CupmechInputError(f"{where}: unknown unit {unit!r}; allowed for this field: "
                                + ", ".join(sorted(u for u, (si, _) in UNITS.items() if si == expected_si)))
    si, factor = UNITS[unit]
    if si != expected_si:
        raise CupmechInputError(f"{where}: unit {unit!r} is not a unit of {expected_si}; allowed: "
                                + ", ".join(sorted(u for u, (s, _) in UNITS.items() if s == expected_si)))
    return float(value) * factor
