"""Monte Carlo uncertainty of a session's angles (``ankle-kin uncertainty``).

The specimen's own geometry is reused: each body's reference geometry, its fitted pose in every
(sampled) frame, the virtual points and the neutral. Markers are rebuilt noise-free from those poses,
then every draw adds marker noise (SD ``noise_mm`` per coordinate, every marker, every frame, the
neutral trial's too) and misplaces each landmark P, Q, R (SD ``tip_error_mm`` per coordinate), and the
angles are recomputed. Everything is vectorized over draws x frames.

Reported per trial and angle: the SD and 95 % range of the per-frame error, the SD of the error of the
trial's mean pose (what a static-position experiment reports), and the sensitivity: the largest change
of the angle when P, Q or R moves by 1 mm (in the worst of A's three directions).
"""

from __future__ import annotations

import numpy as np

from .geometry.frames import evenly_spaced, fit_rigid
from .geometry.rotations import polar_rotation
from .model.angles import decompose, net_rotation_relative
from .model.neutral import Neutral
from .model.virtual import virtual_axes

ANGLE_NAMES = ("alpha", "beta", "gamma", "theta")


def _noisy_poses(p_body, R, t, noise_mm, draws, rng):
    """Refit a body on rebuilt markers plus noise: R (D, F, 3, 3)."""
    F = R.shape[0]
    ideal = np.einsum("fij,mj->fmi", R, p_body) + t[:, None]
    noisy = ideal[None] + rng.normal(0.0, noise_mm, (draws,) + ideal.shape)
    R_fit = fit_rigid(p_body, noisy.reshape(draws * F, -1, 3))[0]
    return R_fit.reshape(draws, F, 3, 3)


def _angles(R_A_V, R_A_B, R_A_B0):
    """Degrees (..., 4) of the net rotation in V: (R_A_V^T R_A_B)(R_A_V^T R_A_B0)^T."""
    R_V_A = np.swapaxes(R_A_V, -1, -2)
    R_net = net_rotation_relative(R_V_A @ R_A_B, R_V_A @ R_A_B0)
    d = decompose(R_net)
    return np.degrees(np.stack([d[k] for k in ANGLE_NAMES], -1)), R_net


def _wrap(err: np.ndarray) -> np.ndarray:
    return (err + 180.0) % 360.0 - 180.0


def monte_carlo(result, noise_mm: float = 0.1, tip_error_mm: float = 1.0, draws: int = 200,
                max_frames: int = 200, seed: int = 0):
    """Per-trial, per-angle uncertainty table (pandas DataFrame) of a :class:`~ankle_kin.pipeline.Result`;
    see the module docstring."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    specimen, session = result.specimen, result.session
    p_A, p_B = specimen.reference.geometry_mm, specimen.moving.geometry_mm
    pts = np.stack([np.asarray(specimen.points[k].xyz_A_mm, float) for k in "PQR"])  # (3, 3)
    pts_d = pts[None] + rng.normal(0.0, tip_error_mm, (draws, 3, 3))
    _, R_A_V_d = virtual_axes(pts_d[:, 0], pts_d[:, 1], pts_d[:, 2])  # (D, 3, 3)
    R_A_V = specimen.R_A_V

    def relative(trial):
        A, B = specimen.poses(trial)
        return A, B, A.ok & B.ok

    neutral_d = None
    static = specimen.neutral if isinstance(specimen.neutral, Neutral) else None
    if static is not None and static.trial is not None:  # a static trial: its (sampled) frames, with noise
        A, B, ok = relative(result.inputs.get(session.neutral.trial))
        idx = evenly_spaced(ok, max_frames)
        RA = _noisy_poses(p_A, A.R[idx], A.t[idx], noise_mm, draws, rng)
        RB = _noisy_poses(p_B, B.R[idx], B.t[idx], noise_mm, draws, rng)
        neutral_d = polar_rotation((np.swapaxes(RA, -1, -2) @ RB).mean(axis=1))  # (D, 3, 3)
        neutral_ideal = polar_rotation((np.swapaxes(A.R[idx], -1, -2) @ B.R[idx]).mean(axis=0))

    rows = []
    for spec in session.trials:
        trial = result.inputs.get(spec.path)
        A, B, ok = relative(trial)
        if neutral_d is None:  # one neutral frame per trial: it gets noise of its own
            used = specimen.neutral_for(trial)
            if used is None:
                continue
            i0 = used.index
            RA0 = _noisy_poses(p_A, A.R[[i0]], A.t[[i0]], noise_mm, draws, rng)[:, 0]
            RB0 = _noisy_poses(p_B, B.R[[i0]], B.t[[i0]], noise_mm, draws, rng)[:, 0]
            N_d, N_ideal = np.swapaxes(RA0, -1, -2) @ RB0, A.R[i0].T @ B.R[i0]
        else:
            N_d, N_ideal = neutral_d, neutral_ideal
        idx = evenly_spaced(ok, max_frames)
        if not len(idx):
            continue
        R_A_B_ideal = np.swapaxes(A.R[idx], -1, -2) @ B.R[idx]
        ideal, R_net_ideal = _angles(R_A_V, R_A_B_ideal, N_ideal)  # (F, 4)
        RA = _noisy_poses(p_A, A.R[idx], A.t[idx], noise_mm, draws, rng)
        RB = _noisy_poses(p_B, B.R[idx], B.t[idx], noise_mm, draws, rng)
        got, R_net = _angles(R_A_V_d[:, None], np.swapaxes(RA, -1, -2) @ RB, N_d[:, None])  # (D, F, 4)
        err = _wrap(got - ideal[None])
        mean_ideal = decompose(polar_rotation(R_net_ideal.mean(axis=0))[None])
        mean_got = decompose(polar_rotation(R_net.mean(axis=1)))
        sens = {}
        for k, name in enumerate("PQR"):
            worst = np.zeros(4)
            for axis in range(3):
                moved = pts.copy()
                moved[k, axis] += 1.0
                _, R_A_V_m = virtual_axes(moved[0], moved[1], moved[2])
                shifted, _ = _angles(R_A_V_m, R_A_B_ideal, N_ideal)
                worst = np.maximum(worst, np.abs(_wrap(shifted - ideal)).max(axis=0))
            sens[name] = worst
        for j, angle in enumerate(ANGLE_NAMES):
            e = err[..., j].ravel()
            m_err = _wrap(np.degrees(mean_got[angle] - mean_ideal[angle][0]))
            rows.append({
                "trial": spec.name, "angle": f"{angle}_deg", "frames_used": len(idx), "draws": draws,
                "sd_deg": float(np.std(e)), "lo95_deg": float(np.percentile(e, 2.5)),
                "hi95_deg": float(np.percentile(e, 97.5)), "mean_pose_sd_deg": float(np.std(m_err)),
                "sens_P_deg_per_mm": float(sens["P"][j]), "sens_Q_deg_per_mm": float(sens["Q"][j]),
                "sens_R_deg_per_mm": float(sens["R"][j]),
            })
    return pd.DataFrame(rows)
