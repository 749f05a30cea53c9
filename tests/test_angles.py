"""Net rotation (eqs. 6-11): the paper's axis-angle construction, literally, against the matrix forms."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ankle_kin.geometry.rotations import axangle2mat, mat2axangle
from ankle_kin.model.angles import R_V_B_from_poses, decompose, net_rotation_paper, net_rotation_relative

seeds = st.integers(0, 2**31 - 1)


def paper_construction(R_G_A, R_G_B0, R_G_B, R_A_V):
    """Eqs. 9-11 as the paper writes them: ^B R_B' from global orientations, its axis ^B m taken into V with
    ^V R_B (eq. 9, at neutral), then ^V R_V' rebuilt from (^V m, theta) by eq. 11."""
    R_B_Bp = R_G_B0.T @ R_G_B
    m_B, theta = mat2axangle(R_B_Bp)
    R_V_B0 = (R_G_A @ R_A_V).T @ R_G_B0  # eq. 9
    m_V = R_V_B0 @ m_B
    return axangle2mat(m_V, theta)  # eq. 11


@settings(max_examples=60)
@given(seeds)
def test_still_shank_paper_construction_equals_both_matrix_forms(seed):
    R_G_A, R_A_V, R_G_B0, R_move = Rotation.random(4, random_state=seed).as_matrix()
    R_G_B = R_G_B0 @ R_move
    expected = paper_construction(R_G_A, R_G_B0, R_G_B, R_A_V)
    R_V_B = R_V_B_from_poses(R_A_V, R_G_A[None], R_G_B[None])[0]
    R_V_B0 = R_V_B_from_poses(R_A_V, R_G_A[None], R_G_B0[None])[0]
    np.testing.assert_allclose(net_rotation_relative(R_V_B[None], R_V_B0)[0], expected, atol=1e-9)
    np.testing.assert_allclose(net_rotation_paper(R_G_B[None], R_G_B0, R_V_B0)[0], expected, atol=1e-9)


@settings(max_examples=60)
@given(seeds)
def test_moving_shank_leaves_the_relative_form_unchanged(seed):
    """Rotate shank and foot together (the whole leg sways): the joint angle must not change."""
    R_G_A, R_A_V, R_A_B0, R_joint, R_sway = Rotation.random(5, random_state=seed).as_matrix()
    R_V_B0 = R_A_V.T @ R_A_B0
    R_V_Bt = R_A_V.T @ (R_A_V @ R_joint @ R_A_V.T) @ R_A_B0  # a joint rotation R_joint about V's axes
    still = net_rotation_relative(R_V_Bt[None], R_V_B0)[0]
    np.testing.assert_allclose(still, R_joint, atol=1e-12)
    R_G_A2 = R_sway @ R_G_A
    R_G_B2 = R_G_A2 @ R_A_V @ R_V_Bt
    swayed = net_rotation_relative(R_V_B_from_poses(R_A_V, R_G_A2[None], R_G_B2[None]), R_V_B0)[0]
    np.testing.assert_allclose(swayed, R_joint, atol=1e-12)


def test_known_flexion_about_V_x():
    """A pure 20 deg rotation about V's x reads alpha = 20, beta = gamma = 0, theta = 20, axis = +x."""
    R_A_V = Rotation.from_euler("zyx", [30, -10, 5], degrees=True).as_matrix()
    flex = Rotation.from_euler("x", 20, degrees=True).as_matrix()
    R_G_A = Rotation.from_euler("xyz", [1, 2, 3]).as_matrix()
    R_A_B0 = Rotation.from_euler("xyz", [0.3, 0.1, -0.4]).as_matrix()
    R_G_B0 = R_G_A @ R_A_B0
    R_G_B = R_G_A @ R_A_V @ flex @ R_A_V.T @ R_A_B0
    R_V_B0 = R_V_B_from_poses(R_A_V, R_G_A[None], R_G_B0[None])[0]  # the neutral, as the pipeline forms it
    np.testing.assert_allclose(R_V_B0, R_A_V.T @ R_A_B0, atol=1e-15)
    out = decompose(net_rotation_relative(R_V_B_from_poses(R_A_V, R_G_A[None], R_G_B[None]), R_V_B0))
    np.testing.assert_allclose(np.degrees([out["alpha"][0], out["beta"][0], out["gamma"][0], out["theta"][0]]),
                               [20, 0, 0, 20], atol=1e-12)
    np.testing.assert_allclose(out["axis_V"][0], [1, 0, 0], atol=1e-12)
