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
