"""``python -m gyrofuse_py export``: the inference graph of a checkpoint as ONNX (opset 17).

Inputs ``frame_a``, ``frame_b`` (1, 3, H, W) float32 RGB in [0, 1] and ``gyro_field``
(1, 2, H, W) float32 px (the forward field a → b at the network's input size); outputs ``flow``
(1, 2, H, W) px, ``fusion_map`` (1, 1, H, W) in [0, 1] (weight of the image-based flow) and
``homography_field`` (1, 2, H, W) px and ``network_flow`` (1, 2, H, W) px (the flow before the
motion search, ``Outputs.network_flow``; the runtime reads it when a graph has it). H × W is fixed: the network's input size. The metadata
(``metadata_props``) says what the runtime needs to pre-process exactly as in training:
``gyrofuse.input_width``, ``gyrofuse.input_height``, ``gyrofuse.color`` (``rgb``),
``gyrofuse.scale`` (``1/255``), ``gyrofuse.resize`` (``bilinear-half-pixel``),
``gyrofuse.gyro_mode``, ``gyrofuse.network`` (the config as JSON), ``gyrofuse.flow_output``
(``gyro-plus-residual``: the frame-size flow is the frame-size gyro field plus the resized
``flow − gyro_field``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import onnx
import torch

from ..net.config import add_override_argument
from ..net.layers import gather_warp
from ..net.model import ExportWrapper, GyroFlowPlus
from .checkpoint import load_network

OPSET = 17
INPUTS = ("frame_a", "frame_b", "gyro_field")
OUTPUTS = ("flow", "fusion_map", "homography_field", "network_flow")


def export(net: GyroFlowPlus, path: str | Path, gyro_mode: str) -> None:
    """Writes ``net`` (eval mode) as ONNX to ``path`` with the metadata above."""
    net.eval()
    h, w = net.cfg.input_size
    dummy = (torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.zeros(1, 2, h, w))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Warps as gathers: tract's GridSample is slow (layers.gather_warp).
    with gather_warp():
        torch.onnx.export(
            ExportWrapper(net), dummy, str(path), input_names=list(INPUTS), output_names=list(OUTPUTS),
            opset_version=OPSET, dynamo=False, do_constant_folding=True,
        )
    model = onnx.load(str(path))
    meta = {
        "gyrofuse.input_width": str(w),
        "gyrofuse.input_height": str(h),
        "gyrofuse.color": "rgb",
        "gyrofuse.scale": "1/255",
        "gyrofuse.resize": "bilinear-half-pixel",
        "gyrofuse.gyro_mode": gyro_mode,
        "gyrofuse.network": json.dumps(net.cfg.to_dict()),
        "gyrofuse.flow_output": "gyro-plus-residual",
        "gyrofuse.precision": "f32",
    }
    for k, v in meta.items():
        prop = model.metadata_props.add()
        prop.key, prop.value = k, v
    model.producer_name = "gyrofuse"
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py export", description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", required=True, help="checkpoint.pt of a training run")
    p.add_argument("--out", required=True, help="the .onnx file to write")
    p.add_argument("--save-weights", help="also write the checkpoint's weights alone (no optimiser state) to this .pt")
    p.add_argument("--untrained", action="store_true",
                   help="export a freshly initialised network of the checkpoint's config instead of its weights (seed 0; "
                        "with head_gain 0, as the shipped weights', it returns the gyro field exactly before any "
                        "weightless stage: an ablation's baseline)")
    add_override_argument(p)
    args = p.parse_args(argv)
    if args.untrained and args.save_weights:
        p.error("--untrained exports no trained weights to save")
    net, ckpt = load_network(args.checkpoint, overrides=args.set)
    if args.untrained:
        torch.manual_seed(0)
        net = GyroFlowPlus(net.cfg).eval()
    export(net, args.out, ckpt.get("gyro_mode", "slerp"))
    print(f"wrote {args.out} ({Path(args.out).stat().st_size / 1e6:.2f} MB)")
    if args.save_weights:
        keep = {k: ckpt[k] for k in ("config", "model", "step", "gyro_mode") if k in ckpt}
        torch.save(keep, args.save_weights)
        print(f"wrote {args.save_weights} ({Path(args.save_weights).stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
