"""Session YAML -> a validated :class:`Session`. Errors carry the file and the key path.

The contract (README, "Session file")::

    specimen: S01
    units: mm
    rate_hz: 100
    rigid_bodies: {shank: [SH1, SH2, SH3], foot: [...], probe: [...]}
    probe: {body: probe, tip: [27.7, 136.1, 7.9]}
    reference: shank
    moving: foot
    virtual_points: {P: {trial: digitize_P.c3d}, Q: {trial: static.c3d, marker: MED_MALL}, R: [x, y, z]}
    neutral: {trial: static.c3d}     # or `first`, or {frame: N}
    trials: [walk_01.c3d, walk_02.csv]
    output: out/S01
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import AnkleKinWarning, ConfigError, close_matches

TOP_KEYS = {
    "specimen", "units", "rate_hz", "rigid_bodies", "probe", "reference", "moving", "virtual_points",
    "neutral", "trials", "output", "fit", "net_rotation", "geometry_trial", "warn_tip_spread_mm",
    "warn_residual_mm", "processing", "marker_names", "zeros_are_missing",
}
FIT_MODES = ("svd", "eq1")
NET_MODES = ("relative", "paper")


@dataclass(frozen=True)
class PointSpec:
    """How one virtual point is obtained: ``kind`` is 'digitize', 'marker' or 'fixed'."""

    kind: str
    trial: Path | None = None
    marker: str | None = None
    xyz: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class NeutralSpec:
    """``kind`` is 'trial' (mean pose of a static trial), 'first' or 'frame'."""

    kind: str
    trial: Path | None = None
    frame: int | None = None


@dataclass
class Session:
    path: Path
    specimen: str
    units: str | None
    rate_hz: float | None
    rigid_bodies: dict[str, list[str]]
    probe_body: str | None
    probe_tip: tuple[float, float, float] | None
    reference: str
    moving: str
    virtual_points: dict[str, PointSpec]
    neutral: NeutralSpec
    trials: list[Path]
    output: Path
    fit: str = "svd"
    net_rotation: str = "relative"
    geometry_trial: Path | None = None
    warn_tip_spread_mm: float = 1.0
    warn_residual_mm: float = 1.0
    nominal_deg: dict[str, float] = field(default_factory=dict)
    gap_fill_max_frames: int | None = None
    lowpass_hz: float | None = None
    marker_names: list[str] | None = None  # NDI binary items, in order, for every such trial
    trial_marker_names: dict[Path, list[str]] = field(default_factory=dict)
    zeros_are_missing: bool = False
    rig_files: dict[str, Path] = field(default_factory=dict)  # body -> .rig reference geometry
    raw: dict[str, Any] = field(default_factory=dict)

    def input_files(self) -> list[Path]:
        """Every file the session reads, without repeats, in a stable order."""
        files: list[Path] = []
        for spec in self.virtual_points.values():
            if spec.trial is not None:
                files.append(spec.trial)
        if self.neutral.trial is not None:
            files.append(self.neutral.trial)
        if self.geometry_trial is not None:
            files.append(self.geometry_trial)
        files.extend(self.trials)
        seen, out = set(), []
        for f in files:
            if f not in seen:
                seen.add(f)
                out.append(f)
        return out


class _Checker:
    def __init__(self, path: Path):
        self.path = path
        self.base = path.parent

    def fail(self, key: str, what: str) -> ConfigError:
        return ConfigError(f"{self.path}: at key {key}: {what}")

    def resolve(self, value: str) -> Path:
        p = Path(value).expanduser()
        return p if p.is_absolute() else self.base / p

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, f"expected a non-empty string, got {_show(value)}")
        return value.strip()

    def number(self, value: Any, key: str, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {_show(value)}")
        if positive and not value > 0:
            raise self.fail(key, f"expected a positive number, got {value}")
        return float(value)

    def vec3(self, value: Any, key: str) -> tuple[float, float, float]:
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise self.fail(key, f"expected three numbers [x, y, z] in mm, got {_show(value)}")
        return tuple(self.number(v, f"{key}[{i}]") for i, v in enumerate(value))  # type: ignore[return-value]

    def mapping(self, value: Any, key: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(key, f"expected a mapping, got {_show(value)}")
        return value

    def unknown(self, mapping: dict, allowed: set[str], where: str) -> None:
        for k in mapping:
            if k not in allowed:
                hint = close_matches(str(k), sorted(allowed))
                warnings.warn(
                    AnkleKinWarning(
                        f"{self.path}: unknown key {where}{k!r} is ignored" + (f"; {hint}" if hint else "")
                    ),
                    stacklevel=3,
                )


def _show(value: Any) -> str:
    if value is None:
        return "nothing"
    text = repr(value)
    return f"{type(value).__name__} {text[:60]}"


def load_session(path: str | Path) -> Session:
    """Read and validate a session file.

    Raises
    ------
    ConfigError
        With the file, the key path (``virtual_points.P.trial``) and what to do.
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: session file not found; give the path to a session .yaml file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: cannot read the session file ({err}); check the file") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(f"{path}: YAML syntax error at {where}{problem}; fix the YAML") from err
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a session file must be a YAML mapping of keys (specimen, rigid_bodies, ...)")
    return session_from_dict(data, path)


def session_from_dict(data: dict, path: Path) -> Session:
    """Validate an already-parsed session mapping (see :func:`load_session`)."""
    c = _Checker(path)
    c.unknown(data, TOP_KEYS, "")
    for key in ("rigid_bodies", "reference", "moving", "virtual_points", "trials"):
        if key not in data:
            raise c.fail(key, "missing; it is required (see configs/example_session.yaml)")

    bodies_raw = c.mapping(data["rigid_bodies"], "rigid_bodies")
    bodies: dict[str, list[str]] = {}
    rigs: dict[str, Path] = {}
    for name, labels in bodies_raw.items():
        key = f"rigid_bodies.{name}"
        if isinstance(labels, dict):  # {markers: [...], rig: FILE.rig}
            c.unknown(labels, {"markers", "rig"}, f"{key}.")
            if "markers" not in labels:
                raise c.fail(key, "expected a list of marker labels or {markers: [...], rig: FILE.rig}")
            if labels.get("rig") is not None:
                rigs[str(name)] = c.resolve(c.string(labels["rig"], f"{key}.rig"))
            labels = labels["markers"]
        if not isinstance(labels, list) or not all(isinstance(s, (str, int)) for s in labels):
            raise c.fail(key, f"expected a list of marker labels, got {_show(labels)}")
        labels = [str(s) for s in labels]
        if len(labels) < 3:
            raise c.fail(key, f"a rigid body needs 3 or more markers, got {len(labels)}; add markers to it")
        if len(set(labels)) != len(labels):
            raise c.fail(key, "a marker is listed twice; list each marker once")
        bodies[str(name)] = labels

    def body_ref(key: str) -> str:
        name = c.string(data[key], key)
        if name not in bodies:
            hint = close_matches(name, bodies)
            raise c.fail(key, f"no rigid body named {name!r}" + (f"; {hint}" if hint else f"; define it under rigid_bodies ({', '.join(bodies)})"))
        return name

    reference, moving = body_ref("reference"), body_ref("moving")
    if reference == moving:
        raise c.fail("moving", "the moving body must differ from the reference body")

    probe_body = probe_tip = None
    if "probe" in data and data["probe"] is not None:
        probe = c.mapping(data["probe"], "probe")
        c.unknown(probe, {"body", "tip"}, "probe.")
        if "body" not in probe or "tip" not in probe:
            raise c.fail("probe", "needs both `body` (a rigid body name) and `tip` ([x, y, z] in mm)")
        probe_body = c.string(probe["body"], "probe.body")
        if probe_body not in bodies:
            hint = close_matches(probe_body, bodies)
            raise c.fail("probe.body", f"no rigid body named {probe_body!r}" + (f"; {hint}" if hint else ""))
        probe_tip = c.vec3(probe["tip"], "probe.tip")

    vp = c.mapping(data["virtual_points"], "virtual_points")
    c.unknown(vp, {"P", "Q", "R"}, "virtual_points.")
    points: dict[str, PointSpec] = {}
    for name in ("P", "Q", "R"):
        key = f"virtual_points.{name}"
        if name not in vp:
            raise c.fail(key, "missing; P, Q and R are all required")
        spec = vp[name]
        if isinstance(spec, str):
            spec = {"trial": spec}
        if isinstance(spec, (list, tuple)):
            points[name] = PointSpec("fixed", xyz=c.vec3(spec, key))
        elif isinstance(spec, dict):
            c.unknown(spec, {"trial", "marker"}, f"{key}.")
            if "trial" not in spec:
                raise c.fail(key, "expected {trial: FILE} or {trial: FILE, marker: LABEL} or [x, y, z]")
            trial = c.resolve(c.string(spec["trial"], f"{key}.trial"))
            if "marker" in spec:
                points[name] = PointSpec("marker", trial=trial, marker=c.string(str(spec["marker"]), f"{key}.marker"))
            else:
                if probe_body is None:
                    raise c.fail(key, "a digitization trial needs the `probe` key (body and tip)")
                points[name] = PointSpec("digitize", trial=trial)
        else:
            raise c.fail(key, f"expected a trial file, {{trial, marker}} or [x, y, z], got {_show(spec)}")

    neutral_raw = data.get("neutral", "first")
    if neutral_raw == "first":
        neutral = NeutralSpec("first")
    elif isinstance(neutral_raw, dict) and "trial" in neutral_raw:
        c.unknown(neutral_raw, {"trial"}, "neutral.")
        neutral = NeutralSpec("trial", trial=c.resolve(c.string(neutral_raw["trial"], "neutral.trial")))
    elif isinstance(neutral_raw, dict) and "frame" in neutral_raw:
        c.unknown(neutral_raw, {"frame"}, "neutral.")
        fr = neutral_raw["frame"]
        if isinstance(fr, bool) or not isinstance(fr, int):
            raise c.fail("neutral.frame", f"expected a whole frame number, got {_show(fr)}")
        neutral = NeutralSpec("frame", frame=int(fr))
    else:
        raise c.fail("neutral", f"expected `first`, {{trial: FILE}} or {{frame: N}}, got {_show(neutral_raw)}")

    trials_raw = data["trials"]
    if isinstance(trials_raw, str):
        trials_raw = [trials_raw]
    if not isinstance(trials_raw, list) or not trials_raw:
        raise c.fail("trials", f"expected a list of trial files, got {_show(trials_raw)}")
    def names(value, key):
        if not isinstance(value, list) or not value or not all(isinstance(v, (str, int)) for v in value):
            raise c.fail(key, f"expected a list of marker names, one per item of the file, got {_show(value)}")
        return [str(v) for v in value]

    trials = []
    nominal: dict[str, float] = {}
    trial_names: dict[Path, list[str]] = {}
    for i, t in enumerate(trials_raw):
        names_here = None
        if isinstance(t, dict):
            c.unknown(t, {"file", "nominal_deg", "marker_names"}, f"trials[{i}].")
            if "file" not in t:
                raise c.fail(f"trials[{i}]", "expected a file name or {file: FILE}")
            if t.get("nominal_deg") is not None:
                nominal[Path(str(t["file"])).stem] = c.number(t["nominal_deg"], f"trials[{i}].nominal_deg")
            if t.get("marker_names") is not None:
                names_here = names(t["marker_names"], f"trials[{i}].marker_names")
            t = t["file"]
        trials.append(c.resolve(c.string(t, f"trials[{i}]")))
        if names_here is not None:
            trial_names[trials[-1]] = names_here
    stems = [t.stem for t in trials]
    if "summary" in stems:
        raise c.fail("trials", "a trial named 'summary' would collide with the output's summary table; rename the file")
    dup = sorted({s for s in stems if stems.count(s) > 1})
    if dup:
        raise c.fail("trials", f"two trials share the file stem {dup[0]!r}, so their output tables would collide; rename one")

    specimen = c.string(str(data.get("specimen", path.stem)), "specimen")
    units = None
    if data.get("units") is not None:
        from .io.units import mm_per_unit

        units = c.string(data["units"], "units")
        if mm_per_unit(units) is None:
            raise c.fail("units", f"unknown unit {units!r}; use mm, cm or m")
    rate = c.number(data["rate_hz"], "rate_hz", positive=True) if data.get("rate_hz") is not None else None
    output = c.resolve(c.string(str(data.get("output", f"out/{specimen}")), "output"))
    fit = str(data.get("fit", "svd"))
    if fit not in FIT_MODES:
        raise c.fail("fit", f"expected one of {', '.join(FIT_MODES)}, got {fit!r}")
    net = str(data.get("net_rotation", "relative"))
    if net not in NET_MODES:
        raise c.fail("net_rotation", f"expected one of {', '.join(NET_MODES)}, got {net!r}")
    geometry_trial = c.resolve(c.string(data["geometry_trial"], "geometry_trial")) if data.get("geometry_trial") else None
    gap_fill = lowpass_hz = None
    if data.get("processing") is not None:
        proc = c.mapping(data["processing"], "processing")
        c.unknown(proc, {"gap_fill_max_frames", "lowpass_hz"}, "processing.")
        if proc.get("gap_fill_max_frames") is not None:
            g = proc["gap_fill_max_frames"]
            if isinstance(g, bool) or not isinstance(g, int) or g < 1:
                raise c.fail("processing.gap_fill_max_frames", f"expected a whole number of frames >= 1, got {_show(g)}")
            gap_fill = int(g)
        if proc.get("lowpass_hz") is not None:
            lowpass_hz = c.number(proc["lowpass_hz"], "processing.lowpass_hz", positive=True)
    zeros = data.get("zeros_are_missing", False)
    if not isinstance(zeros, bool):
        raise c.fail("zeros_are_missing", f"expected true or false, got {_show(zeros)}")
    return Session(
        gap_fill_max_frames=gap_fill, lowpass_hz=lowpass_hz, zeros_are_missing=zeros, rig_files=rigs,
        marker_names=names(data["marker_names"], "marker_names") if data.get("marker_names") is not None else None,
        trial_marker_names=trial_names,
        path=path, specimen=specimen, units=units, rate_hz=rate, rigid_bodies=bodies, probe_body=probe_body,
        probe_tip=probe_tip, reference=reference, moving=moving, virtual_points=points, neutral=neutral,
        trials=trials, output=output, fit=fit, net_rotation=net, geometry_trial=geometry_trial,
        warn_tip_spread_mm=c.number(data.get("warn_tip_spread_mm", 1.0), "warn_tip_spread_mm", positive=True),
        warn_residual_mm=c.number(data.get("warn_residual_mm", 1.0), "warn_residual_mm", positive=True),
        nominal_deg=nominal, raw=data,
    )
