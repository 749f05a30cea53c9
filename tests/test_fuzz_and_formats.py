"""Malformed input never escapes as anything but the tool's own errors; the same trial in every format
reads the same; a run killed mid-write leaves no partial table."""

import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ankle_kin.config import load_session
from ankle_kin.errors import AnkleKinError
from ankle_kin.io import read_trial
from ankle_kin.io.c3d import write_c3d
from ankle_kin.io.ndi_binary import write_ndi_binary
from ankle_kin.io.ndi_text import format_ndi_text
from ankle_kin.pipeline import process
from ankle_kin.simulate import write_ankle_specimen

from conftest import SHARED_DATA, angles_close, edit_session

HERE = Path(__file__).resolve().parent


def _seed_files(tmp: Path) -> dict[str, bytes]:
    """Small valid files to mutate: a synthetic C3D, NDI text and binary, plus a few real ones if present."""
    rng = np.random.default_rng(0)
    xyz = rng.normal(0, 300, (40, 4, 3))
    xyz[5:8, 1] = np.nan
    write_c3d(tmp / "a.c3d", ["A", "B", "C", "D"], xyz, 100.0)
    (tmp / "a.csv").write_text(format_ndi_text(["A", "B", "C", "D"], xyz, 100.0))
    write_ndi_binary(tmp / "a.n3d", xyz, 100.0)
    seeds = {p.suffix: p.read_bytes() for p in (tmp / "a.c3d", tmp / "a.csv", tmp / "a.n3d")}
    for rel, key in (("c3dorg/sample_02/pc_int.c3d", "int.c3d"), ("c3dorg/sample_01/Eb015vr.c3d", "dec.c3d"),
                     ("optotrak-fp/test_optotrak.tsv", ".tsv")):
        if (SHARED_DATA / rel).exists():
            seeds[key] = (SHARED_DATA / rel).read_bytes()
    return seeds


SEED_NAMES = [".c3d", ".csv", ".n3d", "int.c3d", "dec.c3d", ".tsv"]  # the last three: real files, when present


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    return _seed_files(tmp_path_factory.mktemp("seeds"))


def _seed(seeds, name):
    assume(name in seeds)  # a real file that ../shared/data does not hold
    return seeds[name]


def _read_mutant(tmp_path, name, data):
    path = tmp_path / ("m" + (name if name.startswith(".") else "_" + name))
    path.write_bytes(data)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            trial = read_trial(path, units="mm", rate_hz=100.0, marker_names=["A", "B", "C", "D"])
        except AnkleKinError:
            return
        finally:
            assert time.perf_counter() - start < 2.0, "a malformed file took too long"
    assert trial.xyz.ndim == 3 and trial.xyz.shape[2] == 3 and len(trial.frames) == trial.xyz.shape[0]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])
@given(name=st.sampled_from(SEED_NAMES), cut=st.floats(0, 1), data=st.data())
def test_truncated_files(tmp_path, seeds, name, cut, data):
    blob = _seed(seeds, name)
    _read_mutant(tmp_path, name, blob[: int(len(blob) * cut)])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])
@given(name=st.sampled_from(SEED_NAMES), flips=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)),
                                                        min_size=1, max_size=12))
def test_flipped_bytes(tmp_path, seeds, name, flips):
    blob = bytearray(_seed(seeds, name))
    for where, value in flips:
        blob[min(int(where * len(blob)), len(blob) - 1)] = value
    _read_mutant(tmp_path, name, bytes(blob))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])
@given(name=st.sampled_from(SEED_NAMES), garbage=st.binary(min_size=1, max_size=600))
def test_garbage_headers(tmp_path, seeds, name, garbage):
    blob = _seed(seeds, name)
    _read_mutant(tmp_path, name, garbage + blob[len(garbage):])


def test_c3d_header_words_at_their_extremes(tmp_path, seeds):
    """Frame counts, block pointers and parameter counts set to 0 and 65535 are refused or read, quickly."""
    base = bytearray(seeds[".c3d"])
    for offset in (0, 2, 4, 6, 8, 16, 18, 512 + 2):
        for value in (b"\x00\x00", b"\xff\xff", b"\xff\x7f"):
            blob = bytearray(base)
            blob[offset : offset + 2] = value
            _read_mutant(tmp_path, ".c3d", bytes(blob))


def test_same_trial_as_n3d_csv_and_c3d_gives_the_same_table(tmp_path):
    write_ankle_specimen(tmp_path, seed=3, noise_mm=0.1, frames=300)
    trial = read_trial(tmp_path / "walk_01.c3d")
    (tmp_path / "walk_01_fp.csv").write_text(format_ndi_text(trial.labels, trial.xyz, trial.rate_hz))
    write_ndi_binary(tmp_path / "walk_01_ndi.n3d", trial.xyz, trial.rate_hz)
    edit_session(tmp_path, trials=["walk_01.c3d", "walk_01_fp.csv",
                                   {"file": "walk_01_ndi.n3d", "marker_names": trial.labels}])
    result = process(load_session(tmp_path / "session.yaml"))
    base = result.tables["walk_01"]
    angles_close(base, result.tables["walk_01_fp"], atol=1e-6)  # the text holds the float32 values exactly
    angles_close(base, result.tables["walk_01_ndi"], atol=1e-6)  # NDI binary is float32 too
    assert (result.tables["walk_01_ndi"]["frame"] == base["frame"]).all()


def test_session_marker_names_apply_to_every_binary_trial(tmp_path):
    write_ankle_specimen(tmp_path, seed=4, frames=100)
    trial = read_trial(tmp_path / "walk_01.c3d")
    write_ndi_binary(tmp_path / "w.n3d", trial.xyz, trial.rate_hz)
    edit_session(tmp_path, trials=["w.n3d"], marker_names=trial.labels)
    table = process(load_session(tmp_path / "session.yaml")).tables["w"]
    assert table["theta_deg"].notna().sum() == 100 - 17


def test_6d_and_odau_files_are_refused(tmp_path):
    for subitems, kind in ((7, "6D rigid-body (Euler)"), (8, "ODAU voltage"), (13, "6D rigid-body (matrix)")):
        head = bytearray(256)
        head[0] = 32
        head[1:3] = np.int16(2).tobytes()
        head[3:5] = np.int16(subitems).tobytes()
        head[5:9] = np.int32(3).tobytes()
        path = tmp_path / f"r{subitems}.n3d"
        path.write_bytes(bytes(head) + np.zeros(2 * subitems * 3, "<f4").tobytes())
        with pytest.raises(AnkleKinError, match=re.escape(kind) + ".*export the raw 3D marker data"):
            read_trial(path, marker_names=["a", "b"])


def test_old_ndi_ascii_export(tmp_path):
    path = tmp_path / "C#001.txt"
    path.write_text("Input File: C:\\feb28\\C#001.ABC\nFile Type: 32\nNumber of Items: 2\nNumber of Subitems: 3\n"
                    "Number of Frames: 3\nFrequency: 50.000000\n::START\n"
                    "Frame, 1-1, 1-2, 1-3, 2-1, 2-2, 2-3\n"
                    "0, 135.12, -32.14, 12.32, 1.03, 783.32, 378.88\n"
                    "1, 135.10, -32.10, 12.30, -3.697314e+28, -3.697314e+28, -3.697314e+28\n"
                    "2 135.00 -32.00 12.00 1.00 783.00 378.00\n")
    trial = read_trial(path)
    assert trial.labels == ["1", "2"] and trial.rate_hz == 50 and trial.frames.tolist() == [0, 1, 2]
    assert np.isnan(trial.xyz[1, 1]).all() and trial.xyz[2, 1, 1] == 783.0
    assert read_trial(path, marker_names=["tip", "base"]).labels == ["tip", "base"]


def test_rig_file_as_the_geometry(tmp_path):
    write_ankle_specimen(tmp_path, seed=5, frames=100)
    from ankle_kin.simulate import AnkleSpecimen

    spec = AnkleSpecimen()
    rows = "\n".join(f"{i + 1}   {x:.6f}   {y:.6f}   {z:.6f}   1" for i, (x, y, z) in enumerate(spec.foot_V + 7.0))
    (tmp_path / "foot.rig").write_text(f"         Marker Description File\nReal 3D\n 3       ;Number of markers\n"
                                       f"1      ;Number of different views\nFront\nMarker       X          Y         Z      Views\n{rows}\n")
    base = process(load_session(tmp_path / "session.yaml"))
    edit_session(tmp_path, rigid_bodies={"shank": list(spec.shank_labels),
                                         "foot": {"markers": list(spec.foot_labels), "rig": "foot.rig"},
                                         "probe": ["PR1", "PR2", "PR3"]})
    rigged = process(load_session(tmp_path / "session.yaml"))
    angles_close(base.tables["walk_01"], rigged.tables["walk_01"], atol=0.002)
    assert rigged.record["bodies"]["foot"]["geometry_trials"] == ["foot.rig"]


def test_killed_mid_write_leaves_the_earlier_output_whole(tmp_path):
    write_ankle_specimen(tmp_path / "s", seed=6, frames=60_000, fmt="csv")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "ankle_kin.cli", "process", str(tmp_path / "s" / "session.yaml"), "--out", str(out), "-q"]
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
