"""``ankle-kin batch``: many specimens in one process pool.

The unit of work is :func:`run_one`: a plain function of (session path, output folder, settings) that
returns a :class:`SpecimenResult` and never raises for a bad specimen. It needs nothing from the parent
process, so any :class:`Executor` can run it: :class:`LocalPool` (the process pool) or :class:`DaskCluster`.
:func:`run_batch` runs it with a callback per finished specimen (for a progress display) and a clean stop on
Ctrl-C.
"""

from __future__ import annotations

import os
import time
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from .errors import AnkleKinError

SUMMARY_COLUMNS = ["specimen", "session", "trial", "frames", "valid_frac", "status", "error", "warnings", "seconds"]
STATUSES = ("ok", "skipped", "failed")
WORKER_WAIT_S = 60.0  # --worker-wait: how long a Dask batch waits for a worker when it has none left
WORKER_POLL_S = 0.5  # how often it looks, while no task finishes
SUMMARY_NAME = "batch_summary.csv"


def batch_summary_name(shard_spec: str | None = None) -> str:
    """The batch summary's file name: ``batch_summary.csv``, or ``batch_summary_KofN.csv`` for shard ``K/N``."""
    return SUMMARY_NAME if not shard_spec else SUMMARY_NAME.replace(".csv", f"_{shard_spec.replace('/', 'of')}.csv")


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
    """One specimen's folder of :func:`output_folders`; None without ``out_root`` (the session's own ``output``)."""
    return None if out_root is None else output_folders(sessions, out_root)[str(session)]


def output_folders(sessions: list[Path], out_root: Path) -> dict[str, Path]:
    """Where each specimen's outputs go under ``--out-root`` (session -> folder): its session's folder relative
    to the sessions' common folder, plus the session's stem unless that is ``session`` and no other session of
    the batch lies in that folder or below it, so that no specimen's folder is, or holds, another's (or the
    out-root itself, where the batch summary goes)."""
    from collections import Counter

    parents = [s.resolve().parent for s in sessions]
    common = Path(os.path.commonpath([str(p) for p in parents])) if len(parents) > 1 else parents[0].parent
    below = Counter(folder for p in parents for folder in [p, *p.parents])  # folder -> sessions in it or under it
    return {str(s): out_root / p.relative_to(common) if s.stem == "session" and below[p] == 1
            else out_root / p.relative_to(common) / s.stem for s, p in zip(sessions, parents)}


def nested_folders(folders: dict[str, Path], summary_file: Path) -> dict[str, str]:
    """Specimens whose output folder is, lies inside or holds an earlier specimen's folder, or is or holds the
    batch summary (session -> the error): one specimen's outputs (a joint's subfolder, a trial named like
    the summary) would fall into another's set. Folders are compared ignoring case (as macOS and Windows do:
    ``S1`` and ``s1`` are one folder there). ``folders``: session -> output folder, in batch order."""
    def real(path: Path) -> Path:
        return Path(os.path.realpath(path).casefold())

    claimed: dict[Path, str] = {}  # real folder -> the session writing there
    holders: dict[Path, str] = {}  # every folder above a claimed one -> that session
    summary = real(summary_file)
    errors: dict[str, str] = {}
    fix = "give each specimen a folder of its own (its session's `output`, or its own session folder under --out-root)"
    for session, target in folders.items():
        folder = real(target)
        inside = next((p for p in folder.parents if p in claimed), None)
        if folder in claimed:
            errors[session] = (f"{target}: {claimed[folder]} writes into this folder too; give one of them an `output` "
                               "of its own (or name the session files apart)")
        elif inside is not None:
            errors[session] = f"{target}: this folder lies inside the output folder of {claimed[inside]}; {fix}"
        elif folder in holders:
            errors[session] = f"{target}: this folder holds the output folder of {holders[folder]}; {fix}"
        elif folder == summary or summary in folder.parents:
            errors[session] = f"{target}: the batch summary is written where this folder would be; {fix}"
        elif folder in summary.parents:
            errors[session] = (f"{target}: the batch summary goes into this folder, among this specimen's outputs; "
                               f"{fix}")
        else:
            claimed[folder] = session
            for p in folder.parents:
                holders.setdefault(p, session)
    return errors


@dataclass(frozen=True)
class TrialOutcome:
    """One table a specimen wrote: its name (``walk_01``, ``ankle/walk_01`` with ``joints:``), frames and the
    fraction of them with angles."""

    trial: str
    frames: int
    valid_frac: float


@dataclass
class SpecimenResult:
    """What became of one specimen of a batch (one or more rows of ``batch_summary.csv``).

    Attributes
    ----------
    session : str
        The session file.
    specimen : str
        Its ``specimen`` (the file stem when the session does not load).
    status : str
        ``ok``, ``skipped`` (``--skip-existing``: up to date) or ``failed``.
    error : str
        Why it failed, on one line (empty otherwise).
    trials : list of TrialOutcome
        The tables written (none when skipped or failed).
    out : str or None
        Its output folder (None: not known, the session did not load).
    warnings : list of str
        The warnings raised while it ran.
    seconds : float
        How long it ran.
    """

    session: str
    specimen: str
    status: str = "ok"
    error: str = ""
    trials: list[TrialOutcome] = field(default_factory=list)
    out: str | None = None
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0

    @classmethod
    def failed(cls, session: str | Path, error: str, out: str | Path | None = None,
               specimen: str | None = None) -> "SpecimenResult":
        """A specimen that did not run, or did not finish (its specimen name: the session's stem unless given)."""
        return cls(str(session), specimen if specimen is not None else Path(session).stem, "failed", error,
                   out=None if out is None else str(out))

    def summary_rows(self) -> list[dict[str, Any]]:
        """Its rows of the batch summary, :data:`SUMMARY_COLUMNS` (one per trial; one without trials)."""
        base = {"specimen": self.specimen, "session": self.session, "status": self.status, "error": self.error,
                "warnings": " | ".join(self.warnings), "seconds": self.seconds}
        trials = [asdict(t) for t in self.trials] or [{"trial": "", "frames": None, "valid_frac": None}]
        return [{k: row[k] for k in SUMMARY_COLUMNS} for row in ({**base, **t} for t in trials)]


def run_one(session_path: str, out_dir: str | None, fmt: str = "csv", skip_existing: bool = False) -> SpecimenResult:
    """Process one specimen; never raises for bad input (the error is in the result)."""
    import warnings

    from .config import load_session, table_name
    from .errors import AnkleKinWarning
    from .pipeline import process
    from .record import is_up_to_date

    start = time.perf_counter()
    result = SpecimenResult(str(session_path), Path(session_path).stem, out=out_dir)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", AnkleKinWarning)
            s = load_session(session_path)
            result.specimen = s.specimen
            target = Path(out_dir) if out_dir else s.output
            result.out = str(target)
            if skip_existing and is_up_to_date(s, target, fmt):
                result.status = "skipped"
            else:
                run = process(s, target, fmt)
                result.trials = [TrialOutcome(table_name(t["trial"], t.get("joint")), t["frames"], t["valid_frac"])
                                 for t in run.record["trials"]]
        result.warnings = [str(w.message) for w in caught if issubclass(w.category, AnkleKinWarning)]
    except AnkleKinError as err:
        result.status, result.error = "failed", " ".join(str(err).split())
    except Exception as err:  # a bug: keep the batch going, but say so plainly
        result.status, result.error = "failed", f"internal error {type(err).__name__}: {err}"
    result.seconds = round(time.perf_counter() - start, 4)
    return result


def run_many(jobs: list[tuple]) -> list[SpecimenResult]:
    """:func:`run_one` over a few specimens: one task per few specimens keeps the pool's traffic small."""
    return [run_one(*job) for job in jobs]


@dataclass
class BatchOutcome:
    """What :func:`run_batch` did: one :class:`SpecimenResult` per specimen that ran (in session order)."""

    sessions: list[Path]
    results: list[SpecimenResult] = field(default_factory=list)
    workers: int = 1
    seconds: float = 0.0
    interrupted: bool = False
    summary_path: Path | None = None

    @property
    def counts(self) -> dict[str, int]:
        return {k: sum(r.status == k for r in self.results) for k in STATUSES}

    @property
    def not_run(self) -> int:
        return len(self.sessions) - len(self.results)

    @property
    def ok(self) -> bool:
        """Every specimen ran, none failed."""
        return not self.counts["failed"] and not self.not_run


def run_batch(sessions: list[Path], out_root: Path | None = None, jobs: int | None = None, fmt: str = "csv",
              skip_existing: bool = False, fail_fast: bool = False,
              on_result: Callable[[SpecimenResult, BatchOutcome], None] | None = None,
              folders: dict[str, Path] | None = None, summary_name: str = SUMMARY_NAME,
              scheduler: str | None = None, worker_wait: float = WORKER_WAIT_S,
              every: list[Path] | None = None, executor: Executor | None = None) -> BatchOutcome:
    """Every session in a process pool, then ``batch_summary.csv`` (in ``out_root``, else the current folder).

    ``on_result(result, outcome)`` is called in the parent for each finished specimen. ``folders``: session ->
    output folder, when the sessions are one shard of a larger batch (so that the folders are the whole
    batch's); ``every``: the whole batch's sessions when ``sessions`` are one shard of it (so that every shard
    judges the same layout, also without ``out_root``); ``summary_name``: the summary file's name (each shard
    writes its own). ``scheduler``: run each
    specimen as a task on a Dask distributed cluster at that address (``tcp://HOST:PORT``), or on a
    ``LocalCluster`` started here (``local``), instead of the process pool; the input and output folders must
    be on storage every worker reaches under the same paths; once the cluster has had no worker for
    ``worker_wait`` seconds, the specimens not yet done fail (:class:`NoWorkerLeft`). Ctrl-C stops handing
    out work: specimens already running finish whole (workers ignore the signal), the summary lists what
    finished, and ``outcome.interrupted`` is set. With ``fail_fast`` the first failure stops the same way.
    ``executor``: run the tasks there instead (any :class:`Executor`; closed at the end).
    """
    workers = max(1, min(jobs or os.cpu_count() or 1, len(sessions)))  # never more workers than specimens
    outcome = BatchOutcome(list(sessions), workers=workers)
    if out_root is not None and folders is None:
        folders = output_folders(sessions, out_root)
    summary = (out_root or Path(".")) / summary_name
    refused = refuse_collisions(sessions, folders, fmt, summary,
                                every or ([Path(s) for s in folders] if folders else None))
    for r in refused.values():
        outcome.results.append(r)
        if on_result is not None:
            on_result(r, outcome)
    runnable = [] if (fail_fast and refused) else [s for s in sessions if str(s) not in refused]
    started = time.perf_counter()
    if executor is None:
        executor = DaskCluster(scheduler, workers, worker_wait) if scheduler is not None else LocalPool(workers)
    workers = outcome.workers = executor.workers  # (a cluster's own count)
    futures: list = []
    chunk_of: dict = {}
    try:
        jobs_list = [(str(s), None if folders is None else str(folders[str(s)]), fmt, skip_existing) for s in runnable]
        per_task = 1 if fail_fast else max(1, min(2, len(jobs_list) // (8 * workers)))  # small: even ends
        for i in range(0, len(jobs_list), per_task):
            fut = executor.submit(run_many, jobs_list[i : i + per_task])
            futures.append(fut)
            chunk_of[fut] = jobs_list[i : i + per_task]
        stop = False
        broken: list[tuple] = []  # jobs of tasks whose worker died (the local pool is broken for all of them)
        for fut, done in executor.results(futures):
            if executor.died(done):
                broken += chunk_of[fut]
                continue
            for r in _task_results(done, chunk_of[fut]):
                outcome.results.append(r)
                stop = stop or (fail_fast and r.status == "failed")
                if on_result is not None:
                    on_result(r, outcome)
            if stop:
                for f in futures:
                    f.cancel()
                break
        executor.close()
        if broken and not stop:  # again, in a fresh pool; what dies again, alone: each death is then its own
            for r in _run_again(broken, workers):
                outcome.results.append(r)
                if on_result is not None:
                    on_result(r, outcome)
        elif broken:
            outcome.results.extend(_died(job, "the worker running it failed") for job in broken)
    except NoWorkerLeft as err:  # nothing will run what is left: fail it, rather than wait for good
        seen = {r.session for r in outcome.results}
        for f in futures:
            f.cancel()  # (a result not gathered yet is on a worker that is gone)
            for r in [_died(job, str(err)) for job in chunk_of[f] if job[0] not in seen]:
                outcome.results.append(r)
                if on_result is not None:
                    on_result(r, outcome)
    except KeyboardInterrupt:
        outcome.interrupted = True
        for f in futures:
            f.cancel()
    finally:
        executor.close()
    seen = {r.session for r in outcome.results}
    for f in futures:  # specimens that were running at Ctrl-C or --fail-fast finished whole: keep them
        if f.done() and not f.cancelled():
            if any(job[0] not in seen for job in chunk_of[f]):
                outcome.results.extend(r for r in _task_results(f, chunk_of[f]) if r.session not in seen)
    order = {str(s): i for i, s in enumerate(sessions)}
    outcome.results.sort(key=lambda r: order.get(r.session, 0))
    outcome.summary_path = summary
    try:
        write_summary(outcome.summary_path, outcome.results)
    except OSError as err:
        raise AnkleKinError(f"{outcome.summary_path}: cannot write the batch summary ({err.strerror or err}); "
                            "choose a writable --out-root") from err
    outcome.seconds = time.perf_counter() - started
    return outcome


def refuse_collisions(sessions: list[Path], folders: dict[str, Path] | None, fmt: str = "csv",
                      summary: Path = Path(SUMMARY_NAME),
                      every: list[Path] | None = None) -> dict[str, SpecimenResult]:
    """Specimens that must not run, as failed results: one whose outputs would replace a file that any
    session of the batch reads, or whose folder is, lies inside or holds another specimen's folder or the
    summary's (:func:`nested_folders`). ``folders``: session -> output folder (``--out-root``; None: each
    session's ``output``); ``every``: the whole batch's sessions when ``sessions`` are one shard of it (so that
    every shard judges the same layout). Sessions that do not load are left to :func:`run_one` (it reports them).

    Raises
    ------
    AnkleKinError
        The batch summary would replace a file that a session reads (its session file, a trial, a .rig file).
    """
    import warnings

    from .config import load_session
    from .persistence import landing_on, protected, replaced_input

    loaded: dict[Path, Any] = {}
    for path in every or sessions:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                loaded[path] = load_session(path)
        except AnkleKinError:
            continue
    reads: dict[Path, Path] = {Path(os.path.realpath(p)): p for p in every or sessions}  # input -> its session
    for path, s in loaded.items():
        for real in protected(s):
            reads.setdefault(real, path)
    hit = landing_on([summary], reads)
    if hit is not None:
        raise AnkleKinError(f"{summary}: writing the batch summary there would replace an input of {hit[1]}; "
                            "choose another --out-root (or run batch from another folder)")
    targets = {str(p): folders[str(p)] if folders is not None else s.output for p, s in loaded.items()}
    layout = nested_folders(targets, summary)
    refused: dict[str, SpecimenResult] = {}
    for path in sessions:
        if path not in loaded:
            continue
        s, target = loaded[path], targets[str(path)]
        error = layout.get(str(path), "")
        replaced = None if error else replaced_input(s, Path(target), reads, fmt)
        if replaced is not None:
            error = (f"{target}: writing {replaced[0]} there would replace an input of {replaced[1]}; choose "
                     "another --out-root")
        if error:
            refused[str(path)] = SpecimenResult.failed(path, error, target, s.specimen)
    return refused


def _worker_died(future) -> bool:
    """The task's process-pool worker died (killed, out of memory): the pool is broken, not the specimen."""
    from concurrent.futures.process import BrokenProcessPool

    return not future.cancelled() and isinstance(future.exception(), BrokenProcessPool)


def _died(job: tuple, why: str) -> SpecimenResult:
    """The failed result of a specimen whose worker, not the specimen, failed."""
    return SpecimenResult.failed(job[0], why, job[1])


def _pool(workers: int):
    """The local process pool: forked workers (they inherit the preloaded pipeline) that ignore Ctrl-C."""
    import concurrent.futures as cf

    return cf.ProcessPoolExecutor(max_workers=workers, initializer=_worker_start, initargs=(os.getpid(),),
                                  mp_context=_fork_context())


def _run_again(jobs: list[tuple], workers: int) -> list[SpecimenResult]:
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


def _task_results(future, jobs: list[tuple]) -> list[SpecimenResult]:
    """A finished task's results; a task that died (a killed worker, a lost connection) fails its specimens,
    not the batch."""
    try:
        return future.result()
    except Exception as err:  # the worker, not the specimen, failed: say so for each of its specimens
        detail = " ".join(str(err).split())[:200] or type(err).__name__
        return [_died(job, f"the worker running it failed ({type(err).__name__}: {detail})") for job in jobs]


class NoWorkerLeft(Exception):
    """The Dask cluster has had no worker for the batch's whole ``worker_wait``: what is not done cannot run."""


class Executor(ABC):
    """Where a batch's tasks run: :class:`LocalPool` (a process pool on this machine) or :class:`DaskCluster`.

    ``workers`` is how many run at once; :meth:`submit` hands out one task (``fn(arg)``, both picklable);
    :meth:`results` yields ``(future, done)`` as tasks finish, ``done`` a finished
    :class:`concurrent.futures.Future` holding the task's result or error; :meth:`close` stops the workers
    (cancelling what has not started) and may be called again.
    """

    workers: int

    @abstractmethod
    def submit(self, fn: Callable[[Any], Any], arg: Any) -> Any:
        """Start ``fn(arg)``; returns its future (with ``cancel``, ``done`` and ``cancelled``)."""

    @abstractmethod
    def results(self, futures: list) -> Iterator[tuple[Any, Any]]:
        """``(future, done)`` for each of ``futures`` as it finishes."""

    @abstractmethod
    def close(self) -> None:
        """Stop: cancel what has not started, let what runs finish, free the workers."""

    def died(self, done) -> bool:
        """The task's worker died and took the executor with it (its specimens are innocent: run them again)."""
        return False


class LocalPool(Executor):
    """The local process pool: forked workers that inherit the preloaded pipeline and ignore Ctrl-C; a worker
    that dies (killed, out of memory) breaks the pool for every task (:meth:`died`)."""

    def __init__(self, workers: int):
        preload()  # import the pipeline once here: forked workers inherit it instead of importing it each
        self.workers = workers
        self._pool = _pool(workers)

    def submit(self, fn, arg):
        return self._pool.submit(fn, arg)

    def results(self, futures):
        import concurrent.futures as cf

        return ((f, f) for f in cf.as_completed(futures))

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)  # (twice is harmless)

    def died(self, done) -> bool:
        return _worker_died(done)


class DaskCluster(Executor):
    """Tasks on a Dask distributed cluster: at ``scheduler`` (``tcp://HOST:PORT``), or a ``LocalCluster`` of
    ``workers`` processes started here (``local``). :meth:`results` raises :class:`NoWorkerLeft` once the cluster
    has had no worker for ``worker_wait`` seconds (a scheduler keeps the tasks of dead workers waiting for new
    ones, for good).

    Raises
    ------
    AnkleKinError
        dask.distributed is not installed, or the scheduler cannot be reached.
    """

    def __init__(self, scheduler: str, workers: int, worker_wait: float = WORKER_WAIT_S):
        try:
            from distributed import Client, LocalCluster
        except ImportError as err:
            raise AnkleKinError("--scheduler needs dask.distributed; install it with pip install "
                                "'ankle-kin[dask]'") from err
        self.scheduler, self.worker_wait = scheduler, worker_wait
        self._cluster = None
        self._closed = False
        try:
            if scheduler == "local":
                self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                             dashboard_address=None)
                self._client = Client(self._cluster)
            else:
                _listening(scheduler)
                self._client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError, ValueError) as err:
            if self._cluster is not None:
                self._cluster.close()
            raise AnkleKinError(f"{scheduler}: cannot reach a Dask scheduler there ({err}); start one (dask "
                                "scheduler) or check the address") from err
        except TypeError as err:  # distributed's way of saying that a tls:// address has no TLS settings
            if scheduler.split("://")[0].lower() not in ("tls", "wss"):
                raise AnkleKinError(f"{scheduler}: cannot reach a Dask scheduler there ({type(err).__name__}: "
                                    f"{err}); start one (dask scheduler) or check the address") from err
            raise AnkleKinError(f"{scheduler}: a TLS address needs Dask's TLS settings (distributed.comm.tls: the CA "
                                "file and the client's certificate and key, in the Dask config); set them, or give "
                                "a tcp:// address") from err
        self.workers = max(len(self._client.scheduler_info().get("workers", {})), 1)

    def submit(self, fn, arg):
        return self._client.submit(fn, arg, pure=False)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def results(self, futures):
        """Gathered as each finishes, so that a dead worker cannot take a finished result along."""
        from distributed import as_completed

        ready = as_completed(futures, with_results=True, raise_errors=False)
        looked, alone_since = 0.0, None  # when the cluster was first seen without a worker
        while not ready.is_empty():
            batch = ready.next_batch(block=False)
            yield from (_resolved(f, value) for f, value in batch)
            now = time.monotonic()
            if batch or now - looked < WORKER_POLL_S:
                time.sleep(0 if batch else 0.02)
                continue
            looked = now
            try:
                has_workers = bool(self._client.nthreads())
            except Exception:  # (the scheduler is gone: the futures fail by themselves)
                has_workers = True
            alone_since = None if has_workers else alone_since or now
            if alone_since is not None and now - alone_since >= self.worker_wait:
                yield from (_resolved(f, value) for f, value in ready.next_batch(block=False))
                raise NoWorkerLeft(f"not done: the Dask cluster at {self.scheduler} has had no worker for "
                                   f"{self.worker_wait:g} s (--worker-wait); start workers (dask worker "
                                   f"{self.scheduler}) and run the batch again (--skip-existing skips what finished)")


def _resolved(future, value) -> tuple:
    """(a Dask future, a finished concurrent future with what :class:`distributed.as_completed` gathered for it:
    its result, or its error, given as (type, error, traceback), or its CancelledError)."""
    import concurrent.futures as cf

    done: cf.Future = cf.Future()
    if future.status == "error":
        done.set_exception(value[1])
    elif isinstance(value, BaseException):
        done.set_exception(value)
    else:
        done.set_result(value)
    return future, done


CONNECT_TIMEOUT_S = 3.0  # for a TCP connection to a scheduler (the handshake then has distributed's 10 s)


def _listening(scheduler: str) -> None:
    """Raise OSError at once where nothing listens at a ``tcp://HOST:PORT`` (or ``HOST:PORT``) address, and
    after ``CONNECT_TIMEOUT_S`` where nothing answers: distributed retries a refused connection for its whole
    timeout. Other schemes are left to distributed."""
    import socket
    from urllib.parse import urlsplit

    url = urlsplit(scheduler if "://" in scheduler else f"tcp://{scheduler}")
    if url.scheme != "tcp":
        return
    if not url.hostname:
        raise OSError("no host in the address")
    port = 8786 if url.port is None else url.port  # (port 0 is a port, not the default)
    where = f"{url.hostname}:{port}"
    try:
        socket.create_connection((url.hostname, port), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as err:
        why = "no answer" if isinstance(err, TimeoutError) else (err.strerror or str(err)).lower()
        raise OSError(f"{why} at {where}" + (f" within {CONNECT_TIMEOUT_S:g} s" if isinstance(err, TimeoutError)
                                             else "")) from err


def summary_rows(results: list[SpecimenResult]) -> list[dict]:
    """One row per trial of each specimen (one row for a specimen without trials), :data:`SUMMARY_COLUMNS`."""
    return [row for r in results for row in r.summary_rows()]


def write_summary(path: Path, results: list[SpecimenResult]) -> None:
    """``batch_summary.csv``, written atomically (through :mod:`ankle_kin.persistence`)."""
    from .io.formats import write_table
    from .persistence import StagedOutputs
    from .table import Table

    with StagedOutputs(path.parent, clean_stale=False) as staged:
        write_table(staged.path_for(path.name), Table.from_rows(summary_rows(results), SUMMARY_COLUMNS))
        staged.commit()


PARENT_POLL_S = 0.5  # how often a pool worker checks that the batch that started it is still there


def _worker_start(parent_pid: int) -> None:
    """A pool worker's start: it ignores Ctrl-C (the parent stops handing out work and lets running specimens
    finish whole), and ends when its parent is gone (killed alone, even with SIGKILL): an orphaned worker
    would sit idle for good, holding the parent's stdout and stderr, so that a caller reading them never
    sees them close. On Linux the kernel sends SIGTERM when the parent dies (``PR_SET_PDEATHSIG``);
    everywhere, a thread polls the parent's pid (:data:`PARENT_POLL_S`) and does the same. SIGTERM has its
    default action in workers: a specimen being written is abandoned (its temporaries are removed by the next
    run into that folder), a commit under way finishes first."""
    import signal
    import sys
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    threading.Thread(target=_end_with_parent, args=(parent_pid,), name="ankle-kin-parent-watch", daemon=True).start()


def _end_with_parent(parent_pid: int) -> None:
    """Poll until the parent is gone (this process was reparented), then SIGTERM this process; if a handler
    keeps it alive, exit for good a few seconds later."""
    import signal

    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(10)
    os._exit(143)


def preload() -> None:
    """Import everything a worker needs, so that forked workers start with it loaded."""
    import pyarrow.csv  # noqa: F401

    from . import persistence, pipeline, record  # noqa: F401
    from .geometry import _kernels, _qcp  # noqa: F401
    from .io import arrow, c3d, formats, ndi_text, source  # noqa: F401


def _fork_context():
    """The fork start method where the platform has it (cheap workers that inherit preloaded modules)."""
    import multiprocessing as mp

    return mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
