"""Rows of marker text (OpenSim TRC, Vicon Nexus CSV): decoding, the names row over X/Y/Z triples, and the
data cells -> frames and (F, M, 3) coordinates. One home for the readers of those formats."""

from __future__ import annotations

import numpy as np

from ..errors import TrialReadError
from .units import frame_numbers


def read_text(path) -> str:
    """A text export's content: UTF-16 when it starts with a UTF-16 byte-order mark (Excel's "Unicode Text"),
    else UTF-8 (BOM or not) with undecodable bytes replaced."""
    with open(path, "rb") as fh:
        raw = fh.read()
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return raw.decode("utf-16", errors="replace")
    return raw.decode("utf-8-sig", errors="replace")


def triple_labels(path, cells: list[str], lead: int, what: str) -> list[str]:
    """Marker names from a header row that names each marker once, over its X/Y/Z triple, after ``lead``
    columns: a name anywhere else, or a triple without a name before a named one, is an error."""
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
    frames = frame_numbers(path, numbers[:, 0], lambda i: f"{what} data row {i + 1}")
    xyz = numbers[:, lead:].reshape(len(rows), n_markers, 3)
    xyz[~np.isfinite(xyz).all(axis=-1)] = np.nan
    return frames, xyz
