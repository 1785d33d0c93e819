"""Tests of the shipped weights (model/weights/): sizes, metadata, the checkpoint against its ONNX
export through onnxruntime (the outside reference), and the int8 graph against the f32 one on a
pair of the real recording (``$GYROFUSE_DATA`` or ../shared/data/xiaomi-cc9-20200109)."""

from __future__ import annotations

import os
import unittest
from pathlib import Path

import numpy as np
import onnx
import torch

from gyrofuse_py.net.predict import OnnxNetwork, real_pairs, run_pair
from gyrofuse_py.net.train import load_network

ROOT = Path(__file__).resolve().parents[3]
WEIGHTS = ROOT / "model" / "weights"
DATA = Path(os.environ.get("GYROFUSE_DATA", ROOT.parent / "shared" / "data" / "xiaomi-cc9-20200109"))
CAMERA = ROOT / "model" / "cameras" / "xiaomi-mi-cc9-pro.toml"
SIZE_LIMIT = 20_000_000
"""Bytes allowed per shipped ONNX file (the issue's 20 MB)."""


def real_pair(n: int = 120):
    """Frames n, n + 1 of the real recording and the core's SLERP gyro field between them."""
    _, a, b, gyro = next(real_pairs(DATA / "frames", DATA / "gyro_dump.txt", CAMERA, [n], "slerp"))
    return a, b, gyro


@unittest.skipUnless(os.environ.get("GYROFUSE_BIN"), "needs the gyrofuse tool ($GYROFUSE_BIN) for the gyro field")
class ShippedModels(unittest.TestCase):
    def test_files_sizes_and_metadata(self):
        for precision in ("f32", "int8"):
            path = WEIGHTS / f"gyroflow-mobile-{precision}.onnx"
            self.assertTrue(path.is_file(), path)
            self.assertLessEqual(path.stat().st_size, SIZE_LIMIT, path)
            model = onnx.load(str(path))
            meta = {p.key: p.value for p in model.metadata_props}
            self.assertEqual(meta["gyrofuse.precision"], precision)
            self.assertEqual((meta["gyrofuse.input_width"], meta["gyrofuse.input_height"]), ("384", "288"))
            self.assertEqual([i.name for i in model.graph.input], ["frame_a", "frame_b", "gyro_field"])
            self.assertEqual([o.name for o in model.graph.output], ["flow", "fusion_map", "homography_field"])
            if precision == "int8":
                convs = [n.name for n in model.graph.node if n.op_type == "Conv"]
                self.assertGreater(sum(1 for n in model.graph.node if n.op_type == "QLinearConv"), 80)
                self.assertTrue(all("/last" in c for c in convs), convs)

    def test_checkpoint_and_f32_onnx_agree_on_a_real_pair(self):
        """PyTorch (the shipped checkpoint) against onnxruntime on the shipped f32 ONNX, on the
        real recording's pair 120 → 121 at 800×600: tolerance 5e-2 px for the flow and the
        homography field, whose registration step (net/registration.py) carries float32
        rounding from its first Gauss–Newton step to its fourth larger (measured 7.5e-3 and
        1.3e-2 px, two exports of the same weights;
        before the step, 1e-3 px held; see test_runtime_parity), 1e-4 for the fusion map."""
        net, _ = load_network(WEIGHTS / "gyroflow-mobile.pt")
        a, b, gyro = real_pair()
        torch.set_num_threads(2)
        ours = run_pair(net, a, b, gyro)
        theirs = run_pair(OnnxNetwork(WEIGHTS / "gyroflow-mobile-f32.onnx"), a, b, gyro)
        print(f"PyTorch vs onnxruntime: flow {np.abs(ours['flow'] - theirs['flow']).max():.2e} px, "
              f"fusion map {np.abs(ours['fusion_map'] - theirs['fusion_map']).max():.2e}")
        self.assertLess(np.abs(ours["flow"] - theirs["flow"]).max(), 5e-2)
        self.assertLess(np.abs(ours["homography_field"] - theirs["homography_field"]).max(), 5e-2)
        self.assertLess(np.abs(ours["fusion_map"] - theirs["fusion_map"]).max(), 1e-4)

    def test_int8_stays_close_to_f32_on_a_real_pair(self):
        """onnxruntime on both shipped files, real pair 120 → 121 at 800×600: the int8 flow's
        mean distance to the f32 flow bounds how much int8 can change an AEPE (triangle
        inequality); the bar, 0.05 px, is 5 % of the gyro field's AEPE on the benchmark (0.99 px),
        the issue's int8 budget. Measured 0.037 px with the last convolution of every block kept
        in f32, 0.080 px with every convolution in int8."""
        a, b, gyro = real_pair()
        f32 = run_pair(OnnxNetwork(WEIGHTS / "gyroflow-mobile-f32.onnx"), a, b, gyro)
        int8 = run_pair(OnnxNetwork(WEIGHTS / "gyroflow-mobile-int8.onnx"), a, b, gyro)
        gap = np.linalg.norm(int8["flow"] - f32["flow"], axis=-1).mean()
        self.assertLess(gap, 0.05, f"int8 vs f32 {gap:.4f} px")

if __name__ == "__main__":
    unittest.main()
