"""Middlebury ``.flo`` optical-flow files.

Layout (all little-endian): float32 magic 202021.25, int32 width, int32 height, then
``height × width`` row-major interleaved ``(u, v)`` float32 values, in pixels. The same layout as
``model/io/src/flo.rs``. Arrays here are ``(H, W, 2)`` float32.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MAGIC = np.float32(202021.25)
"""The float32 tag at the start of every ``.flo`` file."""


class FloError(ValueError):
    """A file that is not a well-formed ``.flo`` file, or an array that cannot be written as one."""


def read_flo(path: str | Path) -> np.ndarray:
    """Reads ``path`` into a float32 array of shape ``(H, W, 2)`` (u, v in px)."""
    data = Path(path).read_bytes()
    if len(data) < 12:
        raise FloError(f"{path}: truncated .flo header ({len(data)} bytes)")
    magic = np.frombuffer(data, "<f4", 1, 0)[0]
    if magic != MAGIC:
        raise FloError(f"{path}: not a .flo file (magic {magic!r})")
    w, h = (int(v) for v in np.frombuffer(data, "<i4", 2, 4))
    if w < 0 or h < 0:
        raise FloError(f"{path}: negative size {w}x{h}")
    need = 12 + 8 * w * h
    if len(data) != need:
        raise FloError(f"{path}: {len(data)} bytes, a {w}x{h} .flo file has {need}")
    return np.frombuffer(data, "<f4", 2 * w * h, 12).reshape(h, w, 2).astype(np.float32)


def write_flo(path: str | Path, flow: np.ndarray) -> None:
    """Writes an ``(H, W, 2)`` flow (any real dtype; stored as float32) to ``path``."""
    arr = np.asarray(flow)
    if arr.ndim != 3 or arr.shape[2] != 2:
        raise FloError(f"flow must have shape (H, W, 2), not {arr.shape}")
    if not np.issubdtype(arr.dtype, np.floating) and not np.issubdtype(arr.dtype, np.integer):
        raise FloError(f"flow must be real numbers, not {arr.dtype}")
    h, w = arr.shape[:2]
    header = MAGIC.astype("<f4").tobytes() + np.array([w, h], "<i4").tobytes()
    Path(path).write_bytes(header + np.ascontiguousarray(arr, dtype="<f4").tobytes())
