"""Training and validation pairs with the gyro field of ``gyrofuse-core``.

A dataset folder is ``gyrofuse synth``'s (``index.json`` + ``sample_*/img1.png, img2.png,
recording.txt``) or GHOF's training layout (``sample_*/img1.png, img2.png, gyro_homo.npy``, no
index: :func:`index_ghof_training_folder` writes one, every sample in split ``train``). The gyro
fields are never computed in Python: :func:`gyro_fields` runs ``gyrofuse gyro-fields``, which
writes ``gyro_<mode>_forward.flo`` and ``gyro_<mode>_backward.flo`` (frame size, px) into each
sample folder with the same core code the device runs, and reads them back.

:class:`PairSet` loads a split into memory at the network's input size: frames resized with
:func:`gyrofuse_py.net.layers.resize` (RGB / 255, bilinear, half-pixel centres) and the gyro
fields with :func:`~gyrofuse_py.net.layers.resize_flow` — the pre-processing of the runtime.
:meth:`PairSet.batch` draws random crops and horizontal flips (the flip negates the fields' x).
With ``truth=True`` a :class:`PairSet` also holds each sample's exact flow (``flow.flo``, resized
and rescaled as the gyro field is) and validity mask (``valid.png``, nearest), and with
``camera=True`` its camera-motion field (``camera_flow.flo``, ``camera_valid.png``), for the
supervised stage of ``train``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from ..dataset import DatasetError, Sample, load_index, write_index
from ..flo import read_flo
from ..net.layers import resize, resize_flow

GYRO_MODES = ("banded", "slerp", "per-row")
"""Gyro-field modes of ``gyrofuse-core`` the network can be trained with."""


def gyrofuse_binary() -> str:
    """The ``gyrofuse`` tool: ``$GYROFUSE_BIN``, else ``target/release/gyrofuse`` or
    ``target/debug/gyrofuse`` of this checkout, else ``gyrofuse`` on the PATH."""
    env = os.environ.get("GYROFUSE_BIN")
    if env:
        return env
    root = Path(__file__).resolve().parents[4]
    for profile in ("release", "debug"):
        candidate = root / "target" / profile / "gyrofuse"
        if candidate.is_file():
            return str(candidate)
    found = shutil.which("gyrofuse")
    if found:
        return found
    raise DatasetError("no gyrofuse tool: build it (cargo build --release -p gyrofuse-cli) or set GYROFUSE_BIN")


def index_ghof_training_folder(folder: str | Path) -> int:
    """Writes ``index.json`` for a GHOF training folder (``sample_*`` with ``img1.png``,
    ``img2.png``, ``gyro_homo.npy``) that has none; returns the number of samples."""
    root = Path(folder)
    names = sorted(p.name for p in root.iterdir() if p.is_dir() and (p / "gyro_homo.npy").is_file())
    if not names:
        raise DatasetError(f"{root}: no index.json and no sample folder with gyro_homo.npy")
    entries = [{"sample": n, "category": "GHOF", "split": "train"} for n in names]
    write_index(root, entries, source="GHOF training folder")
    return len(names)


def field_names(mode: str) -> tuple[str, str]:
    """The files ``gyrofuse gyro-fields --mode <mode>`` writes into a sample folder."""
    return f"gyro_{mode}_forward.flo", f"gyro_{mode}_backward.flo"


SAMPLE_INPUTS = ("recording.txt", "gyro_homo.npy", "flow.flo", "camera_flow.flo", "img1.png")
"""What ``gyrofuse gyro-fields`` reads of a sample folder: its gyro, and what sizes its frames."""


def gyro_fields(samples: list[Sample], mode: str, keep: bool = False, chunk: int = 64):
    """Yields ``(sample, forward, backward)`` (frame-size ``(H, W, 2)`` float32 px) for every
    sample. Fields already on disk are read; the others are computed by ``gyrofuse gyro-fields``
    in chunks, in a private temporary folder of per-sample links to the sample's inputs, so that
    runs sharing a dataset never see each other's files half-written or deleted; with ``keep``
    they are then moved into the sample folders (an atomic rename; 800×600 fields are 3.8 MB
    each)."""
    if mode not in GYRO_MODES:
        raise DatasetError(f"unknown gyro mode {mode!r} (known: {', '.join(GYRO_MODES)})")
    names = field_names(mode)
    for start in range(0, len(samples), chunk):
        part = samples[start : start + chunk]
        missing = [s for s in part if not all((s.folder / n).is_file() for n in names)]
        with tempfile.TemporaryDirectory(prefix="gyrofuse-fields-") as tmp:
            if missing:
                _run_gyro_fields(missing, mode, Path(tmp))
            written = {s.name for s in missing}
            for s in part:
                folder = Path(tmp) / s.name if s.name in written else s.folder
                fw, bw = (read_flo(folder / n) for n in names)
                if s.name in written and keep:
                    for n in names:
                        os.replace(folder / n, s.folder / n)
                yield s, fw, bw


def _run_gyro_fields(samples: list[Sample], mode: str, tmp: Path) -> None:
    entries = []
    for s in samples:
        (tmp / s.name).mkdir()
        for name in SAMPLE_INPUTS:
            if (s.folder / name).is_file():
                os.symlink((s.folder / name).resolve(), tmp / s.name / name)
        entries.append({"sample": s.name, "category": s.category, "split": s.split})
    write_index(tmp, entries)
    cmd = [gyrofuse_binary(), "gyro-fields", "--data", str(tmp), "--split", "all", "--mode", mode]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise DatasetError(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")


def select(data: str | Path, split: str, limit: int | None = None) -> list[Sample]:
    """The samples of ``split`` (``all``: every split) of a dataset folder, indexing a GHOF
    training folder first when it has no ``index.json``."""
    root = Path(data)
    if not (root / "index.json").is_file():
        index_ghof_training_folder(root)
    samples = [s for s in load_index(root) if split == "all" or s.split == split]
    if limit is not None:
        samples = samples[:limit]
    if not samples:
        raise DatasetError(f"{data}: no sample in split {split!r}")
    return samples


def read_rgb(path: Path) -> np.ndarray:
    """An 8-bit image file as ``(H, W, 3)`` uint8 RGB."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise DatasetError(f"{path}: missing or not a readable image")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def to_tensor(rgb: np.ndarray) -> torch.Tensor:
    """``(H, W, 3)`` uint8 RGB → ``(1, 3, H, W)`` float32 in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).unsqueeze(0).float() / 255.0


def flow_to_tensor(flow: np.ndarray) -> torch.Tensor:
    """``(H, W, 2)`` → ``(1, 2, H, W)`` float32."""
    return torch.from_numpy(np.ascontiguousarray(flow, dtype=np.float32)).permute(2, 0, 1).unsqueeze(0)


def preprocess(frame_a: np.ndarray, frame_b: np.ndarray, gyro: np.ndarray, size: tuple[int, int]):
    """The network's inputs at ``size`` = (height, width) from frames (H, W, 3 uint8 RGB) and a
    gyro field (H, W, 2 px) at the frame size: exactly what the runtime does."""
    a = resize(to_tensor(frame_a), size)
    b = resize(to_tensor(frame_b), size)
    g = resize_flow(flow_to_tensor(gyro), size)
    return a, b, g


def to_frame_flow(flow_net: torch.Tensor, gyro_net: torch.Tensor, gyro_frame: np.ndarray) -> np.ndarray:
    """A flow of the network (1, 2, h, w) at the frame size (H, W, 2): the frame-size gyro field
    plus the resized residual ``flow − gyro input``, so that where the network keeps the gyro
    field the frame-size field is kept exactly (the runtime does the same)."""
    h, w = gyro_frame.shape[:2]
    residual = resize_flow(flow_net - gyro_net, (h, w))
    return gyro_frame + residual[0].permute(1, 2, 0).numpy()


@dataclass
class Pair:
    """One sample at the network's input size: frames (3, h, w) float32, forward and backward gyro
    fields (2, h, w); ``sample`` names where it came from."""

    sample: Sample
    frame_a: torch.Tensor
    frame_b: torch.Tensor
    gyro_forward: torch.Tensor
    gyro_backward: torch.Tensor
    truth: torch.Tensor | None = None
    """The exact flow a → b (2, h, w), px at the input size; with ``PairSet(truth=True)`` only."""
    valid: torch.Tensor | None = None
    """Where ``truth`` is defined (1, h, w), 1 or 0."""
    camera: torch.Tensor | None = None
    """The exact camera-motion field a → b (the static scene's flow, movers removed), like ``truth``."""
    camera_valid: torch.Tensor | None = None
    """Where ``camera`` is defined."""


def read_mask(path: Path) -> np.ndarray:
    """An 8-bit mask PNG as a bool array (true where > 127)."""
    m = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if m is None:
        raise FileNotFoundError(f"{path}: missing or unreadable mask")
    return m > 127


def read_truth(folder: Path, size: tuple[int, int], flow_name: str = "flow.flo",
               mask_name: str = "valid.png") -> tuple[torch.Tensor, torch.Tensor]:
    """A ``gyrofuse synth`` sample's exact flow ``(1, 2, h, w)`` and validity mask ``(1, 1, h, w)``
    at the input ``size``: the flow resized and rescaled as the gyro field is, the mask nearest
    (``camera_flow.flo`` and ``camera_valid.png`` for the camera-motion field)."""
    flow, mask = folder / flow_name, folder / mask_name
    if not flow.is_file() or not mask.is_file():
        raise DatasetError(f"{folder}: no ground truth ({flow_name}, {mask_name}) for a supervised stage")
    try:
        truth = resize_flow(flow_to_tensor(read_flo(flow)), size)
        valid = torch.from_numpy(read_mask(mask).astype(np.float32))[None, None]
    except (ValueError, FileNotFoundError) as e:
        raise DatasetError(f"{folder}: unreadable ground truth: {e}") from None
    valid = (torch.nn.functional.interpolate(valid, size=size, mode="nearest") > 0.5).float()
    return truth, valid


class PairSet:
    """The samples of one split of a dataset folder, in memory at the network's input size."""

    def __init__(self, data: str | Path, split: str, mode: str, size: tuple[int, int], limit: int | None = None, progress=None,
                 truth: bool = False, camera: bool = False):
        samples = select(data, split, limit)
        self.size = tuple(size)
        self.mode = mode
        self.pairs = []
        fields = gyro_fields(samples, mode)
        for s, gf, gb in fields if progress is None else progress(fields, total=len(samples)):
            a_img, b_img = read_rgb(s.folder / "img1.png"), read_rgb(s.folder / "img2.png")
            if gf.shape[:2] != a_img.shape[:2] or gb.shape[:2] != a_img.shape[:2] or b_img.shape != a_img.shape:
                raise DatasetError(f"{s.folder}: frames and gyro fields differ in size")
            a, b, g = preprocess(a_img, b_img, gf, self.size)
            g_b = resize_flow(flow_to_tensor(gb), self.size)
            pair = Pair(s, a[0], b[0], g[0], g_b[0])
            if truth:
                t, v = read_truth(s.folder, self.size)
                pair.truth, pair.valid = t[0], v[0]
            if truth and camera:
                c, cv = read_truth(s.folder, self.size, "camera_flow.flo", "camera_valid.png")
                pair.camera, pair.camera_valid = c[0], cv[0]
            self.pairs.append(pair)

    def __len__(self) -> int:
        return len(self.pairs)

    def batch(self, indices, crop: tuple[int, int] | None, rng: np.random.Generator, flip: bool = True):
        """Stacked ``(a, b, G_ab, G_ba)`` for ``indices``, each randomly cropped to ``crop``
        (height, width) and flipped left–right with probability 1/2 when ``flip``; with the truth
        loaded, ``(a, b, G_ab, G_ba, truth, valid)``, and with the camera-motion field too
        ``(a, b, G_ab, G_ba, truth, valid, camera, camera_valid)``."""
        first = self.pairs[indices[0]] if len(indices) else None
        with_truth = first is not None and first.truth is not None
        with_camera = with_truth and first.camera is not None
        out = [[] for _ in range(4 + 2 * with_truth + 2 * with_camera)]
        for i in indices:
            p = self.pairs[i]
            tensors = [p.frame_a, p.frame_b, p.gyro_forward, p.gyro_backward]
            if with_truth:
                tensors += [p.truth, p.valid]
            if with_camera:
                tensors += [p.camera, p.camera_valid]
            h, w = self.size
            if crop is not None and tuple(crop) != (h, w):
                ch, cw = crop
                y0 = int(rng.integers(0, h - ch + 1))
                x0 = int(rng.integers(0, w - cw + 1))
                tensors = [t[:, y0 : y0 + ch, x0 : x0 + cw] for t in tensors]
            if flip and rng.random() < 0.5:
                tensors = [t.flip(-1) for t in tensors]
                tensors[2] = tensors[2] * torch.tensor([-1.0, 1.0]).view(2, 1, 1)
                tensors[3] = tensors[3] * torch.tensor([-1.0, 1.0]).view(2, 1, 1)
                for k in (4, 6)[: with_truth + with_camera]:
                    tensors[k] = tensors[k] * torch.tensor([-1.0, 1.0]).view(2, 1, 1)
            for k, t in enumerate(tensors):
                out[k].append(t)
        return [torch.stack(x) for x in out]


def jitter_gyro(gyro: torch.Tensor, px: float, rng: np.random.Generator, share: float = 1.0) -> torch.Tensor:
    """``gyro`` ``(N, 2, H, W)`` plus a constant error per pair, uniform in ±``px`` px per axis,
    on a random ``share`` of the pairs (the rest keep their gyro field, so that the network also
    learns to keep a right one).

    Why (docs/network.md, "What keeps the learned layers from learning"): a network shown only
    pairs whose gyro field is right almost everywhere, as the benchmark's are outside the movers,
    learns no matching at all, in any number of steps tried; pairs whose whole frame is off the
    gyro field teach it, and the movers with them."""
    if px <= 0:
        return gyro
    error = (rng.random((gyro.shape[0], 2, 1, 1)) * 2 - 1) * px
    if share < 1.0:
        error *= rng.random((gyro.shape[0], 1, 1, 1)) < share
    return gyro + torch.from_numpy(error.astype(np.float32)).to(gyro.device)
