"""numpy <-> pyarrow through raw buffers.

pyarrow's own conversions (``pa.array``, ``to_numpy``) import pandas on first use, which costs about
0.2 s per command; building arrays from buffers does not, and copies nothing that need not be copied.
"""

from __future__ import annotations

import numpy as np


def float_array(values: np.ndarray):
    """A float64 pyarrow array; NaN becomes null (an empty CSV cell)."""
    import pyarrow as pa

    v = np.ascontiguousarray(values, dtype=np.float64)
    nan = np.isnan(v)
    validity = pa.py_buffer(np.packbits(~nan, bitorder="little")) if nan.any() else None
    return pa.Array.from_buffers(pa.float64(), len(v), [validity, pa.py_buffer(v)], null_count=int(nan.sum()))


def int_array(values: np.ndarray):
    """An integer pyarrow array of the same width (int16 stays int16)."""
    import pyarrow as pa

    v = np.ascontiguousarray(values)
    kinds = {1: pa.int8(), 2: pa.int16(), 4: pa.int32(), 8: pa.int64()}
    if v.dtype.kind == "u" or v.dtype.kind == "b":
        v = v.astype(np.int64)
    return pa.Array.from_buffers(kinds[v.dtype.itemsize], len(v), [None, pa.py_buffer(v)])


def string_array(strings: list[str]):
    import pyarrow as pa

    encoded = [s.encode("utf-8") for s in strings]
    offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
    offsets[1:] = np.cumsum([len(b) for b in encoded])
    buffers = [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))]
    return pa.Array.from_buffers(pa.string(), len(encoded), buffers)


def dictionary_array(codes: np.ndarray, categories: list[str]):
    import pyarrow as pa

    c = np.ascontiguousarray(codes, dtype=np.int32)
    indices = pa.Array.from_buffers(pa.int32(), len(c), [None, pa.py_buffer(c)])
    return pa.DictionaryArray.from_arrays(indices, string_array(categories))


def to_float64(column) -> np.ndarray:
    """A float64 pyarrow (chunked) array as numpy, NaN where null."""
    chunks = column.chunks if hasattr(column, "chunks") else [column]
    parts = []
    for c in chunks:
        n, off = len(c), c.offset
        validity, data = c.buffers()[0], c.buffers()[1]
        values = np.frombuffer(data, dtype=np.float64, count=off + n)[off:].copy() if n else np.zeros(0)
        if validity is not None and c.null_count:
            bits = np.unpackbits(np.frombuffer(validity, dtype=np.uint8), bitorder="little")[off : off + n]
            values[bits == 0] = np.nan
        parts.append(values)
    if not parts:
        return np.zeros(0)
    return parts[0] if len(parts) == 1 else np.concatenate(parts)
