"""A body's pose over frames, and why a frame has none (the ``status`` column)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .defaults import DEFAULTS

# Status codes of one body in one frame; a row's status joins the reference's and the moving body's.
OK, FEW0, FEW1, FEW2, COLLINEAR, FAILED, MISFIT, JUMP = range(8)


@dataclass
class Pose:
    """A body's pose over F frames, as fitted from its markers.

    Attributes
    ----------
    R : ndarray, shape (F, 3, 3)
        ``R_G_body``: the body's axes in the lab G; NaN where the frame has no pose.
    t : ndarray, shape (F, 3)
        ``t_G_body``: the body's origin in G, mm.
    rms_mm : ndarray, shape (F,)
        RMS residual of the fit.
    n_visible : ndarray of int, shape (F,)
        Markers visible in each frame.
    degenerate : ndarray of bool, shape (F,)
        Enough markers were visible, but collinear.
    n_markers : int
        Markers the body has.
    distance_mm : ndarray, shape (F,) or None
        The largest difference between an observed inter-marker distance and the body's (visible pairs):
        a swapped or stuck marker shows here even when a flipped fit keeps the residual small.
    jump_deg : ndarray, shape (F,) or None
        How far the frame's rotation jumps away from both neighbouring frames, degrees
        (:func:`~ankle_kin.geometry.rotations.rotation_jump`; NaN where not judged): a one-frame glitch (a
        marker that jumps, two markers swapped) shows here even when the geometry still fits.

    Examples
    --------
    >>> trial = ak.read_trial("sample_data/walk_01.c3d")
    >>> foot = ak.model.RigidBody.from_trials("foot", ["FT1", "FT2", "FT3"], [trial])
    >>> pose = foot.pose(trial)
    >>> pose.R.shape, pose.t.shape, int(pose.ok.sum())     # no pose where a foot marker is missing
    ((400, 3, 3), (400, 3), 388)
    """

    R: np.ndarray
    t: np.ndarray
    rms_mm: np.ndarray
    n_visible: np.ndarray
    degenerate: np.ndarray
    n_markers: int
    distance_mm: np.ndarray | None = None
    jump_deg: np.ndarray | None = None

    @cached_property
    def ok(self) -> np.ndarray:
        """(F,) bool: the frame has a pose (fit_rigid NaNs whole failed frames)."""
        return np.isfinite(self.rms_mm) & np.isfinite(self.R[:, 0, 0])

    def trusted(self, max_residual_mm: float = DEFAULTS.max_residual_mm,
                max_jump_deg: float = DEFAULTS.max_jump_deg) -> np.ndarray:
        """(F,) bool: the frame has a pose whose fit residual is at most ``max_residual_mm`` (beyond it the
        cluster no longer matches its geometry: stuck, swapped or loose markers) and that does not jump away
        from both its neighbours by more than ``max_jump_deg``."""
        with np.errstate(invalid="ignore"):
            return self.ok & ~self._misfit(max_residual_mm) & ~self._jumps(max_jump_deg)

    def _misfit(self, limit: float) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            bad = self.rms_mm > limit
            if self.distance_mm is not None:
                bad |= self.distance_mm > limit
        return bad

    def _jumps(self, limit: float) -> np.ndarray:
        if self.jump_deg is None:
            return np.zeros(len(self.rms_mm), dtype=bool)
        with np.errstate(invalid="ignore"):
            return self.jump_deg > limit

    def codes(self, max_residual_mm: float = DEFAULTS.max_residual_mm,
              max_jump_deg: float = DEFAULTS.max_jump_deg) -> np.ndarray:
        """Why each frame has no trusted pose: OK, FEW0..FEW2 (0-2 markers visible), COLLINEAR, FAILED, MISFIT
        (residual above ``max_residual_mm``) or JUMP (away from both neighbours by more than ``max_jump_deg``);
        (F,) int8."""
        code = np.where(self.ok, OK, FAILED).astype(np.int8)
        code[self.ok & self._jumps(max_jump_deg)] = JUMP
        code[self.ok & self._misfit(max_residual_mm)] = MISFIT
        few = self.n_visible < 3
        code[few] = FEW0 + self.n_visible[few]
        code[self.degenerate] = COLLINEAR
        return code


def status_text(role: str, code: int, n_markers: int, fit: str,
                max_residual_mm: float = DEFAULTS.max_residual_mm, max_jump_deg: float = DEFAULTS.max_jump_deg) -> str:
    """The words for one body's status code; ``""`` when the body is fitted."""
    if code == OK:
        return ""
    if code == JUMP:
        return (f"{role}: pose jumps away from both neighbouring frames (by more than {max_jump_deg:g} deg; a "
                "marker that jumps for one frame, or swapped markers)")
    if code == MISFIT:
        return (f"{role}: markers do not match the body's geometry (fit residual or a marker distance off by more "
                f"than {max_residual_mm:g} mm)")
    if code == COLLINEAR:
        return f"{role}: visible markers collinear"
    if code == FAILED:
        return (f"{role}: one of the first three markers missing (fit: eq1)" if fit == "eq1"
                else f"{role}: observed markers collinear")
    return f"{role}: {code - FEW0} of {n_markers} markers visible"
