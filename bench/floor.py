"""The floor for `ankle-kin process` on one trial: the unavoidable parts of the same work, each timed alone on
this machine in the run that times the command (`make bench` runs this as a subprocess).

Usage: python bench/floor.py TRIAL OUTPUT_TABLE.csv [--cpu]  ->  prints JSON {part: seconds}
(--cpu: {"wall": {part: seconds}, "cpu": {part: CPU seconds, user + system, with the children's}})

Parts: Python with the tool's imports (a fresh interpreter), reading the trial's markers (pyarrow's CSV parser on
the marker columns, as the tool reads NDI text; for a C3D the tool's own reader), the core math (fit two bodies,
net rotation, angles: the private kernels on the same frames), writing the output table (pyarrow's CSV writer on
the table the tool wrote, read back), and SHA-256 of the input. Best of 3 for each.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

CPU: dict[str, float] = {}  # part -> best CPU seconds (this process's and its children's, user + system)


def cpu_clock() -> float:
    import resource

    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def best(fn, n: int = 3, part: str = "") -> float:
    """The best wall seconds of ``n`` calls (and the best CPU seconds, into ``CPU[part]``)."""
    times, cpus = [], []
    for _ in range(n):
        t, c = time.perf_counter(), cpu_clock()
        fn()
        times.append(time.perf_counter() - t)
        cpus.append(cpu_clock() - c)
    CPU[part] = min(cpus)
    return min(times)


def main(trial: Path, table: Path) -> dict[str, float]:
    import pyarrow as pa
    import pyarrow.csv as pv

    from ankle_kin.geometry._kernels import CHUNK, PlanarBody, angles_T, net_rotation_T
    from ankle_kin.geometry.frames import reference_geometry
    from ankle_kin.io import read_trial

    parts = {}
    parts["python + imports"] = best(lambda: subprocess.run(
        [sys.executable, "-c", "import ankle_kin.cli, ankle_kin.pipeline, pyarrow.csv, yaml"], check=True),
        part="python + imports")
    if trial.suffix.lower() == ".csv":
        from ankle_kin.io.ndi_text import _read_header

        _, header, _, offset, _ = _read_header(trial)
        names = [f"c{i}" for i in range(header.count(",") + 1)]
        wanted = names[: 1 + 3 * 6]  # frame and the two bodies' markers (the tool's keep set may be larger)

        def parse():
            with open(trial, "rb") as fh:
                fh.seek(offset)
                pv.read_csv(fh, read_options=pv.ReadOptions(column_names=names, use_threads=False),
                            convert_options=pv.ConvertOptions(column_types={c: pa.float64() for c in wanted},
                                                              include_columns=wanted))
        parts["read markers"] = best(parse, part="read markers")
    else:
        parts["read markers"] = best(lambda: read_trial(trial), part="read markers")
    xyz = read_trial(trial).xyz
    A, B = xyz[:, 0:3], xyz[:, 3:6]
    full = np.isfinite(A).all(axis=(1, 2)) & np.isfinite(B).all(axis=(1, 2))
    geo_A, geo_B = reference_geometry(A[full][:2000], "A", ""), reference_geometry(B[full][:2000], "B", "")
    GA, GB = np.ascontiguousarray(A.transpose(1, 2, 0)), np.ascontiguousarray(B.transpose(1, 2, 0))
    fa, fb = PlanarBody(geo_A), PlanarBody(geo_B)
    R_A_V, R_V_B0 = np.eye(3), np.eye(3)

    def math():
        for s in range(0, len(xyz), CHUNK):
            RA, _, _ = fa.fit(GA[:, :, s : s + CHUNK])
            RB, _, _ = fb.fit(GB[:, :, s : s + CHUNK])
            angles_T(net_rotation_T(RA, RB, R_A_V, R_V_B0))
    parts["core math"] = best(math, part="core math")
    out = pv.read_csv(table)
    sink = "/dev/null" if Path("/dev/null").exists() else table.with_suffix(".tmp")
    parts["write table"] = best(lambda: pv.write_csv(out, sink), part="write table")

    def sha():
        h = hashlib.sha256()
        with open(trial, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    parts["sha256"] = best(sha, part="sha256")
    return parts


if __name__ == "__main__":
    wall = main(Path(sys.argv[1]), Path(sys.argv[2]))
    print(json.dumps({"wall": wall, "cpu": CPU} if "--cpu" in sys.argv[3:] else wall))
