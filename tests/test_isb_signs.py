"""ISB's ankle signs (Wu et al. 2002) through `names` with a sign, on a right and a left leg, in every output.

The motion is built with scipy from its anatomical meaning, not from V or ankle_kin's sequences: in a lab
whose X is anterior, Y superior and Z to the subject's right, dorsiflexion turns the toe (anterior) toward
superior, inversion tilts the dorsum (superior) toward lateral (the sole faces medially) and internal
rotation turns the toe toward medial; each positive. The joint coordinate system composes them as
R = R(e1, dorsiflexion) R(e2, inversion) R(e3, internal rotation): about the tibia's medial-lateral axis,
the floating axis, then the foot's long axis (intrinsic).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.spatial.transform import Rotation

import ankle_kin as ak
from ankle_kin.io.c3d import write_c3d

F = 60
RATE = 100.0
TRUTH = {"dorsiflexion": 25.0, "inversion": 15.0, "internal_rotation": 10.0}  # deg at the last frame
# the documented ankle example (docs/conventions.md)
ISB_NAMES = {"x": "dorsiflexion", "y": "internal_rotation", "z": "-inversion"}
ANT, SUP, RIGHT = np.eye(3)
# markers in the right leg's anatomical frame, mm (joint centre at the origin); a left leg is their mirror
SHANK = np.array([[30.0, 160.0, 40.0], [-25.0, 185.0, 45.0], [12.0, 240.0, 30.0], [0.0, 210.0, -20.0]])
FOOT = np.array([[60.0, -40.0, 10.0], [120.0, -50.0, -20.0], [30.0, -60.0, 40.0]])
LANDMARKS = {"LM": [0.0, 0.0, 35.0], "MM": [0.0, 0.0, -35.0], "TA": [0.0, 300.0, 0.0]}  # P, Q, R (right leg)
LAB = Rotation.from_euler("xyz", [20.0, -35.0, 50.0], degrees=True)  # the lab is not aligned with the leg


def isb_motion(side: str) -> tuple[Rotation, np.ndarray]:
    """The foot's rotation in the tibia per frame, and the angles (F, 3: dorsiflexion, inversion, internal
    rotation), ramping from 0 to TRUTH."""
    lateral = RIGHT if side == "right" else -RIGHT
    e_df, e_inv, e_ir = np.cross(ANT, SUP), np.cross(SUP, lateral), np.cross(ANT, -lateral)
    ramp = np.sin(np.linspace(0.0, np.pi / 2, F))[:, None]
    angles = ramp * [TRUTH["dorsiflexion"], TRUTH["inversion"], TRUTH["internal_rotation"]]
    R = [Rotation.from_rotvec(np.radians(a)[:, None] * e) for a, e in zip(angles.T, (e_df, e_inv, e_ir))]
    return R[0] * R[1] * R[2], angles


def write_leg(folder, side: str, names=ISB_NAMES, trials=("walk.c3d",), **keys):
    """static.c3d (neutral, with the landmarks), walk.c3d (the ISB motion) and a session on one leg."""
    folder.mkdir(parents=True, exist_ok=True)
    mirror = np.array([1.0, 1.0, 1.0 if side == "right" else -1.0])
    shank, foot = SHANK * mirror, FOOT * mirror
    marks = np.array(list(LANDMARKS.values())) * mirror
    R_foot, angles = isb_motion(side)
    origin = np.array([400.0, 300.0, 900.0])

    def lab(p):  # (..., 3) in the tibia frame -> the lab
        return LAB.apply(p.reshape(-1, 3)).reshape(p.shape) + origin

    labels = [f"SH{i}" for i in range(1, 5)] + [f"FT{i}" for i in range(1, 4)]
    static = lab(np.concatenate([shank, foot, marks])[None].repeat(5, axis=0))
    write_c3d(folder / "static.c3d", labels + list(LANDMARKS), static, RATE)
    moved = np.stack([R_foot[i].apply(foot) for i in range(F)])
    walk = lab(np.concatenate([np.repeat(shank[None], F, axis=0), moved], axis=1))
    write_c3d(folder / "walk.c3d", labels, walk, RATE)
    session = {
        "specimen": f"ISB_{side}",
        "rigid_bodies": {"shank": labels[:4], "foot": labels[4:]},
        "reference": "shank", "moving": "foot",
        "virtual_points": {p: {"trial": "static.c3d", "marker": m} for p, m in zip("PQR", LANDMARKS)},
        "neutral": {"trial": "static.c3d"}, "decomposition": "jcs", "side": side, "names": names,
        "trials": list(trials), "output": "out", **keys,
    }
    (folder / "session.yaml").write_text(yaml.safe_dump(session, sort_keys=False))
    return folder / "session.yaml", angles


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_readme_jcs_example_gives_isb_signs_on_either_leg(tmp_path, side):
    path, angles = write_leg(tmp_path, side)
    table = ak.process(path).tables["walk"]
    assert (table["status"] == "ok").all()
    for k, name in enumerate(["dorsiflexion", "inversion", "internal_rotation"]):
        np.testing.assert_allclose(table[f"{name}_deg"], angles[:, k], atol=1e-3, err_msg=name)
    np.testing.assert_allclose(table["inversion_deg"], -table["gamma_deg"], atol=0)  # the sign rule
    assert list(table.columns[2:9]) == ["alpha_deg", "beta_deg", "gamma_deg", "dorsiflexion_deg",
                                        "internal_rotation_deg", "inversion_deg", "theta_deg"]


def test_v_is_what_the_readme_says_anatomically(tmp_path):
    """x medial -> lateral (toward P), y toward R, z = x cross y: posterior on a right leg; O the foot of the
    perpendicular from R onto PQ."""
    path, _ = write_leg(tmp_path, "right")
    joint = ak.process(path).specimen.joints["joint"]
    pose = joint.reference.pose(ak.read_trial(tmp_path / "static.c3d"))
    R_anat_A = LAB.as_matrix().T @ pose.R[0]
    R_anat_V = R_anat_A @ joint.R_A_V  # V's axes in the anatomical frame (X anterior, Y superior, Z right)
    np.testing.assert_allclose(R_anat_V, np.stack([RIGHT, SUP, -ANT], axis=-1), atol=1e-6)
    O_anat = LAB.inv().apply(pose.R[0] @ joint.O_A + pose.t[0] - [400.0, 300.0, 900.0])
    np.testing.assert_allclose(O_anat, [0.0, 0.0, 0.0], atol=1e-3)  # here also the malleolar midpoint


def read_storage(path):
    lines = path.read_text().splitlines()
    end = lines.index("endheader")
    return lines[end + 1].split("\t"), np.array([[float(v) for v in line.split("\t")] for line in lines[end + 2:]])


@pytest.mark.parametrize("side", ["right", "left"])
def test_every_output_honours_the_sign_of_a_name(tmp_path, cli, side):
    """CSV, Parquet, .mot/.sto, the C3D angle point, the summary, the report's labels, the uncertainty rows and
    the library's angles_from_poses all carry inversion positive."""
    import ezc3d

    from ankle_kin.report import angle_labels
    from ankle_kin.uncertainty import monte_carlo

    path, angles = write_leg(tmp_path, side)
    inversion = angles[:, 1]
    for fmt in ("csv", "parquet", "mot", "sto", "c3d"):
        rc, _, err = cli("process", path, "--out", tmp_path / fmt, "--format", fmt, "-q")
        assert rc == 0, err
    np.testing.assert_allclose(pd.read_csv(tmp_path / "csv" / "walk.csv")["inversion_deg"], inversion, atol=1e-3)
    np.testing.assert_allclose(pd.read_parquet(tmp_path / "parquet" / "walk.parquet")["inversion_deg"], inversion,
                               atol=1e-3)
    for fmt in ("mot", "sto"):
        labels, rows = read_storage(tmp_path / fmt / f"walk.{fmt}")
        assert labels == ["time", "dorsiflexion", "internal_rotation", "inversion", "theta"]
        np.testing.assert_allclose(rows[:, 3], inversion, atol=1e-3)
    c = ezc3d.c3d(str(tmp_path / "c3d" / "walk.c3d"))
    point = c["parameters"]["POINT"]["LABELS"]["value"].index("joint_angles")
    np.testing.assert_allclose(c["data"]["points"][:3, point].T, angles[:, [0, 2, 1]], atol=1e-3)  # X, Y, Z as named

    result = ak.process(path)
    summary = result.summary.iloc[0]
    assert summary["inversion_deg"] == pytest.approx(-summary["gamma_deg"], abs=0) and summary["inversion_deg"] > 5
    assert summary["inversion_sd_deg"] == summary["gamma_sd_deg"]
    joint = result.specimen.joints["joint"]
    assert angle_labels(joint)[:3] == [("dorsiflexion_deg", "dorsiflexion"),
                                       ("internal_rotation_deg", "internal rotation"), ("inversion_deg", "inversion")]

    unc = monte_carlo(result, draws=20, max_frames=20).to_pandas().set_index("angle")
    gamma, inv = unc.loc["gamma_deg"], unc.loc["inversion_deg"]
    assert inv["sd_deg"] == gamma["sd_deg"] and inv["sens_P_deg_per_mm"] == gamma["sens_P_deg_per_mm"]
    assert (inv["lo95_deg"], inv["hi95_deg"]) == (-gamma["hi95_deg"], -gamma["lo95_deg"])
    assert list(unc.index) == ["alpha_deg", "beta_deg", "gamma_deg", "dorsiflexion_deg", "internal_rotation_deg",
                               "inversion_deg", "theta_deg", "axis_deg"]

    A, B = joint.poses(ak.read_trial(tmp_path / "walk.c3d"))
    cols = ak.angles_from_poses(A.R, B.R, joint.R_A_V, joint.neutral.R_A_B, "jcs", side=side, names=ISB_NAMES)
    np.testing.assert_allclose(cols["inversion_deg"], inversion, atol=1e-3)


@pytest.mark.parametrize("names,message", [
    ({"z": "-"}, "at key names.z: '-' cannot name a column"),
    ({"z": "--inversion"}, "at key names.z: '--inversion' cannot name a column"),
    ({"z": "-gamma"}, "at key names.z: '-gamma' would give a column the table already has (gamma_deg)"),
    ({"y": "inversion", "z": "-inversion"}, "at key names: two angles share a name"),
])
def test_signed_names_that_cannot_be_columns_are_refused(tmp_path, names, message):
    path, _ = write_leg(tmp_path, "right", names=names)
    with pytest.raises(ak.AnkleKinError, match=message.replace("(", r"\(").replace(")", r"\)")):
        ak.load_session(path)


def test_a_joint_built_by_hand_checks_its_names_as_a_session_does():
    A = ak.model.RigidBody.from_points("A", ["a1", "a2", "a3"], SHANK[:3])
    B = ak.model.RigidBody.from_points("B", ["b1", "b2", "b3"], FOOT)
    points = {k: ak.model.fixed_point(v) for k, v in zip("PQR", LANDMARKS.values())}
    joint = ak.model.Joint.build(A, B, points, ak.model.Neutral(np.eye(3)), decomposition="jcs", names=ISB_NAMES)
    assert joint.columns[2:9] == ["alpha_deg", "beta_deg", "gamma_deg", "dorsiflexion_deg", "internal_rotation_deg",
                                  "inversion_deg", "theta_deg"]
    with pytest.raises(ak.AnkleKinError, match=r"specimen: names.z: '-' cannot name a column"):
        ak.model.Joint.build(A, B, points, ak.model.Neutral(np.eye(3)), names={"z": "-"})
    with pytest.raises(ak.AnkleKinError, match=r"names.x: expected one of 1, 2, 3"):
        ak.model.Joint.build(A, B, points, ak.model.Neutral(np.eye(3)), decomposition="ZXZ", names={"x": "flexion"})
    with pytest.raises(ValueError, match=r"`names`\['z'\]: '-2' cannot name a column"):
        ak.angles_from_poses(np.eye(3)[None], np.eye(3)[None], np.eye(3), np.eye(3), names={"z": "-2"})
    with pytest.raises(ValueError, match="Expected `side` to be 'right' or 'left', got 'up'"):
        ak.angles_from_poses(np.eye(3)[None], np.eye(3)[None], np.eye(3), np.eye(3), side="up")


def test_euler_names_keyed_by_integers_are_used_not_dropped():
    """`names={1: ..., 3: ...}` (what Python and YAML write for keys 1, 2, 3) names the same columns as
    `{"1": ..., "3": ...}`, sign included, in `angles_from_poses` and a Joint built by hand (were accepted and
    silently dropped)."""
    R_net = Rotation.from_euler("zxz", np.linspace(0.1, 1.0, 6)[:, None] * [20.0, 30.0, 10.0], degrees=True)
    R_G_A = Rotation.random(6, random_state=1).as_matrix()
    R_A_V, R_A_B0 = Rotation.random(2, random_state=2).as_matrix()
    R_G_B = R_G_A @ R_A_V @ R_net.as_matrix() @ R_A_V.T @ R_A_B0
    expected = R_net.as_euler("zxz", degrees=True)  # scipy: first, second, third rotation
    cols = ak.angles_from_poses(R_G_A, R_G_B, R_A_V, R_A_B0, "zxz", names={1: "-flex", 3: "twist"})
    assert list(cols)[3:5] == ["flex_deg", "twist_deg"]
    np.testing.assert_allclose(cols["flex_deg"], -expected[:, 0], atol=1e-9)
    np.testing.assert_allclose(cols["twist_deg"], expected[:, 2], atol=1e-9)
    A = ak.model.RigidBody.from_points("A", ["a1", "a2", "a3"], SHANK[:3])
    B = ak.model.RigidBody.from_points("B", ["b1", "b2", "b3"], FOOT)
    points = {k: ak.model.fixed_point(v) for k, v in zip("PQR", LANDMARKS.values())}
    joint = ak.model.Joint.build(A, B, points, ak.model.Neutral(np.eye(3)), decomposition="ZXZ", names={2: "-tilt"})
    assert "tilt_deg" in joint.columns and joint.named == {"angle2_deg": ("tilt_deg", -1.0)}


@pytest.mark.parametrize("names,message", [
    ({"x": "time"}, "at key names.x: 'time' would give a column the outputs already have (time, the .mot/.sto "
                    "time column)"),
    ({"y": "axis"}, "at key names.y: 'axis' would give a column the outputs already have (axis_deg, "
                    "uncertainty's helical axis row)"),
    ({"z": "-theta_sd"}, "at key names.z: '-theta_sd' would give a column the outputs already have "
                         "(theta_sd_deg, the summary's SD columns end in _sd_deg)"),
    ({"x": "flexion", "y": "flexion_sd"}, "at key names.y: 'flexion_sd' would give a column the outputs already "
                                          "have"),
])
def test_names_that_collide_with_another_outputs_columns_are_refused(tmp_path, names, message):
    """A name is a column of every output: `time` replaced the .mot/.sto time column by the angle, `theta_sd`
    was overwritten in summary.csv by theta's SD, `axis` gave uncertainty.csv two `axis_deg` rows."""
    path, _ = write_leg(tmp_path, "right", names=names)
    with pytest.raises(ak.AnkleKinError, match=message.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        ak.load_session(path)
    with pytest.raises(ValueError, match="would give a column the outputs already have"):
        ak.angles_from_poses(np.eye(3)[None], np.eye(3)[None], np.eye(3), np.eye(3), "jcs", names=names)
