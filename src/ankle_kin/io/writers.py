"""Every file the tool writes goes through here: staged under a temporary name and renamed into
place only when the whole run has succeeded, so a failed run leaves no partial output and an
earlier good output stays intact."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


class StagedOutputs:
    """Collect output files under temporary names; ``commit()`` renames them all into place.

    Use as a context manager: on an exception every staged file is deleted.
    """

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self._staged: list[tuple[Path, Path]] = []

    def __enter__(self) -> "StagedOutputs":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self.discard()

    def _tmp(self, final: Path) -> Path:
        return final.with_name(f".{final.name}.tmp-{os.getpid()}")

    def path_for(self, name: str) -> Path:
        """A temporary path to write ``name`` to; it becomes ``folder/name`` on commit."""
        final = self.folder / name
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = self._tmp(final)
        self._staged.append((tmp, final))
        return tmp

    def write_table(self, name: str, df, fmt: str = "csv") -> None:
        tmp = self.path_for(name)
        if fmt == "parquet":
            df.to_parquet(tmp, index=False)
        else:
            df.to_csv(tmp, index=False, float_format="%.10g", lineterminator="\n")

    def write_json(self, name: str, obj: Any) -> None:
        tmp = self.path_for(name)
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n")

    def write_text(self, name: str, text: str) -> None:
        self.path_for(name).write_text(text)

    def commit(self) -> list[Path]:
        done = []
        for tmp, final in self._staged:
            os.replace(tmp, final)
            done.append(final)
        self._staged = []
        return done

    def discard(self) -> None:
        for tmp, _ in self._staged:
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass
        self._staged = []


def _json_default(obj):
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
