"""Converter from the official GHOF benchmark files to the gyrofuse dataset folder format.

``python -m gyrofuse_py ghof --npy GHOF_Clean_20230705.npy --out DIR`` reads the authors'
benchmark (REFERENCE §4): a pickled numpy object array of dicts, one per pair, with

- ``img1``, ``img2``: ``(600, 800, 3)`` uint8 frames a and b;
- ``homo``: the per-patch gyro homographies a → b, ``(P, 3, 3)`` or ``(P, 9)``;
- ``gt_flow``: the labelled forward flow a → b, ``(H, W, 2)`` px;
- ``split``: the category, ``RE``, ``Rain``, ``Dark``, ``Fog`` or ``SNOW``;
- ``homo_field`` (GHOF-Clean only): the ground-truth homography field, ``(H, W, 2)`` px,

and writes, per pair, ``DIR/sample_<N>/`` with ``img1.png``, ``img2.png`` (RGB PNG),
``flow.flo`` (0 where invalid), ``valid.png`` (255 where the label is finite and not the
Middlebury "unknown" sentinel, magnitude ≥ 1e9), ``camera_flow.flo`` + ``camera_valid.png`` from
``homo_field`` when present, ``gyro_homo.npy`` (float64 ``(P, 9)``, exactly the authors' values)
and ``meta.json``; then ``DIR/index.json`` with ``"source": "GHOF"``, each entry's ``category``
being the GHOF split (``SNOW`` normalised to ``Snow``) and ``split`` being ``test`` (the whole
benchmark is a test set). GHOF has no matched point pairs, so no ``points.json`` is written and
the metrics that need them are absent.

Channel order. The arrays are taken to be BGR: the authors' data pipeline reads frames with
``cv2.imread`` (BGR) and their test code (``model/data_loader.py``, ``test.py`` of
``lhaippp/GyroFlowPlus``) feeds the arrays to the network without any channel swap, the network
being trained on BGR / 255 (REFERENCE §3). The PNGs are therefore written through ``cv2.imwrite``,
which turns BGR arrays into RGB files. ``--rgb`` says the arrays are RGB instead. The assumption is
recorded in each ``meta.json``.

Loading a pickle runs code chosen by whoever made the file: convert only files you trust (the
official release).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

from .dataset import write_index
from .flo import write_flo

CATEGORIES = {"RE": "RE", "RAIN": "Rain", "DARK": "Dark", "FOG": "Fog", "SNOW": "Snow"}
"""GHOF split names (any case) → gyrofuse categories."""

UNKNOWN_FLOW = 1e9
"""Middlebury's threshold above which a flow component means "unknown"."""


class GhofError(ValueError):
    """A benchmark file or entry that does not have the structure described in the module doc."""


def category(split: object) -> str:
    """The gyrofuse category of a GHOF ``split`` value (``"SNOW"`` → ``"Snow"``)."""
    name = split.decode() if isinstance(split, bytes) else str(split)
    try:
        return CATEGORIES[name.strip().upper()]
    except KeyError:
        raise GhofError(f"unknown GHOF split {name!r} (expected one of RE, Rain, Dark, Fog, SNOW)") from None


def _image(entry: dict, key: str, i: int) -> np.ndarray:
    img = np.asarray(entry[key])
    if img.ndim != 3 or img.shape[2] != 3:
        raise GhofError(f"entry {i}: {key} has shape {img.shape}, expected (H, W, 3)")
    if img.dtype != np.uint8:
        if not np.issubdtype(img.dtype, np.number) or not np.all(np.isfinite(img)):
            raise GhofError(f"entry {i}: {key} is {img.dtype} with non-finite values")
        if img.min() < 0 or img.max() > 255:
            raise GhofError(f"entry {i}: {key} values outside 0..255")
        img = np.rint(img).astype(np.uint8)
    return img


def _field(entry: dict, key: str, i: int, height: int, width: int) -> np.ndarray:
    """An ``(H, W, 2)`` float32 field; a ``(2, H, W)`` one is transposed."""
    f = np.asarray(entry[key])
    if f.shape == (2, height, width) and f.shape != (height, width, 2):
        f = np.moveaxis(f, 0, -1)
    if f.shape != (height, width, 2):
        raise GhofError(f"entry {i}: {key} has shape {f.shape}, the frames need ({height}, {width}, 2)")
    if not np.issubdtype(f.dtype, np.floating) and not np.issubdtype(f.dtype, np.integer):
        raise GhofError(f"entry {i}: {key} is {f.dtype}, not numbers")
    return f.astype(np.float32)


def _valid(flow: np.ndarray) -> np.ndarray:
    return np.all(np.isfinite(flow), axis=2) & np.all(np.abs(flow) < UNKNOWN_FLOW, axis=2)


def _homographies(entry: dict, i: int) -> np.ndarray:
    h = np.asarray(entry["homo"], dtype=np.float64)
    if h.shape == (3, 3):
        h = h[None]
    if h.ndim == 3 and h.shape[1:] == (3, 3):
        h = h.reshape(len(h), 9)
    elif h.ndim == 4 and h.shape[0] == 1 and h.shape[2:] == (3, 3):  # a batch of one
        h = h.reshape(h.shape[1], 9)
    if h.ndim != 2 or h.shape[1] != 9 or len(h) == 0:
        raise GhofError(f"entry {i}: homo has shape {np.shape(entry['homo'])}, expected (P, 3, 3) or (P, 9)")
    return h


def convert_entry(entry: dict, i: int, out: Path, rgb: bool, source_file: str) -> dict:
    """Writes sample ``i`` of a benchmark array to ``out/sample_<i>/``; returns its index entry."""
    if not isinstance(entry, dict):
        raise GhofError(f"entry {i} is a {type(entry).__name__}, not a dict")
    missing = [k for k in ("img1", "img2", "homo", "gt_flow", "split") if k not in entry]
    if missing:
        raise GhofError(f"entry {i} lacks {', '.join(missing)}")
    cat = category(entry["split"])
    img1, img2 = _image(entry, "img1", i), _image(entry, "img2", i)
    if img1.shape != img2.shape:
        raise GhofError(f"entry {i}: img1 is {img1.shape}, img2 is {img2.shape}")
    height, width = img1.shape[:2]
    flow = _field(entry, "gt_flow", i, height, width)
    valid = _valid(flow)
    homo = _homographies(entry, i)
    camera = _field(entry, "homo_field", i, height, width) if entry.get("homo_field") is not None else None

    name = f"sample_{i:05d}"
    folder = out / name
    folder.mkdir(parents=True, exist_ok=True)
    for key, img in (("img1", img1), ("img2", img2)):
        bgr = img[:, :, ::-1] if rgb else img
        if not cv2.imwrite(str(folder / f"{key}.png"), np.ascontiguousarray(bgr)):
            raise GhofError(f"{folder / key}.png: could not write")
    write_flo(folder / "flow.flo", np.where(valid[..., None], flow, 0.0))
    cv2.imwrite(str(folder / "valid.png"), valid.astype(np.uint8) * 255)
    if camera is not None:
        camera_valid = _valid(camera)
        write_flo(folder / "camera_flow.flo", np.where(camera_valid[..., None], camera, 0.0))
        cv2.imwrite(str(folder / "camera_valid.png"), camera_valid.astype(np.uint8) * 255)
    else:
        for stale in ("camera_flow.flo", "camera_valid.png"):
            (folder / stale).unlink(missing_ok=True)
    np.save(folder / "gyro_homo.npy", homo)
    meta = {
        "source": "GHOF",
        "source_file": source_file,
        "source_index": i,
        "category": cat,
        "ghof_split": str(entry["split"]),
        "width": width,
        "height": height,
        "patches": len(homo),
        "input_channel_order": "RGB" if rgb else "BGR (assumed: the authors read frames with cv2.imread)",
        "valid_fraction": float(valid.mean()),
        "has_homo_field": camera is not None,
    }
    (folder / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    return {"sample": name, "category": cat, "split": "test", "source_index": i}


def load(npy: str | Path) -> np.ndarray:
    """Loads a benchmark file: a 1-D object array (``allow_pickle``; trusted files only)."""
    arr = np.load(npy, allow_pickle=True)
    if arr.dtype != object or arr.ndim != 1:
        raise GhofError(f"{npy}: a {arr.dtype} array of shape {arr.shape}, not a 1-D object array of dicts")
    return arr


def convert(npy: str | Path, out: str | Path, rgb: bool = False, limit: int | None = None) -> list[dict]:
    """Converts the benchmark file ``npy`` into the dataset folder ``out``; returns the index."""
    arr = load(npy)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n = len(arr) if limit is None else min(limit, len(arr))
    entries = [convert_entry(arr[i], i, out, rgb, Path(npy).name) for i in range(n)]
    write_index(out, entries, source="GHOF", source_file=Path(npy).name)
    return entries


def main(argv: list[str] | None = None) -> int:
    """The ``ghof`` command; returns the exit status (0, or 1 on a malformed file)."""
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py ghof", description=__doc__.split("\n")[0])
    p.add_argument("--npy", type=Path, required=True, help="GHOF_{Clean,Final}_20230705.npy")
    p.add_argument("--out", type=Path, required=True, help="dataset folder (created)")
    p.add_argument("--rgb", action="store_true", help="the arrays are RGB, not BGR")
    p.add_argument("--limit", type=int, help="convert only the first N pairs")
    args = p.parse_args(argv)
    try:
        entries = convert(args.npy, args.out, args.rgb, args.limit)
    except (GhofError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    counts: dict[str, int] = {}
    for e in entries:
        counts[e["category"]] = counts.get(e["category"], 0) + 1
    print(f"wrote {len(entries)} samples to {args.out}: {counts}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
