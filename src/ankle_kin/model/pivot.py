"""Pivot calibration of a digitizing probe: the tip rests in a divot while the probe sweeps a cone, so in
every frame ``R_G_P p_tip + t_G_P = p_pivot``; both unknown points follow by linear least squares."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import AnkleKinError, AnkleKinWarning
from ..trial import Trial
from .body import RigidBody
from .defaults import DEFAULTS

MIN_SWEEP_DEG = 10.0  # below this the tip's position along the probe is poorly determined
MAX_TIP_SD_MM = 0.5


@dataclass
class PivotResult:
    """The tip in the probe's eq. 1 frame and the pivot point in the lab, with the fit's quality.

    Attributes
    ----------
    tip_mm : ndarray, shape (3,)
        What ``probe.tip`` wants.
    pivot_G_mm : ndarray, shape (3,)
    rms_mm : float
        RMS distance of the per-frame tip from the pivot point.
    sweep_deg : float
        95th percentile of the tilt of the line pivot -> probe centroid from its mean direction.
    tip_sd_mm : ndarray, shape (3,)
        Standard errors of ``tip_mm`` from the fit.
    frames_used : int

    Examples
    --------
    >>> import numpy as np
    >>> narrow = ak.PivotResult(tip_mm=np.array([27.7, 136.1, 7.9]), pivot_G_mm=np.zeros(3), rms_mm=0.2,
    ...                         sweep_deg=4.0, tip_sd_mm=np.full(3, 0.1), frames_used=50)
    >>> print(narrow.doubt)                               # a tip its own checks do not trust
    pivot sweep too small to trust the tip (the probe tilts 4.0 deg, tip standard error up to 0.10 mm;
    want >= 10 deg and <= 0.5 mm)
    """

    tip_mm: np.ndarray
    pivot_G_mm: np.ndarray
    rms_mm: float
    sweep_deg: float
    tip_sd_mm: np.ndarray
    frames_used: int

    @property
    def doubt(self) -> str | None:
        """Why the fit's own checks do not trust the tip (a sweep under ``MIN_SWEEP_DEG``, a standard error over
        ``MAX_TIP_SD_MM``), or None."""
        worst = float(np.max(self.tip_sd_mm))
        if self.sweep_deg >= MIN_SWEEP_DEG and worst <= MAX_TIP_SD_MM:  # (NaN fails both)
            return None
        what = ("pivot sweep too small to trust the tip" if not self.sweep_deg >= MIN_SWEEP_DEG else
                "pivot does not pin the tip down (as a swing in one plane, or markers noisy for the sweep, leave it)")
        return (f"{what} (the probe tilts {self.sweep_deg:.1f} deg, tip standard "
                f"error up to {worst:.2f} mm; want >= {MIN_SWEEP_DEG:g} deg and <= {MAX_TIP_SD_MM:g} mm)")

    def as_record(self) -> dict:
        return {"tip_mm": self.tip_mm, "rms_mm": self.rms_mm, "sweep_deg": self.sweep_deg,
                "tip_sd_mm": self.tip_sd_mm, "frames_used": self.frames_used, "pivot_G_mm": self.pivot_G_mm}


def pivot_calibration(trial: Trial, probe: RigidBody, fit: str = DEFAULTS.fit, strict: bool = False) -> PivotResult:
    """Least-squares pivot calibration over the frames of ``trial`` where the probe is fitted.

    A tip its own checks do not trust (:attr:`PivotResult.doubt`: the sweep under 10 deg or the tip's standard
    error over 0.5 mm) is a warning (AnkleKinWarning), or with ``strict`` an error (a session's ``tip_from``,
    whose tip every digitized point and so every angle depends on).

    Parameters
    ----------
    trial : Trial
        The probe pivoting about its tip, which stays still.
    probe : RigidBody
    fit : {'svd', 'eq1'}
    strict : bool
        An untrusted tip is an error, not a warning.

    Returns
    -------
    PivotResult

    Raises
    ------
    AnkleKinError
        Fewer than 3 frames with the probe fitted; with ``strict``, a tip that is not trusted.

    Examples
    --------
    >>> import numpy as np
    >>> from pathlib import Path
    >>> probe_local = np.array([[0.0, 0, 0], [60, 0, 0], [20, 0, -40]])    # PR1..PR3 in the probe's eq. 1 frame
    >>> tip = np.array([27.7, 136.1, 7.9])
    >>> rng = np.random.default_rng(0)
    >>> R = ak.model.euler2mat(rng.normal(0, 0.4, (50, 3)), "xyz")         # 50 frames pivoting about the tip
    >>> xyz = np.einsum("fij,mj->fmi", R, probe_local - tip) + [100.0, 200.0, 300.0]
    >>> trial = ak.Trial(["PR1", "PR2", "PR3"], xyz, np.arange(1, 51), 100.0, Path("pivot.c3d"))
    >>> probe = ak.model.RigidBody.from_trials("probe", ["PR1", "PR2", "PR3"], [trial])
    >>> result = ak.pivot_calibration(trial, probe)
    >>> np.round(result.tip_mm, 6).tolist(), np.round(result.pivot_G_mm, 6).tolist()
    ([27.7, 136.1, 7.9], [100.0, 200.0, 300.0])
    """
    pose = probe.pose(trial, fit)
    R, t = pose.R[pose.ok], pose.t[pose.ok]
    F = len(R)
    if F < 3:
        raise AnkleKinError(f"{trial.source}: pivot calibration needs frames with the probe {probe.name!r} fitted; "
                            f"{F} found; record the pivot trial with all its markers in view")
    # normal equations of [R_i, -I] [tip; pivot] = -t_i, summed over frames (6 x 6)
    N = np.zeros((6, 6))
    N[:3, :3] = F * np.eye(3)
    N[3:, 3:] = F * np.eye(3)
    N[:3, 3:] = -R.sum(axis=0).T
    N[3:, :3] = -R.sum(axis=0)
    rhs = np.concatenate([-np.einsum("fji,fj->i", R, t), t.sum(axis=0)])
    x = np.linalg.lstsq(N, rhs, rcond=None)[0]
    tip, pivot = x[:3], x[3:]
    resid = np.einsum("fij,j->fi", R, tip) + t - pivot
    rms = float(np.sqrt((resid**2).sum(axis=1).mean()))
    dof = max(3 * F - 6, 1)
    sigma2 = float((resid**2).sum()) / dof
    with np.errstate(invalid="ignore", divide="ignore"):
        tip_sd = np.sqrt(np.maximum(np.diag(np.linalg.pinv(N))[:3] * sigma2, 0.0))
    # the sweep: how far the line pivot -> probe centroid tilts from its mean (spinning about it does not count)
    u = np.einsum("fij,j->fi", R, probe.geometry_mm.mean(axis=0)) + t - pivot
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    mean_u = u.mean(axis=0) / np.linalg.norm(u.mean(axis=0))
    tilt = np.arccos(np.clip(u @ mean_u, -1.0, 1.0))
    sweep = float(np.degrees(np.percentile(tilt, 95)))
    result = PivotResult(tip, pivot, rms, sweep, tip_sd, F)
    doubt = result.doubt
    if doubt is not None and strict:
        raise AnkleKinError(f"{trial.source}: {doubt}, so the session's probe.tip_from cannot be used; record the "
                            "pivot again sweeping a wider cone, or give the tip as probe: {body: ..., tip: [x, y, z]}")
    if doubt is not None:
        warnings.warn(AnkleKinWarning(f"{trial.source}: {doubt}; record the pivot again, sweeping a wider cone"),
                      stacklevel=2)
    return result
