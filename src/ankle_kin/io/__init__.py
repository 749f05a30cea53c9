"""Files in -> :class:`~ankle_kin.trial.Trial`; the writers are the only code that writes files."""

from __future__ import annotations

from pathlib import Path

from ..errors import TrialReadError
from ..trial import Trial

C3D_SUFFIXES = {".c3d"}
TEXT_SUFFIXES = {".csv", ".tsv", ".txt", ".xls"}


def read_trial(path: str | Path, *, units: str | None = None, rate_hz: float | None = None,
               keep: set[str] | None = None) -> Trial:
    """Read a C3D file or an NDI text export into a :class:`Trial` (mm, NaN for missing).

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Unit of a text export that has no ``Units:`` line (or of a C3D file with empty POINT:UNITS).
    rate_hz : float, optional
        Rate for a file that does not state its own.
    keep : set of str, optional
        The markers that will be used: a text export loads only those (when all are present).

    Raises
    ------
    TrialReadError
        Missing, unreadable or unrecognised file.
    """
    path = Path(path)
    if not path.exists():
        raise TrialReadError(f"{path}: trial file not found; check the path (relative paths start at the session file's folder)")
    if not path.is_file():
        raise TrialReadError(f"{path}: is a directory, not a trial file; name a .c3d or NDI text file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(512)
    except OSError as err:
        raise TrialReadError(f"{path}: cannot be read ({err.strerror}); check its permissions") from err
    suffix = path.suffix.lower()
    if suffix in C3D_SUFFIXES or (len(head) >= 2 and head[1] == 0x50):
        from .c3d import read_c3d

        return read_c3d(path, units=units, rate_hz=rate_hz)
    if suffix in TEXT_SUFFIXES or head[:1].isalpha():
        from .ndi_text import read_ndi_text

        return read_ndi_text(path, units=units, rate_hz=rate_hz, keep=keep)
    raise TrialReadError(
        f"{path}: not a C3D file or an NDI text export (unknown type {suffix or 'without suffix'}); "
        "export the trial as .c3d or as First Principles .csv/.tsv"
    )
