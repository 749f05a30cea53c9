"""The fast paths against the straightforward ones, through the public functions: closed-form fits
(``fit_rigid``) vs SVD (``fit_rigid_svd``), and ``angles_from_poses`` (frames-last kernels) vs
``decompose`` of the net rotation (rotations.py)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ankle_kin.geometry._kernels import PlanarBody
from ankle_kin.geometry._qcp import rotation_from_correlation
from ankle_kin.geometry.frames import fit_rigid, fit_rigid_svd
from ankle_kin.model.angles import R_V_B_from_poses, angles_from_poses, decompose, net_rotation_relative

BODY4 = np.array([[0.0, 0.0, 0.0], [80.0, 0.0, 0.0], [20.0, 5.0, -50.0], [45.0, 30.0, -20.0]])


def noisy_trial(body, n, seed, noise=0.3, spread=np.pi):
    rng = np.random.default_rng(seed)
    R = Rotation.from_rotvec(rng.uniform(-1, 1, (n, 3)) * spread).as_matrix()
    xyz = np.einsum("fij,mj->fmi", R, body) + rng.normal(0, 800, (n, 1, 3)) + rng.normal(0, noise, (n, len(body), 3))
    return xyz


def assert_same_fit(a, b, atol=1e-9):
    R1, t1, rms1, n1, d1 = a
    R2, t2, rms2, n2, d2 = b
    np.testing.assert_array_equal(np.isnan(R1), np.isnan(R2))
    np.testing.assert_allclose(R1, R2, atol=atol)
    np.testing.assert_allclose(t1, t2, atol=1e-6)
    np.testing.assert_allclose(rms1, rms2, atol=1e-6)
    np.testing.assert_array_equal(n1, n2)
    np.testing.assert_array_equal(d1, d2)


@pytest.mark.parametrize("seed", range(3))
def test_fast_fit_equals_svd_with_every_visibility_pattern(seed):
    xyz = noisy_trial(BODY4, 3000, seed)
    rng = np.random.default_rng(seed)
    xyz[rng.random((3000, 4)) < 0.25] = np.nan  # all 16 patterns occur
    assert_same_fit(fit_rigid(BODY4, xyz), fit_rigid_svd(BODY4, xyz))


def test_fast_fit_three_markers_mirrored_and_large_noise():
    body = BODY4[:3]
    xyz = noisy_trial(body, 2000, 5, noise=5.0)
    xyz[:100] = xyz[:100, [0, 2, 1]]  # mirrored (swapped markers): the plane must flip
    assert_same_fit(fit_rigid(body, xyz), fit_rigid_svd(body, xyz))


def test_three_marker_fit_with_gaps_is_frame_by_frame():
    """A three-marker body with missing markers (NaN, inf): the frames that show all three get exactly the fit
    they get alone, the others NaN (none degenerate); and the SVD's values."""
    body = BODY4[:3]
    xyz = noisy_trial(body, 3000, 7)
    rng = np.random.default_rng(7)
    xyz[rng.integers(0, 3000, 200), rng.integers(0, 3, 200)] = np.nan
    xyz[11, 2] = np.inf
    full = np.isfinite(xyz).all(axis=(1, 2))
    fit = fit_rigid(body, xyz)
    alone = fit_rigid(body, xyz[full])
    for k in range(3):
        np.testing.assert_array_equal(fit[k][full], alone[k])
        assert np.isnan(fit[k][~full]).all()
    assert not fit[4].any()
    assert_same_fit(fit, fit_rigid_svd(body, xyz))
    collinear = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    np.testing.assert_array_equal(fit_rigid(collinear, xyz)[4], full)  # only frames showing the pattern


def test_qcp_near_180_degrees_and_planar_four_markers():
    flat = np.array([[0.0, 0, 0], [60, 0, 0], [0, 40, 0], [50, 45, 0]])
    for body in (BODY4, flat):
        for angle in (np.pi, np.pi - 1e-7, 1e-9, 0.0):
            for axis in np.eye(3):
                R = Rotation.from_rotvec(axis * angle).as_matrix()
                xyz = (body @ R.T + [100.0, -20, 5])[None]
                R_fit = fit_rigid(body, xyz)[0][0]
                np.testing.assert_allclose(R_fit, R, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 20.0))
def test_qcp_matches_svd_property(seed, noise):
    xyz = noisy_trial(BODY4, 64, seed, noise=noise)
    assert_same_fit(fit_rigid(BODY4, xyz), fit_rigid_svd(BODY4, xyz), atol=1e-9)


def test_qcp_raw_interface_rejects_empty_scale():
    R = rotation_from_correlation(np.zeros((2, 3, 3)), np.zeros(2))
    assert np.isnan(R).all()


def _reference_angles(R_G_A, R_G_B, R_A_V, R_A_B0):
    """The straightforward chain: eqs. 9/10, the relative net rotation, decompose (rotations.py)."""
    return decompose(net_rotation_relative(R_V_B_from_poses(R_A_V, R_G_A, R_G_B), R_A_V.T @ R_A_B0))


def assert_same_angles(got, ref, atol=1e-9):
    for col, key in (("alpha_deg", "alpha"), ("beta_deg", "beta"), ("gamma_deg", "gamma"), ("theta_deg", "theta")):
        d = np.abs(np.radians(got[col]) - ref[key])
        np.testing.assert_allclose(np.minimum(d, 2 * np.pi - d), 0, atol=atol)
    axis = np.stack([got["axis_x"], got["axis_y"], got["axis_z"]], axis=-1)
    np.testing.assert_allclose(axis, ref["axis_V"], atol=1e-8)


def test_fast_chain_equals_the_straightforward_chain():
    rng = np.random.default_rng(3)
    n = 5000
    body_A, body_B = BODY4[:3], np.array([[5.0, -45, -125], [35, -62, -60], [-32, -58, -72]])
    R_G_A = Rotation.random(n, random_state=1).as_matrix()
    joint = Rotation.from_rotvec(rng.normal(0, 0.8, (n, 3))).as_matrix()  # includes some beyond 120 deg
    xa = np.einsum("fij,mj->fmi", R_G_A, body_A) + rng.normal(0, 0.2, (n, 3, 3))
    xb = np.einsum("fij,mj->fmi", R_G_A @ joint, body_B) + rng.normal(0, 0.2, (n, 3, 3))
    R_A_V, R_A_B0 = Rotation.random(2, random_state=4).as_matrix()
    got = angles_from_poses(fit_rigid(body_A, xa)[0], fit_rigid(body_B, xb)[0], R_A_V, R_A_B0, axis_min_deg=0.0)
    ref = _reference_angles(fit_rigid_svd(body_A, xa)[0], fit_rigid_svd(body_B, xb)[0], R_A_V, R_A_B0)
    assert_same_angles(got, ref)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, np.pi))
def test_angles_from_poses_equals_decompose_property(seed, spread):
    """Any poses, any neutral, net rotations from 0 to 180 deg (the kernels' branches near 0, 120 and 180 deg)."""
    rng = np.random.default_rng(seed)
    n = 50
    R_G_A = Rotation.random(n, random_state=seed % 1000).as_matrix()
    R_A_V, R_A_B0 = Rotation.random(2, random_state=seed % 997 + 1).as_matrix()
    R_net = Rotation.from_rotvec(rng.normal(0, 1, (n, 3)) * spread).as_matrix()
    R_G_B = R_G_A @ R_A_V @ R_net @ R_A_V.T @ R_A_B0
    R_G_A[rng.random(n) < 0.1] = np.nan  # a missing pose gives NaN in every column
    got = angles_from_poses(R_G_A, R_G_B, R_A_V, R_A_B0, axis_min_deg=0.0)  # every axis, for the kernels
    missing = np.isnan(R_G_A[:, 0, 0])
    for col in got.values():
        assert np.isnan(col[missing]).all()
    ok = ~missing
    ref = _reference_angles(R_G_A[ok], R_G_B[ok], R_A_V, R_A_B0)
    # theta ~ 0 has no axis; near gimbal lock alpha and gamma are ill-conditioned (compared as matrices elsewhere)
    keep = (ref["theta"] > 1e-7) & (np.abs(np.abs(ref["beta"]) - np.pi / 2) > 1e-3)
    assert_same_angles({k: v[ok][keep] for k, v in got.items()}, {k: v[keep] for k, v in ref.items()}, atol=1e-7)


def test_planar_shortcut_for_a_geometry_in_its_own_eq1_frame():
    """A reference geometry in its eq. 1 frame lets the (private) kernel reorder columns instead of multiplying."""
    from ankle_kin.geometry.frames import reference_geometry

    xyz = noisy_trial(BODY4[:3], 500, 9, noise=0.5)
    body = reference_geometry(xyz, "b", "t")
    assert PlanarBody(body).perm is not None and PlanarBody(BODY4[:3]).perm is None
    assert_same_fit(fit_rigid(body, xyz), fit_rigid_svd(body, xyz))
