"""Body frames from markers: the paper's 3-marker frame (eq. 1) and a least-squares rigid fit.

Shapes: ``xyz_G`` (F, M, 3) marker positions in the lab G per frame; ``p_body`` (M, 3) the body's
reference geometry (its markers in the body frame). A frame with too few visible markers, or
visible markers that do not span a plane, gives NaN, never an exception.
"""

from __future__ import annotations

import numpy as np

from ..errors import DegenerateGeometryError
from ._kernels import CHUNK, PlanarBody
from ._qcp import rotation_from_correlation

# Relative size below which two vectors are "parallel" / a point set is "collinear".
COLLINEAR_RTOL = 1e-6


def finite_rows(x: np.ndarray, columns: list[int] | None = None) -> np.ndarray:
    """``np.isfinite(x).all()`` over all but the first axis: True for each row (frame) of ``x`` (F, ...) whose
    values are all finite, shape (F,); ``columns``: only these indices of axis 1 (``x[:, columns]``, not
    gathered). Value by value for a few values a row (a reduction over short trailing axes is ten times
    slower than that)."""
    x = np.asarray(x)
    if columns is not None:
        x_cols = [x[:, c] for c in columns]
    else:
        x_cols = [x[:, c] for c in range(x.shape[1])] if x.ndim > 1 else [x]
    per_column = int(np.prod(x.shape[2:]))
    if len(x_cols) * per_column > 32:
        return np.isfinite(x if columns is None else x[:, columns]).all(axis=tuple(range(1, x.ndim)))
    ok = np.ones(len(x), dtype=bool)
    for col in x_cols:
        for index in np.ndindex(col.shape[1:]):
            ok &= np.isfinite(col[(slice(None),) + index])
    return ok


def frame_from_three_points(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 1: origin at p, i along pq, j normal to the plane pqr, k = i x j.

    Parameters
    ----------
    p, q, r : array_like, shape (..., 3)
        Three marker positions in G.

    Returns
    -------
    R_G_body : ndarray, shape (..., 3, 3)
        Columns i, j, k. NaN where the points are coincident or collinear (or missing).
    t_G_body : ndarray, shape (..., 3)
        The origin, p.
    """
    p, q, r = (np.asarray(v, dtype=float) for v in (p, q, r))
    pq = q - p
    n = np.cross(pq, r - p)
    len_pq = np.linalg.norm(pq, axis=-1)
    len_n = np.linalg.norm(n, axis=-1)
    scale = np.maximum(len_pq * np.linalg.norm(r - p, axis=-1), np.finfo(float).tiny)
    with np.errstate(invalid="ignore", divide="ignore"):
        bad = ~(len_n > COLLINEAR_RTOL * scale)
        i = pq / len_pq[..., None]
        j = n / len_n[..., None]
    k = np.cross(i, j)
    R = np.stack([i, j, k], axis=-1)
    R = np.where(bad[..., None, None], np.nan, R)
    return R, p


def thinning_stride(n: int, at_most: int) -> int:
    """The smallest power of two ``s`` with ``ceil(n / s) <= at_most``: keeping every s-th of n rows keeps at
    most ``at_most``, evenly spaced (a power of two, so that a stream can thin as it goes: :class:`EvenSample`)."""
    s = 1
    while -(-n // s) > at_most:
        s *= 2
    return s


def evenly_spaced(mask: np.ndarray, at_most: int) -> np.ndarray:
    """Indices of the True frames of ``mask`` (F,), thinned to at most ``at_most`` evenly spaced ones: every
    :func:`thinning_stride`-th."""
    rows = np.flatnonzero(mask)
    return rows[:: thinning_stride(len(rows), at_most)]


class EvenSample:
    """:func:`evenly_spaced` over a trial that arrives in chunks, in bounded memory: :meth:`add` each chunk's
    mask and rows; :attr:`rows` are then exactly ``rows[evenly_spaced(mask, at_most)]`` of the whole trial."""

    def __init__(self, at_most: int):
        self.at_most, self.stride, self.seen = at_most, 1, 0
        self._kept: list[np.ndarray] = []  # rows whose index among the True rows is a multiple of stride
        self._count = 0

    def add(self, mask: np.ndarray, rows: np.ndarray, columns: list[int] | None = None) -> None:
        """``mask`` (n,) bool, ``rows`` (n, ...): the next chunk; ``columns``: keep ``rows[:, columns]`` (only
        the kept rows are copied)."""
        picked = np.flatnonzero(mask)
        index = self.seen + np.arange(len(picked))
        self.seen += len(picked)
        kept = picked[index % self.stride == 0]
        part = rows[kept] if columns is None else rows[np.ix_(kept, columns)]
        self._kept.append(part)
        self._count += len(part)
        new = thinning_stride(self.seen, self.at_most)
        if new != self.stride:  # thin what is kept: every (new / stride)-th of it
            kept = np.concatenate(self._kept)
            kept = kept[:: new // self.stride]
            self._kept, self._count, self.stride = [kept], len(kept), new

    @property
    def rows(self) -> np.ndarray:
        return np.concatenate(self._kept)


def _rms_residual(R, t, p_body, xyz_G, seen, n_visible) -> np.ndarray:
    """RMS distance (F,) between the body's markers placed by (R, t) and the visible observed ones."""
    resid = np.einsum("fij,mj->fmi", R, p_body) + t[:, None, :] - xyz_G
    sq = np.where(seen, (resid**2).sum(axis=-1), 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt(sq.sum(axis=1) / n_visible)


def fit_rigid_svd(p_body: np.ndarray, xyz_G: np.ndarray, min_markers: int = 3):
    """Least-squares rigid transform of a body's reference geometry onto each frame (Kabsch, SVD).

    The straightforward reference for :func:`fit_rigid`, which gives the same answer much faster.

    Minimizes ``sum_m |R_G_body @ p_body[m] + t_G_body - xyz_G[f, m]|^2`` over the markers visible
    in frame f. Frames with fewer than ``min_markers`` visible markers, or whose visible markers are
    collinear, give NaN.

    Parameters
    ----------
    p_body : array_like, shape (M, 3)
        Reference geometry in the body frame.
    xyz_G : array_like, shape (F, M, 3)
        Observed positions in G; NaN where missing.

    Returns
    -------
    R_G_body : ndarray, shape (F, 3, 3)
    t_G_body : ndarray, shape (F, 3)
    rms_mm : ndarray, shape (F,)
        RMS distance between the fitted and observed visible markers.
    n_visible : ndarray of int, shape (F,)
    degenerate : ndarray of bool, shape (F,)
        True where enough markers were visible but they were collinear.
    """
    p_body = np.asarray(p_body, dtype=float)
    xyz_G = np.asarray(xyz_G, dtype=float)
    F = xyz_G.shape[0]
    seen = np.isfinite(xyz_G).all(axis=-1)  # (F, M)
    n_visible = seen.sum(axis=1)
    w = seen.astype(float)
    x = np.where(seen[..., None], xyz_G, 0.0)
    n_safe = np.maximum(n_visible, 1)[:, None]
    c_G = (w[..., None] * x).sum(axis=1) / n_safe  # (F, 3)
    c_B = (w @ p_body) / n_safe  # (F, 3)
    d_B = (p_body[None, :, :] - c_B[:, None, :]) * w[..., None]
    d_G = (x - c_G[:, None, :]) * w[..., None]
    H = np.einsum("fmi,fmj->fij", d_B, d_G)  # sum over markers of p_B p_G^T
    U, S, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.transpose(0, 2, 1) @ U.transpose(0, 2, 1)))
    D = np.ones((F, 3))
    D[:, 2] = np.where(d == 0, 1.0, d)
    R = Vt.transpose(0, 2, 1) @ (D[:, :, None] * U.transpose(0, 2, 1))
    t = c_G - np.einsum("fij,fj->fi", R, c_B)
    degenerate = (n_visible >= min_markers) & ~(S[:, 1] > COLLINEAR_RTOL * np.maximum(S[:, 0], 1e-300))
    bad = (n_visible < min_markers) | degenerate
    R[bad] = np.nan
    t[bad] = np.nan
    rms = _rms_residual(R, t, p_body, xyz_G, seen, n_visible)
    rms[bad] = np.nan
    return R, t, rms, n_visible, degenerate


def fit_rigid(p_body: np.ndarray, xyz_G: np.ndarray, min_markers: int = 3):
    """Least-squares rigid transform of a body's reference geometry onto each frame.

    The same minimisation and returns as :func:`fit_rigid_svd` (Kabsch with the determinant constraint),
    solved in closed form: frames are grouped by which markers are visible (a loop over visibility
    patterns, not frames); exactly three visible markers use :class:`~._kernels.PlanarBody`, four or more
    the QCP eigenvalue method (:mod:`._qcp`). Collinear visible subsets are flagged degenerate.

    Parameters
    ----------
    p_body : array_like, shape (M, 3)
    xyz_G : array_like, shape (F, M, 3); NaN where missing

    Returns
    -------
    R_G_body (F, 3, 3), t_G_body (F, 3), rms_mm (F,), n_visible (F,), degenerate (F,)
    """
    p_body = np.asarray(p_body, dtype=float)
    xyz_G = np.asarray(xyz_G, dtype=float)
    F, M = xyz_G.shape[:2]
    seen = np.isfinite(xyz_G[..., 0]) & np.isfinite(xyz_G[..., 1]) & np.isfinite(xyz_G[..., 2])
    # the visible count and the pattern code marker by marker: a reduction over the short marker axis is
    # several times slower than M additions of whole columns (the same integers)
    n_visible = np.zeros(F, dtype=np.int_)
    code = np.zeros(F, dtype=np.int64)
    for m, weight in enumerate(1 << np.arange(M, dtype=np.int64)):
        n_visible += seen[:, m]
        code += weight * seen[:, m]
    # R is a frames-first view of a frames-last array: the kernels (and the net rotation after) work on the
    # frames-last form without transposing it back and forth
    R_T = np.full((3, 3, F), np.nan)
    R = R_T.transpose(2, 0, 1)
    t = np.full((F, 3), np.nan)
    rms = np.full(F, np.nan)
    degenerate = np.zeros(F, dtype=bool)
    counts = np.bincount(code, minlength=1 << M) if M <= 16 else None
    patterns = np.flatnonzero(counts) if counts is not None else np.unique(code)
    for pattern in patterns:
        cols = [m for m in range(M) if (pattern >> m) & 1]
        if len(cols) < min_markers:
            continue
        rows = np.flatnonzero(code == pattern) if counts is None or counts[pattern] != F else None
        sub = p_body[cols]
        centred = sub - sub.mean(axis=0)
        sv = np.linalg.svd(centred, compute_uv=False)
        if not sv[1] > COLLINEAR_RTOL * sv[0]:
            degenerate[slice(None) if rows is None else rows] = True
            continue
        others = None
        if rows is not None and len(cols) == M == 3:
            # a three-marker body's only pattern: every frame by slices, no gathering and scattering; the frames
            # missing a marker are fitted to a stand-in triangle (no NaN arithmetic) and cleared after
            others, rows = code != pattern, None
        planar = PlanarBody(sub) if len(cols) == 3 else None
        n_rows = F if rows is None else len(rows)
        # the planar fit is frame by frame: chunks of equal size (16386 frames: two of 8193, not 8192, 8192, 2)
        step = -(-n_rows // -(-n_rows // CHUNK)) if planar is not None and n_rows else CHUNK
        for start in range(0, n_rows, step):
            r: slice | np.ndarray
            if rows is None:  # every frame shows this pattern: slices, no gathering
                r = slice(start, min(start + step, F))
                X = xyz_G[r] if len(cols) == M else xyz_G[r][:, cols]
            else:
                r = rows[start : start + step]
                X = xyz_G[np.ix_(r, np.asarray(cols))]
            G = np.ascontiguousarray(X.transpose(1, 2, 0))  # (k, 3, n)
            if others is not None and others[r].any():  # twice the geometry: a fit, not exact (no recomputing)
                G[:, :, others[r]] = 2.0 * sub[:, :, None]
            if planar is not None:
                Rn, c_G, e = planar.fit(G)
                c_B = sub.mean(axis=0)
                for i in range(3):
                    for j in range(3):
                        R_T[i, j, r] = Rn[i][j]
                    t[r, i] = c_G[i] - (Rn[i][0] * c_B[0] + Rn[i][1] * c_B[1] + Rn[i][2] * c_B[2])
                rms[r] = e
                continue
            c_G = G.mean(axis=0).T  # (n, 3)
            dG = G - c_G.T[None]
            H = np.einsum("mi,mjn->nij", centred, dG)
            E0 = 0.5 * (float((centred**2).sum()) + (dG**2).sum(axis=(0, 1)))
            Rr = rotation_from_correlation(H, E0)
            pred = np.einsum("nij,mj->min", Rr, centred)
            e = np.sqrt(((pred - dG) ** 2).sum(axis=(0, 1)) / len(cols))
            R[r] = Rr
            t[r] = c_G - Rr @ sub.mean(axis=0)
            rms[r] = e
        if others is not None:
            R_T[:, :, others], t[others], rms[others] = np.nan, np.nan, np.nan
    bad = ~(np.isfinite(rms) & np.isfinite(R_T.sum(axis=(0, 1))))  # a NaN or inf anywhere in R shows in the sum
    if bad.any():
        R[bad], t[bad], rms[bad] = np.nan, np.nan, np.nan
    return R, t, rms, n_visible, degenerate


def fit_eq1(p_body: np.ndarray, xyz_G: np.ndarray):
    """The paper's exact construction (eq. 1) from the first three markers, same returns as
    :func:`fit_rigid`. Frames where any of the first three markers is missing give NaN."""
    xyz_G = np.asarray(xyz_G, dtype=float)
    R, t = frame_from_three_points(xyz_G[:, 0], xyz_G[:, 1], xyz_G[:, 2])
    seen = np.isfinite(xyz_G).all(axis=-1)
    n_visible = seen.sum(axis=1)
    first3 = seen[:, :3].all(axis=1)
    degenerate = first3 & ~np.isfinite(R).all(axis=(1, 2))
    rms = _rms_residual(R, t, np.asarray(p_body, float), xyz_G, seen, n_visible)
    rms[~first3] = np.nan
    return R, t, rms, n_visible, degenerate


GEOMETRY_MAX_FRAMES = 4000  # at most this many, and at least half of it when the trial has them (every 2^k-th)


def _into_body(R: np.ndarray, d_G: np.ndarray) -> np.ndarray:
    """``R^T d`` for each frame's points: R (F, 3, 3), d_G (F, M, 3) -> (F, M, 3). ``np.einsum("fji,fmj->fmi")``
    written out: the same sums in the same order, three times faster."""
    out = np.empty(d_G.shape)
    for i in range(3):
        out[:, :, i] = (R[:, 0, i, None] * d_G[:, :, 0] + R[:, 1, i, None] * d_G[:, :, 1]
                        + R[:, 2, i, None] * d_G[:, :, 2])
    return out


def reference_geometry(xyz_G: np.ndarray, name: str, source: str, iterations: int = 3,
                       max_frames: int = GEOMETRY_MAX_FRAMES) -> np.ndarray:
    """A body's marker coordinates in its own eq. 1 frame, averaged over the frames of a trial.

    Each frame where every marker is visible is taken into that frame's eq. 1 frame and the
    coordinates are averaged (not the lab positions: the body may move). A few Procrustes passes
    (fit each frame to the mean, re-average) then make the mean independent of which three markers
    came first, and the result is re-expressed in the eq. 1 frame of the mean geometry, so that a
    probe tip offset given in the paper's frame keeps its meaning. At most ``max_frames`` frames are
    used, evenly spaced over the trial.

    Parameters
    ----------
    xyz_G : array_like, shape (F, M, 3)
    name, source : str
        Body name and trial file, for error messages.

    Returns
    -------
    p_body : ndarray, shape (M, 3)

    Raises
    ------
    DegenerateGeometryError
        Fewer than 3 markers, no frame with every marker visible, or collinear markers.
    """
    xyz_G = np.asarray(xyz_G, dtype=float)
    M = xyz_G.shape[1]
    if M < 3:
        raise DegenerateGeometryError(
            f"rigid body {name!r} has {M} markers; a body needs 3 or more; list at least 3 labels for it"
        )
    full = finite_rows(xyz_G)
    if not full.any():
        raise DegenerateGeometryError(
            f"{source}: rigid body {name!r} has no frame with all {M} markers visible, so its reference "
            "geometry cannot be measured; use a trial where the whole cluster is seen"
        )
    X = xyz_G[evenly_spaced(full, max_frames)]  # a long trial: an even sample is as good, and much cheaper
    R, t = frame_from_three_points(X[:, 0], X[:, 1], X[:, 2])
    ok = finite_rows(R)
    if not ok.any():
        raise DegenerateGeometryError(
            f"{source}: the first three markers of rigid body {name!r} are collinear or coincident "
            "(degenerate frame); list three markers that span a triangle first"
        )
    X, R, t = X[ok], R[ok], t[ok]
    local = _into_body(R, X - t[:, None, :])  # R^T (x - t)
    p_body = local.mean(axis=0)
    for _ in range(iterations):
        R, t, _, _, _ = fit_rigid(p_body, X)
        local = _into_body(R, X - t[:, None, :])
        p_body = local.mean(axis=0)
    R0, t0 = frame_from_three_points(p_body[0], p_body[1], p_body[2])
    if not np.isfinite(R0).all():
        raise DegenerateGeometryError(
            f"{source}: the first three markers of rigid body {name!r} are collinear (degenerate frame); "
            "list three markers that span a triangle first"
        )
    p_body = (p_body - t0) @ R0
    sv = np.linalg.svd(p_body - p_body.mean(axis=0), compute_uv=False)
    if not sv[1] > COLLINEAR_RTOL * sv[0]:
        raise DegenerateGeometryError(
            f"{source}: the markers of rigid body {name!r} are collinear (degenerate frame); "
            "a body needs markers that span a plane"
        )
    return p_body


def geometric_median(points: np.ndarray, iterations: int = 200, tol: float = 1e-10) -> np.ndarray:
    """The point minimizing the sum of distances to ``points`` (Weiszfeld's algorithm).

    Robust to outliers like a median, and, unlike a per-coordinate median, unchanged in meaning when
    the points are rotated (so a digitized point does not depend on how a cluster's frame is chosen).

    Parameters
    ----------
    points : array_like, shape (N, 3), finite

    Returns
    -------
    ndarray, shape (3,)
    """
    x = np.asarray(points, dtype=float)
    y = x.mean(axis=0)
    for _ in range(iterations):
        d = np.linalg.norm(x - y, axis=1)
        d = np.maximum(d, 1e-12)
        w = 1.0 / d
        y_new = (w[:, None] * x).sum(axis=0) / w.sum()
        if np.linalg.norm(y_new - y) < tol:
            return y_new
        y = y_new
    return y
