"""Every file the tool writes goes through here. An output folder holds one run's outputs as a set:

- a lock (an ``flock`` on the folder itself, which the kernel drops when the process dies, so a killed run
  cannot leave it stuck) keeps a second run out of a folder in use;
- every file is staged under a temporary name; only when all are written are they renamed into place, with
  SIGINT/SIGTERM held back meanwhile (:mod:`ankle_kin.signals`), the earlier run's ``run.json`` moved aside first and the new one
  renamed last (a folder with ``run.json`` and no commit journal is complete);
- a journal (``.ankle-kin-commit.json``) lists the renames; if the process is killed mid-commit, the next run
  into the folder finishes them (every staged file was complete before the journal was written);
- if a rename fails (e.g. an immutable file), the files already replaced are restored from hard-linked
  backups: the folder keeps the earlier set, whole;
- outputs of the earlier run that this run does not produce are removed, but only files that the earlier
  ``run.json`` lists under ``outputs``, never a user's own files, and not those the caller keeps
  (``StagedOutputs.kept``: another command's outputs, see :func:`ankle_kin.pipeline.output_groups`).
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time
from pathlib import Path
from typing import Any

from ..signals import Terminated, hold_signals, release_signals, terminate_as_interrupt  # noqa: F401

TABLE_FORMATS = ("csv", "parquet", "mot", "sto", "c3d")
MOTION_FORMATS = ("mot", "sto", "c3d")  # time series of the angles only (C3D: one file per trial, all joints)


def summary_name(fmt: str) -> str:
    """The summary table's file name for a table format (OpenSim formats hold time series: the summary is CSV)."""
    return f"summary.{'csv' if fmt in MOTION_FORMATS else fmt}"
JOURNAL_NAME = ".ankle-kin-commit.json"
STAGING_PREFIX = ".ankle-kin-staging-"  # + PID-HOST + .json: the temporaries a run has staged, until it commits
LOCK_NAME = ".ankle-kin-lock.json"  # where flock fails: who holds the folder (created exclusively)
RECORD_NAME = "run.json"
HOST = socket.gethostname()
FOREIGN_STALE_S = 24 * 3600  # another host's journal, staging list, lock file or temporary: stale only after this
LONG_NAME = 100  # bytes: a longer output name is staged under a hash of it (the temporary stays under 255 bytes)


def _host_tag(host: str = HOST) -> str:
    """A short, file-name-safe tag of a host name (in temporaries' names)."""
    return hashlib.sha1(host.encode("utf-8", "surrogatepass")).hexdigest()[:8]


def _owner() -> str:
    """``PID-HOSTTAG``: whose a temporary is (PIDs are only unique on one host)."""
    return f"{os.getpid()}-{_host_tag()}"


def temp_name(name: str, kind: str = "tmp", owner: str | None = None) -> str:
    """The name an output ``name`` is staged (``tmp``) or backed up (``bak``) under beside it:
    ``.NAME.tmp-PID-HOSTTAG``, or for a name longer than LONG_NAME bytes ``.ak~HASH.tmp-PID-HOSTTAG``, so that
    any legal output name has a legal temporary."""
    base = name if len(name.encode("utf-8", "surrogateescape")) <= LONG_NAME else \
        "ak~" + hashlib.sha1(name.encode("utf-8", "surrogateescape")).hexdigest()[:16]
    return f".{base}.{kind}-{owner or _owner()}"


def _owner_of(name: str) -> tuple[int, str] | None:
    """(PID, host tag) of a temporary named by :func:`temp_name` (an older ``...-PID``: this host), or None."""
    parts = name.rsplit(".", 1)[-1].split("-")
    if len(parts) not in (2, 3) or parts[0] not in ("tmp", "bak") or not parts[1].isdigit() or len(parts[1]) > 10:
        return None
    return int(parts[1]), parts[2] if len(parts) == 3 else _host_tag()


def _stale(pid: int, host_tag: str, path: Path) -> bool:
    """Whether the work of process ``pid`` on the host tagged ``host_tag`` (found as ``path``) is over: on this
    host, when that process no longer runs; on another host (shared storage), only when ``path`` has not
    changed for FOREIGN_STALE_S (its process cannot be asked)."""
    if host_tag == _host_tag():
        return pid != os.getpid() and not _alive(pid)
    try:
        return time.time() - path.stat().st_mtime > FOREIGN_STALE_S
    except OSError:
        return False


def _warn(message: str) -> None:
    import warnings

    from ..errors import AnkleKinWarning

    warnings.warn(message, AnkleKinWarning, stacklevel=3)


class FolderInUseError(OSError):
    """Another live process holds the output folder's lock."""


class OutputLock:
    """An exclusive ``flock`` on the output folder (re-entrant within one process).

    Where ``flock`` fails (a file system without it), the lock is the file LOCK_NAME, created exclusively and
    naming its host and PID: a lock file of a process that no longer runs on this host is taken over; another
    host's only once it is FOREIGN_STALE_S old. A live lock file is honoured under an ``flock`` too (a host
    without ``flock`` may hold the folder)."""

    _held: dict[Path, int] = {}

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.key = self.folder.resolve()
        self.fd: int | None = None
        self._file: Path | None = None

    def __enter__(self) -> "OutputLock":
        import fcntl

        if self.key in OutputLock._held:  # this process holds it already (e.g. process then write)
            return self
        self.folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.folder, os.O_RDONLY)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                flocked = True
            except BlockingIOError:
                raise FolderInUseError("another ankle-kin run is writing into this folder") from None
            except OSError:  # a file system without flock (some network mounts)
                flocked = False
            self._check_lock_file(flocked)
        except BaseException:
            os.close(fd)
            raise
        self.fd = fd
        OutputLock._held[self.key] = fd
        return self

    def _check_lock_file(self, flocked: bool) -> None:
        """Refuse a live lock file (under an ``flock``, only another host's can be); without the ``flock``,
        create ours (replacing a stale one once)."""
        path, take = self.folder / LOCK_NAME, not flocked
        for _ in range(2):
            try:
                owner = json.loads(path.read_text())
                pid, host = int(owner["pid"]), owner["host"]
                if not isinstance(host, str):  # (this tool writes a host name)
                    raise TypeError(host)
            except FileNotFoundError:
                owner = None
            except (OSError, ValueError, KeyError, TypeError, OverflowError):
                owner, pid, host = {}, -1, HOST  # not ours to trust: stale
            if owner is not None and not (flocked and host == HOST) and not _stale(pid, _host_tag(host), path):
                raise FolderInUseError(f"another ankle-kin run (pid {pid} on host {host}) is writing into this "
                                       f"folder (its lock {LOCK_NAME})")
            if owner is not None:
                path.unlink(missing_ok=True)
            if not take:
                return
            try:
                fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:  # another run took it just now: look again
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(json.dumps({"pid": os.getpid(), "host": HOST, "started": time.time()}))
            self._file = path
            return
        raise FolderInUseError(f"another ankle-kin run is writing into this folder (its lock {LOCK_NAME})")

    def __exit__(self, *exc) -> None:
        if self.fd is not None:
            OutputLock._held.pop(self.key, None)
            if self._file is not None:
                self._file.unlink(missing_ok=True)
                self._file = None
            os.close(self.fd)  # releases the flock
            self.fd = None


class StagedOutputs:
    """Collect output files under temporary names; ``commit()`` puts them all into place as one set.

    Use as a context manager (it takes the folder's lock): on an exception every staged file is deleted.
    ``clean_stale=False``: a folder that is not ours alone (the current folder a batch summary goes to): no
    lock, no journal, no stale-output removal, just a staged single file.
    """

    def __init__(self, folder: str | Path, clean_stale: bool = True):
        self.folder = Path(folder)
        self._staged: list[tuple[Path, Path]] = []
        self._made: list[Path] = []  # folders path_for created (removed again if the set is discarded and they are empty)
        self.kept: list[Path] = []  # files of the earlier run this set leaves in place (another command's outputs)
        self._sigterm = None
        self.managed = clean_stale
        self._lock = OutputLock(self.folder) if clean_stale else None

    def __enter__(self) -> "StagedOutputs":
        if self._lock is not None:
            self._lock.__enter__()
            try:
                recover(self.folder)  # a commit a killed run left half-done is finished first
                remove_killed_staging(self.folder)  # what a killed run had staged
                remove_stale_temporaries(self.folder, _previous_outputs(self.folder))
            except BaseException:
                self._lock.__exit__()
                raise
            self._sigterm = terminate_as_interrupt().__enter__()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is not None:
                self.discard()
        finally:
            if self._sigterm is not None:
                self._sigterm.__exit__()
                self._sigterm = None
            if self._lock is not None:
                self._lock.__exit__()

    @property
    def _listing(self) -> Path:
        """This run's staging list (:func:`remove_killed_staging` reads it if the run is killed)."""
        return self.folder / f"{STAGING_PREFIX}{_owner()}.json"

    def path_for(self, name: str) -> Path:
        """A temporary path to write ``name`` to; it becomes ``folder/name`` on commit."""
        final = self.folder / name
        missing = [p for p in [final.parent, *final.parent.parents] if not p.exists()]
        final.parent.mkdir(parents=True, exist_ok=True)
        self._made += missing  # deepest first
        tmp = final.with_name(temp_name(final.name))
        self._staged.append((tmp, final))
        if self.managed:  # what to remove if this process is killed before it commits or discards (a hint: no fsync)
            self._listing.write_text(json.dumps({"host": HOST, "pid": os.getpid(), "files": [
                t.relative_to(self.folder).as_posix() for t, _ in self._staged]}))
        return tmp

    def staged_path(self, name: str) -> Path:
        """Where ``name`` (relative to the folder) has been written so far, before the commit."""
        final = self.folder / name
        return next(tmp for tmp, f in self._staged if f == final)

    @property
    def names(self) -> list[str]:
        """The staged files, relative to the folder (POSIX form)."""
        return [final.relative_to(self.folder).as_posix() for _, final in self._staged]

    def write_table(self, name: str, table, fmt: str = "csv") -> None:
        """Write a :class:`~ankle_kin.table.Table` (or a pandas DataFrame) as CSV or Parquet."""
        write_table(self.path_for(name), table, fmt)

    def open_table(self, name: str, fmt: str = "csv") -> "TableWriter":
        """A :class:`TableWriter` for ``name``: the table's rows written as they come."""
        return TableWriter(self.path_for(name), fmt)

    def write_json(self, name: str, obj: Any) -> None:
        self.path_for(name).write_text(json.dumps(obj, indent=2) + "\n")

    def write_text(self, name: str, text: str) -> None:
        self.path_for(name).write_text(text)

    def commit(self) -> list[Path]:
        """Rename every staged file into place, as one set (see the module docstring); returns the finals."""
        if not self.managed:
            for tmp, final in self._staged:
                os.replace(tmp, final)
            done, self._staged = [final for _, final in self._staged], []
            return done
        staged = sorted(self._staged, key=lambda tf: tf[1].name == RECORD_NAME)  # run.json last
        previous = _previous_outputs(self.folder)
        stale = [f for f in previous if f not in {final for _, final in staged} and f not in self.kept]
        remove_stale_temporaries(self.folder, [final for _, final in staged] + previous + [self.folder / JOURNAL_NAME])
        journal = self.folder / JOURNAL_NAME
        blocked = hold_signals()
        try:
            rel = lambda p: p.relative_to(self.folder).as_posix()  # noqa: E731 (a moved folder still recovers)
            _write_atomically(journal, json.dumps({
                "pid": os.getpid(), "host": HOST, "renames": [[rel(t), rel(f)] for t, f in staged], "remove": [rel(f) for f in stale],
            }))
            backups: list[tuple[Path, Path]] = []  # (final, its backup) for the finals replaced so far
            created: list[Path] = []  # finals that did not exist before
            try:
                record = self.folder / RECORD_NAME
                if record.exists():  # a reader sees no run.json while the set is changing
                    backups.append((record, _backup(record, move=True)))
                for tmp, final in staged:
                    bak = _backup(final) if final != record and final.exists() else None
                    try:
                        os.replace(tmp, final)
                    except OSError:
                        if bak is not None:  # this final was not touched: its backup is not needed
                            bak.unlink(missing_ok=True)
                        raise
                    if bak is not None:
                        backups.append((final, bak))
                    elif final != record or not backups or backups[0][0] != record:
                        created.append(final)
            except OSError:
                _roll_back(backups, created, staged)
                journal.unlink(missing_ok=True)
                raise
            for f in stale:
                f.unlink(missing_ok=True)
            for _, bak in backups:
                bak.unlink(missing_ok=True)
            journal.unlink(missing_ok=True)
        finally:
            release_signals(blocked)
        done, self._staged = [final for _, final in staged], []
        self._listing.unlink(missing_ok=True)
        return done

    def discard(self) -> None:
        for tmp, _ in self._staged:
            try:
                tmp.unlink()
            except OSError:  # never written (or cannot be: the failure being cleaned up)
                pass
        self._staged = []
        if self.managed:
            self._listing.unlink(missing_ok=True)
        for folder in sorted(set(self._made), key=lambda p: len(p.parts), reverse=True):  # deepest first; if empty
            try:
                folder.rmdir()
            except OSError:
                pass
        self._made = []


def _backup(final: Path, move: bool = False) -> Path:
    bak = final.with_name(temp_name(final.name, "bak"))
    bak.unlink(missing_ok=True)
    if move:
        os.replace(final, bak)
    else:
        try:
            os.link(final, bak)  # a second name for the old bytes: restoring it is a rename
        except OSError:  # a file system without hard links (FAT, some network shares): a copy
            import shutil

            shutil.copy2(final, bak)
    return bak


def _roll_back(backups: list[tuple[Path, Path]], created: list[Path], staged: list[tuple[Path, Path]]) -> None:
    """Put the earlier set back: restore replaced files, remove ones this commit created, drop temporaries."""
    for final, bak in reversed(backups):
        try:
            os.replace(bak, final)
        except OSError:
            pass
    for final in created:
        final.unlink(missing_ok=True)
    for tmp, _ in staged:
        tmp.unlink(missing_ok=True)


def _previous_outputs(folder: Path) -> list[Path]:
    """The files the folder's current run.json says that run wrote (none for records without the list)."""
    try:
        listed = json.loads((folder / RECORD_NAME).read_text()).get("outputs") or []
    except (OSError, ValueError, AttributeError):
        return []
    out = []
    for name in listed:
        p = (folder / str(name))
        try:  # only files inside the folder: a record cannot make us delete anything elsewhere
            p.resolve().relative_to(folder.resolve())
        except ValueError:
            continue
        if p.is_file():
            out.append(p)
    return out


def recover(folder: Path) -> None:
    """Finish a commit that a killed run left half-done (its journal names a process that no longer runs).

    A journal of another host is left alone (its run may be live: FolderInUseError) until it is
    FOREIGN_STALE_S old; a journal not written by this tool (a PID that is not one) is removed, with a warning."""
    journal = folder / JOURNAL_NAME
    try:
        entry = json.loads(journal.read_text())
    except FileNotFoundError:
        return
    except (OSError, ValueError):
        journal.unlink(missing_ok=True)
        return
    try:
        pid, host = entry["pid"], entry.get("host", HOST)
        renames = [(str(t), str(f)) for t, f in entry.get("renames", [])]
        removes = [str(f) for f in entry.get("remove", [])]
        if type(pid) is not int or not 0 < pid < 2**31:
            raise ValueError(pid)
        if not isinstance(host, str):
            raise ValueError(f"host {host!r}")
    except (KeyError, TypeError, ValueError, AttributeError) as err:
        journal.unlink(missing_ok=True)
        _warn(f"{journal}: not a commit journal this tool wrote ({type(err).__name__}: {err}); removed it, so the "
              "folder's files are as they were")
        return
    if not _stale(pid, _host_tag(host), journal):
        if host == HOST:  # a live process (we hold the lock, so not one committing here)
            return
        raise FolderInUseError(f"a commit by pid {pid} on host {host} is under way or was cut off; run ankle-kin into "
                               f"this folder on {host} to finish it (or here, once its journal {JOURNAL_NAME} is "
                               f"{FOREIGN_STALE_S // 3600} h old)")
    owner = str(pid) if "host" not in entry else f"{pid}-{_host_tag(host)}"

    def inside(name: str) -> Path | None:  # only paths inside the folder (a journal cannot point elsewhere)
        p = folder / name
        try:
            p.resolve().relative_to(folder.resolve())
        except (ValueError, OSError, RuntimeError):
            return None
        return p

    for tmp, final in renames:
        t, f = inside(tmp), inside(final)
        if t is not None and f is not None and t.exists():
            os.replace(t, f)
            f.with_name(temp_name(f.name, "bak", owner)).unlink(missing_ok=True)
    for name in removes:
        f = inside(name)
        if f is not None:
            f.unlink(missing_ok=True)
    journal.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _write_atomically(path: Path, text: str) -> None:
    tmp = path.with_name(f"{path.name}.tmp-{_owner()}")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_motion(path: Path, table, name: str) -> None:
    """An OpenSim motion file (``.mot``/``.sto``): a header through ``endheader`` (``inDegrees=yes``), then
    tab-separated columns, ``time`` first. ``table`` holds exactly the columns to write, ``time`` first; missing
    values are written ``nan``, as OpenSim's own writer prints them (its reader's ``std::stod`` takes any case). ``name`` is the header's first line: line breaks and other control characters
    in it become spaces (a session refuses them in names; a trial's file name may hold one)."""
    import re

    import numpy as np

    name = re.sub(r"[\x00-\x1f\x7f]", " ", name)
    names = table.names
    data = np.column_stack([np.asarray(table[n], dtype=float) for n in names]) if len(table) else np.zeros((0, len(names)))
    head = [name, "version=1", f"nRows={len(table)}", f"nColumns={len(names)}", "inDegrees=yes", "endheader",
            "\t".join(names)]
    with open(path, "w") as fh:
        fh.write("\n".join(head) + "\n")
        np.savetxt(fh, data, fmt="%.10g", delimiter="\t")


def write_table(path: Path, table, fmt: str = "csv") -> None:
    """CSV (header unquoted, empty cell for NaN, shortest round-trip floats) or Parquet, via pyarrow."""
    import pyarrow as pa

    if isinstance(table, pa.Table):
        arrow = table
    elif hasattr(table, "to_arrow"):
        arrow = table.to_arrow()
    else:  # a pandas DataFrame
        arrow = pa.Table.from_pandas(table, preserve_index=False)
    if fmt == "parquet":
        import pyarrow.parquet as pq

        pq.write_table(arrow, path)
        return
    with pa.OSFile(str(path), "wb") as fh:  # arrow's own file: the writer never calls back into Python
        _append_csv(fh, table, arrow, header=True)


class TableWriter:
    """A table written a piece at a time, to the same bytes (CSV) or the same table (Parquet, in row groups)
    as :func:`write_table` of the whole: :meth:`write` each piece (a :class:`~ankle_kin.table.Table`, not
    changed afterwards), then :meth:`close`.

    From the second piece on, the pieces are converted and written on a second thread (at most ``depth``
    waiting), so that writing overlaps with computing the next ones; a one-piece table (a short trial) is
    written in the caller's thread. A failure in the thread is raised by the next :meth:`write` or by
    :meth:`close`."""

    def __init__(self, path: Path, fmt: str = "csv", depth: int = 2):
        self.path, self.fmt, self.depth = path, fmt, depth
        self._fh = None
        self._parquet = None
        self._error: BaseException | None = None
        self._first = None  # the first piece, held until a second one shows the table is long
        self._queue = None
        self._thread = None
        self._aborted = self._closed = False

    def write(self, piece) -> None:
        if self._error is not None:
            self._raise()
        if self._first is None and self._thread is None:
            self._first = piece
            return
        if self._thread is None:
            import queue
            import threading

            self._queue = queue.Queue(maxsize=self.depth)
            self._thread = threading.Thread(target=self._drain, name="ankle-kin-writer", daemon=True)
            self._thread.start()
            self._queue.put(self._first)
            self._first = None
        self._queue.put(piece)

    def abort(self) -> None:
        """Stop writing (the run failed): what is waiting is dropped, the thread ends, the file is closed."""
        from .stream import join_uninterrupted

        if self._closed:
            return
        self._closed = self._aborted = True
        self._first = None
        if self._thread is not None:
            join_uninterrupted(self._thread, self._end_mark())
        else:
            self._finish()

    def close(self) -> None:
        """Write what is waiting and close the file (an empty file when no piece came)."""
        from .stream import join_uninterrupted

        self._closed = True
        if self._thread is None:
            if self._first is not None:
                try:
                    self._write(self._first)
                except BaseException as err:  # noqa: BLE001 (raised below, once the file is closed)
                    self._error = err
                self._first = None
            self._finish()
        else:
            join_uninterrupted(self._thread, self._end_mark())
        if self._error is not None:
            self._raise()

    def _end_mark(self):
        """A callable that queues the end mark once, when there is room (never blocking: a blocked put that
        Ctrl-C interrupts would leave the thread waiting for it)."""
        import queue

        sent = []

        def send() -> None:
            if not sent:
                try:
                    self._queue.put_nowait(None)
                    sent.append(True)
                except queue.Full:
                    pass
        return send

    def _raise(self) -> None:
        err, self._error = self._error, None
        raise err

    def _drain(self) -> None:
        while True:
            piece = self._queue.get()
            if piece is None:
                break
            if self._error is None and not self._aborted:
                try:
                    self._write(piece)
                except BaseException as err:  # noqa: BLE001 (raised in the caller's thread)
                    self._error = err
        self._finish()

    def _finish(self) -> None:
        try:
            if self._parquet is not None:
                self._parquet.close()
            if self._fh is not None:
                self._fh.close()
            if self._parquet is None and self._fh is None and self._error is None:
                self.path.touch()
        except BaseException as err:  # noqa: BLE001
            self._error = self._error or err

    def _write(self, piece) -> None:
        import pyarrow as pa

        arrow = piece.to_arrow()
        if self.fmt == "parquet":
            import pyarrow.parquet as pq

            if self._parquet is None:
                self._parquet = pq.ParquetWriter(self.path, arrow.schema)
            self._parquet.write_table(arrow)
            return
        header = self._fh is None
        if header:
            self._fh = pa.OSFile(str(self.path), "wb")  # arrow's own file: no calls back into Python
        _append_csv(self._fh, piece, arrow, header)


def _append_csv(fh, table, arrow, header: bool) -> None:
    """``arrow`` (the arrow form of ``table``) as CSV rows onto ``fh``, after the header line if ``header``."""
    import pyarrow as pa
    import pyarrow.csv as pv

    if header:
        fh.write((",".join(arrow.column_names) + "\n").encode())
    pv.write_csv(arrow, fh, pv.WriteOptions(include_header=False, quoting_style=_quoting(table, arrow, pa)))


def _quoting(table, arrow, pa) -> str:
    """``needed`` when some string cell holds a comma, quote or newline, else ``none`` (no quotes at all)."""
    for name, col in zip(arrow.column_names, arrow.columns):
        if pa.types.is_dictionary(col.type) or pa.types.is_string(col.type):
            strings = table.columns[name].categories if hasattr(table, "columns") and pa.types.is_dictionary(
                col.type) else col.to_pylist()
            if any(("," in str(v) or '"' in str(v) or "\n" in str(v)) for v in strings if v is not None):
                return "needed"
    return "none"


def remove_killed_staging(folder: Path) -> None:
    """Delete what runs that were killed before committing had staged (their staging lists name the files;
    the PID in each name no longer runs on this host, or the list is another host's and FOREIGN_STALE_S old),
    and the lists; also a half-written journal's temporary. Another host's recent lists are left, with a warning."""
    for listing in folder.glob(f"{STAGING_PREFIX}*.json"):
        owner = _owner_of("tmp-" + listing.name[len(STAGING_PREFIX):-len(".json")])
        if owner is None:
            continue
        if not _stale(*owner, listing):
            if owner[1] != _host_tag():
                _warn(f"{listing}: a run on another host (pid {owner[0]}) has files staged in this folder; left them "
                      f"(they count as stale after {FOREIGN_STALE_S // 3600} h)")
            continue
        try:
            entry = json.loads(listing.read_text())
        except (OSError, ValueError):
            entry = []
        names = entry.get("files", []) if isinstance(entry, dict) else entry  # (a list: the older form)
        for name in names if isinstance(names, list) else []:
            p = folder / str(name)
            try:  # only our own temporaries inside the folder
                p.resolve().relative_to(folder.resolve())
            except (ValueError, OSError, RuntimeError):
                continue
            if _owner_of(p.name) == owner:
                p.unlink(missing_ok=True)
                try:
                    p.parent.rmdir() if p.parent != folder else None  # a joint folder it made, if now empty
                except OSError:
                    pass
        listing.unlink(missing_ok=True)
    for tmp in folder.glob(f"{JOURNAL_NAME}.tmp-*"):
        _remove_if_orphaned(tmp)


def _remove_if_orphaned(tmp: Path) -> None:
    """Delete ``tmp`` (a :func:`temp_name`) if its process's work is over (:func:`_stale`)."""
    owner = _owner_of(tmp.name)
    if owner is not None and _stale(*owner, tmp):
        tmp.unlink(missing_ok=True)


def remove_stale_temporaries(folder: Path, finals: list[Path]) -> None:
    """Delete the temporaries and backups (:func:`temp_name`) that a killed run (:func:`_stale`) left
    beside ``finals`` (this run's outputs and the earlier run's): never anything else, a user's files included."""
    for final in dict.fromkeys(finals):
        for pattern in (temp_name(final.name, "tmp", "*"), temp_name(final.name, "bak", "*")):
            for tmp in final.parent.glob(pattern):
                _remove_if_orphaned(tmp)
