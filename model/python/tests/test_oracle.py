"""The supervised probes' plumbing (``gyrofuse_py.diagnostics.oracle`` and ``brakes``): the
``gyro-balanced`` loss on errors worked out by hand, and a pretraining of ``brakes --save`` that
``oracle --init`` takes (a network of the size's input size, whatever the crops it was trained
on)."""

from __future__ import annotations

import tempfile
import unittest
from pathlib import Path

import torch

from gyrofuse_py.diagnostics.brakes import RUNGS, train_rung
from gyrofuse_py.diagnostics.oracle import GYRO_OFF_PX, gyro_balanced_epe, mean_epe
from gyrofuse_py.net.config import preset
from gyrofuse_py.net.model import GyroFlowPlus
from gyrofuse_py.training import checkpoint


class GyroBalancedLoss(unittest.TestCase):
    def test_the_pixels_where_the_gyro_field_is_off_weigh_as_much_as_the_rest(self):
        truth = torch.zeros(1, 2, 10, 10)
        gyro = truth.clone()
        gyro[:, 0, :1] = 3 * GYRO_OFF_PX  # one row of ten: the gyro field is off there
        flow = truth.clone()
        flow[:, 1, :1] = 1.0  # 1 px of error on that row, none elsewhere
        valid = torch.ones(1, 1, 10, 10)
        self.assertAlmostEqual(float(mean_epe(flow, truth, valid)), 0.1, places=5)
        # Half the mean on that row (1 px), half on the rest (0 px).
        self.assertAlmostEqual(float(gyro_balanced_epe(flow, truth, valid, gyro)), 0.5, places=5)
        # Invalid pixels count in neither part.
        valid[:, :, :1, :5] = 0
        flow[:, 0, :1, :5] = 100.0
        self.assertAlmostEqual(float(gyro_balanced_epe(flow, truth, valid, gyro)), 0.5, places=5)

    def test_with_the_gyro_field_right_everywhere_it_is_the_mean(self):
        torch.manual_seed(0)
        truth = torch.randn(2, 2, 8, 8)
        flow = truth + torch.randn(2, 2, 8, 8) * 0.1
        valid = torch.ones(2, 1, 8, 8)
        self.assertAlmostEqual(float(gyro_balanced_epe(flow, truth, valid, truth)),
                               float(mean_epe(flow, truth, valid)), places=5)


class Pretraining(unittest.TestCase):
    def test_saved_weights_load_into_the_oracles_network(self):
        rung = "preset (motion search off)"
        overrides = RUNGS[rung] + ["hd_solver=false"]
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "pre.pt"
            torch.manual_seed(0)
            train_rung(overrides, "offset", 2, (64, 96), batch=2, save=path)
            # The oracle's network: the size's own input size, the motion search off.
            cfg = preset("mobile", None, ["motion_search=false", "hd_solver=false"])
            ckpt = checkpoint.of_shape(path, cfg, "--init", "cpu")
            self.assertIsNotNone(ckpt)
            self.assertEqual(ckpt["pretrained"]["task"], "offset")
            net = GyroFlowPlus(cfg)
            net.load_state_dict(ckpt["model"])
            first = next(iter(ckpt["model"]))
            self.assertTrue(torch.equal(net.state_dict()[first], ckpt["model"][first]))
            # A network of another shape is refused.
            self.assertIsNone(checkpoint.of_shape(path, preset("full"), "--init", "cpu"))


if __name__ == "__main__":
    unittest.main()
