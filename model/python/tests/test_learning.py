"""The mobile network's learned layers learn: supervised CPU steps on a task of
:mod:`gyrofuse_py.diagnostics.tasks` move its error, measured on pairs the training never sees
against where it started. The registration step and the motion search (no weights) are off:
this is about what the weights learn.

The bound sits between what the preset reaches and what a brake found by ``python -m
gyrofuse_py brakes`` leaves (docs/network.md, "What keeps the learned layers from learning"):
one estimator shared by every level of the plain decoder stays at the identity's error there.
"""

from __future__ import annotations

import unittest

import torch

from gyrofuse_py.diagnostics.brakes import train_rung

LEARNED_LAYERS = ["hd_solver=false", "motion_search=false"]
"""The preset without its weightless stages."""

SHIFT_BOUND = 0.8
"""EPE over the identity's after :data:`STEPS` steps on the constant shift."""

STEPS = 300


class Learning(unittest.TestCase):
    def test_it_learns_a_constant_shift(self):
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            scores = train_rung(LEARNED_LAYERS, "shift", STEPS, (96, 128))
        finally:
            torch.set_num_threads(threads)
        self.assertGreater(scores["before"]["epe_over_identity"], 0.95, scores)
        self.assertLess(scores["after"]["epe_over_identity"], SHIFT_BOUND, scores)


if __name__ == "__main__":
    unittest.main()
