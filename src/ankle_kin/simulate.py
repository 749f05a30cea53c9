"""Synthetic specimens with a known answer (``ankle-kin simulate``).

Markers are built from a known motion, so the truth comes from the construction, never from the
pipeline: the truth tables decompose the known rotation with scipy (an implementation independent
of ``ankle_kin.geometry``).

Two specimens:

- ``goniometer``: the paper's Figure 6 rig. A on a vertical bar, B on the goniometer's arm, which
  turns about the hinge axis h. P and Q are digitized near either end of the hinge (line PQ tilted
  from h by ``misalign_deg``), R on top of the bar. 13 static trials from -30 to +30 deg.
- ``ankle``: a shank A (4 markers) and a foot B (3 markers). The foot turns about a talocrural axis
  through points near the malleoli (tilted ``misalign_deg`` from PQ) and about a subtalar axis; the
  shank sways; markers drop out in gaps. Digitizations of P, Q, R, a static trial, two motion trials.

The truth is the rotation of B relative to A since neutral, expressed in the *intended* virtual frame
V (the one the true P, Q, R define). ``tip_error_mm`` misplaces the probe tip on each landmark
(Gaussian, that SD per coordinate), so the measured V differs from the intended one, as in a lab.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .io.c3d import write_c3d
from .io.ndi_text import format_ndi_text

PAPER_TIP_MM = (27.7, 136.1, 7.9)
PROBE_LOCAL = np.array([[0.0, 0.0, 0.0], [60.0, 0.0, 0.0], [20.0, 0.0, -40.0]])  # its eq. 1 frame


def _R(rotvec) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(rotvec, dtype=float)).as_matrix()


def _rpy(rpy_deg) -> np.ndarray:
    """R = Rz(g) Ry(b) Rx(a) from (..., 3) degrees (scipy 'xyz' extrinsic)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", np.asarray(rpy_deg, dtype=float), degrees=True).as_matrix()


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _tilt(axis: np.ndarray, deg: float, toward: np.ndarray) -> np.ndarray:
    """``axis`` turned by ``deg`` toward the part of ``toward`` perpendicular to it."""
    perp = _unit(toward - (toward @ axis) * axis)
    return np.cos(np.radians(deg)) * axis + np.sin(np.radians(deg)) * perp


def truth_table(frames: np.ndarray, rate_hz: float, R_net_V: np.ndarray, nominal_deg: float | None = None):
    """Ground truth of a trial: the known net rotation (F, 3, 3) decomposed by scipy."""
    import pandas as pd
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_matrix(R_net_V)
    rpy = rot.as_euler("xyz", degrees=True)  # extrinsic x, y, z: R = Rz Ry Rx, eq. 12
    df = pd.DataFrame({
        "frame": frames, "time_s": (frames - frames[0]) / rate_hz,
        "alpha_deg": rpy[:, 0], "beta_deg": rpy[:, 1], "gamma_deg": rpy[:, 2],
        "theta_deg": np.degrees(rot.magnitude()),
    })
    if nominal_deg is not None:
        df["nominal_deg"] = nominal_deg
    return df


def _write_trial(path_stem: Path, fmt: str, labels, xyz, rate_hz, units="mm") -> Path:
    if fmt == "c3d":
        path = path_stem.with_suffix(".c3d")
        write_c3d(path, list(labels), xyz, rate_hz, units=units)
    else:
        path = path_stem.with_suffix("." + fmt)
        path.write_text(format_ndi_text(list(labels), xyz, rate_hz, units=units,
                                        delimiter="\t" if fmt == "tsv" else ","))
    return path


@dataclass
class _Sim:
    out: Path
    rng: np.random.Generator
    noise_mm: float
    tip_error_mm: float
    rate_hz: float

    def noisy(self, xyz: np.ndarray) -> np.ndarray:
        if self.noise_mm > 0:
            return xyz + self.rng.normal(0.0, self.noise_mm, xyz.shape)
        return xyz

    def misplaced(self, p: np.ndarray) -> np.ndarray:
        if self.tip_error_mm > 0:
            return p + self.rng.normal(0.0, self.tip_error_mm, 3)
        return p

    def probe(self, tip_G: np.ndarray, R_G_base: np.ndarray, t: np.ndarray, wobble_deg: float = 8.0) -> np.ndarray:
        """Probe markers (F, 3, 3) holding the tip on ``tip_G`` (F, 3) while the probe wobbles about it."""
        w = 2 * np.pi * t
        R_G_probe = R_G_base @ _rpy(np.stack([wobble_deg * np.sin(0.7 * w), wobble_deg * np.cos(0.5 * w),
                                              0.5 * wobble_deg * np.sin(0.9 * w)], -1))
        origin = tip_G - np.einsum("fij,j->fi", R_G_probe, np.array(PAPER_TIP_MM))
        return np.einsum("fij,mj->fmi", R_G_probe, PROBE_LOCAL) + origin[:, None]


def _session_yaml(out: Path, session: dict, comment: str) -> Path:
    import yaml

    path = out / "session.yaml"
    path.write_text(comment + yaml.safe_dump(session, sort_keys=False))
    return path


def _base_session(specimen: str, bodies: dict, trials: list, neutral) -> dict:
    return {
        "specimen": specimen, "units": "mm", "rate_hz": 100.0,
        "rigid_bodies": bodies,
        "probe": {"body": "probe", "tip": list(PAPER_TIP_MM)},
        "reference": list(bodies)[0], "moving": list(bodies)[1],
        "virtual_points": {"P": "digitize_P", "Q": "digitize_Q", "R": "digitize_R"},
        "neutral": neutral, "trials": trials, "output": "out",
    }


def write_goniometer(out_dir: str | Path, *, seed: int = 0, noise_mm: float = 0.1, tip_error_mm: float = 0.0,
                     misalign_deg: float = 0.0, fmt: str = "c3d", frames: int = 200, rate_hz: float = 100.0) -> dict:
    """The paper's Figure 6 validation rig; returns {'session': path, 'trials': [...], 'hinge_V': ...}."""
    out = Path(out_dir)
    (out / "truth").mkdir(parents=True, exist_ok=True)
    sim = _Sim(out, np.random.default_rng(seed), noise_mm, tip_error_mm, rate_hz)
    fmt_cal = "c3d" if fmt == "mixed" else fmt
    R_G_rig = _rpy([8.0, -15.0, 130.0])  # the rig stands somewhere in the lab
    t_G_rig = np.array([-350.0, 420.0, -2300.0])

    def to_G(p_rig):
        return np.asarray(p_rig) @ R_G_rig.T + t_G_rig

    h_rig = np.array([1.0, 0.0, 0.0])  # hinge axis, through the rig origin C
    u_rig = _tilt(h_rig, misalign_deg, np.array([0.0, 1.0, 0.3]))  # mostly horizontal: O stays inside PQ
    P_true, Q_true, R_true = 22.0 * u_rig, -22.0 * u_rig, np.array([3.0, 0.0, 320.0])
    bar = np.array([[-30.0, 25.0, 120.0], [40.0, 20.0, 150.0], [0.0, 30.0, 215.0]])
    arm = np.array([[-25.0, 22.0, -120.0], [35.0, 18.0, -165.0], [5.0, 26.0, -225.0]])
    labels_A, labels_B = ["A1", "A2", "A3"], ["B1", "B2", "B3"]
    # digitizations (the rig is still; the probe wobbles about its tip)
    for name, p in (("P", P_true), ("Q", Q_true), ("R", R_true)):
        t = np.arange(frames) / rate_hz
        tip = np.broadcast_to(to_G(sim.misplaced(p)), (frames, 3))
        xyz = np.concatenate([np.broadcast_to(to_G(bar), (frames, 3, 3)), np.broadcast_to(to_G(arm), (frames, 3, 3)),
                              sim.probe(tip, R_G_rig @ _rpy([100.0, 0.0, 20.0]), t)], axis=1)
        _write_trial(out / f"digitize_{name}", fmt_cal, labels_A + labels_B + ["PR1", "PR2", "PR3"], sim.noisy(xyz),
                     rate_hz)
    # intended V in the rig frame, and the hinge axis in it
    x = _unit(P_true - Q_true)
    O = Q_true + ((R_true - Q_true) @ x) * x
    y = _unit(R_true - O)
    R_rig_V = np.stack([x, y, np.cross(x, y)], -1)
    hinge_V = R_rig_V.T @ h_rig
    trials = []
    for nominal in range(-30, 31, 5):
        stem = f"angle_{'m' if nominal < 0 else 'p'}{abs(nominal):02d}"
        R_arm = _R(np.radians(nominal) * h_rig)
        xyz = np.concatenate([np.broadcast_to(to_G(bar), (frames, 3, 3)),
                              np.broadcast_to(to_G(arm @ R_arm.T), (frames, 3, 3))], axis=1)
        path = _write_trial(out / stem, fmt, labels_A + labels_B, sim.noisy(xyz), rate_hz)
        R_net_V = np.broadcast_to(_R(np.radians(nominal) * hinge_V), (frames, 3, 3))
        truth_table(np.arange(1, frames + 1), rate_hz, R_net_V, nominal).to_csv(
            out / "truth" / f"{stem}.csv", index=False, float_format="%.10g")
        trials.append({"file": path.name, "nominal_deg": nominal})
    session = _base_session("GONIOMETER", {"bar": labels_A, "arm": labels_B, "probe": ["PR1", "PR2", "PR3"]},
                            trials, {"trial": "angle_p00." + ("c3d" if fmt in ("c3d", "mixed") else fmt)})
    ext = "c3d" if fmt_cal == "c3d" else fmt_cal
    session["virtual_points"] = {k: f"digitize_{k}.{ext}" for k in "PQR"}
    path = _session_yaml(out, session, f"# Simulated goniometer (Pontius & Kim 2021, Fig. 6): seed {seed}, noise "
                         f"{noise_mm} mm, tip error {tip_error_mm} mm, PQ misaligned {misalign_deg} deg from the "
                         "hinge.\n"
                         "# Ground truth: truth/<trial>.csv (from the construction).\n")
    return {"session": path, "trials": [t["file"] for t in trials], "hinge_V": hinge_V}


def ankle_motion(t: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Talocrural and subtalar angles (radians, (F,)) of a known motion, 0 at t = 0."""
    w = 2 * np.pi * np.asarray(t, dtype=float)
    if kind == "walk_01":
        return np.radians(25 * np.sin(0.5 * w)), np.radians(8 * np.sin(0.8 * w))
    return np.radians(-30 * np.sin(0.4 * w) ** 2 + 15 * np.sin(0.9 * w)), np.radians(-10 * np.sin(0.6 * w))


@dataclass
class AnkleSpecimen:
    """True geometry in the intended V (mm); the foot frame equals V at neutral."""

    P_V = np.array([38.0, 0.0, 0.0])
    Q_V = np.array([-34.0, 0.0, 0.0])
    R_V = np.array([0.0, 115.0, 0.0])
    shank_V = np.array([[30.0, 160.0, -40.0], [-25.0, 185.0, -45.0], [12.0, 240.0, -30.0], [40.0, 265.0, -52.0]])
    foot_V = np.array([[5.0, -45.0, -125.0], [35.0, -62.0, -60.0], [-32.0, -58.0, -72.0]])
    # subtalar axis: anterior (-z), up (+y) and medial (-x), about 42 deg up and 23 deg medial (Inman)
    subtalar_V = _unit([-0.39 * 0.74, 0.67, -0.92 * 0.74])
    R_G_V0 = _rpy([12.0, -20.0, 35.0])
    t_G_V0 = np.array([210.0, -150.0, -2000.0])
    shank_labels = ("SH1", "SH2", "SH3", "SH4")
    foot_labels = ("FT1", "FT2", "FT3")

    def shank_pose(self, t: np.ndarray, sway_deg: float, sway_mm: float):
        """Lab pose of V over time, a slow sway: ``R_G_V`` (F, 3, 3), ``t_G_V`` (F, 3)."""
        w = 2 * np.pi * np.asarray(t, dtype=float)
        rpy = np.stack([sway_deg * np.sin(0.31 * w), 0.7 * sway_deg * np.sin(0.53 * w + 1.0),
                        0.5 * sway_deg * np.sin(0.23 * w + 2.0)], -1)
        R_G_V = self.R_G_V0 @ _rpy(rpy)
        t_G_V = self.t_G_V0 + sway_mm * np.stack([np.sin(0.27 * w), np.sin(0.41 * w + 0.5), 0.5 * np.sin(0.19 * w)], -1)
        return R_G_V, t_G_V

    def markers(self, R_G_V, t_G_V, R_net_V=None, extra_V: dict | None = None):
        """Shank and foot markers (and extra points given in V) in G: labels, xyz (F, M, 3)."""
        F = R_G_V.shape[0]
        R_net_V = np.broadcast_to(np.eye(3), (F, 3, 3)) if R_net_V is None else R_net_V
        shank = np.einsum("fij,mj->fmi", R_G_V, self.shank_V) + t_G_V[:, None]
        foot_V = np.einsum("fij,mj->fmi", R_net_V, self.foot_V)  # about V's origin (ankle centre)
        foot = np.einsum("fij,fmj->fmi", R_G_V, foot_V) + t_G_V[:, None]
        labels, parts = list(self.shank_labels) + list(self.foot_labels), [shank, foot]
        for name, p_V in (extra_V or {}).items():
            labels.append(name)
            parts.append((np.einsum("fij,j->fi", R_G_V, p_V) + t_G_V)[:, None])
        return labels, np.concatenate(parts, axis=1)


def write_ankle_specimen(out_dir: str | Path, *, seed: int = 0, noise_mm: float = 0.0, tip_error_mm: float = 0.0,
                         misalign_deg: float = 4.0, fmt: str = "mixed", frames: int = 400, rate_hz: float = 100.0,
                         text_units: str = "mm", sway_scale: float = 1.0) -> dict:
    """A synthetic ankle: session.yaml, digitize_{P,Q,R}, static, walk_01, walk_02, truth/<trial>.csv.

    ``fmt='mixed'`` writes C3D files and walk_02 as a First Principles CSV.
    """
    out = Path(out_dir)
    (out / "truth").mkdir(parents=True, exist_ok=True)
    sim = _Sim(out, np.random.default_rng(seed), noise_mm, tip_error_mm, rate_hz)
    spec = AnkleSpecimen()
    fmt_main = "c3d" if fmt == "mixed" else fmt
    sway_deg, sway_mm = 3.0 * sway_scale, 12.0 * sway_scale
    # the talocrural axis: through the ankle centre, tilted from PQ (V's x)
    talocrural_V = _tilt(np.array([1.0, 0.0, 0.0]), misalign_deg, np.array([0.0, -0.5, 1.0]))
    names = {}
    for name, start in (("P", 1.0), ("Q", 2.0), ("R", 3.0)):
        t = start + np.arange(60) / rate_hz
        R_G_V, t_G_V = spec.shank_pose(t, sway_deg, sway_mm)
        labels, xyz = spec.markers(R_G_V, t_G_V)
        p_V = sim.misplaced(getattr(spec, f"{name}_V"))
        tip_G = np.einsum("fij,j->fi", R_G_V, p_V) + t_G_V
        xyz = np.concatenate([xyz, sim.probe(tip_G, spec.R_G_V0 @ _rpy([20.0, -10.0, 5.0]), t)], axis=1)
        names[name] = _write_trial(out / f"digitize_{name}", fmt_main, labels + ["PR1", "PR2", "PR3"],
                                   sim.noisy(xyz), rate_hz, text_units).name
    t = np.arange(100) / rate_hz
    R_G_V, t_G_V = spec.shank_pose(t, sway_deg / 6, sway_mm / 12)
    labels, xyz = spec.markers(R_G_V, t_G_V, extra_V={"MED_MALL": spec.Q_V})
    static = _write_trial(out / "static", fmt_main, labels, sim.noisy(xyz), rate_hz, text_units).name
    trials = []
    for stem in ("walk_01", "walk_02"):
        t = np.arange(frames) / rate_hz
        talo, sub = ankle_motion(t, stem)
        R_net_V = _R(talo[:, None] * talocrural_V) @ _R(sub[:, None] * spec.subtalar_V)
        R_G_V, t_G_V = spec.shank_pose(t + 5.0, sway_deg, sway_mm)
        labels, xyz = spec.markers(R_G_V, t_G_V, R_net_V)
        xyz = sim.noisy(xyz)
        g = frames // 4
        xyz[g : g + 12, 5] = np.nan  # FT2 hidden: the 3-marker foot cannot be fitted
        xyz[2 * g : 2 * g + 20, 2] = np.nan  # SH3 hidden: the shank still has 3 of 4
        xyz[3 * g : 3 * g + 5, 0:2] = np.nan  # SH1, SH2 hidden: the shank cannot be fitted
        trial_fmt = "csv" if (fmt == "mixed" and stem == "walk_02") else fmt_main
        trials.append(_write_trial(out / stem, trial_fmt, labels, xyz, rate_hz, text_units).name)
        truth_table(np.arange(1, frames + 1), rate_hz, R_net_V).to_csv(
            out / "truth" / f"{stem}.csv", index=False, float_format="%.10g")
    session = _base_session("SIM_ANKLE", {"shank": list(spec.shank_labels), "foot": list(spec.foot_labels),
                                          "probe": ["PR1", "PR2", "PR3"]}, trials, {"trial": static})
    session["virtual_points"] = names
    path = _session_yaml(out, session, f"# Simulated ankle (ankle-kin simulate ankle): seed {seed}, "
                         f"noise {noise_mm} mm, tip error {tip_error_mm} mm, talocrural axis {misalign_deg} deg "
                         "from PQ.\n"
                         "# Ground truth: truth/<trial>.csv (from the construction).\n")
    return {"session": path, "trials": trials, "spec": spec, "talocrural_V": talocrural_V}
