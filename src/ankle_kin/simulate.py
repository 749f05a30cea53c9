"""Synthetic specimens with a known answer: markers built from a known motion, so the truth comes
from the construction, never from the pipeline.

The ankle specimen: a shank cluster A (4 markers), a foot cluster B (3 markers), the paper's probe
(tip 27.7, 136.1, 7.9 mm in its eq. 1 frame). The true virtual frame V is defined by the true
P (lateral malleolus), Q (medial malleolus) and R (anterior tibia); the foot rotates about V's
origin by ``R_net_V = Rz(gamma) Ry(beta) Rx(alpha)`` (eq. 12) from the neutral pose, while the
shank sways in the lab.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .geometry.rotations import rpy2mat

PAPER_TIP_MM = (27.7, 136.1, 7.9)


def _rot(rpy_deg) -> np.ndarray:
    a, b, g = np.radians(np.asarray(rpy_deg, dtype=float)).T
    return rpy2mat(a, b, g)


@dataclass
class AnkleSpecimen:
    """True geometry. ``*_V`` are in the true virtual frame V (mm); the foot frame equals V at neutral."""

    P_V: np.ndarray = field(default_factory=lambda: np.array([38.0, 0.0, 0.0]))
    Q_V: np.ndarray = field(default_factory=lambda: np.array([-34.0, 0.0, 0.0]))
    R_V: np.ndarray = field(default_factory=lambda: np.array([0.0, 115.0, 0.0]))
    shank_V: np.ndarray = field(default_factory=lambda: np.array(
        [[30.0, 160.0, -40.0], [-25.0, 185.0, -45.0], [12.0, 240.0, -30.0], [40.0, 265.0, -52.0]]))
    foot_V: np.ndarray = field(default_factory=lambda: np.array(
        [[5.0, -45.0, -125.0], [35.0, -62.0, -60.0], [-32.0, -58.0, -72.0]]))
    probe_local: np.ndarray = field(default_factory=lambda: np.array(
        [[0.0, 0.0, 0.0], [60.0, 0.0, 0.0], [20.0, 0.0, -40.0]]))
    probe_tip: np.ndarray = field(default_factory=lambda: np.array(PAPER_TIP_MM))
    R_G_V0: np.ndarray = field(default_factory=lambda: _rot([12.0, -20.0, 35.0]))
    t_G_V0: np.ndarray = field(default_factory=lambda: np.array([210.0, -150.0, -2000.0]))

    shank_labels = ("SH1", "SH2", "SH3", "SH4")
    foot_labels = ("FT1", "FT2", "FT3")
    probe_labels = ("PR1", "PR2", "PR3")

    def shank_pose(self, t: np.ndarray, sway_deg: float = 3.0, sway_mm: float = 12.0):
        """Lab pose of V over time: ``R_G_V`` (F, 3, 3), ``t_G_V`` (F, 3). A slow sway."""
        w = 2 * np.pi * np.asarray(t, dtype=float)
        rpy = np.stack([sway_deg * np.sin(0.31 * w), 0.7 * sway_deg * np.sin(0.53 * w + 1.0),
                        0.5 * sway_deg * np.sin(0.23 * w + 2.0)], -1)
        R_G_V = self.R_G_V0 @ _rot(rpy)
        t_G_V = self.t_G_V0 + sway_mm * np.stack([np.sin(0.27 * w), np.sin(0.41 * w + 0.5), 0.5 * np.sin(0.19 * w)], -1)
        return R_G_V, t_G_V

    def markers(self, R_G_V, t_G_V, R_net_V=None, extra_V: dict | None = None):
        """Shank and foot markers (and extra points given in V, e.g. a malleolus marker) in G.

        Returns labels (list) and xyz (F, M, 3).
        """
        F = R_G_V.shape[0]
        R_net_V = np.broadcast_to(np.eye(3), (F, 3, 3)) if R_net_V is None else R_net_V
        shank = np.einsum("fij,mj->fmi", R_G_V, self.shank_V) + t_G_V[:, None]
        foot_V = np.einsum("fij,mj->fmi", R_net_V, self.foot_V)  # rotation about V's origin
        foot = np.einsum("fij,fmj->fmi", R_G_V, foot_V) + t_G_V[:, None]
        labels = list(self.shank_labels) + list(self.foot_labels)
        parts = [shank, foot]
        for name, p_V in (extra_V or {}).items():
            labels.append(name)
            parts.append((np.einsum("fij,j->fi", R_G_V, p_V) + t_G_V)[:, None])
        return labels, np.concatenate(parts, axis=1)

    def probe_markers(self, tip_G: np.ndarray, t: np.ndarray, wobble_deg: float = 8.0):
        """Probe markers (F, 3, 3) with the tip held at ``tip_G`` (F, 3) while the probe wobbles."""
        w = 2 * np.pi * np.asarray(t, dtype=float)
        R_G_probe = self.R_G_V0 @ _rot(np.stack([wobble_deg * np.sin(0.7 * w), wobble_deg * np.cos(0.5 * w),
                                                  0.5 * wobble_deg * np.sin(0.9 * w)], -1) + [20.0, -10.0, 5.0])
        origin = tip_G - np.einsum("fij,j->fi", R_G_probe, self.probe_tip)
        return np.einsum("fij,mj->fmi", R_G_probe, self.probe_local) + origin[:, None]


def motion_rpy_deg(t: np.ndarray, kind: str = "walk_01") -> np.ndarray:
    """A known foot motion, degrees (F, 3) of (alpha, beta, gamma), zero at t = 0."""
    w = 2 * np.pi * np.asarray(t, dtype=float)
    if kind == "walk_01":
        return np.stack([25 * np.sin(0.5 * w), 6 * np.sin(0.8 * w), -9 * np.sin(0.35 * w)], -1)
    return np.stack([-30 * np.sin(0.4 * w) ** 2 + 15 * np.sin(0.9 * w), 10 * np.sin(0.6 * w), 12 * np.sin(0.45 * w)], -1)


def truth_table(frames: np.ndarray, rate_hz: float, rpy_deg: np.ndarray):
    """Ground truth of a trial from the construction: the known angles and the angle of the known matrix."""
    import pandas as pd

    R = _rot(rpy_deg)
    cos_theta = np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1)
    return pd.DataFrame({
        "frame": frames, "time_s": (frames - frames[0]) / rate_hz,
        "alpha_deg": rpy_deg[:, 0], "beta_deg": rpy_deg[:, 1], "gamma_deg": rpy_deg[:, 2],
        "theta_deg": np.degrees(np.arccos(cos_theta)),
    })


def write_ankle_specimen(out_dir: str | Path, *, seed: int = 0, noise_mm: float = 0.0, rate_hz: float = 100.0,
                         frames: int = 400, spec: AnkleSpecimen | None = None, text_units: str = "mm",
                         sway_scale: float = 1.0) -> dict:
    """Write a complete synthetic specimen: session.yaml, three digitizations, a static trial, two motion
    trials (``walk_01.c3d`` and the First Principles export ``walk_02.csv``) and ``truth/<trial>.csv``.

    Returns a dict with the specimen and the written paths.
    """
    import yaml

    from .io.c3d import write_c3d
    from .io.ndi_text import format_ndi_text

    out = Path(out_dir)
    (out / "truth").mkdir(parents=True, exist_ok=True)
    spec = spec or AnkleSpecimen()
    rng = np.random.default_rng(seed)

    def noisy(xyz):
        return xyz + rng.normal(0.0, noise_mm, xyz.shape) if noise_mm > 0 else xyz

    written = {}
    # digitizations: the probe tip held on P, Q, R while the shank sways
    for name in ("P", "Q", "R"):
        t = np.arange(60) / rate_hz + {"P": 1.0, "Q": 2.0, "R": 3.0}[name]
        R_G_V, t_G_V = spec.shank_pose(t, 3.0 * sway_scale, 12.0 * sway_scale)
        labels, xyz = spec.markers(R_G_V, t_G_V)
        tip_G = np.einsum("fij,j->fi", R_G_V, getattr(spec, f"{name}_V")) + t_G_V
        xyz = np.concatenate([xyz, spec.probe_markers(tip_G, t)], axis=1)
        labels = labels + list(spec.probe_labels)
        path = out / f"digitize_{name}.c3d"
        write_c3d(path, labels, noisy(xyz), rate_hz)
        written[f"digitize_{name}"] = path
    # static neutral trial, with a real marker on the medial malleolus
    t = np.arange(100) / rate_hz
    R_G_V, t_G_V = spec.shank_pose(t, 0.5 * sway_scale, 1.0 * sway_scale)
    labels, xyz = spec.markers(R_G_V, t_G_V, extra_V={"MED_MALL": spec.Q_V})
    write_c3d(out / "static.c3d", labels, noisy(xyz), rate_hz)
    written["static"] = out / "static.c3d"
    # motion trials with occlusion gaps
    for stem in ("walk_01", "walk_02"):
        t = np.arange(frames) / rate_hz
        rpy = motion_rpy_deg(t, stem)
        R_G_V, t_G_V = spec.shank_pose(t + 5.0, 3.0 * sway_scale, 12.0 * sway_scale)
        labels, xyz = spec.markers(R_G_V, t_G_V, _rot(rpy))
        xyz = noisy(xyz)
        g = frames // 4
        xyz[g : g + 12, 5] = np.nan  # FT2: the foot (3 markers) cannot be fitted
        xyz[2 * g : 2 * g + 20, 2] = np.nan  # SH3: the shank still has 3 of 4
        xyz[3 * g : 3 * g + 5, 0:2] = np.nan  # SH1, SH2: the shank cannot be fitted
        fr = np.arange(1, frames + 1)
        if stem == "walk_01":
            path = out / "walk_01.c3d"
            write_c3d(path, labels, xyz, rate_hz)
        else:
            path = out / "walk_02.csv"
            path.write_text(format_ndi_text(labels, xyz, rate_hz, units=text_units, frames=fr))
        written[stem] = path
        truth_table(fr, rate_hz, rpy).to_csv(out / "truth" / f"{stem}.csv", index=False, float_format="%.10g")
    session = {
        "specimen": "SIM_ANKLE",
        "units": "mm",
        "rate_hz": rate_hz,
        "rigid_bodies": {"shank": list(spec.shank_labels), "foot": list(spec.foot_labels),
                         "probe": list(spec.probe_labels)},
        "probe": {"body": "probe", "tip": [float(v) for v in spec.probe_tip]},
        "reference": "shank",
        "moving": "foot",
        "virtual_points": {"P": "digitize_P.c3d", "Q": "digitize_Q.c3d", "R": "digitize_R.c3d"},
        "neutral": {"trial": "static.c3d"},
        "trials": ["walk_01.c3d", "walk_02.csv"],
        "output": "out",
    }
    header = ("# Synthetic ankle specimen written by `ankle_kin.simulate.write_ankle_specimen`"
              f" (seed {seed}, noise {noise_mm} mm).\n# Ground truth: truth/<trial>.csv.\n")
    (out / "session.yaml").write_text(header + yaml.safe_dump(session, sort_keys=False))
    written["session"] = out / "session.yaml"
    return {"spec": spec, "paths": written}
