"""Tests of the motion search (``gyrofuse_py.net.motion_search``) on frames made from a known
flow at the mobile input size: a textured moving square gets its motion and the background
keeps the given flow; the uniform part of a square, whose motion shows only at its edges and
in a faint band, is filled from them; falling specks (snow), sensor noise and a slightly
misaligned fine colourful texture are not taken for motion; the colour aggregation is its
definition written out; the network runs it, and it has no weights."""

from __future__ import annotations

import unittest

import numpy as np
import torch

from gyrofuse_py.net import motion_search
from gyrofuse_py.net.config import preset
from gyrofuse_py.net.layers import warp
from gyrofuse_py.net.model import GyroFlowPlus

from .helpers import texture

SIZE = (288, 384)
"""Height, width: the mobile input size (the search runs at half of it)."""

CAMERA = (1.3, -0.6)
"""The camera's flow (px), uniform; the flow the search is given is exactly this."""

SQUARE = (slice(100, 180), slice(140, 250))
"""Rows and columns of the moving square in frame a."""

MOTION = (6.0, -4.0)
"""The square's own motion over the camera's (px)."""


LEVEL_PX = 2 ** motion_search.search_level(SIZE)
"""Input pixels per search-level pixel."""

REACH_PX = LEVEL_PX * (
    motion_search.EVIDENCE_POOL * motion_search.AGGREGATION_RADIUS * motion_search.AGGREGATION_PASSES
    + motion_search.FILL_RADIUS
)
"""How far (input px, along an axis) a mover's evidence reaches through the colour-weighted
aggregation's passes and one filling pass: 80 px at the mobile size."""


def background(seed: int = 3, contrast: float = 0.6) -> torch.Tensor:
    """(1, 3, H, W) in [0, 1]: a smooth random colour texture."""
    h, w = SIZE
    rgb = np.stack([texture(h, w, seed + k, sigma=2.0) for k in range(3)]).astype(np.float64) / 255.0
    return torch.from_numpy(0.5 + contrast * (rgb - 0.5))[None]


def uniform_flow(dx: float, dy: float) -> torch.Tensor:
    flow = torch.zeros(1, 2, *SIZE, dtype=torch.float64)
    flow[:, 0], flow[:, 1] = dx, dy
    return flow


def mean_error(flow: torch.Tensor, truth: torch.Tensor, mask: torch.Tensor) -> float:
    """Mean end-point error (px) over the pixels where ``mask`` is true."""
    err = (flow.double() - truth.double()).pow(2).sum(dim=1).sqrt()[0]
    return float(err[mask].mean())


def square_mask(shrink: int = 0) -> torch.Tensor:
    m = torch.zeros(SIZE, dtype=torch.bool)
    rows, cols = SQUARE
    m[rows.start + shrink : rows.stop - shrink, cols.start + shrink : cols.stop - shrink] = True
    return m


def far_from_square(margin: int = 32, square=SQUARE, border: int = 32) -> torch.Tensor:
    """Pixels more than ``margin`` px from the square and ``border`` px from the frame's edge."""
    m = torch.ones(SIZE, dtype=torch.bool)
    rows, cols = square
    m[max(rows.start - margin, 0) : rows.stop + margin, max(cols.start - margin, 0) : cols.stop + margin] = False
    m[:border], m[-border:], m[:, :border], m[:, -border:] = False, False, False, False
    return m


def search(a: torch.Tensor, b: torch.Tensor, flow: torch.Tensor) -> torch.Tensor:
    with torch.no_grad():
        out, _ = motion_search.MotionSearch(SIZE)(a.float(), b.float(), flow.float())
    return out


class MovingObjects(unittest.TestCase):
    def test_a_textured_square_gets_its_motion_and_the_background_keeps_its_flow(self):
        b = background()
        camera = uniform_flow(*CAMERA)
        truth = camera.clone()
        rows, cols = SQUARE
        truth[:, 0, rows, cols] += MOTION[0]
        truth[:, 1, rows, cols] += MOTION[1]
        a = warp(b, truth)  # a(p) = b(p + truth(p))
        out = search(a, b, camera)
        inside = mean_error(out, truth, square_mask(shrink=12))
        given = mean_error(camera, truth, square_mask(shrink=12))
        static = mean_error(out, truth, far_from_square())
        print(f"textured square: {given:.2f} px given, {inside:.3f} px searched; background {static:.4f} px")
        self.assertLess(inside, 0.1 * given)
        self.assertLess(static, 0.02)

    def test_the_uniform_part_of_a_square_is_filled_from_its_textured_part(self):
        # The square: a uniform colour but for a faint textured band on its left (mean that
        # colour): only the band and the edges show the motion; the rest has no evidence.
        camera_px, motion_px = (1, -1), (6, -4)
        base = background(seed=7)
        rows, cols = SQUARE
        h, w = rows.stop - rows.start, cols.stop - cols.start
        colour = torch.tensor([0.85, 0.35, 0.3], dtype=torch.float64).view(1, 3, 1, 1)
        patch = colour.expand(1, 3, h, w).clone()
        band = slice(0, 24)
        faint = torch.from_numpy(texture(h, 24, 21, sigma=1.5).astype(np.float64) / 255.0 - 0.5)
        patch[:, :, :, band] += 0.1 * faint
        a = warp(base, uniform_flow(*camera_px))
        a[:, :, rows, cols] = patch
        dx, dy = camera_px[0] + motion_px[0], camera_px[1] + motion_px[1]
        b = base.clone()
        b[:, :, rows.start + dy : rows.stop + dy, cols.start + dx : cols.stop + dx] = patch
        truth = uniform_flow(*camera_px)
        truth[:, 0, rows, cols], truth[:, 1, rows, cols] = float(dx), float(dy)
        uniform = square_mask(shrink=12)
        uniform[:, : cols.start + 40] = False  # away from the band
        out = search(a, b, uniform_flow(*camera_px))
        inside = mean_error(out, truth, uniform)
        given = mean_error(uniform_flow(*camera_px), truth, uniform)
        static = mean_error(out, truth, far_from_square())
        print(f"uniform part: {given:.2f} px given, {inside:.3f} px searched; background {static:.4f} px")
        self.assertLess(inside, 0.5 * given)
        self.assertLess(static, 0.02)


    def test_a_flat_background_does_not_take_the_motion_of_an_object_of_its_colour(self):
        # Fog: a flat veil and, in it, a small faint textured square of nearly the veil's colour
        # moving (so that the colour weights do not stop anything, and the uniform veil takes
        # the colour-weighted evidence in full). The veil shows no motion of its own: beyond the
        # reach of the evidence's aggregation around the square and of the filling (REACH_PX),
        # it must keep the given flow; within it, it takes the square's (the fattening
        # documented in docs/network.md).
        veil = torch.full((1, 3, *SIZE), 0.87, dtype=torch.float64)
        rows, cols = slice(120, 160), slice(170, 220)
        faint = background(seed=17, contrast=0.15)[:, :, rows, cols] - 0.5 + 0.84
        camera = uniform_flow(0.0, 0.0)
        a = veil.clone()
        a[:, :, rows, cols] = faint
        dx, dy = 6, -4
        b = veil.clone()
        b[:, :, rows.start + dy : rows.stop + dy, cols.start + dx : cols.stop + dx] = faint
        out = search(a, b, camera)
        truth = camera.clone()
        truth[:, 0, rows, cols], truth[:, 1, rows, cols] = float(dx), float(dy)
        inner = torch.zeros(SIZE, dtype=torch.bool)
        inner[rows.start + 8 : rows.stop - 8, cols.start + 8 : cols.stop - 8] = True
        inside = mean_error(out, truth, inner)
        static = mean_error(out, truth, far_from_square(margin=REACH_PX, square=(rows, cols), border=16))
        print(f"veil: square {inside:.3f} px, veil beyond {REACH_PX} px {static:.4f} px")
        self.assertLess(inside, 1.0)
        self.assertLess(static, 0.2)


class ColourAggregation(unittest.TestCase):
    def test_it_is_the_colour_weighted_mean_along_rows_then_columns(self):
        # The definition written out pixel by pixel (numpy, float64), against the banded
        # matrix products of colour_aggregate: each pass averages x over ±radius along the row
        # and then along the column, the border replicated, weighted by the colour distance.
        rng = np.random.default_rng(5)
        x = rng.standard_normal((1, 4, 9, 11))
        colour = rng.uniform(0.0, 1.0, (1, 3, 9, 11))
        radius, passes, scale = 2, 2, 0.3
        h, w = x.shape[-2:]

        mass = {True: np.zeros((h, w)), False: np.zeros((h, w))}

        def one_axis(values, along_rows):
            out = np.zeros_like(values)
            for y in range(h):
                for c in range(w):
                    total, weight = 0.0, 0.0
                    for o in range(-radius, radius + 1):
                        qy, qx = (y, min(max(c + o, 0), w - 1)) if along_rows else (min(max(y + o, 0), h - 1), c)
                        wq = np.exp(-((colour[0, :, qy, qx] - colour[0, :, y, c]) ** 2).sum() / (2 * scale**2))
                        total = total + wq * values[0, :, qy, qx]
                        weight += wq
                    out[0, :, y, c] = total / weight
                    mass[along_rows][y, c] = weight
            return out

        expected = x
        for _ in range(passes):
            expected = one_axis(one_axis(expected, True), False)
        got, support = motion_search.colour_aggregate(
            torch.from_numpy(x), torch.from_numpy(colour), radius, passes, scale
        )
        np.testing.assert_allclose(got.numpy(), expected, rtol=0, atol=1e-12)
        # The support: the summed row weights times the summed column weights.
        np.testing.assert_allclose(support.numpy()[0, 0], mass[True] * mass[False], rtol=1e-12, atol=0)
        # Colour weights matter: a plain box mean would differ.
        self.assertGreater(np.abs(expected - one_axis_box(x, radius, passes)).max(), 1e-2)


def one_axis_box(x: np.ndarray, radius: int, passes: int) -> np.ndarray:
    """The same passes with equal weights (replicated border), for the test above."""
    out = torch.from_numpy(x)
    for _ in range(passes):
        for along_rows in (True, False):
            out = torch.stack(motion_search.line_shifts(out, radius, along_rows)).mean(dim=0)
    return out.numpy()


class NotMotion(unittest.TestCase):
    def test_falling_specks_are_not_taken_for_motion(self):
        # Snow: 1-px bright specks falling 6 px between the frames over a static scene of little
        # texture (a sky), where they are most of what there is to match.
        b = background(seed=11, contrast=0.05)
        camera = uniform_flow(*CAMERA)
        a = warp(b, camera)
        rng = np.random.default_rng(5)
        h, w = SIZE
        ys, xs = rng.integers(8, h - 16, 1500), rng.integers(8, w - 8, 1500)
        a[:, :, ys, xs] = 1.0
        b[:, :, ys + 6, xs] = 1.0
        out = search(a, b, camera)
        moved = (out.double() - camera).pow(2).sum(dim=1).sqrt()[0]
        print(f"specks: mean change {float(moved.mean()):.4f} px, largest {float(moved.max()):.3f} px")
        self.assertLess(float(moved.mean()), 0.02)

    def test_sensor_noise_alone_is_not_taken_for_motion(self):
        # Dark: the noise independent per frame, its deviation 0.03 (of 1) against a texture's
        # 0.02 (contrast 0.1).
        b0 = background(seed=13, contrast=0.1)
        camera = uniform_flow(*CAMERA)
        rng = torch.Generator().manual_seed(1)
        a = warp(b0, camera) + 0.03 * torch.randn(b0.shape, generator=rng, dtype=torch.float64)
        b = b0 + 0.03 * torch.randn(b0.shape, generator=rng, dtype=torch.float64)
        out = search(a, b, camera)
        moved = (out.double() - camera).pow(2).sum(dim=1).sqrt()[0]
        print(f"noise: mean change {float(moved.mean()):.4f} px, largest {float(moved.max()):.3f} px")
        self.assertLess(float(moved.mean()), 0.02)

    def test_a_slightly_misaligned_fine_colourful_texture_is_not_taken_for_motion(self):
        # Patterned fabric or foliage: a texture fine in each colour channel independently (so
        # that hardly a cell has a neighbour of its colour), and a residual misalignment of
        # (0.2, -0.15) px that the given flow misses (parallax, a gyro bias). No displacement of
        # a whole pixel or more explains the frames better than the given flow.
        h, w = SIZE
        b = torch.from_numpy(np.stack([texture(h, w, 40 + k) for k in range(3)]).astype(np.float64) / 255.0)[None]
        camera = uniform_flow(*CAMERA)
        a = warp(b, camera + uniform_flow(0.2, -0.15))
        out = search(a, b, camera)
        moved = (out.double() - camera).pow(2).sum(dim=1).sqrt()[0]
        print(f"fine colourful texture: share moved > 0.5 px {float((moved > 0.5).double().mean()):.2e}, largest {float(moved.max()):.3f} px")
        self.assertLess(float(moved.max()), 0.5)


class InTheNetwork(unittest.TestCase):
    def test_the_network_runs_it_and_it_has_no_weights(self):
        torch.manual_seed(0)
        # Zero-start last layers: the untrained network's flow is the (zero) gyro field.
        on = GyroFlowPlus(preset("mobile", overrides=["head_gain=0"]))
        off = GyroFlowPlus(preset("mobile", overrides=["head_gain=0", "motion_search=false"]))
        self.assertIsNotNone(on.motion_search)
        self.assertIsNone(off.motion_search)
        self.assertEqual(set(on.state_dict()), set(off.state_dict()))
        off.load_state_dict(on.state_dict())
        b = background().float()
        truth = uniform_flow(0.0, 0.0)
        rows, cols = SQUARE
        truth[:, 0, rows, cols], truth[:, 1, rows, cols] = MOTION
        a = warp(b.double(), truth).float()
        with torch.no_grad():
            out_on = on(a, b, torch.zeros(1, 2, *SIZE))
            flow_off = off(a, b, torch.zeros(1, 2, *SIZE)).flow
        inside = square_mask(shrink=12)
        self.assertLess(mean_error(out_on.flow, truth, inside), 0.5 * mean_error(flow_off, truth, inside))
        # The network's own flow is the one before the search: the same network's without it.
        self.assertTrue(torch.equal(out_on.network_flow, flow_off))
        self.assertFalse(torch.equal(out_on.network_flow, out_on.flow))


if __name__ == "__main__":
    unittest.main()
