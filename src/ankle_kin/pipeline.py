"""Session -> tables and a run record: read the trials, build the :class:`~ankle_kin.model.Specimen`, compute
each trial, record what was done. No printing and no exit codes (the CLI's job). :func:`process` writes
nothing (:meth:`Result.write` does); :func:`process_and_write` streams the tables into the output folder.
"""

from __future__ import annotations

import errno
import os
import stat
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .config import DigitizedPoint, FixedPoint, MarkerPoint, Session, StaticNeutral, neutral_rule
from .errors import (AnkleKinError, AnkleKinWarning, ConfigError, DegenerateGeometryError, MarkerNotFoundError,
                     TrialReadError)
from .io.stream import join_uninterrupted
from .model.body import RigidBody
from .model.neutral import static_neutral
from .model.joint import TABLE_COLUMNS, Joint
from .model.points import digitize, fixed_point, marker_point
from .model.specimen import Specimen
from .table import Table
from .trial import Trial


CACHE_BYTES = 32 << 20  # a trial read twice (its bodies' geometry, then its angles): in memory up to this, then on disk
THREAD_BYTES = 4 << 20  # files from this size are parsed and hashed on threads (below, a thread costs more than it saves)


class TrialSource:
    """Reads the trial files of a session with the session's reader options and marker processing: whole
    (:meth:`get`, kept until :meth:`release`) or a chunk at a time (:meth:`chunks`). Each file is hashed as it
    is read (:meth:`hashed`).

    :meth:`release` drops what was read (a later :meth:`get` reads the file again): a :class:`Result` keeps its
    source, but not the trials' arrays, so that writing does not hold every input in memory."""

    def __init__(self, session: Session):
        self.session = session
        self._cache: dict[Path, Trial] = {}
        self._chunk_cache: dict[Path, Any] = {}  # path -> io.stream.ChunkCache
        self.hashes: dict[Path, tuple[str, int]] = {}  # path -> (SHA-256, bytes) of what was read
        used = {name for j in session.joints.values() for name in (j.reference, j.moving)}  # a body no joint uses
        used |= {session.probe.body} if session.probe is not None else set()               # is not read
        self.keep = {m for name, body in session.rigid_bodies.items() if name in used for m in body.markers}
        self.keep |= {sp.marker for j in session.joints.values() for sp in j.virtual_points.values()
                      if isinstance(sp, MarkerPoint)}

    def _options(self, path: Path, processed: bool = True) -> dict[str, Any]:
        s = self.session
        return dict(units=s.units, rate_hz=s.rate_hz, keep=self.keep if processed else None,
                    marker_names=s.marker_names_for(path), zeros_are_missing=s.zeros_are_missing,
                    point_scale=s.point_scale)

    @property
    def _processing(self) -> bool:
        proc = self.session.processing
        return bool(proc.gap_fill_max_frames or proc.lowpass_hz)

    def get(self, path: Path, processed: bool = True) -> Trial:
        """The trial read from ``path`` (a file the session names); ``processed=False``: as the file holds it,
        before the session's gap filling and filtering (not kept)."""
        if path not in self._cache or not processed:
            from .io import read_trial

            s = self.session
            with self.hashed(path):
                trial = read_trial(path, **self._options(path, processed))
            if not processed:
                return trial
            if self._processing:
                from . import processing

                proc = s.processing
                try:
                    trial = processing.apply(trial, proc.gap_fill_max_frames, proc.lowpass_hz)
                except ValueError as err:
                    raise ConfigError(f"{s.label}: at key processing: {err}; lower the cutoff") from err
            self._cache[path] = trial
        return self._cache[path]

    def chunks(self, path: Path, again: bool = False) -> Iterator[Trial]:
        """The trial of ``path`` as consecutive chunks of ``CHUNK_FRAMES`` frames (processed, as :meth:`get`).

        Only one chunk is held at a time, except: a trial already read whole is sliced; gap filling and
        filtering need the whole trial (read whole); ``again=True`` (it will be read a second time) keeps the
        chunks for then (:class:`~ankle_kin.io.stream.ChunkCache`: in memory up to ``CACHE_BYTES``, then in a
        temporary file)."""
        from .trial import CHUNK_FRAMES

        if path in self._chunk_cache:
            cache = self._chunk_cache[path] if again else self._chunk_cache.pop(path)
            yield from cache.chunks()
            if not again:
                cache.close()
            return
        if path in self._cache or self._processing:
            yield from self.get(path).chunks(CHUNK_FRAMES)
            return
        from .io import open_trial
        from .io.stream import ChunkCache, read_ahead

        cache = ChunkCache(CACHE_BYTES) if again else None
        with self.hashed(path):
            chunks = open_trial(path, **self._options(path)).chunks(CHUNK_FRAMES)
            for chunk in (read_ahead(chunks) if _size(path) >= THREAD_BYTES else chunks):
                if cache is not None:
                    cache.add(chunk)
                yield chunk
        if cache is not None and not cache.failed:
            self._chunk_cache[path] = cache

    def release(self) -> None:
        """Forget the trials read so far (their hashes stay)."""
        self._cache.clear()
        for cache in self._chunk_cache.values():
            cache.close()
        self._chunk_cache.clear()

    @contextmanager
    def hashed(self, path: Path):
        """Hash ``path`` (from ``THREAD_BYTES``: on a second thread, while the caller reads it): the record holds
        the hash of the bytes that were read, and a file replaced or changed while it was read is an error."""
        import threading

        from .record import sha256_file

        try:
            before = os.stat(path)
            if not stat.S_ISREG(before.st_mode):
                raise OSError("not a regular file")
        except OSError:
            yield  # the reader gives the one-line error for a missing, unreadable or special file
            return
        digest: dict[str, Any] = {}

        def run() -> None:
            try:
                digest["sha256"] = sha256_file(path)
            except OSError as err:
                digest["error"] = err

        worker = None
        if before.st_size < THREAD_BYTES:
            run()
        else:
            worker = threading.Thread(target=run, name="ankle-kin-sha256", daemon=True)
            worker.start()
        try:
            yield
        except GeneratorExit:  # a reader that stopped early (it found what it looked for): its read still counts
            self._check_hash(path, before, digest, worker)
            raise
        except BaseException as err:
            if worker is not None:
                join_uninterrupted(worker)
            if isinstance(err, AnkleKinError) and _changed(path, before):  # (a truncated file's "malformed rows")
                raise _changed_error(path) from err
            raise
        self._check_hash(path, before, digest, worker)

    def _check_hash(self, path: Path, before, digest: dict, worker) -> None:
        """Record the hash of what was read; a file that changed meanwhile, or since an earlier read, is an error."""
        if worker is not None:
            join_uninterrupted(worker)
        if _changed(path, before):
            raise _changed_error(path)
        if "error" in digest:
            err = digest["error"]
            raise TrialReadError(f"{path}: cannot be read ({err.strerror or err}); check its permissions")
        if path in self.hashes and self.hashes[path][0] != digest["sha256"]:  # read twice (a long trial can be)
            raise TrialReadError(f"{path}: the file changed between two reads of this run; run again once it is "
                                 "complete")
        self.hashes[path] = (digest["sha256"], before.st_size)


def _changed(path: Path, before: os.stat_result) -> bool:
    """``path`` is gone, or another file, or its size or modification time differ from ``before``."""
    try:
        after = os.stat(path)
    except OSError:
        return True
    return (after.st_ino, after.st_size, after.st_mtime_ns) != (before.st_ino, before.st_size, before.st_mtime_ns)


def _changed_error(path: Path) -> TrialReadError:
    return TrialReadError(f"{path}: the file changed while it was being read; run again once it is complete")


def _size(path: Path) -> int:
    try:
        return os.stat(path).st_size
    except OSError:
        return 0


def body_from_session(session: Session, inputs: TrialSource, name: str) -> RigidBody:
    """A body's geometry: from its ``.rig`` file, else measured in its geometry trials (the probe: its
    digitization trials; the others: ``geometry_trial``, else the neutral trial (the session's, else that of the
    first joint with a static neutral that uses the body), else the first trial)."""
    body = session.rigid_bodies[name]
    if body.rig is not None:
        from .io.ndi_binary import read_rig

        with inputs.hashed(body.rig):
            p_rig = read_rig(body.rig)
        if len(p_rig) != len(body.markers):
            raise ConfigError(f"{body.rig}: the rigid-body file defines {len(p_rig)} markers but rigid_bodies.{name} "
                              f"lists {len(body.markers)}; list them in the file's order")
        return RigidBody.from_points(name, body.markers, p_rig, str(body.rig))
    paths = None
    if session.probe is not None and name == session.probe.body:
        paths = list(dict.fromkeys(sp.trial for j in session.joints.values() for sp in j.virtual_points.values()
                                   if isinstance(sp, DigitizedPoint)))
    if not paths:
        statics = [j.neutral.trial for j in session.joints.values()
                   if isinstance(j.neutral, StaticNeutral) and name in (j.reference, j.moving)]
        if session.geometry_trial is not None:
            paths = [session.geometry_trial]
        elif isinstance(session.neutral, StaticNeutral):
            paths = [session.neutral.trial]
        elif statics:
            paths = [statics[0]]
        else:
            paths = [session.trials[0].path]
    later = {t.path for t in session.trials}  # a trial is read again for its angles: streamed, its chunks kept
    trials = [inputs.chunks(p, again=True) if p in later else [inputs.get(p)] for p in paths]  # others: read once
    return RigidBody.from_chunks(name, body.markers, trials, [str(p) for p in paths])


def tip_from_definition(session: Session, probe: RigidBody) -> np.ndarray:
    """The probe's tip in its eq. 1 frame from the session's tool definition (``probe.markers_in_tip_frame``),
    fitted onto the probe's measured geometry: an error when they disagree by more than ``max_residual_mm``
    (another tool, another unit, mislabelled markers), a warning above ``warn_residual_mm``."""
    where = f"{session.label}: probe.markers_in_tip_frame"
    try:
        tip, rms = probe.point_from_definition(session.probe.markers_in_tip_frame)
    except DegenerateGeometryError as err:
        raise DegenerateGeometryError(f"{where}: {err}") from err
    measured = f"the geometry measured in {', '.join(probe.sources)}" if probe.sources else "the measured geometry"
    if rms > session.max_residual_mm:
        raise AnkleKinError(f"{where}: the tool definition does not match {measured} (RMS {rms:.1f} mm after the best "
                            f"fit; more than max_residual_mm {session.max_residual_mm:g}); check the labels, the unit "
                            "(mm) and that it is this probe's definition")
    if rms > session.warn_residual_mm:
        warnings.warn(AnkleKinWarning(f"{where}: the tool definition differs from {measured} by {rms:.2f} mm RMS "
                                      f"(above {session.warn_residual_mm:g} mm)"), stacklevel=3)
    return tip


def specimen_from_session(session: Session, inputs: TrialSource) -> Specimen:
    """The session's bodies, probe, and joints (virtual points, V, neutral), every check done before any
    trial is computed."""
    s = session
    digitized = any(isinstance(sp, DigitizedPoint) for j in s.joints.values() for sp in j.virtual_points.values())
    bodies: dict[str, RigidBody] = {}
    for j in s.joints.values():
        for name in (j.reference, j.moving):
            if name not in bodies:
                bodies[name] = body_from_session(s, inputs, name)
    probe = body_from_session(s, inputs, s.probe.body) if digitized else None
    tip, probe_tip = None, None
    if digitized:
        if s.probe.tip_from is not None:
            from .model.pivot import pivot_calibration

            pivot = pivot_calibration(inputs.get(s.probe.tip_from), probe, s.fit, strict=True)
            tip, probe_tip = pivot.tip_mm, {"tip_from": str(s.probe.tip_from), **pivot.as_record()}
        elif s.probe.markers_in_tip_frame is not None:
            tip = tip_from_definition(s, probe)
            probe_tip = {"markers_in_tip_frame": {k: list(v) for k, v in s.probe.markers_in_tip_frame.items()},
                         "tip_mm": tip}
        else:
            tip, probe_tip = np.asarray(s.probe.tip, float), {"tip_mm": list(s.probe.tip)}
    joints = {}
    for spec in s.joints.values():
        A, B = bodies[spec.reference], bodies[spec.moving]
        points = {}
        for name, sp in spec.virtual_points.items():
            said = f"{name} of joint {spec.name}" if s.joints_given else name  # how messages name the point
            if isinstance(sp, FixedPoint):
                points[name] = fixed_point(sp.xyz)
            elif isinstance(sp, DigitizedPoint):
                points[name] = digitize(said, inputs.get(sp.trial), A, probe, tip, s.fit, s.warn_tip_spread_mm)
            else:
                points[name] = marker_point(said, inputs.get(sp.trial), A, sp.marker, s.fit, s.warn_tip_spread_mm)
        joint = Joint.build(A, B, points, neutral_rule(spec.neutral), label=s.label,
                            warn_origin_outside=s.warn_origin_outside, fit=s.fit, net_rotation=s.net_rotation, warn_residual_mm=s.warn_residual_mm, probe=probe,
                            name=spec.name, decomposition=spec.decomposition, side=spec.side, names=spec.names,
                            axis_min_deg=s.axis_min_deg, max_residual_mm=s.max_residual_mm,
                            max_jump_deg=s.max_jump_deg)
        if isinstance(spec.neutral, StaticNeutral):
            joint.neutral = static_neutral(inputs.get(spec.neutral.trial), A, B, s.fit, s.max_residual_mm,
                                           s.max_jump_deg)
        joints[spec.name] = joint
    return Specimen(joints, probe, probe_tip)


@dataclass
class Result:
    """What a run computed: the tables, the summary and the run record. :func:`process` keeps the tables and
    :meth:`write` writes them; after :func:`process_and_write` (tables streamed) only the summary and the record.

    ``columns`` and ``summary_table`` are the raw tables (:class:`~ankle_kin.table.Table`); ``tables`` and
    ``summary`` are pandas views of them, built on first access (pandas is imported only then). A table's
    name is its path under the output folder without the suffix (``walk_01``).

    Examples
    --------
    >>> result = ak.process("sample_data/session.yaml")
    >>> sorted(result.tables), result.warnings
    (['walk_01', 'walk_02'], [])
    >>> [p.name for p in result.write("out/SIM_ANKLE")]
    ['walk_01.csv', 'walk_02.csv', 'summary.csv', 'run.json']
    """

    session: Session
    specimen: Specimen
    inputs: TrialSource
    columns: dict[str, Table]
    summary_table: Table
    record: dict[str, Any]
    joint_of: dict[str, str] = field(default_factory=dict)  # table name -> its joint
    warnings: list[str] = field(default_factory=list)
    out_dir: Path | None = None  # where :meth:`write` wrote
    written: list[Path] = field(default_factory=list)
    streamed: bool = False  # the tables went to ``out_dir`` as they were computed: this Result holds none
    _pandas: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def tables(self) -> dict[str, Any]:
        """Table name -> pandas DataFrame, exactly the written table's columns and values."""
        if "tables" not in self._pandas:
            self._pandas["tables"] = {k: t.to_pandas() for k, t in self.columns.items()}
        return self._pandas["tables"]

    @property
    def summary(self):
        """The summary table (``summary.csv``) as a pandas DataFrame."""
        if "summary" not in self._pandas:
            self._pandas["summary"] = self.summary_table.to_pandas()
        return self._pandas["summary"]

    def _write_c3d(self, staged) -> None:
        """One C3D per trial: the trial's markers when it was a C3D, and one POINT ``<joint>_angles`` per joint
        (X, Y, Z = the joint's three angles, degrees, under their anatomical names' signs where the joint has
        ``names``), listed in POINT:ANGLES."""
        from .io.c3d import c3d_first_frames, write_c3d

        for spec in self.session.trials:
            angles, frames = {}, None
            for joint_name, joint in self.specimen.joints.items():
                table = self.columns[self.session.table_name(joint_name, spec)]
                angles[f"{joint_name}_angles"] = np.stack([table[c] for c, _ in joint.motion_columns[1:4]], -1)
                frames = table["frame"]
            trial = self.inputs.get(spec.path, processed=False)  # the markers as recorded
            labels, xyz = (trial.labels, trial.xyz) if trial.format == "c3d" else ([], np.zeros((len(frames), 0, 3)))
            first, _, problem = c3d_first_frames(int(frames[0]) if len(frames) else 1, len(frames))
            if problem:  # warned with the output's name, and kept for run.json (its warnings are this list)
                message = f"{staged.folder / spec.name}.c3d: {problem}"
                if message not in self.warnings:
                    self.warnings.append(message)
                warnings.warn(AnkleKinWarning(message), stacklevel=3)
            write_c3d(staged.path_for(f"{spec.name}.c3d"), labels, xyz, trial.rate_hz, first_frame=first, angles=angles)

    def __repr__(self) -> str:
        return (f"Result(specimen={self.session.specimen!r}, tables={list(self.columns)}, "
                f"warnings={len(self.warnings)}, written={len(self.written)})")

    def write(self, out_dir: str | Path | None = None, format: str = "csv", report: bool = False,
              extra: dict[str, Any] | None = None) -> list[Path]:
        """Write every table, ``summary`` and ``run.json`` (and the report) into ``out_dir`` (default: the
        session's ``output``), all or nothing; returns the files written.

        ``extra`` maps a file name to a table written beside the others (e.g. ``uncertainty.csv``).

        Raises
        ------
        AnkleKinError
            The folder cannot be written (nothing is left half-written).
        """
        from .io.writers import TABLE_FORMATS, StagedOutputs

        if format not in TABLE_FORMATS:
            raise AnkleKinError(f"format {format!r}: not a table format; use one of {', '.join(TABLE_FORMATS)}")
        if self.streamed:
            raise AnkleKinError(f"{self.out_dir}: this run's tables were written there as they were computed and are "
                                "not held; use ak.process(session) for a Result that can be written elsewhere")
        target = Path(out_dir) if out_dir is not None else self.session.output
        check_target(self.session, target, format, report, list(extra or ()))
        with _output_errors(target):
            with StagedOutputs(target) as staged:
                self._commit(staged, target, format, report, extra)
        return self.written

    def _commit(self, staged, target: Path, format: str, report: bool = False,
                extra: dict[str, Any] | None = None) -> None:
        """Stage what is not staged yet (a streamed run staged its tables while computing), then commit."""
        from .io.writers import MOTION_FORMATS, summary_name, write_motion

        if format == "c3d":
            self._write_c3d(staged)
        for name, table in self.columns.items():
            if format == "c3d":
                break
            if format in MOTION_FORMATS:
                cols = self.specimen.joints[self.joint_of[name]].motion_columns
                motion = Table({label: table[col] for col, label in cols})
                write_motion(staged.path_for(f"{name}.{format}"), motion, f"{self.session.specimen} {name}")
            else:
                staged.write_table(f"{name}.{format}", table, format)
        summary_fmt = "csv" if format in MOTION_FORMATS else format
        staged.write_table(summary_name(format), self.summary_table, summary_fmt)
        for name, table in (extra or {}).items():
            staged.write_table(name, table, "parquet" if name.lower().endswith(".parquet") else "csv")
        if report:
            from .report import write_report

            write_report(self, staged)
        groups = output_groups(staged.names, list(extra or ()))
        kept = {g: names for g, names in _earlier_groups(target).items() if g not in groups}
        kept_names = [n for names in kept.values() for n in names if n not in staged.names]
        staged.kept = [target / n for n in kept_names]
        self.record["outputs"] = staged.names + kept_names + ["run.json"]
        self.record["output_groups"] = kept | groups  # what a later run may replace or remove, by command
        staged.write_json("run.json", self.record)
        self.written = staged.commit()
        self.out_dir = target


@contextmanager
def _output_errors(target: Path):
    """An output folder that is busy or cannot be written, as one line (nothing is left half-written)."""
    from .io.writers import FolderInUseError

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


def _earlier_groups(target: Path) -> dict[str, list[str]]:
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


def planned_outputs(session: Session, fmt: str = "csv", report: bool = False, extra: list[str] | None = None) -> list[str]:
    """The files a run writes into its output folder, relative to it (the report's figures: under ``report/``)."""
    from .io.writers import summary_name

    tables = session.table_names(fmt)
    names = [f"{name}.{fmt}" for name in tables] + [summary_name(fmt), *(extra or []), "run.json"]
    return names + (["report.md"] if report else [])


def files_read(session: Session) -> dict[Path, Path]:
    """Every file the session reads (the session file, trials, .rig files): real path -> as named."""
    reads = [p for p in [session.path, *session.files_read()] if p is not None]
    return {Path(os.path.realpath(p)): p for p in reads}


def replaced_input(session: Session, target: Path, reads: dict[Path, Any], fmt: str = "csv", report: bool = False,
                   extra: list[str] | None = None) -> tuple[str, Any] | None:
    """The first output of ``session`` in ``target`` that would land on one of ``reads`` (real path -> what to
    name it), as (output name, that entry), or None."""
    names = planned_outputs(session, fmt, report, extra)
    hit = landing_on([target / name for name in names], reads)
    return None if hit is None else (names[hit[0]], hit[1])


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
    resolved = files_read(session)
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
            raise ConfigError(f"{_shown(target)}: the folder name {part[:24]}...{part[-12:]} is {size} bytes, more than "
                              f"a file name may have ({NAME_MAX}); choose a shorter output folder")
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
    own = planned_outputs(session, fmt, report)
    taken = {n.split("/")[0].casefold(): n for n in own + (["report/"] if report else [])}
    for name in extra or []:
        if not isinstance(name, str) or not name or any(ch in name for ch in "/\\\0") or name.startswith(".") \
                or not name.lower().endswith((".csv", ".parquet")):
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
                raise ConfigError(f"{target}: the output name {part[:24]}...{part[-12:]} is {size} bytes, more than a "
                                  f"file name may have ({NAME_MAX}); rename the trial file (or choose another --format)")


@contextmanager
def reserved_output(session: Session, target: Path, fmt: str = "csv", report: bool = False,
                    extra: list[str] | None = None):
    """Check ``target`` (:func:`check_target`) and hold its lock while the caller computes and writes, so that
    a bad folder is refused before any work and a second run into it is refused at once.

    Raises
    ------
    AnkleKinError
    """
    from .io.writers import OutputLock
    from .signals import terminate_as_interrupt

    check_target(session, target, fmt, report, extra)
    new_dirs = [p for p in [target, *target.parents] if not p.exists()]  # made for the lock: gone if the run fails
    with terminate_as_interrupt():  # SIGTERM, as Ctrl-C: the folders made for the run are removed too
        with _output_errors(target):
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


def process_and_write(session: Session | str | Path, out_dir: str | Path | None = None, format: str = "csv",
                      report: bool = False) -> Result:
    """:func:`process` then :meth:`Result.write`, with the output folder checked and locked before any work:
    what ``ankle-kin process`` and each specimen of ``batch`` do.

    CSV and Parquet tables without a report are streamed: each trial is read, computed and written a chunk
    at a time (flat memory at any trial length), to the same files; the Result then holds no tables."""
    from .io.writers import StagedOutputs

    if not isinstance(session, Session):
        from .config import load_session

        session = load_session(session)
    target = Path(out_dir) if out_dir is not None else session.output
    with reserved_output(session, target, format, report):
        if format in ("csv", "parquet") and not report:
            with _output_errors(target):
                with StagedOutputs(target) as staged:
                    result = _process(session, (staged, format))
                    result._commit(staged, target, format)
        else:
            result = process(session)
            result.write(target, format, report)
    return result


def process(session: Session | str | Path) -> Result:
    """Compute every trial of a session (a :class:`~ankle_kin.config.Session` or the path of its YAML file).

    Every :class:`~ankle_kin.errors.AnkleKinWarning` raised on the way is passed on once and kept in
    ``Result.warnings`` and the record.

    Parameters
    ----------
    session : Session, str or Path

    Returns
    -------
    Result
        The tables (kept in memory), the summary, the warnings and the run record; nothing is written.

    Raises
    ------
    AnkleKinError
        For any bad input: nothing has been written.

    Examples
    --------
    >>> result = ak.process(ak.load_session("sample_data/session.yaml"))
    >>> list(result.tables["walk_01"].columns[:5])
    ['frame', 'time_s', 'alpha_deg', 'beta_deg', 'gamma_deg']
    """
    return _process(session)


def _process(session: Session | str | Path, staged: tuple | None = None) -> Result:
    """:func:`process`; ``staged``: (StagedOutputs, format) to stream the tables into as they are computed."""
    messages: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", AnkleKinWarning)
            if not isinstance(session, Session):
                from .config import load_session

                session = load_session(session)
            else:  # validated earlier: its warnings were shown then; keep them for the record
                messages += session.warnings
            try:
                result = _compute(session, *(staged or ()))
            except MarkerNotFoundError as err:  # the labels came from the session file: fix them there
                raise err.fix_in("the session file") from err
    finally:  # pass every warning on once (also when the run failed), and keep the tool's own for the record
        for w in caught:
            if issubclass(w.category, AnkleKinWarning):
                if str(w.message) not in messages:
                    messages.append(str(w.message))
                    warnings.warn(w.message, stacklevel=3)  # the caller of process() or process_and_write()
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    result.warnings = messages
    result.record["warnings"] = messages
    return result


def _compute(s: Session, staged=None, fmt: str = "csv") -> Result:
    """The trials' tables in memory, or (``staged``: a :class:`~ankle_kin.io.writers.StagedOutputs`) written
    into it a chunk at a time as they are computed, in format ``fmt`` (csv or parquet): then a long trial
    never has to fit in memory, and ``Result.columns`` stays empty."""
    from .record import relative, run_record

    inputs = TrialSource(s)
    specimen = specimen_from_session(s, inputs)
    results, per_trial, columns, joint_of = {}, [], {}, {}
    for spec in s.trials:
        names = {joint_name: s.table_name(joint_name, spec) for joint_name in specimen.joints}
        first: list[Trial] = []

        def chunks(path=spec.path):
            reading = inputs.chunks(path)
            try:
                for chunk in reading:
                    if not first:
                        first.append(chunk)
                    yield chunk
            finally:  # stopped early: finish the reading here, so that its checks' errors reach the caller
                reading.close()

        if staged is None:
            pieces: dict[str, list] = {name: [] for name in names}
            trial_results = specimen.run(chunks, lambda joint_name, piece: pieces[joint_name].append(piece), spec.path)
            for joint_name, res in trial_results.items():
                columns[names[joint_name]] = res.table = Table.concat(pieces[joint_name])
        else:
            writers = {joint_name: staged.open_table(f"{name}.{fmt}", fmt) for joint_name, name in names.items()}
            try:
                trial_results = specimen.run(chunks, lambda joint_name, piece: writers[joint_name].write(piece),
                                             spec.path)
                for w in writers.values():
                    w.close()
            except BaseException:  # (also during a close: the others are stopped too)
                for w in writers.values():
                    w.abort()
                raise
        head = first[0]
        for joint_name, res in trial_results.items():
            results[joint_name, spec.name] = res
            joint_of[names[joint_name]] = joint_name
            frames, valid = res.sums.frames, res.sums.valid
            per_trial.append({
                **({"joint": joint_name} if s.joints_given else {}),
                "trial": spec.name, "file": relative(spec.path, s.base_dir), "frames": frames,
                "valid_frames": valid, "valid_frac": valid / frames if frames else 0.0,
                "rate_hz": head.rate_hz, "units": head.units,
                "neutral": None if res.neutral is None else res.neutral.as_record(specimen.joints[joint_name].R_A_V),
            })
    summary = specimen.summary(results, s.nominal_deg, with_joint=s.joints_given)
    inputs.release()
    return Result(s, specimen, inputs, columns, summary, run_record(s, specimen, per_trial, inputs.hashes), joint_of,
                  streamed=staged is not None)


__all__ = ["process", "process_and_write", "reserved_output", "check_target", "Result", "TrialSource", "specimen_from_session", "body_from_session", "TABLE_COLUMNS"]
