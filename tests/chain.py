"""A synthetic specimen with several joints, built with scipy only (independent of ankle_kin's math): a
swaying shank A, a foot B and a toe C; the ankle (A -> B) and the toe joint (B -> C) each have a virtual frame
whose points are markers of the static trial. Motions are given per joint as a net rotation in that
joint's V (from angles in any sequence) and a net displacement of V's origin; the truth is what ankle-kin
must report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from ankle_kin.io.c3d import write_c3d

RATE = 100.0
# marker geometry of each body in its own frame, mm (4, 3 and 3 markers)
GEOMETRY = {
    "shank": np.array([[30.0, 160.0, -40.0], [-25.0, 185.0, -45.0], [12.0, 240.0, -30.0], [0.0, 210.0, 20.0]]),
    "foot": np.array([[5.0, -45.0, -125.0], [35.0, -62.0, -60.0], [-32.0, -58.0, -72.0]]),
    "toe": np.array([[10.0, -5.0, 20.0], [-15.0, -8.0, 35.0], [5.0, 10.0, 45.0]]),
}
MARKERS = {"shank": ["SH1", "SH2", "SH3", "SH4"], "foot": ["FT1", "FT2", "FT3"], "toe": ["TO1", "TO2", "TO3"]}
# each joint: its reference body, moving body, and P, Q, R in the reference body's frame (mm)
JOINTS = {
    "ankle": ("shank", "foot", {"P": [40.0, 2.0, 3.0], "Q": [-38.0, -3.0, -4.0], "R": [4.0, 110.0, 28.0]}),
    "mtp": ("foot", "toe", {"P": [25.0, -48.0, -150.0], "Q": [-28.0, -50.0, -140.0], "R": [0.0, -20.0, -145.0]}),
}


def virtual_frame(P, Q, R):
    """V from P, Q, R (the paper's definition, written out independently): (O, R_body_V)."""
    P, Q, R = map(np.asarray, (P, Q, R))
    x = (P - Q) / np.linalg.norm(P - Q)
    O = Q + np.dot(R - Q, x) * x
    y = (R - O) / np.linalg.norm(R - O)
    return O, np.stack([x, y, np.cross(x, y)], axis=-1)


def build(folder: Path, motions: dict, frames: int = 120, mirror: bool = False, sway: bool = True) -> Path:
    """Write static.c3d (every joint at neutral, with the virtual points as markers), walk.c3d and session.yaml.

    ``motions``: joint -> (Rotation of length F: the net rotation in V, (F, 3) net displacement of O in V, mm).
    ``mirror``: the whole lab mirrored (x -> -x): a left limb moving as the mirror image of the right one.
    Returns the truth per joint: ``R_net`` (Rotation) and ``d`` (F, 3) in V.
    """
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(frames) / RATE
    # the shank's pose in the lab: swaying by up to ~8 deg and 15 mm
    rv = (np.stack([0.10 * np.sin(2.1 * t), 0.08 * np.sin(1.3 * t + 0.4), 0.05 * np.cos(1.7 * t)], -1) if sway
          else np.zeros((frames, 3)))
    R_G_A = Rotation.from_rotvec(rv) * Rotation.from_euler("xyz", [5, -10, 20], degrees=True)
    t_G_A = np.stack([400 + 15 * np.sin(1.1 * t), 300 + 10 * np.cos(0.9 * t), 800 + 5 * np.sin(t)], -1) if sway \
        else np.tile([400.0, 300.0, 800.0], (frames, 1))
    # at neutral each body sits at a fixed pose in its parent's frame
    neutral_in_parent = {"foot": (Rotation.from_euler("xyz", [3, -4, 6], degrees=True), np.array([2.0, -20.0, 5.0])),
                         "toe": (Rotation.from_euler("xyz", [-5, 2, 8], degrees=True), np.array([5.0, -10.0, 20.0]))}

    def poses(moving: bool):
        """Each body's (Rotation, t) in G per frame; ``moving=False``: every joint at neutral."""
        out = {"shank": (R_G_A, t_G_A)}
        for joint, (ref, mov, pts) in JOINTS.items():
            O, R_ref_V = virtual_frame(pts["P"], pts["Q"], pts["R"])
            R_ref_V = Rotation.from_matrix(R_ref_V)
            R0, t0 = neutral_in_parent[mov]  # the moving body in the reference's frame at neutral
            R_V_B0 = R_ref_V.inv() * R0
            t_V_B0 = R_ref_V.inv().apply(t0 - O)
            if moving:
                R_net, d = motions[joint]
            else:
                R_net, d = Rotation.identity(frames), np.zeros((frames, 3))
            R_V_B = R_net * R_V_B0
            t_V_B = R_net.apply(t_V_B0) + d
            R_G_ref, t_G_ref = out[ref]
            out[mov] = (R_G_ref * R_ref_V * R_V_B, t_G_ref + R_G_ref.apply(O + R_ref_V.apply(t_V_B)))
        return out

    def markers(pose_set, with_points: bool):
        labels, cols = [], []
        for body, names in MARKERS.items():
            R, tr = pose_set[body]
            for name, p in zip(names, GEOMETRY[body]):
                labels.append(name)
                cols.append(R.apply(p) + tr)
        if with_points:
            for joint, (ref, _, pts) in JOINTS.items():
                R, tr = pose_set[ref]
                for k, p in pts.items():
                    labels.append(f"{joint}_{k}")
                    cols.append(R.apply(np.asarray(p)) + tr)
        xyz = np.stack(cols, axis=1)
        if mirror:
            xyz = xyz * np.array([-1.0, 1.0, 1.0])
        return labels, xyz

    labels, xyz = markers(poses(False), True)
    write_c3d(folder / "static.c3d", labels, xyz, RATE)
    labels, xyz = markers(poses(True), False)
    write_c3d(folder / "walk.c3d", labels, xyz, RATE)
    session = {
        "specimen": "CHAIN", "rigid_bodies": MARKERS, "neutral": {"trial": "static.c3d"},
        "joints": {j: {"reference": ref, "moving": mov,
                       "virtual_points": {k: {"trial": "static.c3d", "marker": f"{j}_{k}"} for k in "PQR"}}
                   for j, (ref, mov, _) in JOINTS.items()},
        "trials": ["walk.c3d"], "output": "out", "side": "left" if mirror else "right",
    }
    (folder / "session.yaml").write_text(yaml.safe_dump(session, sort_keys=False))
    return folder / "session.yaml"


def screw_truth(R_net: Rotation, d: np.ndarray):
    """Independent screw parameters of p -> R p + d: (theta, axis n, slide s, the axis point nearest O)."""
    rotvec = R_net.as_rotvec()
    theta = np.linalg.norm(rotvec, axis=-1)
    with np.errstate(invalid="ignore"):
        n = rotvec / theta[:, None]  # NaN where theta = 0: no axis
    s = (n * d).sum(-1)
    points = []
    for R, di, ni, si in zip(R_net.as_matrix(), d, n, s):  # (I - R) p = d - s n, with p . n = 0
        if not np.isfinite(ni).all():
            points.append(np.full(3, np.nan))
            continue
        A = np.vstack([np.eye(3) - R, ni[None]])
        points.append(np.linalg.lstsq(A, np.concatenate([di - si * ni, [0.0]]), rcond=None)[0])
    return theta, n, s, np.array(points)
