"""The output transaction (persistence.py): a run's files land as one set or not at all
(staging, journal, rollback, recovery of a killed commit), never over an input, with extra outputs, long
names, several hosts on shared storage, no flock, names that differ only in case, and one-line errors.
Each test failed on the code before the fix it guards."""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
import yaml

import ankle_kin as ak
from ankle_kin import persistence, pipeline
from ankle_kin.errors import AnkleKinError
from ankle_kin.simulate import write_ankle_specimen

from conftest import dead_pid, edit_session, one_error, snapshot

HOST = socket.gethostname()
OTHER_HOST = "elsewhere.example.org"
assert OTHER_HOST != HOST
LOCK = ".ankle-kin-lock.json"  # where flock fails


def hidden(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob(".*"))


def tag(host: str) -> str:  # the host tag, written out (sha1 of the name, 8 hex digits)
    import hashlib

    return hashlib.sha1(host.encode()).hexdigest()[:8]


def age(path, hours: float) -> None:
    then = time.time() - hours * 3600
    os.utime(path, (then, then))


# --- extra outputs are plain names inside the folder that collide with nothing ------------------------

@pytest.mark.parametrize("name,why", [
    ("walk_01.csv", "would replace the set's own walk_01.csv"),
    ("WALK_01.CSV", "would replace the set's own walk_01.csv"),
    ("Summary.csv", "would replace the set's own summary.csv"),
    ("../escaped.csv", "is not a plain file name"),
    ("sub/x.csv", "is not a plain file name"),
    (".hidden.csv", "is not a plain file name"),
    ("run.json", "is not a plain file name"),
])
def test_extra_names_are_refused_before_anything_is_written(short, tmp_path, name, why):
    result = ak.process(short / "session.yaml")
    out = tmp_path / "out" / "set"
    result.write(out)  # an earlier complete set
    before = snapshot(out.parent)
    with pytest.raises(AnkleKinError) as info:
        result.write(out, extra={name: result.summary_table})
    assert str(info.value).startswith(f"{out}: extra output {name!r} ") and why in str(info.value)
    assert snapshot(out.parent) == before and not (tmp_path / "out" / "escaped.csv").exists()
    assert sorted(json.loads((out / "run.json").read_text())["outputs"]) == [k.split("/", 1)[1] for k in before]


def test_a_plain_extra_is_written_with_the_set(short, tmp_path):
    result = ak.process(short / "session.yaml")
    result.write(tmp_path / "o", extra={"uncertainty.csv": result.summary_table})
    assert "uncertainty.csv" in json.loads((tmp_path / "o" / "run.json").read_text())["outputs"]


def test_an_extra_named_in_capitals_is_written_in_the_format_its_name_says(short, tmp_path):
    """The names are accepted ignoring case (X.PARQUET), so the format is chosen ignoring case too (was: CSV
    text in a file named .PARQUET)."""
    import pyarrow.parquet as pq

    result = ak.process(short / "session.yaml")
    result.write(tmp_path / "o", extra={"U.PARQUET": result.summary_table, "V.Csv": result.summary_table})
    assert pq.read_table(tmp_path / "o" / "U.PARQUET").num_rows == len(result.summary_table.to_pandas())
    assert (tmp_path / "o" / "V.Csv").read_bytes() == (tmp_path / "o" / "summary.csv").read_bytes()


# --- a legal output name has a legal temporary; a failed run leaves no staging list ---------------------

STEM = "w" * 250


@pytest.fixture
def long_stem(short):
    os.replace(short / "walk_01.c3d", short / f"{STEM}.c3d")
    return edit_session(short, trials=[f"{STEM}.c3d"])


@pytest.mark.parametrize("fmt", ["csv", "parquet", "mot", "sto", "c3d"])
def test_a_250_character_stem_in_every_format(long_stem, tmp_path, cli, fmt):
    out = tmp_path / "o"
    rc, _, err = cli("process", long_stem, "--out", out, "--format", fmt)
    name = f"{STEM}.{fmt}"
    if len(name) <= 255:
        assert rc == 0, err
        assert (out / name).is_file() and hidden(out) == []
        assert name in json.loads((out / "run.json").read_text())["outputs"]
    else:  # .parquet: the output name itself is too long; refused before computing, nothing left
        assert rc == 1
        assert one_error(err) == (f"Error: {out}: the output name {'w' * 24}...{'w' * 4}.parquet is 258 bytes, more "
                                  "than a file name may have (255); rename the trial file (or choose another --format)")
        assert not out.exists()


def test_a_failed_run_leaves_no_staging_list(short, tmp_path, monkeypatch):
    """A temporary that cannot even be created (so that removing it fails too) used to stop the cleanup
    before the staging list was removed."""
    monkeypatch.setattr(persistence, "temp_name", lambda name, kind="tmp", owner=None: "x" * 300)
    out = tmp_path / "o"
    with pytest.raises(AnkleKinError, match="File name too long"):
        ak.process(short / "session.yaml").write(out)
    assert hidden(out) == []


# --- several hosts, no flock --------------------------------------------------------------------------------

def test_another_hosts_recent_staging_is_left_and_an_old_one_removed(short, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    pid = dead_pid()  # dead here; on the other host it may well run
    owner = f"{pid}-{tag(OTHER_HOST)}"
    temp = out / f".walk_01.csv.tmp-{owner}"
    temp.write_text("theirs")
    listing = out / f"{persistence.STAGING_PREFIX}{owner}.json"
    listing.write_text(json.dumps({"host": OTHER_HOST, "pid": pid, "files": [temp.name]}))
    with pytest.warns(ak.AnkleKinWarning, match=f"a run on another host \\(pid {pid}\\) has files staged"):
        ak.process(short / "session.yaml").write(out)
    assert temp.exists() and listing.exists()  # (also beside an output of ours: not removed)
    for p in (temp, listing):
        age(p, 25)
    ak.process(short / "session.yaml").write(out)
    assert not temp.exists() and not listing.exists()


def test_another_hosts_journal_is_not_replayed_until_it_is_old(short, tmp_path, cli):
    out = tmp_path / "o"
    ak.process(short / "session.yaml").write(out)
    owner = f"{dead_pid()}-{tag(OTHER_HOST)}"
    staged = out / f".walk_01.csv.tmp-{owner}"
    staged.write_text("theirs")
    journal = out / persistence.JOURNAL_NAME
    journal.write_text(json.dumps({"pid": int(owner.split("-")[0]), "host": OTHER_HOST,
                                   "renames": [[staged.name, "walk_01.csv"]], "remove": []}))
    before = snapshot(out)
    rc, _, err = cli("process", short / "session.yaml", "--out", out)
    assert rc == 1
    assert one_error(err) == (f"Error: {out}: a commit by pid {owner.split('-')[0]} on host {OTHER_HOST} is under way "
                              f"or was cut off; run ankle-kin into this folder on {OTHER_HOST} to finish it (or here, "
                              f"once its journal {persistence.JOURNAL_NAME} is 24 h old); wait for it to finish or "
                              "choose another folder")
    assert snapshot(out) == before
    age(journal, 25)
    rc, _, err = cli("process", short / "session.yaml", "--out", out)
    assert rc == 0, err
    assert not journal.exists() and not staged.exists() and hidden(out) == []


def test_journals_staging_lists_and_temporaries_name_their_host(short, tmp_path, monkeypatch):
    seen = {}
    real = persistence._write_atomically

    def spy(path, text):
        seen["journal"] = json.loads(text)
        seen["listing"] = json.loads(next(path.parent.glob(f"{persistence.STAGING_PREFIX}*.json")).read_text())
        seen["temps"] = sorted(p.name for p in path.parent.glob(".*.tmp-*"))
        return real(path, text)

    monkeypatch.setattr(persistence, "_write_atomically", spy)
    ak.process(short / "session.yaml").write(tmp_path / "o")
    me = f"{os.getpid()}-{tag(HOST)}"
    assert seen["journal"]["host"] == HOST and seen["journal"]["pid"] == os.getpid()
    assert seen["listing"]["host"] == HOST and seen["listing"]["pid"] == os.getpid()
    assert seen["temps"] and all(n.endswith(f".tmp-{me}") for n in seen["temps"])


def no_flock(monkeypatch):
    import fcntl

    def refuse(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", refuse)


def test_without_flock_a_lock_file_keeps_a_second_run_out(short, tmp_path, monkeypatch, cli):
    no_flock(monkeypatch)
    out = tmp_path / "o"
    held = {}
    real = persistence.StagedOutputs.commit

    def commit(self):
        held["lock"] = json.loads((self.folder / LOCK).read_text())
        return real(self)

    monkeypatch.setattr(persistence.StagedOutputs, "commit", commit)
    ak.process(short / "session.yaml").write(out)
    assert held["lock"]["host"] == HOST and held["lock"]["pid"] == os.getpid()
    assert not (out / LOCK).exists()  # released
    lock = out / LOCK
    for host, pid, hours, refused in [(OTHER_HOST, dead_pid(), 0, True), (HOST, os.getppid(), 0, True),
                                      (HOST, dead_pid(), 0, False), (OTHER_HOST, dead_pid(), 25, False)]:
        lock.write_text(json.dumps({"host": host, "pid": pid, "started": 0}))
        age(lock, hours)
        before = snapshot(out)
        rc, _, err = cli("process", short / "session.yaml", "--out", out)
        if refused:
            assert rc == 1 and one_error(err) == (
                f"Error: {out}: another ankle-kin run (pid {pid} on host {host}) is writing into this folder (its "
                f"lock {LOCK}); wait for it to finish or choose another folder")
            assert snapshot(out) == before
        else:
            assert rc == 0, err
            assert not lock.exists()


def test_a_live_lock_file_is_honoured_under_flock_too(short, tmp_path, cli):
    out = tmp_path / "o"
    out.mkdir()
    (out / LOCK).write_text(json.dumps({"host": OTHER_HOST, "pid": 12, "started": 0}))
    rc, _, err = cli("process", short / "session.yaml", "--out", out)
    assert rc == 1 and "another ankle-kin run (pid 12 on host elsewhere.example.org)" in one_error(err)


# --- an output never replaces an input; the set is the unit ---------------------------------------------------

def test_output_folder_that_holds_the_inputs_is_refused_before_computing(specimen, cli, monkeypatch):
    before = snapshot(specimen)
    rc, _, err = cli("process", "session.yaml", "--out", ".", cwd=specimen)
    assert rc == 1
    assert one_error(err) == ("Error: .: writing walk_02.csv there would replace walk_02.csv, which the session reads; "
                              "choose another output folder (--out, or the session's `output`)")
    assert snapshot(specimen) == before
    path = edit_session(specimen, output=".")
    before = snapshot(specimen)
    computed = []
    monkeypatch.setattr("ankle_kin.pipeline.compute", lambda *a: computed.append(a))
    rc, _, err = cli("process", path)
    assert rc == 1 and "would replace" in one_error(err) and not computed  # refused before any work
    assert snapshot(specimen) == before


def test_batch_into_the_specimens_own_folders_is_refused(specimen, tmp_path, cli):
    before = snapshot(specimen)
    rc, out, err = cli("batch", specimen / "session.yaml", "--out-root", specimen.parent, "--jobs", "1")
    assert rc == 1 and "would replace" in err
    assert snapshot(specimen) == before


def test_a_failed_rename_puts_the_earlier_set_back(specimen, tmp_path, monkeypatch):
    from ankle_kin import persistence as writers

    out = tmp_path / "out"
    ak.process(specimen / "session.yaml").write(out)
    before = snapshot(out)
    real, calls = os.replace, []

    def immutable(src, dst):
        calls.append(dst)
        if str(dst).endswith("walk_02.csv"):
            raise PermissionError(1, "Operation not permitted")
        return real(src, dst)

    result = ak.process(edit_session(specimen, fit="eq1"))
    monkeypatch.setattr(writers.os, "replace", immutable)
    with pytest.raises(ak.AnkleKinError, match="cannot write the output"):
        result.write(out)
    assert any(str(c).endswith("walk_01.csv") for c in calls)  # walk_01 had been replaced, then put back
    monkeypatch.undo()
    assert snapshot(out) == before  # the earlier set, whole, and no temporaries or backups


def test_a_second_run_into_a_folder_in_use_is_refused(specimen, tmp_path, cli):
    import subprocess
    import sys

    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, os, sys, time; "
                               "fd = os.open(sys.argv[1], os.O_RDONLY); fcntl.flock(fd, fcntl.LOCK_EX); "
                               "print('held', flush=True); time.sleep(30)", str(out)],
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout is not None
    try:
        assert holder.stdout.readline().strip() == "held"
        rc, _, err = cli("process", specimen / "session.yaml", "--out", out)
        assert rc == 1
        assert one_error(err) == (f"Error: {out}: another ankle-kin run is writing into this folder; wait for it to "
                                  "finish or choose another folder")
        assert list(out.iterdir()) == []
    finally:
        holder.kill()
        holder.wait()
    assert cli("process", specimen / "session.yaml", "--out", out)[0] == 0  # a killed holder leaves no lock


def test_ctrl_c_during_commit_finishes_the_set_first(specimen, tmp_path, monkeypatch):
    import signal

    from ankle_kin import persistence as writers

    out = tmp_path / "out"
    ak.process(specimen / "session.yaml").write(out)
    result = ak.process(edit_session(specimen, fit="eq1"))
    real, sent = os.replace, list[str]()

    def interrupted(src, dst):
        if not sent:
            sent.append(dst)
            os.kill(os.getpid(), signal.SIGINT)  # held back until the commit is done
        return real(src, dst)

    monkeypatch.setattr(writers.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        result.write(out)
    monkeypatch.undo()
    import json

    record = json.loads((out / "run.json").read_text())
    assert record["settings"]["fit"] == "eq1"  # the new set is complete
    assert sorted(record["outputs"]) == sorted(p for p in snapshot(out))


# `ak.process(SESSION).write(OUT)`, killed (as by SIGKILL: nothing runs after) just before its third rename into
# OUT: an audit hook (sys.addaudithook) sees each os.replace/os.rename, so no name of ankle_kin's is patched
DIES_AT_THIRD_RENAME = """
import os, sys
into, renames = os.path.abspath(sys.argv[2]) + os.sep, []
def dying(event, args):
    if event == "os.rename" and os.path.abspath(args[1]).startswith(into):
        renames.append(args)
        if len(renames) == 3:
            os._exit(9)
sys.addaudithook(dying)
import ankle_kin as ak
ak.process(sys.argv[1]).write(sys.argv[2])
"""


def test_a_commit_killed_half_way_is_finished_by_the_next_run(specimen, tmp_path):
    import json
    import subprocess
    import sys

    out = tmp_path / "out"
    ak.process(specimen / "session.yaml").write(out)
    path = edit_session(specimen, fit="eq1")
    proc = subprocess.run([sys.executable, "-c", DIES_AT_THIRD_RENAME, str(path), str(out)], capture_output=True,
                          text=True)
    assert proc.returncode == 9, proc.stderr
    assert (out / writers_journal()).exists() and not (out / "run.json").exists()  # half-done, and visibly so
    ak.process(path).write(out)  # the next run finishes (then replaces) the set
    record = json.loads((out / "run.json").read_text())
    assert sorted(record["outputs"]) == sorted(snapshot(out)) and not (out / writers_journal()).exists()


def writers_journal():
    from ankle_kin.persistence import JOURNAL_NAME

    return JOURNAL_NAME


def test_outputs_of_a_dropped_trial_are_removed_but_user_files_stay(specimen, tmp_path):
    out = tmp_path / "out"
    ak.process(specimen / "session.yaml").write(out)
    (out / "notes.txt").write_text("mine")
    (out / "walk_99.csv").write_text("also mine: not in the run record")
    ak.process(edit_session(specimen, trials=["walk_01.c3d"])).write(out)
    assert sorted(snapshot(out)) == ["notes.txt", "run.json", "summary.csv", "walk_01.csv", "walk_99.csv"]


def test_stale_temporary_cleanup_leaves_user_files_alone(specimen, tmp_path):
    out = tmp_path / "out"
    (out / "notes" / "deep").mkdir(parents=True)
    mine = [out / "notes" / "deep" / ".thesis.tex.tmp-4000000", out / ".data.bak-999999"]
    for p in mine:
        p.write_text("mine")
    dead = out / ".walk_01.csv.tmp-4000001"  # ours, from a killed run
    dead.write_text("half")
    ak.process(specimen / "session.yaml").write(out)
    assert all(p.exists() for p in mine) and not dead.exists()


def test_a_half_done_commit_recovers_after_the_folder_was_moved(specimen, tmp_path):
    import json
    import shutil
    import subprocess
    import sys

    out = tmp_path / "J"
    proc = subprocess.run([sys.executable, "-c", DIES_AT_THIRD_RENAME, str(specimen / "session.yaml"), str(out)],
                          capture_output=True)
    assert proc.returncode == 9
    shutil.move(out, tmp_path / "J2")
    ak.process(specimen / "session.yaml").write(tmp_path / "J2")
    record = json.loads((tmp_path / "J2" / "run.json").read_text())
    assert sorted(record["outputs"]) == sorted(snapshot(tmp_path / "J2"))


def test_a_file_system_without_hard_links_still_commits_and_rolls_back(specimen, tmp_path, monkeypatch):
    from ankle_kin import persistence as writers

    out = tmp_path / "out"
    ak.process(specimen / "session.yaml").write(out)
    before = snapshot(out)

    def no_links(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(writers.os, "link", no_links)
    real = os.replace

    def immutable(src, dst):
        if str(dst).endswith("walk_02.csv"):
            raise PermissionError(1, "Operation not permitted")
        return real(src, dst)

    result = ak.process(edit_session(specimen, fit="eq1"))
    monkeypatch.setattr(writers.os, "replace", immutable)
    with pytest.raises(ak.AnkleKinError):
        result.write(out)
    monkeypatch.setattr(writers.os, "replace", real)
    assert snapshot(out) == before  # rolled back from copies
    result.write(out)  # and without the failing rename, the new set lands
    assert '"fit": "eq1"' in (out / "run.json").read_text()


def test_what_a_killed_run_had_staged_is_removed_by_the_next(specimen, tmp_path):
    from ankle_kin.persistence import JOURNAL_NAME, STAGING_PREFIX

    out = tmp_path / "out"
    pid = dead_pid()
    (out / "ankle").mkdir(parents=True)
    staged = [out / "ankle" / f".walk_01.csv.tmp-{pid}", out / f".summary.csv.tmp-{pid}"]
    for p in staged:
        p.write_text("half")
    (out / f"{STAGING_PREFIX}{pid}.json").write_text(json.dumps([p.relative_to(out).as_posix() for p in staged]))
    (out / f"{JOURNAL_NAME}.tmp-{pid}").write_text("{")
    mine = out / f".notes.txt.tmp-{pid}"  # a user's file that looks like ours, but no list names it
    mine.write_text("mine")
    pipeline.process(specimen / "session.yaml", out)
    left = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.name.startswith("."))
    assert left == [mine.name] and not (out / "ankle").exists()


def test_killed_mid_write_leaves_the_earlier_output_whole(tmp_path):
    write_ankle_specimen(tmp_path / "s", seed=6, frames=60_000, fmt="csv")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "ankle_kin.cli", "process", str(tmp_path / "s" / "session.yaml"), "--out", str(out),
           "-q"]
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and not list(out.glob(".*.tmp-*")) and proc.poll() is None:
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    visible = {p.name: p.read_bytes() for p in out.iterdir() if not p.name.startswith(".")}
    assert visible == before  # every table is the earlier one, whole
    # the next run clears the dead run's temporaries and replaces the tables
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert not list(out.glob(".*.tmp-*"))


def test_failed_run_leaves_earlier_output_intact(specimen, tmp_path, cli):
    out = tmp_path / "out"
    assert cli("process", specimen / "session.yaml", "--out", out)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    path = edit_session(specimen, trials=["walk_02.csv", "walk_01.c3d", "missing.c3d"])
    assert cli("process", path, "--out", out)[0] == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_failure_while_writing_leaves_nothing_partial(specimen, tmp_path, monkeypatch):
    from ankle_kin.io import formats
    from ankle_kin.pipeline import process

    out = tmp_path / "out"
    process(specimen / "session.yaml").write(out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    calls = {"n": 0}
    real = formats.write_table

    def flaky(path, df, fmt="csv"):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(28, "No space left on device")
        return real(path, df, fmt)

    monkeypatch.setattr(formats, "write_table", flaky)
    from ankle_kin.errors import AnkleKinError

    with pytest.raises(AnkleKinError, match="cannot write the output"):
        process(specimen / "session.yaml").write(out)
    assert calls["n"] >= 2  # the failure did happen
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # no temp files, nothing replaced


# --- names that differ only in case --------------------------------------------------------------------------

@pytest.mark.parametrize("renames,message", [
    ({"walk_02.csv": "Summary.csv"}, "a trial named 'Summary' would collide with the output's summary table"),
    ({"walk_01.c3d": "SUMMARY.c3d"}, "a trial named 'SUMMARY' would collide with the output's summary table"),
    ({"walk_01.c3d": "Walk.c3d", "walk_02.csv": "walk.csv"}, "two trials share the file stem 'Walk' and 'walk'"),
    ({"walk_01.c3d": "UNCERTAINTY.c3d"}, "a trial named 'UNCERTAINTY' would collide with the output's uncertainty"),
])
def test_trial_names_that_differ_only_in_case_collide(short, cli, renames, message):
    data = yaml.safe_load((short / "session.yaml").read_text())
    for old, new in renames.items():
        os.replace(short / old, short / new)
        data["trials"] = [new if t == old else t for t in data["trials"]]
    path = edit_session(short, trials=data["trials"])
    rc, _, err = cli("process", path, "--out", short.parent / "o")
    assert rc == 1
    line = one_error(err)
    assert line.startswith(f"Error: {path}: at key trials: {message}") and "ignoring case" in line
    assert not (short.parent / "o").exists()


@pytest.mark.parametrize("joints,message", [
    (["Report"], "a joint named 'Report' would collide with the report's folder"),
    (["ankle", "ANKLE"], "joints 'ankle' and 'ANKLE' would share an output folder"),
])
def test_joint_names_that_differ_only_in_case_collide(short, cli, joints, message):
    data = yaml.safe_load((short / "session.yaml").read_text())
    joint = {k: data.pop(k) for k in ("reference", "moving", "virtual_points") if k in data}
    data["joints"] = {name: joint for name in joints}
    (short / "session.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    rc, _, err = cli("process", short / "session.yaml")
    assert rc == 1 and message in one_error(err)


# --- one line, not a traceback --------------------------------------------------------------------------

def test_output_folders_no_file_system_can_hold_are_one_line(short, tmp_path, cli):
    (tmp_path / "loopA").symlink_to(tmp_path / "loopB")
    (tmp_path / "loopB").symlink_to(tmp_path / "loopA")
    long_name, deep = "a" * 300, "/".join(["d" * 200] * 25)
    cases = [
        (tmp_path / "loopA" / "x", "a symbolic link loop in the path; fix the links or choose another output folder"),
        (tmp_path / long_name, f"the folder name {'a' * 24}...{'a' * 12} is 300 bytes, more than a file name may have "
                               "(255); choose a shorter output folder"),
        (tmp_path / deep, f"the output folder's path is {len(str(tmp_path / deep).encode())} bytes, too deep for "
                          "outputs below it (paths end at 4096 bytes); choose a shorter output folder"),
        (short / "session.yaml" / "x", "cannot be the output folder (Not a directory); fix the path or choose another "
                                       "output folder"),
    ]
    for out, message in cases:
        rc, _, err = cli("process", short / "session.yaml", "--out", out)
        text = str(out) if len(str(out)) <= 80 else f"{str(out)[:40]}...{str(out)[-36:]}"
        assert rc == 1 and one_error(err) == f"Error: {text}: {message}"


def test_an_output_folder_that_is_a_file_or_a_dangling_link_says_so(short, tmp_path, cli):
    """Were: 'cannot write the output (File exists)' (mkdir's words, for a folder name that exists but is none)."""
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "link").symlink_to(tmp_path / "nowhere")
    cases = [
        (tmp_path / "a_file", "not a folder (a file of that name is there); choose another output folder"),
        (tmp_path / "link", f"{tmp_path / 'link'} is a symbolic link to {tmp_path / 'nowhere'}, which does not "
                            "exist; create that folder, fix the link or choose another output folder"),
        (tmp_path / "link" / "sub", f"{tmp_path / 'link'} is a symbolic link to {tmp_path / 'nowhere'}, which does "
                                    "not exist; create that folder, fix the link or choose another output folder"),
    ]
    for out, message in cases:
        rc, _, err = cli("process", short / "session.yaml", "--out", out)
        text = lambda p: str(p) if len(str(p)) <= 80 else f"{str(p)[:40]}...{str(p)[-36:]}"  # noqa: E731
        shown = message.replace(str(tmp_path / "link"), text(tmp_path / "link"), 1)
        assert rc == 1 and one_error(err) == f"Error: {text(out)}: {shown}"
    assert (tmp_path / "a_file").read_text() == "x" and not (tmp_path / "nowhere").exists()


def test_a_session_file_name_over_255_bytes_is_one_line(tmp_path, cli):
    path = tmp_path / ("s" * 300 + ".yaml")
    rc, _, err = cli("process", path)
    assert rc == 1
    assert one_error(err) == f"Error: {path}: cannot read the session file (File name too long); check the path"


@pytest.mark.parametrize("pid", ["abc", 10**30, "12abc", None])
def test_a_journal_with_a_pid_that_is_not_one_leaves_the_folder_usable(short, tmp_path, cli, pid):
    out = tmp_path / "o"
    ak.process(short / "session.yaml").write(out)
    journal = out / persistence.JOURNAL_NAME
    journal.write_text(json.dumps({"pid": pid, "renames": [], "remove": []}))
    for _ in range(2):
        rc, _, err = cli("process", short / "session.yaml", "--out", out)
        assert rc == 0 and "Traceback" not in err, err
    assert not journal.exists()
    assert sorted(json.loads((out / "run.json").read_text())["outputs"]) == sorted(snapshot(out))


@pytest.mark.parametrize("host", [None, ["x"], 7, {"name": "elsewhere"}])
@pytest.mark.parametrize("kind", ["journal", "lock"])
def test_a_journal_or_lock_file_whose_host_is_not_a_name_leaves_the_folder_usable(short, tmp_path, cli, host, kind):
    """This tool writes the host as a string: any other value is not its file (was: taken for a live run on
    host "None" or "['x']", and the folder refused for 24 h)."""
    out = tmp_path / "o"
    ak.process(short / "session.yaml").write(out)
    name = persistence.JOURNAL_NAME if kind == "journal" else LOCK
    (out / name).write_text(json.dumps({"pid": 4242, "host": host, "renames": [], "remove": [], "started": 0}))
    rc, _, err = cli("process", short / "session.yaml", "--out", out)
    assert rc == 0 and "Traceback" not in err, err
    assert not (out / name).exists()
    assert sorted(json.loads((out / "run.json").read_text())["outputs"]) == sorted(snapshot(out))


def test_a_journal_with_a_pid_that_is_not_one_is_named_in_a_warning(short, tmp_path, cli):
    out = tmp_path / "o"
    out.mkdir()
    (out / persistence.JOURNAL_NAME).write_text(json.dumps({"pid": "abc", "renames": [], "remove": []}))
    rc, _, err = cli("process", short / "session.yaml", "--out", out)
    assert rc == 0
    assert (f"Warning: {out / persistence.JOURNAL_NAME}: not a commit journal this tool wrote (ValueError: abc); "
            "removed it, so the folder's files are as they were") in err.splitlines()


def test_an_output_that_differs_from_an_input_only_in_case_is_refused(short, cli):
    """On macOS and Windows STATIC.c3d is static.c3d (the neutral trial): refused as the same file."""
    os.replace(short / "walk_02.csv", short / "STATIC.csv")
    path = edit_session(short, trials=["STATIC.csv"])
    before = snapshot(short)
    rc, _, err = cli("process", path, "--out", short, "--format", "c3d")
    assert rc == 1
    assert one_error(err) == (f"Error: {short}: writing STATIC.c3d there would replace {short / 'static.c3d'}, which "
                              "the session reads; choose another output folder (--out, or the session's `output`)")
    assert snapshot(short) == before


def test_under_flock_this_hosts_lock_file_is_a_dead_runs(short, tmp_path):
    """(A live run on this host would hold the flock.)"""
    out = tmp_path / "o"
    out.mkdir()
    (out / LOCK).write_text(json.dumps({"host": HOST, "pid": os.getppid(), "started": 0}))
    ak.process(short / "session.yaml").write(out)
    assert not (out / LOCK).exists() and (out / "run.json").exists()
