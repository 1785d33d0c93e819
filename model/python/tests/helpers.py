"""Test helpers: a PNG decoder independent of OpenCV, textured images, hand-made datasets."""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import cv2
import numpy as np


def read_png(path: str | Path) -> np.ndarray:
    """Decodes an 8-bit, non-interlaced gray or RGB PNG with zlib only (no OpenCV), so that the
    channel order of a file can be checked by something other than the code that wrote it."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    assert header is not None
    width, height, depth, color, _, _, interlace = header
    assert depth == 8 and interlace == 0 and color in (0, 2), f"unsupported PNG {header}"
    channels = 1 if color == 0 else 3
    raw = zlib.decompress(idat)
    stride = width * channels
    out = np.zeros((height, stride), np.int32)
    prev = np.zeros(stride, np.int32)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        line = np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        cur = np.zeros(stride, np.int32)
        for x in range(stride):
            a = cur[x - channels] if x >= channels else 0
            b = prev[x]
            c = prev[x - channels] if x >= channels else 0
            if kind == 0:
                pred = 0
            elif kind == 1:
                pred = a
            elif kind == 2:
                pred = b
            elif kind == 3:
                pred = (a + b) // 2
            else:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[x] = (line[x] + pred) & 0xFF
        out[y], prev = cur, cur
    return out.astype(np.uint8).reshape(height, width, channels).squeeze()


def texture(height: int, width: int, seed: int, sigma: float = 1.5) -> np.ndarray:
    """A band-limited random texture, ``(height, width)`` uint8 over most of 0..255: white noise
    blurred by a Gaussian of ``sigma`` px, contrast-stretched."""
    rng = np.random.default_rng(seed)
    noise = cv2.GaussianBlur(rng.standard_normal((height, width)), (0, 0), sigma)
    noise = (noise - noise.mean()) / noise.std()
    return np.clip(128 + 45 * noise, 0, 255).astype(np.uint8)


def translated_pair(height: int, width: int, dx: int, dy: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Frames a and b (gray uint8) of a textured plane moving by the integer ``(dx, dy)`` px:
    ``b[y + dy, x + dx] = a[y, x]``, so the true forward flow is ``(dx, dy)`` everywhere that
    stays in the frame. Both are crops of one larger texture, so no pixel is interpolated."""
    m = 2 * max(abs(dx), abs(dy)) + 2
    big = texture(height + 2 * m, width + 2 * m, seed)
    a = big[m : m + height, m : m + width]
    b = big[m - dy : m - dy + height, m - dx : m - dx + width]
    return a.copy(), b.copy()


def write_dataset(root: Path, pairs: list[tuple[np.ndarray, np.ndarray]], category: str = "RE") -> None:
    """A dataset folder of gray ``pairs`` (saved as RGB PNGs) with an index.json of split test."""
    entries = []
    for i, (a, b) in enumerate(pairs):
        folder = root / f"sample_{i:05d}"
        folder.mkdir(parents=True)
        for name, img in (("img1.png", a), ("img2.png", b)):
            cv2.imwrite(str(folder / name), cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
        entries.append({"sample": folder.name, "category": category, "split": "test", "seed": i})
    index = {"format": "gyrofuse-synth", "version": 1, "samples": entries}
    (root / "index.json").write_text(json.dumps(index))
