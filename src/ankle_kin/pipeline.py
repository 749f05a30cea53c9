"""Session -> per-trial tables and a run record. No printing, no exit codes: that is the CLI's job.

Data flow: readers -> body poses (geometry) -> virtual points, V, neutral (model) -> per-frame
angles -> tables -> writers.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import platform
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .config import PointSpec, Session
from .errors import AnkleKinError, AnkleKinWarning, ConfigError, DegenerateGeometryError, TrialReadError
from .geometry.frames import GEOMETRY_MAX_FRAMES, evenly_spaced, fit_eq1, fit_rigid, geometric_median, reference_geometry
from .geometry.rotations import mean_rotation
from .model.angles import decompose
from .model.virtual import origin_fraction, virtual_frame
from .table import Categorical, Table
from .trial import Trial

GIMBAL_WARN_DEG = 5.0
TABLE_COLUMNS = [
    "frame", "time_s", "alpha_deg", "beta_deg", "gamma_deg", "theta_deg", "axis_x", "axis_y", "axis_z",
    "reference_rms_mm", "moving_rms_mm", "reference_markers", "moving_markers", "reference_filled",
    "moving_filled", "status",
]


# Status codes of one body in one frame; a row's status joins the reference's and the moving body's.
OK, FEW0, FEW1, FEW2, COLLINEAR, FAILED = range(6)


@dataclass
class Pose:
    """A body's pose over frames: ``R_G_body`` (F, 3, 3), ``t_G_body`` (F, 3), quality (F,)."""

    R: np.ndarray
    t: np.ndarray
    rms_mm: np.ndarray
    n_visible: np.ndarray
    degenerate: np.ndarray
    n_markers: int

    @cached_property
    def ok(self) -> np.ndarray:
        return np.isfinite(self.rms_mm) & np.isfinite(self.R[:, 0, 0])  # fit_rigid NaNs whole failed frames

    @cached_property
    def R_T(self) -> np.ndarray:
        """The rotations frames-last and contiguous, (3, 3, F), for the kernels."""
        return np.ascontiguousarray(self.R.transpose(1, 2, 0))

    def codes(self) -> np.ndarray:
        """Why each frame has no pose: OK, FEW0..FEW2 (0-2 markers visible), COLLINEAR or FAILED; (F,) int8."""
        code = np.where(self.ok, OK, FAILED).astype(np.int8)
        few = self.n_visible < 3
        code[few] = FEW0 + self.n_visible[few]
        code[self.degenerate] = COLLINEAR
        return code


def _status_text(role: str, code: int, n_markers: int, fit: str) -> str:
    if code == OK:
        return ""
    if code == COLLINEAR:
        return f"{role}: visible markers collinear"
    if code == FAILED:
        return (f"{role}: one of the first three markers missing (fit: eq1)" if fit == "eq1"
                else f"{role}: observed markers collinear")
    return f"{role}: {code - FEW0} of {n_markers} markers visible"


@dataclass
class RunResult:
    """What a run computed. ``columns``/``summary_table``: the raw tables; ``tables``/``summary``: pandas
    views of them (pandas is imported only when these are used)."""

    columns: dict[str, Table]  # trial stem -> per-frame table
    record: dict[str, Any]
    summary_table: Table | None = None
    warnings: list[str] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)
    _pandas: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def tables(self) -> dict[str, Any]:
        if "tables" not in self._pandas:
            self._pandas["tables"] = {k: t.to_pandas() for k, t in self.columns.items()}
        return self._pandas["tables"]

    @property
    def summary(self):
        if "summary" not in self._pandas:
            self._pandas["summary"] = self.summary_table.to_pandas()
        return self._pandas["summary"]


class _Trials:
    """Reads each trial file once."""

    def __init__(self, session: Session):
        self.session = session
        self._cache: dict[Path, Trial] = {}
        self.keep = {m for labels in session.rigid_bodies.values() for m in labels}
        self.keep |= {spec.marker for spec in session.virtual_points.values() if spec.marker}

    def get(self, path: Path) -> Trial:
        if path not in self._cache:
            from .io import read_trial

            s = self.session
            trial = read_trial(path, units=s.units, rate_hz=s.rate_hz, keep=self.keep,
                               marker_names=s.trial_marker_names.get(path, s.marker_names),
                               zeros_are_missing=s.zeros_are_missing)
            if s.gap_fill_max_frames or s.lowpass_hz:
                from . import processing

                try:
                    trial = processing.apply(trial, s.gap_fill_max_frames, s.lowpass_hz)
                except ValueError as err:
                    raise ConfigError(f"{s.path}: at key processing: {err}; lower the cutoff") from err
            self._cache[path] = trial
        return self._cache[path]


class _Model:
    """The session's bodies and fits; computes poses for any trial."""

    def __init__(self, session: Session, trials: _Trials):
        self.s = session
        self.trials = trials
        self.geometry: dict[str, np.ndarray] = {}
        self.geometry_source: dict[str, str] = {}

    def geometry_trials(self, body: str) -> list[Path]:
        s = self.s
        if body == s.probe_body:
            paths = [spec.trial for spec in s.virtual_points.values() if spec.kind == "digitize"]
            if paths:
                return list(dict.fromkeys(paths))
        if s.geometry_trial is not None:
            return [s.geometry_trial]
        if s.neutral.kind == "trial":
            return [s.neutral.trial]
        return [s.trials[0]]

    def body_geometry(self, body: str) -> np.ndarray:
        if body not in self.geometry and body in self.s.rig_files:
            from .io.ndi_binary import read_rig

            rig = self.s.rig_files[body]
            p_rig = read_rig(rig)
            if len(p_rig) != len(self.s.rigid_bodies[body]):
                raise ConfigError(f"{rig}: the rigid-body file defines {len(p_rig)} markers but rigid_bodies.{body} "
                                  f"lists {len(self.s.rigid_bodies[body])}; list them in the file's order")
            self.geometry[body] = reference_geometry(p_rig[None], body, str(rig))
            self.geometry_source[body] = [str(rig)]
        if body not in self.geometry:
            paths = self.geometry_trials(body)
            labels = self.s.rigid_bodies[body]
            parts = []
            for p in paths:  # only the frames that show the whole cluster, at most GEOMETRY_MAX_FRAMES of them
                trial = self.trials.get(p)
                cols = [trial.marker_index(m) for m in labels]
                full = np.ones(trial.n_frames, dtype=bool)
                for c in cols:
                    full &= np.isfinite(trial.xyz[:, c, 0]) & np.isfinite(trial.xyz[:, c, 1]) & np.isfinite(trial.xyz[:, c, 2])
                parts.append(trial.xyz[evenly_spaced(full, GEOMETRY_MAX_FRAMES)][:, cols])
            xyz = np.concatenate(parts, axis=0) if parts else np.zeros((0, len(labels), 3))
            self.geometry[body] = reference_geometry(xyz, body, ", ".join(str(p) for p in paths))
            self.geometry_source[body] = [str(p) for p in paths]
        return self.geometry[body]

    def pose(self, trial: Trial, body: str) -> Pose:
        return self.fit(trial.markers(self.s.rigid_bodies[body]), body)

    def fit(self, xyz_G: np.ndarray, body: str) -> Pose:
        """Pose of ``body`` from its markers' positions, shape (F, M, 3)."""
        fit = fit_eq1 if self.s.fit == "eq1" else fit_rigid
        R, t, rms, n, degenerate = fit(self.body_geometry(body), xyz_G)
        return Pose(R, t, rms, n, degenerate, xyz_G.shape[1])


def _to_A(pose_A: Pose, p_G: np.ndarray) -> np.ndarray:
    """p_A = R_G_A^T (p_G - t_G_A), per frame. The paper's ^A P = ^G P - ^G A forgets R_G_A^T."""
    return np.einsum("fji,fj->fi", pose_A.R, p_G - pose_A.t)


def _reduce_point(name: str, spec: PointSpec, p_A: np.ndarray, what: str) -> dict[str, Any]:
    ok = np.isfinite(p_A).all(axis=1)
    if not ok.any():
        raise AnkleKinError(
            f"{spec.trial}: virtual point {name}: {what} and the reference body are never visible together, "
            "so the point cannot be located; record the digitization again with both in view"
        )
    median = geometric_median(p_A[ok])  # robust, and independent of how A's frame is chosen
    dist = np.linalg.norm(p_A[ok] - median, axis=1)
    return {
        "source": spec.kind, "trial": str(spec.trial), "marker": spec.marker, "xyz_A_mm": median,
        "frames_used": int(ok.sum()), "frames": int(len(ok)),
        "spread_rms_mm": float(np.sqrt(np.mean(dist**2))), "spread_max_mm": float(dist.max()),
    }


def _virtual_points(s: Session, model: _Model, trials: _Trials) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for name, spec in s.virtual_points.items():
        if spec.kind == "fixed":
            out[name] = {"source": "fixed", "xyz_A_mm": np.asarray(spec.xyz, float)}
            continue
        trial = trials.get(spec.trial)
        pose_A = model.pose(trial, s.reference)
        if spec.kind == "digitize":
            pose_P = model.pose(trial, s.probe_body)
            tip_G = np.einsum("fij,j->fi", pose_P.R, np.asarray(s.probe_tip, float)) + pose_P.t
            info = _reduce_point(name, spec, _to_A(pose_A, tip_G), f"the probe {s.probe_body!r} (all markers)")
        else:
            p_G = trial.markers([spec.marker])[:, 0, :]
            info = _reduce_point(name, spec, _to_A(pose_A, p_G), f"marker {spec.marker!r}")
        if info["spread_rms_mm"] > s.warn_tip_spread_mm:
            warnings.warn(AnkleKinWarning(
                f"{spec.trial}: virtual point {name} is unsteady over the trial (RMS spread "
                f"{info['spread_rms_mm']:.2f} mm > {s.warn_tip_spread_mm:g} mm); check the digitization"
            ), stacklevel=2)
        out[name] = info
    return out


def _neutral(s: Session, model: _Model, trials: _Trials, R_A_V: np.ndarray) -> dict[str, Any] | None:
    """The mean neutral pose of a static trial, or None when the neutral is chosen per trial."""
    if s.neutral.kind != "trial":
        return None
    trial = trials.get(s.neutral.trial)
    A, B = model.pose(trial, s.reference), model.pose(trial, s.moving)
    ok = A.ok & B.ok
    if not ok.any():
        raise AnkleKinError(
            f"{s.neutral.trial}: the neutral trial has no frame where both {s.reference!r} and {s.moving!r} "
            "are fitted; use another static trial or `neutral: first`"
        )
    R_A_B = np.swapaxes(A.R[ok], -1, -2) @ B.R[ok]
    R_A_B0 = mean_rotation(R_A_B)
    return {
        "kind": "trial", "trial": str(s.neutral.trial), "frames_used": int(ok.sum()),
        "R_A_B": R_A_B0, "R_V_B": R_A_V.T @ R_A_B0, "R_G_B": mean_rotation(B.R[ok]),
    }


TRIAL_CHUNK = 16384  # frames per pass over a trial: bounds the memory of long trials


def _neutral_in_trial(s: Session, model: "_Model", trial: Trial, cols_A, cols_B, R_A_V: np.ndarray):
    """The neutral of ``neutral: first`` or ``{frame: N}`` in one trial, or None when no frame qualifies."""
    spec = s.neutral
    if spec.kind == "first":  # windows of growing length: usually the first few frames settle it
        starts = [0, 64] + list(range(4096, max(trial.n_frames, 4096), TRIAL_CHUNK))
        for start, stop in zip(starts, starts[1:] + [trial.n_frames]):
            if start >= trial.n_frames:
                return None
            sl = slice(start, stop)
            A, B = model.fit(trial.xyz[sl][:, cols_A], s.reference), model.fit(trial.xyz[sl][:, cols_B], s.moving)
            ok = np.flatnonzero(A.ok & B.ok)
            if len(ok):
                i = int(ok[0])
                break
        else:
            return None
    else:
        hits = np.flatnonzero(trial.frames == spec.frame)
        if not len(hits):
            held = f"frames {trial.frames[0]} to {trial.frames[-1]}" if trial.n_frames else "no frames"
            raise AnkleKinError(
                f"{trial.source}: neutral frame {spec.frame} is not in the trial ({held}); "
                "choose a frame number from the output's frame column"
            )
        sl = slice(int(hits[0]), int(hits[0]) + 1)
        A, B = model.fit(trial.xyz[sl][:, cols_A], s.reference), model.fit(trial.xyz[sl][:, cols_B], s.moving)
        i = 0
        if not (A.ok & B.ok)[0]:
            raise AnkleKinError(
                f"{trial.source}: at the neutral frame {spec.frame} a body cannot be fitted; choose a frame where "
                "both bodies are visible"
            )
    R_A_B0 = A.R[i].T @ B.R[i]
    return {"kind": spec.kind, "frame": int(trial.frames[sl][i]), "R_A_B": R_A_B0, "R_V_B": R_A_V.T @ R_A_B0,
            "R_G_B": B.R[i]}


ANGLE_COLUMNS = ["alpha_deg", "beta_deg", "gamma_deg", "theta_deg", "axis_x", "axis_y", "axis_z"]


def trial_table(s: Session, model: "_Model", trial: Trial, R_A_V: np.ndarray, neutral: dict | None):
    """Per-frame angles and quality of one trial, in chunks of frames.

    Returns the :class:`Table`, the neutral used, and ``(sum of R_net_V over valid frames, their count)``
    for the trial's mean pose.
    """
    from .geometry.kernels import angles_T, net_rotation_T

    cols_A = [trial.marker_index(m) for m in s.rigid_bodies[s.reference]]
    cols_B = [trial.marker_index(m) for m in s.rigid_bodies[s.moving]]
    if neutral is None:
        neutral = _neutral_in_trial(s, model, trial, cols_A, cols_B, R_A_V)
    F = trial.n_frames
    out = {c: np.full(F, np.nan) for c in ANGLE_COLUMNS + ["reference_rms_mm", "moving_rms_mm"]}
    n_A, n_B = np.zeros(F, np.int16), np.zeros(F, np.int16)
    code_A, code_B = np.zeros(F, np.int8), np.zeros(F, np.int8)
    fill_A, fill_B = np.zeros(F, np.int16), np.zeros(F, np.int16)
    R_sum, n_valid = np.zeros((3, 3)), 0
    paper = s.net_rotation == "paper"
    for start in range(0, F, TRIAL_CHUNK):
        sl = slice(start, min(start + TRIAL_CHUNK, F))
        A = model.fit(trial.xyz[sl][:, cols_A], s.reference)
        B = model.fit(trial.xyz[sl][:, cols_B], s.moving)
        out["reference_rms_mm"][sl], out["moving_rms_mm"][sl] = A.rms_mm, B.rms_mm
        if trial.filled is not None:
            fill_A[sl], fill_B[sl] = trial.filled[sl][:, cols_A].sum(axis=1), trial.filled[sl][:, cols_B].sum(axis=1)
        n_A[sl], n_B[sl] = A.n_visible, B.n_visible
        code_A[sl], code_B[sl] = A.codes(), B.codes()
        if neutral is None:
            continue
        R_G_B = B.R_T
        if paper:  # R_V_B0 (R_G_B0^T R_G_B) R_V_B0^T: the paper's global form
            R_net = net_rotation_T(neutral["R_G_B"], R_G_B, neutral["R_V_B"].T, neutral["R_V_B"])
            valid = B.ok
        else:  # R_A_V^T (R_G_A^T R_G_B) R_V_B0^T
            R_net = net_rotation_T(A.R_T, R_G_B, R_A_V, neutral["R_V_B"])
            valid = A.ok & B.ok
        alpha, beta, gamma, theta, axis = angles_T(R_net)
        valid = valid & np.isfinite(theta)
        for name, v in zip(ANGLE_COLUMNS, (alpha, beta, gamma, theta, axis[0], axis[1], axis[2])):
            out[name][sl] = np.where(valid, np.degrees(v) if name.endswith("_deg") else v, np.nan)
        R_sum += np.array([[np.sum(R_net[i][j][valid]) for j in range(3)] for i in range(3)])
        n_valid += int(valid.sum())
    if paper:
        code_A[:] = OK  # the paper's form does not need the reference body in each frame
    combined = code_A.astype(np.int16) * 8 + code_B
    uniq, inverse = np.unique(combined, return_inverse=True)
    texts = []
    for u in uniq:  # a loop over the few distinct statuses, not over frames
        parts = [_status_text("reference", int(u) // 8, len(cols_A), s.fit),
                 _status_text("moving", int(u) % 8, len(cols_B), s.fit)]
        texts.append("; ".join(p for p in parts if p) or "ok")
    if neutral is None:
        texts = ["no neutral: no frame with both bodies visible" for _ in texts]
    status = Categorical(inverse.reshape(-1).astype(np.int32), texts)
    table = Table({
        "frame": trial.frames.astype(np.int64), "time_s": trial.time_s,
        **{c: out[c] for c in ANGLE_COLUMNS},
        "reference_rms_mm": out["reference_rms_mm"], "moving_rms_mm": out["moving_rms_mm"],
        "reference_markers": n_A, "moving_markers": n_B, "reference_filled": fill_A, "moving_filled": fill_B,
        "status": status,
    })
    beta = out["beta_deg"]
    with np.errstate(invalid="ignore"):
        near = np.abs(np.abs(beta) - 90.0) < GIMBAL_WARN_DEG
    if near.any():
        warnings.warn(AnkleKinWarning(
            f"{trial.source}: beta is within {GIMBAL_WARN_DEG:g} deg of +-90 in {int(near.sum())} frames (gimbal "
            "lock): alpha and gamma are ill-defined there; theta stays valid"), stacklevel=2)
    for role, rms in (("reference", out["reference_rms_mm"]), ("moving", out["moving_rms_mm"])):
        with np.errstate(invalid="ignore"):
            big = rms > s.warn_residual_mm
        if big.any():
            warnings.warn(AnkleKinWarning(
                f"{trial.source}: {role} body fit residual above {s.warn_residual_mm:g} mm in {int(big.sum())} frames "
                f"(max {np.nanmax(rms):.2f} mm): loose cluster or swapped markers?"), stacklevel=2)
    return table, neutral, (R_sum, n_valid)


def summary_table(s: Session, tables: dict[str, Table], sums: dict[str, tuple], points: dict) -> Table:
    """One row per trial: the angles of the trial's mean pose (a rotation mean over valid frames, relative to
    neutral), their per-frame SDs, mean fit residuals, and the spread of each digitization.

    This is the number a static-position experiment reports; a mean of per-frame theta is biased near 0.
    """
    from .geometry.rotations import polar_rotation

    rows = []
    for stem, t in tables.items():
        theta = t["theta_deg"]
        valid = ~np.isnan(theta)
        row: dict[str, Any] = {"trial": stem, "frames": len(t), "valid_frac": float(valid.mean()) if len(t) else 0.0}
        if s.nominal_deg:
            row["nominal_deg"] = s.nominal_deg.get(stem, np.nan)
        R_sum, n = sums[stem]
        mean = decompose(polar_rotation(R_sum / n)[None]) if n else None
        for k in ("alpha", "beta", "gamma", "theta"):
            row[f"{k}_deg"] = float(np.degrees(mean[k][0])) if n else np.nan
        for k in ("alpha", "beta", "gamma", "theta"):
            col = t[f"{k}_deg"][valid]
            row[f"{k}_sd_deg"] = float(np.std(col, ddof=1)) if len(col) > 1 else np.nan
        for k in ("reference_rms_mm", "moving_rms_mm"):
            col = t[k][valid]
            row[k] = float(np.mean(col)) if len(col) else np.nan
        for name in "PQR":
            v = points[name].get("spread_rms_mm")
            row[f"{name}_spread_mm"] = np.nan if v is None else v
        rows.append(row)
    return Table.from_rows(rows)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _rel(path: Path | str, base: Path) -> str:
    try:
        return Path(path).resolve().relative_to(base.resolve()).as_posix()
    except ValueError:
        return str(path)


def _clean(obj):
    """JSON-ready: arrays to lists, NaN to None, paths to strings."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _versions() -> dict[str, str]:
    """Versions of what computed the result (module attributes: importlib.metadata costs ~40 ms)."""
    import sys

    import yaml

    out = {"ankle-kin": __version__, "python": platform.python_version(), "numpy": np.__version__,
           "PyYAML": getattr(yaml, "__version__", "unknown")}
    for name in ("pyarrow", "scipy"):  # recorded when this run used them
        mod = sys.modules.get(name)
        if mod is not None:
            out[name] = getattr(mod, "__version__", "unknown")
    return out


def run_session(s: Session) -> RunResult:
    """Compute every trial of a session (nothing is written).

    Raises
    ------
    AnkleKinError
        For any bad input: the run stops before anything is written.
    """
    messages: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", AnkleKinWarning)
            result = _run(s)
    finally:  # pass every warning on once (also when the run failed), and keep the tool's own for the record
        for w in caught:
            if issubclass(w.category, AnkleKinWarning):
                if str(w.message) not in messages:
                    messages.append(str(w.message))
                    warnings.warn(w.message, stacklevel=2)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    result.warnings = messages
    result.record["warnings"] = result.warnings
    return result


@dataclass
class Prepared:
    """Everything a session fixes before its trials are computed."""

    trials: _Trials
    model: _Model
    points: dict[str, dict[str, Any]]
    O_A: np.ndarray
    R_A_V: np.ndarray
    O_fraction: float
    neutral: dict[str, Any] | None


def prepare(s: Session) -> Prepared:
    """Body geometries, virtual points in A, the virtual frame V and the neutral pose of a session."""
    trials = _Trials(s)
    model = _Model(s, trials)
    digitized = any(spec.kind == "digitize" for spec in s.virtual_points.values())
    for body in (s.reference, s.moving) + ((s.probe_body,) if digitized else ()):
        model.body_geometry(body)  # fail early, before any per-trial work
    points = _virtual_points(s, model, trials)
    try:
        O_A, R_A_V = virtual_frame(points["P"]["xyz_A_mm"], points["Q"]["xyz_A_mm"], points["R"]["xyz_A_mm"])
    except DegenerateGeometryError as err:
        raise DegenerateGeometryError(f"{s.path}: {err}") from err
    frac = origin_fraction(points["P"]["xyz_A_mm"], points["Q"]["xyz_A_mm"], O_A)
    if not 0.0 <= frac <= 1.0:
        warnings.warn(AnkleKinWarning(
            f"{s.path}: the origin O of V lies outside segment PQ (at {frac:.2f} of the way from P to Q); "
            "R is not between the malleoli: check the digitization of P, Q and R"), stacklevel=2)
    neutral = _neutral(s, model, trials, R_A_V)
    return Prepared(trials, model, points, O_A, R_A_V, frac, neutral)


def _run(s: Session) -> RunResult:
    prep = prepare(s)
    trials, model, points, neutral = prep.trials, prep.model, prep.points, prep.neutral
    O_A, R_A_V, frac = prep.O_A, prep.R_A_V, prep.O_fraction
    tables: dict[str, Table] = {}
    sums: dict[str, tuple] = {}
    per_trial = []
    for path in s.trials:
        trial = trials.get(path)
        table, used, sums[path.stem] = trial_table(s, model, trial, R_A_V, neutral)
        tables[path.stem] = table
        valid = int(np.isfinite(table["theta_deg"]).sum())
        per_trial.append({
            "trial": path.stem, "file": _rel(path, s.path.parent), "frames": trial.n_frames, "valid_frames": valid,
            "valid_frac": valid / trial.n_frames if trial.n_frames else 0.0, "rate_hz": trial.rate_hz,
            "units": trial.units, "neutral": None if used is None else {k: v for k, v in used.items()},
        })
    base = s.path.parent
    record = {
        "tool": "ankle-kin", "versions": _versions(),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "session": {"file": str(s.path), "sha256": _sha256(s.path), "specimen": s.specimen},
        "settings": {"fit": s.fit, "net_rotation": s.net_rotation, "units": s.units, "rate_hz": s.rate_hz,
                     "neutral": s.neutral.kind, "probe_tip_mm": s.probe_tip,
                     "processing": {"gap_fill_max_frames": s.gap_fill_max_frames, "lowpass_hz": s.lowpass_hz}},
        "inputs": [{"file": _rel(p, base), "sha256": _sha256(p), "bytes": p.stat().st_size}
                   for p in s.input_files() + sorted(set(s.rig_files.values()))],
        "bodies": {name: {"markers": s.rigid_bodies[name], "geometry_mm": g,
                          "geometry_trials": [_rel(p, base) for p in model.geometry_source[name]]}
                   for name, g in model.geometry.items()},
        "virtual_points_A_mm": {k: {**v, "trial": _rel(v["trial"], base) if v.get("trial") else None}
                                for k, v in points.items()},
        "O_A_mm": O_A, "R_A_V": R_A_V, "O_fraction_P_to_Q": frac,
        "neutral": None if neutral is None else {**neutral, "trial": _rel(neutral["trial"], base)},
        "trials": per_trial,
    }
    return RunResult(columns=tables, record=_clean(record), summary_table=summary_table(s, tables, sums, points))


def write_result(result: RunResult, out_dir: Path, fmt: str = "csv", session: Session | None = None,
                 report: bool = False, extra: dict[str, Any] | None = None) -> list[Path]:
    """Write every table, ``summary`` and ``run.json`` (and the report) atomically: all or nothing.

    ``extra`` maps a file name to a DataFrame written beside the tables (e.g. ``uncertainty.csv``).
    """
    from .io.writers import StagedOutputs

    with StagedOutputs(out_dir) as staged:
        for stem, table in result.columns.items():
            staged.write_table(f"{stem}.{fmt}", table, fmt)
        staged.write_table(f"summary.{fmt}", result.summary_table, fmt)
        for name, df in (extra or {}).items():
            staged.write_table(name, df, "parquet" if name.endswith(".parquet") else "csv")
        if report:
            from .report import write_report

            write_report(result, session, staged)
        staged.write_json("run.json", result.record)
        result.written = staged.commit()
    return result.written


def process(session_path: str | Path, out_dir: str | Path | None = None, fmt: str = "csv",
            report: bool = False) -> RunResult:
    """Load a session, compute it, write the tables; the library form of ``ankle-kin process``."""
    from .config import load_session

    s = load_session(session_path)
    result = run_session(s)
    write_checked(result, Path(out_dir) if out_dir is not None else s.output, fmt, s, report)
    return result


def write_checked(result: RunResult, target: Path, fmt: str, s: Session, report: bool = False,
                  extra: dict[str, Any] | None = None) -> None:
    """:func:`write_result`, with a write failure turned into a user-facing error."""
    try:
        write_result(result, target, fmt, s, report, extra)
    except OSError as err:
        raise AnkleKinError(f"{target}: cannot write the output ({err.strerror}); check the folder") from err


__all__ = ["process", "run_session", "write_result", "RunResult", "TABLE_COLUMNS", "TrialReadError"]
