"""Length units to millimetres."""

from __future__ import annotations

_TO_MM = {
    "mm": 1.0, "millimeter": 1.0, "millimeters": 1.0, "millimetre": 1.0, "millimetres": 1.0,
    "cm": 10.0, "centimeter": 10.0, "centimeters": 10.0, "centimetre": 10.0, "centimetres": 10.0,
    "m": 1000.0, "meter": 1000.0, "meters": 1000.0, "metre": 1000.0, "metres": 1000.0,
    "mete": 1000.0,  # a truncated "meters" seen in real C3D files (c3d.org sample 15)
}

UNIT_NAMES = ("mm", "cm", "m")


def mm_per_unit(unit: str | None) -> float | None:
    """Millimetres per ``unit`` (``'mm'`` -> 1, ``'m'`` -> 1000), or None if unknown/empty."""
    if unit is None:
        return None
    return _TO_MM.get(str(unit).strip().lower())
