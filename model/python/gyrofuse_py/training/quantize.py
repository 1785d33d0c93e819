"""``python -m gyrofuse_py quantize``: the f32 ONNX graph as int8, in the form tract runs with
int8 kernels.

onnxruntime's static quantizer in the QOperator format, restricted to ``Conv`` and ``Relu``:
every convolution becomes a ``QLinearConv`` (int8 weights with one scale per convolution by
default, per output channel with ``--weights per-channel``; uint8 activations) and each ReLU after one is folded into its output range, so a chain of Conv + ReLU
stays in int8 between ``QuantizeLinear`` / ``DequantizeLinear`` at its ends. Nothing else is
quantized: onnxruntime's ``QLinearLeakyRelu``, ``QLinearConcat`` and the like are contrib ops
that tract does not have, and the cost volume, warping, SGF mixing and the homography decoder's
projection stay f32.

Calibration (``--calibrate``): pairs of the synthetic training split (every category) and of the
real recording (``--real-frames`` + ``--real-log``, pairs of consecutive frames with the gyro
field of ``gyrofuse field``), pre-processed exactly as for inference; activation ranges by
MinMax over them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import onnx

from .data import gyro_fields, preprocess, read_rgb, select
from .predict import real_pairs


def _inputs(a, b, g) -> dict:
    return {"frame_a": a.numpy(), "frame_b": b.numpy(), "gyro_field": g.numpy()}


def calibration_inputs(data, split, mode, size, count, real_frames=None, real_log=None, real_camera=None, real_pairs_list=()):
    """Input dicts: ``count`` synthetic pairs, then the real recording's pairs
    ``real_pairs_list`` (first frame numbers; frames and gyro fields as :func:`.predict.real_pairs`)."""
    samples = select(data, split)
    step = max(len(samples) // max(count, 1), 1)
    for s, gf, _ in gyro_fields(samples[::step][:count], mode):
        a, b, g = preprocess(read_rgb(s.folder / "img1.png"), read_rgb(s.folder / "img2.png"), gf, size)
        yield _inputs(a, b, g)
    if real_frames:
        for _, a, b, gyro in real_pairs(real_frames, real_log, real_camera, real_pairs_list, mode):
            yield _inputs(*preprocess(a, b, gyro, size))

KEEP_F32 = ("/last", "/registration/")
"""Convolutions kept in f32 (name fragments): the last layer of every block, whose output is a
flow correction, a fusion-map logit or a mask in pixels or probabilities — an 8-bit output there
adds noise straight to the flow; and the learned registration step's (``hd_solver_learned``),
whose features are aligned to a hundredth of a pixel."""


def quantize(f32_path: str | Path, int8_path: str | Path, inputs: list[dict], keep_f32=KEEP_F32, per_channel: bool = False) -> None:
    """Writes the int8 model of ``f32_path`` calibrated on ``inputs`` (see the module docs);
    convolutions whose name contains one of ``keep_f32`` stay f32. ``per_channel``: one weight
    scale per output channel; by default one per convolution, which tract 0.23 runs 1.5× faster
    (353 → 236 ms a run on one core) at the same benchmark AEPE (0.992 px for both;
    docs/runtime.md#speed)."""
    from onnxruntime.quantization import CalibrationDataReader, CalibrationMethod, QuantFormat, QuantType, quantize_static

    class Reader(CalibrationDataReader):
        def __init__(self):
            self.items = iter(inputs)

        def get_next(self):
            return next(self.items, None)

    source = onnx.load(str(f32_path))
    excluded = [n.name for n in source.graph.node if n.op_type == "Conv" and any(k in n.name for k in keep_f32)]
    quantize_static(
        str(f32_path), str(int8_path), Reader(), quant_format=QuantFormat.QOperator, nodes_to_exclude=excluded,
        op_types_to_quantize=["Conv", "Relu"], per_channel=per_channel,
        activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8,
        calibrate_method=CalibrationMethod.MinMax,
    )
    model = onnx.load(str(int8_path))
    del model.metadata_props[:]
    for prop in source.metadata_props:
        p = model.metadata_props.add()
        p.key, p.value = prop.key, ("int8" if prop.key == "gyrofuse.precision" else prop.value)
    onnx.save(model, str(int8_path))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py quantize", description=__doc__.split("\n")[0])
    p.add_argument("--model", required=True, help="the f32 .onnx (from export)")
    p.add_argument("--out", required=True, help="the int8 .onnx to write")
    p.add_argument("--calibrate", required=True, help="dataset folder (gyrofuse synth) for calibration")
    p.add_argument("--split", default="train")
    p.add_argument("--count", type=int, default=40, help="synthetic calibration pairs")
    p.add_argument("--gyro-mode", default=None, help="default: the model's metadata")
    p.add_argument("--real-frames", help="the real recording's frames folder")
    p.add_argument("--real-log", help="the real recording's log")
    p.add_argument("--real-camera", help="camera profile for the real log")
    p.add_argument("--real-pairs", default="", help="first frames of real pairs, e.g. 100,110,120")
    p.add_argument("--weights", choices=("per-channel", "per-tensor"), default="per-tensor",
                   help="weight scales: one per output channel, or one per convolution")
    args = p.parse_args(argv)
    meta = {m.key: m.value for m in onnx.load(args.model).metadata_props}
    mode = args.gyro_mode or meta.get("gyrofuse.gyro_mode", "slerp")
    size = (int(meta["gyrofuse.input_height"]), int(meta["gyrofuse.input_width"]))
    pairs = [int(v) for v in args.real_pairs.split(",") if v.strip()]
    inputs = list(calibration_inputs(args.calibrate, args.split, mode, size, args.count, args.real_frames, args.real_log, args.real_camera, pairs))
    quantize(args.model, args.out, inputs, per_channel=args.weights == "per-channel")
    print(f"wrote {args.out} ({Path(args.out).stat().st_size / 1e6:.2f} MB) calibrated on {len(inputs)} pairs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
