"""Warnings that do not stop a run: O outside PQ, unsteady probe, gimbal lock, large residuals, truncation;
and the degenerate-cluster error."""


import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ankle_kin.errors import AnkleKinWarning
from ankle_kin.io import read_trial
from ankle_kin.io.c3d import write_c3d

from conftest import edit_session


def warnings_of(stderr):
    return [l for l in stderr.splitlines() if l.startswith("Warning: ")]


def test_clean_specimen_has_no_warnings(specimen, cli):
    rc, _, err = cli("process", specimen / "session.yaml")
    assert rc == 0 and warnings_of(err) == []


def test_origin_outside_segment_pq(specimen, cli):
    path = edit_session(specimen, virtual_points={"P": [40, 0, 0], "Q": [-30, 0, 0], "R": [90, 100, 0]})
    rc, _, err = cli("process", path)
    assert rc == 0
    assert f"Warning: {path}: the origin O of V lies outside segment PQ (at -0.71 of the way from P to Q)" in err
    assert "warn_origin_outside: false" in err
    rc, _, err = cli("process", edit_session(specimen, warn_origin_outside=False))
    assert rc == 0 and "outside segment PQ" not in err


def test_unsteady_probe(specimen, cli):
    trial = read_trial(specimen / "digitize_R.c3d")
    xyz = trial.xyz.copy()
    probe = [trial.labels.index(m) for m in ("PR1", "PR2", "PR3")]
    xyz[30:, probe] += np.array([4.0, 0.0, 0.0])  # the tip slipped 4 mm half-way through
    write_c3d(specimen / "digitize_R.c3d", trial.labels, xyz, trial.rate_hz)
    rc, _, err = cli("process", specimen / "session.yaml")
    assert rc == 0
    line = [w for w in warnings_of(err) if "virtual point R is unsteady" in w]
    assert line and "check the digitization" in line[0]


def test_large_residuals_name_the_body(specimen, cli):
    trial = read_trial(specimen / "walk_01.c3d")
    xyz = trial.xyz.copy()
    xyz[50:60, trial.labels.index("FT1")] += 8.0  # a loose marker
    write_c3d(specimen / "walk_01.c3d", trial.labels, xyz, trial.rate_hz)
    rc, _, err = cli("process", specimen / "session.yaml")
    assert rc == 0
    assert any("walk_01.c3d: moving body 'foot' fit residual above 1 mm in 10 frames" in w for w in warnings_of(err))


def test_gimbal_lock_warning_keeps_theta(tmp_path, cli):
    """A foot pitched to 89 deg about V's y: a warning, alpha/gamma ill-defined, theta still right."""
    from scipy.spatial.transform import Rotation

    from ankle_kin.simulate import AnkleSpecimen, write_ankle_specimen

    write_ankle_specimen(tmp_path, frames=50)
    spec = AnkleSpecimen()
    n = 100
    beta = np.linspace(0, 89.0, n)
    R_net = Rotation.from_euler("y", beta[:, None], degrees=True).as_matrix()
    R_G_V = np.broadcast_to(spec.R_G_V0, (n, 3, 3))
    t_G_V = np.broadcast_to(spec.t_G_V0, (n, 3))
    labels, xyz = spec.markers(R_G_V, t_G_V, R_net)
    write_c3d(tmp_path / "pitch.c3d", labels, xyz, 100.0)
    path = edit_session(tmp_path, trials=["pitch.c3d"], neutral="first")
    rc, _, err = cli("process", path, "--out", tmp_path / "o")
    assert rc == 0
    assert any("pitch.c3d: beta is within 5 deg of +-90 in" in w and "theta stays valid" in w for w in warnings_of(err))
    table = np.genfromtxt(tmp_path / "o" / "pitch.csv", delimiter=",", names=True, dtype=None, encoding=None)
    np.testing.assert_allclose(table["theta_deg"], beta, atol=0.01)  # V = the intended V: misalignment 4 deg
    # is about x, so the pitch stays a rotation about V's y; theta never depends on V


def test_degenerate_cluster_is_a_clear_error(tmp_path, cli):
    from ankle_kin.simulate import write_ankle_specimen

    write_ankle_specimen(tmp_path, frames=50)
    for name in ("static.c3d", "walk_01.c3d"):
        trial = read_trial(tmp_path / name)
        xyz = trial.xyz.copy()
        a, b = trial.labels.index("FT1"), trial.labels.index("FT2")
        xyz[:, trial.labels.index("FT3")] = 2 * xyz[:, b] - xyz[:, a]  # FT3 on the line FT1-FT2
        write_c3d(tmp_path / name, trial.labels, xyz, trial.rate_hz)
    rc, _, err = cli("process", tmp_path / "session.yaml")
    assert rc == 1
    assert "rigid body 'foot' are collinear or coincident (degenerate frame)" in err and "Traceback" not in err


def test_truncated_c3d_warns_with_both_numbers(specimen, cli):
    data = (specimen / "walk_01.c3d").read_bytes()
    (specimen / "walk_01.c3d").write_bytes(data[: len(data) - 40 * 7 * 16])  # drop the last 40 frames
    rc, _, err = cli("process", specimen / "session.yaml")
    assert rc == 0
    assert any("walk_01.c3d: truncated: the header says 400 frames but the file holds 362; reading those" in w
               for w in warnings_of(err))  # 362: the last data block was partly kept


def test_truncated_ndi_export_warns_in_process_run_json_and_inspect(specimen, cli):
    """'Number of frames: 400' over 300 data rows: the same warning as a truncated C3D, in process's output,
    run.json and inspect."""
    import json

    lines = (specimen / "walk_02.csv").read_text().splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("Frame"))
    assert "Number of frames: 400" in lines[:header]
    (specimen / "walk_02.csv").write_text("\n".join(lines[: header + 1 + 300]) + "\n")
    expected = "walk_02.csv: truncated: 'Number of frames: 400' but the file holds 300 data rows; reading those"
    rc, _, err = cli("process", specimen / "session.yaml", "--out", specimen / "out")
    assert rc == 0 and sum(expected in w for w in warnings_of(err)) == 1
    record = json.loads((specimen / "out" / "run.json").read_text())
    assert any(expected in w for w in record["warnings"])
    rc, out, _ = cli("inspect", specimen / "walk_02.csv", "--json")
    info = json.loads(out)
    assert rc == 0 and info["frames"] == 300 and info["frames_claimed"] == 400
    assert any(expected in w for w in info["warnings"])


def test_warnings_of_a_two_joint_session_name_the_joint_and_the_body(tmp_path, cli):
    """ankle (shank -> foot) and mtp (foot -> toe): a loose foot marker is the ankle's moving body and the mtp's
    reference body; the mtp pitched to 88 deg about y is near gimbal lock, the ankle is not; a jittery point."""
    from scipy.spatial.transform import Rotation

    from chain import build

    F = 60
    ramp = np.sin(np.linspace(0, np.pi / 2, F))[:, None]
    motions = {"ankle": (Rotation.from_euler("xyz", ramp * [10.0, 5.0, 3.0], degrees=True), np.zeros((F, 3))),
               "mtp": (Rotation.from_euler("xyz", ramp * [2.0, 88.0, 1.0], degrees=True), np.zeros((F, 3)))}
    session = build(tmp_path / "S", motions, frames=F)
    walk = read_trial(tmp_path / "S" / "walk.c3d")
    xyz = walk.xyz.copy()
    xyz[10:17, walk.labels.index("FT1")] += 8.0  # a loose marker in 7 frames
    write_c3d(tmp_path / "S" / "walk.c3d", walk.labels, xyz, walk.rate_hz)
    static = read_trial(tmp_path / "S" / "static.c3d")
    xyz = static.xyz.copy()
    xyz[:, static.labels.index("mtp_R")] += np.random.default_rng(0).normal(0, 3.0, (static.n_frames, 3))
    write_c3d(tmp_path / "S" / "static.c3d", static.labels, xyz, static.rate_hz)
    rc, _, err = cli("process", session, "-q")
    assert rc == 0, err
    lines = [w.split(": ", 2)[2] for w in warnings_of(err) if "walk.c3d" in w]  # after "Warning: <file>: "
    residual = sorted(w for w in lines if "fit residual above" in w)
    assert [w.split(" frames")[0] for w in residual] == [
        "joint ankle: moving body 'foot' fit residual above 1 mm in 7",
        "joint mtp: reference body 'foot' fit residual above 1 mm in 7"]
    lock = [w for w in lines if "gimbal lock" in w]
    assert len(lock) == 1 and lock[0].startswith("joint mtp: beta is within 5 deg of +-90 in ")
    unsteady = [w for w in warnings_of(err) if "unsteady" in w]
    assert len(unsteady) == 1 and "virtual point R of joint mtp is unsteady" in unsteady[0]


def _cut_export(tmp_path, rows: int, cut: int, delimiter: str):
    """An NDI export of ``rows`` rows (each ending with the delimiter, as real exports do) cut ``cut`` bytes into
    its last row, and the rows' values written out (numpy, not the reader)."""
    from ankle_kin.io.ndi_text import format_ndi_text

    xyz = np.random.default_rng(rows).normal(0, 300, (rows, 3, 3)).round(6)
    text = format_ndi_text(["A", "B", "C"], xyz, 100.0, delimiter=delimiter)
    last = text.rstrip("\n").rfind("\n") + 1  # where the last row starts
    path = tmp_path / f"cut_{rows}_{cut}.csv"
    path.write_bytes(text[: last + cut].encode())
    return path, xyz[:-1]


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.sampled_from([2, 40, 4500]), cut=st.integers(1, 60), delimiter=st.sampled_from([",", "\t"]))
def test_an_ndi_export_cut_in_the_middle_of_a_row_reads_its_complete_rows_and_warns(tmp_path, rows, cut, delimiter):
    """A copy cut short in the middle of its last row (no line end; 4500 rows: more than one 1 MiB block) is a
    truncated export: its complete rows are read, with a warning naming the claimed count (was: 'malformed data
    rows (CSV parse error: Row #N: Expected 11 columns, got 3)', nothing read)."""
    path, kept = _cut_export(tmp_path, rows, cut, delimiter)
    with pytest.warns(AnkleKinWarning) as caught:
        trial = read_trial(path)
    assert [str(w.message) for w in caught] == [
        f"{path}: truncated: its last data row is cut short ('Number of frames: {rows}'); reading the {rows - 1} "
        "complete rows before it"]
    np.testing.assert_allclose(trial.xyz, kept, atol=1e-9)
    assert trial.frames.tolist() == list(range(1, rows))


def test_an_ndi_export_cut_in_a_row_warns_in_process(specimen, cli):
    data = (specimen / "walk_02.csv").read_bytes()
    (specimen / "walk_02.csv").write_bytes(data[: data.rstrip(b"\n").rfind(b"\n") + 30])
    rc, _, err = cli("process", specimen / "session.yaml", "--out", specimen / "out")
    assert rc == 0 and ("walk_02.csv: truncated: its last data row is cut short ('Number of frames: 400'); "
                        "reading the 399 complete rows before it") in err
