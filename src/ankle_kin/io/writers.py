"""Every file the tool writes goes through here: staged under a temporary name and renamed into
place only when the whole run has succeeded, so a failed run leaves no partial output and an
earlier good output stays intact."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

TABLE_FORMATS = ("csv", "parquet")


class StagedOutputs:
    """Collect output files under temporary names; ``commit()`` renames them all into place.

    Use as a context manager: on an exception every staged file is deleted.
    """

    def __init__(self, folder: str | Path, clean_stale: bool = True):
        self.folder = Path(folder)
        self._staged: list[tuple[Path, Path]] = []
        if clean_stale:  # an output folder of ours; not, e.g., the current folder a batch summary goes to
            remove_stale_temporaries(self.folder)

    def __enter__(self) -> "StagedOutputs":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self.discard()

    def path_for(self, name: str) -> Path:
        """A temporary path to write ``name`` to; it becomes ``folder/name`` on commit."""
        final = self.folder / name
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = final.with_name(f".{final.name}.tmp-{os.getpid()}")
        self._staged.append((tmp, final))
        return tmp

    def write_table(self, name: str, table, fmt: str = "csv") -> None:
        """Write a :class:`~ankle_kin.table.Table` (or a pandas DataFrame) as CSV or Parquet."""
        write_table(self.path_for(name), table, fmt)

    def write_json(self, name: str, obj: Any) -> None:
        self.path_for(name).write_text(json.dumps(obj, indent=2) + "\n")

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


def write_table(path: Path, table, fmt: str = "csv") -> None:
    """CSV (header unquoted, empty cell for NaN, shortest round-trip floats) or Parquet, via pyarrow."""
    import pyarrow as pa

    if isinstance(table, pa.Table):
        arrow = table
    elif hasattr(table, "to_arrow"):
        arrow = table.to_arrow()
    else:  # a pandas DataFrame
        arrow = pa.Table.from_pandas(table, preserve_index=False)
    if fmt == "parquet":
        import pyarrow.parquet as pq

        pq.write_table(arrow, path)
        return
    import pyarrow.csv as pv

    quoting = "none"
    for name, col in zip(arrow.column_names, arrow.columns):
        if pa.types.is_dictionary(col.type) or pa.types.is_string(col.type):
            strings = table.columns[name].categories if hasattr(table, "columns") and pa.types.is_dictionary(
                col.type) else col.to_pylist()
            if any(("," in str(v) or '"' in str(v) or "\n" in str(v)) for v in strings if v is not None):
                quoting = "needed"
    with open(path, "wb") as fh:
        fh.write((",".join(arrow.column_names) + "\n").encode())
        pv.write_csv(arrow, fh, pv.WriteOptions(include_header=False, quoting_style=quoting))


def remove_stale_temporaries(folder: Path) -> None:
    """Delete ``.*.tmp-PID`` files left in ``folder`` by a run that was killed (its PID no longer runs)."""
    if not folder.is_dir():
        return
    for tmp in folder.rglob(".*.tmp-*"):
        try:
            pid = int(tmp.name.rsplit("-", 1)[1])
        except ValueError:
            continue
        if pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            tmp.unlink(missing_ok=True)
        except PermissionError:
            pass
