"""Closed-form least-squares rotation for many frames at once: the quaternion characteristic polynomial
(QCP) method of Theobald (2005) and Liu, Agrafiotis & Theobald (2010).

For centred point sets the optimal rotation is the quaternion eigenvector of Horn's symmetric 4 x 4
matrix K (built from the 3 x 3 correlation matrix) with the largest eigenvalue. QCP finds that
eigenvalue by Newton steps on K's characteristic polynomial, starting from an upper bound it is very
close to for a rigid body, then takes the eigenvector from the adjugate of K - lambda I. Everything is
elementwise over frames, so numpy runs it at several million frames per second; it gives the same
rotation as the SVD (Kabsch) solution, with the determinant constraint, including for planar
(3-marker) bodies. ``tests/test_fast_fit.py`` checks it against SVD to 1e-9.
"""

from __future__ import annotations

import numpy as np


def rotation_from_correlation(H: np.ndarray, E0: np.ndarray, iterations: int = 6) -> np.ndarray:
    """Rotation R maximising ``trace(R H)`` for each frame, with ``H = sum_m p_B[m] x_G[m]^T`` (centred).

    Parameters
    ----------
    H : ndarray, shape (F, 3, 3)
        Correlation of centred body points (rows) with centred observed points (columns).
    E0 : ndarray, shape (F,)
        ``(sum |p_B|^2 + sum |x_G|^2) / 2`` over the visible markers: an upper bound of the eigenvalue.

    Returns
    -------
    R_G_B : ndarray, shape (F, 3, 3)
        The rotation mapping body coordinates to observed ones; NaN where E0 is 0 or not finite.
    """
    scale = np.where(E0 > 0, E0, np.nan)
    S = H / scale[:, None, None]  # scale-free: lambda_max is close to 1
    Sxx, Sxy, Sxz = S[:, 0, 0], S[:, 0, 1], S[:, 0, 2]
    Syx, Syy, Syz = S[:, 1, 0], S[:, 1, 1], S[:, 1, 2]
    Szx, Szy, Szz = S[:, 2, 0], S[:, 2, 1], S[:, 2, 2]
    Sxx2, Syy2, Szz2 = Sxx * Sxx, Syy * Syy, Szz * Szz
    Sxy2, Syz2, Sxz2 = Sxy * Sxy, Syz * Syz, Sxz * Sxz
    Syx2, Szy2, Szx2 = Syx * Syx, Szy * Szy, Szx * Szx
    SyzSzymSyySzz2 = 2.0 * (Syz * Szy - Syy * Szz)
    Sxx2Syy2Szz2Syz2Szy2 = Syy2 + Szz2 - Sxx2 + Syz2 + Szy2
    c2 = -2.0 * (Sxx2 + Syy2 + Szz2 + Sxy2 + Syx2 + Sxz2 + Szx2 + Syz2 + Szy2)
    c1 = 8.0 * (Sxx * Syz * Szy + Syy * Szx * Sxz + Szz * Sxy * Syx
                - Sxx * Syy * Szz - Syz * Szx * Sxy - Szy * Syx * Sxz)
    SxzpSzx, SyzpSzy, SxypSyx = Sxz + Szx, Syz + Szy, Sxy + Syx
    SyzmSzy, SxzmSzx, SxymSyx = Syz - Szy, Sxz - Szx, Sxy - Syx
    SxxpSyy, SxxmSyy = Sxx + Syy, Sxx - Syy
    Sxy2Sxz2Syx2Szx2 = Sxy2 + Sxz2 - Syx2 - Szx2
    c0 = (Sxy2Sxz2Syx2Szx2 * Sxy2Sxz2Syx2Szx2
          + (Sxx2Syy2Szz2Syz2Szy2 + SyzSzymSyySzz2) * (Sxx2Syy2Szz2Syz2Szy2 - SyzSzymSyySzz2)
          + (-SxzpSzx * SyzmSzy + SxymSyx * (SxxmSyy - Szz)) * (-SxzmSzx * SyzpSzy + SxymSyx * (SxxmSyy + Szz))
          + (-SxzpSzx * SyzpSzy - SxypSyx * (SxxpSyy - Szz)) * (-SxzmSzx * SyzmSzy - SxypSyx * (SxxpSyy + Szz))
          + (SxypSyx * SyzpSzy + SxzpSzx * (SxxmSyy + Szz)) * (-SxymSyx * SyzmSzy + SxzpSzx * (SxxpSyy + Szz))
          + (SxypSyx * SyzmSzy + SxzmSzx * (SxxmSyy - Szz)) * (-SxymSyx * SyzpSzy + SxzmSzx * (SxxpSyy - Szz)))
    lam = np.ones_like(c0)  # E0 / E0: the upper bound, within ~(rms / size)^2 of the answer for a rigid body
    for _ in range(3):
        lam = _newton(lam, c0, c1, c2)
    slow = ~(np.abs(_newton(lam, c0, c1, c2) - lam) <= 1e-14)  # a poor fit (or NaN): more steps, those only
    if slow.any():
        sl = lam[slow]
        for _ in range(iterations * 8):
            sl = _newton(sl, c0[slow], c1[slow], c2[slow])
        lam[slow] = sl
    a11 = SxxpSyy + Szz - lam
    a12, a13, a14 = SyzmSzy, -SxzmSzx, SxymSyx
    a21, a22, a23, a24 = SyzmSzy, SxxmSyy - Szz - lam, SxypSyx, SxzpSzx
    a31, a32, a33, a34 = a13, a23, Syy - Sxx - Szz - lam, SyzpSzy
    a41, a42, a43, a44 = a14, a24, a34, Szz - SxxpSyy - lam
    a = (a11, a12, a13, a14, a21, a22, a23, a24, a31, a32, a33, a34, a41, a42, a43, a44)
    # a column of adj(K - lambda I) is proportional to the eigenvector; the first one unless it vanishes
    # (rotations near 180 deg), then the longest of the four
    q = _adjugate_columns(*a, first_only=True)[0]
    qsqr = (q * q).sum(axis=0)
    weak = ~(qsqr > 1e-6)
    if weak.any():
        cols = _adjugate_columns(*[v[weak] if np.ndim(v) else v for v in a])
        norms = (cols * cols).sum(axis=1)
        best = np.argmax(np.nan_to_num(norms, nan=-1.0), axis=0)
        q[:, weak] = np.take_along_axis(cols, best[None, None, :], axis=0)[0]
        qsqr[weak] = np.take_along_axis(norms, best[None, :], axis=0)[0]
    q = q / np.sqrt(qsqr)
    q1, q2, q3, q4 = q
    a2, x2, y2, z2 = q1 * q1, q2 * q2, q3 * q3, q4 * q4
    xy, az, zx, ay, yz, ax = q2 * q3, q1 * q4, q4 * q2, q1 * q3, q3 * q4, q1 * q2
    R = np.empty(H.shape)
    # Liu et al.'s matrix rotates x_G onto p_B; its transpose maps body coordinates to G
    R[:, 0, 0], R[:, 1, 0], R[:, 2, 0] = a2 + x2 - y2 - z2, 2 * (xy + az), 2 * (zx - ay)
    R[:, 0, 1], R[:, 1, 1], R[:, 2, 1] = 2 * (xy - az), a2 - x2 + y2 - z2, 2 * (yz + ax)
    R[:, 0, 2], R[:, 1, 2], R[:, 2, 2] = 2 * (zx + ay), 2 * (yz - ax), a2 - x2 - y2 + z2
    return R


def _newton(lam, c0, c1, c2):
    """One Newton step on lambda^4 + c2 lambda^2 + c1 lambda + c0 (Liu et al.'s arrangement)."""
    x2 = lam * lam
    b = (x2 + c2) * lam
    a = b + c1
    return lam - (a * lam + c0) / (2.0 * x2 * lam + b + a)


def _adjugate_columns(a11, a12, a13, a14, a21, a22, a23, a24, a31, a32, a33, a34, a41, a42, a43, a44,
                      *, first_only: bool = False) -> np.ndarray:
    """Columns of adj(K - lambda I) (Liu et al.'s cofactor expansions): (1 or 4 columns, 4, n)."""
    a3344_4334 = a33 * a44 - a43 * a34
    a3244_4234 = a32 * a44 - a42 * a34
    a3243_4233 = a32 * a43 - a42 * a33
    a3143_4133 = a31 * a43 - a41 * a33
    a3144_4134 = a31 * a44 - a41 * a34
    a3142_4132 = a31 * a42 - a41 * a32
    first = np.stack([a22 * a3344_4334 - a23 * a3244_4234 + a24 * a3243_4233,
                      -a21 * a3344_4334 + a23 * a3144_4134 - a24 * a3143_4133,
                      a21 * a3244_4234 - a22 * a3144_4134 + a24 * a3142_4132,
                      -a21 * a3243_4233 + a22 * a3143_4133 - a23 * a3142_4132])
    if first_only:
        return first[None]
    a1324_1423 = a13 * a24 - a14 * a23
    a1224_1422 = a12 * a24 - a14 * a22
    a1223_1322 = a12 * a23 - a13 * a22
    a1124_1421 = a11 * a24 - a14 * a21
    a1123_1321 = a11 * a23 - a13 * a21
    a1122_1221 = a11 * a22 - a12 * a21
    return np.stack([
        first,
        np.stack([a12 * a3344_4334 - a13 * a3244_4234 + a14 * a3243_4233,
                  -a11 * a3344_4334 + a13 * a3144_4134 - a14 * a3143_4133,
                  a11 * a3244_4234 - a12 * a3144_4134 + a14 * a3142_4132,
                  -a11 * a3243_4233 + a12 * a3143_4133 - a13 * a3142_4132]),
        np.stack([a42 * a1324_1423 - a43 * a1224_1422 + a44 * a1223_1322,
                  -a41 * a1324_1423 + a43 * a1124_1421 - a44 * a1123_1321,
                  a41 * a1224_1422 - a42 * a1124_1421 + a44 * a1122_1221,
                  -a41 * a1223_1322 + a42 * a1123_1321 - a43 * a1122_1221]),
        np.stack([a32 * a1324_1423 - a33 * a1224_1422 + a34 * a1223_1322,
                  -a31 * a1324_1423 + a33 * a1124_1421 - a34 * a1123_1321,
                  a31 * a1224_1422 - a32 * a1124_1421 + a34 * a1122_1221,
                  -a31 * a1223_1322 + a32 * a1123_1321 - a33 * a1122_1221]),
    ])
