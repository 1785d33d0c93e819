"""The mobile network's learned layers learn: supervised CPU steps on the tasks of
:mod:`gyrofuse_py.diagnostics.tasks` move its error, measured on pairs the training never sees
against where it started. The registration step and the motion search (no weights) are off:
this is about what the weights learn.

Each bound sits between what the preset reaches and what a brake found by ``python -m
gyrofuse_py brakes`` leaves (docs/network.md, "What keeps the learned layers from learning"), so
that each test fails if its brake comes back:

- :class:`ConstantShift`: one estimator shared by every level stays at the identity's error
  (0.68–1.00), as does the whole network at Adam's 10⁻³ on some seeds;
- :class:`Mover`: trained on movers alone the network learns nothing (1.00 of the gyro field's
  error on the mover); the pairs whose whole frame is off the gyro field teach it matching, and
  from zero-start last layers it learns neither (1.01);
- :class:`Fusion`: a fusion map pinned at its floor;
- :class:`FreeFusionMap`: a map free to close shuts on every pixel and starves the flow, unless
  the fusion's own flow is supervised too;
- :class:`HomographyDecoderAlone`: the HD trained by itself on a constant offset, given the
  decoder's residual (``hd_flow_input``), must learn it; without that input it has no evidence
  and must not (the probe leaks nothing else). Inside the whole network it still learns little
  (docs/network.md, "The homography decoder does not learn"), which no test holds yet.

The stages' ``learning`` runs these two processes at a time, one thread each.
"""

from __future__ import annotations

import unittest

import torch

from gyrofuse_py.diagnostics.brakes import train_rung
from gyrofuse_py.diagnostics.hd_alone import train_hd_alone

LEARNED_LAYERS = ["hd_solver=false", "motion_search=false"]
"""The preset without its weightless stages."""

CROP = (96, 128)


def train(task: str, steps: int, overrides: list[str] | None = None) -> dict:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return train_rung(LEARNED_LAYERS + (overrides or []), task, steps, CROP)
    finally:
        torch.set_num_threads(threads)


class ConstantShift(unittest.TestCase):
    BOUND = 0.5
    """EPE over the identity's after 300 steps (the preset: 0.23–0.27 on three seeds)."""

    def test_it_learns_a_constant_shift(self):
        scores = train("shift", 300)
        self.assertGreater(scores["before"]["epe_over_identity"], 0.95, scores)
        self.assertLess(scores["after"]["epe_over_identity"], self.BOUND, scores)


class Mover(unittest.TestCase):
    MOVER_BOUND = 0.8
    """EPE on the mover over the gyro field's there, and on the offset pairs, after 600 steps of
    batches half offset, half mover (the preset: 0.48 and 0.35; from zero-start last layers 1.01
    and 0.85)."""

    STATIC_BOUND_PX = 0.3
    """EPE on the static background, where the gyro field is exact, px at 128×96 (the preset:
    0.16; the mover's own motion is 1.5–5.7 px). The preset starts about 1 px off it (its last
    layers at a tenth of He's)."""

    def test_only_the_mover_moves_off_a_correct_gyro_field(self):
        scores = train("offset+mover", 600)
        before, after = scores["before"], scores["after"]
        self.assertGreater(before["mover.mover_over_gyro"], 0.9, scores)
        self.assertGreater(before["offset.epe_over_gyro"], 0.9, scores)
        self.assertLess(after["mover.mover_over_gyro"], self.MOVER_BOUND, scores)
        self.assertLess(after["offset.epe_over_gyro"], self.MOVER_BOUND, scores)
        self.assertLess(after["mover.static_epe_px"], self.STATIC_BOUND_PX, scores)


class Fusion(unittest.TestCase):
    """With the finest level's floor at 0 (the presets keep the paper's 0.75, which pins the map
    there: docs/network.md), the fusion map starts at 0.5 on every pair and must learn to close on
    the noise pairs, where the gyro field is right, and stay open on the textured ones, where it
    is 2 px off (300 steps: 0.00 and 0.31). Not yet asked: the map past its middle on the textured
    pairs, and their flow better than the gyro field (0.27–0.34 and 0.73–1.02 in 600 steps)."""

    NOISE_MAP_BOUND = 0.1
    OPEN_BY = 0.15
    NOISE_EPE_BOUND_PX = 0.05
    """The noise pairs' flow off the gyro field, px (the preset starts 0.70 off; 0.0007 after)."""

    def test_the_fusion_map_closes_on_noise_and_stays_open_on_texture(self):
        scores = train("fusion", 300, ["fused_floor=0,0,0,0"])
        before, after = scores["before"], scores["after"]
        self.assertAlmostEqual(before["map_noise"], 0.5, delta=0.01, msg=scores)
        self.assertAlmostEqual(before["map_textured"], 0.5, delta=0.01, msg=scores)
        self.assertLess(after["map_noise"], self.NOISE_MAP_BOUND, scores)
        self.assertGreater(after["map_textured"], after["map_noise"] + self.OPEN_BY, scores)
        self.assertLess(after["noise_epe_px"], self.NOISE_EPE_BOUND_PX, scores)


class FreeFusionMap(unittest.TestCase):
    """With every fusion floor at 0 the map is free to close, and on offset and mover pairs it
    does: a fresh estimator is worse than the gyro field, the map shuts, and the blend then
    passes the flow no gradient (600 steps: 1.000 of the gyro field's error on both tasks, the
    map 0.000). Supervising the fusion's own flow before the blend (``Outputs.proposal``, loss
    ``proposal``) keeps the flow learning (0.35 and 0.47)."""

    BOUND = 0.8

    def test_a_map_that_may_close_does_not_starve_the_flow(self):
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            scores = train_rung(LEARNED_LAYERS + ["fused_floor=0,0,0,0"], "offset+mover", 600, CROP, loss="proposal")
        finally:
            torch.set_num_threads(threads)
        before, after = scores["before"], scores["after"]
        # The map starts at its middle, so the heads' start moves the flow a little (0.89).
        self.assertGreater(before["offset.epe_over_gyro"], 0.85, scores)
        self.assertGreater(before["mover.mover_over_gyro"], 0.9, scores)
        self.assertLess(after["offset.epe_over_gyro"], self.BOUND, scores)
        self.assertLess(after["mover.mover_over_gyro"], self.BOUND, scores)


class HomographyDecoderAlone(unittest.TestCase):
    BOUND = 0.4
    """The HD field's EPE over the offset after 300 steps with the residual input (0.12–0.16 on
    three seeds)."""

    def alone(self, overrides: list[str]) -> dict:
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            return train_hd_alone(overrides, 300)
        finally:
            torch.set_num_threads(threads)

    def test_it_learns_an_offset_from_the_decoders_residual(self):
        scores = self.alone(["hd_flow_input=true"])
        self.assertGreater(scores["before"], 0.95, scores)
        self.assertLess(scores["after"], self.BOUND, scores)

    def test_without_the_residual_it_has_nothing_to_learn_from(self):
        scores = self.alone([])
        self.assertGreater(scores["after"], 0.9, scores)


if __name__ == "__main__":
    unittest.main()
