"""The unsupervised losses (no ground truth anywhere): photometric L1 + SSIM, census, edge-aware
smoothness, forward–backward occlusion, and the homography field's photometric loss.

Weights and the two stages follow REFERENCE §3 and the paper: stage 1 without the occlusion mask
(points that leave the image are always masked), stage 2 with the forward–backward occlusion
mask (UnFlow's test, α1 = 0.01, α2 = 0.5) and the census loss. Photometric errors are averaged
over the mask, so a mask that grows cannot lower the loss by itself. :data:`CENSUS` puts the
census loss in place of L1 + SSIM everywhere (``train --loss census``).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from ..net.layers import avg_pool_to, in_view, resize_flow, warp


@dataclass(frozen=True)
class LossWeights:
    """Relative weights of the terms of :func:`total_loss`.

    ``normalise``: each pair's photometric terms (final flow, pyramid levels, homography field)
    are divided by that pair's photometric loss of the gyro field alone (and its census term by
    the gyro field's census loss), detached, plus ``normalise_floor``; the batch mean is then
    taken over pairs. Without it a Dark pair, whose sensor noise makes its photometric loss
    about 20× a clear pair's, sets the gradient of the whole batch, and the network learns to
    fit noise. With it every pair counts by how much it improves on the gyro field, and the
    smoothness weight is in those units (a Dark pair's relative gain from fitting noise is small
    against it)."""

    data: str = "l1-ssim"
    """The data term of the final flow, the pyramid levels and the homography field: ``l1-ssim``
    (``l1``·L1 + ``ssim``·SSIM, the paper's) or ``census`` (the census loss; then the separate
    census term of stage 2 is not added again and ``census`` is unused)."""
    l1: float = 0.15
    ssim: float = 0.85
    census: float = 1.0
    smooth: float = 2.0
    smooth_alpha: float = 10.0
    homography: float = 0.2
    residual_prior: float = 0.0
    level_weights: tuple[float, ...] = (0.5, 0.25)
    normalise: bool = False
    normalise_floor: float = 1e-3


STAGE3 = LossWeights(census=0.02, smooth=50.0, residual_prior=2.0)
"""Stage 3's weights: the paper's smoothness weight (50), an L1 prior on the residual over the
gyro field (px at 1/4 of the input), so that where the frames carry no signal (uniform walls,
sky, dark noise) the network keeps the gyro field instead of drifting, and the census loss scaled
down to the photometric term's size (its sum over 49 neighbours is about 4, the L1 + SSIM term
about 0.05, so at weight 1 it outweighed everything else). Measured: stages 1–2 alone left the
validation AEPE worse than the gyro field's (0.98 vs 0.91 px)."""


NORMALISED = LossWeights(normalise=True, smooth=200.0, census=0.5)
"""Stages 1–2 of the normalised loss (``train --loss normalised``): photometric terms per pair
relative to the gyro field's (so about 1 where the network returns the gyro field), the census
term likewise, and the smoothness weight in those units. Chosen by fitting a residual over the
gyro field to single validation pairs with no network (``python -m gyrofuse_py loss-ceiling``,
``docs/network.md``)."""


CENSUS = LossWeights(data="census", normalise=True, smooth=200.0)
"""The census loss as the data term everywhere (``train --loss census``), per pair relative to the
gyro field's own, smoothness 200 in those units: the data term and weight of
``loss-ceiling --term census``, which on 50 validation pairs lowered the AEPE by 10 % on average
and kept the gyro field in Dark, where L1 + SSIM fits the sensor noise (``docs/network.md``)."""

DATA_TERMS = ("l1-ssim", "census")


def ssim_dissimilarity(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """``(1 − SSIM) / 2`` per pixel with 3×3 box windows, clipped to [0, 1]; ``(N, C, H, W)``."""
    c1, c2 = 0.01**2, 0.03**2
    mu_x = F.avg_pool2d(x, 3, 1, 1, count_include_pad=False)
    mu_y = F.avg_pool2d(y, 3, 1, 1, count_include_pad=False)
    sxx = F.avg_pool2d(x * x, 3, 1, 1, count_include_pad=False) - mu_x**2
    syy = F.avg_pool2d(y * y, 3, 1, 1, count_include_pad=False) - mu_y**2
    sxy = F.avg_pool2d(x * y, 3, 1, 1, count_include_pad=False) - mu_x * mu_y
    num = (2 * mu_x * mu_y + c1) * (2 * sxy + c2)
    den = (mu_x**2 + mu_y**2 + c1) * (sxx + syy + c2)
    return torch.clamp((1 - num / den) / 2, 0, 1)


def masked_mean(values: torch.Tensor, mask: torch.Tensor, per_pair: bool = False) -> torch.Tensor:
    """Mean of ``values`` (N, C, H, W) over the pixels where ``mask`` (N, 1, H, W) is 1: one
    scalar for the batch, or ``(N,)`` with ``per_pair``."""
    weight = mask.expand_as(values)
    if per_pair:
        return (values * weight).sum(dim=(1, 2, 3)) / (weight.sum(dim=(1, 2, 3)) + 1e-6)
    return (values * weight).sum() / (weight.sum() + 1e-6)


def photometric(a: torch.Tensor, b_warped: torch.Tensor, mask: torch.Tensor, w: LossWeights, per_pair: bool = False) -> torch.Tensor:
    """``l1·|a − b̃| + ssim·SSIM-dissimilarity``, averaged over ``mask`` (per pair: ``(N,)``)."""
    per_pixel = w.l1 * (a - b_warped).abs() + w.ssim * ssim_dissimilarity(a, b_warped)
    return masked_mean(per_pixel, mask, per_pair)


def census_transform(image: torch.Tensor, patch: int = 7) -> torch.Tensor:
    """Soft census signature (UnFlow): for each of the ``patch²`` neighbours ``q`` of ``p``,
    ``d / sqrt(0.81 + d²)`` with ``d = I(q) − I(p)`` on the grey image (×255)."""
    grey = (0.299 * image[:, 0:1] + 0.587 * image[:, 1:2] + 0.114 * image[:, 2:3]) * 255.0
    k = patch * patch
    eye = torch.eye(k, dtype=image.dtype, device=image.device).view(k, 1, patch, patch)
    neighbours = F.conv2d(grey, eye, padding=patch // 2)
    d = neighbours - grey
    return d / torch.sqrt(0.81 + d * d)


def census_loss(a: torch.Tensor, b_warped: torch.Tensor, mask: torch.Tensor, patch: int = 7, per_pair: bool = False) -> torch.Tensor:
    """Soft Hamming distance of the census signatures, robust ``(|d| + 0.01)^0.4``, over ``mask``
    (and away from the border where the patch leaves the image); per pair: ``(N,)``."""
    ta, tb = census_transform(a, patch), census_transform(b_warped, patch)
    sq = (ta - tb) ** 2
    dist = (sq / (0.1 + sq)).sum(dim=1, keepdim=True)
    robust = (dist.abs() + 0.01) ** 0.4
    border = torch.zeros_like(mask)
    r = patch // 2
    border[:, :, r:-r, r:-r] = 1
    return masked_mean(robust, mask * border, per_pair)


def smoothness(residual: torch.Tensor, image: torch.Tensor, alpha: float) -> torch.Tensor:
    """Edge-aware first-order smoothness of ``residual`` (the flow minus the gyro field: the
    gyro field is the prior, its own rolling-shutter gradient is not penalised), weighted by
    ``exp(−α·mean|∇I|)`` of ``image`` at the residual's size."""
    img = F.interpolate(image, size=residual.shape[-2:], mode="area")
    gx_i = (img[..., :, 1:] - img[..., :, :-1]).abs().mean(1, keepdim=True)
    gy_i = (img[..., 1:, :] - img[..., :-1, :]).abs().mean(1, keepdim=True)
    gx_f = (residual[..., :, 1:] - residual[..., :, :-1]).abs()
    gy_f = (residual[..., 1:, :] - residual[..., :-1, :]).abs()
    return (torch.exp(-alpha * gx_i) * gx_f).mean() + (torch.exp(-alpha * gy_i) * gy_f).mean()


def occlusion_mask(forward: torch.Tensor, backward: torch.Tensor) -> torch.Tensor:
    """``(N, 1, H, W)``: 1 where the forward flow passes UnFlow's forward–backward test
    ``|F + B(p + F)|² < 0.01 (|F|² + |B(p + F)|²) + 0.5`` and lands inside the image."""
    b_at = warp(backward, forward)
    lhs = (forward + b_at).pow(2).sum(1, keepdim=True)
    rhs = 0.01 * (forward.pow(2).sum(1, keepdim=True) + b_at.pow(2).sum(1, keepdim=True)) + 0.5
    return (lhs < rhs).to(forward.dtype) * in_view(forward)


def data_term(a: torch.Tensor, b_warped: torch.Tensor, mask: torch.Tensor, w: LossWeights, per_pair: bool = False) -> torch.Tensor:
    """The data term ``w.data`` of warping ``b`` onto ``a``, over ``mask`` (per pair: ``(N,)``)."""
    if w.data == "census":
        return census_loss(a, b_warped, mask, per_pair=per_pair)
    if w.data == "l1-ssim":
        return photometric(a, b_warped, mask, w, per_pair)
    raise ValueError(f"unknown data term {w.data!r} (known: {', '.join(DATA_TERMS)})")


def mean_epe(flow: torch.Tensor, truth: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean end-point error of ``flow`` against ``truth`` over the pixels where ``valid`` is 1:
    the loss of ``train``'s supervised stage (and of the ``oracle`` diagnosis)."""
    epe = (flow - truth).norm(dim=1, keepdim=True)
    return (epe * valid).sum() / (valid.sum() + 1e-6)


def levels_epe(levels: list, truth: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """The mean over the decoded ``levels`` (coarse to fine) of each level's :func:`mean_epe`
    against the truth resized to it (flow values rescaled, the mask nearest), in input pixels:
    PWC-Net's multi-scale supervision. Without it the coarse levels are free to wander, and the
    homography decoder, which reads a coarse level's residual, has no evidence to learn from."""
    height = truth.shape[-2]
    terms = []
    for flow in levels:
        size = flow.shape[-2:]
        mask = (torch.nn.functional.interpolate(valid, size=size, mode="nearest") > 0.5).float()
        terms.append(mean_epe(flow, resize_flow(truth, size), mask) * (height / size[0]))
    return torch.stack(terms).mean()


def map_choice(out, gyro: torch.Tensor, truth: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """The binary cross-entropy of the finest fusion map (``out.fusion_map``) against where the
    fusion's own flow (``out.proposal``) is nearer the truth than ``gyro``, each pixel weighted by
    how much nearer (the two errors' difference, px), over ``valid``: the map taught to choose
    where the choice matters. Unweighted, a background where both are a few tenths of a pixel
    off is a coin toss that drowns the movers. From the blend's gradient alone the map hardly
    tells the movers from the background (docs/network.md, "The fusion map does not select")."""
    with torch.no_grad():
        gap = (gyro - truth).norm(dim=1, keepdim=True) - (out.proposal - truth).norm(dim=1, keepdim=True)
        nearer = (gap > 0).float()
        weight = gap.abs() * valid
    bce = F.binary_cross_entropy(out.fusion_map.clamp(1e-6, 1.0 - 1e-6), nearer, reduction="none")
    return (bce * weight).sum() / (weight.sum() + 1e-6)


@dataclass
class LossTerms:
    """The total and each term (detached floats for logging)."""

    total: torch.Tensor
    parts: dict


def total_loss(out_f, out_b, a, b, gyro_f, gyro_b, w: LossWeights, use_occlusion: bool, use_census: bool) -> LossTerms:
    """The training loss of one batch run in both directions: ``out_f`` for (a, b, G_ab) and
    ``out_b`` for (b, a, G_ba) (:class:`~gyrofuse_py.net.model.Outputs`)."""
    parts = {}
    flows = [(out_f, a, b, gyro_f), (out_b, b, a, gyro_b)]
    if use_occlusion:
        masks = [occlusion_mask(out_f.flow, out_b.flow).detach(), occlusion_mask(out_b.flow, out_f.flow).detach()]
    else:
        masks = [in_view(out_f.flow).detach(), in_view(out_b.flow).detach()]
    use_census = use_census and w.data != "census"
    photo = census = smooth = homo = levels = prior = 0.0
    for (out, x, y, gyro), mask in zip(flows, masks):
        y_w = warp(y, out.flow)
        # Per-pair weights 1 / (the gyro field's own loss) with `normalise`; else None: batch means.
        photo_scale = census_scale = None
        if w.normalise:
            with torch.no_grad():
                y_g = warp(y, gyro)
                photo_scale = 1.0 / (data_term(x, y_g, mask, w, per_pair=True) + w.normalise_floor)
                if use_census:
                    census_scale = 1.0 / (census_loss(x, y_g, mask, per_pair=True) + w.normalise_floor)

        def photo_term(x_, y_, m_):
            if photo_scale is None:
                return data_term(x_, y_, m_, w)
            return (data_term(x_, y_, m_, w, per_pair=True) * photo_scale).mean()

        photo = photo + photo_term(x, y_w, mask)
        if use_census:
            if census_scale is None:
                census = census + census_loss(x, y_w, mask)
            else:
                census = census + (census_loss(x, y_w, mask, per_pair=True) * census_scale).mean()
        quarter = out.levels[-1]
        residual = quarter - resize_flow(gyro, quarter.shape[-2:])
        smooth = smooth + smoothness(residual, x, w.smooth_alpha)
        prior = prior + residual.abs().mean()
        y_h = warp(y, out.homography_field)
        homo = homo + photo_term(x, y_h, in_view(out.homography_field).detach() * mask)
        for k, lw in enumerate(w.level_weights):
            flow_k = out.levels[-1 - k]
            level = 2 + k
            xs, ys = avg_pool_to(x, level), avg_pool_to(y, level)
            mk = (F.avg_pool2d(mask, 2**level) > 0.99).to(mask.dtype)
            levels = levels + lw * photo_term(xs, warp(ys, flow_k), mk * in_view(flow_k).detach())
    total = photo + levels + w.smooth * smooth + w.homography * homo + w.residual_prior * prior
    if use_census:
        total = total + w.census * census
    for name, value in (("photo", photo), ("levels", levels), ("census", census), ("smooth", smooth), ("homography", homo), ("prior", prior)):
        parts[name] = float(value) if not torch.is_tensor(value) else float(value.detach())
    parts["total"] = float(total.detach())
    return LossTerms(total=total, parts=parts)
