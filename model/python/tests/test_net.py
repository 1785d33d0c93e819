"""Tests of the GyroFlow+ network (model/python/gyrofuse_py/net/): shapes, the exportable
replacements, the losses on hand-made inputs, a few training steps lowering the loss, resumable
training, and ONNX export parity with onnxruntime (the outside reference)."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import os
import shutil
import subprocess
import tempfile
import unittest
from pathlib import Path

import numpy as np
import torch

from gyrofuse_py.diagnostics import ceiling
from gyrofuse_py.flo import read_flo
from gyrofuse_py.net import homography
from gyrofuse_py.net.config import NetConfig, parse_override, preset
from gyrofuse_py.net.layers import cost_volume, in_view, local_contrast, resize_flow, warp, warp_by_gather
from gyrofuse_py.net.model import READOUT_GAIN_SCALE, CostReadout, GyroFlowPlus, Outputs, untrained_is_gyro
from gyrofuse_py.training import checkpoint, losses
from gyrofuse_py.training.data import PairSet, read_truth

from .helpers import texture

SMALL = (64, 96)
"""A test input size (height, width): a multiple of 32 for the mobile size's 5 levels."""


def perturbed(net: GyroFlowPlus, seed: int = 0, scale: float = 0.02) -> GyroFlowPlus:
    """``net`` with every parameter moved by Gaussian noise, so that the zero-initialised last
    layers do not hide a wrong graph."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in net.parameters():
            p.add_(torch.randn(p.shape, generator=g) * scale)
    return net


def textured_batch(shift=(2.0, 1.0), gyro_error=(1.5, -1.0), seed=3, size=SMALL):
    """Frame a, frame b = a moved by ``shift`` px (b(p + shift) = a(p)), and a gyro field off by
    ``gyro_error`` from the true flow; (1, 3, H, W) / (1, 2, H, W) tensors."""
    h, w = size
    img = np.stack([texture(h + 16, w + 16, seed + k) for k in range(3)], -1).astype(np.float32) / 255.0
    a = torch.from_numpy(img[8 : 8 + h, 8 : 8 + w]).permute(2, 0, 1)[None]
    big = torch.from_numpy(img).permute(2, 0, 1)[None]
    flow_back = torch.zeros(1, 2, h + 16, w + 16)
    flow_back[:, 0], flow_back[:, 1] = -shift[0], -shift[1]
    b = warp(big, flow_back)[..., 8 : 8 + h, 8 : 8 + w]
    truth = torch.zeros(1, 2, h, w)
    truth[:, 0], truth[:, 1] = shift[0], shift[1]
    gyro = truth.clone()
    gyro[:, 0] += gyro_error[0]
    gyro[:, 1] += gyro_error[1]
    return a, b, gyro, truth


def outputs_of(flow: torch.Tensor) -> Outputs:
    """Network outputs whose flow, pyramid levels and homography field are all ``flow``."""
    n = flow.shape[0]
    levels = [resize_flow(flow, (flow.shape[-2] // 2**k, flow.shape[-1] // 2**k)) for k in (5, 4, 3, 2)]
    return Outputs(flow=flow, network_flow=flow, fusion_map=torch.ones(n, 1, *flow.shape[-2:]), homography_field=flow,
                   levels=levels, coefficients=torch.zeros(n, 8))


class NetworkShapes(unittest.TestCase):
    def test_both_sizes_give_outputs_at_the_input_size(self):
        for name, size in (("mobile", SMALL), ("full", (128, 192))):
            net = GyroFlowPlus(preset(name, size))
            h, w = size
            out = net(torch.rand(2, 3, h, w), torch.rand(2, 3, h, w), torch.randn(2, 2, h, w))
            self.assertEqual(tuple(out.flow.shape), (2, 2, h, w), name)
            self.assertEqual(tuple(out.fusion_map.shape), (2, 1, h, w), name)
            self.assertEqual(tuple(out.homography_field.shape), (2, 2, h, w), name)
            self.assertEqual(len(out.levels), net.cfg.decoded_levels, name)
            self.assertEqual(tuple(out.levels[-1].shape[-2:]), (h // 4, w // 4), name)
            self.assertTrue(((out.fusion_map >= 0) & (out.fusion_map <= 1)).all(), name)

    def test_the_encoder_keeps_the_scale_of_its_signal(self):
        # He's initialisation: the coarsest features of white noise keep an RMS of at least a
        # tenth of the input's (measured 0.13–0.99 over 6 seeds); with PyTorch's default
        # initialisation they keep under a twentieth (0.017–0.037), which is what He's is for.
        for name, (h, w) in (("mobile", (128, 192)), ("full", (256, 384))):
            frame = torch.rand(1, 3, h, w, generator=torch.Generator().manual_seed(5))

            def kept(weight_init):
                torch.manual_seed(0)
                net = GyroFlowPlus(preset(name, (h, w), ["head_gain=0"]), weight_init)
                self.assertLess(untrained_is_gyro(net), 1e-5, (name, weight_init))
                with torch.no_grad():
                    coarsest = net.encoder(frame)[-1]
                return float(coarsest.pow(2).mean().sqrt() / frame.pow(2).mean().sqrt())

            self.assertGreater(kept("he"), 0.1, name)
            self.assertLess(kept("pytorch"), 0.05, name)
        with self.assertRaises(ValueError):
            GyroFlowPlus(preset("mobile", SMALL), "xavier")

    def test_sizes_that_are_not_multiples_of_the_pyramid_are_refused(self):
        with self.assertRaises(ValueError):
            preset("mobile", (300, 200))
        with self.assertRaises(ValueError):
            preset("nano")

    def test_an_untrained_network_returns_the_gyro_field_with_zero_start_last_layers(self):
        net = GyroFlowPlus(preset("mobile", SMALL, ["head_gain=0"]))
        self.assertLess(untrained_is_gyro(net), 1e-5)
        self.assertGreater(untrained_is_gyro(perturbed(net)), 1e-3)
        # The presets start their last layers at a tenth of He's (what lets them learn, the
        # brakes): off the gyro field, but by pixels, not by the frame.
        torch.manual_seed(0)
        start = untrained_is_gyro(GyroFlowPlus(preset("mobile", SMALL)))
        self.assertTrue(1e-3 < start < 10.0, start)

    def test_the_homography_basis_is_the_loading_networks_own(self):
        """The HD's orthonormalising transform depends on the input size: a checkpoint written at
        another size (a pretraining on small crops), or one that still holds the transform,
        must not bring its own."""
        small = GyroFlowPlus(preset("mobile", SMALL))
        self.assertNotIn("hd.transform", small.state_dict())
        state = dict(small.state_dict(), **{"hd.transform": small.hd.transform.clone()})
        big = GyroFlowPlus(preset("mobile", (128, 192)))
        own = big.hd.transform.clone()
        self.assertFalse(torch.allclose(own, small.hd.transform))
        big.load_state_dict(state)
        self.assertTrue(torch.equal(big.hd.transform, own))

    def test_the_hds_residual_input_starts_at_zero_and_loads_older_weights(self):
        """``hd_flow_input``: weights without the residual map load with it at zero, so they give
        what they gave; once the map is not zero, the decoder's residual moves the coefficients."""
        h, w = SMALL
        a, b, g = torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.randn(1, 2, h, w)
        torch.manual_seed(4)
        plain = perturbed(GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false", "hd_solver=false"])))
        fed = GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false", "hd_solver=false", "hd_flow_input=true"]))
        self.assertEqual(float(fed.hd.motion.weight.abs().max()), 0.0)
        fed.load_state_dict(plain.state_dict())
        self.assertEqual(float(fed.hd.motion.weight.abs().max()), 0.0)
        with torch.no_grad():
            self.assertTrue(torch.equal(fed(a, b, g).coefficients, plain(a, b, g).coefficients))
            fed.hd.motion.weight.normal_()
            moved = float((fed(a, b, g).coefficients - plain(a, b, g).coefficients).abs().max())
        self.assertGreater(moved, 1e-4)

    def test_the_rebased_residual_keeps_the_hds_field_out_of_the_carried_flow(self):
        """``hd_rebase``: the finer levels start from the flow the HD's level reached, so a
        translation from the HD (an untrained network, no fusion: the flow goes on as it is)
        leaves the flow where it was; without it, the residual over the gyro field, which already
        holds the motion, is added to the HD's field, which holds it too, and the flow moves by the
        translation. The homography field carries the translation either way."""
        h, w = SMALL
        a, b, g = torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.randn(1, 2, h, w)
        for rebase, moves in (("true", False), ("false", True)):
            net = GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false", "hd_solver=false", "sgf=false",
                                                         f"hd_rebase={rebase}"]))
            net.eval()
            with torch.no_grad():
                still = net(a, b, g)
                net.hd.weights.bias[:2] = torch.tensor([0.3, -0.2])
                shifted = net(a, b, g)
            translation = (shifted.homography_field - still.homography_field)
            self.assertGreater(float(translation.abs().min()), 0.05)
            gap = float((shifted.flow - still.flow).abs().max())
            self.assertEqual(gap > 1e-4, moves, (rebase, gap))
            if moves:
                # The finer levels' estimators then see the moved flow, so it moves by about the
                # translation, not exactly.
                off = float((shifted.flow - still.flow - translation).abs().mean())
                self.assertLess(off, 0.2 * float(translation.abs().mean()))

    def test_the_maps_evidence_loads_older_weights_and_moves_the_map(self):
        """``map_evidence``: weights from before it load with the evidence's weights at zero in
        every layer of the dense map block, so they give what they gave (to the rounding of a
        longer sum); once those weights are not zero, the evidence moves the fusion map."""
        h, w = SMALL
        a, b, g = torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.randn(1, 2, h, w)
        torch.manual_seed(6)
        plain = perturbed(GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false", "hd_solver=false"])))
        seeing = GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false", "hd_solver=false", "map_evidence=true"]))
        seeing.load_state_dict(plain.state_dict())
        with torch.no_grad():
            before, loaded = plain(a, b, g), seeing(a, b, g)
            self.assertLess(float((before.flow - loaded.flow).abs().max()), 1e-4)
            self.assertLess(float((before.fusion_map - loaded.fusion_map).abs().max()), 1e-5)
            first = seeing.sgf[-1].map.layers[0][0].weight
            first[:, -9:].normal_()
            moved = float((seeing(a, b, g).fusion_map - before.fusion_map).abs().max())
        self.assertGreater(moved, 1e-3)

    def test_the_hds_free_mask_does_not_read_the_fusion_map(self):
        """``hd_mask=free``: the HD's mask is its own, so a closed fusion map (the image taken
        everywhere) does not blind it; the released mask (``fusion``) closes with it."""
        c, h, w = preset("mobile").decoder_channels, 6, 8
        fa, fb = torch.rand(1, c, h, w), torch.rand(1, c, h, w)
        gyro = torch.randn(1, 2, h, w)
        opened, closed = torch.zeros(1, 1, h, w), torch.ones(1, 1, h, w)
        for mask, differs in (("fusion", True), ("free", False)):
            torch.manual_seed(5)
            hd = perturbed(GyroFlowPlus(preset("mobile", (96, 128), ["motion_search=false", "hd_solver=false", f"hd_mask={mask}"]))).hd
            with torch.no_grad():
                gap = float((hd(fa, fb, gyro, opened)[0] - hd(fa, fb, gyro, closed)[0]).abs().max())
            self.assertEqual(gap > 1e-6, differs, (mask, gap))

    def test_the_diagnosis_switches_take_their_part_out(self):
        h, w = SMALL
        a, b, g = torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.randn(1, 2, h, w)

        def run(*overrides):
            torch.manual_seed(3)
            net = perturbed(GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false", "hd_solver=false", *overrides])))
            with torch.no_grad():
                return net(a, b, g)

        no_sgf = run("sgf=false")
        self.assertEqual(float(no_sgf.fusion_map.min()), 1.0)
        no_hd = run("hd=false")
        self.assertEqual(float(no_hd.coefficients.abs().max()), 0.0)
        self.assertTrue(torch.equal(no_hd.homography_field, g))
        self.assertGreater(float(run().coefficients.abs().max()), 0.0)
        # The flow carried instead of the residual: the same weights give another flow where the
        # gyro field is not zero, and the same where it is.
        self.assertGreater(float((run("state=flow").flow - run().flow).abs().max()), 1e-3)
        torch.manual_seed(3)
        net = perturbed(GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false", "hd_solver=false", "hd=false"])))
        state_flow = GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false", "hd_solver=false", "hd=false", "state=flow"]))
        state_flow.load_state_dict(net.state_dict())
        zero = torch.zeros_like(g)
        with torch.no_grad():
            self.assertLess(float((net(a, b, zero).flow - state_flow(a, b, zero).flow).abs().max()), 1e-5)

    def test_the_finest_fusion_map_respects_its_floor(self):
        net = perturbed(GyroFlowPlus(preset("mobile", SMALL)), scale=0.5)
        h, w = SMALL
        out = net(torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.randn(1, 2, h, w))
        self.assertGreaterEqual(float(out.fusion_map.min()), net.cfg.fused_floor[-1] - 1e-6)


class ExportableReplacements(unittest.TestCase):
    def test_gram_schmidt_projection_equals_the_inverse_form(self):
        g = torch.Generator().manual_seed(1)
        x = torch.randn(2, 32, 300, generator=g)
        v = torch.randn(2, 16, 300, generator=g)
        a = homography.gram_schmidt_projection(x, v, eps=0.0)
        b = homography.projection_with_inverse(x.double(), v.double()).float()
        self.assertLess(float((a - b).abs().max() / b.abs().max()), 1e-4)

    def test_the_replacement_changes_the_homography_field_by_almost_nothing(self):
        """The whole network with the graph's Gram–Schmidt projection (f32) against BasesHomo's
        inverse form in f64: measured 0.0013 px on an HD correction of 2.5 px; bar 0.1 % of the
        correction. Without the registration step, which has its own test (test_registration)
        and whose float32 solve alone moves the field by 10⁻³ px."""
        net = perturbed(GyroFlowPlus(preset("mobile", SMALL, ["hd_solver=false"])), scale=0.05)
        h, w = SMALL
        torch.manual_seed(4)
        inputs = (torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.randn(1, 2, h, w))
        original = homography.gram_schmidt_projection
        with torch.no_grad():
            ours = net(*inputs).homography_field
            try:
                homography.gram_schmidt_projection = (
                    lambda x, v, eps=1e-6: homography.projection_with_inverse(x.double(), v.double()).float()
                )
                theirs = net(*inputs).homography_field
            finally:
                homography.gram_schmidt_projection = original
        moved = float((ours - inputs[2]).abs().max())
        self.assertGreater(moved, 0.5, "the HD must move the field for this test to mean anything")
        self.assertLess(float((ours - theirs).abs().max()), 1e-3 * moved)

    def test_motion_bases_are_orthonormal_and_polynomial(self):
        h, w, s = 18, 24, 12.0
        t = homography.orthonormalising_transform(h, w, s)
        raw = homography.raw_bases(h, w, s).reshape(8, -1)
        ortho = t @ raw
        np.testing.assert_allclose(ortho @ ortho.T, np.eye(8), atol=1e-9)
        coeffs = torch.zeros(1, 8, dtype=torch.float64)
        coeffs[0, 2] = 1.0  # dx = x̂ · s = x − cx
        field = homography.coefficient_field(coeffs, h, w, s)
        xs = np.arange(w) - (w - 1) / 2
        np.testing.assert_allclose(field[0, 0, 5].numpy(), xs, atol=1e-12)
        np.testing.assert_allclose(field[0, 1].numpy(), 0, atol=1e-12)

    def test_the_fit_recovers_a_known_homography_from_its_field(self):
        hmat = np.array([[1.01, 0.02, 3.0], [-0.015, 0.99, -2.0], [1e-5, -2e-5, 1.0]])
        h, w = 120, 160
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
        den = hmat[2, 0] * xs + hmat[2, 1] * ys + hmat[2, 2]
        u = (hmat[0, 0] * xs + hmat[0, 1] * ys + hmat[0, 2]) / den - xs
        v = (hmat[1, 0] * xs + hmat[1, 1] * ys + hmat[1, 2]) / den - ys
        fit = homography.fit_homography(np.stack([u, v], -1))
        np.testing.assert_allclose(fit, hmat, rtol=1e-6, atol=1e-8)


class Layers(unittest.TestCase):
    def test_warp_by_an_integer_flow_is_a_shift(self):
        img = torch.arange(5 * 7, dtype=torch.float32).view(1, 1, 5, 7)
        flow = torch.zeros(1, 2, 5, 7)
        flow[:, 0], flow[:, 1] = 2.0, 1.0
        out = warp(img, flow)
        self.assertTrue(torch.equal(out[0, 0, 0:4, 0:5], img[0, 0, 1:5, 2:7]))
        self.assertEqual(float(out[0, 0, 4, 6]), 0.0)

    def test_the_gather_warp_equals_grid_sample(self):
        """Outside reference: PyTorch's grid_sample (bilinear, zeros, align_corners=True), which
        training uses; tolerance 1e-5 on values of 0..1, measured ~1e-7 (float rounding of the
        normalised coordinates). Flows reach past every border, and fall on exact pixels."""
        torch.manual_seed(3)
        for n in (1, 2):
            img = torch.rand(n, 5, 13, 17)
            flow = torch.randn(n, 2, 13, 17) * 6.0
            flow[:, :, 0, :4] = torch.tensor([-1.0, 0.0, 16.0, 3.0])  # exact integers, borders
            np.testing.assert_allclose(warp_by_gather(img, flow).numpy(), warp(img, flow).numpy(), atol=1e-5)
        flow.requires_grad_(True)
        warp_by_gather(img, flow).sum().backward()
        self.assertTrue(torch.isfinite(flow.grad).all() and flow.grad.abs().sum() > 0, "gradients reach the flow")

    def test_the_cost_volume_peaks_at_the_displacement(self):
        g = torch.Generator().manual_seed(2)
        f2 = torch.randn(1, 8, 20, 20, generator=g)
        dx, dy, r = 2, -1, 3
        f1 = torch.roll(f2, shifts=(-dy, -dx), dims=(2, 3))  # f1(p) = f2(p + d)
        cv = cost_volume(f1, f2, r)
        best = int(cv[0, :, 10, 10].argmax())
        self.assertEqual(divmod(best, 2 * r + 1), (dy + r, dx + r))

    def test_the_per_pixel_cost_volume_is_the_cosine_of_the_centred_features(self):
        g = torch.Generator().manual_seed(3)
        f1, f2 = torch.randn(1, 6, 9, 11, generator=g), torch.randn(1, 6, 9, 11, generator=g)
        # One pixel's features made 50x stronger: the per-image normalisation lets it dominate.
        f2[:, :, 4, 6] *= 50.0
        r = 2
        cv = cost_volume(f1, f2, r, "pixel")
        c1 = f1 - f1.mean(dim=(2, 3), keepdim=True)
        c2 = f2 - f2.mean(dim=(2, 3), keepdim=True)
        for (y, x), (dy, dx) in (((4, 5), (0, 1)), ((3, 3), (-1, 2)), ((6, 7), (1, -1))):
            u, v = c1[0, :, y, x], c2[0, :, y + dy, x + dx]
            cosine = float(torch.dot(u, v) / (u.norm() * v.norm()))
            plane = (dy + r) * (2 * r + 1) + (dx + r)
            self.assertAlmostEqual(float(cv[0, plane, y, x]), cosine, places=4)
        with self.assertRaises(ValueError):
            cost_volume(f1, f2, r, "channel")

    def test_local_contrast_removes_brightness_and_contrast(self):
        img = torch.tensor(np.stack([texture(*SMALL, seed=4 + c) for c in range(3)])[None] / 255.0, dtype=torch.float32)
        changed = 0.3 * img + 0.5
        np.testing.assert_allclose(local_contrast(changed, floor=0.0).numpy(), local_contrast(img, floor=0.0).numpy(), atol=2e-3)
        self.assertLess(float(local_contrast(torch.full((1, 3, 20, 20), 0.7)).abs().max()), 1e-3, "a uniform image is zero")
        self.assertGreater(float(local_contrast(img).std()), 0.5, "texture comes out near unit contrast")

    def test_the_cost_read_out_points_at_the_peak_and_starts_at_zero(self):
        r = 2
        readout = CostReadout(r, levels=2)
        cost = torch.zeros(1, (2 * r + 1) ** 2, 3, 4)
        cost[:, (1 + r) * (2 * r + 1) + (-2 + r)] = 5.0  # the displacement (dx, dy) = (-2, 1)
        self.assertEqual(float(readout(cost, 1).abs().max()), 0.0, "gain 0 at the start")
        with torch.no_grad():
            readout.gain.fill_(1.0 / READOUT_GAIN_SCALE)
        d = readout(cost, 1)
        np.testing.assert_allclose(d[0, :, 1, 2].detach().numpy(), [-2.0, 1.0], atol=1e-3)

    def test_config_overrides_are_typed_and_old_checkpoints_keep_the_old_graph(self):
        self.assertEqual(parse_override("cost_readout=false"), ("cost_readout", False))
        self.assertEqual(parse_override("search_range=3"), ("search_range", 3))
        for bad in ("cost_readout=1", "encoder=3", "search_range=three", "noequals"):
            with self.assertRaises(ValueError, msg=bad):
                parse_override(bad)
        with self.assertRaises(ValueError):
            preset("mobile", overrides=["cost_normalisation=channel"])
        self.assertEqual(preset("mobile", overrides=["cost_normalisation=image"]).cost_normalisation, "image")
        old = preset("mobile").to_dict()
        for key in ("cost_readout", "cost_normalisation", "input_normalisation", "hd_solver"):
            del old[key]
        cfg = NetConfig.from_dict(old)
        self.assertEqual((cfg.cost_readout, cfg.cost_normalisation, cfg.input_normalisation), (False, "image", "none"))
        self.assertFalse(cfg.hd_solver)
        self.assertEqual(parse_override("hd_solver=true"), ("hd_solver", True))
        with self.assertRaises(ValueError):
            preset("mobile", overrides=["hd_solver_trust_px=0"])
        # The parts of the learning diagnosis: a checkpoint from before them has one shared
        # estimator, the fusion and the HD, zero-start last layers and a map drawn at random.
        old = preset("mobile").to_dict()
        for key in ("shared_estimator", "sgf", "hd", "head_gain", "map_gain", "state"):
            del old[key]
        cfg = NetConfig.from_dict(old)
        self.assertEqual((cfg.shared_estimator, cfg.sgf, cfg.hd, cfg.head_gain, cfg.map_gain, cfg.state),
                         (True, True, True, 0.0, 1.0, "residual"))
        with self.assertRaises(ValueError):
            preset("mobile", overrides=["state=absolute"])
        self.assertEqual(preset("mobile", overrides=["fused_floor=0,0,0,0.5"]).fused_floor, (0.0, 0.0, 0.0, 0.5))
        for bad in ("fused_floor=0,0,0", "fused_floor=0,0,0,1", "fused_floor=0,a,0,0"):
            with self.assertRaises(ValueError, msg=bad):
                preset("mobile", overrides=[bad])
        shared = GyroFlowPlus(preset("mobile", SMALL, ["shared_estimator=true"]))
        own = GyroFlowPlus(preset("mobile", SMALL, ["shared_estimator=false"]))
        self.assertTrue(hasattr(shared, "estimator") and not hasattr(shared, "estimators"))
        self.assertEqual(len(own.estimators), own.cfg.decoded_levels)

    def test_resize_flow_scales_the_values(self):
        flow = torch.ones(1, 2, 10, 20)
        out = resize_flow(flow, (5, 40))
        self.assertTrue(torch.allclose(out[:, 0], torch.full((1, 5, 40), 2.0)))
        self.assertTrue(torch.allclose(out[:, 1], torch.full((1, 5, 40), 0.5)))


class Losses(unittest.TestCase):
    def test_photometric_and_census_are_lowest_for_the_true_flow(self):
        a, b, gyro, truth = textured_batch()
        mask = torch.ones(1, 1, *SMALL)
        w = losses.LossWeights()
        right = losses.photometric(a, warp(b, truth), mask, w)
        wrong = losses.photometric(a, warp(b, gyro), mask, w)
        self.assertLess(float(right), 0.2 * float(wrong))
        c_right = losses.census_loss(a, warp(b, truth), mask)
        c_wrong = losses.census_loss(a, warp(b, gyro), mask)
        self.assertLess(float(c_right), float(c_wrong))

    def test_levels_epe_counts_each_levels_error_in_input_pixels(self):
        """A constant truth of (2, 0) input px, levels at 1/2 and 1/4 each off by one of their
        own pixels in x, the lower half invalid: the mean of 1·2 and 1·4 input px."""
        truth = torch.zeros(1, 2, 16, 24)
        truth[:, 0] = 2.0
        valid = torch.ones(1, 1, 16, 24)
        valid[..., 8:, :] = 0.0
        halves = torch.zeros(1, 2, 8, 12)
        halves[:, 0] = 1.0 + 1.0
        quarters = torch.zeros(1, 2, 4, 6)
        quarters[:, 0] = 0.5 + 1.0
        quarters[:, 0, 2:] = 99.0  # invalid rows do not count
        self.assertAlmostEqual(float(losses.levels_epe([halves, quarters], truth, valid)), 3.0, places=5)

    def test_map_choice_is_lowest_for_a_map_open_where_the_proposal_is_nearer(self):
        """The proposal is right on the left half and the gyro field on the right: a map open on
        the left costs ``−ln 0.9`` a pixel, the opposite map ``−ln 0.1``; invalid pixels and
        those where the two are equally far (the last column) do not count."""
        truth = torch.zeros(1, 2, 4, 6)
        proposal, gyro = truth.clone(), truth.clone()
        proposal[..., 3:] = 1.0
        gyro[..., :3] = 1.0
        valid = torch.ones(1, 1, 4, 6)
        valid[..., 0, :] = 0.0
        left = torch.full((1, 1, 4, 6), 0.1)
        left[..., :3] = 0.9
        left[..., 0, :] = 0.5  # invalid
        proposal[..., 5], gyro[..., 5] = 1.0, -1.0
        left[..., 5] = 0.01  # equally far
        def cost(fusion_map):
            out = Outputs(flow=truth, network_flow=truth, fusion_map=fusion_map, homography_field=truth, levels=[],
                          coefficients=torch.zeros(1, 8), proposal=proposal)
            return float(losses.map_choice(out, gyro, truth, valid))
        self.assertAlmostEqual(cost(left), -float(np.log(0.9)), places=5)
        self.assertAlmostEqual(cost(1.0 - left), -float(np.log(0.1)), places=5)

    def test_the_maps_choice_can_weigh_the_proposal_against_the_homography_field(self):
        """``train --supervised-map-base homography``: the choice's other side is the homography
        field (the finest fusion's base once the HD has run), not the gyro field the network saw.
        Here the homography field is right on the right half and the gyro field wrong everywhere,
        so a map open on the left only is right against the first and wrong against the second."""
        from gyrofuse_py.training.train import supervised_loss
        truth = torch.zeros(1, 2, 4, 6)
        proposal, field = truth.clone(), truth.clone()
        proposal[..., 3:] = 1.0
        field[..., :3] = 1.0
        gyro = torch.full_like(truth, 3.0)
        valid = torch.ones(1, 1, 4, 6)
        left = torch.full((1, 1, 4, 6), 0.1)
        left[..., :3] = 0.9
        out = Outputs(flow=truth, network_flow=truth, fusion_map=left, homography_field=field, levels=[],
                      coefficients=torch.zeros(1, 8), proposal=proposal)
        def choice(base):
            return supervised_loss(out, gyro, truth, valid, map_weight=1.0, map_base=base).parts["map_choice"]
        self.assertAlmostEqual(choice("homography"), float(losses.map_choice(out, field, truth, valid)), places=6)
        self.assertAlmostEqual(choice("homography"), -float(np.log(0.9)), places=5)
        self.assertAlmostEqual(choice("gyro"), float(losses.map_choice(out, gyro, truth, valid)), places=6)
        self.assertGreater(choice("gyro"), 5 * choice("homography"), "against the wrong gyro field the proposal is nearer everywhere")

    def test_ssim_of_an_image_with_itself_is_zero(self):
        x = torch.rand(1, 3, 16, 16)
        self.assertLess(float(losses.ssim_dissimilarity(x, x).max()), 1e-5)
        self.assertGreater(float(losses.ssim_dissimilarity(x, torch.rand(1, 3, 16, 16)).mean()), 0.1)

    def test_smoothness_of_a_ramp_on_a_flat_image(self):
        residual = torch.zeros(1, 2, 8, 10)
        residual[:, 0] = torch.arange(10, dtype=torch.float32) * 0.5  # d/dx = 0.5, d/dy = 0
        image = torch.full((1, 3, 8, 10), 0.3)
        value = losses.smoothness(residual, image, alpha=10.0)
        # x gradients: 0.5 on channel 0, 0 on channel 1 → mean 0.25; y gradients 0.
        self.assertAlmostEqual(float(value), 0.25, places=6)
        self.assertEqual(float(losses.smoothness(torch.ones(1, 2, 8, 10), image, 10.0)), 0.0)

    def test_normalised_terms_are_each_pairs_loss_over_the_gyro_fields(self):
        clean_a, clean_b, gyro, truth = textured_batch()
        g = torch.Generator().manual_seed(1)
        # A dark, noisy copy of the same pair: its photometric loss is several times the clean one's.
        noisy_a = (0.3 * clean_a + 0.05 * torch.randn(clean_a.shape, generator=g)).clamp(0, 1)
        noisy_b = (0.3 * clean_b + 0.05 * torch.randn(clean_b.shape, generator=g)).clamp(0, 1)
        a, b, gyros = torch.cat([clean_a, noisy_a]), torch.cat([clean_b, noisy_b]), torch.cat([gyro, gyro])
        w = dataclasses.replace(losses.NORMALISED, normalise_floor=0.0, smooth=0.0)

        at_gyro = losses.total_loss(outputs_of(gyros), outputs_of(-gyros), a, b, gyros, -gyros, w, False, False)
        self.assertAlmostEqual(at_gyro.parts["photo"], 2.0, places=5)  # 1 per direction
        self.assertAlmostEqual(at_gyro.parts["homography"], 2.0, places=5)
        truths = torch.cat([truth, truth])
        at_truth = losses.total_loss(outputs_of(truths), outputs_of(-gyros), a, b, gyros, -gyros, w, False, False)
        mask = torch.ones(1, 1, *SMALL)
        ratios = []
        for x, y in ((clean_a, clean_b), (noisy_a, noisy_b)):
            right = losses.photometric(x, warp(y, truth), in_view(truth) * mask, w)
            gyro_only = losses.photometric(x, warp(y, gyro), in_view(truth) * mask, w)
            ratios.append(float(right / gyro_only))
        # The backward direction is left at the gyro field: 1.
        self.assertAlmostEqual(at_truth.parts["photo"], 0.5 * (ratios[0] + ratios[1]) + 1.0, places=4)
        self.assertLess(ratios[0], 0.3)
        self.assertGreater(ratios[1], ratios[0])

    def test_the_census_data_term_replaces_l1_ssim_everywhere(self):
        a, b, gyro, truth = textured_batch()
        w = dataclasses.replace(losses.CENSUS, normalise_floor=0.0, smooth=0.0)

        at_gyro = losses.total_loss(outputs_of(gyro), outputs_of(-gyro), a, b, gyro, -gyro, w, True, True)
        self.assertAlmostEqual(at_gyro.parts["photo"], 2.0, places=5)  # 1 per direction
        self.assertEqual(at_gyro.parts["census"], 0.0)  # not added a second time
        at_truth = losses.total_loss(outputs_of(truth), outputs_of(-gyro), a, b, gyro, -gyro, w, False, False)
        mask = in_view(truth)
        ratio = float(losses.census_loss(a, warp(b, truth), mask) / losses.census_loss(a, warp(b, gyro), mask))
        self.assertLess(ratio, 0.5)
        self.assertAlmostEqual(at_truth.parts["photo"], ratio + 1.0, places=4)
        with self.assertRaises(ValueError):
            losses.data_term(a, b, mask, dataclasses.replace(w, data="l2"))

    def test_forward_backward_occlusion(self):
        f = torch.zeros(1, 2, 12, 12)
        f[:, 0] = 2.0
        consistent = losses.occlusion_mask(f, -f)
        self.assertEqual(float(consistent[..., :, :10].min()), 1.0)
        self.assertEqual(float(consistent[..., :, 10:].max()), 0.0)  # lands outside
        inconsistent = losses.occlusion_mask(f, f)
        self.assertEqual(float(inconsistent.max()), 0.0)


class LossCeiling(unittest.TestCase):
    def test_the_per_pair_fit_finds_the_true_shift_from_a_wrong_gyro_field(self):
        a, b, gyro, truth = textured_batch()
        inner = (slice(None), slice(None), slice(8, -8), slice(8, -8))
        before = float((gyro - truth)[inner].norm(dim=1).mean())
        for term in ("l1-ssim", "census"):
            with self.subTest(term=term):
                fitted = ceiling.fit_residual(a, b, gyro, ceiling.FitSettings(steps=200, smooth=1.0, term=term))
                after = float((fitted - truth)[inner].norm(dim=1).mean())
                self.assertLess(after, 0.2 * before, f"{term}: {before:.3f} -> {after:.3f} px")
        with self.assertRaises(ValueError):
            ceiling.FitSettings(term="l2").data_term(a, b, torch.ones(1, 1, *SMALL))

    def test_summary_averages_the_category_means(self):
        rows = [{"category": c, "aepe_gyro": g, "aepe_fit": f, "loss_gyro": 1.0, "loss_truth": 0.5, "loss_fit": 0.7}
                for c, g, f in (("RE", 1.0, 0.5), ("RE", 3.0, 1.5), ("Dark", 2.0, 3.0))]
        table = ceiling.summary(rows)
        self.assertEqual(table["RE"]["aepe_gyro"], 2.0)
        self.assertEqual(table["Avg"]["aepe_gyro"], 2.0)  # (2 + 2) / 2, not (1 + 3 + 2) / 3
        self.assertEqual(table["Avg"]["aepe_fit"], 2.0)  # (1 + 3) / 2
        self.assertEqual(table["Avg"]["pairs"], 3)
        self.assertIn("| Dark | 1 | 2.000 | 3.000 | +50.0 % |", ceiling.markdown(table))


class Training(unittest.TestCase):
    def test_the_gyro_jitter_adds_one_constant_per_pair_within_its_bound(self):
        from gyrofuse_py.training.data import jitter_gyro

        gyro = torch.randn(3, 2, 8, 10)
        rng = np.random.default_rng(0)
        error = jitter_gyro(gyro, 2.0, rng) - gyro
        self.assertTrue(torch.allclose(error, error[:, :, :1, :1].expand_as(error), atol=1e-6))
        self.assertLessEqual(float(error.abs().max()), 2.0 + 1e-6)
        self.assertGreater(float(error[:, :, 0, 0].std()), 0.1, "each pair its own error")
        state = rng.bit_generator.state
        self.assertIs(jitter_gyro(gyro, 0.0, rng), gyro)
        self.assertEqual(rng.bit_generator.state, state, "no jitter draws nothing: older runs resume as they were")

    def test_a_share_of_the_jitter_leaves_the_other_pairs_exact(self):
        from gyrofuse_py.training.data import jitter_gyro

        gyro = torch.randn(400, 2, 2, 2)
        error = jitter_gyro(gyro, 1.0, np.random.default_rng(1), share=0.25) - gyro
        moved = (error.abs().amax(dim=(1, 2, 3)) > 0).float().mean()
        self.assertGreater(float(moved), 0.15)
        self.assertLess(float(moved), 0.35)

    def test_a_few_steps_lower_the_loss_and_the_error(self):
        for w in (losses.LossWeights(), losses.NORMALISED, losses.CENSUS):
            with self.subTest(normalise=w.normalise, data=w.data):
                self.few_steps(w)

    def few_steps(self, w):
        torch.manual_seed(0)
        # The learned layers' training: the motion search (no weights, detached) left out.
        net = GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false"]))
        a, b, gyro, truth = textured_batch()
        opt = torch.optim.Adam(net.parameters(), lr=2e-3)

        def step():
            out_f = net(a, b, gyro)
            out_b = net(b, a, -gyro)
            return losses.total_loss(out_f, out_b, a, b, gyro, -gyro, w, use_occlusion=False, use_census=False), out_f

        first, out0 = step()
        # 80 steps: from the local contrast input (the mobile preset's) the census
        # term falls more slowly at first on this pair (1.26 after 40 steps, 0.65 after 80; from
        # the raw frames 0.77 and 0.95), though the flow ends closer to the truth (0.12 px vs 0.30).
        for _ in range(80):
            loss, _ = step()
            opt.zero_grad()
            loss.total.backward()
            opt.step()
        last, out1 = step()
        # The total is lower, and the final flows' data term (both directions) is at least half the
        # way from where it started to that of the true flows. (The homography field learns later
        # with the census term, so it is not checked here.)
        self.assertLess(last.parts["total"], first.parts["total"])
        at_truth = losses.total_loss(outputs_of(truth), outputs_of(-truth), a, b, gyro, -gyro, w, use_occlusion=False, use_census=False)
        start, end, best = first.parts["photo"], last.parts["photo"], at_truth.parts["photo"]
        self.assertLess(best, start)
        self.assertLess(end, start - 0.5 * (start - best), f"data term {start:.4f} -> {end:.4f}, true flow {best:.4f}")
        inner = (slice(None), slice(None), slice(8, -8), slice(8, -8))
        err0 = float((out0.flow - truth)[inner].norm(dim=1).mean())
        err1 = float((out1.flow - truth)[inner].norm(dim=1).mean())
        self.assertLess(err1, 0.7 * err0, f"AEPE {err0:.3f} -> {err1:.3f}")


@unittest.skipUnless(os.environ.get("GYROFUSE_BIN"), "needs the gyrofuse tool ($GYROFUSE_BIN)")
class WithTheTool(unittest.TestCase):
    """Needs ``gyrofuse`` for a synthetic dataset and the core's gyro fields."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.data = Path(cls.tmp.name) / "data"
        subprocess.run([os.environ["GYROFUSE_BIN"], "synth", "--out", str(cls.data), "--count", "2", "--seed", "5",
                        "--split", "train", "--supersample", "1", "--threads", "2"], check=True, capture_output=True)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_runs_sharing_a_dataset_compute_its_gyro_fields_apart(self):
        """Two readers of the same samples at once (two trainings on one dataset) each get every
        field, equal; without ``keep`` nothing is left in the dataset, with it the files are there
        and hold the same field."""
        import threading

        from gyrofuse_py.training.data import field_names, gyro_fields, select

        samples = select(self.data, "all")
        names = field_names("per-row")
        self.assertFalse(any((s.folder / n).exists() for s in samples for n in names))
        got, errors = [None, None], []

        def read(k):
            try:
                got[k] = [(s.name, fw, bw) for s, fw, bw in gyro_fields(samples, "per-row")]
            except Exception as e:  # noqa: BLE001 - the test reports whatever a reader met
                errors.append(e)

        threads = [threading.Thread(target=read, args=(k,)) for k in (0, 1)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(errors, [])
        self.assertEqual([x[0] for x in got[0]], [s.name for s in samples])
        for (_, fw0, bw0), (_, fw1, bw1) in zip(*got):
            self.assertTrue(np.array_equal(fw0, fw1) and np.array_equal(bw0, bw1))
        self.assertFalse(any((s.folder / n).exists() for s in samples for n in names))
        kept = [(fw, bw) for _, fw, bw in gyro_fields(samples, "per-row", keep=True)]
        for s, (fw, bw), (_, fw0, bw0) in zip(samples, kept, got[0]):
            self.assertTrue(np.array_equal(read_flo(s.folder / names[0]), fw0))
            self.assertTrue(np.array_equal(fw, fw0) and np.array_equal(bw, bw0))

    def test_pairs_carry_the_cores_gyro_field_resized(self):
        pairs = PairSet(self.data, "train", "slerp", SMALL)
        folder = self.data / "sample_00000"
        ref = Path(self.tmp.name) / "ref.flo"
        subprocess.run([os.environ["GYROFUSE_BIN"], "field", "--log", str(folder / "recording.txt"), "--pair", "1",
                        "--mode", "slerp", "--out", str(ref)], check=True, capture_output=True)
        expected = resize_flow(torch.from_numpy(read_flo(ref)).permute(2, 0, 1)[None], SMALL)[0]
        self.assertTrue(torch.allclose(pairs.pairs[0].gyro_forward, expected, atol=1e-6))
        self.assertFalse((folder / "gyro_slerp_forward.flo").exists(), "fields written for loading are removed")
        rng = np.random.default_rng(0)
        flipped = None
        for _ in range(8):
            a, b, gf, gb = pairs.batch([0], None, rng)
            if not torch.equal(a[0], pairs.pairs[0].frame_a):
                flipped = (a, gf)
                break
        self.assertIsNotNone(flipped, "a flip in 8 draws")
        a, gf = flipped
        self.assertTrue(torch.equal(a[0], pairs.pairs[0].frame_a.flip(-1)))
        self.assertTrue(torch.equal(gf[0, 0], -pairs.pairs[0].gyro_forward[0].flip(-1)))

    def test_pairs_with_truth_crop_and_flip_it_with_the_frames(self):
        pairs = PairSet(self.data, "train", "slerp", SMALL, truth=True, camera=True)
        p = pairs.pairs[0]
        truth, valid = read_truth(p.sample.folder, SMALL)
        self.assertTrue(torch.equal(p.truth, truth[0]) and torch.equal(p.valid, valid[0]))
        # The synthetic truth is the gyro field's within pixels, not its negation or a neighbour's,
        # and so is the camera-motion field.
        self.assertLess(float((p.truth - p.gyro_forward).norm(dim=0).median()), 1.0)
        self.assertLess(float((p.camera - p.gyro_forward).norm(dim=0).median()), 1.0)
        rng = np.random.default_rng(1)
        seen = set()
        for _ in range(16):
            a, _, _, _, t, v, c, cv = pairs.batch([0], None, rng)
            flipped = not torch.equal(a[0], p.frame_a)
            if flipped:
                self.assertTrue(torch.equal(a[0], p.frame_a.flip(-1)))
                for got, field in ((t, p.truth), (c, p.camera)):
                    self.assertTrue(torch.equal(got[0, 0], -field[0].flip(-1)) and torch.equal(got[0, 1], field[1].flip(-1)))
                self.assertTrue(torch.equal(v[0], p.valid.flip(-1)) and torch.equal(cv[0], p.camera_valid.flip(-1)))
            else:
                self.assertTrue(torch.equal(t[0], p.truth) and torch.equal(v[0], p.valid))
                self.assertTrue(torch.equal(c[0], p.camera) and torch.equal(cv[0], p.camera_valid))
            seen.add(flipped)
        self.assertEqual(seen, {False, True}, "both a flipped and a plain draw in 16")
        # A crop takes the same window of the truth as of the frames.
        a, _, _, _, t, *_ = pairs.batch([0], (32, 64), np.random.default_rng(2), flip=False)
        y, x = next((y, x) for y in range(SMALL[0] - 31) for x in range(SMALL[1] - 63) if torch.equal(a[0], p.frame_a[:, y : y + 32, x : x + 64]))
        self.assertTrue(torch.equal(t[0], p.truth[:, y : y + 32, x : x + 64]))
        self.assertEqual(len(PairSet(self.data, "train", "slerp", SMALL).batch([0], None, rng)), 4)
        self.assertEqual(len(PairSet(self.data, "train", "slerp", SMALL, truth=True).batch([0], None, rng)), 6)

    def test_training_starts_with_a_supervised_stage_on_the_truth(self):
        from gyrofuse_py.training import train

        out = Path(self.tmp.name) / "supervised"
        args = ["--data", str(self.data), "--size", "mobile", "--input-size", "96x64", "--crop", "64x64", "--batch", "1",
                "--supervised-steps", "2", "--stage1-steps", "1", "--stage2-steps", "0", "--quiet", "--threads", "1",
                "--log-every", "1", "--set", "head_gain=0", "--set", "motion_search=false", "--set", "hd_solver=false",
                "--out", str(out)]
        self.assertEqual(train.main(args + ["--val", str(self.data), "--val-split", "all", "--val-every", "2"]), 0)
        lines = [json.loads(x) for x in (out / "log.jsonl").read_text().splitlines()]
        self.assertEqual([x["step"] for x in lines if "validation" in x], [2, 3])
        lines = [x for x in lines if "stage" in x]
        self.assertEqual([x["stage"] for x in lines], [0, 0, 1])
        # The weights at each validation are kept, loadable as a network.
        for step in (2, 3):
            _, kept = checkpoint.load_network(out / "validated" / f"step-{step}.pt")
            self.assertEqual(kept["step"], step)
        final = torch.load(out / "checkpoint.pt", weights_only=False)["model"]
        self.assertTrue(all(torch.equal(final[k], kept["model"][k]) for k in final))
        # The untrained learned layers return the gyro field exactly: their first error is the gyro field's.
        self.assertAlmostEqual(lines[0]["epe"], lines[0]["epe_gyro"], places=4)
        self.assertIn("photo", lines[2])
        # Without the homography field's weight its truth is neither read nor scored.
        self.assertNotIn("hd_epe", lines[0])
        # With the homography field supervised too, the loss is the sum of both errors.
        hd = Path(self.tmp.name) / "supervised-hd"
        self.assertEqual(train.main([*args[:-1], str(hd), "--supervised-hd-weight", "1"]), 0)
        first = json.loads((hd / "log.jsonl").read_text().splitlines()[0])
        self.assertAlmostEqual(first["total"], first["epe"] + first["hd_epe"], places=5)
        self.assertGreater(first["hd_epe"], 0.0)
        # A folder without the truth is refused before training, with the reason.
        bare = Path(self.tmp.name) / "bare"
        shutil.copytree(self.data, bare)
        for f in bare.glob("sample_*/flow.flo"):
            f.unlink()
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            code = train.main([*args[:1], str(bare), *args[2:-1], str(Path(self.tmp.name) / "bare-run")])
        self.assertEqual(code, 2)
        self.assertIn("no ground truth", err.getvalue())

    def test_training_only_a_prefix_keeps_the_rest_as_loaded(self):
        from gyrofuse_py.training import train

        first = Path(self.tmp.name) / "before-only"
        args = ["--data", str(self.data), "--size", "mobile", "--input-size", "96x64", "--crop", "64x64", "--batch", "1",
                "--supervised-steps", "2", "--stage1-steps", "0", "--stage2-steps", "0", "--quiet", "--threads", "1",
                "--log-every", "1", "--set", "motion_search=false", "--set", "hd_solver=true",
                "--set", "hd_solver_learned=true", "--supervised-hd-weight", "1"]
        self.assertEqual(train.main(args + ["--out", str(first)]), 0)
        only = Path(self.tmp.name) / "registration-only"
        self.assertEqual(train.main(args + ["--init", str(first / "checkpoint.pt"), "--train-only", "registration.",
                                            "--supervised-flow-weight", "0", "--lr", "1e-2", "--out", str(only)]), 0)
        before = torch.load(first / "checkpoint.pt", weights_only=False)["model"]
        after = torch.load(only / "checkpoint.pt", weights_only=False)["model"]
        changed = {k for k in before if not torch.equal(before[k], after[k])}
        self.assertTrue(changed, "the learned registration step trained")
        self.assertTrue(all(k.startswith("registration.") for k in changed), sorted(changed)[:3])
        # Without the flow's term the loss is the homography field's alone.
        line = json.loads((only / "log.jsonl").read_text().splitlines()[0])
        self.assertAlmostEqual(line["total"], line["hd_epe"], places=6)
        self.assertNotAlmostEqual(line["epe"], 0.0)
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            code = train.main(args + ["--train-only", "nothing.", "--out", str(Path(self.tmp.name) / "none")])
        self.assertEqual(code, 2)
        self.assertIn("no parameter", err.getvalue())
        # Several --data folders are one training set, in order.
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            code = train.main([*args[:2], str(self.data), *args[2:], "--limit", "1", "--out", str(Path(self.tmp.name) / "two")])
        self.assertEqual(code, 0)
        self.assertIn(" 2 training pairs", err.getvalue())

    def test_training_resumes_into_the_supervised_stage_bit_for_bit(self):
        from gyrofuse_py.training import train

        base = ["--data", str(self.data), "--size", "mobile", "--input-size", "96x64", "--crop", "64x64", "--batch", "1",
                "--supervised-steps", "2", "--stage1-steps", "1", "--stage2-steps", "0", "--quiet", "--threads", "1",
                "--checkpoint-every", "1"]
        whole, part = Path(self.tmp.name) / "sup-whole", Path(self.tmp.name) / "sup-part"
        self.assertEqual(train.main(base + ["--out", str(whole)]), 0)
        self.assertEqual(train.main(base + ["--out", str(part), "--stop-after", "1"]), 0)
        self.assertEqual(train.main(base + ["--out", str(part), "--resume"]), 0)
        a = torch.load(whole / "checkpoint.pt", weights_only=False)["model"]
        b = torch.load(part / "checkpoint.pt", weights_only=False)["model"]
        for k in a:
            self.assertTrue(torch.equal(a[k], b[k]), k)

    def test_training_resumes_bit_for_bit(self):
        from gyrofuse_py.training import train

        base = ["--data", str(self.data), "--size", "mobile", "--input-size", "96x64", "--crop", "64x64", "--batch", "1",
                "--stage1-steps", "2", "--stage2-steps", "2", "--quiet", "--threads", "1", "--checkpoint-every", "2",
                "--gyro-jitter", "1.0"]
        whole = Path(self.tmp.name) / "whole"
        self.assertEqual(train.main(base + ["--out", str(whole)]), 0)
        part = Path(self.tmp.name) / "part"
        first_half = base.copy()
        first_half[first_half.index("--stage2-steps") + 1] = "0"
        self.assertEqual(train.main(first_half + ["--out", str(part)]), 0)
        self.assertEqual(train.main(base + ["--out", str(part), "--resume"]), 0)
        a = torch.load(whole / "checkpoint.pt", weights_only=False)["model"]
        b = torch.load(part / "checkpoint.pt", weights_only=False)["model"]
        for k in a:
            self.assertTrue(torch.equal(a[k], b[k]), k)
        lines = [json.loads(x) for x in (whole / "log.jsonl").read_text().splitlines()]
        self.assertEqual([x["stage"] for x in lines if "stage" in x][-1], 2)

    def test_training_with_the_normalised_loss_logs_terms_near_one(self):
        from gyrofuse_py.training import train

        out = Path(self.tmp.name) / "normalised"
        args = ["--data", str(self.data), "--size", "mobile", "--input-size", "96x64", "--crop", "64x64", "--batch", "1",
                "--stage1-steps", "1", "--stage2-steps", "1", "--quiet", "--threads", "1", "--log-every", "1",
                "--loss", "normalised", "--set", "head_gain=0", "--out", str(out)]
        self.assertEqual(train.main(args), 0)
        lines = [json.loads(x) for x in (out / "log.jsonl").read_text().splitlines()]
        # An untrained network returns the gyro field: each direction's term is about 1.
        self.assertTrue(1.0 < lines[0]["photo"] <= 2.0, lines[0])
        self.assertGreater(lines[1]["census"], 1.0)

    def test_init_starts_a_new_schedule_from_a_checkpoints_weights(self):
        from gyrofuse_py.training import train

        base = ["--data", str(self.data), "--size", "mobile", "--input-size", "96x64", "--crop", "64x64", "--batch", "1",
                "--stage1-steps", "0", "--stage2-steps", "1", "--quiet", "--threads", "1"]
        first = Path(self.tmp.name) / "first"
        self.assertEqual(train.main(base + ["--out", str(first), "--lr", "1e-3"]), 0)
        tuned = Path(self.tmp.name) / "tuned"
        # Learning rate 0: the fine-tuning's one step keeps the weights it started from.
        args = base + ["--out", str(tuned), "--init", str(first / "checkpoint.pt"), "--loss", "census", "--lr", "0", "--lr-final", "0"]
        self.assertEqual(train.main(args), 0)
        start = torch.load(first / "checkpoint.pt", weights_only=False)
        end = torch.load(tuned / "checkpoint.pt", weights_only=False)
        self.assertEqual(end["step"], 1)
        for k in start["model"]:
            self.assertTrue(torch.equal(start["model"][k], end["model"][k]), k)
        # Both runs start from the same seed: the tuned run's own initial weights are not the first run's.
        torch.manual_seed(20241213)
        own = GyroFlowPlus(preset("mobile", (64, 96))).state_dict()
        self.assertTrue(any(not torch.equal(own[k], start["model"][k]) for k in own), "the first run moved its weights")
        self.assertEqual(train.main(args + ["--resume"]), 2)
        # The weights must fit, not the config: another input size and fusion floors are a fine-tuning,
        # one estimator shared by the levels another network.
        other = base + ["--init", str(first / "checkpoint.pt"), "--input-size", "128x64", "--set", "fused_floor=0,0,0,0"]
        self.assertEqual(train.main(other + ["--out", str(Path(self.tmp.name) / "resized")]), 0)
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            code = train.main(other + ["--out", str(Path(self.tmp.name) / "other"), "--set", "shared_estimator=true"])
        self.assertEqual(code, 2)
        self.assertIn("do not fit", err.getvalue())

    def test_the_supervised_oracle_is_marked_and_validated(self):
        from gyrofuse_py.diagnostics import oracle

        out = Path(self.tmp.name) / "oracle"
        args = ["--data", str(self.data), "--split", "all", "--val", str(self.data), "--val-split", "all", "--out", str(out),
                "--input-size", "96x64", "--crop", "64x64", "--batch", "1", "--steps", "4", "--log-every", "2", "--val-every", "4", "--threads", "1",
                "--set", "head_gain=0"]
        self.assertEqual(oracle.main(args), 0)
        self.assertIn("ORACLE", json.loads((out / "config.json").read_text()))
        lines = [json.loads(x) for x in (out / "log.jsonl").read_text().splitlines()]
        self.assertEqual([x["step"] for x in lines if "epe" in x], [2, 4])
        self.assertTrue(all(x["epe"] > 0 and x["epe_gyro"] > 0 for x in lines if "epe" in x))
        report = lines[-1]["validation"]
        self.assertEqual(set(report), {"RE", "Dark", "Avg"})
        # The untrained network (zero-start last layers) returns the gyro field; four small steps
        # keep it near it.
        self.assertLess(abs(report["Avg"]["net"] - report["Avg"]["gyro"]), 0.5 * report["Avg"]["gyro"])
        # The weights at the validation are kept, marked, and load as a network of the run's config
        # (what export and --init read).
        from gyrofuse_py.training.checkpoint import load_network

        kept, ckpt = load_network(out / "weights.pt")
        self.assertEqual((ckpt["step"], ckpt["gyro_mode"]), (4, "slerp"))
        self.assertIn("ground truth", ckpt["oracle"])
        self.assertEqual(tuple(kept.cfg.input_size), (64, 96))
        # With the gyro input zeroed its reference is the identity: a larger error than the gyro
        # field's on the same crops, and no validation.
        zero = Path(self.tmp.name) / "oracle-zero"
        self.assertEqual(oracle.main([x if x != str(out) else str(zero) for x in args] + ["--zero-gyro"]), 0)
        zero_lines = [json.loads(x) for x in (zero / "log.jsonl").read_text().splitlines()]
        self.assertFalse(any("validation" in x for x in zero_lines))
        for with_gyro, without in zip([x for x in lines if "epe" in x], zero_lines):
            self.assertGreater(without["epe_gyro"], with_gyro["epe_gyro"])

    def test_the_shift_probe_moves_frame_b_by_its_shift_and_starts_from_identity(self):
        from gyrofuse_py.diagnostics import shift_probe

        gen = torch.Generator().manual_seed(4)
        source = shift_probe.value_noise(2, 64 + 2 * shift_probe.MARGIN, 96 + 2 * shift_probe.MARGIN, gen)
        a, b, truth = shift_probe.shifted_pair(source, (64, 64), 3.0, gen)
        self.assertEqual(tuple(truth.shape), (2, 2, 64, 64))
        self.assertGreater(float(truth.abs().amax()), 0.5)
        # b(p + d) = a(p): warping b by the shift gives a back (up to a second bilinear
        # interpolation), warping by the opposite shift does not.
        inner = (slice(None), slice(None), slice(8, -8), slice(8, -8))
        right = float((warp(b, truth) - a)[inner].abs().mean())
        wrong = float((warp(b, -truth) - a)[inner].abs().mean())
        self.assertLess(right, 0.25 * wrong)
        out = Path(self.tmp.name) / "probe.json"
        args = ["--frames", str(self.data), "--split", "all", "--limit", "2", "--crop", "64x64", "--steps", "2", "--threads", "1", "--json", str(out)]
        self.assertEqual(shift_probe.main(args), 0)
        blocks = json.loads(out.read_text())["blocks"]
        self.assertEqual([x["steps"] for x in blocks], [2])
        # The untrained network returns its zero gyro input, so its error is the identity's.
        self.assertGreater(blocks[0]["epe_over_identity"], 0.5)
        self.assertLess(blocks[0]["epe_over_identity"], 2.0)
        too_big = ["--frames", str(self.data), "--split", "all", "--crop", "384x288", "--steps", "1"]
        self.assertEqual(shift_probe.main(too_big), 2)

    def test_loss_ceiling_scores_the_fit_against_the_ground_truth(self):
        out = Path(self.tmp.name) / "ceiling.json"
        args = ["--data", str(self.data), "--input-size", "96x64", "--steps", "3", "--quiet", "--json", str(out)]
        self.assertEqual(ceiling.main(args), 0)
        report = json.loads(out.read_text())
        rows = {r["sample"]: r for r in report["rows"]}
        self.assertEqual(set(rows), {"sample_00000", "sample_00001"})
        self.assertEqual(report["summary"]["Avg"]["pairs"], 2)
        clear = rows["sample_00000"]
        self.assertEqual(clear["category"], "RE")
        # The renderer's exact flow explains a clear pair better than the rotation-only gyro field.
        self.assertLess(clear["loss_truth"], clear["loss_gyro"])
        self.assertGreater(clear["aepe_gyro"], 0.0)


class Export(unittest.TestCase):
    def test_onnxruntime_matches_pytorch(self):
        """Outside reference: onnxruntime 1.32 on the exported graph (warps as gathers) against
        PyTorch (warps by grid_sample); tolerance 1e-4 px on the flows (measured 2e-6 on the
        384×288 mobile graph with GridSample exported) and 1e-5 on the fusion map. Without the
        registration step, whose float32 solve has its own parity test (test_registration), and
        without the motion search, whose export the shipped graph's parity tests check
        (test_runtime_parity, test_shipped_models)."""
        import onnx
        import onnxruntime as ort

        from gyrofuse_py.training.export import export

        net = perturbed(GyroFlowPlus(preset("mobile", SMALL, ["hd_solver=false", "motion_search=false"])))
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "m.onnx"
            export(net, path, "slerp")
            meta = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
            self.assertEqual((meta["gyrofuse.input_width"], meta["gyrofuse.input_height"]), ("96", "64"))
            ops = {n.op_type for n in onnx.load(str(path)).graph.node}
            self.assertNotIn("Inverse", ops)
            # Warps are exported as gathers: tract's GridSample is slow (layers.gather_warp).
            self.assertNotIn("GridSample", ops)
            self.assertIn("Gather", ops)
            session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
            h, w = SMALL
            torch.manual_seed(9)
            a, b, g = torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.randn(1, 2, h, w) * 3
            with torch.no_grad():
                ref = net(a, b, g)
            got = session.run(None, {"frame_a": a.numpy(), "frame_b": b.numpy(), "gyro_field": g.numpy()})
        np.testing.assert_allclose(got[0], ref.flow.numpy(), atol=1e-4)
        np.testing.assert_allclose(got[1], ref.fusion_map.numpy(), atol=1e-5)
        np.testing.assert_allclose(got[2], ref.homography_field.numpy(), atol=1e-4)
        np.testing.assert_allclose(got[3], ref.network_flow.numpy(), atol=1e-4)
        # No weightless stage after the decoder here: the network's flow is the flow.
        self.assertTrue(torch.equal(ref.network_flow, ref.flow))


    def test_untrained_export_is_the_gyro_field_and_ignores_the_weights(self):
        """``export --untrained`` (the ablation's stages-only graph): a fresh network of the
        checkpoint's config with zero-start last layers returns its gyro field input exactly,
        where the checkpoint's own perturbed weights do not."""
        import onnxruntime as ort

        from gyrofuse_py.training.export import main as export_main

        cfg = preset("mobile", SMALL, ["hd_solver=false", "motion_search=false", "head_gain=0"])
        net = perturbed(GyroFlowPlus(cfg))
        h, w = SMALL
        torch.manual_seed(5)
        a, b, g = torch.rand(1, 3, h, w), torch.rand(1, 3, h, w), torch.randn(1, 2, h, w)
        feed = {"frame_a": a.numpy(), "frame_b": b.numpy(), "gyro_field": g.numpy()}
        with tempfile.TemporaryDirectory() as tmp:
            ckpt, trained, fresh = Path(tmp) / "c.pt", Path(tmp) / "trained.onnx", Path(tmp) / "fresh.onnx"
            torch.save({"config": cfg.to_dict(), "model": net.state_dict(), "step": 1, "gyro_mode": "slerp"}, ckpt)
            self.assertEqual(export_main(["--checkpoint", str(ckpt), "--out", str(trained)]), 0)
            self.assertEqual(export_main(["--checkpoint", str(ckpt), "--out", str(fresh), "--untrained"]), 0)
            flows = {name: ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(["flow"], feed)[0]
                     for name, path in (("trained", trained), ("fresh", fresh))}
        self.assertEqual(float(np.abs(flows["fresh"] - feed["gyro_field"]).max()), 0.0)
        self.assertGreater(float(np.abs(flows["trained"] - feed["gyro_field"]).max()), 1e-3)


if __name__ == "__main__":
    unittest.main()


class Quantize(unittest.TestCase):
    def test_int8_graph_has_tract_runnable_int8_convolutions(self):
        """Every Conv but the blocks' last ones becomes a QLinearConv, no contrib op tract lacks appears, and onnxruntime
        (the outside reference) runs the int8 graph close to the f32 one. Random weights on random
        images are the worst case for 8-bit activations (measured: 0.11 px mean difference on a
        0.45 px correction); the bar here is half the correction, the real bar (AEPE within 5 %)
        is measured with the trained weights on the benchmark (model/weights/README.md) and
        by test_shipped_models.py."""
        import onnx
        import onnxruntime as ort

        from gyrofuse_py.training.export import export
        from gyrofuse_py.training.quantize import quantize

        # The convolutions' quantisation: the motion search (no convolution) left out.
        net = perturbed(GyroFlowPlus(preset("mobile", SMALL, ["motion_search=false"])))
        h, w = SMALL
        torch.manual_seed(11)
        calib = [{"frame_a": torch.rand(1, 3, h, w).numpy(), "frame_b": torch.rand(1, 3, h, w).numpy(),
                  "gyro_field": (torch.randn(1, 2, 1, 1) * 2).expand(1, 2, h, w).contiguous().numpy()} for _ in range(4)]
        with tempfile.TemporaryDirectory() as tmp:
            f32, int8 = Path(tmp) / "f32.onnx", Path(tmp) / "int8.onnx"
            export(net, f32, "slerp")
            quantize(f32, int8, calib)
            model = onnx.load(str(int8))
            ops = [n.op_type for n in model.graph.node]
            meta = {p.key: p.value for p in model.metadata_props}
            self.assertEqual(meta["gyrofuse.precision"], "int8")
            convs = [n.name for n in onnx.load(str(f32)).graph.node if n.op_type == "Conv"]
            kept = [c for c in convs if "/last" in c]
            self.assertGreater(len(kept), 0)
            self.assertEqual(ops.count("Conv"), len(kept), "only the blocks' last convolutions stay f32")
            self.assertEqual(ops.count("QLinearConv"), len(convs) - len(kept))
            for contrib in ("QLinearLeakyRelu", "QLinearConcat", "QLinearAdd", "QLinearMul", "QLinearSigmoid"):
                self.assertNotIn(contrib, ops)
            s32 = ort.InferenceSession(str(f32), providers=["CPUExecutionProvider"])
            s8 = ort.InferenceSession(str(int8), providers=["CPUExecutionProvider"])
            inputs = calib[0]
            f_32 = s32.run(None, inputs)[0]
            f_8 = s8.run(None, inputs)[0]
        moved = np.abs(f_32 - inputs["gyro_field"]).mean()
        self.assertGreater(moved, 0.05, f"moved {moved}")
        self.assertLess(np.abs(f_32 - f_8).mean(), 0.5 * moved, f"moved {moved}")
