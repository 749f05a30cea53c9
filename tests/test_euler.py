"""Cardan and Euler angles in every sequence, against scipy (an independent implementation)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ankle_kin.geometry.euler import PRESETS, euler2mat, is_euler, mat2euler, parse_sequence
from ankle_kin.geometry.rotations import mat2rpy

CARDAN = ["xyz", "xzy", "yxz", "yzx", "zxy", "zyx"]
EULER = ["xyx", "xzx", "yxy", "yzy", "zxz", "zyz"]
ALL = [s for s in CARDAN + EULER] + [s.upper() for s in CARDAN + EULER]


def wrap(d):
    return (d + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("seq", ALL)
def test_angles_equal_scipy_away_from_gimbal_lock(seq):
    R = Rotation.random(4000, random_state=len(seq) + ord(seq[0]) + ord(seq[1]) * 3)
    ref = R.as_euler(seq)
    mid = ref[:, 1]
    away = (np.abs(np.cos(mid)) > 1e-3) if not is_euler(seq) else (np.abs(np.sin(mid)) > 1e-3)
    got = mat2euler(R.as_matrix(), seq)
    np.testing.assert_allclose(wrap(got[away] - ref[away]), 0, atol=1e-9)
    np.testing.assert_allclose(euler2mat(got, seq), R.as_matrix(), atol=1e-12)  # our own round trip
    np.testing.assert_allclose(euler2mat(ref, seq), R.as_matrix(), atol=1e-12)  # euler2mat = scipy's from_euler


@pytest.mark.parametrize("seq", ALL)
def test_gimbal_lock_still_reproduces_the_matrix(seq):
    mid = [np.pi / 2, -np.pi / 2] if not is_euler(seq) else [0.0, np.pi]
    rng = np.random.default_rng(0)
    angles = np.array([[rng.uniform(-3, 3), m, rng.uniform(-3, 3)] for m in mid for _ in range(20)])
    R = Rotation.from_euler(seq, angles).as_matrix()
    got = mat2euler(R, seq)
    np.testing.assert_allclose(euler2mat(got, seq), R, atol=1e-9)
    first_intrinsic = got[:, 0] if seq.isupper() else got[:, 2]
    np.testing.assert_allclose(first_intrinsic, 0.0, atol=0)  # the documented choice


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(ALL), st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3))
def test_round_trip_property(seq, angles):
    R = euler2mat(np.array(angles), seq)
    np.testing.assert_allclose(euler2mat(mat2euler(R, seq), seq), R, atol=1e-9)


def test_default_xyz_is_the_papers_rpy():
    R = Rotation.random(500, random_state=7).as_matrix()
    alpha, beta, gamma = mat2rpy(R)
    np.testing.assert_allclose(mat2euler(R, "xyz"), np.stack([alpha, beta, gamma], -1), atol=1e-12)


def test_presets_and_bad_sequences():
    assert parse_sequence("jcs") == "XZY" and parse_sequence("paper") == "xyz" and set(PRESETS) == {"jcs", "paper"}
    for bad in ("xxz", "xYz", "abc", "xy", "XYZX", "xzz"):
        with pytest.raises(ValueError, match="is not a rotation sequence"):
            parse_sequence(bad)


def test_nan_in_nan_out():
    R = np.full((2, 3, 3), np.nan)
    assert np.isnan(mat2euler(R, "XZY")).all() and np.isnan(mat2euler(R, "ZXZ")).all()
