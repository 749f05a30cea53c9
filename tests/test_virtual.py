"""The virtual frame V (eqs. 2-5): hand-worked values, the paper's equations, degenerate input."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ankle_kin.errors import DegenerateGeometryError
from ankle_kin.geometry.rotations import is_rotation
from ankle_kin.model.virtual import origin_fraction, virtual_frame


def test_hand_worked_example():
    P, Q, R = np.array([40.0, 0, 0]), np.array([-30.0, 0, 0]), np.array([10.0, 100.0, 0])
    O, R_A_V = virtual_frame(P, Q, R)
    np.testing.assert_allclose(O, [10, 0, 0])
    np.testing.assert_allclose(R_A_V, np.eye(3), atol=1e-15)  # x toward P, y toward R, z = x cross y
    assert origin_fraction(P, Q, O) == pytest.approx(30 / 70)


def test_tilted_example():
    P, Q, R = np.array([0.0, 0, 0]), np.array([0.0, 0, -10]), np.array([3.0, 4.0, -2.0])
    O, R_A_V = virtual_frame(P, Q, R)
    np.testing.assert_allclose(O, [0, 0, -2])
    np.testing.assert_allclose(R_A_V[:, 0], [0, 0, 1])
    np.testing.assert_allclose(R_A_V[:, 1], [0.6, 0.8, 0])
    np.testing.assert_allclose(R_A_V[:, 2], np.cross([0, 0, 1], [0.6, 0.8, 0]))


def paper_origin(P, Q, R):
    """Eqs. 2, 3 and 4 solved literally as a least-squares linear system in O (eq. 4 as two equations)."""
    d = Q - P
    n = np.cross(d, R - Q)
    rows = [d, n]  # eq. 2: d.(R - O) = 0 ; eq. 3: n.(R - O) = 0
    rhs = [d @ R, n @ R]
    k = int(np.argmax(np.abs(d)))  # eq. 4: (O_i - P_i) d_k = (O_k - P_k) d_i
    for i in range(3):
        if i != k:
            row = np.zeros(3)
            row[i], row[k] = d[k], -d[i]
            rows.append(row)
            rhs.append(P[i] * d[k] - P[k] * d[i])
    return np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]


def paper_eq5(P, O, R):
    OP, OR = P - O, R - O
    z = np.cross(OP, OR)
    return np.stack([OP / np.linalg.norm(OP), OR / np.linalg.norm(OR), z / np.linalg.norm(z)], -1)


coord = st.floats(-200, 200, allow_nan=False)
point = st.tuples(coord, coord, coord).map(np.array)


@given(point, point, point)
def test_agrees_with_paper_equations_where_valid(P, Q, R):
    d = np.linalg.norm(Q - P)
    if d < 10 or np.linalg.norm(np.cross(Q - P, R - P)) / d < 10:
        return
    O, R_A_V = virtual_frame(P, Q, R)
    np.testing.assert_allclose(O, paper_origin(P, Q, R), atol=1e-7)
    assert is_rotation(R_A_V)
    # eq. 5 divides by |OP|, and OP points from Q toward P only while O is not beyond P
    if np.linalg.norm(P - O) > 1 and (P - O) @ (P - Q) > 0:
        np.testing.assert_allclose(R_A_V, paper_eq5(P, O, R), atol=1e-9)


def test_robust_when_O_coincides_with_P():
    """The paper's eq. 5 (OP/|OP|) breaks here; the projection form does not."""
    O, R_A_V = virtual_frame(np.zeros(3), np.array([-50.0, 0, 0]), np.array([0.0, 80, 0]))
    np.testing.assert_allclose(O, 0)
    np.testing.assert_allclose(R_A_V, np.eye(3))


def test_degenerate_input_refused():
    with pytest.raises(DegenerateGeometryError, match="P and Q coincide"):
        virtual_frame(np.ones(3), np.ones(3), np.zeros(3))
    with pytest.raises(DegenerateGeometryError, match="R lies on line PQ"):
        virtual_frame(np.zeros(3), np.array([10.0, 0, 0]), np.array([30.0, 0, 0]))
