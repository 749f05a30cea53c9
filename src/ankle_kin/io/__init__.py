"""Files in -> :class:`~ankle_kin.trial.Trial`; the writers are the only code that writes files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import TrialReadError
from ..trial import Trial

C3D_SUFFIXES = {".c3d"}
TEXT_SUFFIXES = {".csv", ".tsv", ".txt", ".xls", ".trc"}


def read_trial(path: str | Path, **options) -> Trial:
    """Read a trial file (see :func:`_read_trial` for the options); any failure caused by the file's content
    becomes a :class:`TrialReadError` naming the file."""
    import struct

    try:
        trial = _read_trial(path, **options)
    except TrialReadError:
        raise
    except (ValueError, IndexError, KeyError, OverflowError, UnicodeDecodeError, MemoryError, struct.error) as err:
        detail = " ".join(str(err).split())[:120] or type(err).__name__
        raise TrialReadError(f"{path}: corrupt or unreadable trial file ({detail}); re-export the trial") from err
    import math

    frames = trial.frames
    if len(frames) > 1 and not (np.diff(frames) > 0).all():
        row = int(np.flatnonzero(np.diff(frames) <= 0)[0]) + 1
        raise TrialReadError(f"{path}: frame numbers do not increase (frame {frames[row]} follows {frames[row - 1]} at "
                             f"data row {row + 1}): shuffled or repeated rows; export the trial again in frame order")
    if not (math.isfinite(trial.rate_hz) and trial.rate_hz > 0):
        raise TrialReadError(f"{path}: the file's rate is {trial.rate_hz!r} Hz, not a positive finite number; fix the "
                             "export or give the session's rate_hz")
    return trial


def _read_trial(path: str | Path, *, units: str | None = None, rate_hz: float | None = None,
                keep: set[str] | None = None, marker_names: list[str] | None = None,
                zeros_are_missing: bool = False) -> Trial:
    """Read a C3D file, an NDI text export (First Principles or the older ASCII) or an NDI binary file.

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Unit of a text export that has no ``Units:`` line (or of a C3D file with empty POINT:UNITS).
    rate_hz : float, optional
        Rate for a file that does not state its own.
    keep : set of str, optional
        The markers that will be used: a text export loads only those (when all are present).
    marker_names : list of str, optional
        Names of an NDI binary (or old ASCII) file's items, in order.
    zeros_are_missing : bool
        C3D: treat exact (0, 0, 0) samples as missing.

    Raises
    ------
    TrialReadError
        Missing, unreadable or unrecognised file.
    """
    path = Path(path)
    if not path.exists():
        raise TrialReadError(f"{path}: trial file not found; check the path (relative paths start at the session file's folder)")
    if path.is_dir():
        raise TrialReadError(f"{path}: is a directory, not a trial file; name a .c3d or NDI text file")
    if not path.is_file():
        raise TrialReadError(f"{path}: is not a regular file (a pipe, socket or device); name a .c3d or NDI text file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(512)
    except OSError as err:
        raise TrialReadError(f"{path}: cannot be read ({err.strerror or type(err).__name__}); check its permissions") from err
    if not head:
        raise TrialReadError(f"{path}: the file is empty; export the trial again")
    suffix = path.suffix.lower()
    if suffix in C3D_SUFFIXES or (len(head) >= 2 and head[1] == 0x50 and suffix not in TEXT_SUFFIXES):
        from .c3d import read_c3d

        return _tagged(read_c3d(path, units=units, rate_hz=rate_hz, zeros_are_missing=zeros_are_missing), "c3d")
    from .ndi_binary import is_old_ndi_ascii, looks_like_ndi_binary
    from .nexus import is_nexus_csv
    from .trc import is_trc

    if head[:2] in (b"\xff\xfe", b"\xfe\xff"):  # UTF-16 text: look at its first characters as text
        head = head.decode("utf-16", errors="replace").encode("utf-8")
    if suffix == ".trc" or is_trc(head):
        from .trc import read_trc

        return _tagged(read_trc(path, units=units, rate_hz=rate_hz), "trc")
    if is_nexus_csv(head):
        from .nexus import read_nexus_csv

        return _tagged(read_nexus_csv(path, units=units, rate_hz=rate_hz), "vicon-nexus-csv")

    if looks_like_ndi_binary(path, head):
        from .ndi_binary import read_ndi_binary

        return _tagged(read_ndi_binary(path, marker_names=marker_names, rate_hz=rate_hz), "ndi-binary")
    if suffix in TEXT_SUFFIXES or head[:1].isalpha():
        text_head = head.decode("latin-1")
        if is_old_ndi_ascii(text_head) or (b"::START" in _more(path)):
            from .ndi_binary import read_old_ndi_ascii

            return _tagged(read_old_ndi_ascii(path, marker_names=marker_names, units=units, rate_hz=rate_hz),
                           "ndi-ascii")
        from .ndi_text import read_ndi_text

        return _tagged(read_ndi_text(path, units=units, rate_hz=rate_hz, keep=keep), "ndi-text")
    raise TrialReadError(
        f"{path}: not a C3D file or an NDI export (unknown type {suffix or 'without suffix'}); "
        "export the trial as .c3d, First Principles .csv/.tsv or NDI .n3d"
    )


def _tagged(trial: Trial, fmt: str) -> Trial:
    trial.format = fmt
    return trial


def _more(path: Path, n: int = 8192) -> bytes:
    with open(path, "rb") as fh:
        return fh.read(n)
