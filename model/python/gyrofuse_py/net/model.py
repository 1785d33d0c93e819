"""GyroFlow+: encoder pyramid, PWC/UPFlow decoder with the Self-Guided Fusion module (SGF) at
every decoded level and the Homography Decoder (HD) at one level.

The encoder sees the frames (RGB in ``[0, 1]``) or, with ``input_normalisation = "local"`` (the
mobile preset's), their local contrast (:func:`layers.local_contrast`); either
way the graph's inputs are the frames, so the runtime's pre-processing does not change.

Per decoded level ``i`` (coarse → fine), with features ``f_a, f_b`` reduced to ``C`` channels,
the previous flow ``V`` (upsampled) and the level's gyro field ``G`` (replaced by the HD's
homography field at the levels finer than the HD's, as in the paper):

1. estimator: ``V ← V + E_i([f_a, cost(f_a, warp(f_b, V)), V])`` (one per level, or shared), plus
   the cost volume's soft-argmax with ``cost_readout`` (:class:`CostReadout`, off in the
   presets); at the finest level also the dilated context network;
2. SGF: fusion block ``O = V + B_f([V, G])``; map block ``h = B_m([f_a, warp(f_b, G)])``;
   fusion map ``M = s_i + (1 − s_i)·sigmoid(h)`` (``s_i`` = ``fused_floor[i]``, the paper's
   constrained interval); ``V ← M·O + (1 − M)·G``;
3. HD (one level): mask ``1 − M`` refined by ``± hd_mask_refine``, masked features projected on a
   rank-``k`` subspace, pooled into 8 weights on the orthonormal motion bases; with
   ``hd_solver`` (the presets') the registration step of :mod:`.registration` adds the weights
   that align the frames at the input size around that field; homography field
   ``H = G + Σ w_j B_j``;
4. with ``motion_search`` (the presets'), the motion search of :mod:`.motion_search` on the
   output flow at the input size: the frames matched around it, and the independently moving
   objects' motion taken where the frames prove it (no weights; detached in training).

Deviations from the released code, to make a short CPU training start near the gyro field
instead of from nothing: the state carried from level to level is the residual over the gyro
field (level ``i`` starts from its own gyro field plus the upsampled residual of level ``i − 1``;
the coarsest from the gyro field); the HD weight head starts at zero, and the last layers of the
estimator, the context network, the fusion block and the upsampler at ``head_gain`` times He's
initialisation (the presets' 0.1: from zero the network learns no mover, docs/network.md; with
0 an untrained network returns the gyro field exactly); every other convolution starts from He's
initialisation (``weight_init``). The presets have one estimator per level (PWC-Net's; one
shared by every level, UPFlow's and the released code's, learns nothing here). The output flow
at the input size is the gyro field input plus the upsampled residual ``V − G`` of the 1/4
level, so that where the network trusts the gyro, none of its precision is lost to the 1/4
resolution.

Outputs (:class:`Outputs`): ``flow`` (N, 2, H, W); ``network_flow`` (N, 2, H, W), the flow before
the motion search — the learned decoder's own, identical to ``flow`` without the search (with
``hd_solver`` its finer levels already start from the registered homography field: a flow free
of every weightless stage is that of a network built with ``hd_solver=false``); ``fusion_map``
(N, 1, H, W) — the weight of the image-based flow at the finest level, 0 = gyro field only — and
``homography_field`` (N, 2, H, W), all at the input size; ``levels`` (the flows of every decoded level) and
``coefficients`` (N, 8) for the losses and the 3×3 fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from . import homography
from .motion_search import MotionSearch
from .learned_registration import LearnedRegistration
from .registration import Registration
from .config import NetConfig
from .layers import conv, cost_volume, he_initialise, local_contrast, resize, resize_flow, warp


@dataclass
class Outputs:
    """What :meth:`GyroFlowPlus.forward` returns (see the module docs)."""

    flow: torch.Tensor
    network_flow: torch.Tensor
    fusion_map: torch.Tensor
    homography_field: torch.Tensor
    levels: list
    coefficients: torch.Tensor
    proposal: torch.Tensor | None = None
    """The finest Self-Guided Fusion's own flow before its map blends it with the gyro field,
    like ``flow`` at the input size. Supervising it too keeps the fused flow learning where the
    map closes: with the blend's gradient alone, a map that closes early (a fresh estimator is
    worse than the gyro field) starves the flow for good."""


class Encoder(nn.Module):
    """Feature pyramid: per level a stride-2 and a stride-1 3×3 convolution."""

    def __init__(self, channels: tuple[int, ...], act: str):
        super().__init__()
        layers, cin = [], 3
        for cout in channels:
            layers.append(nn.Sequential(conv(cin, cout, act, stride=2), conv(cout, cout, act)))
            cin = cout
        self.levels = nn.ModuleList(layers)

    def forward(self, image: torch.Tensor) -> list:
        """Features at 1/2, 1/4, …, finest first."""
        out = []
        x = image
        for level in self.levels:
            x = level(x)
            out.append(x)
        return out


class Stack(nn.Module):
    """3×3 convolutions (dense: each layer sees every earlier output, as PWC-Net's estimator)
    ending in a linear 3×3 convolution to ``cout`` channels, scaled by ``last_gain`` at init
    (0 = the block starts as the zero function)."""

    def __init__(self, cin: int, widths: tuple[int, ...], cout: int, act: str, dense: bool, last_gain: float, dilations=None):
        super().__init__()
        self.dense = dense
        layers, c = [], cin
        for i, width in enumerate(widths):
            d = 1 if dilations is None else dilations[i]
            layers.append(conv(c, width, act, dilation=d))
            c = c + width if dense else width
        self.layers = nn.ModuleList(layers)
        self.last = nn.Conv2d(c, cout, 3, padding=1)
        self.last_gain = float(last_gain)
        self.scale_last()

    def scale_last(self) -> None:
        """The last convolution's weights times ``last_gain``, its bias 0 (after any
        re-initialisation of the weights)."""
        with torch.no_grad():
            self.last.weight.mul_(self.last_gain)
            self.last.bias.zero_()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers:
            y = layer(x)
            x = torch.cat([x, y], dim=1) if self.dense else y
        return self.last(x)


class CostReadout(nn.Module):
    """The displacement a cost volume points at, read off directly: the soft-argmax
    ``Σ_d softmax(τ·c)_d · d`` over the ``(2r + 1)²`` displacements ``d`` of
    :func:`layers.cost_volume` (pixels of the level), times a learned gain per decoded level
    (:data:`READOUT_GAIN_SCALE` times its parameter). The gains start at 0, so an untrained
    network still returns the gyro field; the gain's gradient is the loss's slope along the
    read-off displacement. Meant to spare the estimator learning from nothing how to turn a
    correlation peak into a flow; measured, it did not help the shift probe on top of the local
    contrast input (docs/network.md, "Where the gyro field's error is, and matching from the
    local contrast"), so the presets leave it off. The temperature ``τ`` (shared, learned in log
    space) starts at :data:`READOUT_TEMPERATURE`. Exports as Softmax, Mul and ReduceSum."""

    def __init__(self, search_range: int, levels: int):
        super().__init__()
        r = search_range
        offsets = torch.arange(-r, r + 1, dtype=torch.float32)
        dy, dx = torch.meshgrid(offsets, offsets, indexing="ij")  # row-major, dy outer (cost_volume)
        self.register_buffer("dx", dx.reshape(1, -1, 1, 1).clone())
        self.register_buffer("dy", dy.reshape(1, -1, 1, 1).clone())
        self.log_temperature = nn.Parameter(torch.tensor(float(np.log(READOUT_TEMPERATURE))))
        self.gain = nn.Parameter(torch.zeros(levels))

    def forward(self, cost: torch.Tensor, level: int) -> torch.Tensor:
        p = torch.softmax(cost * self.log_temperature.exp(), dim=1)
        d = torch.cat([(p * self.dx).sum(dim=1, keepdim=True), (p * self.dy).sum(dim=1, keepdim=True)], dim=1)
        return READOUT_GAIN_SCALE * self.gain[level] * d


MAP_EVIDENCE_CHANNELS = 9
"""Channels of the fusion map's evidence (``map_evidence``): the cost volume of range 1 under the
gyro field's warp."""

READOUT_GAIN_SCALE = 20.0
"""The gain is this times its parameter, so that an optimiser's steps of about ``lr`` per step
(Adam's) take it to 1 in tens of steps, not thousands."""

READOUT_TEMPERATURE = 10.0
"""Initial ``τ`` of :class:`CostReadout`: the cost volume's values are correlations of features
normalised to unit RMS (about 1 at a match), so 10 makes a clear peak dominate its neighbours."""


class SelfGuidedUpsampling(nn.Module):
    """UPFlow's self-guided upsampling, reduced: the bilinear ×2 flow is resampled by a learned
    interpolation flow and blended with itself by a learned mask, from the finer level's
    features; starts as plain bilinear upsampling."""

    def __init__(self, channels: int, act: str, head_gain: float):
        super().__init__()
        self.net = Stack(channels + 2, (32, 16), 3, act, dense=False, last_gain=head_gain)

    def forward(self, flow: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        up = resize_flow(flow, features.shape[-2:])
        out = self.net(torch.cat([features, up], dim=1))
        interp, mask = out[:, 0:2], torch.sigmoid(out[:, 2:3])
        return mask * warp(up, interp) + (1 - mask) * up


class SelfGuidedFusion(nn.Module):
    """SGF of one level (see the module docs); returns the blended flow, the fusion map and the
    fused flow before the blend."""

    def __init__(self, cfg: NetConfig, floor: float, act: str):
        super().__init__()
        c = cfg.decoder_channels
        self.floor = float(floor)
        self.cost_normalisation = cfg.cost_normalisation
        # The map's own evidence of where the gyro field is wrong: the feature correlation under
        # the gyro field's warp at the nine nearest displacements (off: the released inputs).
        self.evidence = MAP_EVIDENCE_CHANNELS if cfg.map_evidence else 0
        self.fusion = Stack(4, cfg.fusion_block, 2, act, dense=True, last_gain=cfg.head_gain)
        self.map = Stack(2 * c + self.evidence, cfg.map_block, 1, act, dense=True, last_gain=cfg.map_gain)

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        # Weights from before the evidence input read it with zero weights, so they give what they
        # gave. The map block is dense: every layer sees the block's input first, the evidence
        # after the two feature maps.
        if self.evidence:
            start = self.map.layers[0][0].weight.shape[1] - self.evidence
            owned = {f"map.layers.{k}.0.weight": layer[0].weight for k, layer in enumerate(self.map.layers)}
            owned["map.last.weight"] = self.map.last.weight
            for name, own in owned.items():
                stored = state_dict.get(prefix + name)
                if stored is not None and stored.shape[1] + self.evidence == own.shape[1]:
                    zeros = stored.new_zeros(stored.shape[0], self.evidence, *stored.shape[2:])
                    state_dict[prefix + name] = torch.cat([stored[:, :start], zeros, stored[:, start:]], dim=1)
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def forward(self, flow, gyro, fa, fb):
        fused = flow + self.fusion(torch.cat([flow, gyro], dim=1))
        fbw = warp(fb, gyro)
        seen = [fa, fbw]
        if self.evidence:
            seen.append(cost_volume(fa, fbw, 1, self.cost_normalisation))
        h = self.map(torch.cat(seen, dim=1))
        m = self.floor + (1.0 - self.floor) * torch.sigmoid(h)
        return m * fused + (1.0 - m) * gyro, m, fused


class HomographyDecoder(nn.Module):
    """HD: refined background mask, masked features, subspace projection, 8 basis weights."""

    def __init__(self, cfg: NetConfig, act: str):
        super().__init__()
        c = cfg.decoder_channels
        self.refine_gain = cfg.hd_mask_refine
        self.gain = cfg.hd_gain
        self.free_mask = cfg.hd_mask == "free"
        self.refine = Stack(2 * c + 1, (32, 16), 1, act, dense=False, last_gain=1.0)
        self.features = conv(2 * c + 2, 32, act, kernel=1)
        # The decoder's residual over the gyro field at this level, a linear 1×1 map added to the
        # features (zero at the start: a network loaded without it gives what it gave before).
        # Without it the decoder must find the camera's motion from the features alone, and a
        # supervised HD does not learn a constant offset (docs/network.md, "The HD's input").
        self.motion = nn.Conv2d(2, 32, 1) if cfg.hd_flow_input else None
        self.zero_motion()
        self.maps = nn.Conv2d(32, cfg.hd_rank, 1)
        self.head = nn.Sequential(conv(32, 32, act, stride=2), conv(32, 32, act, stride=2))
        self.weights = nn.Linear(32, homography.BASES)
        with torch.no_grad():
            self.weights.weight.zero_()
            self.weights.bias.zero_()
        h, w = cfg.input_size
        level_div = 2 ** (cfg.levels - cfg.hd_level)
        self.scale = homography.basis_scale(cfg.input_size)
        t = homography.orthonormalising_transform(h // level_div, w // level_div, self.scale / level_div)
        # Derived from the input size, never learned: not saved, and a checkpoint's copy (written
        # before it was left out, perhaps at another input size) is not loaded over it.
        self.register_buffer("transform", torch.tensor(t, dtype=torch.float32), persistent=False)

    def zero_motion(self) -> None:
        """The residual's map at zero (a convolution, which a network's initialisation redraws)."""
        if self.motion is not None:
            with torch.no_grad():
                self.motion.weight.zero_()
                self.motion.bias.zero_()

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        state_dict.pop(prefix + "transform", None)
        # Weights from before the residual input start it at zero.
        if self.motion is not None:
            for name, value in self.motion.state_dict().items():
                state_dict.setdefault(prefix + "motion." + name, value.clone())
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def forward(self, fa, fb, gyro, fusion_map, residual=None):
        """The coefficients (N, 8) and the background mask; ``residual`` (with ``hd_flow_input``)
        is the decoder's flow over ``gyro`` at this level, in input pixels."""
        fbw = warp(fb, gyro)
        if self.free_mask:
            # Its own mask from the features, open at the start (sigmoid(3) = 0.95).
            mask = torch.sigmoid(3.0 + self.refine(torch.cat([fa, fbw, torch.ones_like(fusion_map)], dim=1)))
        else:
            background = 1.0 - fusion_map
            delta = torch.tanh(self.refine(torch.cat([fa * background, fbw * background, background], dim=1)))
            mask = torch.clamp(background + self.refine_gain * delta, 0.0, 1.0)
        x = self.features(torch.cat([fa, fbw, gyro], dim=1))
        if self.motion is not None:
            x = x + self.motion(residual)
        x = x * mask
        n, c, h, w = x.shape
        flat = x.reshape(n, c, h * w)
        maps = self.maps(x).reshape(n, -1, h * w)
        projected = homography.gram_schmidt_projection(flat, maps).reshape(n, c, h, w)
        pooled = self.head(projected).mean(dim=(2, 3))
        weights = self.weights(pooled)
        if self.gain != 1.0:
            weights = weights * self.gain
        return torch.matmul(weights, self.transform), mask

    def field(self, coeffs: torch.Tensor, height: int, width: int, level_div: float) -> torch.Tensor:
        """The homography residual ``Σ a_j b_j`` at a grid of ``height × width`` pixels of size
        ``level_div`` input pixels, in that grid's pixels."""
        return homography.coefficient_field(coeffs, height, width, self.scale / level_div)


WEIGHT_INITS = ("he", "pytorch")
"""How :class:`GyroFlowPlus` draws its convolutions: ``he`` (He's normal initialisation,
:func:`layers.he_initialise`; the default) or ``pytorch`` (PyTorch's default,
what the shipped weights were trained from). The zero-start last layers are zero either way."""


class GyroFlowPlus(nn.Module):
    """The network; ``forward(frame_a, frame_b, gyro_field) -> Outputs``. ``weight_init`` is one
    of :data:`WEIGHT_INITS` (it only matters for training from scratch)."""

    def __init__(self, cfg: NetConfig, weight_init: str = "he"):
        super().__init__()
        if weight_init not in WEIGHT_INITS:
            raise ValueError(f"unknown weight_init {weight_init!r} ({', '.join(WEIGHT_INITS)})")
        cfg.validate()
        self.cfg = cfg
        act = cfg.extra.get("activation", "relu" if cfg.name == "mobile" else "leaky")
        self.activation = act
        c = cfg.decoder_channels
        self.encoder = Encoder(cfg.encoder, act)
        # 1×1 reductions of the decoded levels (coarse → fine: encoder levels L … 2).
        decoded = list(reversed(cfg.encoder[1:]))
        self.reduce = nn.ModuleList([conv(ch, c, act, kernel=1) for ch in decoded])
        cv = (2 * cfg.search_range + 1) ** 2
        def estimator():
            return Stack(c + cv + 2, cfg.estimator, 2, act, dense=cfg.dense_estimator, last_gain=cfg.head_gain)

        # One shared estimator keeps its old name, so that older checkpoints load.
        if cfg.shared_estimator:
            self.estimator = estimator()
        else:
            self.estimators = nn.ModuleList([estimator() for _ in range(cfg.decoded_levels)])
        self.context = Stack(c + 2, cfg.context, 2, act, dense=False, last_gain=cfg.head_gain, dilations=cfg.context_dilations)
        self.sgf = nn.ModuleList([SelfGuidedFusion(cfg, s, act) for s in cfg.fused_floor])
        self.upsample = (
            nn.ModuleList([SelfGuidedUpsampling(c, act, cfg.head_gain) for _ in range(cfg.decoded_levels - 1)])
            if cfg.self_guided_upsampling
            else None
        )
        self.hd = HomographyDecoder(cfg, act)
        self.readout = CostReadout(cfg.search_range, cfg.decoded_levels) if cfg.cost_readout else None
        step = LearnedRegistration if cfg.hd_solver_learned else Registration
        self.registration = step(cfg.input_size, cfg.hd_solver_trust_px) if cfg.hd_solver else None
        self.motion_search = MotionSearch(cfg.input_size) if cfg.motion_search else None
        if weight_init == "he":
            he_initialise(self, act)
            for module in self.modules():
                if isinstance(module, Stack):
                    module.scale_last()
            self.hd.zero_motion()
            if isinstance(self.registration, LearnedRegistration):
                self.registration.start_neutral()

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        # A learned registration step's weights, loaded into a network built without it (say with
        # ``hd_solver=false`` to see the learned head alone), are left out, as the step is.
        if not isinstance(self.registration, LearnedRegistration):
            for key in [k for k in state_dict if k.startswith(prefix + "registration.")]:
                del state_dict[key]
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def forward(self, frame_a: torch.Tensor, frame_b: torch.Tensor, gyro_field: torch.Tensor) -> Outputs:
        cfg = self.cfg
        height, width = frame_a.shape[-2:]
        seen_a, seen_b = frame_a, frame_b
        if cfg.input_normalisation == "local":
            seen_a, seen_b = local_contrast(frame_a), local_contrast(frame_b)
        pyr_a, pyr_b = self.encoder(seen_a), self.encoder(seen_b)
        levels = []
        residual = None
        coeffs = gyro_field.new_zeros(gyro_field.shape[0], homography.BASES)
        use_homography = False
        fusion_map = None
        for i in range(cfg.decoded_levels):
            enc_index = cfg.levels - 1 - i
            fa = self.reduce[i](pyr_a[enc_index])
            fb = self.reduce[i](pyr_b[enc_index])
            size = fa.shape[-2:]
            div = height / size[0]
            gyro = resize_flow(gyro_field, size)
            if use_homography:
                gyro = gyro + self.hd.field(coeffs, size[0], size[1], div)
            # The coarse-to-fine state is the residual over the gyro field (the gyro field of this
            # level plus the upsampled residual of the coarser one; the coarsest starts at 0), or
            # with state "flow" the flow itself.
            if residual is None:
                flow = gyro
            else:
                base = gyro if cfg.state == "residual" else 0.0
                carried = residual if cfg.state == "residual" else flow
                up = self.upsample[i - 1](carried, fa) if self.upsample is not None else resize_flow(carried, size)
                flow = base + up
            raw_cost = cost_volume(fa, warp(fb, flow), cfg.search_range, cfg.cost_normalisation)
            cost = torch.nn.functional.leaky_relu(raw_cost, 0.1)
            estimator = self.estimator if cfg.shared_estimator else self.estimators[i]
            step = estimator(torch.cat([fa, cost, flow], dim=1))
            if self.readout is not None:
                step = step + self.readout(raw_cost, i)
            flow = flow + step
            if i == cfg.decoded_levels - 1:
                flow = flow + self.context(torch.cat([fa, flow], dim=1))
            if cfg.sgf:
                flow, fusion_map, proposal = self.sgf[i](flow, gyro, fa, fb)
            else:
                fusion_map, proposal = torch.ones_like(flow[:, :1]), flow
            residual = flow - gyro
            if i == cfg.hd_level:
                if cfg.hd:
                    coeffs, _ = self.hd(fa, fb, gyro, fusion_map, residual * div)
                if isinstance(self.registration, LearnedRegistration):
                    coeffs = self.registration(frame_a, frame_b, gyro_field, coeffs)
                elif self.registration is not None:
                    with torch.no_grad():
                        solved = self.registration(frame_a, frame_b, gyro_field, coeffs.detach())
                    coeffs = coeffs + (solved - coeffs.detach())
                if cfg.hd_rebase and cfg.state == "residual":
                    residual = residual - self.hd.field(coeffs, size[0], size[1], div)
                use_homography = True
            levels.append(flow)
        quarter = flow.shape[-2:]
        full_flow = gyro_field + resize_flow(flow - resize_flow(gyro_field, quarter), (height, width))
        full_proposal = gyro_field + resize_flow(proposal - resize_flow(gyro_field, quarter), (height, width))
        network_flow = full_flow
        if self.motion_search is not None:
            # No weights: its correction is detached, the gradient reaches the network's flow.
            with torch.no_grad():
                searched, _ = self.motion_search(frame_a, frame_b, full_flow.detach())
            full_flow = full_flow + (searched - full_flow.detach())
        homography_field = gyro_field + self.hd.field(coeffs, height, width, 1.0)
        return Outputs(
            flow=full_flow,
            network_flow=network_flow,
            fusion_map=resize(fusion_map, (height, width)),
            homography_field=homography_field,
            levels=levels,
            coefficients=coeffs,
            proposal=full_proposal,
        )


def split_outputs(out: Outputs, n: int) -> tuple[Outputs, Outputs]:
    """The first ``n`` items of a batch and the rest, as two :class:`Outputs`."""

    def part(sl):
        return Outputs(
            flow=out.flow[sl],
            network_flow=out.network_flow[sl],
            fusion_map=out.fusion_map[sl],
            homography_field=out.homography_field[sl],
            levels=[x[sl] for x in out.levels],
            coefficients=out.coefficients[sl],
            proposal=None if out.proposal is None else out.proposal[sl],
        )

    return part(slice(0, n)), part(slice(n, None))


class ExportWrapper(nn.Module):
    """The inference graph for ONNX: ``(frame_a, frame_b, gyro_field) -> (flow, fusion_map,
    homography_field, network_flow)``."""

    def __init__(self, net: GyroFlowPlus):
        super().__init__()
        self.net = net

    def forward(self, frame_a, frame_b, gyro_field):
        out = self.net(frame_a, frame_b, gyro_field)
        return out.flow, out.fusion_map, out.homography_field, out.network_flow


def parameter_count(net: nn.Module) -> int:
    """Number of trainable parameters."""
    return int(sum(p.numel() for p in net.parameters() if p.requires_grad))


def untrained_is_gyro(net: GyroFlowPlus, seed: int = 0) -> float:
    """Max |flow − gyro| of a network on random inputs with its registration step and motion
    search (which have no weights and move the flow wherever the frames say) left out: 0 for a
    freshly built one with ``head_gain`` 0 (its last layers start at zero), what the tests check."""
    torch.manual_seed(seed)
    h, w = net.cfg.input_size
    a, b = torch.rand(1, 3, h, w), torch.rand(1, 3, h, w)
    g = torch.randn(1, 2, h, w)
    step, net.registration = net.registration, None
    search, net.motion_search = net.motion_search, None
    try:
        with torch.no_grad():
            out = net(a, b, g)
    finally:
        net.registration = step
        net.motion_search = search
    return float(np.abs((out.flow - g).numpy()).max())
