"""Where one `ankle-kin process` run spends its wall time: the command run in this interpreter with timers
around its phases (imports, session loading, bodies' geometry, the trial's pass, the table writer's wait, the
commit), printed as JSON. The phases nest (the trial's pass includes the writer's work done meanwhile).

Usage (from the session's folder): python bench/phases.py process SESSION.yaml --out OUT -q
"""

from __future__ import annotations

import json
import sys
import time

T0 = time.perf_counter()
spent: dict[str, float] = {}


def timed(owner, name: str, label: str) -> None:
    fn = getattr(owner, name)

    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            spent[label] = spent.get(label, 0.0) + time.perf_counter() - t
    setattr(owner, name, wrapper)


def main() -> None:
    import ankle_kin.cli as cli

    spent["import cli"] = time.perf_counter() - T0
    t = time.perf_counter()
    import ankle_kin.pipeline as pipeline

    spent["import pipeline"] = time.perf_counter() - t
    from ankle_kin import config, record
    from ankle_kin.io import writers
    from ankle_kin.model import body, specimen

    timed(config, "load_session", "load session")
    timed(pipeline, "specimen_from_session", "bodies' geometry (specimen_from_session)")
    timed(specimen.Specimen, "run", "trial pass (Specimen.run)")
    timed(body.RigidBody, "fit", "  of which RigidBody.fit")
    timed(writers.TableWriter, "close", "table writer's wait (close)")
    timed(pipeline.Result, "_commit", "commit (run.json, summary, renames)")
    timed(record, "run_record", "run record")
    sys.argv = ["ankle-kin", *sys.argv[1:]]
    t = time.perf_counter()
    try:
        cli.main()
    except SystemExit:
        pass
    finally:
        spent["command (after imports)"] = time.perf_counter() - t
        spent["total"] = time.perf_counter() - T0
        sys.stderr.write(json.dumps({k: round(v, 4) for k, v in spent.items()}) + "\n")


if __name__ == "__main__":
    main()
