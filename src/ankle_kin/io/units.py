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


def resolve_units(path, file_unit: str | None, session_unit: str | None, *, unknown: str, missing: str,
                  required: bool = True) -> tuple[float, str]:
    """Millimetres per unit, and the unit's name, from a file's own unit or else the session's ``units``.

    ``unknown`` and ``missing`` phrase the two failures for this format (e.g. "POINT:UNITS is empty").
    Raises TrialReadError naming ``path``.
    """
    from ..errors import TrialReadError

    scale = mm_per_unit(file_unit) if file_unit else None
    if scale is not None:
        return scale, str(file_unit)
    if file_unit:
        raise TrialReadError(f"{path}: {unknown}; expected mm, cm or m")
    scale = mm_per_unit(session_unit)
    if scale is None and required:
        raise TrialReadError(f"{path}: {missing}, so the marker units cannot be known; "
                             "set `units: mm` (or cm, m) in the session file")
    return scale or 1.0, str(session_unit)


def read_text(path) -> str:
    """A text export's content: UTF-16 when it starts with a UTF-16 byte-order mark (Excel's "Unicode Text"),
    else UTF-8 (BOM or not) with undecodable bytes replaced."""
    raw = open(path, "rb").read()
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return raw.decode("utf-16", errors="replace")
    return raw.decode("utf-8-sig", errors="replace")


def triple_labels(path, cells: list[str], lead: int, what: str) -> list[str]:
    """Marker names from a header row that names each marker once, over its X/Y/Z triple, after ``lead``
    columns: a name anywhere else, or a triple without a name before a named one, is an error."""
    from ..errors import TrialReadError

    cells = [c.strip() for c in cells]
    while cells and not cells[-1]:
        cells.pop()
    labels = []
    for i, name in enumerate(cells[lead:], start=lead):
        if (i - lead) % 3 == 0:
            if not name:
                raise TrialReadError(f"{path}: the {what} names row has no name over the triple in column {i + 1}; "
                                     "export it again")
            labels.append(name)
        elif name:
            raise TrialReadError(f"{path}: the {what} names row puts {name!r} in column {i + 1}, not at the start of "
                                 "an X/Y/Z triple; export it again")
    if not labels:
        raise TrialReadError(f"{path}: the {what} header names no markers; export it again")
    return labels


def marker_rows(path, rows: list[list[str]], n_markers: int, what: str, lead: int = 2):
    """Rows of text cells (frame, then ``lead - 1`` more columns such as time or sub frame, then x y z per
    marker; short rows and empty cells are gaps) -> (frame numbers (F,) int64, xyz (F, M, 3), NaN where any
    coordinate is missing). ``what`` names the block in errors. One home for the TRC and Vicon CSV readers."""
    import numpy as np

    from ..errors import TrialReadError

    if not rows:
        raise TrialReadError(f"{path}: the {what} block has no data rows; export the trial again")
    width = lead + 3 * n_markers
    cells = np.full((len(rows), width), "nan", dtype=object)
    for r, row in enumerate(rows):  # a loop over rows of text: rows may be short (trailing gaps)
        row = [c.strip() or "nan" for c in row[:width]]
        cells[r, : len(row)] = row
    try:
        numbers = cells.astype(float)
    except ValueError as err:
        raise TrialReadError(f"{path}: malformed {what} rows ({err}); numbers or empty cells expected") from err
    frame_col = numbers[:, 0]
    if not np.isfinite(frame_col).all() or (frame_col != np.round(frame_col)).any():
        raise TrialReadError(f"{path}: the {what} frame column holds a missing or non-integer frame number; "
                             "export it again")
    xyz = numbers[:, lead:].reshape(len(rows), n_markers, 3)
    xyz[~np.isfinite(xyz).all(axis=-1)] = np.nan
    return frame_col.astype(np.int64), xyz


def resolve_rate(path, rate: float | None, session_rate: float | None, *, missing: str) -> float:
    """The file's rate if positive, else the session's ``rate_hz``; ``missing`` phrases the failure."""
    from ..errors import TrialReadError

    import math

    if rate is not None and math.isfinite(rate) and rate > 0:  # a NaN or infinite rate counts as none
        return float(rate)
    if session_rate is None:
        raise TrialReadError(f"{path}: {missing}; set `rate_hz` in the session file")
    return float(session_rate)
