"""ankle-kin batch: pool, failures, summary, --skip-existing, --fail-fast, Ctrl-C."""

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ankle_kin.batch import find_sessions, nested_folders, output_folder, run_one
from ankle_kin.simulate import write_ankle_specimen

from conftest import edit_session, live_processes, one_error, snapshot


@pytest.fixture
def specimens(tmp_path):
    root = tmp_path / "specimens"
    for i in range(4):
        write_ankle_specimen(root / f"S{i:02d}", seed=i, frames=60)
    return root


def read_summary(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_finds_sessions_and_maps_output_folders(specimens, tmp_path):
    (specimens / "notes.yaml").write_text("just: notes\n")
    sessions = find_sessions([specimens])
    assert [s.parent.name for s in sessions] == ["S00", "S01", "S02", "S03"]
    assert output_folder(sessions[1], sessions, tmp_path / "o") == tmp_path / "o" / "S01"
    assert output_folder(sessions[1], sessions, None) is None


def test_batch_runs_all_and_records_a_failure_without_stopping(specimens, tmp_path, cli):
    bad = specimens / "S02" / "session.yaml"
    bad.write_text(bad.read_text().replace("walk_02.csv", "walk_99.csv"))
    rc, out, err = cli("batch", specimens, "--out-root", tmp_path / "out", "--jobs", "2")
    assert rc == 1
    assert "3 processed, 0 skipped, 1 failed, 0 not run, of 4 specimens" in out
    assert f"failed: {bad}: {specimens / 'S02' / 'walk_99.csv'}: trial file not found" in err
    rows = read_summary(tmp_path / "out" / "batch_summary.csv")
    assert [r["status"] for r in rows] == ["ok", "ok", "ok", "ok", "failed", "ok", "ok"]
    assert rows[0]["trial"] == "walk_01" and rows[0]["frames"] == "60" and float(rows[0]["seconds"]) > 0
    assert (tmp_path / "out" / "S00" / "walk_01.csv").is_file()
    assert not (tmp_path / "out" / "S02").exists()


def test_all_good_exits_0_and_skip_existing_skips_only_what_is_current(specimens, tmp_path, cli):
    out = tmp_path / "out"
    assert cli("batch", specimens, "--out-root", out)[0] == 0
    rc, stdout, _ = cli("batch", specimens, "--out-root", out, "--skip-existing")
    assert rc == 0 and "0 processed, 4 skipped" in stdout
    time.sleep(0.05)
    (specimens / "S01" / "walk_01.c3d").touch()  # newer input, same content: reprocessed
    session = specimens / "S03" / "session.yaml"
    session.write_text(session.read_text() + "fit: eq1\n")  # another setting: reprocessed
    rc, stdout, _ = cli("batch", specimens, "--out-root", out, "--skip-existing")
    assert rc == 0 and "2 processed, 2 skipped" in stdout
    rows = {r["session"].split(os.sep)[-2]: r["status"] for r in read_summary(out / "batch_summary.csv")}
    assert rows == {"S00": "skipped", "S01": "ok", "S02": "skipped", "S03": "ok"}


def test_skip_existing_notices_changed_content(specimens, tmp_path):
    out = tmp_path / "out"
    target = str(out / "S00")
    session = str(specimens / "S00" / "session.yaml")
    assert run_one(session, target).status == "ok"
    assert run_one(session, target, skip_existing=True).status == "skipped"
    record = Path(target) / "run.json"
    record.write_text(record.read_text().replace('"sha256": "', '"sha256": "0', 1))  # hashes no longer match
    os.utime(record, None)
    assert run_one(session, target, skip_existing=True).status == "ok"


def test_fail_fast_stops_early(tmp_path, cli):
    root = tmp_path / "specimens"
    for i in range(6):
        write_ankle_specimen(root / f"S{i:02d}", seed=i, frames=3000)
    p = root / "S00" / "session.yaml"
    p.write_text(p.read_text().replace("walk_02.csv", "walk_99.csv"))
    rc, out, _ = cli("batch", root, "--out-root", tmp_path / "out", "--jobs", "1", "--fail-fast")
    assert rc == 1
    not_run = int(out.split(" not run")[0].split(", ")[-1])
    assert "1 failed" in out and not_run >= 2  # the pool had already handed out a couple


def test_nothing_to_do_is_a_clear_error(tmp_path, cli):
    rc, _, err = cli("batch", tmp_path)
    assert rc == 1 and f"Error: {tmp_path}: no session files" in err
    rc, _, err = cli("batch", tmp_path / "nope.yaml")
    assert rc == 1 and "no such session file or folder" in err


def test_ctrl_c_keeps_finished_specimens_whole(tmp_path):
    root = tmp_path / "many"
    for i in range(16):
        write_ankle_specimen(root / f"S{i:02d}", seed=i, frames=2000)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "ankle_kin.cli", "batch", str(root), "--out-root", str(out),
                             "--jobs", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline and not list(out.glob("*/run.json")):
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode in (130, 0), stderr
    assert "Traceback" not in stderr
    assert not list(out.rglob("*.tmp-*"))  # nothing half-written
    done = sorted(p.parent.name for p in out.glob("*/run.json"))
    for name in done:  # every specimen that has a record is complete
        assert {p.name for p in (out / name).iterdir()} == {"run.json", "summary.csv", "walk_01.csv", "walk_02.csv"}
    rows = read_summary(out / "batch_summary.csv")
    assert sorted(r["session"].split(os.sep)[-2] for r in rows if r["trial"] == "walk_01") == done
    if proc.returncode == 130:
        assert "interrupted" in stderr and len(done) < 16


def test_shards_run_every_specimen_once_with_the_whole_batchs_folders(specimens, tmp_path, cli):
    out = tmp_path / "out"
    for k in (1, 2, 3):
        rc, stdout, err = cli("batch", specimens, "--out-root", out, "--shard", f"{k}/3", "--jobs", "1")
        assert rc == 0, err
    done = sorted(p.parent.name for p in out.glob("*/run.json"))
    assert done == ["S00", "S01", "S02", "S03"]  # the same folders as one unsharded batch
    rows = [r for k in (1, 2, 3) for r in read_summary(out / f"batch_summary_{k}of3.csv")]
    assert sorted({r["session"] for r in rows}) == sorted(str(p) for p in specimens.glob("S*/session.yaml"))
    rc, _, err = cli("batch", specimens, "--shard", "4/3")
    assert rc == 1 and "--shard '4/3': expected K/N with 1 <= K <= N" in err


def test_batch_summary_has_the_warnings_and_batch_prints_them(specimens, tmp_path, cli):
    session = specimens / "S01" / "session.yaml"
    session.write_text(session.read_text().replace("neutral:\n  trial: static.c3d\n", ""))
    rc, _, err = cli("batch", specimens, "--out-root", tmp_path / "out", "--jobs", "1")
    assert rc == 0, err
    assert "Warning: " in err and "no `neutral` key" in err
    rows = {r["session"].split(os.sep)[-2]: r for r in read_summary(tmp_path / "out" / "batch_summary.csv")}
    assert "no `neutral` key" in rows["S01"]["warnings"] and rows["S00"]["warnings"] == ""


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _dask(workers: int = 2, nanny: bool = True):
    """A real Dask scheduler and ``workers`` workers on this machine (`dask scheduler`, `dask worker`):
    (address, the worker processes)."""
    pytest.importorskip("distributed")
    dask = Path(sys.executable).parent / "dask"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    for _ in range(workers):
        procs.append(subprocess.Popen([str(dask), "worker", address, "--nworkers", "1", "--nthreads", "1",
                                       "--no-dashboard", *([] if nanny else ["--no-nanny"])],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    from distributed import Client

    try:
        with Client(address, timeout=30) as client:
            client.wait_for_workers(workers, timeout=60)
        yield address, procs[1:]
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


@pytest.fixture
def dask_cluster():
    """The address of a real Dask scheduler with two workers (:func:`_dask`)."""
    with _dask() as (address, _):
        yield address


@pytest.fixture
def dask_workers():
    """A real Dask scheduler with two workers without nannies (killing one ends it): (address, workers)."""
    with _dask(nanny=False) as cluster:
        yield cluster


def test_batch_on_a_dask_cluster_equals_the_local_pool(specimens, tmp_path, cli, dask_cluster):
    from ankle_kin.compare import compare_dirs

    bad = specimens / "S02" / "session.yaml"
    bad.write_text(bad.read_text().replace("walk_02.csv", "walk_99.csv"))
    rc_pool, out_pool, _ = cli("batch", specimens, "--out-root", tmp_path / "pool", "--jobs", "2")
    rc, out, err = cli("batch", specimens, "--out-root", tmp_path / "dask", "--scheduler", dask_cluster)
    assert rc == rc_pool == 1
    assert "3 processed, 0 skipped, 1 failed" in out and "with 2 workers" in out
    pool = read_summary(tmp_path / "pool" / "batch_summary.csv")
    dask = read_summary(tmp_path / "dask" / "batch_summary.csv")
    strip = lambda rows: [{k: v for k, v in r.items() if k != "seconds"} for r in rows]  # noqa: E731
    assert strip(pool) == strip(dask)
    for name in ("S00", "S01", "S03"):
        diffs = compare_dirs(tmp_path / "pool" / name, tmp_path / "dask" / name, atol_deg=0)
        assert diffs and all(d.ok for d in diffs)


def test_batch_on_a_local_dask_cluster(specimens, tmp_path, cli):
    pytest.importorskip("distributed")
    rc, out, err = cli("batch", specimens, "--out-root", tmp_path / "o", "--scheduler", "local", "--jobs", "2")
    assert rc == 0, err
    assert "4 processed" in out and len(list((tmp_path / "o").glob("*/run.json"))) == 4


def test_an_unreachable_scheduler_is_one_line(specimens, cli):
    """Nothing listening: refused at once (was distributed's retries for 10 s, issue 17.14), in one line."""
    pytest.importorskip("distributed")
    port = _free_port()
    rc, _, err = cli("batch", specimens, "--scheduler", f"tcp://127.0.0.1:{port}")
    assert rc == 1 and [line for line in err.splitlines() if line.startswith("Error:")] == [
        f"Error: tcp://127.0.0.1:{port}: cannot reach a Dask scheduler there (connection refused at 127.0.0.1:{port}); "
        "start one (dask scheduler) or check the address"]
    assert "Traceback" not in err


@pytest.mark.parametrize("address,why", [
    ("tcp://127.0.0.1:0", "(connection refused at 127.0.0.1:0)"),  # was: 'at 127.0.0.1:8786', a port not given
    ("tcp://:8786", "(no host in the address)"),  # was: distributed's retries for 10 s, then 'Timed out'
    ("ucx://127.0.0.1:1", "(TypeError: "),  # was: 'a TLS address needs Dask's TLS settings'
])
def test_a_scheduler_address_is_refused_for_what_is_wrong_with_it(specimens, cli, address, why):
    pytest.importorskip("distributed")
    rc, _, err = cli("batch", specimens, "--scheduler", address)
    errors = [line for line in err.splitlines() if line.startswith("Error:")]
    assert rc == 1 and len(errors) == 1 and "Traceback" not in err, err
    assert errors[0].startswith(f"Error: {address}: cannot reach a Dask scheduler there {why}")
    assert "TLS" not in errors[0]


@pytest.mark.parametrize("dies", ["once", "always"])
def test_a_worker_that_dies_fails_only_its_own_specimen(specimens, tmp_path, dies):
    """A killed worker breaks the whole local pool: the others are run again, in a fresh pool; a specimen that
    kills its worker every time fails alone."""
    import subprocess
    import sys

    marker = tmp_path / "died-once"
    # a worker (any process but the parent) that opens a file of S01 is killed; an audit hook (sys.addaudithook)
    # sees the opening, so no name of ankle_kin's is patched; the pool's workers are forked, and so have it too
    code = ("import os, runpy, signal, sys; from pathlib import Path\n"
            f"parent, marker, always, s01 = os.getpid(), Path({str(marker)!r}), {dies == 'always'}, "
            f"{str(specimens / 'S01') + os.sep!r}\n"
            "def die(event, args):\n"
            "    if event == 'open' and os.getpid() != parent and str(args[0]).startswith(s01) \\\n"
            "            and (always or not marker.exists()):\n"
            "        marker.touch(); os.kill(os.getpid(), signal.SIGKILL)\n"
            "sys.addaudithook(die)\n"
            "sys.argv = ['ankle-kin'] + sys.argv[1:]\n"
            "runpy.run_module('ankle_kin', run_name='__main__', alter_sys=True)")
    proc = subprocess.run([sys.executable, "-c", code, "batch", str(specimens), "--jobs", "2", "--out-root",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    rows = {r["session"].split(os.sep)[-2]: r for r in read_summary(tmp_path / "o" / "batch_summary.csv")}
    assert set(rows) == {"S00", "S01", "S02", "S03"}
    assert all(rows[k]["status"] == "ok" for k in ("S00", "S02", "S03")), proc.stdout
    if dies == "once":
        assert proc.returncode == 0 and rows["S01"]["status"] == "ok"
    else:
        assert proc.returncode == 1 and rows["S01"]["status"] == "failed"
        assert "its worker died while running it, twice" in rows["S01"]["error"]


# --- batch-level outputs and the --out-root layout --------------------------------------------------------


def _files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _as_joint(session, name):
    """``session``'s one joint as ``joints: {name: ...}`` (its tables then go to OUT/<name>/)."""
    import yaml

    data = yaml.safe_load(session.read_text())
    data["joints"] = {name: {k: data.pop(k) for k in ("reference", "moving", "virtual_points")}}
    session.write_text(yaml.safe_dump(data))


def test_the_batch_summary_never_replaces_an_input(tmp_path, cli):
    """A trial, or the session file itself, named batch_summary.csv where the summary goes: refused before any
    work, in one line, the input untouched (was: overwritten, exit 0)."""
    spec = tmp_path / "S"
    write_ankle_specimen(spec, seed=0, frames=60)
    (spec / "walk_02.csv").rename(spec / "batch_summary.csv")
    edit_session(spec / "session.yaml", trials=["walk_01.c3d", "batch_summary.csv"])
    before = _files(spec)
    rc, out, err = cli("batch", spec / "session.yaml", cwd=spec)  # the summary goes to ./batch_summary.csv
    assert rc == 1 and "Traceback" not in err
    assert [line for line in err.splitlines() if line.startswith("Error:")] == [
        f"Error: batch_summary.csv: writing the batch summary there would replace an input of {spec / 'session.yaml'}; "
        "choose another --out-root (or run batch from another folder)"]
    assert _files(spec) == before  # nothing computed: no output folder either
    (spec / "batch_summary.csv").unlink()
    (spec / "session.yaml").rename(spec / "batch_summary.csv")  # now the session file (YAML) has that name
    edit_session(spec / "batch_summary.csv", trials=["walk_01.c3d"])
    before = _files(spec)
    rc, _, err = cli("batch", spec / "batch_summary.csv", "--out-root", spec)
    assert rc == 1 and f"{spec / 'batch_summary.csv'}: writing the batch summary there would replace an input of" in err
    assert _files(spec) == before


def test_out_root_gives_a_session_in_the_common_folder_a_folder_of_its_own(tmp_path, cli):
    """The issue's layout: TOP's session in the sessions' common folder, with a joint named like its sibling's
    folder (`sub`) and a trial named `batch_summary`; SUB in `sub/`. Each set equals that specimen processed
    alone (was: TOP wrote into the out-root itself, so R/sub/walk_01.csv, listed in TOP's run.json, held SUB's
    table, and TOP's `batch_summary` table was replaced by the batch summary)."""
    from ankle_kin.compare import compare_dirs

    top, sub = tmp_path / "spec", tmp_path / "spec" / "sub"
    write_ankle_specimen(top, seed=0, frames=60)
    write_ankle_specimen(sub, seed=1, frames=60)
    (top / "walk_01.c3d").rename(top / "batch_summary.c3d")
    edit_session(top / "session.yaml", trials=["batch_summary.c3d", "walk_02.csv"])
    _as_joint(top / "session.yaml", "sub")
    for folder in (top, sub):
        assert cli("process", folder / "session.yaml", "--out", tmp_path / "alone" / folder.name)[0] == 0
    out = tmp_path / "R"
    rc, stdout, err = cli("batch", top, "--out-root", out, "--jobs", "1")
    assert rc == 0, err
    folders = {p.parent for p in out.rglob("run.json")}
    assert len(folders) == 2 and out not in folders
    for folder in folders:
        assert not [p for p in folders if folder in p.parents]  # no set inside another
    for name, folder in (("spec", top), ("sub", sub)):
        mine = next(f for f in folders
                    if json.loads((f / "run.json").read_text())["session"]["file"] == str(folder / "session.yaml"))
        diffs = compare_dirs(tmp_path / "alone" / name, mine, atol_deg=0)
        assert diffs and all(d.ok and not d.presence for d in diffs), [(d.trial, d.problems, d.presence) for d in diffs]
    assert {r["session"] for r in read_summary(out / "batch_summary.csv")} == {str(top / "session.yaml"),
                                                                               str(sub / "session.yaml")}


def test_a_layout_that_would_nest_one_set_in_another_is_refused_before_computing(tmp_path, cli):
    """Folders that still nest (a session `A/S1.yaml` beside `A/S1/b/session.yaml`; sessions whose `output`s lie
    one in the other, or hold the summary): the later specimen is refused in one line, before computing."""
    root = tmp_path / "A"
    write_ankle_specimen(root, seed=0, frames=60)
    (root / "session.yaml").rename(root / "S1.yaml")
    write_ankle_specimen(root / "S1" / "b", seed=1, frames=60)
    rc, stdout, err = cli("batch", root, "--out-root", tmp_path / "R", "--jobs", "1")
    assert rc == 1 and "1 processed, 0 skipped, 1 failed" in stdout
    assert (f"failed: {root / 'S1' / 'b' / 'session.yaml'}: {tmp_path / 'R' / 'S1' / 'b'}: this folder lies inside "
            f"the output folder of {root / 'S1.yaml'}; give each specimen a folder of its own") in err
    assert not (tmp_path / "R" / "S1" / "b").exists()
    edit_session(root / "S1.yaml", output=str(tmp_path / "own" / "x"))
    edit_session(root / "S1" / "b" / "session.yaml", output=str(tmp_path / "own"))
    rc, stdout, err = cli("batch", root, "--jobs", "1", cwd=tmp_path)
    assert rc == 1 and "this folder holds the output folder of" in err and not (tmp_path / "own" / "run.json").exists()
    edit_session(root / "S1.yaml", output=str(tmp_path))  # where ./batch_summary.csv goes
    rc, stdout, err = cli("batch", root / "S1.yaml", "--jobs", "1", cwd=tmp_path)
    assert rc == 1 and "the batch summary goes into this folder, among this specimen's outputs" in err
    assert not (tmp_path / "run.json").exists()


# --- processes left behind --------------------------------------------------------------------------------


def _copies(tmp_path, n: int, frames: int = 2000) -> Path:
    """A folder of ``n`` copies of one specimen (cheaper to make than ``n`` specimens)."""
    import shutil

    write_ankle_specimen(tmp_path / "one", seed=0, frames=frames)
    for i in range(n):
        shutil.copytree(tmp_path / "one", tmp_path / "many" / f"S{i:02d}")
    return tmp_path / "many"


def _alive(pid: int) -> bool:
    return bool(live_processes(0, pid))


def _session_reading(source, target, **changes):
    """``source``'s session, its files named by absolute path, written to ``target``."""
    import yaml

    data = yaml.safe_load(source.read_text())
    folder = source.parent
    data["virtual_points"] = {k: str(folder / v) for k, v in data["virtual_points"].items()}
    data["neutral"] = {"trial": str(folder / data["neutral"]["trial"])}
    data["trials"] = [str(folder / t) for t in data["trials"]]
    data.update(changes)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(yaml.safe_dump(data))


def test_batch_never_writes_over_another_specimens_inputs_or_folder(tmp_path, cli):
    from ankle_kin.simulate import write_ankle_specimen

    root = tmp_path / "r"
    write_ankle_specimen(root / "p", seed=1, frames=60)  # p/session.yaml reads p/walk_02.csv
    write_ankle_specimen(root / "d", seed=2, frames=60)
    _session_reading(root / "d" / "session.yaml", root / "p.yaml")  # its outputs go to ./p under --out-root .
    before = snapshot(root / "p")
    rc, out, err = cli("batch", root / "p.yaml", root / "p" / "session.yaml", "--out-root", root, "--jobs", "1")
    assert rc == 1 and "would replace an input of" in err
    assert {k: v for k, v in snapshot(root / "p").items() if not k.startswith("out")} == before
    for name in ("a", "b"):
        _session_reading(root / "d" / "session.yaml", root / "q" / f"{name}.yaml", output=str(root / "shared_out"))
    rc, out, err = cli("batch", root / "q" / "a.yaml", root / "q" / "b.yaml", "--jobs", "1", cwd=tmp_path)
    assert rc == 1 and "writes into this folder too" in err and "1 processed" in out


def test_a_tls_scheduler_without_tls_settings_is_one_line(short, cli):
    pytest.importorskip("distributed")
    rc, _, err = cli("batch", short / "session.yaml", "--scheduler", "tls://127.0.0.1:1",
                     "--out-root", short.parent / "o")
    assert rc == 1 and one_error(err) == (
        "Error: tls://127.0.0.1:1: a TLS address needs Dask's TLS settings (distributed.comm.tls: the CA file and the "
        "client's certificate and key, in the Dask config); set them, or give a tcp:// address")


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc to list the workers")
@pytest.mark.parametrize("how", ["pdeathsig", "polling"])
def test_killing_the_batch_parent_alone_ends_its_workers(tmp_path, how):
    """SIGKILL to the parent only (not its group): its pool workers notice and exit, so the pipes a caller
    reads reach EOF (were: reparented, idle for good, holding them open). `polling`: without prctl (as off
    Linux), the workers' watch of their parent's pid does it alone."""
    root = _copies(tmp_path, 8)
    no_prctl = "import ctypes; ctypes.CDLL = lambda *a, **k: (_ for _ in ()).throw(OSError('no prctl')); "
    code = ((no_prctl if how == "polling" else "") +
            "import sys; from ankle_kin.cli import main; sys.argv = ['ankle-kin'] + sys.argv[1:]; main()")
    proc = subprocess.Popen([sys.executable, "-c", code, "batch", str(root), "--out-root", str(tmp_path / "o"),
                             "--jobs", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
            workers = live_processes(1, proc.pid)
            time.sleep(0.01)
        assert len(workers) == 2, "the pool's workers did not start"
        os.kill(proc.pid, signal.SIGKILL)  # the parent alone
        try:
            proc.communicate(timeout=30)  # returns once every holder of the pipes is gone
        except subprocess.TimeoutExpired:
            pytest.fail(f"the pipes stayed open: workers {[w for w in workers if _alive(w)]} outlived the parent")
        assert proc.returncode == -signal.SIGKILL
        deadline = time.monotonic() + 30
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not [w for w in workers if _alive(w)]
    finally:
        for w in workers:  # (only if the test failed: the orphans it started)
            if _alive(w):
                os.kill(w, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()


def test_a_dask_batch_with_no_worker_left_ends(tmp_path, dask_workers):
    """Every worker of the cluster killed during a batch: once the cluster has had none for --worker-wait
    seconds, the specimens not done fail saying so and batch exits 1 (was: it waited for good)."""
    address, workers = dask_workers
    root = _copies(tmp_path, 16)
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "ankle_kin.cli", "batch", str(root), "--out-root", str(out),
                             "--scheduler", address, "--worker-wait", "2"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not list(out.glob("*/run.json")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
        for w in workers:
            w.kill()
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1 and "Traceback" not in stderr, stderr
    rows = read_summary(out / "batch_summary.csv")
    assert {r["session"] for r in rows} == {str(p) for p in root.glob("S*/session.yaml")}
    done = {str(p.parent) for p in out.glob("*/run.json")}
    lost = [r for r in rows if r["status"] == "failed"]
    assert lost and all(
        f"not done: the Dask cluster at {address} has had no worker for 2 s (--worker-wait)" in r["error"]
        for r in lost), lost
    assert all(r["status"] == "ok" for r in rows if r not in lost)
    assert {r["session"] for r in rows if r["status"] == "ok"} <= {str(root / Path(d).name / "session.yaml")
                                                                    for d in done}  # (a lost result: failed)
    assert "failed, 0 not run, of 16 specimens" in stdout


def test_a_specimen_folder_at_the_summarys_path_or_differing_only_in_case_is_refused_before_computing(tmp_path, cli):
    """A session folder named batch_summary.csv (its --out-root folder is where the summary goes), folders
    S1/s1 (one folder on macOS and Windows), an `output` of OUT beside another's out: refused in one line,
    before computing (were: computed, then 'cannot write the batch summary (Is a directory)'; two sets mixed
    in one folder on a case-insensitive file system)."""
    root = tmp_path / "X"
    write_ankle_specimen(root / "BATCH_SUMMARY.csv", seed=0, frames=30)
    write_ankle_specimen(root / "b", seed=1, frames=30)
    rc, stdout, err = cli("batch", root, "--out-root", tmp_path / "R", "--jobs", "1")
    assert rc == 1 and "1 processed, 0 skipped, 1 failed" in stdout, err
    assert (f"failed: {root / 'BATCH_SUMMARY.csv' / 'session.yaml'}: {tmp_path / 'R' / 'BATCH_SUMMARY.csv'}: the batch "
            "summary is written where this folder would be") in err
    assert (tmp_path / "R" / "batch_summary.csv").is_file() and not (tmp_path / "R" / "BATCH_SUMMARY.csv").exists()
    folders = {"a.yaml": tmp_path / "R" / "S1", "b.yaml": tmp_path / "R" / "s1", "c.yaml": tmp_path / "R" / "T",
               "d.yaml": tmp_path / "R" / "t" / "sub", "e.yaml": tmp_path / "r"}
    errors = nested_folders(folders, tmp_path / "R" / "batch_summary.csv")
    assert errors.keys() == {"b.yaml", "d.yaml", "e.yaml"}
    assert "a.yaml writes into this folder too" in errors["b.yaml"]
    assert "lies inside the output folder of c.yaml" in errors["d.yaml"]
    assert "holds the output folder of a.yaml" in errors["e.yaml"]


def test_a_shard_without_out_root_judges_the_whole_batchs_layout(tmp_path, cli):
    """Sessions' own `output`s, b's inside a's, the two in different shards: shard 2 (b alone) refuses b as the
    whole batch does (was: only the shard's own sessions were judged, so b's set landed inside a's)."""
    root = tmp_path / "X"
    write_ankle_specimen(root / "a", seed=0, frames=30)
    write_ankle_specimen(root / "b", seed=1, frames=30)
    edit_session(root / "b", output=str(root / "a" / "out" / "sub"))
    rc, stdout, err = cli("batch", root, "--jobs", "1", "--shard", "2/2", cwd=tmp_path)
    assert rc == 1 and "0 processed, 0 skipped, 1 failed" in stdout, err
    assert (f"failed: {root / 'b' / 'session.yaml'}: {root / 'a' / 'out' / 'sub'}: this folder lies inside the output "
            f"folder of {root / 'a' / 'session.yaml'}") in err
    assert not (root / "a" / "out").exists()
    rc, stdout, err = cli("batch", root, "--jobs", "1", "--shard", "1/2", cwd=tmp_path)
    assert rc == 0 and (root / "a" / "out" / "run.json").is_file(), err
