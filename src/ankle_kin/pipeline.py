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
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .config import NeutralSpec, PointSpec, Session
from .errors import AnkleKinError, AnkleKinWarning, DegenerateGeometryError, TrialReadError
from .geometry.frames import fit_eq1, fit_rigid, geometric_median, reference_geometry
from .geometry.rotations import mean_rotation
from .model.angles import R_V_B_from_poses, decompose, net_rotation_paper, net_rotation_relative
from .model.virtual import origin_fraction, virtual_frame
from .trial import Trial

GIMBAL_WARN_DEG = 5.0
TABLE_COLUMNS = [
    "frame", "time_s", "alpha_deg", "beta_deg", "gamma_deg", "theta_deg", "axis_x", "axis_y", "axis_z",
    "reference_rms_mm", "moving_rms_mm", "reference_markers", "moving_markers", "status",
]


@dataclass
class Pose:
    """A body's pose over a trial: ``R_G_body`` (F, 3, 3), ``t_G_body`` (F, 3), quality (F,)."""

    R: np.ndarray
    t: np.ndarray
    rms_mm: np.ndarray
    n_visible: np.ndarray
    degenerate: np.ndarray
    n_markers: int

    @property
    def ok(self) -> np.ndarray:
        return np.isfinite(self.R).all(axis=(1, 2))

    def status(self, role: str) -> np.ndarray:
        """Why each frame has no pose ('' where it has one), shape (F,)."""
        out = np.full(self.R.shape[0], "", dtype=object)
        few = self.n_visible < 3
        out[few] = [f"{role}: {n} of {self.n_markers} markers visible" for n in self.n_visible[few]]
        out[self.degenerate] = f"{role}: visible markers collinear"
        missing_first = ~self.ok & ~few & ~self.degenerate
        out[missing_first] = f"{role}: one of the first three markers missing (fit: eq1)"
        return out


@dataclass
class RunResult:
    tables: dict[str, Any]  # trial stem -> pandas.DataFrame
    record: dict[str, Any]
    R_net: dict[str, np.ndarray] = field(default_factory=dict)  # trial stem -> (F, 3, 3), NaN where invalid
    summary: Any = None  # pandas.DataFrame, one row per trial
    warnings: list[str] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)


class _Trials:
    """Reads each trial file once."""

    def __init__(self, session: Session):
        self.session = session
        self._cache: dict[Path, Trial] = {}

    def get(self, path: Path) -> Trial:
        if path not in self._cache:
            from .io import read_trial

            self._cache[path] = read_trial(path, units=self.session.units, rate_hz=self.session.rate_hz)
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
        if body not in self.geometry:
            paths = self.geometry_trials(body)
            labels = self.s.rigid_bodies[body]
            xyz = np.concatenate([self.trials.get(p).markers(labels) for p in paths], axis=0)
            self.geometry[body] = reference_geometry(xyz, body, ", ".join(str(p) for p in paths))
            self.geometry_source[body] = [str(p) for p in paths]
        return self.geometry[body]

    def pose(self, trial: Trial, body: str) -> Pose:
        p_body = self.body_geometry(body)
        xyz = trial.markers(self.s.rigid_bodies[body])
        fit = fit_eq1 if self.s.fit == "eq1" else fit_rigid
        R, t, rms, n, degenerate = fit(p_body, xyz)
        return Pose(R, t, rms, n, degenerate, xyz.shape[1])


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


def _neutral_in_trial(spec: NeutralSpec, trial: Trial, ok: np.ndarray, A: Pose, B: Pose, R_A_V: np.ndarray):
    if spec.kind == "first":
        if not ok.any():
            return None
        i = int(np.flatnonzero(ok)[0])
    else:
        hits = np.flatnonzero(trial.frames == spec.frame)
        if not len(hits):
            raise AnkleKinError(
                f"{trial.source}: neutral frame {spec.frame} is not in the trial (frames {trial.frames[0]} to "
                f"{trial.frames[-1]}); choose a frame number from the output's frame column"
            )
        i = int(hits[0])
        if not ok[i]:
            raise AnkleKinError(
                f"{trial.source}: at the neutral frame {spec.frame} a body cannot be fitted; choose a frame where "
                "both bodies are visible"
            )
    R_A_B0 = A.R[i].T @ B.R[i]
    return {"kind": spec.kind, "frame": int(trial.frames[i]), "R_A_B": R_A_B0, "R_V_B": R_A_V.T @ R_A_B0, "R_G_B": B.R[i]}


def trial_table(s: Session, model: _Model, trial: Trial, R_A_V: np.ndarray, neutral: dict | None):
    """Per-frame angles and quality of one trial (a pandas DataFrame) and the neutral used."""
    import pandas as pd

    A, B = model.pose(trial, s.reference), model.pose(trial, s.moving)
    ok = B.ok if s.net_rotation == "paper" else A.ok & B.ok
    if neutral is None:
        neutral = _neutral_in_trial(s.neutral, trial, A.ok & B.ok, A, B, R_A_V)
    F = trial.n_frames
    if neutral is None:
        R_net = np.full((F, 3, 3), np.nan)
    elif s.net_rotation == "paper":
        R_net = net_rotation_paper(B.R, neutral["R_G_B"], neutral["R_V_B"])
    else:
        R_net = net_rotation_relative(R_V_B_from_poses(R_A_V, A.R, B.R), neutral["R_V_B"])
    ang = decompose(R_net)
    status_A = A.status("reference") if s.net_rotation != "paper" else np.full(F, "", dtype=object)
    status_B = B.status("moving")
    status = np.array(["; ".join(x for x in (a, b) if x) or "ok" for a, b in zip(status_A, status_B)], dtype=object)
    if neutral is None:
        status[:] = "no neutral: no frame with both bodies visible"
    deg = np.degrees
    df = pd.DataFrame({
        "frame": trial.frames.astype(np.int64),
        "time_s": trial.time_s,
        "alpha_deg": deg(ang["alpha"]), "beta_deg": deg(ang["beta"]), "gamma_deg": deg(ang["gamma"]),
        "theta_deg": deg(ang["theta"]),
        "axis_x": ang["axis_V"][:, 0], "axis_y": ang["axis_V"][:, 1], "axis_z": ang["axis_V"][:, 2],
        "reference_rms_mm": A.rms_mm, "moving_rms_mm": B.rms_mm,
        "reference_markers": A.n_visible.astype(np.int64), "moving_markers": B.n_visible.astype(np.int64),
        "status": status,
    }, columns=TABLE_COLUMNS)
    valid = ok & np.isfinite(R_net).all(axis=(1, 2))
    df.loc[~valid, ["alpha_deg", "beta_deg", "gamma_deg", "theta_deg", "axis_x", "axis_y", "axis_z"]] = np.nan
    R_net[~valid] = np.nan
    beta = df["beta_deg"].to_numpy()
    near = np.abs(np.abs(beta) - 90.0) < GIMBAL_WARN_DEG
    if near.any():
        warnings.warn(AnkleKinWarning(
            f"{trial.source}: beta is within {GIMBAL_WARN_DEG:g} deg of +-90 in {int(near.sum())} frames (gimbal "
            "lock): alpha and gamma are ill-defined there; theta stays valid"), stacklevel=2)
    for role, pose in (("reference", A), ("moving", B)):
        big = pose.rms_mm > s.warn_residual_mm
        if big.any():
            warnings.warn(AnkleKinWarning(
                f"{trial.source}: {role} body fit residual above {s.warn_residual_mm:g} mm in {int(big.sum())} frames "
                f"(max {np.nanmax(pose.rms_mm):.2f} mm): loose cluster or swapped markers?"), stacklevel=2)
    return df, neutral, R_net


def summary_table(s: Session, result: "RunResult"):
    """One row per trial: the angles of the trial's mean pose (a rotation mean over valid frames, relative to
    neutral), their per-frame SDs, mean fit residuals, and the spread of each digitization.

    This is the number a static-position experiment reports; a mean of per-frame theta is biased near 0.
    """
    import pandas as pd

    rows = []
    spread = {k: v.get("spread_rms_mm") for k, v in result.record["virtual_points_A_mm"].items()}
    for stem, df in result.tables.items():
        valid = df["theta_deg"].notna().to_numpy()
        row = {"trial": stem, "frames": len(df), "valid_frac": float(valid.mean()) if len(df) else 0.0}
        if s.nominal_deg:
            row["nominal_deg"] = s.nominal_deg.get(stem, np.nan)
        mean = decompose(mean_rotation(result.R_net[stem][valid])[None])
        for k in ("alpha", "beta", "gamma", "theta"):
            row[f"{k}_deg"] = float(np.degrees(mean[k][0])) if valid.any() else np.nan
        for k in ("alpha", "beta", "gamma", "theta"):
            col = df[f"{k}_deg"].to_numpy()[valid]
            row[f"{k}_sd_deg"] = float(np.std(col, ddof=1)) if len(col) > 1 else np.nan
        for k in ("reference_rms_mm", "moving_rms_mm"):
            col = df[k].to_numpy()[valid]
            row[k] = float(np.mean(col)) if len(col) else np.nan
        for name in "PQR":
            row[f"{name}_spread_mm"] = np.nan if spread.get(name) is None else spread[name]
        rows.append(row)
    return pd.DataFrame(rows)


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
    import importlib.metadata as md

    out = {"ankle-kin": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "pandas", "ezc3d", "PyYAML"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def run_session(s: Session) -> RunResult:
    """Compute every trial of a session (nothing is written).

    Raises
    ------
    AnkleKinError
        For any bad input: the run stops before anything is written.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AnkleKinWarning)
        result = _run(s)
    messages = []
    for w in caught:
        if issubclass(w.category, AnkleKinWarning):
            messages.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    result.warnings = list(dict.fromkeys(messages))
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
    tables: dict[str, Any] = {}
    R_nets: dict[str, np.ndarray] = {}
    per_trial = []
    for path in s.trials:
        trial = trials.get(path)
        df, used, R_net = trial_table(s, model, trial, R_A_V, neutral)
        tables[path.stem] = df
        R_nets[path.stem] = R_net
        valid = int(np.isfinite(df["theta_deg"]).sum())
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
                     "neutral": s.neutral.kind, "probe_tip_mm": s.probe_tip},
        "inputs": [{"file": _rel(p, base), "sha256": _sha256(p), "bytes": p.stat().st_size} for p in s.input_files()],
        "bodies": {name: {"markers": s.rigid_bodies[name], "geometry_mm": g,
                          "geometry_trials": [_rel(p, base) for p in model.geometry_source[name]]}
                   for name, g in model.geometry.items()},
        "virtual_points_A_mm": {k: {**v, "trial": _rel(v["trial"], base) if v.get("trial") else None}
                                for k, v in points.items()},
        "O_A_mm": O_A, "R_A_V": R_A_V, "O_fraction_P_to_Q": frac,
        "neutral": None if neutral is None else {**neutral, "trial": _rel(neutral["trial"], base)},
        "trials": per_trial,
    }
    result = RunResult(tables=tables, record=_clean(record), R_net=R_nets)
    result.summary = summary_table(s, result)
    return result


def write_result(result: RunResult, out_dir: Path, fmt: str = "csv", session: Session | None = None,
                 report: bool = False, extra: dict[str, Any] | None = None) -> list[Path]:
    """Write every table, ``summary`` and ``run.json`` (and the report) atomically: all or nothing.

    ``extra`` maps a file name to a DataFrame written beside the tables (e.g. ``uncertainty.csv``).
    """
    from .io.writers import StagedOutputs

    with StagedOutputs(out_dir) as staged:
        for stem, df in result.tables.items():
            staged.write_table(f"{stem}.{fmt}", df, fmt)
        staged.write_table(f"summary.{fmt}", result.summary, fmt)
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
