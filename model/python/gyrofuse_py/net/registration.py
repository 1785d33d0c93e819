"""The homography decoder's registration step (``NetConfig.hd_solver``): the weights of the 8
motion bases that align frame b onto frame a around the gyro field, solved from the frames.

The gyro field's camera motion is off by a few tenths of a pixel: the gyroscope's bias and noise,
the undeclared clock offset between gyroscope and camera, and the parallax that a rotation
cannot hold. Much of that error is a homography (docs/network.md, "The homography decoder's
registration step"). A learned head sees it at 1/16 of the input, where a tenth of a pixel is a
hundredth of a cell; this step measures it at the input size, with the frames' own gradients.

It is Lucas–Kanade on a global model, robust Gauss–Newton (iteratively reweighted least
squares) from the gyro field plus the learned HD field, :data:`ITERATIONS` steps of:

1. ``flow = G + Σ_k a_k b_k`` (``b_k`` the polynomial bases of :mod:`.homography`, ``a`` their
   coefficients); ``r = warp(Ĩ_b, flow) − Ĩ_a`` with ``Ĩ`` the frame's grey (mean of R, G, B)
   smoothed by two 3×3 box filters;
2. the Jacobian ``J_k = ∇Ĩ · b_k`` (``∇Ĩ`` the mean of both images' central differences),
   written in the bases orthonormalised at the input size (``o = c T b``,
   :func:`homography.orthonormalising_transform`, ``c = √(H·W)``, so that a unit weight moves
   the pixels by ``s`` px RMS);
3. Cauchy weights ``ρ = 1 / (1 + (r / (CAUCHY_SCALE · σ))²)`` with ``σ = 1.4826 · median |r|``
   over the pixels that land inside frame b (on a grid of every :data:`MEDIAN_STRIDE`-th pixel;
   the median by :data:`MEDIAN_STEPS` steps of bisection, as ONNX has no median): moving
   objects, rain streaks, snowflakes and occlusions weigh little;
4. ``Δw = −(JᵀρJ + λI)⁻¹ Jᵀρr`` by Gauss–Jordan elimination of the 8×8 system (SPD, no pivot;
   tract has no matrix inverse), ``λ = DAMPING · mean diag + FLOOR · H·W`` (a frame without
   texture gets no correction);
5. a trust region: the correction's RMS displacement ``|w| · s`` at the input size is at most
   ``hd_solver_trust_px`` (scaled down when longer): the gyro field is already within a few
   tenths of a pixel, and a mover covering half the frame pulls the unbounded solve pixels away.

After the last step, 6. the correction is shrunk by ``snr / (snr + SNR_HALF)``, with ``snr =
mean |∇Ĩ_a|² / σ²`` over the pixels that land inside frame b: the frame's texture against its
residual, which in the dark is the sensor's noise. Where the noise is as strong as the texture
(the benchmark's Dark pairs) the solve is as often wrong as right, and the gyro field is mostly
kept; on textured pairs the factor is close to 1 (docs/network.md has the validation pairs'
``snr`` and how :data:`SNR_HALF` was chosen).

It has no weights: a network trained without it can switch it on (``--set hd_solver=true`` at
export). Its correction is detached from the training graph: the learned HD head is trained as
before, on top of it. It exports as Slice, Pad, AveragePool, Gather (the warp), Less, Where,
MatMul, ReduceSum and element-wise ops.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from . import homography
from .layers import in_view, warp

ITERATIONS = 4
"""Gauss–Newton steps (the gyro field starts within a pixel: the linearisation holds). They stop
short of the fixed point on purpose: eight did worse in Dark on validation (docs/network.md)."""

CAUCHY_SCALE = 2.0
"""Cauchy weight scale, in units of the robust residual scale ``σ``."""

MEDIAN_STEPS = 16
"""Bisection steps of the median of ``|r|`` (precision: the largest ``|r|`` over 2^16)."""

MEDIAN_STRIDE = 2
"""The median of ``|r|`` is taken over every ``MEDIAN_STRIDE``-th pixel of every
``MEDIAN_STRIDE``-th row (a scale for the weights, not a statistic of its own)."""

DAMPING = 1e-4
"""Levenberg damping, relative to the mean diagonal of ``JᵀρJ``."""

FLOOR = 1e-6
"""Absolute damping per pixel (grey levels² per unit weight²): keeps a textureless pair at 0."""

SNR_HALF = 5.0
"""The signal-to-noise ratio ``mean |∇Ĩ_a|² / σ²`` at which the correction is halved (step 6).
Chosen on the 100 validation pairs (camera-motion EPE, SNR_HALF 2 / 5 / 10 / 20 / none: 0.284,
0.283, 0.283, 0.287, 0.298 px, the factor applied to the solved correction); what it is for
is Dark (0.278 with 5, 0.340 without)."""


def smooth(image: torch.Tensor) -> torch.Tensor:
    """Two 3×3 box filters (the part of the box inside the image): a Gaussian of σ ≈ 1.15 px."""
    for _ in range(2):
        image = F.avg_pool2d(image, 3, 1, 1, count_include_pad=False)
    return image


def central_differences(image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(∂x, ∂y)`` by central differences, one-sided at the border (per pixel)."""
    gx = torch.cat([image[..., :, 1:2] - image[..., :, 0:1],
                    0.5 * (image[..., :, 2:] - image[..., :, :-2]),
                    image[..., :, -1:] - image[..., :, -2:-1]], dim=-1)
    gy = torch.cat([image[..., 1:2, :] - image[..., 0:1, :],
                    0.5 * (image[..., 2:, :] - image[..., :-2, :]),
                    image[..., -1:, :] - image[..., -2:-1, :]], dim=-2)
    return gx, gy


def masked_median(values: torch.Tensor, mask: torch.Tensor, steps: int = MEDIAN_STEPS) -> torch.Tensor:
    """``(N, 1, 1, 1)``: the median of non-negative ``values`` over the pixels where ``mask`` is 1,
    per item, by bisection on ``[0, max]`` (0 where the mask is empty). Counts with ``Where``,
    not a cast of the comparison (tract's Cast took 0.2 ms a step at 384×288)."""
    dims = tuple(range(1, values.dim()))
    hi = (values * mask).amax(dim=dims, keepdim=True)
    lo = torch.zeros_like(hi)
    half = 0.5 * mask.sum(dim=dims, keepdim=True)
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        below = torch.where(values <= mid, mask, 0.0).sum(dim=dims, keepdim=True)
        up = below < half
        lo = torch.where(up, mid, lo)
        hi = torch.where(up, hi, mid)
    return 0.5 * (lo + hi)


def solve_spd(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``x`` with ``a x = b`` for symmetric positive definite ``a`` (N, n, n), ``b`` (N, n):
    Gauss–Jordan elimination without pivoting, unrolled (n fixed)."""
    n = a.shape[-1]
    m = torch.cat([a, b.unsqueeze(-1)], dim=-1)
    eye = torch.eye(n, dtype=a.dtype, device=a.device)
    for k in range(n):
        row = m[:, k : k + 1, :] / m[:, k : k + 1, k : k + 1]
        m = m - (m[:, :, k : k + 1] - eye[:, k : k + 1]) * row
    return m[:, :, n]


def _raw_jacobian(gx: torch.Tensor, gy: torch.Tensor, x: torch.Tensor, y: torch.Tensor, scale: float) -> torch.Tensor:
    """``(N, 8, H, W)``: ``s · ∇Ĩ · b_k`` for the 8 polynomial bases (order of :mod:`.homography`)."""
    terms = [gx, gy, gx * x, gy * y, gx * y, gy * x, gx * x * x + gy * x * y, gx * x * y + gy * y * y]
    return torch.cat([t.expand_as(gx) for t in terms], dim=1) * scale


def side_by_side(image: torch.Tensor) -> torch.Tensor:
    """``(N, C, H, W) -> (N, 1, H, C·W)``: the channels of each row laid end to end, so that to the
    normal equations a feature channel is one more set of pixels."""
    n, c, h, w = image.shape
    return image.permute(0, 2, 1, 3).reshape(n, 1, h, c * w)


def _normal_equations(raw: torch.Tensor, rho: torch.Tensor, r: torch.Tensor, transform: torch.Tensor):
    """``(JᵀρJ, Jᵀρr)`` in the orthonormal bases (``J = T · raw``), summed a row at a time and
    then over the rows: each sum has at most max(H, W) terms, so that float32 runtimes that add
    in different orders agree to about 10⁻³ px at the output (one sum over the H·W pixels left
    them 10⁻² px apart; the solve divides the gradient's rounding by the image's contrast)."""
    n, k, h, w = raw.shape
    rows = raw.permute(0, 2, 1, 3).reshape(n * h, k, w)  # (N·H, 8, W)
    weighted = rows * rho.reshape(n * h, 1, w)
    normal = torch.matmul(weighted, rows.transpose(1, 2)).reshape(n, h, k, k).sum(dim=1)
    gradient = torch.matmul(weighted, r.reshape(n * h, w, 1)).reshape(n, h, k).sum(dim=1)
    normal = torch.matmul(torch.matmul(transform, normal), transform.t())
    gradient = torch.matmul(gradient, transform.t())
    return normal, gradient


class Registration(torch.nn.Module):
    """``forward(frame_a, frame_b, gyro, start) -> coefficients``: frames (N, 3, H, W) in
    ``[0, 1]``, ``gyro`` (N, 2, H, W) px and the learned polynomial coefficients ``start``
    (N, 8) at the input size ``(H, W)``; returns the polynomial coefficients of the registered
    field (N, 8), ``start`` plus the solved correction. No weights, and its constants are not
    in the state dict: a checkpoint loads the same with it or without it."""

    def __init__(self, input_size: tuple[int, int], trust_px: float):
        super().__init__()
        self.size = tuple(input_size)
        self.scale = homography.basis_scale(input_size)
        self.trust_px = float(trust_px)
        transform, x, y = self.grid(*self.size)
        self.register_buffer("transform", transform, persistent=False)
        self.register_buffer("x", x, persistent=False)
        self.register_buffer("y", y, persistent=False)

    def grid(self, h: int, w: int):
        """``(c·T, x̂, ŷ)`` for an ``h × w`` frame: the orthonormalising transform over its
        pixels and its normalised coordinates (centred on it, in units of the input size's
        ``s``, as the HD's field on a training crop)."""
        transform = homography.orthonormalising_transform(h, w, self.scale) * np.sqrt(h * w)
        x, y = homography.normalised_coordinates(h, w, self.scale)
        return torch.tensor(transform, dtype=torch.float32), x.view(1, 1, 1, w), y.view(1, 1, h, 1)

    def forward(self, frame_a: torch.Tensor, frame_b: torch.Tensor, gyro: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
        h, w = frame_a.shape[-2:]
        if (h, w) == self.size:
            t, xs, ys = self.transform, self.x, self.y
        else:  # a training crop: computed here (the exported graph has the input size)
            t, xs, ys = (v.to(frame_a.device) for v in self.grid(h, w))
        grey_a, grey_b = self.features(frame_a), self.features(frame_b)
        channels = grey_a.shape[1]
        ax, ay = central_differences(grey_a)
        context = self.weighing_context(frame_a, ax, ay)
        row_x = xs if channels == 1 else xs.repeat(1, 1, 1, channels)  # the columns of side_by_side
        eye = torch.eye(8, dtype=start.dtype, device=start.device)
        weights = torch.zeros_like(start)  # orthonormal-basis weights of the correction
        coeffs = start
        for _ in range(ITERATIONS):
            flow = gyro + homography.coefficient_field(coeffs, h, w, self.scale)
            seen = warp(grey_b, flow)
            inside = in_view(flow)
            bx, by = central_differences(seen)
            r = seen - grey_a
            magnitude = r.abs() if channels == 1 else torch.sqrt((r * r).sum(dim=1, keepdim=True) + 1e-12)
            # The scale from every other pixel of every other row: a quarter of the bisection's cost.
            sigma = 1.4826 * masked_median(magnitude[..., ::MEDIAN_STRIDE, ::MEDIAN_STRIDE], inside[..., ::MEDIAN_STRIDE, ::MEDIAN_STRIDE]) + 1e-9
            rho = inside / (1.0 + (magnitude / (CAUCHY_SCALE * sigma)) ** 2)
            rho = self.weigh(rho, magnitude, sigma, context)
            gx, gy = 0.5 * (ax + bx), 0.5 * (ay + by)
            if channels > 1:
                gx, gy, rho, r = side_by_side(gx), side_by_side(gy), side_by_side(rho.expand_as(r)), side_by_side(r)
            normal, gradient = _normal_equations(_raw_jacobian(gx, gy, row_x, ys, self.scale), rho, r, t)
            n = normal.shape[0]
            diagonal = (normal * eye).sum(dim=(1, 2)) / 8.0
            damping = (DAMPING * diagonal + FLOOR * h * w).view(n, 1, 1)
            weights = weights - solve_spd(normal + damping * eye, gradient)
            length = torch.sqrt((weights * weights).sum(dim=1, keepdim=True)) * self.scale
            weights = weights * torch.clamp(self.trust_px / (length + 1e-12), max=1.0)
            coeffs = start + torch.matmul(weights, t)
        # Shrinkage by the signal-to-noise ratio of the last step's residual.
        dims = (1, 2, 3)
        energy = ax * ax + ay * ay
        if channels > 1:
            energy = energy.sum(dim=1, keepdim=True)
        texture = (energy * inside).sum(dim=dims) / (inside.sum(dim=dims) + 1.0)
        snr = (texture / (sigma.reshape(-1) ** 2)).reshape(-1, 1)
        weights = weights * (snr / (snr + self.snr_half()))
        return start + torch.matmul(weights, t)

    def features(self, frame: torch.Tensor) -> torch.Tensor:
        """``(N, C, H, W)``: what is aligned, here the smoothed grey (``C = 1``)."""
        return smooth(frame.mean(dim=1, keepdim=True))

    def weighing_context(self, frame_a: torch.Tensor, ax: torch.Tensor, ay: torch.Tensor):
        """What :meth:`weigh` reads of frame a and its features' gradients, the same at every
        step (computed once): here nothing."""
        return None

    def weigh(self, rho: torch.Tensor, magnitude: torch.Tensor, sigma: torch.Tensor, context) -> torch.Tensor:
        """The pixels' weights ``ρ`` of a step, given its residuals' magnitude ``magnitude``, their
        scale ``σ`` and :meth:`weighing_context`: here the Cauchy weights as they are."""
        return rho

    def snr_half(self):
        """The signal-to-noise ratio at which the correction is halved (step 6)."""
        return SNR_HALF
