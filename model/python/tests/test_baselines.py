"""Tests of the baselines: hand-made pairs with known motion, the predictions folder layout, a
failure, and (when ``$GYROFUSE_BIN`` names the gyrofuse tool) a dataset of ``gyrofuse synth``."""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import unittest
from pathlib import Path

import cv2
import numpy as np

from gyrofuse_py import baselines
from gyrofuse_py.dataset import load_index
from gyrofuse_py.flo import read_flo, write_flo

from .helpers import texture, translated_pair, write_dataset

H, W = 150, 200
SHIFT = (7, 4)
"""The test translation, px: 8.06 px of motion, more than one DIS patch stride (3 px) and beyond
the reach of a single Farneback level without its pyramid."""
DENSE_TOLERANCE_PX = 0.1
"""Mean end-point error allowed over the interior (16 px from the borders) for an exact integer
translation of a band-limited texture: 1/80 of the motion. Measured here: DIS 0.017 px,
Farneback 0.0003 px; a method that recovered only the integer part or a wrong direction would be
off by ≥ 0.5 px. The borders are left out because there the content of b comes from outside a."""
BORDER = 16


def cv_field(h: np.ndarray, width: int, height: int) -> np.ndarray:
    """The field of ``h`` by ``cv2.perspectiveTransform`` of every pixel centre (the outside
    reference for :func:`baselines.homography_flow`)."""
    x, y = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    grid = np.stack([x, y], axis=-1).reshape(-1, 1, 2)
    return (cv2.perspectiveTransform(grid, h).reshape(height, width, 2) - grid.reshape(height, width, 2)).astype(np.float32)


def epe(flow: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.hypot(flow[..., 0] - truth[..., 0], flow[..., 1] - truth[..., 1])


class KnownMotionTest(unittest.TestCase):
    def setUp(self) -> None:
        cv2.setNumThreads(1)

    def test_dense_methods_recover_a_translation(self) -> None:
        a, b = translated_pair(H, W, *SHIFT, seed=1)
        truth = np.broadcast_to(np.float32(SHIFT), (H, W, 2))
        for method in (baselines.dis_flow, baselines.farneback_flow):
            flow = method(a, b)
            self.assertEqual(flow.shape, (H, W, 2))
            err = epe(flow, truth)[BORDER:-BORDER, BORDER:-BORDER].mean()
            self.assertLess(err, DENSE_TOLERANCE_PX, method.__name__)
            # The identity's error is the motion itself; the check can fail.
            self.assertGreater(epe(np.zeros_like(flow), truth).mean(), 8.0)

    def test_dis_on_the_gyro_warped_frame_corrects_a_wrong_gyro_field(self) -> None:
        a, b = translated_pair(H, W, *SHIFT, seed=1)
        truth = np.broadcast_to(np.float32(SHIFT), (H, W, 2))
        # A gyro field 1.5 px and 1 px off (a clock offset or a bias does this): DIS finds the rest.
        wrong = np.broadcast_to(np.float32((SHIFT[0] - 1.5, SHIFT[1] + 1.0)), (H, W, 2)).copy()
        inner = (slice(BORDER, -BORDER), slice(BORDER, -BORDER))
        self.assertGreater(epe(wrong, truth)[inner].mean(), 1.5)
        flow = baselines.dis_gyro_flow(a, b, wrong)
        self.assertLess(epe(flow, truth)[inner].mean(), DENSE_TOLERANCE_PX)
        with self.assertRaises(baselines.DatasetError):
            baselines.dis_gyro_flow(a, b, wrong[:, :-1])

    def test_feature_methods_recover_a_homography(self) -> None:
        # A mild perspective motion (rotation 1°, scale 1.01, translation, perspective terms)
        # rendered by cv2.warpPerspective; the fitted H's field must match the true field.
        a = texture(H, W, seed=2)
        c, s = 1.01 * np.cos(np.radians(1.0)), 1.01 * np.sin(np.radians(1.0))
        true_h = np.array([[c, -s, 4.0], [s, c, -3.0], [2e-5, -1e-5, 1.0]])
        b = cv2.warpPerspective(a, true_h, (W, H), flags=cv2.INTER_LINEAR)
        truth = cv_field(true_h, W, H)
        # Measured max field error over the interior: SIFT 0.023 px, ORB 0.18 px (its keypoints
        # sit on its pyramid grid, at most 1.0 px seen on other motions); ~10x margins.
        for key, tolerance in (("sift", 0.3), ("orb", 1.5)):
            h, info = baselines.feature_homography(a, b, key)
            self.assertGreaterEqual(info["inliers"], baselines.MIN_MATCHES, key)
            err = epe(cv_field(h, W, H), truth)[BORDER:-BORDER, BORDER:-BORDER]
            self.assertLess(err.max(), tolerance, key)
            # The module's own field of H agrees with OpenCV's mapping of the same H.
            np.testing.assert_allclose(baselines.homography_flow(h, W, H), cv_field(h, W, H), atol=1e-3)

    def test_homography_field_by_hand(self) -> None:
        h = np.array([[1.0, 0.0, 2.0], [0.0, 2.0, -1.0], [0.0, 0.0, 1.0]])
        f = baselines.homography_flow(h, 4, 3)
        # pixel (x=3, y=2) → (5, 3): flow (2, 1); (0, 0) → (2, −1).
        np.testing.assert_allclose(f[2, 3], (2.0, 1.0))
        np.testing.assert_allclose(f[0, 0], (2.0, -1.0))
        # A perspective term: (10, 0) → (10, 0) / 1.01, so u = 10 / 1.01 − 10.
        g = baselines.homography_flow(np.array([[1.0, 0, 0], [0, 1, 0], [0.001, 0, 1]]), 11, 1)
        np.testing.assert_allclose(g[0, 10], (10 / 1.01 - 10, 0.0), rtol=1e-6)
        with self.assertRaises(baselines.MethodFailure):
            baselines.homography_flow(np.array([[1, 0, 0], [0, 1, 0], [-0.01, 0, 1.0]]), 200, 10)


class PredictionsFolderTest(unittest.TestCase):
    def setUp(self) -> None:
        self.dir = tempfile.TemporaryDirectory()
        self.root = Path(self.dir.name)
        self.data = self.root / "data"
        flat = np.full((H, W), 90, np.uint8)
        write_dataset(self.data, [translated_pair(H, W, *SHIFT, seed=3), (flat, flat)])

    def tearDown(self) -> None:
        self.dir.cleanup()

    def run_method(self, key: str, jobs: int = 1) -> tuple[Path, dict]:
        out = self.root / key
        self.assertEqual(baselines.main(["--data", str(self.data), "--method", key, "--out", str(out),
                                         "--jobs", str(jobs)]), 0)
        return out, json.loads((out / "method.json").read_text())

    def test_dense_methods_write_a_flow_per_sample(self) -> None:
        for key, name in (("dis", "DIS"), ("farneback", "Farneback")):
            out, report = self.run_method(key, jobs=2)
            self.assertEqual((report["name"], report["kind"], report["failures"]), (name, "flow", 0))
            for sample in ("sample_00000", "sample_00001"):
                flow = read_flo(out / sample / "flow.flo")
                self.assertEqual(flow.shape, (H, W, 2))
                self.assertFalse((out / sample / "homography.json").exists())
            flow = read_flo(out / "sample_00000" / "flow.flo")
            err = epe(flow, np.broadcast_to(np.float32(SHIFT), (H, W, 2)))[BORDER:-BORDER, BORDER:-BORDER]
            self.assertLess(err.mean(), DENSE_TOLERANCE_PX, key)

    def test_dis_gyro_reads_each_samples_gyro_field_and_names_a_missing_one(self) -> None:
        code = baselines.main(["--data", str(self.data), "--method", "dis-gyro", "--out", str(self.root / "x")])
        self.assertEqual(code, 1, "no gyro_slerp_forward.flo: a dataset error")
        off = np.broadcast_to(np.float32((SHIFT[0] + 1.0, SHIFT[1] - 1.0)), (H, W, 2))
        for sample in ("sample_00000", "sample_00001"):
            write_flo(self.data / sample / baselines.GYRO_FIELD_FILE, off)
        out, report = self.run_method("dis-gyro")
        self.assertEqual((report["name"], report["kind"], report["failures"]), ("DIS on gyro-warped b", "flow", 0))
        err = epe(read_flo(out / "sample_00000" / "flow.flo"), np.broadcast_to(np.float32(SHIFT), (H, W, 2)))
        self.assertLess(err[BORDER:-BORDER, BORDER:-BORDER].mean(), DENSE_TOLERANCE_PX)

    def test_homography_methods_write_h_and_its_field_and_count_failures(self) -> None:
        for key, name in (("sift", "SIFT+RANSAC"), ("orb", "ORB+RANSAC")):
            out, report = self.run_method(key)
            self.assertEqual((report["name"], report["kind"]), (name, "homography"))
            h = np.array(json.loads((out / "sample_00000" / "homography.json").read_text())["h"]).reshape(3, 3)
            self.assertAlmostEqual(h[2, 2], 1.0)
            np.testing.assert_allclose(h[:2, 2], SHIFT, atol=0.5)
            np.testing.assert_allclose(read_flo(out / "sample_00000" / "flow.flo"),
                                       baselines.homography_flow(h, W, H), atol=1e-5)
            # The flat pair has no features: nothing is written and the failure is counted.
            self.assertEqual(report["failures"], 1)
            self.assertEqual(report["failed"][0]["sample"], "sample_00001")
            self.assertEqual(list((out / "sample_00001").iterdir()), [])

    def test_a_rerun_removes_stale_predictions(self) -> None:
        out = self.root / "sift"
        (out / "sample_00001").mkdir(parents=True)
        (out / "sample_00001" / "flow.flo").write_bytes(b"old")
        self.run_method("sift")
        self.assertFalse((out / "sample_00001" / "flow.flo").exists())

    def test_an_unknown_split_is_an_error(self) -> None:
        code = baselines.main(["--data", str(self.data), "--method", "dis", "--out", str(self.root / "x"),
                               "--split", "train"])
        self.assertEqual(code, 1)


@unittest.skipUnless(os.environ.get("GYROFUSE_BIN"), "set GYROFUSE_BIN to the gyrofuse tool to run")
class SynthDatasetTest(unittest.TestCase):
    """Two RE pairs of ``gyrofuse synth`` (800×600): the baselines read its folder and DIS beats
    the identity (zero flow) on both, as it does on GHOF's RE (paper: 5.68 vs 6.47 on average)."""

    def test_baselines_on_gyrofuse_synth(self) -> None:
        with tempfile.TemporaryDirectory() as tmp:
            data, out = Path(tmp) / "data", Path(tmp) / "dis"
            subprocess.run([os.environ["GYROFUSE_BIN"], "synth", "--out", str(data), "--count", "2",
                            "--categories", "RE", "--seed", "5"], check=True, capture_output=True)
            self.assertEqual(baselines.main(["--data", str(data), "--method", "dis", "--out", str(out)]), 0)
            for s in load_index(data):
                gt = read_flo(s.folder / "flow.flo")
                valid = cv2.imread(str(s.folder / "valid.png"), cv2.IMREAD_GRAYSCALE) > 127
                flow = read_flo(out / s.name / "flow.flo")
                self.assertEqual(flow.shape, gt.shape)
                self.assertEqual(flow.shape[:2], (600, 800))
                dis = epe(flow, gt)[valid].mean()
                identity = np.hypot(gt[..., 0], gt[..., 1])[valid].mean()
                self.assertLess(dis, identity, s.name)


if __name__ == "__main__":
    unittest.main()
