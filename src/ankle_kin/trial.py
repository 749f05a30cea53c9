"""A trial: what every reader returns, whatever the file format.

Shape rule for the whole package: axis 0 is always frames, then markers, then xyz.
Coordinates are millimetres; a missing sample is NaN in all three coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import MarkerNotFoundError, close_matches

CHUNK_FRAMES = 16384  # frames per pass over a trial (reading, fitting, writing): bounds the memory of long trials


@dataclass
class Trial:
    """Marker trajectories of one recording.

    Attributes
    ----------
    labels : list of str, length M
        Marker labels as stored in the file (after dropping a ``Subject:`` prefix is *not* done here).
    xyz : ndarray, shape (F, M, 3)
        Marker positions in the lab frame G, millimetres; NaN where a marker is missing.
    frames : ndarray of int, shape (F,)
        The source's frame numbers (C3D: 1-based first frame + index; NDI text: the Frame column).
    rate_hz : float
        Sampling rate.
    source : Path
        The file the trial came from.
    units : str
        The unit the file stored (before conversion to mm), for the run record.
    """

    labels: list[str]
    xyz: np.ndarray
    frames: np.ndarray
    rate_hz: float
    source: Path
    units: str = "mm"
    notes: list[str] = field(default_factory=list)
    filled: np.ndarray | None = None  # (F, M) bool: samples filled by gap filling, None when none were
    format: str = ""  # the reader's name for the file's format (c3d, ndi-text, trc, ...)
    claimed_frames: int | None = None  # the frame count the file's header claims, where it has one

    @property
    def n_frames(self) -> int:
        return int(self.xyz.shape[0])

    @property
    def time_s(self) -> np.ndarray:
        """Time of each frame in seconds, 0 at the first frame, shape (F,)."""
        if self.n_frames == 0:
            return np.zeros(0)
        return self.time_since(self.frames[0])

    def time_since(self, first_frame: int) -> np.ndarray:
        """Time of each frame in seconds since source frame ``first_frame`` (a chunk's times within its trial)."""
        return (self.frames - first_frame) / float(self.rate_hz)

    def slice(self, start: int, stop: int) -> "Trial":
        """Rows ``start:stop`` as a trial (views, not copies)."""
        return Trial(self.labels, self.xyz[start:stop], self.frames[start:stop], self.rate_hz, self.source, self.units,
                     filled=None if self.filled is None else self.filled[start:stop], format=self.format,
                     claimed_frames=self.claimed_frames)

    def chunks(self, n: int = CHUNK_FRAMES):
        """The trial as consecutive pieces of ``n`` frames (views; one empty piece if the trial is empty), as
        :meth:`ankle_kin.io.stream.TrialStream.chunks` gives a trial being read."""
        for start in range(0, max(self.n_frames, 1), n):
            yield self.slice(start, start + n)

    def marker_index(self, name: str) -> int:
        """Column of marker ``name``; exact match first, then ignoring a ``Subject:`` prefix.

        Raises
        ------
        MarkerNotFoundError
            When the marker is absent (with close matches) or matches more than one column.
        """
        hits = [i for i, lab in enumerate(self.labels) if lab == name]
        if not hits:
            hits = [i for i, lab in enumerate(self.labels) if lab.split(":")[-1].strip() == name]
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise MarkerNotFoundError(
                f"{self.source}: marker {name!r} is ambiguous: {len(hits)} points carry that label; "
                "rename the duplicates in the file or pick a unique label"
            )
        hint = close_matches(name, self.labels + [lab.split(":")[-1] for lab in self.labels])
        shown = ", ".join(self.labels[:12]) + (" ..." if len(self.labels) > 12 else "")
        raise MarkerNotFoundError(
            f"{self.source}: marker {name!r} not found"
            + (f"; {hint}" if hint else "")
            + f" (the trial has: {shown or 'no markers'}); fix the label in the session file"
        )

    def markers(self, names: list[str]) -> np.ndarray:
        """Positions of the named markers, shape (F, len(names), 3)."""
        idx = [self.marker_index(n) for n in names]
        return self.xyz[:, idx, :]
