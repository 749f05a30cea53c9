"""`ankle-kin uncertainty` (ankle_kin.uncertainty) against a physical Monte Carlo: the markers themselves are
perturbed, the real computation is re-run (the library's joint on the noisy trials), and the spread of what
it reports is measured. Decompositions of the re-run's net rotations are scipy's, named by the axis each
angle turns about (x -> alpha, y -> beta, z -> gamma), not the library's.

The specimen is built so that the three angles have clearly different spreads (the shank's markers lie
along V's y, the foot's along V's x), so a row carrying another angle's numbers cannot pass."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from ankle_kin.config import load_session
from ankle_kin.io.ndi_text import format_ndi_text
from ankle_kin.model.neutral import static_neutral
from ankle_kin.pipeline import process
from ankle_kin.uncertainty import monte_carlo

# In V at neutral (mm). The shank is long along y and thin across (its rotation about y is poorly
# determined), the foot long along x (about x poorly determined): the three angles' spreads differ.
SHANK_V = np.array([[14.0, 90.0, 12.0], [-12.0, 150.0, -10.0], [10.0, 210.0, -14.0], [-13.0, 270.0, 11.0]])
FOOT_V = np.array([[70.0, -44.0, 5.0], [-60.0, -50.0, -4.0], [20.0, -41.0, -6.0], [-25.0, -53.0, 5.0]])
LANDMARKS_V = {"LM": [38.0, 0.0, 0.0], "MM": [-34.0, 0.0, 0.0], "AT": [0.0, 115.0, 0.0]}  # P, Q, R
LABELS = ["S1", "S2", "S3", "S4", "F1", "F2", "F3", "F4"]
R_G_V = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix()
T_G_V = np.array([300.0, -200.0, 900.0])
CARDAN = ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
COLUMN = {"x": "alpha_deg", "y": "beta_deg", "z": "gamma_deg"}  # the angle about V's x, y, z


def markers(R_net_V: np.ndarray) -> np.ndarray:
    """Shank and foot markers in the lab (F, 8, 3): the shank still, the foot turned by R_net_V (F, 3, 3)."""
    F = len(R_net_V)
    shank = np.broadcast_to(SHANK_V @ R_G_V.T + T_G_V, (F, 4, 3))
    foot = np.einsum("ij,fjk,mk->fmi", R_G_V, R_net_V, FOOT_V) + T_G_V
    return np.concatenate([shank, foot], axis=1)


def write_specimen(folder: Path, static_frames: int = 100, trial_frames: int = 30, neutral=None,
                   shank_order=(0, 1, 2, 3), trials=("move.csv",)) -> Path:
    """static.csv (neutral pose and the landmarks LM, MM, AT as markers), move.csv (30 deg-ish of motion),
    session.yaml; noise-free, so the library's rebuilt markers are the recorded ones."""
    folder.mkdir(parents=True, exist_ok=True)
    lm = np.broadcast_to(np.array(list(LANDMARKS_V.values())) @ R_G_V.T + T_G_V, (static_frames, 3, 3))
    static = np.concatenate([markers(np.broadcast_to(np.eye(3), (static_frames, 3, 3))), lm], axis=1)
    (folder / "static.csv").write_text(format_ndi_text(LABELS + list(LANDMARKS_V), static, 100.0))
    s = np.linspace(0.0, 1.0, trial_frames)
    rotvec = np.stack([np.radians(25.0) * np.sin(3 * s), np.radians(15.0) * s, np.radians(-20.0) * s ** 2], -1)
    (folder / "move.csv").write_text(format_ndi_text(LABELS, markers(Rotation.from_rotvec(rotvec).as_matrix()), 100.0))
    session = {"specimen": "MC", "units": "mm", "rate_hz": 100.0,
               "rigid_bodies": {"shank": [LABELS[i] for i in shank_order], "foot": LABELS[4:]},
               "reference": "shank", "moving": "foot",
               "virtual_points": {k: {"trial": "static.csv", "marker": m} for k, m in zip("PQR", LANDMARKS_V)},
               "neutral": neutral or {"trial": "static.csv"}, "trials": list(trials), "output": "out"}
    (folder / "session.yaml").write_text(yaml.safe_dump(session, sort_keys=False))
    return folder / "session.yaml"


def run(path: Path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return process(load_session(path))


def with_joint(result, **changes):
    """The result with its joint's attributes changed (decomposition, side, ...)."""
    joint = dataclasses.replace(result.specimen.joints["joint"], **changes)
    return dataclasses.replace(result, specimen=dataclasses.replace(result.specimen, joints={"joint": joint}))


def xyz_matrix(table) -> np.ndarray:
    """R_net_V (F, 3, 3) from a table's eq. 12 angles: R = Rz(gamma) Ry(beta) Rx(alpha) (scipy)."""
    return Rotation.from_euler("xyz", np.stack([table["alpha_deg"], table["beta_deg"], table["gamma_deg"]], -1),
                               degrees=True).as_matrix()


def physical(result, side: str = "right", draws: int = 300, noise_mm: float = 0.1, seed: int = 1, trial: int = 0):
    """The noise-free and the noisy draws' net rotations (F, 3, 3), (D, F, 3, 3), and their mean poses (3, 3),
    (D, 3, 3), as the library reports them (eq. 12 columns of the table and the summary): every marker of the
    trial and of the static trial gets noise (the same when the trial is the static one), the static neutral
    is recomputed from all its frames."""
    rng = np.random.default_rng(seed)
    joint = dataclasses.replace(result.specimen.joints["joint"], side=side, decomposition="xyz")
    recording = result.inputs.get(result.session.trials[trial].path)
    static = result.inputs.get(Path(joint.neutral.trial))

    def once(trial_xyz, static_xyz):
        neutral = static_neutral(dataclasses.replace(static, xyz=static_xyz), joint.reference, joint.moving,
                                 joint.fit, joint.max_residual_mm)
        j = dataclasses.replace(joint, neutral=neutral)
        res = j.angles(dataclasses.replace(recording, xyz=trial_xyz))
        row = j.summary_row(res)
        mean = Rotation.from_euler("xyz", [row["alpha_deg"], row["beta_deg"], row["gamma_deg"]], degrees=True)
        return xyz_matrix(res.table), mean.as_matrix()

    def draw():
        trial_xyz = recording.xyz + rng.normal(0.0, noise_mm, recording.xyz.shape)
        same = recording.source == static.source  # the static trial itself: the same recording, the same noise
        return once(trial_xyz, trial_xyz if same else static.xyz + rng.normal(0.0, noise_mm, static.xyz.shape))

    ideal, ideal_mean = once(recording.xyz, static.xyz)
    got = [draw() for _ in range(draws)]
    return ideal, np.stack([g[0] for g in got]), ideal_mean, np.stack([g[1] for g in got])


def named_errors(ideal: np.ndarray, got: np.ndarray, seq: str) -> dict[str, np.ndarray]:
    """Per named column, the errors (deg) of ``got`` (..., 3, 3) against ``ideal`` in sequence ``seq``
    (scipy's decomposition, each angle named by its axis)."""
    a0 = Rotation.from_matrix(ideal.reshape(-1, 3, 3)).as_euler(seq, degrees=True).reshape(ideal.shape[:-2] + (3,))
    a = Rotation.from_matrix(got.reshape(-1, 3, 3)).as_euler(seq, degrees=True).reshape(got.shape[:-2] + (3,))
    err = (a - a0 + 180.0) % 360.0 - 180.0
    return {COLUMN[axis.lower()]: err[..., k] for k, axis in enumerate(seq)}


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return run(write_specimen(tmp_path_factory.mktemp("mc")))


@pytest.fixture(scope="module")
def truth(base):
    """The physical Monte Carlo of `base`, both sides (300 draws)."""
    return {side: physical(base, side, draws=300) for side in ("right", "left")}


@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("seq", CARDAN + ["jcs"])
def test_each_row_is_the_angle_it_names(base, truth, seq, side):
    """The SD of each named row matches the physical spread of that angle (0.1 mm marker noise; 300 draws of
    each: the two SD estimates each carry ~3 % Monte Carlo error), for every Cardan order and both sides.
    The three angles' true spreads differ by a factor of 1.5 to 3 here."""
    ideal, got, ideal_mean, got_mean = truth[side]
    errors = named_errors(ideal, got, "XZY" if seq == "jcs" else seq)
    mean_errors = named_errors(ideal_mean, got_mean, "XZY" if seq == "jcs" else seq)
    table = monte_carlo(with_joint(base, decomposition="XZY" if seq == "jcs" else seq, side=side), noise_mm=0.1,
                        tip_error_mm=0.0, draws=300, seed=2).to_pandas().set_index("angle")
    spread = {c: float(np.std(e)) for c, e in errors.items()}
    assert max(spread.values()) > 1.4 * min(spread.values())  # the check can tell the angles apart
    for column, sd in spread.items():
        assert table.loc[column, "sd_deg"] == pytest.approx(sd, rel=0.12), (column, spread)
        mean_sd = float(np.std(mean_errors[column]))
        assert table.loc[column, "mean_pose_sd_deg"] == pytest.approx(mean_sd, rel=0.15), column


def theta_error(ideal: np.ndarray, got: np.ndarray) -> np.ndarray:
    """The error (deg) of the net rotation angle theta of ``got`` (..., 3, 3)."""
    def angle(R):
        return np.degrees(Rotation.from_matrix(R.reshape(-1, 3, 3)).magnitude()).reshape(R.shape[:-2])

    return angle(got) - angle(ideal)


@pytest.mark.parametrize("static_frames", [1000, 100])
def test_mean_pose_sd_models_a_neutral_averaged_over_all_its_frames(tmp_path, static_frames):
    """The neutral averages all frames of the static trial, the mean pose all 400 frames of the trial, while
    the Monte Carlo puts noise on at most 200 sampled frames of each: the mean-pose SD still matches the
    physical spread of the summary's mean pose (1000 and 100 static frames; 300 draws of each)."""
    result = run(write_specimen(tmp_path, static_frames=static_frames, trial_frames=400))
    _, _, ideal_mean, got_mean = physical(result)
    table = monte_carlo(result, noise_mm=0.1, tip_error_mm=0.0, draws=300, seed=3).to_pandas().set_index("angle")
    assert (table["frames_used"] == 200).all()
    expected = {**{c: float(np.std(e)) for c, e in named_errors(ideal_mean, got_mean, "xyz").items()},
                "theta_deg": float(np.std(theta_error(ideal_mean, got_mean)))}
    for column, sd in expected.items():
        assert table.loc[column, "mean_pose_sd_deg"] == pytest.approx(sd, rel=0.15), (column, expected)


def test_the_neutral_trial_listed_as_a_trial_has_no_mean_pose_error(tmp_path):
    """Its mean pose is the neutral itself (the same frames, the same noise): 0 in every physical draw, so
    its mean-pose SD is 0; its frames still scatter about their mean."""
    result = run(write_specimen(tmp_path, static_frames=300, trials=("move.csv", "static.csv")))
    ideal, got, ideal_mean, got_mean = physical(result, draws=5, trial=1)
    assert np.abs(theta_error(np.eye(3), got_mean)).max() < 1e-9  # the physical fact
    assert np.std(named_errors(ideal, got, "xyz")["alpha_deg"]) > 0.01
    table = monte_carlo(result, noise_mm=0.1, tip_error_mm=0.0, draws=50).to_pandas().set_index(["trial", "angle"])
    angles = ["alpha_deg", "beta_deg", "gamma_deg", "theta_deg"]
    assert (table.loc[[("static", a) for a in angles], "mean_pose_sd_deg"] == 0).all()
    assert (table.loc[[("static", a) for a in angles], "sd_deg"] > 0.01).all()
    assert (table.loc[[("move", a) for a in angles], "mean_pose_sd_deg"] > 0.01).all()


SENS = [f"sens_{p}_{a}_deg_per_mm" for p in "PQR" for a in "xyz"] + [f"sens_{p}_deg_per_mm" for p in "PQR"]


def test_sensitivities_do_not_depend_on_how_the_shank_markers_are_listed(tmp_path):
    """A's eq. 1 axes follow the first three shank markers; the sensitivities are along V's axes, so listing
    the markers in another order leaves them unchanged (the angles themselves are unchanged too)."""
    tables = []
    for k, order in enumerate([(0, 1, 2, 3), (2, 0, 3, 1)]):
        result = run(write_specimen(tmp_path / str(k), shank_order=order))
        tables.append(monte_carlo(with_joint(result, decomposition="XZY"), noise_mm=0.1, tip_error_mm=1.0,
                                  draws=10).to_pandas().set_index("angle"))
    angles = ["alpha_deg", "beta_deg", "gamma_deg", "theta_deg"]
    assert (tables[0].loc[angles, SENS].to_numpy() > 0).any()
    np.testing.assert_allclose(tables[1].loc[angles, SENS].to_numpy(), tables[0].loc[angles, SENS].to_numpy(),
                               rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("seq, side", [("xyz", "right"), ("XZY", "left")])
def test_sensitivity_is_a_1_mm_move_along_V_axes(base, seq, side):
    """Each sens_<point>_<axis> is the largest change over the frames of the library's own angles when that
    point moves 1 mm along V's axis, V computed here from P, Q, R: x from Q to P (medial -> lateral), y from
    the foot of the perpendicular towards R, z = x cross y; the joint is rebuilt with the moved point."""
    from ankle_kin.model.joint import Joint
    from ankle_kin.model.points import fixed_point

    result = with_joint(base, decomposition=seq, side=side)
    joint = result.specimen.joints["joint"]
    trial = result.inputs.get(result.session.trials[0].path)
    P, Q, R = (np.asarray(joint.points[k].xyz_A_mm, float) for k in "PQR")
    x = (P - Q) / np.linalg.norm(P - Q)
    O = Q + np.dot(R - Q, x) * x
    y = (R - O) / np.linalg.norm(R - O)
    V = {"x": x, "y": y, "z": np.cross(x, y)}
    table = monte_carlo(result, noise_mm=0.1, tip_error_mm=1.0, draws=5).to_pandas().set_index("angle")
    before = joint.angles(trial).table
    angles = ["alpha_deg", "beta_deg", "gamma_deg", "theta_deg"]
    for point in "PQR":
        for axis, direction in V.items():
            points = {k: fixed_point(v + (direction if k == point else 0.0)) for k, v in zip("PQR", (P, Q, R))}
            moved = Joint.build(joint.reference, joint.moving, points, joint.neutral, decomposition=seq, side=side,
                                fit=joint.fit, max_residual_mm=joint.max_residual_mm).angles(trial).table
            assert moved is not None
            change = [np.nanmax(np.abs(moved[c] - before[c])) for c in angles]
            got = table.loc[angles, f"sens_{point}_{axis}_deg_per_mm"].to_numpy()
            np.testing.assert_allclose(got, change, rtol=1e-6, atol=1e-9, err_msg=f"{point} along V's {axis}")
    assert (table.loc[angles[:3], "sens_P_z_deg_per_mm"] > 0.01).any()  # a move that matters


def test_the_neutral_trial_listed_under_another_spelling_of_its_path_has_no_mean_pose_error(tmp_path, monkeypatch):
    """The session read through a relative path, the neutral trial listed again by its absolute path: the
    same file, so its mean-pose SD is 0 (a string comparison of the two paths gave it ~0.07 deg)."""
    path = write_specimen(tmp_path / "spec", static_frames=50)
    session = yaml.safe_load(path.read_text())
    session["trials"] = ["move.csv", str((tmp_path / "spec" / "static.csv").resolve())]
    path.write_text(yaml.safe_dump(session))
    monkeypatch.chdir(tmp_path)
    result = run(Path("spec") / "session.yaml")
    table = monte_carlo(result, noise_mm=0.1, tip_error_mm=0.0, draws=20).to_pandas().set_index(["trial", "angle"])
    angles = ["alpha_deg", "beta_deg", "gamma_deg", "theta_deg"]
    assert (table.loc[[("static", a) for a in angles], "mean_pose_sd_deg"] == 0).all()
    assert (table.loc[[("move", a) for a in angles], "mean_pose_sd_deg"] > 0.01).all()


def test_the_frames_sampled_are_those_the_tables_trust_under_the_sessions_jump_limit(tmp_path):
    """A session's own max_jump_deg decides which frames are trusted in the tables and so in the Monte Carlo
    (was: the Monte Carlo used the default limit, and sampled frames the tables leave empty)."""
    path = write_specimen(tmp_path / "S")
    session = yaml.safe_load(path.read_text())
    session["max_jump_deg"] = 1e-6  # every interior frame of the smooth motion is a "jump" at this limit
    path.write_text(yaml.safe_dump(session, sort_keys=False))
    result = run(path)
    table = result.tables["move"]
    trusted = int((table["status"] == "ok").sum())
    assert 0 < trusted < len(table)  # the limit did bite
    rows = monte_carlo(result, draws=20).to_pandas()
    assert set(rows.loc[rows["trial"] == "move", "frames_used"]) == {trusted}
