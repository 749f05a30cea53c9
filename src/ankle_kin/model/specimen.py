"""The method for one specimen, file-free: bodies, virtual points, V and the neutral, and the per-frame angles
of any trial (the paper's steps 1-4; the symbols are mapped in :mod:`ankle_kin.model`)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from ..errors import AnkleKinWarning, DegenerateGeometryError
from ..geometry.rotations import polar_rotation
from ..table import Categorical, Table
from ..trial import Trial
from .angles import ANGLE_COLUMNS, _net_angles, decompose
from .body import RigidBody
from .neutral import Neutral, neutral_in_trial
from .points import VirtualPoint
from .pose import OK, status_text
from .virtual import origin_fraction, virtual_frame

GIMBAL_WARN_DEG = 5.0
TRIAL_CHUNK = 16384  # frames per pass over a trial: bounds the memory of long trials
TABLE_COLUMNS = ["frame", "time_s", *ANGLE_COLUMNS, "reference_rms_mm", "moving_rms_mm", "reference_markers",
                 "moving_markers", "reference_filled", "moving_filled", "status"]
NO_NEUTRAL = "no neutral: no frame with both bodies visible"

NeutralRule = Union[Neutral, str, int]  # a fixed Neutral, "first", or a source frame number


@dataclass
class TrialAngles:
    """One trial's result: the per-frame table, the neutral used, and the sum of ``R_net_V`` over its ``n_valid``
    reported frames (for the trial's mean pose)."""

    table: Table
    neutral: Neutral | None
    R_net_sum: np.ndarray
    n_valid: int


@dataclass
class Specimen:
    """Everything the method fixes for one specimen before any trial is computed.

    Build it with :meth:`build` (which checks the points and warns); then :meth:`angles` gives any trial's
    per-frame table.

    Attributes
    ----------
    reference, moving : RigidBody
        Segment A (carries V) and segment B.
    points : dict of str to VirtualPoint
        ``P``, ``Q``, ``R`` in A.
    O_A : ndarray, shape (3,)
        V's origin in A (eqs. 2-4).
    R_A_V : ndarray, shape (3, 3)
        V's axes in A (eq. 5).
    neutral : Neutral, "first" or int
        A fixed neutral (e.g. a static trial's mean pose), or the rule that picks one frame in each trial.
    fit : str
        ``svd`` or ``eq1`` (see :meth:`RigidBody.fit`).
    net_rotation : str
        ``relative`` (B relative to A) or ``paper`` (the paper's global form).
    warn_residual_mm : float
        Fit residual above which a trial gets a warning.
    probe : RigidBody or None
        The probe that digitized the points (kept for the record).
    """

    reference: RigidBody
    moving: RigidBody
    points: dict[str, VirtualPoint]
    O_A: np.ndarray
    R_A_V: np.ndarray
    neutral: NeutralRule = "first"
    fit: str = "svd"
    net_rotation: str = "relative"
    warn_residual_mm: float = 1.0
    probe: RigidBody | None = None

    @classmethod
    def build(cls, reference: RigidBody, moving: RigidBody, points: dict[str, VirtualPoint],
              neutral: NeutralRule = "first", *, fit: str = "svd", net_rotation: str = "relative",
              warn_residual_mm: float = 1.0, probe: RigidBody | None = None,
              label: str = "specimen") -> "Specimen":
        """V from the points (eqs. 2-5), with the checks; ``label`` starts the messages.

        Raises
        ------
        DegenerateGeometryError
            P = Q, or R on line PQ.
        """
        P, Q, R = (points[k].xyz_A_mm for k in "PQR")
        try:
            O_A, R_A_V = virtual_frame(P, Q, R)
        except DegenerateGeometryError as err:
            raise DegenerateGeometryError(f"{label}: {err}") from err
        frac = origin_fraction(P, Q, O_A)
        if not 0.0 <= frac <= 1.0:
            warnings.warn(AnkleKinWarning(
                f"{label}: the origin O of V lies outside segment PQ (at {frac:.2f} of the way from P to Q); "
                "R is not between the malleoli: check the digitization of P, Q and R"), stacklevel=2)
        return cls(reference, moving, points, O_A, R_A_V, neutral, fit, net_rotation, warn_residual_mm, probe)

    @property
    def O_fraction(self) -> float:
        """Where O lies along P -> Q (0 at P, 1 at Q)."""
        return origin_fraction(self.points["P"].xyz_A_mm, self.points["Q"].xyz_A_mm, self.O_A)

    def poses(self, trial: Trial):
        """The reference's and the moving body's :class:`~ankle_kin.model.pose.Pose` in every frame."""
        return self.reference.pose(trial, self.fit), self.moving.pose(trial, self.fit)

    def neutral_for(self, trial: Trial) -> Neutral | None:
        """The neutral that :meth:`angles` uses for ``trial`` (None: no frame qualifies)."""
        if isinstance(self.neutral, Neutral):
            return self.neutral
        return neutral_in_trial(trial, self.reference, self.moving, self.neutral, self.fit)

    def angles(self, trial: Trial) -> TrialAngles:
        """Per-frame angles and quality of one trial (the output table, :data:`TABLE_COLUMNS`).

        Computed in chunks of frames, vectorized within each; a frame without both poses (or, with
        ``net_rotation: paper``, without B's) has empty angles and a status saying why.
        """
        A_body, B_body = self.reference, self.moving
        cols_A, cols_B = A_body.columns(trial), B_body.columns(trial)
        neutral = self.neutral_for(trial)
        F = trial.n_frames
        out = {c: np.full(F, np.nan) for c in ANGLE_COLUMNS + ("reference_rms_mm", "moving_rms_mm")}
        n_A, n_B = np.zeros(F, np.int16), np.zeros(F, np.int16)
        code_A, code_B = np.zeros(F, np.int8), np.zeros(F, np.int8)
        fill_A, fill_B = np.zeros(F, np.int16), np.zeros(F, np.int16)
        R_sum, n_valid = np.zeros((3, 3)), 0
        paper = self.net_rotation == "paper"
        if neutral is not None:
            R_V_B0 = self.R_A_V.T @ neutral.R_A_B
        for start in range(0, F, TRIAL_CHUNK):
            sl = slice(start, min(start + TRIAL_CHUNK, F))
            A = A_body.fit(trial.xyz[sl][:, cols_A], self.fit)
            B = B_body.fit(trial.xyz[sl][:, cols_B], self.fit)
            out["reference_rms_mm"][sl], out["moving_rms_mm"][sl] = A.rms_mm, B.rms_mm
            if trial.filled is not None:
                fill_A[sl], fill_B[sl] = trial.filled[sl][:, cols_A].sum(axis=1), trial.filled[sl][:, cols_B].sum(axis=1)
            n_A[sl], n_B[sl] = A.n_visible, B.n_visible
            code_A[sl], code_B[sl] = A.codes(), B.codes()
            if neutral is None:
                continue
            if paper:  # R_V_B0 (R_G_B0^T R_G_B) R_V_B0^T: the paper's global form
                columns, R_chunk, n = _net_angles(neutral.R_G_B, B.R, R_V_B0.T, R_V_B0, B.ok)
            else:  # R_A_V^T (R_G_A^T R_G_B) R_V_B0^T
                columns, R_chunk, n = _net_angles(A.R, B.R, self.R_A_V, R_V_B0, A.ok & B.ok)
            for name, v in columns.items():
                out[name][sl] = v
            R_sum += R_chunk
            n_valid += n
        if paper:
            code_A[:] = OK  # the paper's form does not need the reference body in each frame
        status = self._status(code_A, code_B, len(cols_A), len(cols_B), neutral is not None)
        table = Table({
            "frame": trial.frames.astype(np.int64), "time_s": trial.time_s,
            **{c: out[c] for c in ANGLE_COLUMNS},
            "reference_rms_mm": out["reference_rms_mm"], "moving_rms_mm": out["moving_rms_mm"],
            "reference_markers": n_A, "moving_markers": n_B, "reference_filled": fill_A, "moving_filled": fill_B,
            "status": status,
        })
        self._warn(trial, out)
        return TrialAngles(table, neutral, R_sum, n_valid)

    def _status(self, code_A, code_B, n_A: int, n_B: int, has_neutral: bool) -> Categorical:
        combined = code_A.astype(np.int16) * 8 + code_B
        uniq, inverse = np.unique(combined, return_inverse=True)
        texts = []
        for u in uniq:  # a loop over the few distinct statuses, not over frames
            parts = [status_text("reference", int(u) // 8, n_A, self.fit), status_text("moving", int(u) % 8, n_B, self.fit)]
            texts.append("; ".join(p for p in parts if p) or "ok")
        if not has_neutral:
            texts = [NO_NEUTRAL for _ in texts]
        return Categorical(inverse.reshape(-1).astype(np.int32), texts)

    def _warn(self, trial: Trial, out: dict) -> None:
        with np.errstate(invalid="ignore"):
            near = np.abs(np.abs(out["beta_deg"]) - 90.0) < GIMBAL_WARN_DEG
        if near.any():
            warnings.warn(AnkleKinWarning(
                f"{trial.source}: beta is within {GIMBAL_WARN_DEG:g} deg of +-90 in {int(near.sum())} frames (gimbal "
                "lock): alpha and gamma are ill-defined there; theta stays valid"), stacklevel=3)
        for role in ("reference", "moving"):
            rms = out[f"{role}_rms_mm"]
            with np.errstate(invalid="ignore"):
                big = rms > self.warn_residual_mm
            if big.any():
                warnings.warn(AnkleKinWarning(
                    f"{trial.source}: {role} body fit residual above {self.warn_residual_mm:g} mm in {int(big.sum())} "
                    f"frames (max {np.nanmax(rms):.2f} mm): loose cluster or swapped markers?"), stacklevel=3)

    def summary(self, results: dict[str, TrialAngles], nominal_deg: dict[str, float] | None = None) -> Table:
        """One row per trial: the angles of the trial's mean pose (a rotation mean over valid frames, relative to
        neutral), their per-frame SDs, mean fit residuals, and the spread of each digitization.

        This is the number a static-position experiment reports; a mean of per-frame theta is biased near 0.
        """
        rows = []
        for name, res in results.items():
            t = res.table
            valid = ~np.isnan(t["theta_deg"])
            row: dict[str, Any] = {"trial": name, "frames": len(t), "valid_frac": float(valid.mean()) if len(t) else 0.0}
            if nominal_deg:
                row["nominal_deg"] = nominal_deg.get(name, np.nan)
            n = res.n_valid
            mean = decompose(polar_rotation(res.R_net_sum / n)[None]) if n else None
            for k in ("alpha", "beta", "gamma", "theta"):
                row[f"{k}_deg"] = float(np.degrees(mean[k][0])) if n else np.nan
            for k in ("alpha", "beta", "gamma", "theta"):
                col = t[f"{k}_deg"][valid]
                row[f"{k}_sd_deg"] = float(np.std(col, ddof=1)) if len(col) > 1 else np.nan
            for k in ("reference_rms_mm", "moving_rms_mm"):
                col = t[k][valid]
                row[k] = float(np.mean(col)) if len(col) else np.nan
            for p in "PQR":
                v = self.points[p].spread_rms_mm
                row[f"{p}_spread_mm"] = np.nan if v is None else v
            rows.append(row)
        return Table.from_rows(rows)
