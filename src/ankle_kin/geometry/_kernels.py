"""Elementwise kernels over frames for the hot path: frames-last arrays, a few hundred numpy ufunc calls
per chunk of frames, no per-frame Python loop. The straightforward forms they must agree with are
:func:`ankle_kin.geometry.frames.fit_rigid_svd` and :mod:`ankle_kin.geometry.rotations`
(``tests/test_fast_fit.py``).

Layout: ``G[m, k]`` is coordinate k of marker m over n frames, shape (M, 3, n); a rotation is (3, 3, n).
"""

from __future__ import annotations

import numpy as np

from .rotations import GIMBAL_EPS, mat2axangle

CHUNK = 8192  # frames per pass: keeps a kernel's temporaries in cache


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class PlanarBody:
    """The exact least-squares rotation for three markers (always coplanar), in closed form.

    With both triangles' planes known, the optimal rotation maps the body plane onto the observed one,
    facing the same way or, if that fits better, flipped; within the plane it is the 2-D Procrustes
    rotation, atan2 of two sums. This equals the SVD (Kabsch) solution with the determinant constraint.

    Parameters
    ----------
    p_body : array_like, shape (3, 3)
        The three markers in the body frame.
    """

    def __init__(self, p_body: np.ndarray):
        p = np.asarray(p_body, dtype=float)
        self.c_B = p.mean(axis=0)
        d = p - self.c_B
        # (np.cross's and np.allclose's arithmetic, written out: they cost 0.2 ms a body, as much as its fit)
        n = np.array(_cross(d[1] - d[0], d[2] - d[0]))
        e1 = (d[1] - d[0]) / np.linalg.norm(d[1] - d[0])
        nB = n / np.linalg.norm(n)
        e2 = np.array(_cross(nB, e1))
        self.E = np.stack([e1, e2, nB], axis=-1)  # columns: the body's in-plane basis and normal
        self.u = d @ self.E[:, :2]  # (3, 2): in-plane coordinates of the centred markers
        self.sum_u2 = float((self.u**2).sum())
        # when E is a signed permutation (the first three markers of a geometry in its eq. 1 frame), column j of
        # R_G_B is +-column k of [r1 r2 nG]: (k, sign) per j, no arithmetic
        self.perm = None
        absE = np.abs(self.E)
        if (np.abs(absE - np.round(absE)) <= 1e-12 + 1e-5 * np.abs(np.round(absE))).all():
            self.perm = [(int(np.argmax(np.abs(self.E[j]))), float(np.sign(self.E[j, np.argmax(np.abs(self.E[j]))])))
                         for j in range(3)]

    def fit(self, G: np.ndarray):
        """Fit every frame: G (3 markers, 3, n) -> R_G_B (3 x 3 nested tuples of (n,) arrays), the observed
        centroid c_G (3 tuple), rms (n,). The body's centroid maps to c_G: ``t_G_B = c_G - R_G_B c_B``.
        """
        g1, g2, g3 = G[0], G[1], G[2]
        c = (g1 + g2 + g3) / 3.0
        a = g2 - g1
        b = g3 - g1
        n = _cross(a, b)
        aa = _dot(a, a)
        inv_a = 1.0 / np.sqrt(aa)
        inv_n = 1.0 / np.sqrt(_dot(n, n))
        f1 = (a[0] * inv_a, a[1] * inv_a, a[2] * inv_a)
        nG = (n[0] * inv_n, n[1] * inv_n, n[2] * inv_n)
        f2 = _cross(nG, f1)
        ux, uy = self.u[:, 0], self.u[:, 1]
        P = ux[0] * g1 + ux[1] * g2 + ux[2] * g3  # sum_i u_x,i g_i (the u are centred, so g need not be)
        Q = uy[0] * g1 + uy[1] * g2 + uy[2] * g3
        p1, p2, q1, q2 = _dot(P, f1), _dot(P, f2), _dot(Q, f1), _dot(Q, f2)
        A = p1 + q2
        B = p2 - q1
        # the flipped plane fits better iff (p1 - q2)^2 + (p2 + q1)^2 > A^2 + B^2, i.e. p2 q1 > p1 q2
        flip = p2 * q1 > p1 * q2  # a mirrored triangle (swapped markers, or noise larger than the cluster)
        if flip.any():
            f2 = tuple(np.where(flip, -v, v) for v in f2)
            nG = tuple(np.where(flip, -v, v) for v in nG)
            A = np.where(flip, p1 - q2, A)
            B = np.where(flip, -(p2 + q1), B)
        h = np.sqrt(A * A + B * B)
        inv_h = 1.0 / h
        cs, sn = A * inv_h, B * inv_h
        r1 = (cs * f1[0] + sn * f2[0], cs * f1[1] + sn * f2[1], cs * f1[2] + sn * f2[2])
        r2 = (cs * f2[0] - sn * f1[0], cs * f2[1] - sn * f1[1], cs * f2[2] - sn * f1[2])
        E = self.E  # R_G_B = [r1 r2 nG] E^T
        Fc = (r1, r2, nG)
        if self.perm is not None:  # the body's own eq. 1 triangle: E^T only reorders and flips columns
            R = tuple(tuple(Fc[k][i] if sign > 0 else -Fc[k][i] for k, sign in self.perm) for i in range(3))
        else:
            R = tuple(tuple(r1[i] * E[j, 0] + r2[i] * E[j, 1] + nG[i] * E[j, 2] for j in range(3)) for i in range(3))
        # residual: sum |d_i|^2 + sum |u_i|^2 - 2 h, where sum |d_i|^2 = (|a|^2 + |b|^2 + |a - b|^2) / 3 for
        # three points. Its terms cancel when the fit is nearly exact (about 1e-12 mm^2 of rounding), so
        # frames with a tiny residual are recomputed marker by marker.
        amb = (a[0] - b[0], a[1] - b[1], a[2] - b[2])
        ssr = (aa + _dot(b, b) + _dot(amb, amb)) * (1.0 / 3.0) + (self.sum_u2 - 2.0 * h)
        tiny = ssr < 1e-8 * self.sum_u2
        if tiny.any():
            exact = 0.0
            for i, g in enumerate((g1, g2, g3)):
                for k in range(3):
                    e = g[k][tiny] - c[k][tiny] - ux[i] * r1[k][tiny] - uy[i] * r2[k][tiny]
                    exact = exact + e * e
            ssr[tiny] = exact
        rms = np.sqrt(np.maximum(ssr, 0.0) * (1.0 / 3.0))
        return R, c, rms


def net_rotation_T(R_G_A, R_G_B, R_A_V: np.ndarray, R_V_B0: np.ndarray):
    """Eqs. 9-11, B relative to A: ``R_net_V = R_A_V^T (R_G_A^T R_G_B) R_V_B0^T``.

    R_G_A, R_G_B: 3 x 3 nested sequences of (n,) arrays (rows). Returns the same form.
    """
    X = [[R_G_A[0][k] * R_G_B[0][l] + R_G_A[1][k] * R_G_B[1][l] + R_G_A[2][k] * R_G_B[2][l] for l in range(3)]
         for k in range(3)]
    L, C = R_A_V.T, R_V_B0.T
    Y = [[L[i, 0] * X[0][j] + L[i, 1] * X[1][j] + L[i, 2] * X[2][j] for j in range(3)] for i in range(3)]
    return [[Y[i][0] * C[0, j] + Y[i][1] * C[1, j] + Y[i][2] * C[2, j] for j in range(3)] for i in range(3)]


def angles_T(R):
    """RPY (eq. 12) and helical angle/axis of rotations given as 3 x 3 nested sequences of (n,) arrays.

    Same conventions and gimbal-lock branch as :func:`ankle_kin.geometry.rotations.mat2rpy` and
    :func:`~ankle_kin.geometry.rotations.mat2axangle` (which handle the rare frames near 180 deg here).
    """
    r00, r10, r20 = R[0][0], R[1][0], R[2][0]
    cos_beta = np.sqrt(r00 * r00 + r10 * r10)
    gamma = np.arctan2(r10, r00)
    beta = np.arctan2(-r20, cos_beta)
    alpha = np.arctan2(R[2][1], R[2][2])
    locked = cos_beta < GIMBAL_EPS
    if locked.any():  # gamma := 0, alpha takes the rest (as in mat2rpy)
        gamma[locked] = 0.0
        alpha[locked] = np.arctan2(-R[1][2][locked], R[1][1][locked])
    w = np.array([R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]])
    sin2 = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])  # 2 sin(theta)
    cos2 = r00 + R[1][1] + R[2][2] - 1.0  # 2 cos(theta)
    theta = np.arctan2(sin2, cos2)
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = w / sin2
    axis[:, sin2 == 0] = np.nan  # theta = 0: no axis (theta = 180 deg is handled below)
    near_pi = ~(cos2 > -1.0)  # theta above 120 deg (or NaN): the symmetric-part method is more accurate
    near_pi &= np.isfinite(cos2)
    if near_pi.any():
        ax, th = mat2axangle(np.array([[R[i][j][near_pi] for j in range(3)] for i in range(3)]).transpose(2, 0, 1))
        axis[:, near_pi] = ax.T
        theta[near_pi] = th
    return alpha, beta, gamma, theta, axis
