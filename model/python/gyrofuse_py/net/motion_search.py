"""The motion search (``NetConfig.motion_search``): the flow of the independently moving
objects, found by matching the frames around the network's flow, and taken only where the
frames prove it.

The gyro field (and the camera motion the registration step of :mod:`.registration` adds to it)
is right wherever the scene is static; what it misses are the independently moving objects,
most of its error on the benchmark, and the learned decoder has not learned to find them
(docs/network.md, "Where the gyro field's error is"). So this step finds them with no weights,
after the network, as a Bayesian choice per pixel between "the network's flow is right here"
and "this pixel moved by ``d`` more":

1. both frames to a high-passed grey without specks or veil (:func:`prepare`); frame b warped
   by the network's flow onto frame a, both halved to the search level (:func:`search_level`);
2. for every displacement ``d`` within :data:`SEARCH_RADIUS`, the squared residual, truncated
   (an occlusion or a snowflake weighs little), pooled by :data:`EVIDENCE_POOL`, aggregated by
   :func:`aggregate` and scaled into evidence ``E_d`` in units of the noise of the network's own
   residual;
3. the posterior ``p_d ∝ exp(−E_d + prior_d)``, the network's flow ahead by :data:`PRIOR`; the
   displacement is its mean;
4. the uniform insides of moving objects, whose motion shows only at their edges, take the
   motion of the confident pixels of their colour around them (:meth:`MotionSearch.fill`);
5. the flow plus that displacement, at the input size.

The aggregation blends a colour-weighted mean, which stops at the edges of what a pixel belongs
to (windowed matching's "fattening" otherwise gives a flat background a mover's motion), with a
box mean, which keeps a cell of fine colourful texture from counting its own few residuals as a
whole window's evidence (docs/network.md, "The blended aggregation").

What it cannot do: a uniform region next to a mover of a similar colour still takes the mover's
motion within the reach of the aggregation and of the filling; Dark's sensor noise raises the
evidence a mover needs; and where two displacements nearly tie, a change of the network's flow
far below a pixel flips the choice, so two runtimes' searched flows differ at a few pixels
(:mod:`gyrofuse_py.training.parity` says how they are compared).

The constants were chosen on the validation split (docs/network.md, "The motion search"). It has
no weights and no state in the state dict. It exports as Slice, Pad (edge), MaxPool,
AveragePool, Gather (the warp), MatMul and Transpose (the colour aggregation),
ReduceMin/Max/Mean/Sum, Where, Exp and element-wise ops (the softmax written out: tract's
Softmax over the channels is slow).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from .layers import resize_flow, warp
from .registration import masked_median

SEARCH_RADIUS = 5
"""Displacements searched, search-level pixels either way on each axis ((2R + 1)² of them)."""

WINDOW = 13
"""Side of the box mean of :func:`aggregate`, search-level pixels (applied twice), and the
evidence's scale: the aggregated mean residual times ``WINDOW²`` (see :data:`TEMPERATURE`)."""

TRUNCATION = 2.0
"""A residual counts at most ``(TRUNCATION·σ)²``."""

TEMPERATURE = 4.0
"""Divides the evidence: the residuals of a window are correlated (smoothed frames)."""

PRIOR = 10.0
"""Evidence (log-odds) a displacement needs over the network's flow."""

SIGMA_FLOOR = 0.035
"""``σ`` is at least this times the standard deviation of the search-level frame a."""

HIGH_PASS = 9
"""Side of the box mean taken away from the grey frames, input pixels."""

EVIDENCE_POOL = 2
"""The truncated residuals are averaged over this many pixels on each axis before the
aggregation (the evidence, the posterior and the filling then run at that coarser grid)."""

AGGREGATION_RADIUS = 4
"""Reach of one 1-D pass of the colour aggregation, cells of the evidence grid
(:data:`EVIDENCE_POOL` search-level pixels each: ±8 search-level pixels, ±16 px at the mobile
input size)."""

AGGREGATION_PASSES = 3
"""Row-then-column passes of the colour aggregation."""

AGGREGATION_COLOUR = 0.06
"""Colour distance scale of the aggregation's weights (RGB in [0, 1])."""

FILL_CONTRAST = 50.0
"""Evidence contrast (``mean_d E − min_d E``) at which a pixel's own match is fully trusted."""

FILL_RADIUS = 16
"""Reach of one filling pass, search-level pixels."""

FILL_STEP = 4
"""Spacing of the filling pass's offsets, search-level pixels."""

FILL_ITERATIONS = 4
"""Filling passes."""

FILL_SUPPORT = 1.0
"""Summed filling weight (in like-coloured, fully confident pixels) at which a pixel takes half
of the filled motion: fewer, and it keeps more of its own."""

FILL_COLOUR = 0.03
"""Colour distance scale of the filling weights (RGB in [0, 1])."""


def search_level(input_size: tuple[int, int]) -> int:
    """The pyramid level of the search: 1 (half the input) for the mobile size's 384 px width,
    so that the search level is about 192 px wide for any input (2 for the full size's 768)."""
    return max(1, int(round(math.log2(input_size[1] / 192.0))))


def box(x: torch.Tensor, k: int) -> torch.Tensor:
    """Mean over the part inside the image of a ``k × k`` box (``k`` odd), as two 1-D passes."""
    x = F.avg_pool2d(x, (1, k), 1, (0, k // 2), count_include_pad=False)
    return F.avg_pool2d(x, (k, 1), 1, (k // 2, 0), count_include_pad=False)


def line_shifts(x: torch.Tensor, radius: int, along_rows: bool) -> list[torch.Tensor]:
    """``x(p + o)`` for the offsets ``o`` in ``[−radius, radius]`` along the rows (x) or the
    columns (y), the border replicated."""
    h, w = x.shape[-2:]
    if along_rows:
        padded = F.pad(x, (radius, radius, 0, 0), mode="replicate")
        return [padded[..., :, o : o + w] for o in range(2 * radius + 1)]
    padded = F.pad(x, (0, 0, radius, radius), mode="replicate")
    return [padded[..., o : o + h, :] for o in range(2 * radius + 1)]


def tap_matrix(length: int, radius: int, like: torch.Tensor) -> torch.Tensor:
    """``(2·radius + 1, length, length)``, on ``like``'s device and of its dtype: ``E[o, a, x] =
    1`` where ``a`` is the index that offset ``o − radius`` from ``x`` reads, the border
    replicated (``clamp(x + o − radius)``)."""
    index = torch.arange(length, device=like.device)
    o = torch.arange(2 * radius + 1, device=like.device).view(-1, 1, 1) - radius
    return (index.view(1, length, 1) == (index.view(1, 1, length) + o).clamp(0, length - 1)).to(like.dtype)


def colour_aggregate(
    x: torch.Tensor, colour: torch.Tensor, radius: int, passes: int, scale: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Adaptive-support-weight mean of ``x`` (N, C, H, W): each pixel ``p`` averages the ``x(q)``
    within ``±radius`` along its row and then along its column (the border replicated),
    weighted by ``exp(−|colour(q) − colour(p)|² / (2 scale²))``, ``passes`` times (a separable
    approximation of the 2-D colour-weighted window). Returns that mean and its support
    (N, 1, H, W): the product of a pixel's summed row weights and summed column weights (its
    like-coloured pixels along each line, itself counting 1), from 1 to ``(2·radius + 1)²``.

    Each 1-D pass is one batched matrix product: the normalised weights of a row (column) are
    laid into a banded ``W × W`` (``H × H``) matrix once, and every channel of that row is
    multiplied by it (a graph of weighted shifted slices is slower in tract: docs/network.md)."""
    _, _, h, w = x.shape
    bands, masses = [], []
    for along_rows in (True, False):
        weights = torch.cat(
            [
                torch.exp(((q - colour) ** 2).sum(dim=1, keepdim=True) * (-0.5 / scale**2))
                for q in line_shifts(colour, radius, along_rows)
            ],
            dim=1,
        )
        mass = weights.sum(dim=1, keepdim=True)
        masses.append(mass)
        weights = weights / mass  # (N, K, H, W)
        if along_rows:  # band[n, y, a, x]: the weight row y's pixel x gives to pixel a
            band = (weights.permute(0, 2, 1, 3).unsqueeze(3) * tap_matrix(w, radius, x)).sum(dim=2)
        else:  # band[n, x, a, y]
            band = (weights.permute(0, 3, 1, 2).unsqueeze(3) * tap_matrix(h, radius, x)).sum(dim=2)
        bands.append((along_rows, band))
    for _ in range(passes):
        for along_rows, band in bands:
            if along_rows:
                x = torch.matmul(x.permute(0, 2, 1, 3), band).permute(0, 2, 1, 3)
            else:
                x = torch.matmul(x.permute(0, 3, 1, 2), band).permute(0, 2, 3, 1)
    return x, masses[0] * masses[1]


def aggregate(x: torch.Tensor, colour: torch.Tensor) -> torch.Tensor:
    """Step 2's mean of ``x`` (N, C, H, W) on the evidence grid; ``colour`` (N, 3, H, W) is
    frame a's there. ``α · colour_mean + (1 − α) · box_mean``: the colour mean is
    :func:`colour_aggregate`'s, the box mean a box of about :data:`WINDOW` search-level pixels,
    twice (a tent about 2·WINDOW wide), and ``α = m_row · m_col / (2·AGGREGATION_RADIUS + 1)²``
    the colour mean's support, 1 where a whole line each way is of the pixel's colour, about
    1/81 where none is (then the pixel gets the boxes' whole-window evidence)."""
    k = WINDOW // EVIDENCE_POOL | 1
    coloured, support = colour_aggregate(x, colour, AGGREGATION_RADIUS, AGGREGATION_PASSES, AGGREGATION_COLOUR)
    alpha = support / float((2 * AGGREGATION_RADIUS + 1) ** 2)
    return alpha * coloured + (1.0 - alpha) * box(box(x, k), k)


def grey_opening(x: torch.Tensor) -> torch.Tensor:
    """3×3 grey erosion then dilation: removes bright details narrower than 3 px."""
    x = -F.max_pool2d(-x, 3, 1, 1)
    return F.max_pool2d(x, 3, 1, 1)


def prepare(frame: torch.Tensor) -> torch.Tensor:
    """``(N, 3, H, W)`` RGB → ``(N, 1, H, W)`` grey (mean of R, G, B); a 3×3 grey opening takes
    out the bright specks narrower than 3 px (snowflakes and rain streaks, which otherwise match
    each other and look like motion); two 3×3 box filters; the local mean over :data:`HIGH_PASS`
    px taken away (fog's veil and the light's slow changes)."""
    g = grey_opening(frame.mean(dim=1, keepdim=True))
    for _ in range(2):
        g = F.avg_pool2d(g, 3, 1, 1, count_include_pad=False)
    return g - F.avg_pool2d(g, HIGH_PASS, 1, HIGH_PASS // 2, count_include_pad=False)


def grid_offsets(radius: int, step: int = 1) -> list[tuple[int, int]]:
    """The offsets ``(dx, dy)`` of a ``step``-spaced grid in ``[−radius, radius]²``, row-major
    (dy outer)."""
    return [(dx, dy) for dy in range(-radius, radius + 1, step) for dx in range(-radius, radius + 1, step)]


def shifted(x: torch.Tensor, radius: int, step: int = 1) -> tuple[torch.Tensor, list[tuple[int, int]]]:
    """``(N, C·K, H, W)``: ``x(p + d)`` for the ``K`` offsets ``d`` of a ``step``-spaced grid in
    ``[−radius, radius]²`` (row-major, dy outer; channel block ``k`` is offset ``k``), the border
    replicated; and the offsets ``(dx, dy)``."""
    h, w = x.shape[-2:]
    padded = F.pad(x, (radius, radius, radius, radius), mode="replicate")
    offsets = grid_offsets(radius, step)
    planes = [padded[..., radius + dy : radius + dy + h, radius + dx : radius + dx + w] for dx, dy in offsets]
    return torch.cat(planes, dim=1), offsets


class MotionSearch(torch.nn.Module):
    """``forward(frame_a, frame_b, flow) -> (flow, moved)``: frames (N, 3, H, W) in ``[0, 1]``
    and the network's flow (N, 2, H, W) px at the input size; returns the searched flow and the
    probability (N, 1, H, W) that a pixel moved by more than the network's flow (``1 − p_0``,
    before filling). No weights; its constants are buffers outside the state dict.

    The residual ``r_d = b̃(p + d) − ã(p)`` (border replicated) counts as
    ``min(r_d², (TRUNCATION·σ)²)``; its aggregated mean becomes the evidence
    ``E_d = WINDOW² · mean / (2 σ² TEMPERATURE)``, with ``σ`` 1.4826 × the median ``|r_0|`` over
    every other pixel (sensor noise and what the network's flow leaves), at least
    :data:`SIGMA_FLOOR` × the frame's own standard deviation at the search level (a fogged frame
    whose residual is mostly exact zeros). ``prior_0 = 0``, ``prior_d = −PRIOR`` for ``d ≠ 0``."""

    def __init__(self, input_size: tuple[int, int]):
        super().__init__()
        self.level = search_level(input_size)
        self.offsets = grid_offsets(SEARCH_RADIUS)
        dx = torch.tensor([float(d[0]) for d in self.offsets]).view(1, -1, 1, 1)
        dy = torch.tensor([float(d[1]) for d in self.offsets]).view(1, -1, 1, 1)
        prior = torch.full_like(dx, -PRIOR)
        self.zero = len(self.offsets) // 2
        prior[:, self.zero] = 0.0
        self.register_buffer("dx", dx, persistent=False)
        self.register_buffer("dy", dy, persistent=False)
        self.register_buffer("prior", prior, persistent=False)

    def forward(self, frame_a: torch.Tensor, frame_b: torch.Tensor, flow: torch.Tensor):
        size = flow.shape[-2:]
        a = prepare(frame_a)
        seen = warp(prepare(frame_b), flow)
        colour = frame_a
        for _ in range(self.level):
            a, seen, colour = F.avg_pool2d(a, 2), F.avg_pool2d(seen, 2), F.avg_pool2d(colour, 2)
        dims = (1, 2, 3)
        residual = shifted(seen, SEARCH_RADIUS)[0] - a
        r0 = residual[:, self.zero : self.zero + 1]
        sub = r0[..., ::2, ::2].abs()
        sigma = 1.4826 * masked_median(sub, torch.ones_like(sub))
        centred = a - a.mean(dim=dims, keepdim=True)
        spread = torch.sqrt((centred * centred).mean(dim=dims, keepdim=True))
        sigma = torch.maximum(sigma, SIGMA_FLOOR * spread) + 1e-6
        cap = (TRUNCATION * sigma) ** 2
        truncated = torch.minimum(residual * residual, cap)
        if EVIDENCE_POOL > 1:
            truncated = F.avg_pool2d(truncated, EVIDENCE_POOL)
            colour = F.avg_pool2d(colour, EVIDENCE_POOL)
        evidence = aggregate(truncated, colour) * (WINDOW * WINDOW / (2.0 * TEMPERATURE)) / (sigma * sigma)
        # The softmax written out (tract's Softmax over the channels took 0.4 s at 192×144).
        logits = self.prior - evidence
        e = torch.exp(logits - logits.amax(dim=1, keepdim=True))
        total = e.sum(dim=1, keepdim=True)
        u = torch.cat([(e * self.dx).sum(dim=1, keepdim=True), (e * self.dy).sum(dim=1, keepdim=True)], dim=1) / total
        moved = 1.0 - e[:, self.zero : self.zero + 1] / total
        contrast = evidence.mean(dim=1, keepdim=True) - evidence.amin(dim=1, keepdim=True)
        confidence = torch.clamp(contrast / FILL_CONTRAST, 0.0, 1.0)
        u = self.fill(u, confidence, colour)
        # u is in search-level pixels; resize_flow scales by the grid's size ratio.
        return flow + resize_flow(u / EVIDENCE_POOL, size), moved

    def fill(self, u: torch.Tensor, confidence: torch.Tensor, colour: torch.Tensor) -> torch.Tensor:
        """Step 4 of the module docs: the confidence ``c = clamp((mean_d E_d − min_d E_d) /
        FILL_CONTRAST, 0, 1)`` (0 where no displacement is better than another), then
        :data:`FILL_ITERATIONS` times ``u ← c u + (1 − c) (s ū + (1 − s) u)``, with ``ū = Σ_j w_j
        u_j / Σ_j w_j`` over the offsets ``j`` of a :data:`FILL_STEP`-spaced grid within
        ±:data:`FILL_RADIUS`, ``w_j = c_j exp(−|a_j − a|² / (2 FILL_COLOUR²))`` (``a``: frame a's
        colour) and the certainty ``s = Σ w / (Σ w + FILL_SUPPORT)``: normalised convolution with
        colour weights, so that a pixel with no confident pixel of its colour around keeps its
        own motion. Here ``confidence`` is ``c``, already computed."""
        n, _, h, w = u.shape
        radius, step = FILL_RADIUS // EVIDENCE_POOL, max(1, FILL_STEP // EVIDENCE_POOL)
        others, offsets = shifted(colour, radius, step)  # (N, 3·K, H, W)
        k = len(offsets)
        distance = ((others.reshape(n, k, 3, h, w) - colour.unsqueeze(1)) ** 2).sum(dim=2)
        weights = shifted(confidence, radius, step)[0] * torch.exp(distance * (-0.5 / FILL_COLOUR**2))
        total = weights.sum(dim=1, keepdim=True)
        # Normalised convolution's certainty: with no confident like-coloured pixel around, the
        # filled value is a ratio of nothings, and the pixel keeps its own.
        support = total / (total + FILL_SUPPORT)
        total = total + 1e-6
        for _ in range(FILL_ITERATIONS):
            ux = (shifted(u[:, 0:1], radius, step)[0] * weights).sum(dim=1, keepdim=True)
            uy = (shifted(u[:, 1:2], radius, step)[0] * weights).sum(dim=1, keepdim=True)
            filled = support * torch.cat([ux, uy], dim=1) / total + (1.0 - support) * u
            u = confidence * u + (1.0 - confidence) * filled
        return u
