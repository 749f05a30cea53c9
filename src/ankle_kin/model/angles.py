"""Net rotation since neutral, expressed in V, and its angles (eqs. 6-12)."""

from __future__ import annotations

import numpy as np

from ..geometry.rotations import mat2axangle, mat2rpy

NET_ROTATION_MODES = ("relative", "paper")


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
