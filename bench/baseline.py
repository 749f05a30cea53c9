"""The straightforward way: what a careful user would write with numpy, scipy and pandas.

The same computation as ``ankle-kin process`` for a session with fixed virtual points and
``neutral: first``: reference geometries (mean in each frame's eq. 1 frame, Procrustes passes), Kabsch
fits with np.linalg.svd, V from P, Q, R, the net rotation relative to A, angles with scipy's Rotation,
pandas CSV in and out. Usage: python bench/baseline.py SESSION.yaml OUT.csv
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy.spatial.transform import Rotation


def read_fp(path: Path):
    with open(path) as fh:
        header = {}
        for skip, line in enumerate(fh):  # noqa: B007 (the header's length, used below)
            if not line.strip():
                break
            k, _, v = line.partition(":")
            header[k.strip().lower()] = v.strip()
    df = pd.read_csv(path, skiprows=skip + 1, index_col=False, na_values=["MISSING"])
    return df, float(header["frequency"])


def eq1(p, q, r):
    i = (q - p) / np.linalg.norm(q - p, axis=-1, keepdims=True)
    n = np.cross(q - p, r - p)
    j = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return np.stack([i, j, np.cross(i, j)], axis=-1), p


def kabsch(body, x):
    seen = np.isfinite(x).all(-1)
    w = seen.astype(float)
    x0 = np.where(seen[..., None], x, 0.0)
    n = np.maximum(w.sum(1), 1)[:, None]
    cG = (w[..., None] * x0).sum(1) / n
    cB = (w @ body) / n
    H = np.einsum("fmi,fmj->fij", (body[None] - cB[:, None]) * w[..., None], (x0 - cG[:, None]) * w[..., None])
    U, S, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.transpose(0, 2, 1) @ U.transpose(0, 2, 1)))
    D = np.ones((len(x), 3))
    D[:, 2] = d
    R = Vt.transpose(0, 2, 1) @ (D[:, :, None] * U.transpose(0, 2, 1))
    t = cG - np.einsum("fij,fj->fi", R, cB)
    bad = seen.sum(1) < 3
    R[bad], t[bad] = np.nan, np.nan
    res = np.einsum("fij,mj->fmi", R, body) + t[:, None] - x
    rms = np.sqrt(np.where(seen, (res**2).sum(-1), 0).sum(1) / seen.sum(1))
    rms[bad] = np.nan
    return R, rms, seen.sum(1)


def geometry(x):
    X = x[np.isfinite(x).all(axis=(1, 2))]
    step = 1
    while -(-len(X) // step) > 4000:  # as ankle-kin: at most 4000 evenly spaced frames, every 2^k-th
        step *= 2
    X = X[::step]
    R, t = eq1(X[:, 0], X[:, 1], X[:, 2])
    body = np.einsum("fji,fmj->fmi", R, X - t[:, None]).mean(0)
    for _ in range(3):
        R, _, _ = kabsch(body, X)
        c = X.mean(1) - np.einsum("fij,j->fi", R, body.mean(0))
        body = np.einsum("fji,fmj->fmi", R, X - c[:, None]).mean(0)
    R0, t0 = eq1(body[0], body[1], body[2])
    return (body - t0) @ R0


def main(session_path: str, out_path: str) -> None:
    s = yaml.safe_load(Path(session_path).read_text())
    base = Path(session_path).parent
    df, rate = read_fp(base / s["trials"][0])
    def markers(body):
        return np.stack([df[[f"{m} x", f"{m} y", f"{m} z"]].to_numpy(float) for m in s["rigid_bodies"][body]], 1)
    xa, xb = markers(s["reference"]), markers(s["moving"])
    RA, rmsA, nA = kabsch(geometry(xa), xa)
    RB, rmsB, nB = kabsch(geometry(xb), xb)
    P, Q, R = (np.array(s["virtual_points"][k], float) for k in "PQR")
    x = (P - Q) / np.linalg.norm(P - Q)
    O = P + np.dot(R - P, Q - P) / np.dot(Q - P, Q - P) * (Q - P)
    y = (R - O) / np.linalg.norm(R - O)
    R_A_V = np.stack([x, y, np.cross(x, y)], -1)
    R_V_B = R_A_V.T @ RA.transpose(0, 2, 1) @ RB
    ok = np.isfinite(R_V_B).all(axis=(1, 2))
    i0 = int(np.flatnonzero(ok)[0])
    R_net = R_V_B @ R_V_B[i0].T
    rot = Rotation.from_matrix(R_net[ok])
    out = np.full((len(df), 7), np.nan)
    out[ok, :3] = rot.as_euler("xyz", degrees=True)
    rv = rot.as_rotvec()
    out[ok, 3] = np.degrees(np.linalg.norm(rv, axis=1))
    with np.errstate(invalid="ignore"):
        out[ok, 4:] = rv / np.linalg.norm(rv, axis=1, keepdims=True)
    frames = df["Frame"].to_numpy()
    table = pd.DataFrame({"frame": frames, "time_s": (frames - frames[0]) / rate,
                          "alpha_deg": out[:, 0], "beta_deg": out[:, 1], "gamma_deg": out[:, 2], "theta_deg": out[:, 3],
                          "axis_x": out[:, 4], "axis_y": out[:, 5], "axis_z": out[:, 6],
                          "reference_rms_mm": rmsA, "moving_rms_mm": rmsB,
                          "reference_markers": nA, "moving_markers": nB})
    table["status"] = np.where(ok, "ok", "missing")
    table.to_csv(out_path, index=False)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
