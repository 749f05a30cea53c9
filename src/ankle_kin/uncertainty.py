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

from pathlib import Path

from .geometry.frames import evenly_spaced, fit_eq1, fit_rigid
from .geometry.rotations import mat2axangle, polar_rotation
from .model.angles import angle_columns, decompose_sequence, mirrored, net_rotation_paper, net_rotation_relative
from .model.neutral import Neutral
from .model.virtual import virtual_axes


def _noisy_poses(p_body, R, t, noise_mm, draws, rng, fit="svd"):
    """Refit a body on rebuilt markers plus noise: R (D, F, 3, 3)."""
    F = R.shape[0]
    ideal = np.einsum("fij,mj->fmi", R, p_body) + t[:, None]
    noisy = ideal[None] + rng.normal(0.0, noise_mm, (draws,) + ideal.shape)
    R_fit = (fit_eq1 if fit == "eq1" else fit_rigid)(p_body, noisy.reshape(draws * F, -1, 3))[0]
    return R_fit.reshape(draws, F, 3, 3)


def _motion(joint, R_A_V, R_G_A, R_G_B, neutral):
    """Degrees (..., n_angles + 1: the joint's angles, then theta), the helical axis (..., 3) and R_net (..., 3, 3)
    of the net rotation in V, as the joint computes it (relative or the paper's form, decomposition, side).
    ``neutral`` = (R_A_B0, R_G_B0)."""
    R_A_B0, R_G_B0 = neutral
    R_V_A = np.swapaxes(R_A_V, -1, -2)
    R_V_B0 = R_V_A @ R_A_B0
    if joint.net_rotation == "paper":
        R_net = net_rotation_paper(R_G_B, R_G_B0, R_V_B0)
    else:
        R_net = net_rotation_relative(R_V_A @ np.swapaxes(R_G_A, -1, -2) @ R_G_B, R_V_B0)
    if joint.side == "left":
        R_net = mirrored(R_net)
    axis, theta = mat2axangle(R_net)
    return _degrees(R_net, joint.decomposition, theta), axis, R_net


def _degrees(R_net, seq: str, theta) -> np.ndarray:
    """Degrees (..., n_angles + 1) of rotations ``R_net`` (..., 3, 3): the angles in the table's column order
    (:func:`~ankle_kin.model.angles.angle_columns`: alpha about V's x, ... whatever the sequence's order),
    then ``theta`` (...) in radians."""
    d = decompose_sequence(R_net, seq)
    return np.degrees(np.stack([d[c[:-4]] for c in angle_columns(seq)] + [theta], -1))


def _wrap(err: np.ndarray) -> np.ndarray:
    return (err + 180.0) % 360.0 - 180.0


def _axis_error(axis, ideal) -> np.ndarray:
    """Angle (deg) between helical axes (..., 3)."""
    return np.degrees(np.arccos(np.clip(np.abs((axis * ideal).sum(-1)), 0.0, 1.0)))


def monte_carlo(result, noise_mm: float = 0.1, tip_error_mm: float = 1.0, draws: int = 200,
                max_frames: int = 200, seed: int = 0):
    """Per-joint, per-trial, per-angle uncertainty :class:`~ankle_kin.table.Table` of a
    :class:`~ankle_kin.pipeline.Result`; see the module docstring. Each joint's fit, net rotation form,
    decomposition and side are honoured; the row ``axis_deg`` is the angle between the noisy and the ideal
    helical axis (frames with theta below the joint's ``axis_min_deg`` left out)."""
    from .table import Table

    rng = np.random.default_rng(seed)
    rows = []
    for name, joint in result.specimen.joints.items():
        rows += _joint_rows(result, name, joint, noise_mm, tip_error_mm, draws, max_frames, rng)
    if not result.session.joints_given:
        rows = [{k: v for k, v in r.items() if k != "joint"} for r in rows]
    return Table.from_rows(rows)


def _joint_rows(result, name, joint, noise_mm, tip_error_mm, draws, max_frames, rng) -> list[dict]:
    fit = joint.fit
    p_A, p_B = joint.reference.geometry_mm, joint.moving.geometry_mm
    pts = np.stack([np.asarray(joint.points[k].xyz_A_mm, float) for k in "PQR"])  # (3, 3)
    pts_d = pts[None] + rng.normal(0.0, tip_error_mm, (draws, 3, 3))
    _, R_A_V_d = virtual_axes(pts_d[:, 0], pts_d[:, 1], pts_d[:, 2])  # (D, 3, 3)
    R_A_V = joint.R_A_V
    labels = [c[:-4] for c in angle_columns(joint.decomposition)] + ["theta"]
    axis_min = joint.axis_min_deg

    def relative(trial):
        A, B = joint.poses(trial)
        return A, B, A.ok & B.ok

    neutral_d = None
    static = joint.neutral if isinstance(joint.neutral, Neutral) else None
    if static is not None and static.trial is not None:  # a static trial: its (sampled) frames, with noise
        A, B, ok = relative(result.inputs.get(Path(static.trial)))
        idx = evenly_spaced(ok, max_frames)
        RA = _noisy_poses(p_A, A.R[idx], A.t[idx], noise_mm, draws, rng, fit)
        RB = _noisy_poses(p_B, B.R[idx], B.t[idx], noise_mm, draws, rng, fit)
        # the ideal neutral is the one the tables use; each draw's is it, moved by the error the noise causes in
        # the mean over the sampled frames
        sample_ideal = (polar_rotation((np.swapaxes(A.R[idx], -1, -2) @ B.R[idx]).mean(axis=0)),
                        polar_rotation(B.R[idx].mean(axis=0)))
        sample_d = (polar_rotation((np.swapaxes(RA, -1, -2) @ RB).mean(axis=1)), polar_rotation(RB.mean(axis=1)))
        neutral_ideal = (static.R_A_B, static.R_G_B)
        neutral_d = tuple(N @ S.T @ S_d for N, S, S_d in zip(neutral_ideal, sample_ideal, sample_d))

    rows = []
    for spec in result.session.trials:
        trial = result.inputs.get(spec.path)
        A, B, ok = relative(trial)
        if neutral_d is None:  # one neutral frame per trial: it gets noise of its own
            used = joint.neutral_for(trial)
            if used is None:
                continue
            i0 = used.index
            RA0 = _noisy_poses(p_A, A.R[[i0]], A.t[[i0]], noise_mm, draws, rng, fit)[:, 0]
            RB0 = _noisy_poses(p_B, B.R[[i0]], B.t[[i0]], noise_mm, draws, rng, fit)[:, 0]
            N_d, N_ideal = (np.swapaxes(RA0, -1, -2) @ RB0, RB0), (A.R[i0].T @ B.R[i0], B.R[i0])
        else:
            N_d, N_ideal = neutral_d, neutral_ideal
        idx = evenly_spaced(ok, max_frames)
        if not len(idx):
            continue
        ideal, axis_ideal, R_net_ideal = _motion(joint, R_A_V, A.R[idx], B.R[idx], N_ideal)  # (F, k)
        RA = _noisy_poses(p_A, A.R[idx], A.t[idx], noise_mm, draws, rng, fit)
        RB = _noisy_poses(p_B, B.R[idx], B.t[idx], noise_mm, draws, rng, fit)
        got, axis_got, R_net = _motion(joint, R_A_V_d[:, None], RA, RB, (N_d[0][:, None], N_d[1][:, None]))
        err = _wrap(got - ideal[None])
        with np.errstate(invalid="ignore"):
            turned = ideal[:, -1] >= axis_min  # frames whose axis is reported
        axis_err = _axis_error(axis_got[:, turned], axis_ideal[turned][None])
        mean_ideal = _mean_pose(joint, R_net_ideal[None])[0]
        mean_got = _mean_pose(joint, R_net)
        sens = {}
        for k, point in enumerate("PQR"):
            worst = np.zeros(len(labels) + 1)
            for axis in range(3):
                moved = pts.copy()
                moved[k, axis] += 1.0
                _, R_A_V_m = virtual_axes(moved[0], moved[1], moved[2])
                shifted, axis_m, _ = _motion(joint, R_A_V_m, A.R[idx], B.R[idx], N_ideal)
                change = np.abs(_wrap(shifted - ideal)).max(axis=0)
                axis_change = _axis_error(axis_m[turned], axis_ideal[turned]).max() if turned.any() else np.nan
                worst = np.fmax(worst, np.append(change, axis_change))
            sens[point] = worst
        for j, label in enumerate(labels + ["axis"]):
            if label == "axis":
                e, m_err = axis_err.ravel(), None
            else:
                e = err[..., j].ravel()
                m_err = _wrap(mean_got[:, j] - mean_ideal[j])
            rows.append({
                "joint": name, "trial": spec.name, "angle": f"{label}_deg", "frames_used": len(idx), "draws": draws,
                "sd_deg": float(np.std(e)) if len(e) else np.nan,
                "lo95_deg": float(np.percentile(e, 2.5)) if len(e) else np.nan,
                "hi95_deg": float(np.percentile(e, 97.5)) if len(e) else np.nan,
                "mean_pose_sd_deg": float(np.std(m_err)) if m_err is not None else np.nan,
                "sens_P_deg_per_mm": float(sens["P"][j]), "sens_Q_deg_per_mm": float(sens["Q"][j]),
                "sens_R_deg_per_mm": float(sens["R"][j]),
            })
    return rows


def _mean_pose(joint, R_net) -> np.ndarray:
    """Degrees (D, k) of the mean pose of each draw: angles then theta."""
    R_mean = polar_rotation(R_net.mean(axis=-3))
    return _degrees(R_mean, joint.decomposition, mat2axangle(R_mean)[1])
