"""``python -m gyrofuse_py sizes``: inference time of candidate network sizes under onnxruntime
(the size choice of docs/network.md). Each candidate is exported with random weights (time does
not depend on them) and run ``--runs`` times on 1 and 2 threads after a warm-up; prints a
Markdown table of parameters, ONNX size and median ms. With ``--onnx FILE ...`` it times those
files instead (the shipped weights: the onnxruntime side of scripts/bench-runtime.sh), at the
input size their ``gyrofuse.input_*`` metadata declares."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from ..net.config import FULL, MOBILE, NetConfig
from ..net.model import GyroFlowPlus, parameter_count
from ..training.export import export


def candidates() -> list[tuple[str, NetConfig]]:
    """The sizes compared: the mobile widths at three input sizes, half and 1.5× its widths, and
    the authors' full size."""
    half = replace(MOBILE, encoder=(8, 12, 16, 24, 32), decoder_channels=16, estimator=(32, 24, 16), context=(24, 24, 16, 16, 8))
    wide = replace(MOBILE, encoder=(24, 36, 48, 72, 96), decoder_channels=32, estimator=(96, 64, 48), context=(64, 64, 48, 48, 24))
    return [
        ("mobile 256×192", replace(MOBILE, input_size=(192, 256))),
        ("mobile 384×288", MOBILE),
        ("mobile 512×384", replace(MOBILE, input_size=(384, 512))),
        ("mobile ×0.5 widths 384×288", half),
        ("mobile ×1.5 widths 384×288", wide),
        ("full 768×576", FULL),
    ]


def time_onnx(path: Path, size: tuple[int, int], threads: int, runs: int) -> float:
    """Median ms of one run under onnxruntime with ``threads`` intra-op threads."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    h, w = size
    rng = np.random.default_rng(0)
    feed = {"frame_a": rng.random((1, 3, h, w), np.float32), "frame_b": rng.random((1, 3, h, w), np.float32),
            "gyro_field": rng.standard_normal((1, 2, h, w)).astype(np.float32)}
    session.run(None, feed)
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        session.run(None, feed)
        times.append((time.perf_counter() - t) * 1e3)
    return float(np.median(times))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py sizes", description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--onnx", type=Path, nargs="+", help="time these exported models instead of the candidates")
    args = p.parse_args(argv)
    if args.onnx:
        import onnx

        print("| model | onnxruntime 1 thread, ms | 2 threads, ms |")
        print("|---|---:|---:|")
        for path in args.onnx:
            meta = {m.key: m.value for m in onnx.load(str(path), load_external_data=False).metadata_props}
            size = (int(meta["gyrofuse.input_height"]), int(meta["gyrofuse.input_width"]))
            one = time_onnx(path, size, 1, args.runs)
            two = time_onnx(path, size, 2, args.runs)
            print(f"| {path.name} | {one:.0f} | {two:.0f} |", flush=True)
        return 0
    print("| size | parameters | ONNX MB | onnxruntime 1 thread, ms | 2 threads, ms |")
    print("|---|---:|---:|---:|---:|")
    for name, cfg in candidates():
        torch.manual_seed(0)
        net = GyroFlowPlus(cfg)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "m.onnx"
            export(net, path, "slerp")
            one = time_onnx(path, cfg.input_size, 1, args.runs)
            two = time_onnx(path, cfg.input_size, 2, args.runs)
            mb = path.stat().st_size / 1e6
        print(f"| {name} | {parameter_count(net) / 1e6:.2f} M | {mb:.1f} | {one:.0f} | {two:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
