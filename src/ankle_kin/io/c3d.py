"""C3D reader (through ezc3d) and writer.

ezc3d's pitfalls handled here (see FORMATS.md): it wants a ``str`` path; a directory hangs it;
``ignore_bad_formatting`` can crash the process, so it is never used; its points array is
(4, markers, frames) and is converted once, here, to (frames, markers, 3).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ..errors import TrialReadError
from ..trial import Trial
from .units import mm_per_unit


def _precheck(path: Path) -> None:
    """Refuse files that are obviously not C3D before ezc3d sees them (it can hang or crash)."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(512)
    if size < 1024 or len(head) < 512 or head[1] != 0x50:
        raise TrialReadError(f"{path}: not a C3D file (no C3D header signature); export the trial as C3D or NDI text")
    param_block = head[0]
    if param_block < 2 or (param_block - 1) * 512 + 4 > size:
        raise TrialReadError(
            f"{path}: corrupt C3D header (parameter section at block {param_block}, file has {size // 512} blocks); "
            "re-export the trial"
        )
    with open(path, "rb") as fh:
        fh.seek((param_block - 1) * 512)
        pstart = fh.read(4)
    processor = pstart[3] if len(pstart) == 4 else 0
    if processor == 86:
        raise TrialReadError(
            f"{path}: C3D file written for an SGI/MIPS processor, which ezc3d cannot read; "
            "convert it to Intel byte order (e.g. with Motion Lab Systems' C3Deditor)"
        )
    if processor not in (84, 85):
        raise TrialReadError(
            f"{path}: corrupt C3D parameter section (processor byte {processor}); re-export the trial"
        )


def _param(c, group: str, name: str, default=None):
    try:
        return c["parameters"][group][name]["value"]
    except (KeyError, TypeError):
        return default


def read_c3d(path: str | Path, *, units: str | None = None, rate_hz: float | None = None) -> Trial:
    """Read the POINT data of a C3D file.

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Used only when POINT:UNITS is empty.
    rate_hz : float, optional
        Used only when the file gives no positive rate.

    Returns
    -------
    Trial
        xyz (F, M, 3) in mm; frames = the header's 1-based first frame + index.
    """
    import ezc3d

    path = Path(path)
    _precheck(path)
    try:
        c = ezc3d.c3d(str(path))
    except (OSError, RuntimeError, ValueError, IndexError) as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise TrialReadError(f"{path}: ezc3d cannot read this C3D file ({first}); re-export the trial") from err
    points = np.asarray(c["data"]["points"], dtype=float)
    n_markers, n_frames = points.shape[1], points.shape[2]
    xyz = np.ascontiguousarray(points[:3].transpose(2, 1, 0))  # (4, M, F) -> (F, M, 3)

    labels: list[str] = []
    for key in ["LABELS"] + [f"LABELS{i}" for i in range(2, 100)]:
        value = _param(c, "POINT", key)
        if value is None:
            if key == "LABELS":
                continue
            break
        labels.extend(str(v).strip() for v in value)
    labels = labels[:n_markers] + [f"POINT{i + 1}" for i in range(len(labels), n_markers)]

    unit_values = _param(c, "POINT", "UNITS", []) or []
    unit = str(unit_values[0]).strip() if len(unit_values) else ""
    scale = mm_per_unit(unit) if unit else None
    if scale is None:
        if unit:
            raise TrialReadError(f"{path}: unknown POINT:UNITS {unit!r}; expected mm, cm or m")
        scale = mm_per_unit(units)
        if scale is None:
            raise TrialReadError(
                f"{path}: POINT:UNITS is empty, so the marker units cannot be known; "
                "set `units: mm` (or cm, m) in the session file"
            )
        unit = str(units)
    xyz *= scale

    rate_values = _param(c, "POINT", "RATE", [])
    rate = float(rate_values[0]) if len(rate_values) else float(c["header"]["points"]["frame_rate"])
    if not rate > 0:
        if rate_hz is None:
            raise TrialReadError(f"{path}: the file gives no point rate; set `rate_hz` in the session file")
        rate = float(rate_hz)
    first = int(c["header"]["points"]["first_frame"]) + 1
    frames = first + np.arange(n_frames)
    return Trial(labels=labels, xyz=xyz, frames=frames, rate_hz=rate, source=path, units=unit)


def write_c3d(path: str | Path, labels: list[str], xyz_mm: np.ndarray, rate_hz: float, *, units: str = "mm", first_frame: int = 1) -> None:
    """Write marker trajectories as a C3D file (float32, as C3D stores them).

    Parameters
    ----------
    labels : list of str, length M
    xyz_mm : array_like, shape (F, M, 3), millimetres; NaN for missing
    units : {'mm', 'cm', 'm'}
        Unit stored in the file; coordinates are converted from mm.
    first_frame : int
        1-based number of the first frame.
    """
    import ezc3d

    xyz = np.asarray(xyz_mm, dtype=float) / mm_per_unit(units)
    F, M, _ = xyz.shape
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(rate_hz)]
    c["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    c["parameters"]["POINT"]["UNITS"]["value"] = [units]
    pts = np.ones((4, M, F))
    pts[:3] = xyz.transpose(2, 1, 0)
    c["data"]["points"] = pts
    if first_frame != 1:
        c["header"]["points"]["first_frame"] = int(first_frame) - 1
        c["header"]["points"]["last_frame"] = int(first_frame) - 1 + F - 1
    c.write(str(path))
