"""Running a trained network on frame pairs at the frame size, and writing predictions for
``gyrofuse eval`` (``<out>/<sample>/flow.flo``, ``homography.json``, ``method.json``).

The frame-size outputs are built as the runtime builds them (:func:`~.data.to_frame_flow`): the
frame-size gyro field of ``gyrofuse-core`` plus the network's residual resized to the frame size.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import torch

from ..flo import read_flo, write_flo
from . import homography
from .data import gyro_fields, preprocess, read_rgb, select, to_frame_flow


def run_pair(net, frame_a: np.ndarray, frame_b: np.ndarray, gyro: np.ndarray) -> dict:
    """Flow, fusion map and homography field (frame size, numpy) and the fitted 3×3 H for one
    pair of RGB uint8 frames with the frame-size forward gyro field ``gyro`` (H, W, 2)."""
    size = tuple(net.cfg.input_size)
    a, b, g = preprocess(frame_a, frame_b, gyro, size)
    with torch.no_grad():
        out = net(a, b, g)
    flow = to_frame_flow(out.flow, g, gyro)
    hfield = to_frame_flow(out.homography_field, g, gyro)
    h, w = gyro.shape[:2]
    fmap = cv2.resize(out.fusion_map[0, 0].numpy(), (w, h), interpolation=cv2.INTER_LINEAR)
    return {"flow": flow, "fusion_map": fmap, "homography_field": hfield, "homography": homography.fit_homography(hfield)}


def aepe(flow: np.ndarray, truth: np.ndarray, valid: np.ndarray) -> float:
    """Mean end-point error over the pixels where ``valid`` is true."""
    err = np.sqrt(((flow - truth) ** 2).sum(-1))
    return float(err[valid].mean()) if valid.any() else 0.0


def read_mask(path: Path) -> np.ndarray:
    """An 8-bit mask PNG as a bool array (true where > 127)."""
    m = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if m is None:
        raise FileNotFoundError(f"{path}: missing or unreadable mask")
    return m > 127


def validate(net, data: str | Path, split: str, mode: str, limit: int | None = None) -> dict:
    """AEPE per category and averaged (mean of category means, as the paper) of the network's
    flow and of the gyro field alone, on ``split`` of a ``gyrofuse synth`` folder (ground truth
    used for scoring only)."""
    per = {}
    was_training = net.training
    net.eval()
    for s, gyro, _ in gyro_fields(select(data, split, limit), mode, keep=True):
        out = run_pair(net, read_rgb(s.folder / "img1.png"), read_rgb(s.folder / "img2.png"), gyro)
        truth = read_flo(s.folder / "flow.flo")
        valid = read_mask(s.folder / "valid.png")
        row = per.setdefault(s.category, {"net": [], "gyro": []})
        row["net"].append(aepe(out["flow"], truth, valid))
        row["gyro"].append(aepe(gyro, truth, valid))
    net.train(was_training)
    report = {c: {k: float(np.mean(v)) for k, v in row.items()} for c, row in per.items()}
    report["Avg"] = {k: float(np.mean([report[c][k] for c in per])) for k in ("net", "gyro")}
    return report


def write_predictions(net, data: str | Path, split: str, mode: str, out: str | Path, name: str, progress=None) -> None:
    """Writes three prediction folders for ``gyrofuse eval``: ``<out>/flow`` (the fused flow),
    ``<out>/homography-field`` (the HD's dense homography field, as a flow) and
    ``<out>/homography`` (the 3×3 fitted to it, ``homography.json``)."""
    out = Path(out)
    kinds = {
        "flow": ("flow", f"{name}: fused flow (SGF)"),
        "homography-field": ("flow", f"{name}: homography field (HD)"),
        "homography": ("homography", f"{name}: 3x3 homography fitted to the HD field"),
    }
    for folder, (kind, details) in kinds.items():
        (out / folder).mkdir(parents=True, exist_ok=True)
        (out / folder / "method.json").write_text(json.dumps({"name": f"{name} {folder}", "kind": kind, "details": details}) + "\n")
    samples = select(data, split)
    net.eval()
    fields = gyro_fields(samples, mode)
    for s, gyro, _ in fields if progress is None else progress(fields, total=len(samples)):
        res = run_pair(net, read_rgb(s.folder / "img1.png"), read_rgb(s.folder / "img2.png"), gyro)
        for folder in kinds:
            (out / folder / s.name).mkdir(exist_ok=True)
        write_flo(out / "flow" / s.name / "flow.flo", res["flow"])
        write_flo(out / "homography-field" / s.name / "flow.flo", res["homography_field"])
        (out / "homography" / s.name / "homography.json").write_text(json.dumps({"h": [float(v) for v in res["homography"].ravel()]}) + "\n")
