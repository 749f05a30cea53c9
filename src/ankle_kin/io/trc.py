"""OpenSim ``.trc`` marker files (tab-separated, ``PathFileType 4``).

Layout::

    PathFileType  4  (X/Y/Z)  walk.trc
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    100       100         400        10          mm     100           1                   400
    Frame#  Time  SH1           SH2           ...          <- one name per marker (then, usually, two empty cells)
                  X1  Y1  Z1    X2  Y2  Z2    ...
                                                           <- (often) a blank line
    1       0.00  12.3 45.6 78.9 ...                       <- empty cells (or short rows) for gaps

Units ``mm``, ``cm`` or ``m``. The header rows are read as OpenSim's ``TRCFileAdapter`` reads them: empty
cells (doubled tabs, the empty cells after each name) are dropped; names are then taken in order. A values row
with exactly one cell per key keeps its cells in place (an empty cell is a value not given).
"""

from __future__ import annotations

import warnings
from pathlib import Path

from ..errors import AnkleKinWarning, TrialReadError
from ..trial import Trial
from .text_rows import marker_rows, read_text
from .units import resolve_rate, resolve_units


def is_trc(head: bytes) -> bool:
    return head.lstrip(b"\xef\xbb\xbf").startswith(b"PathFileType")


def read_trc(path: str | Path, *, units: str | None = None, rate_hz: float | None = None,
             show_unstated: bool = False) -> Trial:
    """Read a TRC file: labels, xyz (F, M, 3) in mm (NaN for gaps), the Frame# column, DataRate."""
    path = Path(path)
    lines = read_text(path).splitlines()
    if len(lines) < 5:
        raise TrialReadError(f"{path}: a TRC file needs 5 header lines, the file has {len(lines)}; export it again")
    if "\t" not in lines[1] and lines[1].count(",") >= 2:
        raise TrialReadError(f"{path}: the TRC file is comma-separated, but TRC columns are separated by tabs (as "
                             "OpenSim reads them); export it again as TRC, or replace the commas with tabs")
    # as OpenSim's TRCFileAdapter: empty cells of the metadata rows and of the names row are dropped (doubled
    # tabs; names written with or without the two empty cells after each)
    keys, values = _cells(lines[1]), _cells(lines[2])
    raw_keys, raw_values = lines[1].rstrip().split("\t"), lines[2].rstrip().split("\t")
    if len(raw_keys) == len(raw_values) == len(keys):  # one cell per key: an empty one is a value not given
        keys, values = [k.strip() for k in raw_keys], [v.strip() for v in raw_values]
    meta = {k.lower(): v for k, v in zip(keys, values) if v}
    labels = _cells(lines[3])[2:]  # after Frame# and Time
    if not labels:
        raise TrialReadError(f"{path}: the TRC header names no markers; export it again")
    axes = [c.strip() for c in lines[4].split("\t")[2:] if c.strip()]
    claimed = meta.get("nummarkers", "")
    if (claimed.isdigit() and int(claimed) != len(labels)) or (axes and len(axes) != 3 * len(labels)):
        raise TrialReadError(f"{path}: the TRC header names {len(labels)} markers, NumMarkers says {claimed or '?'} "
                             f"and the X/Y/Z row has {len(axes)} columns; export it again")
    frames, xyz = marker_rows(path, [line.split("\t") for line in lines[5:] if line.strip()], len(labels), "TRC")
    notes, claimed_frames = [], meta.get("numframes", "")
    n_claimed = int(claimed_frames) if claimed_frames.isdigit() else None
    if n_claimed is not None and len(frames) < n_claimed:
        notes.append(f"truncated: NumFrames says {n_claimed} frames but the file holds {len(frames)} data rows; "
                     "reading those")
        warnings.warn(AnkleKinWarning(f"{path}: {notes[-1]}"), stacklevel=3)
    scale, unit = resolve_units(path, meta.get("units"), units, unknown=f"unknown TRC Units {meta.get('units')!r}",
                                missing="the TRC header gives no Units", show_unstated=show_unstated)
    xyz *= scale
    try:
        rate = float(meta.get("datarate", "nan"))
    except ValueError:
        rate = None
    rate = resolve_rate(path, rate, rate_hz, missing="the TRC header gives no DataRate")
    return Trial(labels=labels, xyz=xyz, frames=frames, rate_hz=rate, source=path, source_units=unit,
                 claimed_frames=n_claimed, notes=notes)


def _cells(line: str) -> list[str]:
    """A header row's tab-separated cells, stripped, the empty ones dropped (as OpenSim's
    ``IO::eraseEmptyElements``)."""
    return [c.strip() for c in line.split("\t") if c.strip()]
