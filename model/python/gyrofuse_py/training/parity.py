"""How two runs of a graph whose flow ends in the motion search are compared: the parity rule of
the searched flow, shared by the parity tests (model/python/tests/, scripts/
test-runtime-aarch64.sh; ffi/tests/model_e2e.rs states the same rule in Rust).

Two runtimes that run the same graph differ in the network's flow by about 1e-2 px before the
search (float32 kernels that sum in other orders, carried larger by the registration step of
net/registration.py; more between ARM's and x86's kernels). The motion search
(net/motion_search.py) turns that flow into a choice among displacements, and where two
displacements nearly tie, that choice flips between the runtimes and a pixel moves by up to the
search's reach. That is a property of any search with a decision in it, not a defect of one
runtime, so a largest-difference bound on a searched flow would test the pair, not the runtime.

So the searched flows of two runs agree when their end-point differences are small on average
(:data:`MEAN_PX`) and at the 99th percentile (:data:`P99_PX`: at most 1 % of the pixels further
apart than that); the share of pixels more than :data:`FLIPPED_PX` apart and the largest
difference are reported, not bounded. The bounds lie between what validation pairs at the 95th
and at the 99th percentile reach when the network's flow is perturbed by more than the runtimes'
own differences: between one pair in twenty and one in a hundred would fail them with no
runtime at fault (docs/network.md, "Parity of the searched flow", has the measurements). The
outputs before the search (the homography field, the fusion map, the fitted homography) and
graphs without the search keep tight largest-difference bounds in the tests: they are what
catches a runtime that is off by a little everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MEAN_PX = 5e-2
"""Largest mean end-point difference of two x86-64 runtimes' searched flows, px."""

P99_PX = 0.5
"""Largest 99th percentile of their end-point differences, px."""

ARM_MEAN_PX = 0.1
"""The same for aarch64 against x86-64 (their convolutions differ more before the search), px."""

ARM_P99_PX = 1.0
"""The 99th percentile for aarch64 against x86-64, px."""

FLIPPED_PX = 1.0
"""A pixel whose end-point difference exceeds this many px counts as flipped (reported)."""


@dataclass(frozen=True)
class SearchedGap:
    """End-point differences of two flows: mean, 99th percentile and largest (px), and the share
    of pixels beyond :data:`FLIPPED_PX`."""

    mean: float
    p99: float
    largest: float
    flipped: float
    pixels: int

    def __str__(self) -> str:
        return (f"mean {self.mean:.2e} px, p99 {self.p99:.2e} px, {self.flipped:.2e} of {self.pixels} pixels "
                f"beyond {FLIPPED_PX:g} px, largest {self.largest:.2f} px")


def searched_gap(a: np.ndarray, b: np.ndarray) -> SearchedGap:
    """The end-point differences of two flows ``(H, W, 2)`` (px)."""
    if a.shape != b.shape or a.shape[-1] != 2:
        raise ValueError(f"flows of shapes {a.shape} and {b.shape}: need two equal (H, W, 2)")
    gap = np.linalg.norm(a.astype(np.float64) - b.astype(np.float64), axis=-1).ravel()
    if not np.isfinite(gap).all():
        return SearchedGap(float("inf"), float("inf"), float("inf"), 1.0, gap.size)
    return SearchedGap(float(gap.mean()), float(np.percentile(gap, 99)), float(gap.max()),
                       float((gap > FLIPPED_PX).mean()), gap.size)


def disagreements(gap: SearchedGap, mean_px: float = MEAN_PX, p99_px: float = P99_PX) -> list[str]:
    """What breaks the rule (empty when the flows agree)."""
    out = []
    if not gap.mean <= mean_px:
        out.append(f"mean end-point difference {gap.mean:.3e} px over {mean_px:g}")
    if not gap.p99 <= p99_px:
        out.append(f"99th percentile {gap.p99:.3e} px over {p99_px:g}")
    return out
