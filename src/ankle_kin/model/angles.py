"""Net rotation since neutral, expressed in V, and its angles (eqs. 6-12)."""

from __future__ import annotations

import numpy as np

from ..geometry.rotations import mat2axangle, mat2rpy


def R_V_B_from_poses(R_A_V: np.ndarray, R_G_A: np.ndarray, R_G_B: np.ndarray) -> np.ndarray:
    """Eqs. 9/10: ``R_V_B = (R_G_A @ R_A_V)^T @ R_G_B``.

    Parameters
    ----------
    R_A_V : array_like, shape (3, 3)
    R_G_A, R_G_B : array_like, shape (F, 3, 3)

    Returns
    -------
    R_V_B : ndarray, shape (F, 3, 3)
    """
    R_G_V = np.asarray(R_G_A) @ np.asarray(R_A_V)
    return np.swapaxes(R_G_V, -1, -2) @ np.asarray(R_G_B)


def net_rotation_relative(R_V_B: np.ndarray, R_V_B0: np.ndarray) -> np.ndarray:
    """Rotation of B relative to A since neutral, in V: ``R_net_V = R_V_B(t) @ R_V_B(neutral)^T``.

    This equals the paper's eq. 11 construction (axis of ^B R_B' taken into V) when the shank is
    still, and, unlike it, is unaffected by shank motion.

    Parameters
    ----------
    R_V_B : array_like, shape (F, 3, 3)
    R_V_B0 : array_like, shape (3, 3), or broadcastable to R_V_B (e.g. one neutral per Monte Carlo draw)

    Returns
    -------
    R_net_V : ndarray, shape (F, 3, 3)
    """
    return np.asarray(R_V_B) @ np.swapaxes(np.asarray(R_V_B0), -1, -2)


def net_rotation_paper(R_G_B: np.ndarray, R_G_B0: np.ndarray, R_V_B0: np.ndarray) -> np.ndarray:
    """The paper's literal form: ^B R_B' = R_G_B(neutral)^T R_G_B(t) from B's *global* orientation,
    its axis taken into V with ^V R_B at neutral (eq. 11): ``R_V_B0 @ R_B0_B @ R_V_B0^T``.

    Shank motion leaks into this angle; kept for comparison with the paper (``net_rotation: paper``).

    Parameters
    ----------
    R_G_B : array_like, shape (F, 3, 3)
    R_G_B0, R_V_B0 : array_like, shape (3, 3)

    Returns
    -------
    R_net_V : ndarray, shape (F, 3, 3)
    """
    R_B0_B = np.asarray(R_G_B0).T @ np.asarray(R_G_B)
    return np.asarray(R_V_B0) @ R_B0_B @ np.asarray(R_V_B0).T


def decompose(R_net_V: np.ndarray) -> dict[str, np.ndarray]:
    """RPY angles (eq. 12) and helical angle/axis of the net rotation, in radians.

    Parameters
    ----------
    R_net_V : array_like, shape (F, 3, 3)

    Returns
    -------
    dict with ``alpha``, ``beta``, ``gamma``, ``theta`` (F,) and ``axis_V`` (F, 3).
    """
    alpha, beta, gamma = mat2rpy(R_net_V)
    axis_V, theta = mat2axangle(R_net_V)
    return {"alpha": alpha, "beta": beta, "gamma": gamma, "theta": theta, "axis_V": axis_V}


ANGLE_COLUMNS = ("alpha_deg", "beta_deg", "gamma_deg", "theta_deg", "axis_x", "axis_y", "axis_z")


def angles_from_poses(R_G_A: np.ndarray, R_G_B: np.ndarray, R_A_V: np.ndarray, R_A_B0: np.ndarray) -> dict:
    """The output's angle columns from poses computed elsewhere (eqs. 9-12), B relative to A.

    ``R_net_V = R_A_V^T (R_G_A^T R_G_B) (R_A_V^T R_A_B0)^T``, decomposed as :func:`decompose` does.

    Parameters
    ----------
    R_G_A, R_G_B : array_like, shape (F, 3, 3)
        The reference's and the moving body's axes in the lab, per frame; NaN where unknown.
    R_A_V : array_like, shape (3, 3)
        V's axes in A (see :func:`~ankle_kin.model.virtual.virtual_frame`).
    R_A_B0 : array_like, shape (3, 3)
        B's axes in A at neutral.

    Returns
    -------
    dict of ndarray, shape (F,)
        ``alpha_deg``, ``beta_deg``, ``gamma_deg``, ``theta_deg``, ``axis_x``, ``axis_y``, ``axis_z``
        (the helical axis in V); NaN in every column where a pose is missing.
    """
    R_G_A, R_G_B = np.asarray(R_G_A, dtype=float), np.asarray(R_G_B, dtype=float)
    R_A_V = np.asarray(R_A_V, dtype=float)
    valid = np.isfinite(R_G_A).all(axis=(1, 2)) & np.isfinite(R_G_B).all(axis=(1, 2))
    columns, _, _ = _net_angles(R_G_A, R_G_B, R_A_V, R_A_V.T @ np.asarray(R_A_B0, dtype=float), valid)
    return columns


def _net_angles(R_G_A: np.ndarray, R_G_B: np.ndarray, R_L: np.ndarray, R_V_B0: np.ndarray, valid: np.ndarray):
    """The fast path behind :func:`angles_from_poses`: ``R_net_V = R_L^T (R_G_A^T R_G_B) R_V_B0^T`` and its
    angle columns, computed frames-last by the kernels.

    ``R_G_A`` is (F, 3, 3), or one (3, 3) rotation for all frames (the paper's global form passes
    ``R_G_B0`` and ``R_L = R_V_B0^T``). ``valid`` (F,) marks the frames to report.

    Returns
    -------
    columns : dict of (F,) arrays, as :func:`angles_from_poses` (degrees; NaN outside ``valid``)
    R_net_sum : ndarray, shape (3, 3)
        Sum of ``R_net_V`` over the reported frames (for the trial's mean pose).
    n : int
        Frames reported (``valid`` and a finite angle).
    """
    from ..geometry._kernels import angles_T, net_rotation_T

    def frames_last(R):
        return R if R.ndim == 2 else np.ascontiguousarray(R.transpose(1, 2, 0))

    R_net = net_rotation_T(frames_last(R_G_A), frames_last(R_G_B), R_L, R_V_B0)
    alpha, beta, gamma, theta, axis = angles_T(R_net)
    valid = valid & np.isfinite(theta)
    columns = {}
    for name, v in zip(ANGLE_COLUMNS, (alpha, beta, gamma, theta, axis[0], axis[1], axis[2])):
        columns[name] = np.where(valid, np.degrees(v) if name.endswith("_deg") else v, np.nan)
    R_sum = np.array([[np.sum(R_net[i][j][valid]) for j in range(3)] for i in range(3)])
    return columns, R_sum, int(valid.sum())
