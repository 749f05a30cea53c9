"""Bench inputs (written once to build/bench/, not committed): First Principles CSVs of 500,000 and
2,000,000 frames, a 60,000-frame C3D (3 bodies of 3 markers each, gaps), their sessions, and 200 small specimens."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "bench"

SHANK = np.array([[30.0, 160.0, -40.0], [-25.0, 185.0, -45.0], [12.0, 240.0, -30.0]])
FOOT = np.array([[5.0, -45.0, -125.0], [35.0, -62.0, -60.0], [-32.0, -58.0, -72.0]])
THIGH = np.array([[20.0, 420.0, -60.0], [-30.0, 470.0, -55.0], [15.0, 520.0, -70.0]])
LABELS = ["SH1", "SH2", "SH3", "FT1", "FT2", "FT3", "TH1", "TH2", "TH3"]


def markers(n: int, rate: float = 300.0, seed: int = 0) -> np.ndarray:
    """(n, 9, 3) mm: a swaying shank, a foot turning about the ankle, a thigh; 0.1 mm noise; 1 % gaps."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    w = 2 * np.pi * t
    sway = Rotation.from_euler("xyz", np.stack([3 * np.sin(0.3 * w), 2 * np.sin(0.5 * w), np.sin(0.2 * w)], -1),
                               degrees=True).as_matrix()
    R_G_V = Rotation.from_euler("xyz", [12, -20, 35], degrees=True).as_matrix() @ sway
    t_G_V = np.array([210.0, -150.0, -2000.0]) + 10 * np.stack([np.sin(0.3 * w), np.sin(0.4 * w), 0 * w], -1)
    joint = Rotation.from_euler("xyz", np.stack([25 * np.sin(0.9 * w), 6 * np.sin(1.3 * w), 9 * np.sin(0.7 * w)], -1),
                                degrees=True).as_matrix()
    shank = np.einsum("fij,mj->fmi", R_G_V, SHANK)
    foot = np.einsum("fij,fjk,mk->fmi", R_G_V, joint, FOOT)
    thigh = np.einsum("fij,mj->fmi", R_G_V, THIGH)
    xyz = np.concatenate([shank, foot, thigh], axis=1) + t_G_V[:, None] + rng.normal(0, 0.1, (n, 9, 3))
    for _ in range(n // 500):  # gaps of 1-30 frames in random markers
        m, start, length = rng.integers(0, 9), rng.integers(0, n - 30), rng.integers(1, 31)
        xyz[start : start + length, m] = np.nan
    return xyz


def write_fp_csv(path: Path, xyz: np.ndarray, rate: float) -> None:
    """A First Principles export, written with pyarrow (with the trailing delimiter real exports have)."""
    import pyarrow as pa
    import pyarrow.csv as pv

    n = len(xyz)
    cols = [pa.array(np.arange(1, n + 1))] + [pa.array(xyz[:, m, k], from_pandas=True)
                                              for m in range(9) for k in range(3)]
    cols.append(pa.nulls(n, pa.string()))
    names = ["Frame"] + [f"{lab} {ax}" for lab in LABELS for ax in "xyz"] + [""]
    with open(path, "wb") as fh:
        fh.write(f"Number of frames: {n}\nFrequency: {rate:g}\nUnits: mm\n\n".encode())
        fh.write((",".join(names) + "\n").encode())
        pv.write_csv(pa.Table.from_arrays(cols, names=[f"c{i}" for i in range(len(cols))]), fh,
                     pv.WriteOptions(include_header=False, quoting_style="none"))


def session(trial: str) -> dict:
    return {
        "specimen": Path(trial).stem, "units": "mm",
        "rigid_bodies": {"shank": LABELS[0:3], "foot": LABELS[3:6], "thigh": LABELS[6:9]},
        "reference": "shank", "moving": "foot",
        "virtual_points": {"P": [38.0, 0.0, 0.0], "Q": [-34.0, 0.0, 0.0], "R": [0.0, 115.0, 0.0]},
        "neutral": "first", "trials": [trial], "output": "out",
    }


def main(force: bool = False, only: str | None = None) -> Path:
    """Write the missing inputs (all of them with ``force``); ``only="c3d"``: the 60,000-frame C3D alone."""
    from ankle_kin.io.c3d import write_c3d
    from ankle_kin.simulate import write_ankle_specimen

    OUT.mkdir(parents=True, exist_ok=True)
    c3d = OUT / "long_60k.c3d"
    if force or not c3d.is_file():
        write_c3d(c3d, LABELS, markers(60_000, seed=1), 300.0)
        (OUT / "long_60k.yaml").write_text(yaml.safe_dump(session(c3d.name), sort_keys=False))
    if only == "c3d":
        return OUT
    big = OUT / "long_500k.csv"
    if force or not big.is_file():
        write_fp_csv(big, markers(500_000), 300.0)
        (OUT / "long_500k.yaml").write_text(yaml.safe_dump(session(big.name), sort_keys=False))
    huge = OUT / "long_2m.csv"  # for the memory bar: peak memory must not grow with the trial
    if force or not huge.is_file():
        write_fp_csv(huge, markers(2_000_000, seed=2), 300.0)
        (OUT / "long_2m.yaml").write_text(yaml.safe_dump(session(huge.name), sort_keys=False))
    many = OUT / "batch"
    if force or not (many / "S199" / "session.yaml").is_file():
        for i in range(200):
            write_ankle_specimen(many / f"S{i:03d}", seed=i, frames=200)
    return OUT


if __name__ == "__main__":
    print(main(force="--force" in sys.argv, only="c3d" if "--only-c3d" in sys.argv else None))
