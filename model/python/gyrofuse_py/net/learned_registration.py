"""The homography decoder as a learned Lucas–Kanade (``NetConfig.hd_solver_learned``): the
registration step of :mod:`.registration` run on learned features with learned pixel weights,
trained through its Gauss–Newton steps.

Why: the HD's own head reads features at 1/16 of the input, where the gyro field's error of a
few tenths of a pixel is a hundredth of a cell, and it learns nothing the gyro field lacks
(docs/network.md, "Why the HD does not learn"). The registration step reads that error at the
input size, but its weights are hand-set: Cauchy weights, a trust region, a shrinkage by the
frame's signal-to-noise ratio. Here what it aligns and whom it trusts are learned, as in deep
Lucas–Kanade homography estimators, while the solve stays the differentiable Gauss–Newton step:

- **features** ``f_c = smooth(grey / √C + Δ_c(frame))``, ``c < C``, ``Δ`` two 3×3 convolutions
  of the RGB frame at the input size. ``Δ`` starts at zero, where the ``C`` copies of the grey
  give the normal equations of the grey exactly;
- **weights** ``ρ · 2σ(z)``, ``ρ`` the Cauchy weights, ``z`` two 3×3 convolutions of the residual's
  length over its scale, frame a's gradient length over it and frame a's RGB (what a rain
  streak, a snowflake or a mover looks like; ``z`` starts at 0: a factor 1);
- **shrinkage** ``snr / (snr + e^β)``, ``β`` learned from ``ln SNR_HALF``.

An untrained one returns what :class:`~.registration.Registration` returns (tested), so what it
gains over that is what training taught it. Its weights are in the state dict under
``registration.``; a checkpoint without them loads with the untrained ones.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from .registration import SNR_HALF, Registration, smooth

FEATURES = 4
"""Learned feature channels ``C``."""

HIDDEN = 8
"""Channels of the features' and the weights' hidden convolution."""


def _head(cin: int, cout: int) -> nn.Sequential:
    """Two 3×3 convolutions with a leaky ReLU between (the last zeroed by ``start_neutral``)."""
    return nn.Sequential(nn.Conv2d(cin, HIDDEN, 3, padding=1), nn.LeakyReLU(0.1), nn.Conv2d(HIDDEN, cout, 3, padding=1))


class LearnedRegistration(Registration):
    """:class:`~.registration.Registration` with learned features, pixel weights and shrinkage;
    the same ``forward(frame_a, frame_b, gyro, start) -> coefficients``, differentiable."""

    def __init__(self, input_size: tuple[int, int], trust_px: float):
        super().__init__(input_size, trust_px)
        self.delta = _head(3, FEATURES)
        self.confidence = _head(5, 1)
        self.log_snr_half = nn.Parameter(torch.tensor(math.log(SNR_HALF)))
        self.start_neutral()

    def start_neutral(self) -> None:
        """The heads' last convolutions at zero and the shrinkage at ``SNR_HALF``: the weightless
        step's output. Called again after a whole-network initialisation redraws every convolution."""
        for head in (self.delta, self.confidence):
            nn.init.zeros_(head[2].weight)
            nn.init.zeros_(head[2].bias)
        with torch.no_grad():
            self.log_snr_half.fill_(math.log(SNR_HALF))

    def features(self, frame: torch.Tensor) -> torch.Tensor:
        grey = frame.mean(dim=1, keepdim=True) / math.sqrt(FEATURES)
        return smooth(grey + self.delta(frame - 0.5))

    def weighing_context(self, frame_a, ax, ay):
        return torch.sqrt((ax * ax + ay * ay).sum(dim=1, keepdim=True) + 1e-12), frame_a - 0.5

    def weigh(self, rho, magnitude, sigma, context):
        gradient, colour = context
        scale = sigma.detach()
        evidence = torch.cat([magnitude / scale, gradient / scale, colour], dim=1)
        return rho * 2.0 * torch.sigmoid(self.confidence(evidence))

    def snr_half(self):
        return torch.exp(self.log_snr_half)

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        # Weights from before it (or from a network without it) load with its untrained weights.
        for name, value in self.state_dict().items():
            state_dict.setdefault(prefix + name, value.clone())
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)
