"""ankle-kin: alignment-free joint angles in a virtual reference frame (Pontius & Kim 2021).

The library face, for notebooks and scripts::

    import ankle_kin as ak
    session = ak.load_session("S01/session.yaml")     # or ak.Session.from_dict(data, base_dir="S01")
    result = ak.process(session)                       # computes, writes nothing
    result.tables["walk_01"]                           # pandas DataFrame, the CSV's columns and values
    result.write("out/S01")                            # atomic, the same files as `ankle-kin process`

Names are imported on first use, so ``import ankle_kin`` (and the command line) stays fast.
"""

__version__ = "0.1.0"

_EXPORTS = {
    "load_session": "config", "Session": "config",
    "process": "pipeline", "Result": "pipeline",
    "read_trial": "io", "Trial": "trial", "Table": "table",
    "Specimen": "model.specimen", "Joint": "model.joint", "TrialAngles": "model.joint",
    "pivot_calibration": "model.pivot", "PivotResult": "model.pivot",
    "mat2euler": "geometry.euler", "euler2mat": "geometry.euler",
    "RigidBody": "model.body", "Pose": "model.pose",
    "VirtualPoint": "model.points", "digitize": "model.points", "marker_point": "model.points",
    "fixed_point": "model.points",
    "Neutral": "model.neutral", "static_neutral": "model.neutral",
    "virtual_frame": "model.virtual", "angles_from_poses": "model.angles",
    "AnkleKinError": "errors", "AnkleKinWarning": "errors",
}
__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ankle_kin' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
