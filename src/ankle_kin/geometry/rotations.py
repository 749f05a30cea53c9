"""Rotation matrices, axis-angle and roll-pitch-yaw (the paper's eqs. 11 and 12).

All functions are vectorized over leading axes: a single matrix has shape (3, 3), a trial (F, 3, 3).
NaN in gives NaN out, frame by frame.
"""

from __future__ import annotations

import numpy as np

# Below this |cos(beta)| the RPY decomposition is in gimbal lock: alpha and gamma are no longer
# separable and gamma is set to 0 (theta and the matrix stay exact).
GIMBAL_EPS = 1e-9


def rot_x(a: float | np.ndarray) -> np.ndarray:
    """Rotation about x by ``a`` radians, shape (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(b: float | np.ndarray) -> np.ndarray:
    """Rotation about y by ``b`` radians, shape (..., 3, 3)."""
    b = np.asarray(b, dtype=float)
    c, s = np.cos(b), np.sin(b)
    o, z = np.ones_like(b), np.zeros_like(b)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(g: float | np.ndarray) -> np.ndarray:
    """Rotation about z by ``g`` radians, shape (..., 3, 3)."""
    g = np.asarray(g, dtype=float)
    c, s = np.cos(g), np.sin(g)
    o, z = np.ones_like(g), np.zeros_like(g)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def rpy2mat(alpha: float | np.ndarray, beta: float | np.ndarray, gamma: float | np.ndarray) -> np.ndarray:
    """Eq. 12: ``R = Rz(gamma) @ Ry(beta) @ Rx(alpha)``, rotations about the *fixed* x, y, z axes.

    Parameters
    ----------
    alpha, beta, gamma : array_like, shape (...)
        Roll about x, pitch about y, yaw about z, radians.

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
    """
    return rot_z(gamma) @ rot_y(beta) @ rot_x(alpha)


def mat2rpy(R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`rpy2mat` (eq. 12 solved with atan2 instead of the paper's tan^-1).

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)

    Returns
    -------
    alpha, beta, gamma : ndarray, shape (...)
        alpha, gamma in (-pi, pi], beta in [-pi/2, pi/2]. In gimbal lock (|cos beta| < 1e-9)
        gamma is set to 0 and alpha carries the whole remaining rotation, so that
        ``rpy2mat(*mat2rpy(R)) == R`` still holds.

    Notes
    -----
    The paper's forms, with q = R:
    gamma = atan(q10 / q00); beta = atan(-q20 / (q00 cos g + q10 sin g));
    alpha = atan((q02 sin g - q12 cos g) / (q11 cos g - q01 sin g)). Written with atan2 they hold
    over the full range; the denominator of beta is cos(beta) >= 0.
    """
    R = np.asarray(R, dtype=float)
    r00, r10, r20 = R[..., 0, 0], R[..., 1, 0], R[..., 2, 0]
    cos_beta = np.hypot(r00, r10)
    with np.errstate(invalid="ignore"):
        locked = cos_beta < GIMBAL_EPS
    gamma = np.where(locked, 0.0, np.arctan2(r10, r00))
    cg, sg = np.cos(gamma), np.sin(gamma)
    beta = np.arctan2(-r20, r00 * cg + r10 * sg)
    alpha = np.arctan2(R[..., 0, 2] * sg - R[..., 1, 2] * cg, R[..., 1, 1] * cg - R[..., 0, 1] * sg)
    return alpha, beta, gamma


def mat2quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) with w >= 0 of rotation matrices (Shepperd's method), shape (..., 4).

    Each frame uses the largest of (trace, r00, r11, r22) as the pivot, so no branch divides by a small
    number, near 0 or 180 degrees alike.
    """
    R = np.asarray(R, dtype=float)
    lead = R.shape[:-2]
    q = _quat_T(np.moveaxis(R.reshape(-1, 3, 3), 0, -1))
    return np.stack(q, axis=-1).reshape(*lead, 4)


def _quat_T(R_T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`mat2quat` on frames-last rotations ``R_T`` (3, 3, n): the components (w, x, y, z), each (n,).

    Only the pivot's square root and quotients are taken per frame, each component chosen by pivot; the
    arithmetic of every value is the same as when all four candidates are formed and one is picked.
    """
    r = [[R_T[i, j] for j in range(3)] for i in range(3)]
    r00, r11, r22 = r[0][0], r[1][1], r[2][2]
    tr = r00 + r11 + r22
    d21, d02, d10 = r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]
    s01, s02, s12 = r[0][1] + r[1][0], r[0][2] + r[2][0], r[1][2] + r[2][1]
    # the first largest of (tr, r00, r11, r22), as argmax picks it (a frame with a NaN is NaN throughout)
    p1 = r00 > tr
    top = np.where(p1, r00, tr)
    p2 = r11 > top
    p3 = r22 > np.where(p2, r11, top)
    # one pivot for every frame (the usual case: a body turns little within a chunk): no choosing
    uniform = (0 if not (p1.any() or p2.any() or p3.any()) else 3 if p3.all() else
               2 if p2.all() and not p3.any() else 1 if p1.all() and not (p2.any() or p3.any()) else None)
    if uniform is None:
        v = np.where(p3, r22 - r00 - r11, np.where(p2, r11 - r00 - r22, np.where(p1, r00 - r11 - r22, tr)))
    else:
        v = (tr, r00 - r11 - r22, r11 - r00 - r22, r22 - r00 - r11)[uniform]
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.sqrt(np.maximum(1.0 + v, 0.0)) * 0.5
        den = 4 * k
        d21, d02, d10, s01, s02, s12 = (c / den for c in (d21, d02, d10, s01, s02, s12))

    def part(*on_pivot):  # the component from the pivot's candidate
        if uniform is not None:
            return on_pivot[uniform]
        return np.where(p3, on_pivot[3], np.where(p2, on_pivot[2], np.where(p1, on_pivot[1], on_pivot[0])))

    q = (part(k, d21, d02, d10), part(d21, k, s01, s02), part(d02, s01, k, s12), part(d10, s02, s12, k))
    norm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    unit = [c / norm for c in q]
    flip = unit[0] < 0
    return tuple(np.where(flip, -c, c) for c in unit)


def mat2axangle(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Helical (screw) axis and angle of rotation matrices, robust over the whole range 0 to pi.

    The paper's ``theta = acos((tr - 1) / 2)`` loses half the digits near 0 and pi, and its
    sqrt-and-sign axis formulas divide by ``1 - cos theta`` and by components that can vanish.
    Here both come from the quaternion (Shepperd's method): ``theta = 2 atan2(|v|, w)``, axis ``v / |v|``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit axis; ``[nan, nan, nan]`` where theta is 0 (the axis is undefined).
    theta : ndarray, shape (...)
        Angle in [0, pi].
    """
    q = mat2quat(R)
    v = q[..., 1:]
    norm = np.linalg.norm(v, axis=-1)
    theta = 2.0 * np.arctan2(norm, q[..., 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = v / norm[..., None]
    axis = np.where((norm == 0)[..., None], np.nan, axis)
    return axis, theta


def axangle2mat(axis: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Eq. 11: the rotation by ``theta`` about the unit ``axis`` (Rodrigues' formula).

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Unit vectors. Where theta is 0 the axis may be NaN; the identity is returned.
    theta : array_like, shape (...)

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
    """
    m = np.asarray(axis, dtype=float)
    theta = np.asarray(theta, dtype=float)
    m = np.where((theta == 0)[..., None], 0.0, m)
    c, s = np.cos(theta)[..., None, None], np.sin(theta)[..., None, None]
    outer = m[..., :, None] * m[..., None, :]
    mx, my, mz = m[..., 0], m[..., 1], m[..., 2]
    zero = np.zeros_like(mx)
    skew = np.stack(
        [np.stack([zero, -mz, my], -1), np.stack([mz, zero, -mx], -1), np.stack([-my, mx, zero], -1)], -2
    )
    return outer * (1.0 - c) + np.eye(3) * c + skew * s


def mean_rotation(R: np.ndarray) -> np.ndarray:
    """Chordal L2 mean of rotations: the rotation nearest (Frobenius) to their arithmetic mean.

    The same minimiser as the quaternion eigenvector method (Markley et al. 2007; scipy's
    ``Rotation.mean``). A plain mean of matrices is not a rotation; this is the rotation closest to it.
    Frames holding NaN are ignored.

    Parameters
    ----------
    R : array_like, shape (N, 3, 3)

    Returns
    -------
    R_mean : ndarray, shape (3, 3), NaN when no frame is finite.
    """
    R = np.asarray(R, dtype=float)
    ok = np.isfinite(R).all(axis=(1, 2))
    if not ok.any():
        return np.full((3, 3), np.nan)
    return polar_rotation(R[ok].mean(axis=0))


def polar_rotation(M: np.ndarray) -> np.ndarray:
    """The rotation nearest to each (..., 3, 3) matrix (SVD, with the determinant constraint)."""
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=float))
    d = np.sign(np.linalg.det(U @ Vt))
    U = U.copy()
    U[..., :, 2] *= np.where(d == 0, 1.0, d)[..., None]
    return U @ Vt


def is_rotation(R: np.ndarray, atol: float = 1e-9) -> np.ndarray:
    """True where ``R`` is orthonormal with determinant +1, shape (...)."""
    R = np.asarray(R, dtype=float)
    eye = np.swapaxes(R, -1, -2) @ R
    return (np.abs(eye - np.eye(3)).max(axis=(-1, -2)) < atol) & (np.abs(np.linalg.det(R) - 1.0) < atol)


def rotation_jump(R: np.ndarray, frames: np.ndarray | None = None) -> np.ndarray:
    """How far each frame's rotation jumps away from both its neighbours: the smallest of its angle to the
    frame before, to the frame after, and to the rotation midway between them (the geodesic midpoint).

    A frame that moves steadily with its neighbours, however fast, is near the midpoint (second order in the
    step); a frame that turns away and back (a one-frame glitch) is far from all three. Judged only where both
    neighbours exist and are equally far in frame numbers; NaN elsewhere (the first and last rows, a missing
    neighbour, a step in ``frames``). Two neighbouring frames that jump away together (a marker swap held for
    two frames, each near the other: their angle at most half the pair's jump) get, where larger, the pair's
    jump: the smallest angle of either to the frames just outside the pair and to the rotations a third and two
    thirds of the way between those.

    Parameters
    ----------
    R : array_like, shape (F, 3, 3)
        ``R_G_body`` per frame (NaN where there is no pose).
    frames : array_like of int, shape (F,), optional
        Frame numbers (default: consecutive).

    Returns
    -------
    ndarray, shape (F,)
        Radians, in [0, pi].
    """
    R = np.asarray(R, dtype=float)
    out = np.full(len(R), np.nan)
    if len(R) < 3:
        return out
    q = _quat_T(np.ascontiguousarray(R.transpose(1, 2, 0)))  # frames last: every step on contiguous rows
    before, here, after = [c[:-2] for c in q], [c[1:-1] for c in q], [c[2:] for c in q]

    def dot(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]

    def angle(a, b):  # 4 atan2(|a - b|, |a + b|), b or -b whichever is nearer a: exact near 0 too
        sign = np.where(dot(a, b) < 0, -1.0, 1.0)
        sb = [sign * c for c in b]
        d, s = [u - v for u, v in zip(a, sb)], [u + v for u, v in zip(a, sb)]
        return 4.0 * np.arctan2(np.sqrt(dot(d, d)), np.sqrt(dot(s, s)))

    sign = np.where(dot(before, after) < 0, -1.0, 1.0)  # q and -q are one rotation
    mid = [u + sign * v for u, v in zip(before, after)]
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.sqrt(dot(mid, mid))
        mid = [c / n for c in mid]
    turn = angle([c[:-1] for c in q], [c[1:] for c in q])  # frame to frame: before-here and here-after alike
    jump = np.minimum(np.minimum(turn[:-1], turn[1:]), angle(mid, here))
    step = None if frames is None else np.diff(np.asarray(frames, dtype=np.int64))
    if step is not None:
        jump = np.where(step[:-1] == step[1:], jump, np.nan)
    out[1:-1] = jump
    if len(R) >= 4:  # two frames that jump away together (a swap held for two frames): each is near the other
        # The pair's jump is at most the turns a -> x and y -> b, so "angle(x, y) <= pair / 2" needs
        # turn[x -> y] <= min(turn[a -> x], turn[y -> b]) / 2: only those rows are computed (the others are NaN).
        with np.errstate(invalid="ignore"):
            maybe = np.flatnonzero(turn[1:-1] <= np.minimum(turn[:-2], turn[2:]) / 2)
        pair = np.full(len(R) - 3, np.nan)
        if len(maybe):
            q4 = np.stack(q, axis=-1)  # (F, 4)
            a, x, y, b = (q4[maybe + k] for k in range(4))

            def angle4(u: np.ndarray, v: np.ndarray) -> np.ndarray:  # angle() on (n, 4) rows
                return angle(list(u.T), list(v.T))

            p = np.minimum.reduce([angle4(x, a), angle4(x, b), angle4(x, _slerp(a, b, 1 / 3)),
                                   angle4(y, a), angle4(y, b), angle4(y, _slerp(a, b, 2 / 3))])
            pair[maybe] = np.where(angle4(x, y) <= p / 2, p, np.nan)  # (else a frame apart: the rule above)
        if step is not None:
            pair = np.where((step[:-2] == step[1:-1]) & (step[1:-1] == step[2:]), pair, np.nan)
        out[1:-2] = np.fmax(out[1:-2], pair)
        out[2:-1] = np.fmax(out[2:-1], pair)
    return out


def _slerp(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """Unit quaternions (N, 4) a fraction ``t`` of the way from ``a`` to ``b`` along the shorter arc."""
    b = np.where((a * b).sum(axis=-1, keepdims=True) < 0, -b, b)
    theta = np.arccos(np.clip((a * b).sum(axis=-1, keepdims=True), -1.0, 1.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.sin(theta)
        far = (np.sin((1 - t) * theta) * a + np.sin(t * theta) * b) / s
        near = (1 - t) * a + t * b
        near = near / np.linalg.norm(near, axis=-1, keepdims=True)
    return np.where(s > 1e-9, far, near)
