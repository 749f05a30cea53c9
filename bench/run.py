"""`make bench`: ankle-kin against a straightforward numpy/scipy/pandas baseline, side by side.

Measures (wall times are the best of N runs, commands run as subprocesses with bytecode caching on; peak
memory is each command's own: the inputs are generated in a subprocess, so this process stays small, since a
child's peak RSS starts from its parent's):
  1. `ankle-kin process` on a 500,000-frame First Principles CSV vs bench/baseline.py (time, peak RSS),
     and that both give the same angles; and against the floor for the same work measured in this run
     (bench/floor.py: imports, parsing, core math, CSV writing, hashing, each alone);
  2. `ankle-kin process` on a 60,000-frame C3D (whole command), and its floor;
  2b. peak memory of `ankle-kin process` on a 2,000,000-frame CSV (flat: the trial is streamed);
  3. the core math (fit two bodies, V transform, net rotation, angles) in frames per second on one core,
     beside np.linalg.svd fits;
  4. `ankle-kin --help`;
  5. `ankle-kin batch` over 200 small specimens with 1 and 2 workers, and a shell loop of `ankle-kin process`;
  6. the fixed cost per trial: the 60k C3D and its floor in interleaved repetitions, wall and CPU seconds
     (bench/fixed_cost.py; ``AGAINST=rev[,rev...] make bench`` times those revisions' trees beside this one).
Inputs are generated once into build/bench/ (bench/make_data.py).
"""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "build" / "bench"
BIN = Path(sys.executable).parent
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
ENV.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")


def run(cmd: list[str], cwd: Path = BENCH) -> tuple[float, float]:
    """Wall seconds and peak RSS (MiB) of one subprocess."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert proc.stderr is not None
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"failed: {' '.join(cmd)}: {proc.stderr.read().decode()[-400:]}")
    return wall, usage.ru_maxrss / 1024.0


def best(cmd: list[str], n: int, cwd: Path = BENCH) -> tuple[float, float, float]:
    """(best wall, median wall, peak MiB) over n runs."""
    runs = [run(cmd, cwd) for _ in range(n)]
    walls = sorted(w for w, _ in runs)
    return walls[0], walls[len(walls) // 2], max(m for _, m in runs)


def core_math(n: int = 1_000_000) -> tuple[float, float, float]:
    """Frames per second of the core math: ankle-kin's private kernels (the floor), the public route
    (``fit_rigid`` + ``angles_from_poses``, what the pipeline runs), and np.linalg.svd fits + the same chain."""
    from scipy.spatial.transform import Rotation

    from ankle_kin.geometry._kernels import CHUNK, PlanarBody, angles_T, net_rotation_T
    from ankle_kin.geometry.frames import fit_rigid_svd
    from ankle_kin.model.angles import R_V_B_from_poses, angles_from_poses, decompose, net_rotation_relative

    rng = np.random.default_rng(0)
    body_A = np.array([[30.0, 160.0, -40.0], [-25.0, 185.0, -45.0], [12.0, 240.0, -30.0]])
    body_B = np.array([[5.0, -45.0, -125.0], [35.0, -62.0, -60.0], [-32.0, -58.0, -72.0]])
    R_G_A = Rotation.random(n, random_state=1).as_matrix()
    joint = Rotation.from_rotvec(rng.normal(0, 0.3, (n, 3))).as_matrix()
    xa = np.einsum("fij,mj->fmi", R_G_A, body_A) + rng.normal(0, 0.1, (n, 3, 3))
    xb = np.einsum("fij,mj->fmi", R_G_A @ joint, body_B) + rng.normal(0, 0.1, (n, 3, 3))
    R_A_V = Rotation.random(random_state=2).as_matrix()
    # as in the pipeline: each body's geometry in its own eq. 1 frame (reference_geometry)
    from ankle_kin.geometry.frames import reference_geometry

    geo_A, geo_B = reference_geometry(xa[:2000], "A", "bench"), reference_geometry(xb[:2000], "B", "bench")
    from ankle_kin.geometry.frames import fit_rigid

    # the neutral: both clusters as built (joint rotation = identity), fitted with these geometries
    R_A_B0 = fit_rigid(geo_A, body_A[None])[0][0].T @ fit_rigid(geo_B, body_B[None])[0][0]
    R_V_B0 = R_A_V.T @ R_A_B0
    body_A, body_B = geo_A, geo_B
    GA, GB = np.ascontiguousarray(xa.transpose(1, 2, 0)), np.ascontiguousarray(xb.transpose(1, 2, 0))
    fa, fb = PlanarBody(body_A), PlanarBody(body_B)
    out = np.empty(n)
    best_s = np.inf
    for _ in range(3):
        t = time.perf_counter()
        for s in range(0, n, CHUNK):
            RA, _, _ = fa.fit(GA[:, :, s : s + CHUNK])
            RB, _, _ = fb.fit(GB[:, :, s : s + CHUNK])
            alpha, beta, gamma, theta, axis = angles_T(net_rotation_T(RA, RB, R_A_V, R_V_B0))
            out[s : s + CHUNK] = theta
        best_s = min(best_s, time.perf_counter() - t)
    public_s = np.inf
    for _ in range(3):
        t = time.perf_counter()
        for s in range(0, n, 16384):  # the pipeline's chunk of frames
            cols = angles_from_poses(fit_rigid(body_A, xa[s : s + 16384])[0], fit_rigid(body_B, xb[s : s + 16384])[0],
                                     R_A_V, R_A_B0)
        public_s = min(public_s, time.perf_counter() - t)
    m = 100_000  # the SVD route, on a slice (it is slow)
    t = time.perf_counter()
    ref = decompose(net_rotation_relative(R_V_B_from_poses(R_A_V, fit_rigid_svd(body_A, xa[:m])[0],
                                                           fit_rigid_svd(body_B, xb[:m])[0]), R_V_B0))
    svd_s = (time.perf_counter() - t) * n / m
    assert np.abs(ref["theta"] - out[:m]).max() < 1e-9, "fast path disagrees with the SVD route"
    assert np.abs(np.radians(cols["theta_deg"]) - out[s:]).max() < 1e-9, "public route disagrees with the kernels"
    return n / best_s, n / public_s, n / svd_s


def floor(trial: str, table: Path) -> dict[str, float]:
    import json

    out = subprocess.run([str(BIN / "python"), str(ROOT / "bench" / "floor.py"), trial, str(table)], cwd=BENCH, env=ENV,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main() -> None:
    subprocess.run([str(BIN / "python"), str(ROOT / "bench" / "make_data.py")], check=True, env=ENV,
                   stdout=subprocess.DEVNULL)  # not in this process: its memory would count in every child's peak
    ak = str(BIN / "ankle-kin")
    py = str(BIN / "python")
    rows = []

    # warm the bytecode caches and the page cache
    run([ak, "process", "long_60k.yaml", "--out", "out60k", "-q"])

    t_ak, med_ak, mem_ak = best([ak, "process", "long_500k.yaml", "--out", "out500k", "-q"], 3)
    t_bl, med_bl, mem_bl = best([py, str(ROOT / "bench" / "baseline.py"), "long_500k.yaml", "baseline_500k.csv"], 2)
    t60, med60, mem60 = best([ak, "process", "long_60k.yaml", "--out", "out60k", "-q"], 7)
    floors: dict[str, list[dict[str, float]]] = {"500k": [], "60k": []}
    for _ in range(2):  # the floors, between runs of the command: same machine state
        floors["500k"].append(floor("long_500k.csv", BENCH / "out500k" / "long_500k.csv"))
        floors["60k"].append(floor("long_60k.c3d", BENCH / "out60k" / "long_60k.csv"))
    f500 = {k: min(f[k] for f in floors["500k"]) for k in floors["500k"][0]}
    f60 = {k: min(f[k] for f in floors["60k"]) for k in floors["60k"][0]}
    sys.path.insert(0, str(ROOT / "bench"))
    import fixed_cost  # the 60k C3D and its floor turn about (and AGAINST=rev1,rev2: those trees beside this one)

    fixed = fixed_cost.measure(7, [r for r in os.environ.get("AGAINST", "").split(",") if r])
    t_2m, _, mem_2m = best([ak, "process", "long_2m.yaml", "--out", "out2m", "-q"], 1)
    th, medh, _ = best([ak, "--help"], 7)

    batch = BENCH / "batch"
    sessions = sorted(batch.glob("S*/session.yaml"))
    t1 = t2 = np.inf
    for _ in range(5):  # interleaved, best of 5: this machine's speed (and its second core) drifts by tens of percent
        for jobs in (1, 2):
            shutil.rmtree(BENCH / f"batch_out{jobs}", ignore_errors=True)
            w, _ = run([ak, "batch", str(batch), "--jobs", str(jobs), "--out-root", f"batch_out{jobs}"])
            t1, t2 = (min(t1, w), t2) if jobs == 1 else (t1, min(t2, w))
    loop = "; ".join(f"{ak} process {s} --out loop_out/{s.parent.name} -q" for s in sessions)
    tl, _, _ = best(["bash", "-c", loop], 1)
    rows.append((f"batch, {len(sessions)} specimens", f"2 workers {t2:.1f} s, 1 worker {t1:.1f} s",
                 f"shell loop {tl:.1f} s",
                 f"{t1 / t2:.2f}x from 2 workers (bar 1.7x), {tl / t2:.1f}x vs loop (bar 5x)"))

    fast, public, svd = core_math()
    import pandas as pd

    a, b = pd.read_csv(BENCH / "out500k" / "long_500k.csv"), pd.read_csv(BENCH / "baseline_500k.csv")
    diff = max(float(np.nanmax(np.abs(a[c] - b[c]))) for c in ("alpha_deg", "beta_deg", "gamma_deg", "theta_deg"))
    def parts(f):
        return ", ".join(f"{k} {v:.2f}" for k, v in f.items())

    s500, s60 = sum(f500.values()), sum(f60.values())
    rows = [
        ("process 500k-frame CSV", f"{t_ak:.2f} s (median {med_ak:.2f}), {mem_ak:.0f} MiB",
         f"{t_bl:.2f} s (median {med_bl:.2f}), {mem_bl:.0f} MiB",
         f"{t_ak / t_bl:.2f}x time (bar 0.5x), {mem_ak:.0f} MiB (bar 300); angles agree to {diff:.1e} deg"),
        ("  its floor", f"{s500:.2f} s", parts(f500), f"{t_ak / s500:.2f}x the floor (goal 1.2x)"),
        ("process 60k-frame C3D", f"{t60:.2f} s (median {med60:.2f}), {mem60:.0f} MiB", "", "goal 0.3 s"),
        ("  its floor", f"{s60:.2f} s", parts(f60), f"{t60 / s60:.2f}x the floor"),
        ("process 2M-frame CSV", f"{t_2m:.1f} s, {mem_2m:.0f} MiB", "", "goal: peak under 200 MiB (flat)"),
        ("core math, one core", f"{fast / 1e6:.2f} M frames/s", f"{svd / 1e6:.2f} M frames/s (SVD)",
         "bar 3 M frames/s; same theta to 1e-9"),
        ("core math, public route", f"{public / 1e6:.2f} M frames/s", "", "fit_rigid + angles_from_poses"),
        ("ankle-kin --help", f"{th:.3f} s (median {medh:.3f})", "", "bar 0.25 s"),
    ] + rows
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.processor() or 'cpu'}, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    width = [max(len(str(r[i])) for r in rows + [("measure", "ankle-kin", "baseline", "verdict")]) for i in range(4)]
    for r in [("measure", "ankle-kin", "baseline", "verdict")] + rows:
        print(" | ".join(str(c).ljust(w) for c, w in zip(r, width)))
    print("\nfixed cost per trial (bench/fixed_cost.py; goal: within 1.35x the floor):")
    print("\n".join(fixed))


if __name__ == "__main__":
    main()
