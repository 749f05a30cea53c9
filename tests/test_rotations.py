"""Rotations: eq. 11 and eq. 12 against hand-worked values, the paper's own formulas, scipy, and properties."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ankle_kin.geometry.rotations import (
    axangle2mat,
    is_rotation,
    mat2axangle,
    mat2quat,
    mat2rpy,
    mean_rotation,
    rot_x,
    rot_y,
    rot_z,
    rpy2mat,
)

angle = st.floats(-np.pi, np.pi, allow_nan=False)
half = st.floats(-np.pi / 2, np.pi / 2, allow_nan=False)


def paper_rpy(q):
    """The paper's eq. 12 inverse, literally (tan^-1 of ratios); valid for |angles| < 90 deg."""
    g = np.arctan(q[1, 0] / q[0, 0])
    b = np.arctan(-q[2, 0] / (q[0, 0] * np.cos(g) + q[1, 0] * np.sin(g)))
    a = np.arctan((q[0, 2] * np.sin(g) - q[1, 2] * np.cos(g)) / (q[1, 1] * np.cos(g) - q[0, 1] * np.sin(g)))
    return a, b, g


def paper_axis(r):
    """The paper's sqrt-and-sign axis formulas (the larger-component refinement included)."""
    c = (np.trace(r) - 1) / 2
    theta = np.arccos(c)
    mx = np.sign(r[2, 1] - r[1, 2]) * np.sqrt(max(r[0, 0] - c, 0) / (1 - c))
    my = np.sign(r[0, 2] - r[2, 0]) * np.sqrt(max(r[1, 1] - c, 0) / (1 - c))
    mz = np.sign(r[1, 0] - r[0, 1]) * np.sqrt(max(r[2, 2] - c, 0) / (1 - c))
    if abs(mx) > abs(my) and abs(mx) > abs(mz):
        my = (r[0, 1] + r[1, 0]) / (2 * mx * (1 - c))
        mz = (r[0, 2] + r[2, 0]) / (2 * mx * (1 - c))
    return np.array([mx, my, mz]), theta


def test_elementary_rotations_hand_worked():
    s = np.sqrt(0.5)
    np.testing.assert_allclose(rot_x(np.pi / 4) @ [0, 1, 0], [0, s, s], atol=1e-15)
    np.testing.assert_allclose(rot_y(np.pi / 2) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(rot_z(np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_eq12_matrix_entries_hand_worked():
    a, b, g = 0.3, -0.2, 0.5
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    expected = np.array([
        [cg * cb, -sg * ca + cg * sb * sa, sg * sa + cg * sb * ca],
        [sg * cb, cg * ca + sg * sb * sa, -cg * sa + sg * sb * ca],
        [-sb, cb * sa, cb * ca],
    ])
    np.testing.assert_allclose(rpy2mat(a, b, g), expected, atol=1e-15)


def test_rpy_is_scipy_extrinsic_xyz():
    a, b, g = 0.7, -1.1, 2.5
    np.testing.assert_allclose(rpy2mat(a, b, g), Rotation.from_euler("xyz", [a, b, g]).as_matrix(), atol=1e-14)


@given(angle, half, angle)
def test_rpy_round_trip(a, b, g):
    R = rpy2mat(a, b, g)
    a2, b2, g2 = mat2rpy(R)
    np.testing.assert_allclose(rpy2mat(a2, b2, g2), R, atol=1e-12)
    if abs(abs(b) - np.pi / 2) > 1e-3:
        np.testing.assert_allclose(np.angle(np.exp(1j * (np.array([a2, b2, g2]) - [a, b, g]))), 0, atol=1e-9)


@pytest.mark.parametrize("beta", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-7, -np.pi / 2 + 1e-10, np.pi / 2 - 1e-3])
def test_rpy_near_gimbal_lock_reconstructs_matrix(beta):
    R = rpy2mat(0.4, beta, -0.9)
    a, b, g = mat2rpy(R)
    np.testing.assert_allclose(rpy2mat(a, b, g), R, atol=1e-9)
    assert abs(b - beta) < 1e-6


@given(st.floats(-1.4, 1.4), st.floats(-1.4, 1.4), st.floats(-1.4, 1.4))
def test_rpy_agrees_with_paper_formulas_where_valid(a, b, g):
    R = rpy2mat(a, b, g)
    np.testing.assert_allclose(mat2rpy(R), paper_rpy(R), atol=1e-9)


def test_axis_angle_hand_worked():
    axis, theta = mat2axangle(rot_z(0.25))
    np.testing.assert_allclose(axis, [0, 0, 1], atol=1e-15)
    assert theta == pytest.approx(0.25, abs=1e-15)
    axis, theta = mat2axangle(rot_x(-0.5))
    np.testing.assert_allclose(axis, [-1, 0, 0], atol=1e-15)
    assert theta == pytest.approx(0.5, abs=1e-15)


@pytest.mark.parametrize("theta", [1e-9, 1e-6, 1e-3, np.pi - 1e-3, np.pi - 1e-6, np.pi - 1e-9, np.pi])
def test_theta_robust_near_0_and_180(theta):
    m = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    R = Rotation.from_rotvec(m * theta).as_matrix()
    axis, th = mat2axangle(R)
    assert th == pytest.approx(theta, abs=2e-8 if theta > 3 else 1e-15 + 1e-9 * theta)
    if theta < np.pi:
        np.testing.assert_allclose(axis, m, atol=1e-6)
    else:  # at exactly 180 deg the axis sign is arbitrary
        np.testing.assert_allclose(abs(axis @ m), 1, atol=1e-9)


def test_identity_gives_zero_angle_and_no_axis():
    axis, theta = mat2axangle(np.eye(3))
    assert theta == 0 and np.isnan(axis).all()
    np.testing.assert_array_equal(axangle2mat(axis, theta), np.eye(3))


unit = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(lambda v: np.linalg.norm(v) > 0.1)


@given(unit, st.floats(0.05, np.pi - 0.05))
def test_axis_angle_agrees_with_paper_formulas_where_valid(v, theta):
    m = np.asarray(v) / np.linalg.norm(v)
    R = axangle2mat(m, theta)
    np.testing.assert_allclose(R, Rotation.from_rotvec(m * theta).as_matrix(), atol=1e-12)  # eq. 11
    axis, th = mat2axangle(R)
    p_axis, p_theta = paper_axis(R)
    assert th == pytest.approx(p_theta, abs=1e-7)
    if np.abs(m).min() > 0.05:  # the sign rules fail where a component vanishes
        np.testing.assert_allclose(axis, p_axis, atol=1e-6)


@settings(max_examples=50)
@given(st.lists(st.tuples(angle, half, angle), min_size=1, max_size=8))
def test_batch_equals_per_frame_loop(rpys):
    arr = np.array(rpys)
    R = rpy2mat(arr[:, 0], arr[:, 1], arr[:, 2])
    a, b, g = mat2rpy(R)
    axis, theta = mat2axangle(R)
    assert is_rotation(R).all()
    for i in range(len(arr)):
        ai, bi, gi = mat2rpy(R[i])
        axi, thi = mat2axangle(R[i])
        assert (a[i], b[i], g[i]) == (ai, bi, gi)
        assert theta[i] == thi
        np.testing.assert_array_equal(axis[i], axi)


def test_nan_frames_stay_nan():
    R = np.stack([np.eye(3), np.full((3, 3), np.nan)])
    a, b, g = mat2rpy(R)
    axis, theta = mat2axangle(R)
    assert np.isnan([a[1], b[1], g[1], theta[1]]).all() and theta[0] == 0


def test_mean_rotation_is_a_proper_mean():
    base = Rotation.from_rotvec([0.3, -0.2, 0.9])
    offs = Rotation.from_rotvec([[0.1, 0, 0], [-0.1, 0, 0], [0, 0.2, 0], [0, -0.2, 0]])
    R = (base * offs).as_matrix()
    np.testing.assert_allclose(mean_rotation(R), base.as_matrix(), atol=1e-12)
    # a plain mean of matrices is not even a rotation
    assert not is_rotation(R.mean(axis=0))
    assert is_rotation(mean_rotation(R))
    R_nan = np.concatenate([R, np.full((1, 3, 3), np.nan)])
    np.testing.assert_allclose(mean_rotation(R_nan), base.as_matrix(), atol=1e-12)


def shepperd_written_out(R):
    """Shepperd's method frame by frame: pivot on the first largest of (trace, r00, r11, r22), w >= 0."""
    out = []
    for r in R.reshape(-1, 3, 3):
        tr = r[0, 0] + r[1, 1] + r[2, 2]
        pivot = int(np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]]))
        v = [tr, r[0, 0] - r[1, 1] - r[2, 2], r[1, 1] - r[0, 0] - r[2, 2], r[2, 2] - r[0, 0] - r[1, 1]][pivot]
        k = np.sqrt(max(1.0 + v, 0.0)) * 0.5
        d21, d02, d10 = r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]
        s01, s02, s12 = r[0, 1] + r[1, 0], r[0, 2] + r[2, 0], r[1, 2] + r[2, 1]
        q = [[k, d21 / (4 * k), d02 / (4 * k), d10 / (4 * k)], [d21 / (4 * k), k, s01 / (4 * k), s02 / (4 * k)],
             [d02 / (4 * k), s01 / (4 * k), k, s12 / (4 * k)], [d10 / (4 * k), s02 / (4 * k), s12 / (4 * k), k]][pivot]
        q = np.array(q) / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        out.append(-q if q[0] < 0 else q)
    return np.array(out).reshape(*R.shape[:-2], 4)


@settings(max_examples=60)
@given(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1),
                          st.sampled_from([0.0, 1e-12, 0.5, 2.0, np.pi - 1e-9, np.pi])), min_size=1, max_size=12))
def test_quaternion_is_shepperd_written_out_and_scipys(rows):
    """Every pivot (turns near 0, 90 and 180 degrees about any axis), the exact arithmetic of the written-out
    method, any leading shape and a frames-first view of a frames-last array alike; scipy's up to sign."""
    v = np.array([r[:3] for r in rows])
    v = np.where(np.linalg.norm(v, axis=1)[:, None] > 1e-6, v, [1.0, 0.0, 0.0])
    v = v / np.linalg.norm(v, axis=1)[:, None] * np.array([r[3] for r in rows])[:, None]
    R = Rotation.from_rotvec(v).as_matrix()
    R = np.concatenate([R, [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]])
    q = mat2quat(R)
    np.testing.assert_array_equal(q, shepperd_written_out(R))
    np.testing.assert_array_equal(mat2quat(np.ascontiguousarray(R.transpose(1, 2, 0)).transpose(2, 0, 1)), q)
    np.testing.assert_array_equal(mat2quat(R[0]), q[0])
    np.testing.assert_array_equal(mat2quat(np.stack([R, R])), np.stack([q, q]))
    sp = Rotation.from_matrix(R).as_quat(scalar_first=True)
    np.testing.assert_allclose(np.abs((sp * q).sum(axis=1)), 1.0, atol=1e-12)


def test_quaternion_of_a_frame_with_a_nan_is_nan():
    R = np.stack([np.eye(3)] * 3)
    R[1, 0, 1] = np.nan
    R[2] = np.nan
    q = mat2quat(R)
    assert np.isnan(q[1:]).all() and (q[0] == [1, 0, 0, 0]).all()


@pytest.mark.parametrize("rotvec", [[0.0, 0.0, 0.1], [3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0]])
def test_quaternion_when_every_frame_has_the_same_pivot(rotvec):
    """Frames near one rotation share Shepperd's pivot (trace, r00, r11 or r22): the same values as the
    written-out method, a NaN frame among them included."""
    turns = Rotation.from_rotvec(np.random.default_rng(1).normal(0, 0.01, (50, 3)))
    R = (Rotation.from_rotvec(rotvec) * turns).as_matrix()
    R[7] = np.nan
    np.testing.assert_array_equal(mat2quat(R), shepperd_written_out(R))
