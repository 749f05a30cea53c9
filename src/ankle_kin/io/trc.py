"""OpenSim ``.trc`` marker files (tab-separated, ``PathFileType 4``).

Layout::

    PathFileType  4  (X/Y/Z)  walk.trc
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    100       100         400        10          mm     100           1                   400
    Frame#  Time  SH1           SH2           ...          <- one name per marker, then two empty cells
                  X1  Y1  Z1    X2  Y2  Z2    ...
                                                           <- (often) a blank line
    1       0.00  12.3 45.6 78.9 ...                       <- empty cells (or short rows) for gaps

Units ``mm``, ``cm`` or ``m``.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import TrialReadError
from ..trial import Trial
from .text_rows import marker_rows, read_text, triple_labels
from .units import resolve_rate, resolve_units


def is_trc(head: bytes) -> bool:
    return head.lstrip(b"\xef\xbb\xbf").startswith(b"PathFileType")


def read_trc(path: str | Path, *, units: str | None = None, rate_hz: float | None = None) -> Trial:
    """Read a TRC file: labels, xyz (F, M, 3) in mm (NaN for gaps), the Frame# column, DataRate."""
    path = Path(path)
    lines = read_text(path).splitlines()
    if len(lines) < 5:
        raise TrialReadError(f"{path}: a TRC file needs 5 header lines, the file has {len(lines)}; export it again")
    keys, values = lines[1].split("\t"), lines[2].split("\t")
    meta = {k.strip().lower(): v.strip() for k, v in zip(keys, values)}
    labels = triple_labels(path, lines[3].split("\t"), 2, "TRC")
    axes = [c.strip() for c in lines[4].split("\t")[2:] if c.strip()]
    claimed = meta.get("nummarkers", "")
    if (claimed.isdigit() and int(claimed) != len(labels)) or (axes and len(axes) != 3 * len(labels)):
        raise TrialReadError(f"{path}: the TRC header names {len(labels)} markers, NumMarkers says {claimed or '?'} "
                             f"and the X/Y/Z row has {len(axes)} columns; export it again")
    frames, xyz = marker_rows(path, [line.split("\t") for line in lines[5:] if line.strip()], len(labels), "TRC")
    scale, unit = resolve_units(path, meta.get("units"), units, unknown=f"unknown TRC Units {meta.get('units')!r}",
                                missing="the TRC header gives no Units")
    xyz *= scale
    try:
        rate = float(meta.get("datarate", "nan"))
    except ValueError:
        rate = None
    rate = resolve_rate(path, rate, rate_hz, missing="the TRC header gives no DataRate")
    return Trial(labels=labels, xyz=xyz, frames=frames, rate_hz=rate, source=path, source_units=unit)
