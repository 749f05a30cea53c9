"""A light column table: what the pipeline produces and the writers write. Named numpy columns of equal
length, in order; ``status``-like columns are categorical (integer codes and their strings), so that no
per-frame Python string is ever built. pandas is only imported by :meth:`Table.to_pandas`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Categorical:
    """Integer ``codes`` (n,) into ``categories`` (list of str)."""

    codes: np.ndarray
    categories: list[str]

    def __len__(self) -> int:
        return len(self.codes)

    def to_numpy(self) -> np.ndarray:
        return np.asarray(self.categories, dtype=object)[self.codes]


class Table:
    """Ordered, named columns of equal length: numpy arrays or :class:`Categorical`."""

    def __init__(self, columns: dict):
        self.columns = dict(columns)
        lengths = {len(v) for v in self.columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"columns of unequal length: {sorted(lengths)}")

    @property
    def names(self) -> list[str]:
        return list(self.columns)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str):
        value = self.columns[name]
        return value.to_numpy() if isinstance(value, Categorical) else value

    def to_arrow(self):
        import pyarrow as pa

        from .io.arrow import dictionary_array, float_array, int_array, string_array

        arrays = []
        for v in self.columns.values():
            if isinstance(v, Categorical):
                arrays.append(dictionary_array(v.codes, v.categories))
            elif v.dtype.kind == "f":
                arrays.append(float_array(v))
            elif v.dtype.kind in "iub":
                arrays.append(int_array(v))
            else:
                arrays.append(string_array([str(x) for x in v]))
        return pa.Table.from_arrays(arrays, names=self.names)

    def to_pandas(self):
        import pandas as pd

        data = {}
        for name, v in self.columns.items():
            data[name] = pd.Categorical.from_codes(v.codes, v.categories) if isinstance(v, Categorical) else v
        return pd.DataFrame(data, columns=self.names)

    @classmethod
    def concat(cls, pieces: list["Table"]) -> "Table":
        """The pieces' rows one after the other (same columns; categorical columns get the union of the
        categories, in order of first appearance)."""
        if len(pieces) == 1:
            return pieces[0]
        cols: dict[str, np.ndarray | Categorical] = {}
        for name, first in pieces[0].columns.items():
            parts = [p.columns[name] for p in pieces]
            if isinstance(first, Categorical):
                categories = list(dict.fromkeys(c for p in parts for c in p.categories))
                index = {c: i for i, c in enumerate(categories)}
                codes = [np.asarray([index[c] for c in p.categories], np.int32)[p.codes] for p in parts]
                cols[name] = Categorical(np.concatenate(codes) if codes else np.zeros(0, np.int32), categories)
            else:
                cols[name] = np.concatenate(parts)
        return cls(cols)

    def rows(self) -> list[dict]:
        """The table as one dict per row (for printing small tables)."""
        cols = {n: self[n] for n in self.names}
        return [{n: c[i] for n, c in cols.items()} for i in range(len(self))]

    @classmethod
    def from_rows(cls, rows: list[dict], names: list[str] | None = None) -> "Table":
        """A small table (e.g. one row per trial) from dicts with the same keys (``names``, else the first
        row's); None becomes NaN in a numeric column."""
        if names is None:
            if not rows:
                return cls({})
            names = list(rows[0])
        if not rows:
            return cls({n: np.zeros(0, dtype=object) for n in names})
        cols = {}
        for n in names:
            values = [r.get(n) for r in rows]
            if all(isinstance(x, str) for x in values):
                cols[n] = np.asarray(values, dtype=object)
            else:
                cols[n] = np.asarray([np.nan if x is None else x for x in values])
        return cls(cols)
