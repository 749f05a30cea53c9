"""A minimal, independent C3D writer for tests (Intel, float storage): edge cases ezc3d cannot write,
such as more than 65535 frames (TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD) or LABELS2."""

from __future__ import annotations

import struct

import numpy as np


def _param(group_id: int, name: str, ptype: int, dims: tuple, data: bytes) -> bytes:
    body = struct.pack("<bB", ptype, len(dims)) + bytes(dims) + data + b"\x00"  # description length 0
    nm = name.encode()
    return struct.pack("<bb", len(nm), group_id) + nm + struct.pack("<h", len(body) + 2) + body


def _group(group_id: int, name: str) -> bytes:
    nm = name.encode()
    return struct.pack("<bb", len(nm), -group_id) + nm + struct.pack("<h", 3) + b"\x00"


def _chars(strings: list[str]) -> tuple[tuple, bytes]:
    width = max([len(s) for s in strings] + [1])
    return (width, len(strings)), b"".join(s.ljust(width).encode() for s in strings)


def write(path, labels: list[str], xyz: np.ndarray, rate: float, units: str = "mm", first_frame: int = 1,
          labels_per_param: int = 255, *, data_start_shift: int = 0, param_scale: float = -1.0,
          param_rate: float | None = None, long_frames: int | None = None, pad: bool = False,
          int_scale: float | None = None, param_used: int | None = None,
          header_frames: tuple[int, int] | None = None) -> None:
    """... and, for the quirks readers meet: a POINT:DATA_START off by ``data_start_shift`` blocks, another
    POINT:SCALE or POINT:RATE than the header's, a POINT:LONG_FRAMES, the data padded to a whole block;
    ``int_scale``: int16 storage with that scale in the header (POINT:SCALE is ``param_scale``); another
    POINT:USED than the points stored (``param_used``); raw header first/last frame words
    (``header_frames``)."""
    xyz = np.asarray(xyz, dtype=np.float64)
    F, M, _ = xyz.shape
    params = [_group(1, "POINT"), _group(2, "TRIAL")]
    params.append(_param(1, "USED", 2, (), struct.pack("<h", M if param_used is None else param_used)))
    params.append(_param(1, "SCALE", 4, (), struct.pack("<f", param_scale)))
    params.append(_param(1, "RATE", 4, (), struct.pack("<f", rate if param_rate is None else param_rate)))
    if long_frames is not None:
        params.append(_param(1, "LONG_FRAMES", 4, (), struct.pack("<f", float(long_frames))))
    params.append(_param(1, "FRAMES", 2, (), struct.pack("<H", min(F, 65535))))
    for k in range(0, max(M, 1), labels_per_param):
        dims, data = _chars(labels[k : k + labels_per_param])
        params.append(_param(1, "LABELS" if k == 0 else f"LABELS{k // labels_per_param + 1}", -1, dims, data))
    dims, data = _chars([units])
    params.append(_param(1, "UNITS", -1, dims, data))
    last = first_frame + F - 1
    params.append(_param(2, "ACTUAL_START_FIELD", 2, (2,), struct.pack("<HH", first_frame & 0xFFFF, first_frame >> 16)))
    params.append(_param(2, "ACTUAL_END_FIELD", 2, (2,), struct.pack("<HH", last & 0xFFFF, last >> 16)))
    section = b"".join(params) + b"\x00\x00"
    n_blocks = (4 + len(section) + 511) // 512
    data_start = 2 + n_blocks + 1  # 1-based block number
    params_dsb = _param(1, "DATA_START", 2, (), struct.pack("<h", data_start + data_start_shift))
    section = b"".join(params[:3]) + params_dsb + b"".join(params[3:]) + b"\x00\x00"
    n_blocks = (4 + len(section) + 511) // 512
    assert 2 + n_blocks <= data_start
    header = bytearray(512)
    header[0], header[1] = 2, 0x50
    struct.pack_into("<HHHH", header, 2, M, 0, *(header_frames or (min(first_frame, 65535), min(last, 65535))))
    struct.pack_into("<f", header, 12, -1.0 if int_scale is None else int_scale)
    struct.pack_into("<H", header, 16, data_start)
    struct.pack_into("<f", header, 20, rate)
    psec = bytearray(n_blocks * 512)
    psec[0:4] = bytes([1, 80, n_blocks, 84])
    psec[4 : 4 + len(section)] = section
    pad_bytes = bytes((data_start - 1) * 512 - 512 - len(psec))
    if int_scale is None:
        frames = np.zeros((F, M, 4), dtype="<f4")
        frames[..., :3] = np.nan_to_num(xyz, nan=0.0)
    else:
        frames = np.zeros((F, M, 4), dtype="<i2")
        frames[..., :3] = np.round(np.nan_to_num(xyz, nan=0.0) / int_scale)
    frames[..., 3] = np.where(np.isnan(xyz).any(-1), -1, 0)
    data = frames.tobytes()
    if pad:
        data += bytes(-len(data) % 512)
    with open(path, "wb") as fh:
        fh.write(bytes(header) + bytes(psec) + pad_bytes + data)
