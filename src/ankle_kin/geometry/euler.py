"""Cardan (Tait-Bryan) and Euler angles of rotation matrices, in any of the 12 sequences of either kind.

Sequences are written as scipy's ``Rotation.as_euler`` writes them: three letters of ``xyz``; upper case
= intrinsic (each rotation about an axis that has turned with the previous ones), lower case = extrinsic
(about the fixed axes). ``"xyz"`` is the paper's eq. 12, ``R = Rz(g) Ry(b) Rx(a)``; ``"XZY"`` is
``R = Rx(a) Rz(b) Ry(c)``: a joint coordinate system (first about the reference's x, then the floating
axis, last about the moving body's y). An extrinsic sequence is the intrinsic one read backwards.

Angles are returned in the order of the sequence. Ranges: first and last in (-pi, pi]; the middle one in
[-pi/2, pi/2] for Cardan sequences and [0, pi] for Euler sequences (repeated axis). In gimbal lock (middle
angle at +-90 deg for Cardan, 0 or 180 deg for Euler) only the sum or difference of the outer two angles
is defined: the first rotation of the intrinsic form (for an extrinsic sequence, its last) is set to 0 and
the other outer angle carries the rest, so that :func:`euler2mat` still reproduces the matrix.
"""

from __future__ import annotations

import numpy as np

from .rotations import GIMBAL_EPS, rot_x, rot_y, rot_z

# Sequence presets: only those whose meaning is unambiguous.
PRESETS = {
    "paper": "xyz",  # the paper's eq. 12: roll, pitch, yaw about V's fixed axes
    "jcs": "XZY",  # Grood & Suntay's order: flexion (x), floating (z), moving body's long axis (y)
}
_AXES = {"x": 0, "y": 1, "z": 2}


def parse_sequence(seq: str) -> str:
    """A valid sequence (a preset name resolved), or ValueError saying what is accepted."""
    seq = PRESETS.get(seq.lower(), seq) if isinstance(seq, str) else seq
    if (len(seq) != 3 or not (seq.isupper() or seq.islower()) or any(c not in "xyz" for c in seq.lower())
            or seq[0].lower() == seq[1].lower() or seq[1].lower() == seq[2].lower()):
        raise ValueError(
            f"{seq!r} is not a rotation sequence; use three of x, y, z with no axis twice in a row, upper case for "
            f"rotating axes (e.g. XZY) or lower case for fixed axes (e.g. xyz), or a preset ({', '.join(PRESETS)})"
        )
    return seq


def is_euler(seq: str) -> bool:
    """True for a proper Euler sequence (first axis repeated last, e.g. ``ZXZ``)."""
    seq = parse_sequence(seq)
    return seq[0].lower() == seq[2].lower()


def euler2mat(angles, seq: str) -> np.ndarray:
    """The rotation (..., 3, 3) of ``angles`` (..., 3) in radians, in the order of ``seq``.

    Examples
    --------
    >>> import numpy as np
    >>> R = ak.model.euler2mat(np.radians([90, 0, 0]), "xyz")   # 90 deg about x
    >>> np.round(R @ [0, 1, 0], 12).tolist()                    # y goes to z
    [0.0, 0.0, 1.0]
    """
    seq = parse_sequence(seq)
    angles = np.asarray(angles, dtype=float)
    rot = {"x": rot_x, "y": rot_y, "z": rot_z}
    mats = [rot[c.lower()](angles[..., n]) for n, c in enumerate(seq)]
    if seq.isupper():  # rotating axes: R = R1 R2 R3
        return mats[0] @ mats[1] @ mats[2]
    return mats[2] @ mats[1] @ mats[0]  # fixed axes: R = R3 R2 R1


def mat2euler(R: np.ndarray, seq: str) -> np.ndarray:
    """Angles (..., 3) of rotations ``R`` (..., 3, 3), in radians, in the order of ``seq``.

    NaN in gives NaN out. See the module docstring for ranges and gimbal lock.

    Examples
    --------
    >>> import numpy as np
    >>> R = ak.model.euler2mat(np.radians([10, 20, 30]), "XZY")
    >>> np.degrees(ak.model.mat2euler(R, "XZY")).round(9).tolist()
    [10.0, 20.0, 30.0]
    """
    R = np.asarray(R, dtype=float)
    first, middle, last = euler_from_elements(lambda i, j: R[..., i, j], parse_sequence(seq))
    return np.stack([first, middle, last], axis=-1)


def euler_from_elements(get, seq: str):
    """:func:`mat2euler` for rotations in any layout: ``get(i, j)`` returns element (i, j) of every rotation
    (e.g. the kernels' frames-last rows); ``seq`` must be valid (see :func:`parse_sequence`).

    Returns
    -------
    first, middle, last : arrays of the elements' shape, radians
    """
    intrinsic = seq.isupper()
    axes = [_AXES[c] for c in (seq.lower() if intrinsic else seq.lower()[::-1])]  # the intrinsic form
    i, j = axes[0], axes[1]
    k = 3 - i - j  # the axis not among the first two
    e = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0  # parity of (i, j, k)
    with np.errstate(invalid="ignore"):
        if axes[2] != i:  # Cardan: R = Ri(a) Rj(b) Rk(c)
            cos_b = np.hypot(get(i, i), get(i, j))
            locked = cos_b < GIMBAL_EPS
            b = np.arctan2(e * get(i, k), cos_b)
            a = np.arctan2(-e * get(j, k), get(k, k))
            c = np.arctan2(-e * get(i, j), get(i, i))
            if np.any(locked):  # a := 0: R = Rj(b) Rk(c), and row j of Rk(c) gives c
                a = np.where(locked, 0.0, a)
                c = np.where(locked, np.arctan2(e * get(j, i), get(j, j)), c)
        else:  # Euler: R = Ri(a) Rj(b) Ri(c)
            sin_b = np.hypot(get(i, j), get(i, k))
            locked = sin_b < GIMBAL_EPS
            b = np.arctan2(sin_b, get(i, i))
            a = np.arctan2(get(j, i), -e * get(k, i))
            c = np.arctan2(get(i, j), e * get(i, k))
            if np.any(locked):  # a := 0: R = Rj(0 or pi) Ri(c)
                a = np.where(locked, 0.0, a)
                c = np.where(locked, np.arctan2(e * np.sign(get(i, i)) * get(k, j), get(j, j)), c)
    return (a, b, c) if intrinsic else (c, b, a)
