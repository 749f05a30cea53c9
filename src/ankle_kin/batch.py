"""``ankle-kin batch``: many specimens in one process pool.

The unit of work is :func:`run_one`: a plain function of (session path, output folder, settings) that
returns a plain dict and never raises for a bad specimen. It needs nothing from the parent process, so
any executor with a ``submit`` interface can run it. :func:`run_batch` runs it over a process pool, with
a callback per finished specimen (for a progress display) and a clean stop on Ctrl-C.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from .errors import AnkleKinError

SUMMARY_COLUMNS = ["specimen", "session", "trial", "frames", "valid_frac", "status", "error", "warnings", "seconds"]
STATUSES = ("ok", "skipped", "failed")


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


def sessions_to_run(paths: list[Path]) -> list[Path]:
    """:func:`find_sessions`, refusing names that do not exist and an empty result.

    Raises
    ------
    AnkleKinError
    """
    sessions = find_sessions(paths)
    missing = [p for p in sessions if not p.is_file()]
    if missing:
        raise AnkleKinError(f"{missing[0]}: no such session file or folder; give session .yaml files or folders "
                            "holding them")
    if not sessions:
        raise AnkleKinError(f"{paths[0]}: no session files (YAML with a `rigid_bodies:` key) found; check the folder")
    return sessions


def shard(sessions: list[Path], spec: str | None) -> list[Path]:
    """``K/N``: every N-th session from the K-th (1-based), for array jobs (SLURM ``--array=1-N``): the N
    shards together run every session once.

    Raises
    ------
    AnkleKinError
        ``spec`` is not K/N with 1 <= K <= N.
    """
    if spec is None:
        return sessions
    try:
        k, n = (int(v) for v in spec.split("/"))
    except ValueError:
        k = n = 0
    if not 1 <= k <= n:
        raise AnkleKinError(f"--shard {spec!r}: expected K/N with 1 <= K <= N (e.g. 2/8 for the second of eight)")
    return sessions[k - 1 :: n]


def output_folder(session: Path, sessions: list[Path], out_root: Path | None) -> Path | None:
    """Where a specimen's outputs go under ``--out-root``: its session's folder relative to the sessions'
    common folder, plus the session's stem unless that is ``session``. None: the session's own ``output``."""
    if out_root is None:
        return None
    parents = [s.resolve().parent for s in sessions]
    common = Path(os.path.commonpath([str(p) for p in parents])) if len(parents) > 1 else parents[0].parent
    rel = session.resolve().parent.relative_to(common)
    return out_root / rel if session.stem == "session" else out_root / rel / session.stem


def run_one(session_path: str, out_dir: str | None, fmt: str = "csv", skip_existing: bool = False) -> dict:
    """Process one specimen; never raises for bad input (the error is in the result).

    Returns
    -------
    dict with ``session``, ``specimen``, ``status`` ('ok', 'skipped' or 'failed'), ``error``, ``seconds``,
    ``out``, ``warnings`` and ``trials`` (list of {trial, frames, valid_frac}).
    """
    import warnings

    from .config import load_session
    from .errors import AnkleKinWarning
    from .pipeline import process_and_write
    from .record import is_up_to_date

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
                run = process_and_write(s, target, fmt)
                result["trials"] = [{"trial": _table_name(t), "frames": t["frames"], "valid_frac": t["valid_frac"]}
                                    for t in run.record["trials"]]
        result["warnings"] = [str(w.message) for w in caught if issubclass(w.category, AnkleKinWarning)]
    except AnkleKinError as err:
        result["status"], result["error"] = "failed", " ".join(str(err).split())
    except Exception as err:  # a bug: keep the batch going, but say so plainly
        result["status"], result["error"] = "failed", f"internal error {type(err).__name__}: {err}"
    result["seconds"] = round(time.perf_counter() - start, 4)
    return result


def _table_name(entry: dict) -> str:
    """A run record's trial entry as its table's name (``ankle/walk_01`` with several joints)."""
    return f"{entry['joint']}/{entry['trial']}" if "joint" in entry else entry["trial"]


def run_many(jobs: list[tuple]) -> list[dict]:
    """:func:`run_one` over a few specimens: one task per few specimens keeps the pool's traffic small."""
    return [run_one(*job) for job in jobs]


@dataclass
class BatchOutcome:
    """What :func:`run_batch` did: one result dict per specimen that ran (in session order)."""

    sessions: list[Path]
    results: list[dict] = field(default_factory=list)
    workers: int = 1
    seconds: float = 0.0
    interrupted: bool = False
    summary_path: Path | None = None

    @property
    def counts(self) -> dict[str, int]:
        return {k: sum(r["status"] == k for r in self.results) for k in STATUSES}

    @property
    def not_run(self) -> int:
        return len(self.sessions) - len(self.results)

    @property
    def ok(self) -> bool:
        """Every specimen ran, none failed."""
        return not self.counts["failed"] and not self.not_run


def run_batch(sessions: list[Path], out_root: Path | None = None, jobs: int | None = None, fmt: str = "csv",
              skip_existing: bool = False, fail_fast: bool = False,
              on_result: Callable[[dict, BatchOutcome], None] | None = None,
              folders: dict[str, Path] | None = None, summary_name: str = "batch_summary.csv",
              scheduler: str | None = None) -> BatchOutcome:
    """Every session in a process pool, then ``batch_summary.csv`` (in ``out_root``, else the current folder).

    ``on_result(result, outcome)`` is called in the parent for each finished specimen. ``folders``: session ->
    output folder, when the sessions are one shard of a larger batch (so that the folders are the whole
    batch's); ``summary_name``: the summary file's name (each shard writes its own). ``scheduler``: run each
    specimen as a task on a Dask distributed cluster at that address (``tcp://HOST:PORT``), or on a
    ``LocalCluster`` started here (``local``), instead of the process pool; the input and output folders must
    be on storage every worker reaches under the same paths. Ctrl-C stops handing
    out work: specimens already running finish whole (workers ignore the signal), the summary lists what
    finished, and ``outcome.interrupted`` is set. With ``fail_fast`` the first failure stops the same way.
    """
    import concurrent.futures as cf

    workers = max(1, min(jobs or os.cpu_count() or 1, len(sessions)))  # never more workers than specimens
    outcome = BatchOutcome(list(sessions), workers=workers)
    def target(s: Path) -> Path | None:
        if out_root is None:
            return None
        return folders[str(s)] if folders is not None else output_folder(s, sessions, out_root)

    refused = refuse_collisions(sessions, out_root, fmt, target)
    for r in refused.values():
        outcome.results.append(r)
        if on_result is not None:
            on_result(r, outcome)
    runnable = [] if (fail_fast and refused) else [s for s in sessions if str(s) not in refused]
    started = time.perf_counter()
    if scheduler is not None:
        submit, as_done, close, workers = _dask_executor(scheduler, workers)
        outcome.workers = workers
    else:
        preload()  # import the pipeline once here: forked workers inherit it instead of importing it each
        pool = _pool(workers)
        submit, as_done = pool.submit, cf.as_completed
        close = lambda: pool.shutdown(wait=True, cancel_futures=True)  # noqa: E731 (twice is harmless)
    futures: list = []
    chunk_of: dict = {}
    try:
        jobs_list = [(str(s), None if out_root is None else str(target(s)), fmt, skip_existing) for s in runnable]
        per_task = 1 if fail_fast else max(1, min(2, len(jobs_list) // (8 * workers)))  # small: even ends
        for i in range(0, len(jobs_list), per_task):
            fut = submit(run_many, jobs_list[i : i + per_task])
            futures.append(fut)
            chunk_of[fut] = jobs_list[i : i + per_task]
        stop = False
        broken: list[tuple] = []  # jobs of tasks whose worker died (the local pool is broken for all of them)
        for fut in as_done(futures):
            if scheduler is None and _worker_died(fut):
                broken += chunk_of[fut]
                continue
            for r in _task_results(fut, chunk_of[fut]):
                outcome.results.append(r)
                stop = stop or (fail_fast and r["status"] == "failed")
                if on_result is not None:
                    on_result(r, outcome)
            if stop:
                for f in futures:
                    f.cancel()
                break
        close()
        if broken and not stop:  # again, in a fresh pool; what dies again, alone: each death is then its own
            for r in _run_again(broken, workers):
                outcome.results.append(r)
                if on_result is not None:
                    on_result(r, outcome)
        elif broken:
            outcome.results.extend(_died(job, "the worker running it failed") for job in broken)
    except KeyboardInterrupt:
        outcome.interrupted = True
        for f in futures:
            f.cancel()
    finally:
        close()
    seen = {r["session"] for r in outcome.results}
    for f in futures:  # specimens that were running at Ctrl-C or --fail-fast finished whole: keep them
        if f.done() and not f.cancelled():
            outcome.results.extend(r for r in _task_results(f, chunk_of[f]) if r["session"] not in seen)
    order = {str(s): i for i, s in enumerate(sessions)}
    outcome.results.sort(key=lambda r: order.get(r["session"], 0))
    outcome.summary_path = (out_root or Path(".")) / summary_name
    try:
        write_summary(outcome.summary_path, outcome.results)
    except OSError as err:
        raise AnkleKinError(f"{outcome.summary_path}: cannot write the batch summary ({err.strerror or err}); "
                            "choose a writable --out-root") from err
    outcome.seconds = time.perf_counter() - started
    return outcome


def refuse_collisions(sessions: list[Path], out_root: Path | None, fmt: str = "csv", target=None) -> dict[str, dict]:
    """Specimens that must not run, as failed results: one whose outputs would replace a file that any
    session of the batch reads, or one that would write into the same folder as an earlier specimen.
    Sessions that do not load are left to :func:`run_one` (it reports them)."""
    import warnings

    from .config import load_session
    from .pipeline import files_read, replaced_input

    loaded: dict[Path, tuple] = {}
    for path in sessions:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                s = load_session(path)
        except AnkleKinError:
            continue
        folder = target(path) if target is not None and out_root is not None else None
        if folder is None:
            folder = output_folder(path, sessions, out_root) if out_root is not None else s.output
        loaded[path] = (s, folder)
    reads: dict[Path, Path] = {}  # every input of every session -> the session that reads it
    for path, (s, _) in loaded.items():
        for real in files_read(s):
            reads.setdefault(real, path)
    refused: dict[str, dict] = {}
    folders: dict[Path, Path] = {}
    for path, (s, target) in loaded.items():
        folder = Path(os.path.realpath(target))
        error = ""
        if folder in folders:
            error = (f"{target}: {folders[folder]} writes into this folder too; give one of them an `output` of its "
                     "own (or name the session files apart)")
        else:
            folders[folder] = path
            hit = replaced_input(s, Path(target), reads, fmt)
            if hit is not None:
                error = f"{target}: writing {hit[0]} there would replace an input of {hit[1]}; choose another --out-root"
        if error:
            refused[str(path)] = {"session": str(path), "specimen": s.specimen, "status": "failed", "error": error,
                                  "trials": [], "out": str(target), "warnings": [], "seconds": 0.0}
    return refused


def _worker_died(future) -> bool:
    """The task's process-pool worker died (killed, out of memory): the pool is broken, not the specimen."""
    from concurrent.futures.process import BrokenProcessPool

    return not future.cancelled() and isinstance(future.exception(), BrokenProcessPool)


def _died(job: tuple, why: str) -> dict:
    """The failed result of a specimen whose worker, not the specimen, failed."""
    return {"session": job[0], "specimen": Path(job[0]).stem, "status": "failed", "trials": [], "out": job[1],
            "error": why, "warnings": [], "seconds": 0.0}


def _pool(workers: int):
    """The local process pool: forked workers (they inherit the preloaded pipeline) that ignore Ctrl-C."""
    import concurrent.futures as cf

    return cf.ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint, mp_context=_fork_context())


def _run_again(jobs: list[tuple], workers: int) -> list[dict]:
    """The specimens of tasks whose worker died (a dead worker breaks the whole pool, so most of them are
    innocent): each as its own task in a fresh pool; those whose pool breaks again, each alone in a one-worker
    pool, so that a specimen that kills its worker fails by itself and the others run as they would have."""
    import concurrent.futures as cf

    results, alone = [], []
    pool = _pool(max(1, min(workers, len(jobs))))
    try:
        futures = {pool.submit(run_many, [job]): job for job in jobs}
        for fut in cf.as_completed(futures):
            if _worker_died(fut):
                alone.append(futures[fut])
            else:
                results += _task_results(fut, [futures[fut]])
    finally:
        pool.shutdown(wait=True)
    for job in alone:
        pool = _pool(1)
        try:
            fut = pool.submit(run_many, [job])
            cf.wait([fut])
            results += ([_died(job, "its worker died while running it, twice (killed, or out of memory?); run it "
                                    "alone to see why")] if _worker_died(fut) else _task_results(fut, [job]))
        finally:
            pool.shutdown(wait=True)
    return results


def _task_results(future, jobs: list[tuple]) -> list[dict]:
    """A finished task's results; a task that died (a killed worker, a lost connection) fails its specimens,
    not the batch."""
    try:
        return future.result()
    except Exception as err:  # the worker, not the specimen, failed: say so for each of its specimens
        detail = " ".join(str(err).split())[:200] or type(err).__name__
        return [_died(job, f"the worker running it failed ({type(err).__name__}: {detail})") for job in jobs]


def _dask_executor(scheduler: str, workers: int):
    """(submit, as_completed, close, workers) on a Dask distributed cluster.

    Raises
    ------
    AnkleKinError
        dask.distributed is not installed, or the scheduler cannot be reached.
    """
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as err:
        raise AnkleKinError("--scheduler needs dask.distributed; install it with pip install 'ankle-kin[dask]'") from err
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError, ValueError) as err:
        if cluster is not None:
            cluster.close()
        raise AnkleKinError(f"{scheduler}: cannot reach a Dask scheduler there ({err}); start one (dask scheduler) "
                            "or check the address") from err
    except TypeError as err:  # distributed's way of saying that a tls:// address has no TLS settings
        raise AnkleKinError(f"{scheduler}: a TLS address needs Dask's TLS settings (distributed.comm.tls: the CA "
                            "file and the client's certificate and key, in the Dask config); set them, or give a "
                            "tcp:// address") from err
    n = max(len(client.scheduler_info().get("workers", {})), 1)

    closed = []

    def close():  # (called twice by run_batch: after the tasks, and on the way out)
        if closed:
            return
        closed.append(True)
        client.close()
        if cluster is not None:
            cluster.close()

    return (lambda fn, arg: client.submit(fn, arg, pure=False)), as_completed, close, n


def summary_rows(results: list[dict]) -> list[dict]:
    """One row per trial of each specimen (one row for a specimen without trials), :data:`SUMMARY_COLUMNS`."""
    rows = []
    for r in results:
        base = {"specimen": r["specimen"], "session": r["session"], "status": r["status"], "error": r["error"],
                "warnings": " | ".join(r.get("warnings", [])), "seconds": r["seconds"]}
        if r["trials"]:
            for t in r["trials"]:
                rows.append({**base, "trial": t["trial"], "frames": t["frames"], "valid_frac": t["valid_frac"]})
        else:
            rows.append({**base, "trial": "", "frames": None, "valid_frac": None})
    return [{k: row.get(k) for k in SUMMARY_COLUMNS} for row in rows]


def write_summary(path: Path, results: list[dict]) -> None:
    """``batch_summary.csv``, written atomically (through :mod:`ankle_kin.io.writers`)."""
    from .io.writers import StagedOutputs
    from .table import Table

    with StagedOutputs(path.parent, clean_stale=False) as staged:
        staged.write_table(path.name, Table.from_rows(summary_rows(results), SUMMARY_COLUMNS))
        staged.commit()


def _ignore_sigint() -> None:
    """Workers ignore Ctrl-C: the parent stops handing out work and lets running specimens finish whole."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def preload() -> None:
    """Import everything a worker needs, so that forked workers start with it loaded."""
    from . import pipeline, record  # noqa: F401
    from .geometry import _kernels, _qcp  # noqa: F401
    from .io import arrow, c3d, ndi_text, writers  # noqa: F401

    import pyarrow.csv  # noqa: F401


def _fork_context():
    """The fork start method where the platform has it (cheap workers that inherit preloaded modules)."""
    import multiprocessing as mp

    return mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
