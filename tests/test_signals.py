"""Signal policy: Ctrl-C and SIGTERM from the command line's first moment to its last, in a process, a
streamed run, the in-memory route and a batch's workers: one line, the exit code of the signal, and an
output folder that holds the earlier set or a whole new one."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from ankle_kin import pipeline
from ankle_kin.simulate import write_ankle_specimen

from conftest import one_error, snapshot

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
        assert not out.exists() or \
            sorted(json.loads((out / "run.json").read_text())["outputs"]) == sorted(snapshot(out))
    assert 130 in codes, codes


def test_the_console_script_enters_through_the_signal_policy():
    from conftest import ROOT

    tomllib = pytest.importorskip("tomllib", reason="tomllib is Python 3.11's; the package supports 3.10")

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"ankle-kin": "ankle_kin.__main__:main"}


def test_ctrl_c_during_process_says_so(specimen, cli, monkeypatch):
    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr("ankle_kin.pipeline.compute", interrupted)
    rc, _, err = cli("process", specimen / "session.yaml")
    assert rc == 130 and one_error(err).startswith("Error: interrupted")


def test_sigterm_raises_once_and_only_in_a_main_process():
    import os
    import signal

    from ankle_kin.signals import Terminated, terminate_as_interrupt

    before = signal.getsignal(signal.SIGTERM)
    with terminate_as_interrupt():
        with pytest.raises(Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
            import time

            time.sleep(1)  # the handler runs here
        os.kill(os.getpid(), signal.SIGTERM)  # a second one, during the cleanup: ignored
    assert signal.getsignal(signal.SIGTERM) is before


def test_sigterm_while_streaming_leaves_the_earlier_set_and_no_temporaries(long_specimen, tmp_path):
    import signal
    import time

    out = tmp_path / "out"
    pipeline.process(long_specimen / "session.yaml", out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = _slow_cli(["process", long_specimen / "session.yaml", "--out", out], tmp_path, slow_below=out)
    deadline = time.monotonic() + 60
    while not list(out.glob(".*.tmp-*")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    assert proc.poll() is None, "the run ended before it staged anything"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "Error: terminated; an output folder holds the earlier set" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # no temporaries, the earlier set intact


SLOW_WRITES = """
import os, runpy, sys, time
below, seconds = os.path.abspath(sys.argv[1]) + os.sep, float(sys.argv[2])
def slow(event, args):  # Python's audit hook: every file the run opens for writing below BELOW takes SECONDS
    if event == "open" and isinstance(args[0], (str, os.PathLike)) and isinstance(args[2], int) \\
            and args[2] & (os.O_WRONLY | os.O_RDWR) and os.path.abspath(args[0]).startswith(below):
        time.sleep(seconds)
sys.addaudithook(slow)
sys.argv = ["ankle-kin"] + sys.argv[3:]
runpy.run_module("ankle_kin", run_name="__main__", alter_sys=True)
"""


def _slow_cli(args, where, slow_below, seconds=0.3):
    """`ankle-kin ARGS` (the console script's path) in a subprocess, in its own process group, where every
    file opened for writing below ``slow_below`` takes ``seconds`` (slow storage: a run to stop). The delay
    comes from an audit hook (sys.addaudithook), so no name of ankle_kin's is patched; batch's workers are
    forked, and so slow too."""
    code = [sys.executable, "-c", SLOW_WRITES, str(slow_below), str(seconds), *map(str, args)]
    return subprocess.Popen(code, cwd=where, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def test_sigterm_in_the_in_memory_route_removes_the_folders_it_made(long_specimen, tmp_path):
    import signal
    import time

    out = tmp_path / "deep" / "out"
    proc = _slow_cli(["process", long_specimen / "session.yaml", "--out", out, "--format", "mot"], tmp_path,
                     slow_below=tmp_path / "deep")
    deadline = time.monotonic() + 60
    while not out.exists() and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "Error: terminated" in err
    assert not (tmp_path / "deep").exists()


@pytest.mark.skipif(not __import__("os").path.isdir("/proc"), reason="needs /proc to list the workers")
def test_sigterm_to_a_batch_stops_its_workers(long_specimen, tmp_path):
    import os
    import shutil
    import signal
    import time

    root = tmp_path / "many"
    for i in range(4):
        shutil.copytree(long_specimen, root / f"S{i}", symlinks=True)
    proc = _slow_cli(["batch", root, "--jobs", "2", "--out-root", tmp_path / "o"], tmp_path, slow_below=tmp_path / "o")
    deadline = time.monotonic() + 60
    while not list((tmp_path / "o").rglob(".*.tmp-*")) and time.monotonic() < deadline:
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGTERM)  # as a shell or a job scheduler stops a job: the whole group
    proc.communicate(timeout=60)
    deadline = time.monotonic() + 10
    while _running_in_group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _running_in_group(proc.pid)  # no worker left running (a SIGTERM handler in workers kept them alive)


def _running_in_group(pgid: int) -> list[int]:
    """Processes of group ``pgid`` that are not zombies."""
    from conftest import live_processes

    return live_processes(2, pgid)
