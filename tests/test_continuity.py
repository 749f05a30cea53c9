"""The temporal continuity check (issue 17.8): a frame whose body pose jumps away from both neighbouring
frames is not `ok`, whatever its geometry says; real motion, however fast, is never taken for a jump; the
streamed route judges a chunk's first and last frames as the whole trial does."""

import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

import ankle_kin as ak
from ankle_kin.config import KEYS
from ankle_kin.engine import run_trial
from ankle_kin.geometry.rotations import rotation_jump
from ankle_kin.io import read_trial
from ankle_kin.io.c3d import write_c3d
from ankle_kin.model.body import RigidBody
from ankle_kin.model.defaults import DEFAULTS
from ankle_kin.table import Table

from conftest import edit_session, shared

JUMP = "moving: pose jumps away from both neighbouring frames (by more than 30 deg"
SPIKE_ROW = 320  # FT3's x + 85 mm here: residual 4.4 mm, theta 95.1 deg where the truth is 13.9 (without the check)


def jump_by_scipy(R: np.ndarray) -> np.ndarray:
    """The rule written out with scipy: min(angle to the frame before, to the frame after, to their slerp
    midpoint), degrees; NaN at both ends; for two neighbouring frames x, y whose angle is at most half their
    pair's jump (min of each one's angle to the frames outside the pair and to the slerp 1/3 and 2/3 between
    those), the larger of that and the pair's jump."""
    r = Rotation.from_matrix(R)
    out = np.full(len(R), np.nan)

    def deg(p, q):
        return np.degrees((p.inv() * q).magnitude())

    for f in range(1, len(R) - 1):
        mid = Slerp([0.0, 1.0], r[[f - 1, f + 1]])([0.5])[0]
        out[f] = min(deg(r[f - 1], r[f]), deg(r[f], r[f + 1]), deg(mid, r[f]))
    pairs = np.full(len(R), np.nan)
    for f in range(1, len(R) - 2):
        between = Slerp([0.0, 3.0], r[[f - 1, f + 2]])([1.0, 2.0])
        jump = min(deg(r[f - 1], r[f]), deg(r[f], r[f + 2]), deg(between[0], r[f]),
                   deg(r[f - 1], r[f + 1]), deg(r[f + 1], r[f + 2]), deg(between[1], r[f + 1]))
        if deg(r[f], r[f + 1]) <= jump / 2:
            pairs[f], pairs[f + 1] = np.fmax(pairs[f], jump), np.fmax(pairs[f + 1], jump)
    return np.fmax(out, pairs)


@given(st.integers(0, 10_000), st.floats(0.0, 2.5))
def test_rotation_jump_is_the_rule_written_out_with_scipy(seed, scale):
    rng = np.random.default_rng(seed)
    steps = np.cumsum(rng.normal(scale=scale, size=(12, 3)), axis=0)
    R = (Rotation.from_rotvec(rng.normal(size=3)) * Rotation.from_rotvec(steps)).as_matrix()
    ours = np.degrees(rotation_jump(R))
    truth = jump_by_scipy(R)
    assert np.isnan(ours[[0, -1]]).all()
    assert np.allclose(ours[1:-1], truth[1:-1], atol=1e-6)


def test_steady_motion_however_fast_is_no_jump_and_a_one_frame_glitch_is():
    """80 deg/frame about a fixed axis is no jump (the midpoint is the frame itself); turning away and back is.
    (Beyond 90 deg/frame the short way between the neighbours is not the way the body went.)"""
    w = np.radians(80.0) * np.arange(9)
    R = Rotation.from_rotvec(w[:, None] * np.array([0.0, 0.6, 0.8])).as_matrix()
    assert np.nanmax(np.degrees(rotation_jump(R))) < 1e-6
    w = np.radians(20.0) * np.arange(9)  # 1000 deg/s at 50 Hz; the spike's neighbours move less than the limit
    R = Rotation.from_rotvec(w[:, None] * np.array([0.0, 0.6, 0.8])).as_matrix()
    R[4] = Rotation.from_rotvec([0.0, 0.0, 1.0]).as_matrix() @ R[4]  # 57 deg from the midpoint
    jump = np.degrees(rotation_jump(R))
    assert list(np.flatnonzero(jump > 30)) == [4]
    frames = np.array([0, 1, 2, 3, 4, 6, 7, 8, 9])  # a missing frame number: unequal steps are not judged
    assert np.isnan(rotation_jump(R, frames)[[4, 5]]).all()


def _spiked(specimen, rows=(SPIKE_ROW,), marker="FT3", coord=0, mm=85.0):
    trial = read_trial(specimen / "walk_01.c3d")
    xyz = trial.xyz.copy()
    xyz[list(rows), trial.labels.index(marker), coord] += mm
    write_c3d(specimen / "walk_01.c3d", trial.labels, xyz, trial.rate_hz)


def _walk(specimen, **changes):
    path = edit_session(specimen, **changes) if changes else specimen / "session.yaml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ak.AnkleKinWarning)
        table = ak.process(path).tables["walk_01"]
    return table.assign(status=table["status"].astype(str))


def test_one_coordinate_of_one_foot_marker_jumping_85_mm_is_not_ok(specimen):
    """The issue's case: distances change by < 9 mm and the residual stays 4.4 mm, so the geometry alone kept
    the row `ok` with theta 95.1 deg (truth 13.9). Every other row is unchanged and still equals the truth."""
    before = _walk(specimen)
    truth = pd.read_csv(specimen / "truth" / "walk_01.csv")
    _spiked(specimen)
    after = _walk(specimen)
    row = after.iloc[SPIKE_ROW]
    assert row["status"].startswith(JUMP) and np.isnan(row["theta_deg"])
    assert row["moving_rms_mm"] < 10  # the geometry check cannot see it
    others = after.drop(index=SPIKE_ROW)
    pd.testing.assert_frame_equal(others, before.drop(index=SPIKE_ROW))
    ok = others["status"] == "ok"
    assert np.allclose(others.loc[ok, "theta_deg"], truth.loc[ok[ok].index, "theta_deg"], atol=1e-3)
    # the key: a limit above the jump puts the row back to `ok` with the wrong theta (what the code did before)
    loose = _walk(specimen, max_jump_deg=180.0)
    assert loose["status"].iloc[SPIKE_ROW] == "ok"
    assert abs(loose["theta_deg"].iloc[SPIKE_ROW] - truth["theta_deg"].iloc[SPIKE_ROW]) > 60


def test_two_foot_markers_swapped_for_one_frame_are_not_ok(specimen):
    """The nearly equilateral 3-marker foot: a swap changes no distance by more than 10 mm (the geometry keeps
    the row), but the pose turns away and back."""
    trial = read_trial(specimen / "walk_01.c3d")
    xyz = trial.xyz.copy()
    a, b = trial.labels.index("FT2"), trial.labels.index("FT3")
    xyz[200, [a, b]] = xyz[200, [b, a]]
    write_c3d(specimen / "walk_01.c3d", trial.labels, xyz, trial.rate_hz)
    table = _walk(specimen)
    assert table["status"].iloc[200].startswith(JUMP)
    assert (table["status"].drop(index=200) == _walk(specimen, max_jump_deg=180.0)["status"].drop(index=200)).all()
    assert _walk(specimen, max_jump_deg=180.0)["status"].iloc[200] == "ok"


@pytest.mark.parametrize("pair", [("FT1", "FT2"), ("FT2", "FT3"), ("SH1", "SH2")])
def test_two_markers_swapped_for_two_frames_are_not_ok(specimen, pair):
    """Held for two frames, each swapped frame is next to the other (its neighbour agrees with it), so the
    one-frame rule alone saw no jump: both rows were `ok` with angles 170-190 deg off. Both are flagged now,
    the other rows unchanged."""
    trial = read_trial(specimen / "walk_01.c3d")
    truth = pd.read_csv(specimen / "truth" / "walk_01.csv")
    xyz = trial.xyz.copy()
    a, b = (trial.labels.index(m) for m in pair)
    xyz[200:202, [a, b]] = xyz[200:202, [b, a]]
    write_c3d(specimen / "walk_01.c3d", trial.labels, xyz, trial.rate_hz)
    table = _walk(specimen)
    body = "reference" if pair[0].startswith("SH") else "moving"
    assert all(table["status"].iloc[r].startswith(f"{body}: pose jumps away") for r in (200, 201))
    loose = _walk(specimen, max_jump_deg=180.0)
    assert (table["status"].drop(index=[200, 201]) == loose["status"].drop(index=[200, 201])).all()
    assert (loose["status"].iloc[200:202] == "ok").all()  # what the code did before
    assert (abs(loose["theta_deg"].iloc[200:202] - truth["theta_deg"].iloc[200:202]) > 20).all()


@pytest.mark.parametrize("cut", [SPIKE_ROW - 1, SPIKE_ROW, SPIKE_ROW + 1, SPIKE_ROW + 2])
def test_a_jump_at_a_chunk_boundary_is_judged_as_in_one_piece(specimen, cut):
    """Chunks cut so that the spike, or a neighbour of it, is a chunk's first or last row (the neighbour of
    a chunk's first row is the previous chunk's last row, and the other way round)."""
    _spiked(specimen)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ak.AnkleKinWarning)
        result = ak.process(specimen / "session.yaml")
    joint = result.specimen.joints["joint"]
    trial = read_trial(specimen / "walk_01.c3d")
    pieces = []
    cuts = [0, 7, cut, cut + 1, trial.n_frames]  # a one-row chunk too
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ak.AnkleKinWarning)
        whole = joint.angles(trial).table
        run_trial({"joint": joint}, lambda: (trial.slice(a, b) for a, b in zip(cuts, cuts[1:])),
                  lambda _, piece: pieces.append(piece), trial.source)
    streamed, whole = Table.concat(pieces).to_pandas(), whole.to_pandas()
    streamed["status"], whole["status"] = streamed["status"].astype(str), whole["status"].astype(str)
    pd.testing.assert_frame_equal(streamed, whole)
    assert whole["status"].iloc[SPIKE_ROW].startswith(JUMP)


@pytest.mark.parametrize("cut", [199, 200, 201, 202, 203])
def test_a_two_frame_swap_at_a_chunk_boundary_is_judged_as_in_one_piece(specimen, cut):
    """A swap held on rows 200 and 201, chunks cut at and around it: each chunk is fitted with two rows of each
    neighbouring chunk (the pair's rule looks two frames away), so the rows equal the one-piece rows."""
    trial = read_trial(specimen / "walk_01.c3d")
    xyz = trial.xyz.copy()
    a, b = trial.labels.index("FT1"), trial.labels.index("FT2")
    xyz[200:202, [a, b]] = xyz[200:202, [b, a]]
    write_c3d(specimen / "walk_01.c3d", trial.labels, xyz, trial.rate_hz)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ak.AnkleKinWarning)
        joint = ak.process(specimen / "session.yaml").specimen.joints["joint"]
        trial = read_trial(specimen / "walk_01.c3d")
        whole = joint.angles(trial).table.to_pandas()
        pieces = []
        cuts = [0, 7, cut, trial.n_frames]
        run_trial({"joint": joint}, lambda: (trial.slice(a, b) for a, b in zip(cuts, cuts[1:])),
                  lambda _, piece: pieces.append(piece), trial.source)
    streamed = Table.concat(pieces).to_pandas()
    streamed["status"], whole["status"] = streamed["status"].astype(str), whole["status"].astype(str)
    pd.testing.assert_frame_equal(streamed, whole)
    assert whole["status"].iloc[200].startswith(JUMP) and whole["status"].iloc[201].startswith(JUMP)


def test_the_default_is_declared_once_for_the_session_and_the_library():
    assert (KEYS["max_jump_deg"].default == DEFAULTS.max_jump_deg
            == ak.model.Joint.__dataclass_fields__["max_jump_deg"].default)


# --- real recordings: no frame of real motion is taken for a jump ------------------------------------

REAL = [
    ("c3dorg/sample_01/Eb015pi.c3d", [["RFT1", "RFT2", "RFT3"], ["RSK1", "RSK2", "RSK3", "RSK4"],
                                      ["LFT1", "LFT2", "LFT3"], ["LSK1", "LSK2", "LSK3", "LSK4"]]),
    ("c3dorg/sample_01/Eb015vr.c3d", [["RFT1", "RFT2", "RFT3"], ["LFT1", "LFT2", "LFT3"]]),
    ("c3dorg/sample_00/Vicon Motion Systems/pyCGM2 lower limb CGM24 Walking01.c3d",
     [["LTIB", "LANK", "LKNE"], ["LHEE", "LTOE", "LANK"], ["RTIB", "RANK", "RKNE"], ["RHEE", "RTOE", "RANK"],
      ["LASI", "RASI", "LPSI", "RPSI"]]),
    # a tennis serve at 50 Hz: the forearm turns up to 26 deg between frames, the upper arm 21
    ("ktk/kinematics_tennis_serve_nan.c3d", [[f"Derrick:{m}" for m in b] for b in (
        ["RHEE", "RTOE", "RANK"], ["RKNE", "RTIB", "RANK"], ["RWRA", "RWRB", "RFRM"], ["RSHO", "RUPA", "RELB"],
        ["LFHD", "RFHD", "LBHD", "RBHD"], ["LASI", "RASI", "LPSI", "RPSI"])]),
]


@pytest.mark.parametrize("rel,bodies", REAL, ids=[r[0].split("/")[-1] for r in REAL])
def test_no_frame_of_a_real_trial_is_a_jump(rel, bodies):
    trial = read_trial(shared(rel))
    for markers in bodies:
        pose = RigidBody.from_trials("b", markers, [trial]).pose(trial)
        assert pose.jump_deg is not None
        judged = pose.trusted(10.0) & np.isfinite(pose.jump_deg)
        assert judged.sum() > 100
        jumped = pose.trusted(10.0, np.inf) & ~pose.trusted(10.0, DEFAULTS.max_jump_deg)
        assert not jumped.any(), (markers, np.nanmax(pose.jump_deg))


def test_a_real_walk_processed_has_no_jump_status(tmp_path):
    from test_real_data import session_for

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ak.AnkleKinWarning)
        result = session_for(tmp_path, [shared("c3dorg/sample_01/Eb015pi.c3d")])
    status = next(iter(result.tables.values()))["status"].astype(str)
    assert not status.str.contains("jumps").any() and (status == "ok").sum() > 400
