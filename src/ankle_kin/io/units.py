"""Length units to millimetres."""

from __future__ import annotations

_TO_MM = {
    "mm": 1.0, "millimeter": 1.0, "millimeters": 1.0, "millimetre": 1.0, "millimetres": 1.0,
    "cm": 10.0, "centimeter": 10.0, "centimeters": 10.0, "centimetre": 10.0, "centimetres": 10.0,
    "m": 1000.0, "meter": 1000.0, "meters": 1000.0, "metre": 1000.0, "metres": 1000.0,
    "mete": 1000.0,  # a truncated "meters" seen in real C3D files (c3d.org sample 15)
}


def mm_per_unit(unit: str | None) -> float | None:
    """Millimetres per ``unit`` (``'mm'`` -> 1, ``'m'`` -> 1000), or None if unknown/empty."""
    if unit is None:
        return None
    return _TO_MM.get(str(unit).strip().lower())


UNKNOWN = "unknown"  # the units of a file that does not state them, shown as stored (``inspect``)


def resolve_units(path, file_unit: str | None, session_unit: str | None, *, unknown: str, missing: str,
                  required: bool = True, show_unstated: bool = False) -> tuple[float, str]:
    """Millimetres per unit, and the unit's name, from a file's own unit or else the session's ``units``.

    ``unknown`` and ``missing`` phrase the two failures for this format (e.g. "POINT:UNITS is empty").
    ``show_unstated`` (``inspect``): a file that states no unit, with none given, is read as its stored
    numbers with units ``'unknown'`` and a warning, instead of refused; ``required=False`` (no points): the
    unit does not matter and is ``'unknown'`` unless given.
    Raises TrialReadError naming ``path``.
    """
    from ..errors import TrialReadError

    scale = mm_per_unit(file_unit) if file_unit else None
    if scale is not None:
        return scale, str(file_unit)
    if file_unit:
        raise TrialReadError(f"{path}: {unknown}; expected mm, cm or m")
    scale = mm_per_unit(session_unit)
    if scale is None and required and show_unstated:
        import warnings

        from ..errors import AnkleKinWarning

        warnings.warn(AnkleKinWarning(f"{path}: {missing}: units unknown, showing the numbers as stored (to process "
                                      "the trial, set `units: mm` (or cm, m) in the session file)"), stacklevel=3)
        return 1.0, UNKNOWN
    if scale is None and required:
        raise TrialReadError(f"{path}: {missing}, so the marker units cannot be known; "
                             "set `units: mm` (or cm, m) in the session file")
    return scale or 1.0, str(session_unit) if scale is not None else UNKNOWN


def resolve_rate(path, rate: float | None, session_rate: float | None, *, missing: str) -> float:
    """The file's rate if positive, else the session's ``rate_hz``; ``missing`` phrases the failure."""
    from ..errors import TrialReadError

    import math

    if rate is not None and math.isfinite(rate) and rate > 0:  # a NaN or infinite rate counts as none
        return float(rate)
    if session_rate is None:
        raise TrialReadError(f"{path}: {missing}; set `rate_hz` in the session file")
    return float(session_rate)
