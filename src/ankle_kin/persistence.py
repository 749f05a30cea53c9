"""The output transaction: every output set goes through here, whatever its format (:mod:`ankle_kin.io.formats`
writes the bytes of one file). An output folder holds one run's outputs as a set:

- the folder is checked before any work (:func:`check_target`: names no file system can hold, an output that
  would replace a file the session reads), and locked from then on (:func:`reserved_output`);
- a lock (an ``flock`` on the folder itself, which the kernel drops when the process dies, so a killed run
  cannot leave it stuck) keeps a second run out of a folder in use;
- every file is staged under a temporary name; only when all are written are they renamed into place, with
  SIGINT/SIGTERM held back meanwhile (:mod:`ankle_kin.signals`), the earlier run's ``run.json`` moved aside
  first and the new one renamed last (a folder with ``run.json`` and no commit journal is complete);
- a journal (``.ankle-kin-commit.json``) lists the renames; if the process is killed mid-commit, the next run
  into the folder finishes them (every staged file was complete before the journal was written);
- if a rename fails (e.g. an immutable file), the files already replaced are restored from hard-linked
  backups: the folder keeps the earlier set, whole;
- outputs of the earlier run that this run does not produce are removed, but only files that the earlier
  ``run.json`` lists under ``outputs``, never a user's own files, and not those the caller keeps
  (``StagedOutputs.kept``: another command's outputs, see :func:`output_groups`).
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import socket
import time
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import AnkleKinError, ConfigError
from .io.formats import files_written
from .signals import hold_signals, release_signals, terminate_as_interrupt

if TYPE_CHECKING:
    from .config import Session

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

    from .errors import AnkleKinWarning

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
        # folders path_for created (removed again if the set is discarded and they are empty)
        self._made: list[Path] = []
        self.kept: list[Path] = []  # files of the earlier run this set leaves in place (another command's outputs)
        self._sigterm: terminate_as_interrupt | None = None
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
                "pid": os.getpid(), "host": HOST, "renames": [[rel(t), rel(f)] for t, f in staged],
                "remove": [rel(f) for f in stale],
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


@contextmanager
def output_errors(target: Path):
    """An output folder that is busy or cannot be written, as one line (nothing is left half-written)."""
    try:
        yield
    except FolderInUseError as err:
        raise AnkleKinError(f"{target}: {err}; wait for it to finish or choose another folder") from err
    except OSError as err:
        raise AnkleKinError(f"{target}: cannot write the output ({err.strerror or err}); check the folder") from err


REPORT_FILES = ("report.md", "report.html")  # and the figures under report/


def output_groups(names: list[str], extra: list[str]) -> dict[str, list[str]]:
    """The outputs that are not every run's (the tables, the summary, run.json), by the command that writes
    them: ``report`` (the pages and figures) and each ``extra`` file (``uncertainty.csv``) under its own name.
    A command replaces only its own groups: ``report`` then ``uncertainty`` into one folder keeps the report."""
    report = [n for n in names if n in REPORT_FILES or n.startswith("report/")]
    return ({"report": report} if report else {}) | {n: [n] for n in extra}


def earlier_groups(target: Path) -> dict[str, list[str]]:
    """The earlier run's ``output_groups`` (its run.json), each with the files still there."""
    import json

    try:
        groups = json.loads((target / "run.json").read_text()).get("output_groups") or {}
        groups = {str(g): [str(n) for n in names] for g, names in groups.items()}
    except (OSError, ValueError, AttributeError, TypeError):
        return {}
    root = target.resolve()
    def present(name: str) -> bool:  # a file inside the folder: a record cannot make us keep anything elsewhere
        p = target / name
        return p.is_file() and root in p.resolve().parents
    return {g: [n for n in names if present(n)] for g, names in groups.items() if any(present(n) for n in names)}


def replaced_input(session: Session, target: Path, reads: dict[Path, Any], fmt: str = "csv", report: bool = False,
                   extra: list[str] | None = None) -> tuple[str, Any] | None:
    """The first output of ``session`` in ``target`` that would land on one of ``reads`` (real path -> what to
    name it), as (output name, that entry), or None."""
    names = files_written(session, fmt, report, extra)
    hit = landing_on([target / name for name in names], reads)
    return None if hit is None else (names[hit[0]], hit[1])


def protected(session: Session) -> dict[Path, Path]:
    """The files no output of ``session`` may replace: the session file and every file it reads
    (:meth:`~ankle_kin.config.Session.files_read`), real path -> as named."""
    reads = [p for p in [session.path, *session.files_read()] if p is not None]
    return {Path(os.path.realpath(p)): p for p in reads}


def landing_on(outputs: list[Path], reads: dict[Path, Any]) -> tuple[int, Any] | None:
    """The first of ``outputs`` that is (through links) one of ``reads`` (real path -> what to name it), as
    (its index, that entry), or None: the check of every output, a run's or a batch's, against the inputs.
    Paths are compared ignoring case (as macOS and Windows do: ``Walk.csv`` would replace ``walk.csv`` there)."""
    folded = {str(p).casefold(): entry for p, entry in reads.items()}
    for i, out in enumerate(outputs):
        real = str(Path(os.path.realpath(out))).casefold()
        if real in folded:
            return i, folded[real]
    return None


def check_target(session: Session, target: Path, fmt: str = "csv", report: bool = False,
                 extra: list[str] | None = None) -> None:
    """Refuse an output folder where an output would replace a file the session reads.

    Raises
    ------
    ConfigError
    """
    check_folder(target)
    _check_names(session, target, fmt, report, extra)
    resolved = protected(session)
    hit = replaced_input(session, target, resolved, fmt, report, extra)
    if hit is not None:
        raise ConfigError(f"{target}: writing {hit[0]} there would replace {hit[1]}, which the session reads; "
                          "choose another output folder (--out, or the session's `output`)")
    if report:
        figures = Path(os.path.realpath(target / "report"))
        for out, p in resolved.items():
            if figures in out.parents:
                raise ConfigError(f"{target}: the report's figures would go beside {p}, which the session reads; "
                                  "choose another output folder")


NAME_MAX = 255  # bytes in one path component (ext4, APFS, NTFS, most network file systems)


PATH_MAX = 4096  # bytes in a path (Linux)


def _shown(path: Path) -> str:
    """A path for a message, its middle cut out when it is long."""
    text = str(path)
    return text if len(text) <= 80 else f"{text[:40]}...{text[-36:]}"


def check_folder(target: Path) -> None:
    """Refuse an output folder no file system can hold, in one line and before any work: a name in its path
    longer than NAME_MAX bytes, a path longer than PATH_MAX, a symbolic link loop, a file where a folder goes.

    Raises
    ------
    ConfigError
    """
    for part in Path(target).parts:
        size = len(os.fsencode(part))
        if size > NAME_MAX:
            raise ConfigError(f"{_shown(target)}: the folder name {part[:24]}...{part[-12:]} is {size} bytes, "
                              f"more than a file name may have ({NAME_MAX}); choose a shorter output folder")
    size = len(os.fsencode(os.path.abspath(target)))
    if size + NAME_MAX + 64 > PATH_MAX:  # room for an output name and its temporary below it
        raise ConfigError(f"{_shown(target)}: the output folder's path is {size} bytes, too deep for outputs below it "
                          f"(paths end at {PATH_MAX} bytes); choose a shorter output folder")
    try:
        Path(target).resolve()
        os.stat(target)
    except FileNotFoundError:
        dangling = next((p for p in [Path(target), *Path(target).parents] if p.is_symlink() and not p.exists()), None)
        if dangling is not None:  # (mkdir would say "File exists")
            raise ConfigError(f"{_shown(target)}: {_shown(dangling)} is a symbolic link to {os.readlink(dangling)}, "
                              "which does not exist; create that folder, fix the link or choose another output "
                              "folder") from None
    except RuntimeError as err:  # (Python before 3.13: a loop while resolving)
        raise ConfigError(f"{_shown(target)}: a symbolic link loop in the path; fix the links or choose another "
                          "output folder") from err
    except OSError as err:
        what = "a symbolic link loop in the path" if err.errno == errno.ELOOP else err.strerror or str(err)
        raise ConfigError(f"{_shown(target)}: cannot be the output folder ({what}); fix the path or choose another "
                          "output folder") from err
    else:
        if not os.path.isdir(target):  # (mkdir would say "File exists")
            raise ConfigError(f"{_shown(target)}: not a folder (a file of that name is there); choose another output "
                              "folder")


def _check_names(session: Session, target: Path, fmt: str, report: bool, extra: list[str] | None) -> None:
    """Refuse, before anything is written, an ``extra`` name that is not a plain ``.csv``/``.parquet`` file name
    inside the folder or that names one of the set's own outputs (compared case-insensitively, as macOS and
    Windows do), and any output name longer than NAME_MAX bytes.

    Raises
    ------
    ConfigError
    """
    own = files_written(session, fmt, report)
    taken = {n.split("/")[0].casefold(): n for n in own + (["report/"] if report else [])}
    for name in extra or []:
        if (not isinstance(name, str) or not name or any(ch in name for ch in "/\\\0") or name.startswith(".")
                or not name.lower().endswith((".csv", ".parquet"))):
            raise ConfigError(f"{target}: extra output {name!r} is not a plain file name ending in .csv or .parquet "
                              "(no folders, no leading dot); name a file inside the output folder")
        if name.casefold() in taken:
            raise ConfigError(f"{target}: extra output {name!r} would replace the set's own {taken[name.casefold()]}"
                              " (names compared ignoring case); choose another name")
        taken[name.casefold()] = name
    for name in own + list(extra or []):
        for part in name.split("/"):
            size = len(part.encode("utf-8", "surrogateescape"))
            if size > NAME_MAX:
                raise ConfigError(f"{target}: the output name {part[:24]}...{part[-12:]} is {size} bytes, more than "
                                  f"a file name may have ({NAME_MAX}); rename the trial file (or choose another "
                                  "--format)")


@contextmanager
def reserved_output(session: Session, target: Path, fmt: str = "csv", report: bool = False,
                    extra: list[str] | None = None):
    """Check ``target`` (:func:`check_target`) and hold its lock while the caller computes and writes, so that
    a bad folder is refused before any work and a second run into it is refused at once.

    Raises
    ------
    AnkleKinError
    """
    check_target(session, target, fmt, report, extra)
    new_dirs = [p for p in [target, *target.parents] if not p.exists()]  # made for the lock: gone if the run fails
    with terminate_as_interrupt():  # SIGTERM, as Ctrl-C: the folders made for the run are removed too
        with output_errors(target):
            lock = OutputLock(target).__enter__()
        try:
            yield target
        except BaseException:
            lock.__exit__()
            for folder in new_dirs:  # deepest first; only if still empty
                try:
                    folder.rmdir()
                except OSError:
                    break
            raise
        lock.__exit__()
