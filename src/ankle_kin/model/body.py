"""A rigid body: its marker labels and reference geometry, and its pose in any trial."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping

import numpy as np

from ..errors import DegenerateGeometryError
from ..geometry.frames import GEOMETRY_MAX_FRAMES, EvenSample, finite_rows, fit_eq1, fit_rigid, reference_geometry
from ..geometry.rotations import rotation_jump
from ..trial import Trial
from .defaults import DEFAULTS
from .pose import Pose

if TYPE_CHECKING:
    import numpy.typing as npt


@dataclass
class RigidBody:
    """A cluster of 3 or more markers that move together.

    Attributes
    ----------
    name : str
    markers : list of str, length M
        Labels; the first three (p, q, r) define the body's eq. 1 frame.
    geometry_mm : ndarray, shape (M, 3)
        The markers in the body's own eq. 1 frame (see :func:`~ankle_kin.geometry.frames.reference_geometry`).
    sources : list of str
        Where the geometry was measured (trial files or a ``.rig`` file), for the record.

    Examples
    --------
    >>> probe = ak.model.RigidBody.from_points("probe", ["PR1", "PR2", "PR3"], [[0, 0, 0], [60, 0, 0], [20, 0, -40]])
    >>> probe.geometry_mm.round(9).tolist()               # its eq. 1 frame: p at 0, q on x, y normal to pqr
    [[0.0, 0.0, 0.0], [60.0, 0.0, 0.0], [20.0, 0.0, -40.0]]
    >>> static = ak.read_trial("sample_data/static.c3d")
    >>> shank = ak.model.RigidBody.from_trials("shank", ["SH1", "SH2", "SH3", "SH4"], [static])
    """

    name: str
    markers: list[str]
    geometry_mm: np.ndarray
    sources: list[str] = field(default_factory=list)

    def __repr__(self) -> str:
        return f"RigidBody({self.name!r}, markers {self.markers}, from {', '.join(self.sources) or 'values'})"

    @classmethod
    def from_trials(cls, name: str, markers: list[str], trials: list[Trial]) -> "RigidBody":
        """Measure the geometry in the frames of ``trials`` that show the whole cluster (at most
        ``GEOMETRY_MAX_FRAMES`` evenly spaced frames per trial).

        Raises
        ------
        DegenerateGeometryError, MarkerNotFoundError
        """
        return cls.from_chunks(name, markers, [[t] for t in trials], [str(t.source) for t in trials])

    @classmethod
    def from_chunks(cls, name: str, markers: list[str], trials, sources: list[str]) -> "RigidBody":
        """:meth:`from_trials` for trials that arrive as consecutive chunks (each of ``trials`` an iterable of
        :class:`~ankle_kin.trial.Trial` pieces): the same geometry, in the memory of one chunk."""
        parts = []
        for chunks in trials:
            sample = EvenSample(GEOMETRY_MAX_FRAMES)
            for chunk in chunks:
                columns = [chunk.marker_index(m) for m in markers]
                sample.add(finite_rows(chunk.xyz, columns), chunk.xyz, columns)
            if sample.seen:
                parts.append(sample.rows)
        xyz = np.concatenate(parts, axis=0) if parts else np.zeros((0, len(markers), 3))
        return cls(name, list(markers), reference_geometry(xyz, name, ", ".join(sources)), list(sources))

    @classmethod
    def from_points(cls, name: str, markers: list[str], p_mm: np.ndarray, source: str = "") -> "RigidBody":
        """The geometry from known marker coordinates (M, 3) in any frame of the body (e.g. a ``.rig`` file),
        re-expressed in the body's eq. 1 frame."""
        p_mm = np.asarray(p_mm, dtype=float)
        return cls(name, list(markers), reference_geometry(p_mm[None], name, source), [source] if source else [])

    def point_from_definition(self, markers_D: Mapping[str, npt.ArrayLike],
                              p_D=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, float]:
        """A point given in another frame D of the body (e.g. a probe's tip, the origin of a tool definition),
        with some of the body's markers given in D: the point in the body's eq. 1 frame, and the RMS residual of
        the least-squares fit of those markers onto the body's geometry (mm).

        Parameters
        ----------
        markers_D : dict of str to array_like, shape (3,)
            Marker label -> its coordinates in D, mm; 3 or more of the body's markers.
        p_D : array_like, shape (3,)
            The point in D (default: D's origin).

        Raises
        ------
        DegenerateGeometryError
            The given markers are collinear.
        """
        labels = list(markers_D)
        D = np.array([markers_D[m] for m in labels], dtype=float)
        observed = self.geometry_mm[[self.markers.index(m) for m in labels]]
        R, t, rms, _, degenerate = fit_rigid(D, observed[None])  # R_E_D, t_E_D: D onto the eq. 1 frame E
        if degenerate[0] or not np.isfinite(R).all():
            raise DegenerateGeometryError(f"the markers given for {self.name!r} ({', '.join(labels)}) are collinear; "
                                          "give 3 or more that span a plane")
        return R[0] @ np.asarray(p_D, dtype=float) + t[0], float(rms[0])

    def columns(self, trial: Trial) -> list[int]:
        """The trial's columns of this body's markers, in the body's order."""
        return [trial.marker_index(m) for m in self.markers]

    def fit(self, xyz_G: np.ndarray, method: str = DEFAULTS.fit, frames: np.ndarray | None = None,
            before: tuple[np.ndarray, np.ndarray] | None = None,
            after: tuple[np.ndarray, np.ndarray] | None = None) -> Pose:
        """Pose from the markers' positions ``xyz_G`` (F, M, 3) in the body's marker order.

        ``method``: ``svd`` (least squares on the visible markers) or ``eq1`` (the paper's frame from the
        first three markers). ``frames`` (F,): the rows' frame numbers, for the jump check (default:
        consecutive); ``before``, ``after``: (frame numbers (k,), markers (k, M, 3)) of the k rows (up to two:
        the jump check looks two frames away) just before and after these in the trial (a chunk's neighbours),
        so that the first and last rows are judged too.
        """
        fit = fit_eq1 if method == "eq1" else fit_rigid
        F = len(xyz_G)
        if frames is None:
            frames = np.arange(F)
        parts_x, parts_f = [xyz_G], [np.asarray(frames, dtype=np.int64)]
        if before is not None:
            parts_x.insert(0, np.asarray(before[1], float))
            parts_f.insert(0, np.asarray(before[0], np.int64))
        if after is not None:
            parts_x.append(np.asarray(after[1], float))
            parts_f.append(np.asarray(after[0], np.int64))
        lo = 0 if before is None else len(parts_f[0])
        rows = slice(lo, lo + F)
        xyz_all = np.concatenate(parts_x) if len(parts_x) > 1 else xyz_G
        R, t, rms, n, degenerate = fit(self.geometry_mm, xyz_all)
        jump = np.degrees(rotation_jump(R, np.concatenate(parts_f)))
        return Pose(R[rows], t[rows], rms[rows], n[rows], degenerate[rows], xyz_G.shape[1],
                    self.distance_error(xyz_G), jump[rows])

    def distance_error(self, xyz_G: np.ndarray) -> np.ndarray:
        """The largest |observed - reference| inter-marker distance per frame over the visible pairs, mm
        (F,); NaN where fewer than two markers are visible."""
        g = self.geometry_mm
        err = np.full(len(xyz_G), np.nan)
        X = np.ascontiguousarray(np.asarray(xyz_G, dtype=float).transpose(1, 2, 0))  # (M, 3, F): contiguous rows
        for i in range(len(g)):  # a loop over marker pairs, not frames
            for j in range(i + 1, len(g)):
                d = [X[i, k] - X[j, k] for k in range(3)]
                err = np.fmax(err, np.abs(np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
                                          - float(np.linalg.norm(g[i] - g[j]))))
        return err

    def pose(self, trial: Trial, method: str = DEFAULTS.fit) -> Pose:
        """Pose in every frame of ``trial``."""
        return self.fit(trial.markers(self.markers), method, trial.frames)
