"""Rotation matrices, axis-angle and roll-pitch-yaw (the paper's eqs. 11 and 12).

All functions are vectorized over leading axes: a single matrix has shape (3, 3), a trial (F, 3, 3).
NaN in gives NaN out, frame by frame.
"""

from __future__ import annotations

import numpy as np

# Below this |cos(beta)| the RPY decomposition is in gimbal lock: alpha and gamma are no longer
# separable and gamma is set to 0 (theta and the matrix stay exact).
GIMBAL_EPS = 1e-9


def rot_x(a: np.ndarray) -> np.ndarray:
    """Rotation about x by ``a`` radians, shape (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(b: np.ndarray) -> np.ndarray:
    """Rotation about y by ``b`` radians, shape (..., 3, 3)."""
    b = np.asarray(b, dtype=float)
    c, s = np.cos(b), np.sin(b)
    o, z = np.ones_like(b), np.zeros_like(b)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(g: np.ndarray) -> np.ndarray:
    """Rotation about z by ``g`` radians, shape (..., 3, 3)."""
    g = np.asarray(g, dtype=float)
    c, s = np.cos(g), np.sin(g)
    o, z = np.ones_like(g), np.zeros_like(g)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def rpy2mat(alpha: np.ndarray, beta: np.ndarray, gamma: np.ndarray) -> np.ndarray:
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


def mat2axangle(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Helical (screw) axis and angle of rotation matrices, robust over the whole range 0 to pi.

    The paper's ``theta = acos((tr - 1) / 2)`` loses half the digits near 0 and pi, and its
    sqrt-and-sign axis formulas divide by ``1 - cos theta`` and by components that can vanish.
    Here theta = atan2(|w|, (tr - 1)/2) with w the antisymmetric part, and the axis comes from
    scipy's quaternion conversion (Shepperd's method), which stays accurate near pi.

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
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=float)
    lead = R.shape[:-2]
    flat = R.reshape(-1, 3, 3)
    axis = np.full(flat.shape[:-1], np.nan)
    w = np.stack([flat[:, 2, 1] - flat[:, 1, 2], flat[:, 0, 2] - flat[:, 2, 0], flat[:, 1, 0] - flat[:, 0, 1]], -1)
    theta = np.arctan2(0.5 * np.linalg.norm(w, axis=-1), 0.5 * (np.trace(flat, axis1=1, axis2=2) - 1.0))
    ok = np.isfinite(flat).all(axis=(1, 2))
    if ok.any():
        rotvec = Rotation.from_matrix(flat[ok]).as_rotvec()
        norm = np.linalg.norm(rotvec, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = rotvec / norm[:, None]
        unit[norm == 0] = np.nan
        axis[ok] = unit
    return axis.reshape(lead + (3,)), theta.reshape(lead)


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
    """Chordal L2 mean of rotations (the quaternion eigenvector method; scipy ``Rotation.mean``).

    A plain mean of matrices is not a rotation; this is the rotation closest to it. Frames holding
    NaN are ignored.

    Parameters
    ----------
    R : array_like, shape (N, 3, 3)

    Returns
    -------
    R_mean : ndarray, shape (3, 3), NaN when no frame is finite.
    """
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=float)
    ok = np.isfinite(R).all(axis=(1, 2))
    if not ok.any():
        return np.full((3, 3), np.nan)
    return Rotation.from_matrix(R[ok]).mean().as_matrix()


def is_rotation(R: np.ndarray, atol: float = 1e-9) -> np.ndarray:
    """True where ``R`` is orthonormal with determinant +1, shape (...)."""
    R = np.asarray(R, dtype=float)
    eye = np.swapaxes(R, -1, -2) @ R
    return (np.abs(eye - np.eye(3)).max(axis=(-1, -2)) < atol) & (np.abs(np.linalg.det(R) - 1.0) < atol)
