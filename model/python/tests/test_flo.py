"""Tests of gyrofuse_py.flo against the byte layout of the Middlebury format."""

from __future__ import annotations

import struct
import tempfile
import unittest
from pathlib import Path

import numpy as np

from gyrofuse_py.flo import FloError, read_flo, write_flo


class FloTest(unittest.TestCase):
    def setUp(self) -> None:
        self.dir = tempfile.TemporaryDirectory()
        self.path = Path(self.dir.name) / "f.flo"

    def tearDown(self) -> None:
        self.dir.cleanup()

    def test_round_trip_keeps_values_and_shape(self) -> None:
        rng = np.random.default_rng(3)
        flow = rng.normal(0, 20, (5, 7, 2)).astype(np.float32)
        write_flo(self.path, flow)
        back = read_flo(self.path)
        self.assertEqual(back.shape, (5, 7, 2))
        self.assertEqual(back.dtype, np.float32)
        np.testing.assert_array_equal(back, flow)

    def test_layout_is_magic_width_height_then_interleaved_rows(self) -> None:
        # Hand-computed bytes: width 3, height 2, u = 10·row + col, v = −u.
        flow = np.zeros((2, 3, 2), np.float32)
        for r in range(2):
            for c in range(3):
                flow[r, c] = (10 * r + c, -(10 * r + c))
        write_flo(self.path, flow)
        data = self.path.read_bytes()
        self.assertEqual(struct.unpack("<fii", data[:12]), (202021.25, 3, 2))
        values = struct.unpack("<12f", data[12:])
        self.assertEqual(values[:6], (0.0, -0.0, 1.0, -1.0, 2.0, -2.0))
        self.assertEqual(values[6:8], (10.0, -10.0))

    def test_bad_files_and_arrays_are_refused(self) -> None:
        self.path.write_bytes(struct.pack("<fii", 1.0, 1, 1) + bytes(8))
        with self.assertRaisesRegex(FloError, "magic"):
            read_flo(self.path)
        self.path.write_bytes(struct.pack("<fii", 202021.25, 2, 2) + bytes(8))
        with self.assertRaisesRegex(FloError, "bytes"):
            read_flo(self.path)
        self.path.write_bytes(b"\x00" * 5)
        with self.assertRaisesRegex(FloError, "truncated"):
            read_flo(self.path)
        with self.assertRaises(FloError):
            write_flo(self.path, np.zeros((2, 2, 3)))


if __name__ == "__main__":
    unittest.main()
