"""``ankle-kin batch``: many specimens in one process pool.

The unit of work is :func:`run_one`: a plain function of (session path, output folder, settings) that
returns a plain dict and never raises for a bad specimen. It needs nothing from the parent process, so
any executor with a ``submit``/``map`` interface can run it: the built-in process pool here, or a Dask
``distributed.Client`` (see the README).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

SUMMARY_COLUMNS = ["specimen", "session", "trial", "frames", "valid_frac", "status", "error", "seconds"]


def find_sessions(paths: list[Path]) -> list[Path]:
    """Session files among ``paths``: files as given, folders searched (recursively) for YAML files with a
    top-level ``rigid_bodies:`` key. Sorted, without repeats."""
    found: list[Path] = []
    for p in paths:
        if p.is_dir():
            for f in sorted(list(p.rglob("*.yaml")) + list(p.rglob("*.yml"))):
                try:
                    head = f.read_text(errors="replace")[:20000]
                except OSError:
                    continue
                if any(line.startswith("rigid_bodies:") for line in head.splitlines()):
                    found.append(f)
        else:
            found.append(p)
    return sorted(dict.fromkeys(found), key=str)


def output_folder(session: Path, sessions: list[Path], out_root: Path | None) -> Path | None:
    """Where a specimen's outputs go under ``--out-root``: its session's folder relative to the sessions'
    common folder, plus the session's stem unless that is ``session``. None: the session's own ``output``."""
    if out_root is None:
        return None
    parents = [s.resolve().parent for s in sessions]
    common = Path(os.path.commonpath([str(p) for p in parents])) if len(parents) > 1 else parents[0].parent
    rel = session.resolve().parent.relative_to(common)
    return out_root / rel if session.stem == "session" else out_root / rel / session.stem


def _settings(s) -> dict[str, Any]:
    return {"fit": s.fit, "net_rotation": s.net_rotation, "units": s.units, "rate_hz": s.rate_hz,
            "neutral": s.neutral.kind, "probe_tip_mm": list(s.probe_tip) if s.probe_tip else None,
            "processing": {"gap_fill_max_frames": s.gap_fill_max_frames, "lowpass_hz": s.lowpass_hz}}


def is_up_to_date(s, out_dir: Path, fmt: str) -> bool:
    """True if ``out_dir`` holds every table of session ``s``, newer than every input, with a run record whose
    session and input hashes and settings match the current ones."""
    from .pipeline import _rel, _sha256

    record_path = out_dir / "run.json"
    tables = [out_dir / f"{t.stem}.{fmt}" for t in s.trials] + [out_dir / f"summary.{fmt}"]
    if not record_path.is_file() or not all(t.is_file() for t in tables):
        return False
    try:
        record = json.loads(record_path.read_text())
    except (OSError, ValueError):
        return False
    inputs = [s.path] + s.input_files()
    if not all(p.is_file() for p in inputs):
        return False
    oldest_output = min(p.stat().st_mtime for p in tables + [record_path])
    if any(p.stat().st_mtime >= oldest_output for p in inputs):
        return False
    if record.get("session", {}).get("sha256") != _sha256(s.path):
        return False
    expected = {_rel(p, s.path.parent): _sha256(p) for p in s.input_files()}
    if {i["file"]: i["sha256"] for i in record.get("inputs", [])} != expected:
        return False
    saved = {k: record.get("settings", {}).get(k) for k in _settings(s)}
    return json.loads(json.dumps(saved)) == json.loads(json.dumps(_settings(s)))


def run_one(session_path: str, out_dir: str | None, fmt: str = "csv", skip_existing: bool = False) -> dict:
    """Process one specimen; never raises for bad input (the error is in the result).

    Returns
    -------
    dict with ``session``, ``specimen``, ``status`` ('ok', 'skipped' or 'failed'), ``error``, ``seconds``,
    ``out`` and ``trials`` (list of {trial, frames, valid_frac}).
    """
    import warnings

    from .config import load_session
    from .errors import AnkleKinError, AnkleKinWarning
    from .pipeline import run_session, write_checked

    start = time.perf_counter()
    result: dict[str, Any] = {"session": str(session_path), "specimen": Path(session_path).stem, "status": "ok",
                              "error": "", "trials": [], "out": out_dir, "warnings": []}
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", AnkleKinWarning)
            s = load_session(session_path)
            result["specimen"] = s.specimen
            target = Path(out_dir) if out_dir else s.output
            result["out"] = str(target)
            if skip_existing and is_up_to_date(s, target, fmt):
                result["status"] = "skipped"
            else:
                run = run_session(s)
                write_checked(run, target, fmt, s)
                result["trials"] = [{"trial": t["trial"], "frames": t["frames"], "valid_frac": t["valid_frac"]}
                                    for t in run.record["trials"]]
        result["warnings"] = [str(w.message) for w in caught if issubclass(w.category, AnkleKinWarning)]
    except AnkleKinError as err:
        result["status"], result["error"] = "failed", " ".join(str(err).split())
    except Exception as err:  # a bug: keep the batch going, but say so plainly
        result["status"], result["error"] = "failed", f"internal error {type(err).__name__}: {err}"
    result["seconds"] = round(time.perf_counter() - start, 4)
    return result


def run_many(jobs: list[tuple]) -> list[dict]:
    """:func:`run_one` over a few specimens: one task per few specimens keeps the pool's traffic small."""
    return [run_one(*job) for job in jobs]


def summary_rows(results: list[dict]) -> list[dict]:
    rows = []
    for r in results:
        base = {"specimen": r["specimen"], "session": r["session"], "status": r["status"], "error": r["error"],
                "seconds": r["seconds"]}
        if r["trials"]:
            for t in r["trials"]:
                rows.append({**base, "trial": t["trial"], "frames": t["frames"], "valid_frac": t["valid_frac"]})
        else:
            rows.append({**base, "trial": "", "frames": None, "valid_frac": None})
    return [{k: row.get(k) for k in SUMMARY_COLUMNS} for row in rows]


def write_summary(path: Path, results: list[dict]) -> None:
    """``batch_summary.csv``, written atomically."""
    import csv

    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
        w.writeheader()
        for row in summary_rows(results):
            w.writerow({k: ("" if v is None else v) for k, v in row.items()})
    os.replace(tmp, path)


def _ignore_sigint() -> None:
    """Workers ignore Ctrl-C: the parent stops handing out work and lets running specimens finish whole."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def preload() -> None:
    """Import everything a worker needs, so that forked workers start with it loaded."""
    from . import pipeline  # noqa: F401
    from .geometry import kernels, qcp  # noqa: F401
    from .io import arrow, c3d, ndi_text, writers  # noqa: F401

    import pyarrow.csv  # noqa: F401


def _fork_context():
    """The fork start method where the platform has it (cheap workers that inherit preloaded modules)."""
    import multiprocessing as mp

    return mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
