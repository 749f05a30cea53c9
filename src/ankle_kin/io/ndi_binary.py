"""NDI binary 3D exports (NDFP ``.n3d``, older ``C#001.xxx`` / ``.dat``) and the older NDI ASCII export.

Binary layout (FORMATS.md): a 256-byte little-endian header (file type 32 at byte 0, items int16 at 1,
subitems int16 at 3, frames int32 at 5, frequency float32 at 9), then float32 data frame by frame, item
by item, x y z, in mm. Missing samples are the BAD_FLOAT (-3.697314e28; NDI: test ``value < -3.0e28``).
The file holds no names: they come from the session (``marker_names``).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from ..errors import AnkleKinWarning, TrialReadError
from ..trial import Trial
from .ndi_text import mask_missing
from .units import frame_numbers, header_rate, mm_per_unit, resolve_rate

HEADER = 256
NDI_BINARY_SUFFIXES = {".n3d", ".dat"}
_CNUMBER = re.compile(r"^C#\d+\.", re.IGNORECASE)


def looks_like_ndi_binary(path: Path, head: bytes) -> bool:
    """An NDI binary file: its suffix or C#nnn name, or a header whose sizes match the file exactly."""
    if path.suffix.lower() in NDI_BINARY_SUFFIXES:
        return True
    if _CNUMBER.match(path.name) and head[:1] == b"\x20" and b"::START" not in head:
        return True
    if len(head) >= 13 and head[0] == 32 and b"\x00" in head[:256]:  # real binary headers hold NUL bytes
        items, subitems = (int(v) for v in np.frombuffer(head, "<i2", 2, 1))
        frames = int(np.frombuffer(head, "<i4", 1, 5)[0])
        return (items > 0 and subitems > 0 and frames >= 0
                and path.stat().st_size == HEADER + 4 * frames * items * subitems)
    return False


def _names(path: Path, marker_names: list[str] | None, items: int, show_unstated: bool = False) -> list[str]:
    if marker_names is None and show_unstated:
        warnings.warn(AnkleKinWarning(f"{path}: an NDI binary file holds no marker names: its {items} items are shown "
                                      "as item_1, item_2, ...; to process the trial, list their names in order under "
                                      "`marker_names:` in the session"), stacklevel=3)
        return [f"item_{i + 1}" for i in range(items)]
    if marker_names is None:
        raise TrialReadError(
            f"{path}: an NDI binary file holds no marker names; list its {items} items in order under "
            "`marker_names:` in the session (or `{file: ..., marker_names: [...]}` for this trial)"
        )
    if len(marker_names) != items:
        raise TrialReadError(
            f"{path}: the file has {items} items but `marker_names` lists {len(marker_names)}; "
            "give one name per item, in order"
        )
    return [str(n) for n in marker_names]


def read_ndi_binary(path: str | Path, *, marker_names: list[str] | None = None, rate_hz: float | None = None,
                    show_unstated: bool = False) -> Trial:
    """Read an NDI binary 3D file; ``marker_names`` name its items in order (``show_unstated``: without them,
    ``item_1``, ``item_2``, ... and a warning, for ``inspect``)."""
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(HEADER)
    if len(head) < HEADER:
        raise TrialReadError(f"{path}: too short for an NDI binary file ({size} bytes, the header alone is 256)")
    if head[0] != 32:
        raise TrialReadError(f"{path}: not an NDI binary file (file type {head[0]}, expected 32); export 3D data")
    items, subitems = (int(v) for v in np.frombuffer(head, "<i2", 2, 1))
    frames = int(np.frombuffer(head, "<i4", 1, 5)[0])
    rate = float(np.frombuffer(head, "<f4", 1, 9)[0])
    if subitems != 3:
        kind = {7: "6D rigid-body (Euler)", 8: "6D rigid-body (quaternion) or 8-channel ODAU voltage",
                13: "6D rigid-body (matrix)"}.get(subitems, f"{subitems}-value")
        raise TrialReadError(
            f"{path}: a {kind} file ({subitems} values per item), not 3D marker positions; "
            "export the raw 3D marker data (.n3d) instead"
        )
    if items <= 0 or frames < 0:
        raise TrialReadError(f"{path}: corrupt NDI header ({items} items, {frames} frames); re-export the trial")
    names = _names(path, marker_names, items, show_unstated)
    expected = HEADER + 4 * frames * items * 3
    available = (size - HEADER) // (4 * items * 3)
    notes = []
    if size != expected:
        if available < frames:
            notes.append(f"truncated: the header promises {frames} frames but the file holds {available}")
            frames = available
        else:
            notes.append(f"{size - expected} bytes after the last frame ignored")
    data = np.fromfile(path, dtype="<f4", count=frames * items * 3, offset=HEADER).astype(np.float64)
    xyz = data.reshape(frames, items, 3)
    mask_missing(xyz)
    rate = resolve_rate(path, rate, rate_hz, missing="the header gives no frequency")
    if notes:
        for note in notes:
            warnings.warn(AnkleKinWarning(f"{path}: {note}"), stacklevel=2)
    return Trial(labels=names, xyz=xyz, frames=1 + np.arange(frames), rate_hz=rate, source=path, source_units="mm",
                 notes=notes)


def is_old_ndi_ascii(text_head: str) -> bool:
    return any(line.strip().upper() == "::START" for line in text_head.splitlines()[:200])


def read_old_ndi_ascii(path: str | Path, *, marker_names: list[str] | None = None, units: str | None = None,
                       rate_hz: float | None = None) -> Trial:
    """The older NDI ASCII export: ``Key: value`` lines, ``::START``, then ``Frame, 1-1, 1-2, 1-3, 2-1, ...``
    (item-subitem columns; comma or space separated). Items are named by ``marker_names`` when given, else
    by their item number (``"1"``, ``"2"``, ...). Units: mm unless the session says otherwise."""
    path = Path(path)
    lines = path.read_text(errors="replace").splitlines()
    meta: dict[str, str] = {}
    start = next((i for i, line in enumerate(lines) if line.strip().upper() == "::START"), None)
    if start is None or start + 1 >= len(lines):
        raise TrialReadError(f"{path}: no '::START' line and column header; not an NDI ASCII export")
    for line in lines[:start]:
        key, _, value = line.partition(":")
        if value:
            meta[key.strip().lower()] = value.strip()
    header = [c for c in re.split(r"[,\s]+", lines[start + 1].strip()) if c]
    if not header or header[0].lower() != "frame":
        raise TrialReadError(f"{path}: the line after '::START' must start with 'Frame'; check the export")
    cols: dict[int, dict[int, int]] = {}
    for j, name in enumerate(header[1:], start=1):
        m = re.fullmatch(r"(\d+)-(\d+)", name)
        if not m:
            raise TrialReadError(f"{path}: column {name!r} is not 'item-subitem' (e.g. 1-1); check the export")
        cols.setdefault(int(m.group(1)), {})[int(m.group(2))] = j
    items = sorted(cols)
    if any(sorted(cols[i]) != [1, 2, 3] for i in items):
        raise TrialReadError(f"{path}: every item needs subitems 1-1, 1-2, 1-3 (x, y, z); this is not 3D data")
    rows, line_numbers = [], []
    for k, line in enumerate(lines[start + 2 :], start=start + 3):
        if not line.strip():
            continue
        line_numbers.append(k)
        cells = [c for c in re.split(r"[,\s]+", line.strip())]
        try:
            rows.append([float(c) if c and c.upper() not in ("MISSING", "NAN") else np.nan
                         for c in cells[: len(header)]]
                        + [np.nan] * max(0, len(header) - len(cells)))
        except ValueError as err:
            raise TrialReadError(f"{path}: line {k} is not numbers ({err}); check the export") from err
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    xyz = np.stack([data[:, [cols[i][1], cols[i][2], cols[i][3]]] for i in items], axis=1)
    mask_missing(xyz)
    names = _names(path, marker_names, len(items)) if marker_names is not None else [str(i) for i in items]
    scale = mm_per_unit(units) if units else 1.0
    xyz *= scale or 1.0
    rate = header_rate(path, meta.get("frequency"), rate_hz)
    frames = frame_numbers(path, data[:, 0], lambda i: f"line {line_numbers[i]}")
    return Trial(labels=names, xyz=xyz, frames=frames, rate_hz=rate, source=path, source_units=units or "mm")


def read_rig(path: str | Path) -> np.ndarray:
    """Marker coordinates (M, 3), mm, from an NDI rigid-body definition file (``.rig``)."""
    path = Path(path)
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError as err:
        raise TrialReadError(f"{path}: cannot read the rigid-body file ({err.strerror}); check the path") from err
    n = None
    for line in lines:
        if "number of markers" in line.lower():
            try:
                n = int(line.split(";")[0].split()[0])
            except (ValueError, IndexError):
                pass
            break
    start = next((i for i, line in enumerate(lines) if line.strip().lower().startswith("marker")
                  and "x" in line.lower()), None)
    if n is None or start is None:
        raise TrialReadError(f"{path}: not an NDI rigid-body file (no 'Number of markers' or 'Marker X Y Z' line)")
    coords: list[list[float]] = []
    for line in lines[start + 1 :]:
        parts = line.split()
        if len(coords) == n:
            break
        if len(parts) >= 4:
            try:
                coords.append([float(parts[1]), float(parts[2]), float(parts[3])])
            except ValueError:
                break
    if len(coords) != n:
        raise TrialReadError(f"{path}: the rigid-body file promises {n} markers but lists {len(coords)}")
    return np.array(coords)


def write_ndi_binary(path: str | Path, xyz_mm: np.ndarray, rate_hz: float) -> None:
    """Write (F, M, 3) mm as an NDI binary 3D file (NaN -> BAD_FLOAT), for tests and simulations."""
    xyz = np.asarray(xyz_mm, dtype=np.float64)
    F, M, _ = xyz.shape
    head = bytearray(HEADER)
    head[0] = 32
    head[1:3] = np.int16(M).tobytes()
    head[3:5] = np.int16(3).tobytes()
    head[5:9] = np.int32(F).tobytes()
    head[9:13] = np.float32(rate_hz).tobytes()
    head[189:191] = np.int16(12345).tobytes()
    head[197:199] = np.int16(12).tobytes()
    data = np.where(np.isnan(xyz), -3.697314e28, xyz).astype("<f4")
    with open(path, "wb") as fh:
        fh.write(bytes(head))
        fh.write(data.tobytes())
