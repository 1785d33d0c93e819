"""Tests of the ``evidence`` diagnosis (gyrofuse_py/diagnostics/evidence.py): its least-squares
fit of a level's residual on the homography decoder's bases, against fields made by the
decoder's own evaluation of those bases (gyrofuse_py/net/homography.py)."""

from __future__ import annotations

import unittest

import torch

from gyrofuse_py.diagnostics.evidence import basis_matrix, fitted
from gyrofuse_py.net import homography

INPUT = (96, 128)
LEVEL = (24, 32)


class Fit(unittest.TestCase):
    def field(self, coeffs) -> torch.Tensor:
        scale = homography.basis_scale(INPUT) * LEVEL[0] / INPUT[0]
        return homography.coefficient_field(torch.tensor([coeffs], dtype=torch.float32), *LEVEL, scale)[0]

    def test_a_field_of_the_bases_is_fitted_exactly_from_a_part_of_the_frame(self):
        residual = self.field([0.02, -0.01, 0.003, -0.002, 0.001, 0.004, 0.0005, -0.0007])
        where = torch.zeros(LEVEL, dtype=torch.bool)
        where[3:15, 5:20] = True
        fit = fitted(residual, where, basis_matrix(LEVEL, INPUT), 8)[0]
        self.assertLess(float((fit - residual).abs().max()), 1e-5)

    def test_a_translation_fit_is_the_mean_over_the_mask_and_ignores_the_rest(self):
        residual = torch.zeros(2, *LEVEL)
        residual[0] = 1.5
        residual[1, :, :16] = -1.0
        residual[1, :, 16:] = 3.0
        where = torch.zeros(LEVEL, dtype=torch.bool)
        where[:, :24] = True
        residual[:, :, 24:] += 50.0  # outside the mask
        fit = fitted(residual, where, basis_matrix(LEVEL, INPUT), 2)[0]
        self.assertTrue(torch.allclose(fit[0], torch.full(LEVEL, 1.5), atol=1e-5))
        self.assertTrue(torch.allclose(fit[1], torch.full(LEVEL, (16 * -1.0 + 8 * 3.0) / 24), atol=1e-5))


if __name__ == "__main__":
    unittest.main()
