"""Tests of the homography decoder's registration step (``gyrofuse_py.net.registration``): its
exportable pieces against NumPy (the 8×8 solve, the median by bisection), and the whole step on
frames made from a known field: it recovers a homography correction around a gyro field that is
off, keeps to its trust region, ignores a moving object, and leaves a textureless pair alone.
The learned step (``gyrofuse_py.net.learned_registration``) starts as the weightless one, loads
either way, and learns to align what the weightless one cannot: frames whose red channel
flickers."""

from __future__ import annotations

import unittest

import numpy as np
import torch

from gyrofuse_py.net import homography, registration
from gyrofuse_py.net.config import preset
from gyrofuse_py.net.layers import warp
from gyrofuse_py.net.learned_registration import LearnedRegistration
from gyrofuse_py.net.model import GyroFlowPlus

from .helpers import texture

SIZE = (160, 192)
"""Height, width of the test frames (multiples of 32, for the mobile size's 5 levels)."""

CORRECTION = torch.tensor([[0.0016, -0.0011, 0.0009, -0.0007, 0.0012, -0.0010, 0.0004, -0.0003]], dtype=torch.float64)
"""Polynomial coefficients (units of s = 96 px) of the true correction over the gyro field: a
translation of (0.15, −0.11) px, a rotation-like shear and a little perspective; 0.23 px RMS."""


def rms_px(field: torch.Tensor) -> float:
    """RMS length over the pixels of a (1, 2, H, W) field, px."""
    return float(field.pow(2).sum(dim=1).mean().sqrt())


def frames_for(correction: torch.Tensor, gyro_shift=(1.3, -0.6), mover: bool = False, seed: int = 4):
    """Frame b (a smooth random texture), frame a = b seen through ``gyro + correction``
    (``a(p) = b(p + flow(p))``, so the correction is what aligns them), and the gyro field, a
    uniform ``gyro_shift``; float32 tensors. ``mover``: a quarter of frame a is a patch of b
    moved by 6 px instead."""
    h, w = SIZE
    scale = homography.basis_scale(SIZE)
    b = torch.from_numpy(np.stack([texture(h, w, seed + k) for k in range(3)]).astype(np.float64) / 255.0)[None]
    gyro = torch.zeros(1, 2, h, w, dtype=torch.float64)
    gyro[:, 0], gyro[:, 1] = gyro_shift
    true = gyro + homography.coefficient_field(correction, h, w, scale)
    if mover:
        true[:, 0, h // 4 : 3 * h // 4, w // 4 : 3 * w // 4] += 6.0
    a = warp(b, true)
    return a.float(), b.float(), gyro.float(), (true - gyro).float()


class Exportable(unittest.TestCase):
    def test_the_unrolled_solve_matches_numpy(self):
        g = np.random.default_rng(2)
        m = g.normal(size=(3, 8, 8))
        a = m @ m.transpose(0, 2, 1) + 0.1 * np.eye(8)
        b = g.normal(size=(3, 8))
        x = registration.solve_spd(torch.from_numpy(a), torch.from_numpy(b)).numpy()
        np.testing.assert_allclose(x, np.linalg.solve(a, b[..., None])[..., 0], rtol=1e-9, atol=1e-9)

    def test_the_median_by_bisection_matches_numpy(self):
        g = np.random.default_rng(3)
        values = np.abs(g.standard_cauchy(size=(2, 1, 40, 50)))  # heavy tails, as residuals with movers
        mask = (g.random(size=values.shape) > 0.3).astype(np.float64)
        got = registration.masked_median(torch.from_numpy(values), torch.from_numpy(mask)).numpy().ravel()
        for i in range(2):
            want = np.median(values[i][mask[i] > 0])
            # Bisection on [0, max]: within max / 2^steps of the true median.
            self.assertLess(abs(got[i] - want), values[i].max() / 2**registration.MEDIAN_STEPS + 1e-12)


class Registration(unittest.TestCase):
    def solve(self, a, b, gyro, trust_px=5.0):
        step = registration.Registration(SIZE, trust_px)
        with torch.no_grad():
            coeffs = step(a, b, gyro, torch.zeros(1, 8))
        return homography.coefficient_field(coeffs, *SIZE, homography.basis_scale(SIZE))

    def test_it_recovers_a_known_correction_around_the_gyro_field(self):
        a, b, gyro, correction = frames_for(CORRECTION)
        found = self.solve(a, b, gyro)
        before, after = rms_px(correction), rms_px(found - correction)
        self.assertGreater(before, 0.15)
        self.assertLess(after, 0.1 * before, f"{before:.3f} px off before, {after:.4f} px after")

    def test_a_moving_object_does_not_pull_it_away(self):
        a, b, gyro, correction = frames_for(CORRECTION, mover=True)
        found = self.solve(a, b, gyro)
        h, w = SIZE
        static = torch.ones(h, w, dtype=torch.bool)
        static[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4] = False
        # The true correction is the camera's: compare it away from the mover and inside it.
        err = (found - frames_for(CORRECTION)[3]).pow(2).sum(dim=1).sqrt()[0]
        self.assertLess(float(err.mean()), 0.05, "the 6 px mover on a quarter of the frame moved the solve")

    def test_the_trust_region_bounds_the_correction(self):
        a, b, gyro, correction = frames_for(CORRECTION)
        found = self.solve(a, b, gyro, trust_px=0.05)
        self.assertGreater(rms_px(correction), 0.15)
        self.assertLess(rms_px(found), 0.05 + 1e-4)
        self.assertGreater(rms_px(found), 0.04, "bounded, not switched off")

    def test_noise_as_strong_as_the_texture_keeps_the_gyro_field(self):
        a, b, gyro, correction = frames_for(CORRECTION)
        g = torch.Generator().manual_seed(8)
        # White noise of 0.25 of full scale per channel in each frame, as a dark frame's shot
        # noise: after the grey and the smoothing it is as strong as the texture's gradient
        # (snr 0.9; 0.12 gives 3.1).
        noisy_a = a + 0.25 * torch.randn(a.shape, generator=g)
        noisy_b = b + 0.25 * torch.randn(b.shape, generator=g)
        clean = self.solve(a, b, gyro)
        noisy = self.solve(noisy_a, noisy_b, gyro)
        self.assertGreater(rms_px(clean), 0.8 * rms_px(correction))
        self.assertLess(rms_px(noisy), 0.5 * rms_px(correction))

    def test_a_training_crop_is_registered_as_the_same_frame(self):
        # Frames of another size than the module's (a training crop) get their own bases.
        a, b, gyro, correction = frames_for(CORRECTION)
        step = registration.Registration((2 * SIZE[0], 2 * SIZE[1]), 5.0)
        with torch.no_grad():
            coeffs = step(a, b, gyro, torch.zeros(1, 8))
        found = homography.coefficient_field(coeffs, *SIZE, step.scale)
        self.assertEqual(step.scale, 2 * homography.basis_scale(SIZE))
        self.assertLess(rms_px(found - correction), 0.1 * rms_px(correction))

    def test_a_textureless_pair_gets_no_correction(self):
        h, w = SIZE
        flat = torch.full((1, 3, h, w), 0.4)
        gyro = torch.full((1, 2, h, w), 0.7)
        found = self.solve(flat, flat, gyro)
        self.assertTrue(bool(torch.isfinite(found).all()))
        self.assertLess(float(found.abs().max()), 1e-4)

    def test_the_network_uses_it_and_loads_weights_without_it(self):
        # Zero-start last layers, so that the untrained network's flow is its input field.
        cfg = preset("mobile", SIZE, ["head_gain=0"])
        self.assertTrue(cfg.hd_solver)
        net = GyroFlowPlus(cfg)
        off = GyroFlowPlus(preset("mobile", SIZE, ["head_gain=0", "hd_solver=false"]))
        # No weights and no state: one state dict serves both.
        off.load_state_dict(net.state_dict())
        a, b, gyro, correction = frames_for(CORRECTION)
        with torch.no_grad():
            with_step, without = net(a, b, gyro), off(a, b, gyro)
        self.assertLess(float((without.flow - gyro).abs().max()), 1e-5)
        # An untrained network returns its homography field, the gyro field plus the correction
        # (up to the bilinear upsampling of that field from the 1/4 level: 0.004 px here).
        self.assertLess(rms_px(with_step.flow - with_step.homography_field), 0.02 * rms_px(correction))
        self.assertLess(rms_px(with_step.homography_field - gyro - correction), 0.1 * rms_px(correction))


def flickering_pair(seed: int, size=(96, 128)):
    """Frames a and b related by a random correction over a zero gyro field (about 0.3 px RMS),
    except that frame b's red channel is another texture: a light flickering in one colour. The
    grey that the weightless step aligns then carries a third of an unrelated image."""
    h, w = size
    g = np.random.default_rng(seed)
    b = torch.from_numpy(np.stack([texture(h, w, 7 * seed + k) for k in range(3)]).astype(np.float64) / 255.0)[None]
    correction = torch.from_numpy(g.normal(size=(1, 8)) * np.array([4e-3, 4e-3, 2e-3, 2e-3, 2e-3, 2e-3, 1e-3, 1e-3]))
    field = homography.coefficient_field(correction, h, w, homography.basis_scale(size))
    a = warp(b, field)
    b = b.clone()
    b[:, 0] = torch.from_numpy(texture(h, w, 7 * seed + 5).astype(np.float64) / 255.0)
    return a.float(), b.float(), torch.zeros(1, 2, h, w), field.float()


class LearnedStep(unittest.TestCase):
    def test_untrained_it_is_the_weightless_step_in_and_out_of_the_network(self):
        a, b, gyro, _ = frames_for(CORRECTION)
        start = torch.zeros(1, 8)
        with torch.no_grad():
            want = registration.Registration(SIZE, 5.0)(a, b, gyro, start)
            alone = LearnedRegistration(SIZE, 5.0)(a, b, gyro, start)
            # A whole network's initialisation redraws every convolution, the step's too.
            net = GyroFlowPlus(preset("mobile", SIZE, ["hd_solver_trust_px=5", "hd_solver_learned=true"]))
            inside = net.registration(a, b, gyro, start)
        scale = homography.basis_scale(SIZE)
        for got in (alone, inside):
            self.assertLess(rms_px(homography.coefficient_field(got - want, *SIZE, scale)), 1e-4)
        self.assertGreater(rms_px(homography.coefficient_field(want, *SIZE, scale)), 0.15)

    def test_weights_without_it_load_with_it_and_its_own_are_left_out_without_it(self):
        plain = GyroFlowPlus(preset("mobile", SIZE))
        learned = GyroFlowPlus(preset("mobile", SIZE, ["hd_solver_learned=true"]))
        learned.load_state_dict(plain.state_dict())
        self.assertTrue(all(float(p.abs().sum()) == 0.0 for p in learned.registration.confidence[2].parameters()))
        with torch.no_grad():
            learned.registration.delta[2].weight.fill_(0.01)
        plain.load_state_dict(learned.state_dict())
        self.assertFalse(any(k.startswith("registration.") for k in plain.state_dict()))
        with self.assertRaises(ValueError):
            preset("mobile", SIZE, ["hd_solver=false", "hd_solver_learned=true"])

    def test_it_learns_to_align_frames_whose_red_channel_flickers(self):
        size = (96, 128)
        scale = homography.basis_scale(size)

        def error(step, pairs):
            fields = [homography.coefficient_field(step(a, b, g, torch.zeros(1, 8)), *size, scale) for a, b, g, _ in pairs]
            return torch.stack([(f - p[3]).pow(2).sum(dim=1).mean().sqrt() for f, p in zip(fields, pairs)]).mean()

        held_out = [flickering_pair(1000 + k) for k in range(6)]
        training = [flickering_pair(k) for k in range(16)]
        truth = float(torch.stack([p[3].pow(2).sum(dim=1).mean().sqrt() for p in held_out]).mean())
        torch.manual_seed(0)
        step = LearnedRegistration(size, 5.0)
        with torch.no_grad():
            before = float(error(step, held_out))
        optimiser = torch.optim.Adam(step.parameters(), lr=3e-3)
        for i in range(60):
            loss = error(step, [training[i % len(training)]])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        with torch.no_grad():
            after = float(error(step, held_out))
        # The weightless step recovers little of the correction; the learned one most of it.
        self.assertGreater(before, 0.6 * truth, f"weightless {before:.3f} px off of {truth:.3f}")
        self.assertLess(after, 0.25 * before, f"{before:.3f} px off untrained, {after:.3f} px after 60 steps")


if __name__ == "__main__":
    unittest.main()
