"""The fast paths against the straightforward ones: closed-form fits vs SVD, kernels vs rotations.py."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ankle_kin.geometry.frames import fit_rigid, fit_rigid_svd
from ankle_kin.geometry.kernels import PlanarBody, angles_T, net_rotation_T
from ankle_kin.geometry.qcp import rotation_from_correlation
from ankle_kin.model.angles import R_V_B_from_poses, decompose, net_rotation_relative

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


def test_kernels_equal_the_straightforward_chain():
    rng = np.random.default_rng(3)
    n = 5000
    body_A, body_B = BODY4[:3], np.array([[5.0, -45, -125], [35, -62, -60], [-32, -58, -72]])
    R_G_A = Rotation.random(n, random_state=1).as_matrix()
    joint = Rotation.from_rotvec(rng.normal(0, 0.8, (n, 3))).as_matrix()  # includes some beyond 120 deg
    xa = np.einsum("fij,mj->fmi", R_G_A, body_A) + rng.normal(0, 0.2, (n, 3, 3))
    xb = np.einsum("fij,mj->fmi", R_G_A @ joint, body_B) + rng.normal(0, 0.2, (n, 3, 3))
    R_A_V, R_V_B0 = Rotation.random(2, random_state=4).as_matrix()
    RA, _, _ = PlanarBody(body_A).fit(np.ascontiguousarray(xa.transpose(1, 2, 0)))
    RB, _, _ = PlanarBody(body_B).fit(np.ascontiguousarray(xb.transpose(1, 2, 0)))
    alpha, beta, gamma, theta, axis = angles_T(net_rotation_T(RA, RB, R_A_V, R_V_B0))
    ref = decompose(net_rotation_relative(
        R_V_B_from_poses(R_A_V, fit_rigid_svd(body_A, xa)[0], fit_rigid_svd(body_B, xb)[0]), R_V_B0))
    for got, key in ((alpha, "alpha"), (beta, "beta"), (gamma, "gamma"), (theta, "theta")):
        d = np.abs(got - ref[key])
        np.testing.assert_allclose(np.minimum(d, 2 * np.pi - d), 0, atol=1e-9)
    np.testing.assert_allclose(axis.T, ref["axis_V"], atol=1e-8)


def test_planar_shortcut_for_a_geometry_in_its_own_eq1_frame():
    """A reference geometry in its eq. 1 frame lets the kernel reorder columns instead of multiplying."""
    from ankle_kin.geometry.frames import reference_geometry

    xyz = noisy_trial(BODY4[:3], 500, 9, noise=0.5)
    body = reference_geometry(xyz, "b", "t")
    assert PlanarBody(body).perm is not None and PlanarBody(BODY4[:3]).perm is None
    assert_same_fit(fit_rigid(body, xyz), fit_rigid_svd(body, xyz))
