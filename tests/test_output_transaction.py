"""The output transaction (persistence.py) under adversarial use, second round (issue 17):
extra outputs, long names, several hosts on shared storage, names that differ only in case, signals and
one-line errors. Each test failed on the code before the fix it guards."""

from __future__ import annotations

import errno
import json
import os
import socket
import subprocess
import sys
import time

import pytest
import yaml

import ankle_kin as ak
from ankle_kin.errors import AnkleKinError
from ankle_kin import persistence
from ankle_kin.simulate import write_ankle_specimen

from conftest import edit_session

HOST = socket.gethostname()
OTHER_HOST = "elsewhere.example.org"
assert OTHER_HOST != HOST
LOCK = ".ankle-kin-lock.json"  # where flock fails


def one_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("Error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def snapshot(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def hidden(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob(".*"))


def dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def tag(host: str) -> str:  # the host tag, written out (sha1 of the name, 8 hex digits)
    import hashlib

    return hashlib.sha1(host.encode()).hexdigest()[:8]


def age(path, hours: float) -> None:
    then = time.time() - hours * 3600
    os.utime(path, (then, then))


@pytest.fixture
def short(tmp_path):
    """A small specimen (60 frames a trial)."""
    write_ankle_specimen(tmp_path / "spec", seed=1, frames=60)
    return tmp_path / "spec"


# --- 17.3: extra outputs are plain names inside the folder that collide with nothing ------------------------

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


# --- 17.4: a legal output name has a legal temporary; a failed run leaves no staging list ---------------------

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


# --- 17.15: several hosts, no flock, names that differ in case ------------------------------------------------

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
                              f"once its journal {persistence.JOURNAL_NAME} is 24 h old); wait for it to finish or choose "
                              "another folder")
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


# --- 17.13: one line, not a traceback --------------------------------------------------------------------------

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


def test_a_session_file_name_over_255_bytes_is_one_line(tmp_path, cli):
    path = tmp_path / ("s" * 300 + ".yaml")
    rc, _, err = cli("process", path)
    assert rc == 1 and one_error(err) == f"Error: {path}: cannot read the session file (File name too long); check the path"


def test_a_tls_scheduler_without_tls_settings_is_one_line(short, cli):
    pytest.importorskip("distributed")
    rc, _, err = cli("batch", short / "session.yaml", "--scheduler", "tls://127.0.0.1:1", "--out-root", short.parent / "o")
    assert rc == 1 and one_error(err) == (
        "Error: tls://127.0.0.1:1: a TLS address needs Dask's TLS settings (distributed.comm.tls: the CA file and the "
        "client's certificate and key, in the Dask config); set them, or give a tcp:// address")


def test_a_session_written_by_json_dumps_with_an_emoji(short, tmp_path, cli):
    data = yaml.safe_load((short / "session.yaml").read_text())
    data["specimen"] = "ankle \N{GRINNING FACE}"
    path = short / "emoji.yaml"
    path.write_text(json.dumps(data))  # "\ud83d\ude00": YAML reads the two halves as two lone surrogates
    assert "\\ud83d\\ude00" in path.read_text()
    rc, _, err = cli("process", path, "--out", tmp_path / "o", "--format", "mot")
    assert rc == 0, err
    assert (tmp_path / "o" / "walk_01.mot").read_text(encoding="utf-8").startswith("ankle \N{GRINNING FACE} walk_01\n")
    path.write_text(json.dumps(data).replace("\\ude00", ""))  # half a character
    rc, _, err = cli("process", path, "--out", tmp_path / "o2")
    assert rc == 1 and one_error(err) == (f"Error: {path}: at key specimen: 'ankle \\ud83d' holds an unpaired surrogate "
                                          "(\\ud83d, half of an escaped character); write the character itself")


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


def test_a_journal_with_a_pid_that_is_not_one_is_named_in_a_warning(short, tmp_path, cli):
    out = tmp_path / "o"
    out.mkdir()
    (out / persistence.JOURNAL_NAME).write_text(json.dumps({"pid": "abc", "renames": [], "remove": []}))
    rc, _, err = cli("process", short / "session.yaml", "--out", out)
    assert rc == 0
    assert (f"Warning: {out / persistence.JOURNAL_NAME}: not a commit journal this tool wrote (ValueError: abc); removed "
            "it, so the folder's files are as they were") in err.splitlines()


def test_a_session_nested_3000_deep_from_python_is_refused_like_yaml(short):
    data = yaml.safe_load((short / "session.yaml").read_text())
    deep = node = []
    for _ in range(3000):
        node.append([])
        node = node[0]
    data["specimen"] = deep
    with pytest.raises(ak.AnkleKinError) as info:
        ak.Session.from_dict(data, base_dir=short)
    where = "specimen" + "[0]" * 64
    assert str(info.value) == (f"session: at key {where[:56]}...: nested deeper than 64 levels; a session is a "
                               "shallow mapping")


# --- 17.7: Ctrl-C and SIGTERM, from the first moment to the last --------------------------------------------

SLOW_IMPORT = """
import importlib.abc, runpy, sys, time
class Slow(importlib.abc.MetaPathFinder):  # the command line's own imports take long (a busy machine)
    def find_spec(self, name, path, target=None):
        if name == "typer":
            time.sleep(30)
sys.meta_path.insert(0, Slow())
sys.argv = ["ankle-kin"] + sys.argv[1:]
runpy.run_module("ankle_kin", run_name="__main__", alter_sys=True)
"""


def catches(pid: int, sig: int) -> bool:
    """Whether process ``pid`` has a handler for ``sig`` (Linux: the SigCgt mask in /proc/PID/status)."""
    try:
        text = open(f"/proc/{pid}/status").read()
    except OSError:
        return False
    mask = int(next(line for line in text.splitlines() if line.startswith("SigCgt:")).split()[1], 16)
    return bool(mask >> (sig - 1) & 1)


def started(args, cwd=None, code=None):
    """``python -m ankle_kin ARGS`` (or ``code``) in a subprocess, once it handles SIGTERM (the signal policy is
    in place), or once it has ended."""
    import signal

    if not os.path.exists("/proc/self/status"):
        pytest.skip("needs /proc")
    cmd = [sys.executable, *(["-c", code] if code else ["-m", "ankle_kin"]), *map(str, args)]
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 20
    while proc.poll() is None and not catches(proc.pid, signal.SIGTERM) and time.monotonic() < deadline:
        time.sleep(0.002)
    return proc


@pytest.mark.parametrize("name,code,message", [("SIGTERM", 143, "terminated"), ("SIGINT", 130, "interrupted")])
def test_a_signal_while_the_command_line_starts_is_one_line(short, tmp_path, name, code, message):
    """Before: SIGTERM in the first ~0.2 s (the imports) killed the run with -15 and no message; Ctrl-C there
    printed a KeyboardInterrupt traceback (-2)."""
    import signal

    proc = started(["process", short / "session.yaml", "--out", tmp_path / "o"], code=SLOW_IMPORT)
    proc.send_signal(getattr(signal, name))  # (inside the 30 s import)
    _, err = proc.communicate(timeout=60)
    assert (proc.returncode, err) == (code, f"Error: {message}\n")
    assert not (tmp_path / "o").exists()


def test_ctrl_c_at_random_moments_always_exits_130(tmp_path):
    """Ctrl-C at seeded random moments through a 15,000-frame run: exit 130 and the message every time (before:
    now and then SIGSEGV in the interpreter's shutdown after "interrupted", or a traceback while importing),
    and the folder holds nothing or a whole set."""
    import random
    import signal

    write_ankle_specimen(tmp_path / "spec", seed=3, frames=15000)
    rng = random.Random(7)
    codes = []
    for i in range(6):
        out = tmp_path / f"o{i}"
        proc = started(["process", tmp_path / "spec" / "session.yaml", "--out", out, "-q"])
        time.sleep(rng.uniform(0, 1.2))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        codes.append(proc.returncode)
        if proc.returncode == 0:  # finished before the signal came: a whole set
            assert sorted(json.loads((out / "run.json").read_text())["outputs"]) == sorted(snapshot(out))
            continue
        assert proc.returncode == 130, (codes, err)
        lines = err.splitlines()
        assert lines[-1].startswith("Error: interrupted") and "Traceback" not in err
        assert not out.exists() or sorted(json.loads((out / "run.json").read_text())["outputs"]) == sorted(snapshot(out))
    assert 130 in codes, codes


def test_the_console_script_enters_through_the_signal_policy():
    import tomllib

    from conftest import ROOT

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"ankle-kin": "ankle_kin.__main__:main"}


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
