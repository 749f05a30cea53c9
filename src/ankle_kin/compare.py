"""Compare two folders of output tables column by column (the golden regression, and a lab's CI)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class TableDiff:
    trial: str
    problems: list[str] = field(default_factory=list)
    max_abs_deg: float = 0.0
    presence: str = ""  # "missing" or "extra" when the table is in only one folder

    @property
    def ok(self) -> bool:
        return not self.problems


def _read(path: Path):
    import pandas as pd

    return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)


def compare_tables(expected, actual, trial: str, atol_deg: float = 1e-6, atol_other: float = 1e-6) -> TableDiff:
    """Differences between two output tables (pandas DataFrames) beyond tolerance."""
    diff = TableDiff(trial)
    missing = [c for c in expected.columns if c not in actual.columns]
    extra = [c for c in actual.columns if c not in expected.columns]
    if missing:
        diff.problems.append(f"missing columns: {', '.join(missing)}")
    if extra:
        diff.problems.append(f"extra columns: {', '.join(extra)}")
    if len(expected) != len(actual):
        diff.problems.append(f"{len(actual)} rows, expected {len(expected)}")
    n = min(len(expected), len(actual))
    for col in [c for c in expected.columns if c in actual.columns]:
        a, b = expected[col].to_numpy()[:n], actual[col].to_numpy()[:n]
        if a.dtype.kind in "fiu" and b.dtype.kind in "fiu":
            a, b = a.astype(float), b.astype(float)
            nan_diff = np.isnan(a) != np.isnan(b)
            both = ~np.isnan(a) & ~np.isnan(b)
            err = np.abs(a[both] - b[both])
            tol = atol_deg if col.endswith("_deg") else atol_other
            if col.endswith("_deg") and len(err):
                diff.max_abs_deg = max(diff.max_abs_deg, float(err.max()))
            beyond = int((err > tol).sum()) + int(nan_diff.sum())
            if beyond:
                worst = float(err.max()) if len(err) else float("nan")
                diff.problems.append(f"{col}: {beyond} rows beyond {tol:g} (max error {worst:.3g})")
        else:
            bad = int((a.astype(str) != b.astype(str)).sum())
            if bad:
                diff.problems.append(f"{col}: {bad} rows differ")
    return diff


def compare_dirs(expected_dir: str | Path, actual_dir: str | Path, atol_deg: float = 1e-6,
                 atol_other: float = 1e-6) -> list[TableDiff]:
    """Compare every table of ``expected_dir`` (and its subfolders: one per joint) with the table of the same
    relative path in ``actual_dir``, whichever of CSV and Parquet each folder holds it as."""
    expected_dir, actual_dir = Path(expected_dir), Path(actual_dir)

    def tables(folder: Path) -> dict[str, Path]:  # name (relative path without suffix) -> file
        return {p.relative_to(folder).with_suffix("").as_posix(): p for p in sorted(folder.rglob("*"))
                if p.suffix in (".csv", ".parquet") and p.is_file() and not p.name.startswith(".")}

    expected, actual = tables(expected_dir), tables(actual_dir)
    diffs = []
    for name, path in expected.items():
        if name not in actual:
            diffs.append(TableDiff(name, [f"missing: no table {name} in {actual_dir}"], presence="missing"))
            continue
        try:
            pair = _read(path), _read(actual[name])
        except Exception as err:  # unreadable: report it as this table's problem (pandas raises many kinds)
            detail = " ".join(str(err).split())[:120] or type(err).__name__
            diffs.append(TableDiff(name, [f"cannot read a table ({type(err).__name__}: {detail})"]))
            continue
        diffs.append(compare_tables(*pair, name, atol_deg, atol_other))
    for name in actual:
        if name not in expected:
            diffs.append(TableDiff(name, [f"extra: no table {name} in {expected_dir}"], presence="extra"))
    return diffs
