"""Tests of the shipped weights (model/weights/): sizes, metadata, the checkpoint against its ONNX
export through onnxruntime (the outside reference) on a pair of the real recording, and the
int8 graph against the f32 one on fresh benchmark pairs (``$GYROFUSE_DATA`` or ../shared/data/xiaomi-cc9-20200109)."""

from __future__ import annotations

import os
import unittest
from pathlib import Path

import numpy as np
import onnx
import torch

from gyrofuse_py.training.checkpoint import load_network
from gyrofuse_py.training.parity import disagreements, searched_gap
from gyrofuse_py.training.predict import OnnxNetwork, real_pairs, run_pair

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
            self.assertEqual([o.name for o in model.graph.output], ["flow", "fusion_map", "homography_field", "network_flow"])
            if precision == "int8":
                convs = [n.name for n in model.graph.node if n.op_type == "Conv"]
                self.assertGreater(sum(1 for n in model.graph.node if n.op_type == "QLinearConv"), 80)
                self.assertTrue(all("/last" in c for c in convs), convs)

    def test_checkpoint_and_f32_onnx_agree_on_a_real_pair(self):
        """PyTorch (the shipped checkpoint) against onnxruntime on the shipped f32 ONNX, on the
        real recording's pair 120 → 121 at 800×600: tolerance 5e-2 px (largest difference) for
        the homography field and the network flow before the search, whose registration step (net/registration.py) carries float32
        rounding from its first Gauss–Newton step to its fourth larger (measured 7.5e-3 and
        1.3e-2 px, two exports of the same weights; before the step, 1e-3 px held; see
        test_runtime_parity), 1e-4 for the fusion map. The flow goes on through the motion
        search (net/motion_search.py), a choice among displacements that flips at a few pixels
        for such differences: it must meet the searched-flow rule of training/parity.py (end points
        within 5e-2 px on average and 0.5 px at the 99th percentile; measured 8.5e-3 and
        3.7e-2 px, 0.27 px at most), while the search moves this pair's flow by about 2 px on
        average."""
        net, _ = load_network(WEIGHTS / "gyroflow-mobile.pt")
        a, b, gyro = real_pair()
        torch.set_num_threads(2)
        ours = run_pair(net, a, b, gyro)
        theirs = run_pair(OnnxNetwork(WEIGHTS / "gyroflow-mobile-f32.onnx"), a, b, gyro)
        gap = searched_gap(ours["flow"], theirs["flow"])
        hfield = np.abs(ours["homography_field"] - theirs["homography_field"]).max()
        network = np.abs(ours["network_flow"] - theirs["network_flow"]).max()
        fmap = np.abs(ours["fusion_map"] - theirs["fusion_map"]).max()
        print(f"PyTorch vs onnxruntime: flow {gap}; homography field {hfield:.2e} px; network flow {network:.2e} px; "
              f"fusion map {fmap:.2e}")
        self.assertEqual(disagreements(gap), [])
        self.assertLess(hfield, 5e-2)
        # Before the search, the network's flow carries the registration step's rounding as the
        # homography field does (its finer levels start from that field).
        self.assertLess(network, 5e-2)
        self.assertLess(fmap, 1e-4)
        # The search did something on this pair: agreement is not that of two unsearched flows.
        self.assertGreater(float(np.linalg.norm(ours["flow"] - ours["homography_field"], axis=-1).mean()), 0.5)

    def test_int8_loses_at_most_five_percent_aepe_on_fresh_benchmark_pairs(self):
        """onnxruntime on both shipped files, on 10 pairs rendered here by ``gyrofuse synth``
        (seed 31, every category; ground truth only scores): the int8 flow's AEPE at most 5 %
        above the f32 flow's (the issue's int8 budget; the test split's 500 pairs: +1.1 %).
        Until the motion search a bound was checked instead, the mean distance between the two
        flows on a real pair (0.037 px against 0.05); the search carries int8's small changes of
        the network's flow into its choices (0.058 px on that pair), so the AEPE is what is
        compared now."""
        import subprocess
        import tempfile

        from gyrofuse_py.flo import read_flo
        from gyrofuse_py.training.data import gyro_fields, gyrofuse_binary, read_rgb, select
        from gyrofuse_py.training.predict import aepe, read_mask

        f32, int8 = (OnnxNetwork(WEIGHTS / f"gyroflow-mobile-{p}.onnx") for p in ("f32", "int8"))
        with tempfile.TemporaryDirectory() as tmp:
            data = Path(tmp) / "synth"
            run = subprocess.run([gyrofuse_binary(), "synth", "--out", str(data), "--count", "10", "--seed", "31", "--split", "test"],
                                 capture_output=True, text=True)
            self.assertEqual(run.returncode, 0, run.stderr)
            scores = {"f32": [], "int8": []}
            for s, gyro, _ in gyro_fields(select(data, "all"), "slerp", keep=True):
                a, b = read_rgb(s.folder / "img1.png"), read_rgb(s.folder / "img2.png")
                truth, valid = read_flo(s.folder / "flow.flo"), read_mask(s.folder / "valid.png")
                for name, net in (("f32", f32), ("int8", int8)):
                    scores[name].append(aepe(run_pair(net, a, b, gyro)["flow"], truth, valid))
        f, i = float(np.mean(scores["f32"])), float(np.mean(scores["int8"]))
        print(f"AEPE over 10 fresh pairs: f32 {f:.4f}, int8 {i:.4f} px ({100 * (i / f - 1):+.2f} %)")
        self.assertLess(i, 1.05 * f)


if __name__ == "__main__":
    unittest.main()
