"""The dataset folder written by ``gyrofuse synth`` (and by :mod:`gyrofuse_py.ghof`).

``<data>/index.json`` is ``{"format": "gyrofuse-synth", "version": 1, "samples": [...]}`` with
entries ``{"sample": "sample_00000", "category": "RE", "split": "test", ...}``; each
``<data>/<sample>/`` holds ``img1.png`` (frame a), ``img2.png`` (frame b), the ground truth and
``meta.json`` (model/synth/src/dataset.rs, the eval contract). This module reads the index and
the images; it does not read the ground truth the baselines must not see.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

FORMAT = "gyrofuse-synth"
"""The ``format`` field of every index this package reads or writes."""
VERSION = 1
"""The ``version`` field it understands."""


class DatasetError(ValueError):
    """A dataset folder that is missing or malformed."""


@dataclass(frozen=True)
class Sample:
    """One index entry: the sample's folder name, category (RE, Dark, Fog, Rain, Snow), split."""

    name: str
    category: str
    split: str
    folder: Path

    def image(self, which: int) -> np.ndarray:
        """Frame a (``which = 1``) or frame b (``which = 2``) as an ``(H, W, 3)`` uint8 BGR array
        (OpenCV's channel order; the PNG on disk is RGB)."""
        path = self.folder / f"img{which}.png"
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise DatasetError(f"{path}: missing or not a readable image")
        return img

    def gray(self, which: int) -> np.ndarray:
        """Frame a or b as an ``(H, W)`` uint8 luma image (OpenCV's BT.601 weights)."""
        return cv2.cvtColor(self.image(which), cv2.COLOR_BGR2GRAY)


def load_index(data: str | Path) -> list[Sample]:
    """Reads ``<data>/index.json`` and returns its samples in index order."""
    root = Path(data)
    path = root / "index.json"
    try:
        index = json.loads(path.read_text())
    except FileNotFoundError:
        raise DatasetError(f"{path}: no index.json (is {root} a gyrofuse dataset folder?)") from None
    except json.JSONDecodeError as e:
        raise DatasetError(f"{path}: not JSON: {e}") from None
    if not isinstance(index, dict) or index.get("format") != FORMAT:
        raise DatasetError(f"{path}: format is not {FORMAT!r}")
    if index.get("version") != VERSION:
        raise DatasetError(f"{path}: version {index.get('version')!r}, this reader knows {VERSION}")
    entries = index.get("samples")
    if not isinstance(entries, list):
        raise DatasetError(f"{path}: 'samples' is not a list")
    samples = []
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or not isinstance(e.get("sample"), str):
            raise DatasetError(f"{path}: entry {i} has no 'sample' name")
        name = e["sample"]
        if "/" in name or "\\" in name or name in ("", ".", ".."):
            raise DatasetError(f"{path}: entry {i}: bad sample name {name!r}")
        samples.append(Sample(name, str(e.get("category", "")), str(e.get("split", "")), root / name))
    return samples


def write_index(data: str | Path, entries: list[dict], **extra: object) -> None:
    """Writes ``<data>/index.json`` for ``entries`` (one dict per sample), with ``extra`` top-level
    fields (for example ``source="GHOF"``)."""
    index = {"format": FORMAT, "version": VERSION, **extra, "samples": entries}
    (Path(data) / "index.json").write_text(json.dumps(index, indent=2) + "\n")
