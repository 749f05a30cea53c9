"""Vicon Nexus CSV exports: the ``Trajectories`` block (a ``Devices`` block before it, or model blocks after
it, are skipped).

Layout::

    Trajectories
    100                                  <- rate, Hz
    ,,Subj:LASI,,,Subj:RASI,,,           <- one label per marker, then two empty cells
    Frame,Sub Frame,X,Y,Z,X,Y,Z
    ,,mm,mm,mm,mm,mm,mm                  <- units
    1,0,123.4,-56.7,890.1,...            <- empty cells for gaps
                                         <- a blank line ends the block

Labels keep their ``Subject:`` prefix; the session's marker names match with or without it, as for C3D.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import TrialReadError
from ..trial import Trial
from .text_rows import marker_rows, read_text, triple_labels
from .units import resolve_rate, resolve_units

SECTIONS = ("trajectories", "devices", "model outputs", "segments", "joints")


def is_nexus_csv(head: bytes) -> bool:
    first = head.lstrip(b"\xef\xbb\xbf").split(b"\n", 1)[0].split(b",")[0].strip().lower()
    return first.decode("latin-1") in SECTIONS


def read_nexus_csv(path: str | Path, *, units: str | None = None, rate_hz: float | None = None,
                   show_unstated: bool = False) -> Trial:
    """Read the Trajectories block: labels, xyz (F, M, 3) in mm (NaN for gaps), Frame, the block's rate."""
    path = Path(path)
    lines = read_text(path).splitlines()
    starts = [i for i, line in enumerate(lines) if line.split(",")[0].strip().lower() == "trajectories"]
    if not starts:
        raise TrialReadError(f"{path}: a Vicon CSV without a Trajectories block; export the trajectories")
    i = starts[0]
    if len(lines) < i + 5:
        raise TrialReadError(f"{path}: the Trajectories block ends before its header; export it again")
    try:
        rate = float(lines[i + 1].split(",")[0])
    except ValueError:
        rate = None
    header = [c.strip().lower() for c in lines[i + 3].split(",")]
    lead = 2 if len(header) > 1 and header[1].startswith("sub") else 1  # older exports have no Sub Frame column
    labels = triple_labels(path, lines[i + 2].split(","), lead, "Trajectories")
    if len([c for c in header[lead:] if c]) != 3 * len(labels):
        raise TrialReadError(f"{path}: the Trajectories block names {len(labels)} markers but its header row has "
                             f"{len([c for c in header[lead:] if c])} coordinate columns; export it again")
    unit_cells = [u.strip() for u in lines[i + 4].split(",")[lead:] if u.strip()]
    rows = []
    for line in lines[i + 5 :]:
        if not line.strip(",\r\n\t "):  # a blank line ends the block
            break
        rows.append(line.split(","))
    if lead == 2 and any(len(r) > 1 and r[1].strip() not in ("", "0") for r in rows):
        raise TrialReadError(f"{path}: the Trajectories block has sub frames (Sub Frame > 0); export the "
                             "trajectories at the capture rate, without sub frames")
    frames, xyz = marker_rows(path, rows, len(labels), "Trajectories", lead)
    unit = unit_cells[0] if unit_cells else None
    scale, unit = resolve_units(path, unit, units, unknown=f"unknown Trajectories unit {unit!r}",
                                missing="the Trajectories block gives no units row", show_unstated=show_unstated)
    xyz *= scale
    rate = resolve_rate(path, rate, rate_hz, missing="the Trajectories block gives no rate")
    return Trial(labels=labels, xyz=xyz, frames=frames, rate_hz=rate, source=path, source_units=unit)
