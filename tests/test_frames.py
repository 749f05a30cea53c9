"""Body frames: eq. 1 by hand, the least-squares fit against known poses, SVD, and invariances."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ankle_kin.errors import DegenerateGeometryError
from ankle_kin.geometry.frames import (
    EvenSample,
    finite_rows,
    fit_eq1,
    fit_rigid,
    frame_from_three_points,
    reference_geometry,
)
from ankle_kin.geometry.rotations import is_rotation

CLUSTER = np.array([[0.0, 0.0, 0.0], [80.0, 0.0, 0.0], [20.0, 0.0, -50.0], [45.0, 15.0, -20.0]])


def test_eq1_hand_worked():
    p, q, r = np.array([1.0, 2.0, 3.0]), np.array([3.0, 2.0, 3.0]), np.array([1.0, 5.0, 3.0])
    R, t = frame_from_three_points(p, q, r)
    # i = x; j = (2,0,0) x (0,3,0) / |.| = z; k = i x j = x cross z = -y
    np.testing.assert_allclose(R, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15)
    np.testing.assert_array_equal(t, p)


def test_eq1_collinear_is_nan():
    R, _ = frame_from_three_points(np.zeros(3), np.array([1.0, 0, 0]), np.array([2.0, 0, 0]))
    assert np.isnan(R).all()


def poses(n, seed=0):
    rot = Rotation.random(n, random_state=seed)
    return rot.as_matrix(), np.random.default_rng(seed).normal(0, 500, (n, 3))


def test_fit_recovers_known_poses():
    R_true, t_true = poses(50)
    xyz = np.einsum("fij,mj->fmi", R_true, CLUSTER) + t_true[:, None]
    R, t, rms, n, degenerate = fit_rigid(CLUSTER, xyz)
    np.testing.assert_allclose(R, R_true, atol=1e-12)
    np.testing.assert_allclose(t, t_true, atol=1e-9)
    assert rms.max() < 1e-9 and (n == 4).all() and not degenerate.any()


def test_fit_matches_eq1_noise_free_when_geometry_is_in_eq1_frame():
    R_true, t_true = poses(20, seed=3)
    xyz = np.einsum("fij,mj->fmi", R_true, CLUSTER) + t_true[:, None]
    p_body = reference_geometry(xyz, "b", "test")
    R_fit, t_fit = fit_rigid(p_body, xyz)[:2]
    R_eq1, t_eq1 = fit_eq1(p_body, xyz)[:2]
    np.testing.assert_allclose(R_fit, R_eq1, atol=1e-12)
    np.testing.assert_allclose(t_fit, t_eq1, atol=1e-9)
    # and the geometry's first three markers span its own eq. 1 frame: p at 0, q on +x, r in the xy... plane j=0
    np.testing.assert_allclose(p_body[0], 0, atol=1e-12)
    assert abs(p_body[1, 1]) < 1e-12 and abs(p_body[1, 2]) < 1e-12 and p_body[1, 0] > 0
    assert abs(p_body[2, 1]) < 1e-12


def test_fit_agrees_with_scipy_align_vectors_under_noise():
    R_true, t_true = poses(30, seed=5)
    rng = np.random.default_rng(1)
    xyz = np.einsum("fij,mj->fmi", R_true, CLUSTER) + t_true[:, None] + rng.normal(0, 0.3, (30, 4, 3))
    R, t, rms, _, _ = fit_rigid(CLUSTER, xyz)
    for f in range(30):
        c = xyz[f].mean(axis=0)
        ref, _ = Rotation.align_vectors(xyz[f] - c, CLUSTER - CLUSTER.mean(axis=0))
        np.testing.assert_allclose(R[f], ref.as_matrix(), atol=1e-9)
    assert 0.1 < np.median(rms) < 0.5


def test_three_of_four_markers_still_fit_and_two_do_not():
    R_true, t_true = poses(3, seed=2)
    xyz = np.einsum("fij,mj->fmi", R_true, CLUSTER) + t_true[:, None]
    xyz[1, 2] = np.nan
    xyz[2, :2] = np.nan
    R, t, rms, n, _ = fit_rigid(CLUSTER, xyz)
    np.testing.assert_allclose(R[1], R_true[1], atol=1e-12)
    assert list(n) == [4, 3, 2] and np.isnan(R[2]).all() and np.isnan(rms[2])


def test_collinear_visible_markers_flagged_degenerate():
    line = np.array([[0.0, 0, 0], [10.0, 0, 0], [20.0, 0, 0], [5.0, 5.0, 0]])
    xyz = line[None].copy()
    xyz[0, 3] = np.nan
    R, _, _, _, degenerate = fit_rigid(line, xyz)
    assert degenerate[0] and np.isnan(R).all()


def test_reference_geometry_refuses_bad_bodies():
    with pytest.raises(DegenerateGeometryError, match="needs 3 or more"):
        reference_geometry(np.zeros((5, 2, 3)), "foot", "x.c3d")
    with pytest.raises(DegenerateGeometryError, match="no frame with all 3 markers"):
        reference_geometry(np.full((5, 3, 3), np.nan), "foot", "x.c3d")
    line = np.array([[[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]])
    with pytest.raises(DegenerateGeometryError, match="collinear"):
        reference_geometry(line, "foot", "x.c3d")


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.permutations(range(4)))
def test_marker_order_changes_the_frame_only_by_a_constant(seed, order):
    """Reordering the markers (noisy data) changes the fitted frame by one constant rotation."""
    rng = np.random.default_rng(seed)
    R_true, t_true = poses(40, seed=seed)
    xyz = np.einsum("fij,mj->fmi", R_true, CLUSTER) + t_true[:, None] + rng.normal(0, 0.2, (40, 4, 3))
    order = list(order)
    if np.linalg.matrix_rank(CLUSTER[order[:3]] - CLUSTER[order[0]]) < 2:
        return
    R1 = fit_rigid(reference_geometry(xyz, "b", "t"), xyz)[0]
    R2 = fit_rigid(reference_geometry(xyz[:, order], "b", "t"), xyz[:, order])[0]
    C = np.swapaxes(R1, 1, 2) @ R2  # constant if only the body frame's definition differs
    np.testing.assert_allclose(C, np.broadcast_to(C[0], C.shape), atol=1e-10)
    assert is_rotation(C).all()


@settings(max_examples=60)
@given(st.integers(0, 40), st.integers(0, 14), st.sampled_from([np.nan, np.inf, -np.inf]), st.integers(0, 2**32 - 1))
def test_finite_rows_is_isfinite_all_over_the_trailing_axes(frames, markers, bad, seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(frames, markers, 3))
    x[rng.random(x.shape) < 0.05] = bad
    np.testing.assert_array_equal(finite_rows(x), np.isfinite(x).all(axis=(1, 2)))
    np.testing.assert_array_equal(finite_rows(x[:, :, 0]), np.isfinite(x[:, :, 0]).all(axis=1))
    if markers:
        np.testing.assert_array_equal(finite_rows(x[:, 0, 0]), np.isfinite(x[:, 0, 0]))
    assert finite_rows(x).shape == (frames,)
    columns = list(rng.permutation(markers)[: rng.integers(0, markers + 1)])
    np.testing.assert_array_equal(finite_rows(x, columns), np.isfinite(x[:, columns]).all(axis=(1, 2)))
    gathered, by_columns = EvenSample(7), EvenSample(7)
    for start in range(0, frames, 9):  # chunks
        part = x[start : start + 9]
        gathered.add(np.asarray(np.isfinite(part[:, columns]).all(axis=(1, 2))), part[:, columns])
        by_columns.add(finite_rows(part, columns), part, columns)
    if gathered.seen:
        np.testing.assert_array_equal(by_columns.rows, gathered.rows)


@settings(max_examples=30)
@given(st.integers(0, 300), st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_points_into_the_body_frame_are_einsums_sums(frames, markers, seed):
    """reference_geometry's R^T (x - t), written out: numpy's einsum to the last bit (NaN rows too)."""
    from ankle_kin.geometry.frames import _into_body

    rng = np.random.default_rng(seed)
    R = Rotation.random(frames, random_state=seed).as_matrix() if frames else np.zeros((0, 3, 3))
    d = rng.normal(0, 100, (frames, markers, 3))
    d[rng.random(d.shape) < 0.02] = np.nan
    np.testing.assert_array_equal(_into_body(R, d), np.einsum("fji,fmj->fmi", R, d))
