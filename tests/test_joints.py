"""Joints as the field names them: several joints per specimen, any sequence, sides, names, screw axes and
translations, pivot calibration. Truths are built with scipy (tests/chain.py), never with ankle_kin's math."""

import json
import re

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.spatial.transform import Rotation

import ankle_kin as ak
from ankle_kin.io.c3d import write_c3d

from chain import build, screw_truth
from conftest import edit_session

F = 120
T = np.arange(F) / 100.0
CARDAN = {"x": "alpha_deg", "y": "beta_deg", "z": "gamma_deg"}


def motion(seq, amplitudes, shift_mm=(0.0, 0.0, 0.0)):
    """Angles (deg) rising smoothly from 0 to ``amplitudes`` in sequence ``seq``, and a displacement of O."""
    ramp = np.sin(np.pi * T / T[-1] / 2)[:, None]
    angles = ramp * np.asarray(amplitudes, float)
    return Rotation.from_euler(seq, angles, degrees=True), ramp * np.asarray(shift_mm, float), angles


def run(session, **changes):
    folder = session.parent
    if changes:
        data = yaml.safe_load(session.read_text())
        for key, value in changes.items():
            joint, _, k = key.partition("__")
            if k:
                data["joints"][joint][k] = value
            else:
                data[key] = value
        session.write_text(yaml.safe_dump(data, sort_keys=False))
    result = ak.process(session)
    result.write(folder / "out")
    return result


@pytest.mark.parametrize("seq_ankle,seq_mtp", [("XZY", "xyz"), ("xyz", "ZXY"), ("ZXY", "XZY")])
def test_two_joint_chain_recovers_the_construction(tmp_path, seq_ankle, seq_mtp):
    """Shank sways; ankle and toe joint move at once, each known in its own V and sequence (noise-free)."""
    R1, d1, a1 = motion(seq_ankle, [-40, 20, 15], [1.5, -2.0, 3.0])
    R2, d2, a2 = motion(seq_mtp, [30, -10, 5], [0.5, 1.0, -0.8])
    session = build(tmp_path, {"ankle": (R1, d1), "mtp": (R2, d2)}, frames=F)
    result = run(session, ankle__decomposition=seq_ankle, mtp__decomposition=seq_mtp)
    assert sorted(result.tables) == ["ankle/walk", "mtp/walk"]
    assert (tmp_path / "out" / "ankle" / "walk.csv").is_file() and (tmp_path / "out" / "mtp" / "walk.csv").is_file()
    for joint, seq, R_net, d, angles in (("ankle", seq_ankle, R1, d1, a1), ("mtp", seq_mtp, R2, d2, a2)):
        table = pd.read_csv(tmp_path / "out" / joint / "walk.csv")
        assert (table["status"] == "ok").all()
        for axis, column in zip(seq.lower(), angles.T):
            np.testing.assert_allclose(table[CARDAN[axis]], column, atol=0.002, err_msg=f"{joint} about {axis}")
        theta, n, s, point = screw_truth(R_net, d)
        np.testing.assert_allclose(table["theta_deg"], np.degrees(theta), atol=0.002)
        np.testing.assert_allclose(table[["tx_mm", "ty_mm", "tz_mm"]], d, atol=0.01)
        turned = np.degrees(theta) >= 1.0  # axis_min_deg
        assert table.loc[~turned, ["axis_x", "axis_px_mm", "axis_shift_mm"]].isna().all().all()
        np.testing.assert_allclose(table.loc[turned, ["axis_x", "axis_y", "axis_z"]], n[turned], atol=1e-4)
        np.testing.assert_allclose(table.loc[turned, "axis_shift_mm"], s[turned], atol=0.01)
        np.testing.assert_allclose(table.loc[turned, ["axis_px_mm", "axis_py_mm", "axis_pz_mm"]], point[turned],
                                   atol=0.05)
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert list(summary[["joint", "trial"]].itertuples(index=False, name=None)) == [("ankle", "walk"), ("mtp", "walk")]
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["joints"]["ankle"]["decomposition"] == seq_ankle and record["settings"]["joints"]["mtp"][2] == seq_mtp
    assert [t["joint"] for t in record["trials"]] == ["ankle", "mtp"]


def test_jcs_reports_the_isb_angles_and_xyz_does_not(tmp_path):
    """(-40 plantarflexion, 20 inversion, 15 internal rotation) as a JCS rotation; V of a right leg: x lateral,
    y up the tibia: +x dorsiflexion, +z eversion, +y internal rotation."""
    R1, d1, _ = motion("XZY", [-40, -20, 15])
    R2, d2, _ = motion("xyz", [0, 0, 0])
    session = build(tmp_path, {"ankle": (R1, d1), "mtp": (R2, d2)}, frames=F)
    names = {"x": "dorsiflexion", "y": "internal_rotation", "z": "eversion"}
    result = run(session, ankle__decomposition="jcs", ankle__names=names)
    last = result.tables["ankle/walk"].iloc[-1]
    assert last["dorsiflexion_deg"] == pytest.approx(-40, abs=0.002)
    assert last["eversion_deg"] == pytest.approx(-20, abs=0.002)  # 20 deg of inversion
    assert last["internal_rotation_deg"] == pytest.approx(15, abs=0.002)
    assert last["alpha_deg"] == last["dorsiflexion_deg"] and last["gamma_deg"] == last["eversion_deg"]
    columns = list(result.tables["ankle/walk"].columns)
    assert columns[2:8] == ["alpha_deg", "beta_deg", "gamma_deg", "dorsiflexion_deg", "internal_rotation_deg",
                            "eversion_deg"]
    xyz = run(session, ankle__decomposition="xyz", ankle__names=None).tables["ankle/walk"].iloc[-1]
    assert abs(xyz["gamma_deg"] - (-20)) > 2  # the fixed-axes reading mixes the motions
    assert xyz["theta_deg"] == pytest.approx(last["theta_deg"], abs=1e-9)


def test_mirrored_left_specimen_equals_the_right(tmp_path):
    R1, d1, _ = motion("XZY", [-30, 15, 10], [1.0, -2.0, 2.5])
    R2, d2, _ = motion("xyz", [25, -8, 6], [0.4, 0.9, -0.7])
    right = run(build(tmp_path / "right", {"ankle": (R1, d1), "mtp": (R2, d2)}, frames=F), decomposition="jcs")
    left = run(build(tmp_path / "left", {"ankle": (R1, d1), "mtp": (R2, d2)}, frames=F, mirror=True),
               decomposition="jcs")
    unmirrored = run(build(tmp_path / "plain", {"ankle": (R1, d1), "mtp": (R2, d2)}, frames=F, mirror=True),
                     decomposition="jcs", side="right")
    for name in right.tables:
        a, b = right.tables[name], left.tables[name]
        for c in a.columns:
            if c == "status":
                assert (a[c] == b[c]).all()
            elif c not in ("reference_rms_mm", "moving_rms_mm"):
                tol = 2e-4 if c.endswith("_deg") or c.startswith("axis_") and not c.endswith("_mm") else 2e-3
                np.testing.assert_allclose(b[c], a[c], atol=tol, equal_nan=True, err_msg=f"{name} {c}")
        plain = unmirrored.tables[name]  # the same left limb read as a right one: x and y angles flip sign
        np.testing.assert_allclose(plain["alpha_deg"], -a["alpha_deg"], atol=2e-4)
        np.testing.assert_allclose(plain["beta_deg"], -a["beta_deg"], atol=2e-4)
        np.testing.assert_allclose(plain["gamma_deg"], a["gamma_deg"], atol=2e-4)


def test_screw_motion_about_a_known_line(tmp_path):
    """A rotation about a line through c (in V) with direction n, sliding s along it."""
    n = np.array([0.3, 0.9, -0.2])
    n /= np.linalg.norm(n)
    c = np.array([12.0, -5.0, 30.0])
    theta = np.radians(35.0) * np.sin(np.pi * T / T[-1] / 2)
    slide = 4.0 * np.sin(np.pi * T / T[-1] / 2)
    R = Rotation.from_rotvec(theta[:, None] * n)
    d = c - R.apply(c) + slide[:, None] * n
    session = build(tmp_path, {"ankle": (R, d), "mtp": motion("xyz", [0, 0, 0])[:2]}, frames=F)
    table = run(session).tables["ankle/walk"]
    turned = np.degrees(theta) >= 1.0
    on_line = c - np.dot(c, n) * n  # the axis point nearest O
    np.testing.assert_allclose(table.loc[turned, ["axis_px_mm", "axis_py_mm", "axis_pz_mm"]],
                               np.tile(on_line, (turned.sum(), 1)), atol=0.05)
    np.testing.assert_allclose(table.loc[turned, "axis_shift_mm"], slide[turned], atol=0.01)
    np.testing.assert_allclose(table[["tx_mm", "ty_mm", "tz_mm"]], d, atol=0.01)
    np.testing.assert_allclose(table.loc[turned, ["axis_x", "axis_y", "axis_z"]], np.tile(n, (turned.sum(), 1)),
                               atol=1e-4)


def test_euler_sequence_has_its_own_columns(tmp_path):
    R1, d1, angles = motion("ZXZ", [20, 30, -15])
    session = build(tmp_path, {"ankle": (R1, d1), "mtp": motion("xyz", [0, 0, 0])[:2]}, frames=F)
    with pytest.warns(ak.AnkleKinWarning,
                      match="angle2 is within 5 deg of 0 or 180 in .* frames .*: angle1 and angle3"):
        table = run(session, ankle__decomposition="ZXZ", ankle__names={"1": "first", "3": "third"}).tables["ankle/walk"]
    assert "alpha_deg" not in table and list(table.columns[2:7]) == ["angle1_deg", "angle2_deg", "angle3_deg",
                                                                     "first_deg", "third_deg"]
    later = np.degrees(np.linalg.norm(R1.as_rotvec(), axis=1)) > 1  # away from the lock at 0
    np.testing.assert_allclose(table.loc[later, ["angle1_deg", "angle2_deg", "angle3_deg"]], angles[later], atol=0.002)


def probe_geometry():
    """A probe in its own eq. 1 frame (p at 0, q on +x, r in the x-z plane) and the paper's tip offset."""
    return np.array([[0.0, 0, 0], [60.0, 0, 0], [25.0, 0, -45.0]]), np.array([27.7, 136.1, 7.9])


def pivot_trial(path, cone_deg, noise_mm, frames=600, seed=0):
    rng = np.random.default_rng(seed)
    geometry, tip = probe_geometry()
    pivot = np.array([150.0, -40.0, 900.0])
    tilt_axis = rng.normal(size=(frames, 3))
    tilt_axis[:, 2] = 0  # tilts about horizontal axes, spins about the vertical
    tilt_axis /= np.linalg.norm(tilt_axis, axis=1, keepdims=True)
    tilt = Rotation.from_rotvec(tilt_axis * np.radians(cone_deg) * np.sqrt(rng.random((frames, 1))))
    spin = Rotation.from_euler("z", rng.uniform(-40, 40, (frames, 1)), degrees=True)
    R = tilt * spin * Rotation.from_euler("x", -90, degrees=True)
    t = pivot - R.apply(tip)
    xyz = np.stack([R.apply(p) + t for p in geometry], axis=1) + rng.normal(0, noise_mm, (frames, 3, 3))
    write_c3d(path, ["PR1", "PR2", "PR3"], xyz, 100.0)
    return tip


def test_pivot_command_finds_the_tip(tmp_path, cli):
    tip = pivot_trial(tmp_path / "pivot.c3d", cone_deg=25, noise_mm=0.1)
    rc, out, err = cli("pivot", tmp_path / "pivot.c3d", "--markers", "PR1,PR2,PR3", "--json")
    assert rc == 0 and "Warning" not in err
    found = json.loads(out)
    # 0.1 mm marker noise, levered over 140 mm
    assert np.linalg.norm(np.array(found["tip_mm"]) - tip) < 0.2 and 0.05 < found["rms_mm"] < 1.0
    rc, out, _ = cli("pivot", tmp_path / "pivot.c3d", "--markers", "PR1,PR2,PR3")
    assert rc == 0 and out.startswith("tip: [27.") and "in the eq. 1 frame of PR1, PR2, PR3" in out


def test_pivot_warns_when_the_sweep_is_small(tmp_path, cli):
    pivot_trial(tmp_path / "pivot.c3d", cone_deg=3, noise_mm=0.1)
    rc, _, err = cli("pivot", tmp_path / "pivot.c3d", "--markers", "PR1,PR2,PR3")
    assert rc == 0 and "pivot sweep too small to trust the tip" in err
    rc, _, err = cli("pivot", tmp_path / "pivot.c3d", "--markers", "PR1,PR2")
    assert rc == 1 and "a probe needs 3 or more markers" in err


def test_a_pivot_its_own_checks_do_not_trust_is_an_error_for_tip_from_and_a_warning_for_pivot(specimen, cli):
    """A probe that never moves (sweep 0 deg): `tip_from` gave warnings only and every row `ok` with errors up
    to 20 deg; now one line naming the pivot file, exit 1, nothing written. `pivot` still only warns."""
    pivot_trial(specimen / "pivot.c3d", cone_deg=0, noise_mm=0.1)
    rc, _, err = cli("pivot", specimen / "pivot.c3d", "--markers", "PR1,PR2,PR3")
    trust = (r"pivot (sweep too small to trust the tip|does not pin the tip down \(.*?\)) "
             r"\(the probe tilts ([0-9.]+) deg")
    found = re.search(trust, err)
    assert rc == 0 and "Warning:" in err and found
    assert (found[1] == "sweep too small to trust the tip") == (float(found[2]) < 10)
    path = edit_session(specimen, probe={"body": "probe", "tip_from": "pivot.c3d"})
    rc, out, err = cli("process", path, "--out", specimen / "o")
    errors = [line for line in err.splitlines() if line.startswith("Error:")]
    assert rc == 1 and len(errors) == 1 and "Traceback" not in err, err
    assert re.match(f"Error: {re.escape(str(specimen / 'pivot.c3d'))}: {trust}", errors[0])
    assert "probe.tip_from cannot be used" in errors[0] and not (specimen / "o").exists()
    with pytest.raises(ak.AnkleKinError, match=trust):
        ak.process(path)


def test_a_pivot_swung_in_one_plane_is_refused_for_what_it_is(specimen, cli):
    """A swing of +-30 deg about one axis through the tip: the probe tilts far enough, but every point on that
    axis fits, so the tip's standard error is large. The refusal says so (was: 'pivot sweep too small' beside
    'the probe tilts 28 deg')."""
    probe = ak.model.RigidBody.from_trials("probe", ["PR1", "PR2", "PR3"], [ak.read_trial(specimen / "digitize_P.c3d")])
    tip = np.array([27.7, 136.1, 7.9])
    R = Rotation.from_rotvec(np.radians(np.linspace(-30, 30, 400))[:, None] * [1.0, 0, 0]) * \
        Rotation.from_rotvec([0.3, -0.2, 0.5])
    t = np.array([100.0, 200.0, 300.0]) - R.apply(tip)
    noise = np.random.default_rng(0).normal(0, 0.1, (400, 3, 3))
    write_c3d(specimen / "pivot.c3d", ["PR1", "PR2", "PR3"],
              np.stack([R.apply(p) + t for p in probe.geometry_mm], 1) + noise, 100.0)
    rc, _, err = cli("process", edit_session(specimen, probe={"body": "probe", "tip_from": "pivot.c3d"}), "--out",
                     specimen / "o")
    errors = [line for line in err.splitlines() if line.startswith("Error:")]
    assert rc == 1 and len(errors) == 1, err
    assert errors[0].startswith(f"Error: {specimen / 'pivot.c3d'}: pivot does not pin the tip down (as a swing in one "
                                "plane, or markers noisy for the sweep, leave it) (the probe tilts 2")
    assert "sweep too small" not in errors[0]


def test_session_probe_tip_from_a_pivot_trial(specimen, tmp_path):
    """tip_from: the same tables as the given tip, within what float32 C3D storage allows."""
    probe = ak.model.RigidBody.from_trials("probe", ["PR1", "PR2", "PR3"], [ak.read_trial(specimen / "digitize_P.c3d")])
    rng = np.random.default_rng(1)
    R = Rotation.from_rotvec(rng.normal(0, 0.3, (400, 3)))
    tip = np.array([27.7, 136.1, 7.9])
    t = np.array([100.0, 200.0, 300.0]) - R.apply(tip)
    xyz = np.stack([R.apply(p) + t for p in probe.geometry_mm], axis=1)
    write_c3d(specimen / "pivot.c3d", ["PR1", "PR2", "PR3"], xyz, 100.0)
    given = ak.process(specimen / "session.yaml")
    pivoted = ak.process(edit_session(specimen, probe={"body": "probe", "tip_from": "pivot.c3d"}))
    assert np.linalg.norm(np.array(pivoted.record["probe"]["tip_mm"]) - tip) < 0.01
    np.testing.assert_allclose(pivoted.tables["walk_01"]["alpha_deg"], given.tables["walk_01"]["alpha_deg"],
                               atol=0.005)
    assert any(i["file"] == "pivot.c3d" for i in pivoted.record["inputs"])


def _tip_frame_definition(specimen, tip, seed=3, scale=1.0):
    """The probe's markers in a frame whose origin is the tip (another orientation, as a manufacturer's
    tool file would give them), built with scipy from the measured geometry and the tip in the eq. 1 frame."""
    probe = ak.model.RigidBody.from_trials("probe", ["PR1", "PR2", "PR3"],
                                     [ak.read_trial(specimen / f"digitize_{k}.c3d") for k in "PQR"])
    R_T_E = Rotation.random(random_state=seed)
    p_T = R_T_E.apply(probe.geometry_mm - tip) * scale
    return {m: [float(v) for v in p] for m, p in zip(probe.markers, p_T)}


def test_probe_tip_from_markers_in_the_tip_frame_gives_the_angles_of_the_explicit_tip(specimen):
    """Known answer: the same tip, so the same tables as `tip: [27.7, 136.1, 7.9]`."""
    tip = np.array([27.7, 136.1, 7.9])
    given = ak.process(specimen / "session.yaml")
    markers_T = _tip_frame_definition(specimen, tip)
    defined = ak.process(edit_session(specimen, probe={"body": "probe", "markers_in_tip_frame": markers_T}))
    assert np.linalg.norm(np.asarray(defined.record["probe"]["tip_mm"]) - tip) < 1e-9
    for name in ("walk_01", "walk_02"):
        for col in ("alpha_deg", "beta_deg", "gamma_deg", "theta_deg"):
            np.testing.assert_allclose(defined.tables[name][col], given.tables[name][col], atol=1e-9)
    # and a tip elsewhere moves the angles: the definition is used, not ignored
    with pytest.warns(ak.AnkleKinWarning, match="unsteady"):  # a wrong tip wanders as the probe turns
        other = ak.process(edit_session(specimen, probe={"body": "probe", "markers_in_tip_frame":
                                                         _tip_frame_definition(specimen, tip + [0.0, 0.0, 15.0])}))
    assert np.nanmax(np.abs(other.tables["walk_01"]["beta_deg"] - given.tables["walk_01"]["beta_deg"])) > 0.1


@pytest.mark.parametrize("definition,expected", [
    ({"PR1": [0, 0, 0], "PRX": [1, 0, 0], "PR3": [0, 1, 0]},
     "at key probe.markers_in_tip_frame.PRX: 'PRX' is not a marker of the rigid body 'probe' (PR1, PR2, PR3)"),
    ({"PR1": [0, 0, 0], "PR2": [1, 0, 0]}, "at key probe.markers_in_tip_frame: give 3 or more of the markers"),
    ({"PR1": [0, 0, 0], "PR2": [1, 0], "PR3": [0, 1, 0]},
     "at key probe.markers_in_tip_frame.PR2: expected three numbers"),
])
def test_a_bad_tool_definition_is_one_line(specimen, cli, definition, expected):
    rc, _, err = cli("process", edit_session(specimen, probe={"body": "probe", "markers_in_tip_frame": definition}))
    assert rc == 1 and expected in err and "Traceback" not in err, err


def test_a_tool_definition_that_does_not_match_the_probe_is_an_error(specimen, cli):
    """In metres instead of mm (scaled 1/1000): no rigid motion fits it onto the measured probe."""
    wrong = _tip_frame_definition(specimen, np.array([27.7, 136.1, 7.9]), scale=0.001)
    rc, _, err = cli("process", edit_session(specimen, probe={"body": "probe", "markers_in_tip_frame": wrong}),
                     "--out", specimen / "o")
    errors = [line for line in err.splitlines() if line.startswith("Error:")]
    assert rc == 1 and len(errors) == 1
    assert "probe.markers_in_tip_frame: the tool definition does not match" in errors[0]
    assert not (specimen / "o").exists()


def test_neutral_rules(specimen, tmp_path):
    with pytest.warns(ak.AnkleKinWarning, match="no `neutral` key: each trial is zeroed at its own first valid frame"):
        result = ak.process(ak.load_session(edit_session(specimen, neutral=None)))
    assert any("no `neutral` key" in w for w in result.warnings) and any("no `neutral` key" in w
                                                                          for w in result.record["warnings"])
    path = edit_session(specimen, neutral="first", trials=[{"file": "walk_01.c3d", "nominal_deg": 10}])
    with pytest.raises(ak.AnkleKinError, match=r"at key neutral: a static series .* needs one neutral"):
        ak.load_session(path)


def test_a_late_first_valid_frame_is_said(specimen):
    trial = ak.read_trial(specimen / "walk_01.c3d")
    xyz = trial.xyz.copy()
    xyz[:7, trial.labels.index("FT1")] = np.nan
    write_c3d(specimen / "late.c3d", trial.labels, xyz, trial.rate_hz)
    path = edit_session(specimen, neutral="first", trials=["late.c3d"])
    with pytest.warns(ak.AnkleKinWarning, match=r"late.c3d: the first frame with both bodies fitted is frame 8 "
                                                r"\(the trial starts at frame 1\)"):
        ak.process(path)


@pytest.mark.parametrize("changes,expected", [
    ({"decomposition": "xxz"}, "at key decomposition: 'xxz' is not a rotation sequence"),
    ({"side": "middle"}, "at key side: expected one of right, left, got 'middle'"),
    ({"names": {"w": "flexion"}}, "at key names.w: expected one of x, y, z"),
    ({"names": {"x": "dorsi flexion"}}, "at key names.x: 'dorsi flexion' cannot name a column"),
    ({"joints": {"ankle": {"reference": "shank", "moving": "foot",
                           "virtual_points": {"P": [1, 0, 0], "Q": [-1, 0, 0], "R": [0, 1, 0]}}}},
     "at key reference: give the joint under `joints:`"),
])
def test_joint_config_errors(specimen, changes, expected):
    expected_start = "^" + __import__("re").escape(f"{specimen / 'session.yaml'}: {expected}")
    with pytest.raises(ak.AnkleKinError, match=expected_start):
        ak.load_session(edit_session(specimen, **changes))


def test_commands_handle_joints(tmp_path, cli):
    """process, compare, report, uncertainty and batch on a two-joint specimen."""
    R1, d1, _ = motion("XZY", [-20, 10, 8], [1.0, 0.5, -0.5])
    R2, d2, _ = motion("xyz", [15, -5, 3])
    session = build(tmp_path / "S1", {"ankle": (R1, d1), "mtp": (R2, d2)}, frames=F)
    rc, out, err = cli("process", session, "--out", tmp_path / "a")
    assert rc == 0, err
    assert "ankle/walk: 120/120 frames valid" in out and "mtp/walk: 120/120 frames valid" in out
    assert cli("process", session, "--out", tmp_path / "b", "-q")[0] == 0
    rc, out, _ = cli("compare", tmp_path / "a", tmp_path / "b")
    assert rc == 0 and "ankle/walk: ok" in out and "mtp/walk: ok" in out and "all 3 tables match" in out
    (tmp_path / "b" / "mtp" / "walk.csv").unlink()
    rc, out, _ = cli("compare", tmp_path / "a", tmp_path / "b")
    assert rc == 1 and "mtp/walk: MISSING" in out
    rc, _, err = cli("report", session, "--out", tmp_path / "r", "-q")
    assert rc == 0, err
    assert (tmp_path / "r" / "report" / "ankle" / "walk.png").is_file() and "### mtp/walk" in (
        tmp_path / "r" / "report.md").read_text()
    rc, out, err = cli("uncertainty", session, "--out", tmp_path / "u", "--draws", "20")
    assert rc == 0, err
    table = pd.read_csv(tmp_path / "u" / "uncertainty.csv")
    assert set(table["joint"]) == {"ankle", "mtp"} and len(table) == 2 * 5 and "ankle/walk" in out
    build(tmp_path / "S2", {"ankle": (R1, d1), "mtp": (R2, d2)}, frames=F)
    rc, out, err = cli("batch", tmp_path / "S1", tmp_path / "S2", "--out-root", tmp_path / "batch", "--jobs", "1")
    assert rc == 0, err
    rows = pd.read_csv(tmp_path / "batch" / "batch_summary.csv")
    assert list(rows["trial"]) == ["ankle/walk", "mtp/walk"] * 2
    rc, out, _ = cli("batch", tmp_path / "S1", tmp_path / "S2", "--out-root", tmp_path / "batch", "--skip-existing")
    assert rc == 0 and "0 processed, 2 skipped" in out


@pytest.mark.parametrize("side", ["right", "left"])
def test_anatomical_signs_of_the_jcs_ankle(side):
    """A leg in the lab (X anterior, Y up, Z to the subject's right): P on the lateral malleolus, Q medial, R up
    the tibia. With `jcs` and the side given, dorsiflexion, eversion and internal rotation are positive on both
    legs, as the table of docs/conventions.md says."""
    lateral = 1.0 if side == "right" else -1.0
    shank = np.array([[30.0, 150, 40], [-20, 170, 35], [10, 230, 50], [0, 200, -30]])
    foot = np.array([[60.0, -40, 10], [120, -60, -15], [20, -50, -30]])
    points = {"P": [0, 0, 30 * lateral], "Q": [0, 0, -30 * lateral], "R": [0, 220, 0]}  # V along the lab axes
    moves = {  # lab rotation of the foot about the ankle centre -> the expected (alpha, beta, gamma)
        "dorsiflexion": (Rotation.from_rotvec([0, 0, np.radians(20)]), (20, 0, 0)),  # toes up: about +Z either side
        "inversion": (Rotation.from_rotvec([np.radians(15) * lateral, 0, 0]), (0, 0, -15)),  # sole faces medially
        "internal": (Rotation.from_rotvec([0, np.radians(10) * lateral, 0]), (0, 10, 0)),  # toes turn medially
    }
    labels = ["S1", "S2", "S3", "S4", "F1", "F2", "F3", "LM", "MM", "AT"]
    if side == "left":  # the left leg is the mirror image of the right across the sagittal plane
        shank, foot = shank * [1, 1, -1], foot * [1, 1, -1]
    neutral = np.concatenate([shank, foot, [points["P"], points["Q"], points["R"]]])
    frames = [neutral] + [np.concatenate([shank, R.apply(foot), neutral[7:]]) for R, _ in moves.values()]
    trial = ak.Trial(labels, np.stack(frames) + 1000.0, np.arange(1, 5), 100.0, "leg")
    A = ak.model.RigidBody.from_trials("shank", labels[:4], [trial])
    B = ak.model.RigidBody.from_trials("foot", labels[4:7], [trial])
    vp = {k: ak.model.marker_point(k, ak.Trial(labels, trial.xyz[:1], trial.frames[:1], 100.0, "static"), A, m)
          for k, m in zip("PQR", ("LM", "MM", "AT"))}
    joint = ak.model.Joint.build(A, B, vp, "first", decomposition="jcs", side=side)
    table = joint.angles(trial).table
    for row, (_, expected) in enumerate(moves.values(), start=1):
        got = [table[c][row] for c in ("alpha_deg", "beta_deg", "gamma_deg")]
        np.testing.assert_allclose(got, expected, atol=1e-9, err_msg=f"{side} {list(moves)[row - 1]}")


def test_uncertainty_honours_fit_net_rotation_decomposition_and_side(specimen, cli):
    path = edit_session(specimen, fit="eq1", net_rotation="paper", decomposition="ZXZ", side="left")
    rc, out, err = cli("uncertainty", path, "--draws", "20", "--out", specimen / "u")
    assert rc == 0, err
    table = pd.read_csv(specimen / "u" / "uncertainty.csv")
    assert list(table["angle"][:5]) == ["angle1_deg", "angle2_deg", "angle3_deg", "theta_deg", "axis_deg"]
    assert (table["sd_deg"].dropna() > 0).all()


def test_presets_and_sides_ignore_case_and_names_cannot_shadow_columns(specimen):
    s = ak.load_session(edit_session(specimen, decomposition="JCS", side="Left"))
    assert s.joints["joint"].decomposition == "XZY" and s.joints["joint"].side == "left"
    with pytest.raises(ak.AnkleKinError, match=r"at key names.x: 'theta' would give a column the table already has"):
        ak.load_session(edit_session(specimen, names={"x": "theta"}))


def test_the_missing_neutral_warning_names_the_joints_it_concerns(tmp_path):
    """With `joints:`, where one joint gives its own neutral and the other falls back to `first`, the
    warning names the joint that falls back (it did not say which)."""
    path = build(tmp_path, {j: (Rotation.identity(20), np.zeros((20, 3))) for j in ("ankle", "mtp")}, frames=20)
    session = yaml.safe_load(path.read_text())
    del session["neutral"]
    session["joints"]["ankle"]["neutral"] = {"trial": "static.c3d"}
    path.write_text(yaml.safe_dump(session))
    with pytest.warns(ak.AnkleKinWarning) as record:
        ak.load_session(path)
    messages = [str(w.message) for w in record if "no `neutral` key" in str(w.message)]
    assert len(messages) == 1 and "joint mtp: no `neutral` key" in messages[0] and "ankle" not in messages[0]


def test_top_level_names_that_do_not_fit_a_joints_sequence_say_which_joint(tmp_path):
    """Top-level `names: {x: flexion}` and a joint with an Euler sequence (keys 1, 2, 3): the error names the
    joint and its sequence (it said only 'at key names.x: expected one of 1, 2, 3', under a top-level xyz)."""
    path = build(tmp_path, {j: (Rotation.identity(10), np.zeros((10, 3))) for j in ("ankle", "mtp")}, frames=10)
    session = yaml.safe_load(path.read_text())
    session["names"] = {"x": "flexion"}
    session["joints"]["mtp"]["decomposition"] = "zxz"
    path.write_text(yaml.safe_dump(session))
    with pytest.raises(ak.AnkleKinError) as err:
        ak.load_session(path)
    assert "at key names.x: expected one of 1, 2, 3" in str(err.value)
    assert "joint mtp" in str(err.value) and "zxz" in str(err.value) and "joints.mtp.names" in str(err.value)


def test_a_neutral_frame_without_a_pose_names_the_joint_and_the_body(tmp_path):
    """Two joints, the toe's cluster broken at frame 6, `neutral: {frame: 6}`: the error says joint mtp's
    moving body 'toe' cannot be fitted there (it said only 'a body cannot be fitted')."""
    path = build(tmp_path, {j: (Rotation.identity(12), np.zeros((12, 3))) for j in ("ankle", "mtp")}, frames=12)
    walk = ak.read_trial(tmp_path / "walk.c3d")
    xyz = walk.xyz.copy()
    xyz[5, walk.labels.index("TO2")] += [60.0, 0.0, 0.0]  # frame 6: the toe's markers no longer match its body
    write_c3d(tmp_path / "walk.c3d", walk.labels, xyz, walk.rate_hz)
    session = yaml.safe_load(path.read_text())
    session["neutral"] = {"frame": 6}
    path.write_text(yaml.safe_dump(session))
    with pytest.raises(ak.AnkleKinError) as err:
        ak.process(path)
    assert "joint mtp: at the neutral frame 6 the moving body 'toe' cannot be fitted" in str(err.value)
