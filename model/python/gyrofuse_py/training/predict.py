"""Running a trained network on frame pairs at the frame size, and writing predictions for
``gyrofuse eval`` (``<out>/<sample>/flow.flo``, ``homography.json``, ``method.json``).

The frame-size outputs are built as the runtime builds them (:func:`~.data.to_frame_flow`): the
frame-size gyro field of ``gyrofuse-core`` plus the network's residual resized to the frame size.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import torch

from ..flo import read_flo, write_flo
from ..net import homography
from .checkpoint import load_network
from .data import gyro_fields, preprocess, read_mask, read_rgb, select, to_frame_flow


class OnnxNetwork:
    """An exported ``.onnx`` run by onnxruntime, callable like the PyTorch network on
    ``(frame_a, frame_b, gyro_field)`` tensors (returns an object with ``flow``,
    ``fusion_map``, ``homography_field`` and ``network_flow``, which is ``flow`` for a graph
    exported before that output existed)."""

    def __init__(self, path: str | Path, threads: int = 0):
        import onnx
        import onnxruntime as ort

        meta = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
        options = ort.SessionOptions()
        if threads:
            options.intra_op_num_threads = threads
        self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        names = {o.name for o in self.session.get_outputs()}
        self.outputs = ["flow", "fusion_map", "homography_field"] + (["network_flow"] if "network_flow" in names else [])
        self.input_size = (int(meta["gyrofuse.input_height"]), int(meta["gyrofuse.input_width"]))
        self.gyro_mode = meta.get("gyrofuse.gyro_mode", "slerp")
        self.training = False

    def eval(self):
        return self

    def train(self, mode: bool = True):
        return self

    def __call__(self, a, b, g):
        values = self.session.run(self.outputs, {"frame_a": a.numpy(), "frame_b": b.numpy(), "gyro_field": g.numpy()})

        class Out:
            pass

        out = Out()
        out.flow, out.fusion_map, out.homography_field = (torch.from_numpy(x) for x in values[:3])
        out.network_flow = torch.from_numpy(values[3]) if len(values) > 3 else out.flow
        return out


def input_size(net) -> tuple[int, int]:
    """(height, width) of a PyTorch network or an :class:`OnnxNetwork`."""
    return tuple(net.cfg.input_size) if hasattr(net, "cfg") else net.input_size


def run_pair(net, frame_a: np.ndarray, frame_b: np.ndarray, gyro: np.ndarray) -> dict:
    """Flow, network flow, fusion map and homography field (frame size, numpy) and the fitted 3×3 H for one
    pair of RGB uint8 frames with the frame-size forward gyro field ``gyro`` (H, W, 2).
    ``net``: the PyTorch network or an :class:`OnnxNetwork`."""
    a, b, g = preprocess(frame_a, frame_b, gyro, input_size(net))
    with torch.no_grad():
        out = net(a, b, g)
    flow = to_frame_flow(out.flow, g, gyro)
    network_flow = to_frame_flow(out.network_flow, g, gyro)
    hfield = to_frame_flow(out.homography_field, g, gyro)
    h, w = gyro.shape[:2]
    fmap = cv2.resize(out.fusion_map[0, 0].numpy(), (w, h), interpolation=cv2.INTER_LINEAR)
    return {"flow": flow, "network_flow": network_flow, "fusion_map": fmap, "homography_field": hfield,
            "homography": homography.fit_homography(hfield)}


def aepe(flow: np.ndarray, truth: np.ndarray, valid: np.ndarray) -> float:
    """Mean end-point error over the pixels where ``valid`` is true."""
    err = np.sqrt(((flow - truth) ** 2).sum(-1))
    return float(err[valid].mean()) if valid.any() else 0.0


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


def validation_line(report: dict) -> str:
    """A :func:`validate` report on one line: ``val AEPE net/gyro: RE 1.320/1.319 ...``."""
    return "val AEPE net/gyro: " + " ".join(f"{c} {v['net']:.3f}/{v['gyro']:.3f}" for c, v in report.items())


def write_predictions(net, data: str | Path, split: str, mode: str, out: str | Path, name: str, progress=None, real=None) -> None:
    """Writes four prediction folders for ``gyrofuse eval``: ``<out>/flow`` (the fused flow),
    ``<out>/network-flow`` (the flow before the motion search, ``Outputs.network_flow``),
    ``<out>/homography-field`` (the HD's dense homography field, as a flow) and
    ``<out>/homography`` (the 3×3 fitted to it, ``homography.json``)."""
    out = Path(out)
    kinds = {
        "flow": ("flow", f"{name}: fused flow (SGF)"),
        "network-flow": ("flow", f"{name}: network flow (before the motion search)"),
        "homography-field": ("flow", f"{name}: homography field (HD)"),
        "homography": ("homography", f"{name}: 3x3 homography fitted to the HD field"),
    }
    for folder, (kind, details) in kinds.items():
        (out / folder).mkdir(parents=True, exist_ok=True)
        (out / folder / "method.json").write_text(json.dumps({"name": f"{name} {folder}", "kind": kind, "details": details}) + "\n")
    net.eval()
    if real is None:
        samples = select(data, split)
        fields = gyro_fields(samples, mode)
        items = ((s.name, read_rgb(s.folder / "img1.png"), read_rgb(s.folder / "img2.png"), gyro) for s, gyro, _ in fields)
        total = len(samples)
    else:
        items, total = real_pairs(*real, mode=mode), len(real[3])
    for folder_name, a, b, gyro in items if progress is None else progress(items, total=total):
        res = run_pair(net, a, b, gyro)
        for folder in kinds:
            (out / folder / folder_name).mkdir(exist_ok=True)
        write_flo(out / "flow" / folder_name / "flow.flo", res["flow"])
        write_flo(out / "network-flow" / folder_name / "flow.flo", res["network_flow"])
        write_flo(out / "homography-field" / folder_name / "flow.flo", res["homography_field"])
        (out / "homography" / folder_name / "homography.json").write_text(json.dumps({"h": [float(v) for v in res["homography"].ravel()]}) + "\n")


def real_pairs(frames: str | Path, log: str | Path, camera: str | Path | None, pairs, mode: str):
    """Yields ``("pair_N", frame N, frame N + 1, gyro field N → N + 1)`` for a recorded log and its
    frames folder (numbered by the trailing digits of each name, as ``gyrofuse eval --real``);
    the gyro field from ``gyrofuse field``."""
    import subprocess
    import tempfile

    from .data import gyrofuse_binary

    by_number = {}
    for p in Path(frames).iterdir():
        digits = re.search(r"(\d+)$", p.stem)
        if digits and p.suffix.lower() in (".jpg", ".jpeg", ".png"):
            by_number[int(digits.group(1))] = p
    for n in pairs:
        if n not in by_number or n + 1 not in by_number:
            raise FileNotFoundError(f"{frames}: no frames {n} and {n + 1}")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "gyro.flo"
            cmd = [gyrofuse_binary(), "field", "--log", str(log), "--pair", str(n), "--mode", mode, "--out", str(path)]
            if camera:
                cmd += ["--camera", str(camera)]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                raise RuntimeError(f"{' '.join(cmd)}: {done.stderr.strip()}")
            gyro = read_flo(path)
        yield f"pair_{n}", read_rgb(by_number[n]), read_rgb(by_number[n + 1]), gyro


def load(path: str | Path, threads: int = 0):
    """A network from a ``checkpoint.pt`` (PyTorch) or an ``.onnx`` (onnxruntime), and its gyro
    mode."""
    if str(path).endswith(".onnx"):
        net = OnnxNetwork(path, threads)
        return net, net.gyro_mode
    net, ckpt = load_network(path)
    return net, ckpt.get("gyro_mode", "slerp")


def main(argv: list[str] | None = None) -> int:
    """``python -m gyrofuse_py predict``: prediction folders for ``gyrofuse eval``."""
    import argparse
    import sys

    p = argparse.ArgumentParser(prog="python -m gyrofuse_py predict", description="Predictions of a trained network for gyrofuse eval")
    p.add_argument("--model", required=True, help="checkpoint.pt (PyTorch) or .onnx (onnxruntime)")
    p.add_argument("--out", required=True, help="folder: flow/, network-flow/, homography-field/, homography/ are written in it")
    p.add_argument("--name", default="GyroFlow+")
    p.add_argument("--data", help="dataset folder (gyrofuse synth)")
    p.add_argument("--split", default="test")
    p.add_argument("--real-frames", help="real mode: the frames folder")
    p.add_argument("--real-log", help="real mode: the recorded log")
    p.add_argument("--real-camera", help="real mode: camera profile")
    p.add_argument("--real-pairs", help="real mode: A..B (inclusive), first frames of the pairs")
    p.add_argument("--threads", type=int, default=0)
    args = p.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    net, mode = load(args.model, args.threads)
    real = None
    if args.real_frames:
        a, b = (int(v) for v in args.real_pairs.split(".."))
        real = (args.real_frames, args.real_log, args.real_camera, list(range(a, b + 1)))
    elif not args.data:
        print("--data or --real-frames is needed", file=sys.stderr)
        return 2
    from tqdm import tqdm

    write_predictions(net, args.data, args.split, mode, args.out, args.name,
                      progress=lambda items, total: tqdm(items, total=total, desc="predicting", unit="pair"), real=real)
    return 0
