"""Unit parsing at the YAML boundary: "25mm" -> 0.025 (m), "5deg" -> 0.0873 (rad).

Inside drawbot every quantity is SI (m, rad, s, N, kg). Strings with units are
accepted only where a parameter declares its dimension.
"""

from __future__ import annotations

import math
import re

# dimension -> {unit suffix: factor to SI}
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0, "mrad": 1e-3},
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0},
    "force": {"N": 1.0, "mN": 1e-3},
    "mass": {"kg": 1.0, "g": 1e-3},
    "speed": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2},
    "frequency": {"Hz": 1.0, "kHz": 1e3},
    "stiffness": {"N/m": 1.0, "N/mm": 1e3},
    "torque": {"Nm": 1.0},
}

_NUMBER_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z/]*)\s*$")


def parse_quantity(value: object, dimension: str) -> float:
    """Return ``value`` in SI units of ``dimension``.

    A plain number is taken as already SI. A string is ``<number><unit>`` with a
    unit of that dimension. Raises ``ValueError`` with a readable reason.
    """
    if dimension not in UNITS:
        raise ValueError(f"unknown dimension '{dimension}'")
    if isinstance(value, bool):
        raise ValueError(f"expected a {dimension}, got a boolean")
    if isinstance(value, (int, float)):
        if not math.isfinite(float(value)):
            raise ValueError(f"expected a finite {dimension}, got {value}")
        return float(value)
    if not isinstance(value, str):
        raise ValueError(f"expected a {dimension} (number or string like '25mm'), got {type(value).__name__}")
    match = _NUMBER_UNIT.match(value)
    if match is None:
        raise ValueError(f"cannot read '{value}' as a {dimension}")
    number, unit = float(match.group(1)), match.group(2)
    table = UNITS[dimension]
    if unit == "":
        return number
    if unit not in table:
        known = ", ".join(table)
        raise ValueError(f"unit '{unit}' is not a {dimension} unit (known: {known})")
    return number * table[unit]


#: The plausible range [SI] of every quantity of a dimension, checked at the YAML boundary
#: (fields may narrow it): a contact or grip force over 50 N would break a pen or the
#: object, and a tip or joint-space speed over 0.2 m/s is beyond what the drawing and the
#: transfers are made for.
PLAUSIBLE: dict[str, tuple[float, float]] = {
    "force": (0.0, 50.0),
    "speed": (0.0, 0.2),
}

# dimension -> (SI unit shown, (smaller unit, its factor) used below 1 SI unit)
_SHOWN: dict[str, tuple[str, tuple[str, float] | None]] = {
    "length": ("m", ("mm", 1e-3)),
    "angle": ("deg", None),
    "time": ("s", ("ms", 1e-3)),
    "force": ("N", None),
    "mass": ("kg", ("g", 1e-3)),
    "speed": ("m/s", ("mm/s", 1e-3)),
    "frequency": ("Hz", None),
    "stiffness": ("N/m", None),
    "torque": ("Nm", None),
}


def format_quantity(value: float, dimension: str) -> str:
    """``value`` [SI] with a unit a person reads: 0.6 -> "600 mm", 40.0 -> "40 m", 0.5 rad -> "28.6 deg"."""
    unit, smaller = _SHOWN.get(dimension, ("", None))
    if dimension == "angle":
        return f"{math.degrees(value):.3g} deg"
    if smaller is not None and value != 0.0 and abs(value) < 1.0:
        name, factor = smaller
        return f"{value / factor:.4g} {name}"
    return f"{value:.4g} {unit}".rstrip()


def si_unit(dimension: str) -> str:
    """The SI unit a bare number of ``dimension`` is read in ("m", "rad", "N", ...)."""
    return next(iter(UNITS[dimension]))
