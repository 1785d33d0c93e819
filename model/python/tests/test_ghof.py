"""Tests of the GHOF converter on a small object array of dicts of the benchmark's structure."""

from __future__ import annotations

import json
import tempfile
import unittest
from pathlib import Path

import cv2
import numpy as np

from gyrofuse_py import ghof
from gyrofuse_py.dataset import load_index
from gyrofuse_py.flo import read_flo

from .helpers import read_png

H, W, P = 12, 16, 4


def entry(split: str, seed: int, with_field: bool) -> dict:
    """One benchmark entry: BGR frames whose three channels differ (B 10, G 100, R 200 plus a
    ramp), a random label with a NaN and a sentinel pixel, P homographies as (P, 3, 3)."""
    rng = np.random.default_rng(seed)
    img = np.zeros((H, W, 3), np.uint8)
    img[..., 0], img[..., 1], img[..., 2] = 10, 100, 200
    img[..., 2] += np.arange(W, dtype=np.uint8)[None, :]
    flow = rng.normal(0, 3, (H, W, 2)).astype(np.float32)
    flow[2, 3, 0] = np.nan
    flow[5, 7] = (1e10, 0.0)
    homo = np.tile(np.eye(3), (P, 1, 1)) + rng.normal(0, 1e-3, (P, 3, 3))
    e = {"img1": img, "img2": img[:, ::-1].copy(), "homo": homo, "gt_flow": flow, "split": split}
    if with_field:
        e["homo_field"] = rng.normal(0, 2, (H, W, 2)).astype(np.float32)
    return e


def object_array(entries: list[dict]) -> np.ndarray:
    arr = np.empty(len(entries), dtype=object)
    for i, e in enumerate(entries):
        arr[i] = e
    return arr


class GhofTest(unittest.TestCase):
    def setUp(self) -> None:
        self.dir = tempfile.TemporaryDirectory()
        self.root = Path(self.dir.name)
        self.entries = [entry("RE", 1, True), entry("SNOW", 2, False), entry("Fog", 3, True)]
        self.npy = self.root / "GHOF_Test.npy"
        np.save(self.npy, object_array(self.entries), allow_pickle=True)
        self.out = self.root / "out"

    def tearDown(self) -> None:
        self.dir.cleanup()

    def test_converts_every_file_of_every_sample(self) -> None:
        self.assertEqual(ghof.main(["--npy", str(self.npy), "--out", str(self.out)]), 0)
        index = json.loads((self.out / "index.json").read_text())
        self.assertEqual(index["format"], "gyrofuse-synth")
        self.assertEqual(index["version"], 1)
        self.assertEqual(index["source"], "GHOF")
        self.assertEqual([e["category"] for e in index["samples"]], ["RE", "Snow", "Fog"])
        self.assertEqual({e["split"] for e in index["samples"]}, {"test"})
        self.assertEqual([s.name for s in load_index(self.out)], ["sample_00000", "sample_00001", "sample_00002"])

        for i, e in enumerate(self.entries):
            folder = self.out / f"sample_{i:05d}"
            # BGR arrays → RGB files: the file's first channel is the array's last.
            for key in ("img1", "img2"):
                np.testing.assert_array_equal(read_png(folder / f"{key}.png"), e[key][:, :, ::-1])
            valid = read_png(folder / "valid.png")
            expected = np.full((H, W), 255, np.uint8)
            expected[2, 3] = expected[5, 7] = 0
            np.testing.assert_array_equal(valid, expected)
            flow = read_flo(folder / "flow.flo")
            ok = expected == 255
            np.testing.assert_array_equal(flow[ok], e["gt_flow"][ok])
            np.testing.assert_array_equal(flow[~ok], 0.0)
            homo = np.load(folder / "gyro_homo.npy")
            self.assertEqual(homo.shape, (P, 9))
            self.assertEqual(homo.dtype, np.float64)
            np.testing.assert_array_equal(homo, e["homo"].reshape(P, 9))
            has_field = "homo_field" in e
            self.assertEqual((folder / "camera_flow.flo").exists(), has_field)
            if has_field:
                np.testing.assert_array_equal(read_flo(folder / "camera_flow.flo"), e["homo_field"])
                np.testing.assert_array_equal(read_png(folder / "camera_valid.png"), 255)
            meta = json.loads((folder / "meta.json").read_text())
            self.assertEqual((meta["source"], meta["source_index"], meta["width"], meta["height"]), ("GHOF", i, W, H))

    def test_rgb_option_keeps_the_order(self) -> None:
        ghof.convert(self.npy, self.out, rgb=True, limit=1)
        np.testing.assert_array_equal(read_png(self.out / "sample_00000" / "img1.png"), self.entries[0]["img1"])
        self.assertEqual(len(load_index(self.out)), 1)

    def test_channels_first_fields_and_flat_homographies_are_accepted(self) -> None:
        e = entry("Dark", 4, True)
        e["gt_flow"] = np.moveaxis(e["gt_flow"], -1, 0)
        e["homo"] = e["homo"].reshape(P, 9)
        ghof.convert_entry(e, 0, self.out, False, "x.npy")
        flow = read_flo(self.out / "sample_00000" / "flow.flo")
        np.testing.assert_array_equal(flow[0, 0], e["gt_flow"][:, 0, 0])

    def test_malformed_entries_are_refused(self) -> None:
        bad = entry("RE", 5, False)
        del bad["gt_flow"]
        with self.assertRaisesRegex(ghof.GhofError, "lacks gt_flow"):
            ghof.convert_entry(bad, 0, self.out, False, "x.npy")
        with self.assertRaisesRegex(ghof.GhofError, "unknown GHOF split"):
            ghof.convert_entry(entry("Hail", 6, False), 0, self.out, False, "x.npy")
        wrong = entry("RE", 7, False)
        wrong["gt_flow"] = wrong["gt_flow"][:-1]
        with self.assertRaisesRegex(ghof.GhofError, "gt_flow has shape"):
            ghof.convert_entry(wrong, 0, self.out, False, "x.npy")
        wrong = entry("RE", 8, False)
        wrong["homo"] = np.zeros((P, 4))
        with self.assertRaisesRegex(ghof.GhofError, "homo has shape"):
            ghof.convert_entry(wrong, 0, self.out, False, "x.npy")
        np.save(self.root / "plain.npy", np.zeros(3))
        self.assertEqual(ghof.main(["--npy", str(self.root / "plain.npy"), "--out", str(self.out)]), 1)

    def test_split_names(self) -> None:
        self.assertEqual([ghof.category(s) for s in ("RE", "Rain", "Dark", "Fog", "SNOW", b"SNOW")],
                         ["RE", "Rain", "Dark", "Fog", "Snow", "Snow"])


if __name__ == "__main__":
    unittest.main()
