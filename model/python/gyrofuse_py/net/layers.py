"""Building blocks shared by the network and the losses: convolutions, backward warping by a
flow, the normalised cost volume, resizing of images and flows. Every operation here exports to
ONNX opset 17 with ops tract runs (Conv, GridSample or GatherElements, Resize, Pad, Slice, Mul,
ReduceMean, Concat).
"""

from __future__ import annotations

import contextlib

import torch
import torch.nn.functional as F
from torch import nn


LEAKY_SLOPE = 0.1
"""Negative slope of the ``leaky`` activation."""


def activation(name: str) -> nn.Module:
    """``relu`` or ``leaky`` (LeakyReLU 0.1, the authors'). The mobile size uses ReLU: quantized
    with onnxruntime's tools a Conv + ReLU becomes one ``QLinearConv`` (the ReLU folds into the
    output range), while Conv + LeakyReLU leaves a ``QLinearLeakyRelu`` that tract cannot run."""
    if name == "relu":
        return nn.ReLU(inplace=False)
    if name == "leaky":
        return nn.LeakyReLU(LEAKY_SLOPE, inplace=False)
    raise ValueError(f"unknown activation {name!r} (relu, leaky)")


def conv(cin: int, cout: int, act: str | None, stride: int = 1, dilation: int = 1, kernel: int = 3) -> nn.Module:
    """A ``kernel × kernel`` convolution with 'same' padding, followed by ``act`` unless ``None``."""
    pad = dilation * (kernel - 1) // 2
    layer = nn.Conv2d(cin, cout, kernel, stride=stride, padding=pad, dilation=dilation)
    return layer if act is None else nn.Sequential(layer, activation(act))


def he_initialise(net: nn.Module, act: str) -> None:
    """Every ``Conv2d`` of ``net`` drawn from He's normal initialisation (fan-in, the gain of
    ``act``), bias 0 — what PWC-Net implementations use (e.g. mmflow's PWC-Net config: Kaiming,
    fan-in, leaky ReLU, bias 0). PyTorch's default (uniform, std ``1/sqrt(3·fan_in)``) shrinks a
    signal about 2.4× per ReLU layer; from it the network learned nothing of a constant shift of
    value noise in 300 supervised steps, where from He's it got to 0.38 of the identity's error
    (docs/network.md, "Initialisation")."""
    slope = LEAKY_SLOPE if act == "leaky" else 0.0
    for module in net.modules():
        if isinstance(module, nn.Conv2d):
            nn.init.kaiming_normal_(module.weight, a=slope, mode="fan_in", nonlinearity="leaky_relu")
            if module.bias is not None:
                nn.init.zeros_(module.bias)


def pixel_grid(height: int, width: int, device=None, dtype=torch.float32) -> torch.Tensor:
    """``(1, 2, H, W)``: channel 0 = x, 1 = y of every pixel centre (0 … W−1, 0 … H−1)."""
    ys = torch.arange(height, device=device, dtype=dtype).view(1, 1, height, 1).expand(1, 1, height, width)
    xs = torch.arange(width, device=device, dtype=dtype).view(1, 1, 1, width).expand(1, 1, height, width)
    return torch.cat([xs, ys], dim=1)


_GATHER_WARP = False
"""Whether :func:`warp` uses :func:`warp_by_gather` (set by :func:`gather_warp`, for export)."""


@contextlib.contextmanager
def gather_warp():
    """Within the block :func:`warp` is :func:`warp_by_gather`: the export uses it, since
    tract 0.23's GridSample took 74 % of the mobile network's time (469 of 639 ms on one
    core) where four GatherElements take a few ms (docs/runtime.md#speed)."""
    global _GATHER_WARP
    before, _GATHER_WARP = _GATHER_WARP, True
    try:
        yield
    finally:
        _GATHER_WARP = before


def warp(image: torch.Tensor, flow: torch.Tensor) -> torch.Tensor:
    """Backward warp: ``out(p) = image(p + flow(p))``, bilinear, zero outside.

    With ``image`` = frame b and ``flow`` the forward flow a → b, the result is frame b seen
    from frame a. Same shape as ``image``; ``flow`` is ``(N, 2, H, W)`` in pixels. PyTorch's
    ``grid_sample`` (``align_corners=True``), or inside :func:`gather_warp` the same sampling
    by :func:`warp_by_gather`.
    """
    if _GATHER_WARP:
        return warp_by_gather(image, flow)
    _, _, h, w = image.shape
    pos = pixel_grid(h, w, image.device, image.dtype) + flow
    gx = pos[:, 0:1] * (2.0 / max(w - 1, 1)) - 1.0
    gy = pos[:, 1:2] * (2.0 / max(h - 1, 1)) - 1.0
    grid = torch.cat([gx, gy], dim=1).permute(0, 2, 3, 1)
    return F.grid_sample(image, grid, mode="bilinear", padding_mode="zeros", align_corners=True)


def landing(flow: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(x, y)``, each ``(N, 1, H, W)``: where ``p + flow(p)`` lands, the pixel coordinates a
    broadcast row and column (no frame-size constant in an exported graph)."""
    _, _, h, w = flow.shape
    xs = torch.arange(w, device=flow.device, dtype=flow.dtype).view(1, 1, 1, w)
    ys = torch.arange(h, device=flow.device, dtype=flow.dtype).view(1, 1, h, 1)
    return xs + flow[:, 0:1], ys + flow[:, 1:2]


def warp_by_gather(image: torch.Tensor, flow: torch.Tensor) -> torch.Tensor:
    """:func:`warp` written as four gathers: the taps ``(⌊x⌋ + i, ⌊y⌋ + j)``, i, j ∈ {0, 1}, of
    ``(x, y) = p + flow(p)`` weighted bilinearly, a tap outside the image weighing 0 — what
    ``grid_sample(mode="bilinear", padding_mode="zeros", align_corners=True)`` computes, without
    its round trip through normalised coordinates (they agree to float rounding; tested).

    Written for tract's cost: the pixel coordinates are a row and a column broadcast (no
    frame-size constant in the graph), each axis's two taps are masked with two comparisons, and
    one gather reads all four taps from the image's 2×2 neighbourhoods stacked as channels
    (bordered with zeros), so one index is cast once (four indices, their casts and the Ands of
    their masks took 30 ms of a 290 ms run; int64 offsets added to one index, 2.4 ms each)."""
    n, c, h, w = image.shape
    x, y = landing(flow)
    x0, y0 = torch.floor(x), torch.floor(y)
    fx, fy = x - x0, y - y0
    wx = (torch.where((x0 >= 0) & (x0 <= w - 1), 1 - fx, 0.0), torch.where((x0 >= -1) & (x0 <= w - 2), fx, 0.0))
    wy = (torch.where((y0 >= 0) & (y0 <= h - 1), 1 - fy, 0.0), torch.where((y0 >= -1) & (y0 <= h - 2), fy, 0.0))
    taps = ((0, 0), (1, 0), (0, 1), (1, 1))
    padded = F.pad(image, (1, 1, 1, 1))
    # Channel block k of `corners` at (i, j) is the bordered image at (i + dy_k, j + dx_k).
    corners = torch.cat([padded[..., dy : dy + h + 1, dx : dx + w + 1] for dx, dy in taps], dim=1)
    corners = corners.reshape(n, 4 * c, (h + 1) * (w + 1))
    # Where some tap is inside, ⌊x⌋ is in [−1, w − 1]: clamped there, the index is in bounds and
    # the inside taps are the right pixels (the outside ones weigh 0).
    index = ((y0.clamp(-1, h - 1) + 1) * (w + 1) + (x0.clamp(-1, w - 1) + 1)).to(torch.int64).reshape(n, 1, h * w)
    # One image (the exported graph): ONNX Gather of the pixels, no index per channel.
    if n == 1:
        values = corners.index_select(2, index.reshape(-1))
    else:
        values = torch.gather(corners, 2, index.expand(n, 4 * c, h * w))
    values = values.reshape(n, 4, c, h * w)
    out = None
    for k, (dx, dy) in enumerate(taps):
        term = values[:, k] * (wx[dx] * wy[dy]).reshape(n, 1, h * w)
        out = term if out is None else out + term
    return out.reshape(n, c, h, w)


def in_view(flow: torch.Tensor) -> torch.Tensor:
    """``(N, 1, H, W)``: 1 where ``p + flow(p)`` (:func:`landing`) is inside the image, else 0."""
    _, _, h, w = flow.shape
    x, y = landing(flow)
    inside = (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)
    return inside.to(flow.dtype)


def resize(image: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Bilinear resize to ``(height, width)``, half-pixel centres (``align_corners=False``), no
    antialiasing: the resize the runtime (model/runtime/src/resize.rs) reproduces."""
    if tuple(image.shape[-2:]) == tuple(size):
        return image
    return F.interpolate(image, size=size, mode="bilinear", align_corners=False)


def resize_flow(flow: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """:func:`resize` with the values rescaled: x by the width ratio, y by the height ratio."""
    h, w = flow.shape[-2:]
    if (h, w) == tuple(size):
        return flow
    out = resize(flow, size)
    sx = size[1] / w
    sy = size[0] / h
    return torch.cat([out[:, 0:1] * sx, out[:, 1:2] * sy], dim=1)


def centre_features(f: torch.Tensor) -> torch.Tensor:
    """``f`` with each image's and channel's spatial mean removed."""
    return f - f.mean(dim=(2, 3), keepdim=True)


def normalise_features(f: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """Per image and channel: the spatial mean removed, then divided by the RMS over channels
    and space (UFlow's cost-volume normalisation)."""
    centred = centre_features(f)
    rms = torch.sqrt(centred.pow(2).mean(dim=(1, 2, 3), keepdim=True) + eps)
    return centred / rms


def normalise_pixels(f: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """Per image and channel the spatial mean removed, then every pixel's feature vector scaled
    to an RMS of 1 over its channels: the cost volume becomes the cosine similarity of the two
    vectors, so that a pixel's best match is not whichever neighbour has the strongest
    features."""
    centred = centre_features(f)
    return centred / torch.sqrt(centred.pow(2).mean(dim=1, keepdim=True) + eps)


COST_NORMALISATIONS = ("image", "pixel")
"""How :func:`cost_volume` normalises its features: ``image`` (:func:`normalise_features`, one
scale per image: UFlow's) or ``pixel`` (:func:`normalise_pixels`, one per pixel: a cosine
similarity). On the benchmark's frames the argmax of an untrained (He) network's 1/4-level cost
volume finds a known 2-cell shift at 12 % of the pixels with ``image`` and 60 % with ``pixel``
(90 % with :func:`local_contrast` on the input too); trained, it did not help the shift probe
(docs/network.md, "Where the gyro field's error is, and matching from the local contrast")."""


def cost_volume(f1: torch.Tensor, f2: torch.Tensor, search_range: int, normalisation: str = "image") -> torch.Tensor:
    """``(N, (2r+1)², H, W)``: the channel mean of ``f1(p)·f2(p + d)`` for every displacement
    ``d`` in ``[−r, r]²`` (row-major, dy outer), zero outside ``f2``. Inputs are normalised here,
    by ``normalisation`` (:data:`COST_NORMALISATIONS`)."""
    r = search_range
    if normalisation == "image":
        f1, f2 = normalise_features(f1), normalise_features(f2)
    elif normalisation == "pixel":
        f1, f2 = normalise_pixels(f1), normalise_pixels(f2)
    else:
        raise ValueError(f"unknown cost normalisation {normalisation!r} ({', '.join(COST_NORMALISATIONS)})")
    _, _, h, w = f1.shape
    padded = F.pad(f2, (r, r, r, r))
    planes = []
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            shifted = padded[:, :, dy : dy + h, dx : dx + w]
            planes.append((f1 * shifted).mean(dim=1, keepdim=True))
    return torch.cat(planes, dim=1)


LOCAL_CONTRAST_WINDOW = 9
"""Window of :func:`local_contrast`, input pixels (odd)."""

LOCAL_CONTRAST_FLOOR = 0.01
"""Standard deviation (of an image in ``[0, 1]``) below which :func:`local_contrast` stops
amplifying: about 2.5 grey levels of 8 bits."""


def local_contrast(image: torch.Tensor, window: int = LOCAL_CONTRAST_WINDOW, floor: float = LOCAL_CONTRAST_FLOOR) -> torch.Tensor:
    """Local contrast normalisation (Jarrett et al. 2009), per channel: ``v = x − box(x)``, then
    ``v / sqrt(box(v²) + floor²)``, with ``box`` the mean over a ``window × window`` box (the part
    of it inside the image): every region's texture at about unit contrast, whatever the light,
    fog or veil around it, as DIS and the census transform see their patches. The variance is
    taken of ``v``, not as ``box(x²) − box(x)²``, whose float32 cancellation on low-contrast
    frames made onnxruntime and PyTorch differ by 5·10⁻³ px at the output. Exports as
    AveragePool (``count_include_pad = 0``), Sub, Mul, Add, Sqrt, Div."""
    pad = window // 2
    image = image - image.mean(dim=(2, 3), keepdim=True)
    v = image - F.avg_pool2d(image, window, 1, pad, count_include_pad=False)
    power = F.avg_pool2d(v * v, window, 1, pad, count_include_pad=False)
    return v / torch.sqrt(power + floor * floor)


INPUT_NORMALISATIONS = ("none", "local")
"""What the encoder sees: the frames as they are (``none``, in ``[0, 1]``) or their
:func:`local_contrast` (``local``)."""


def avg_pool_to(image: torch.Tensor, level: int) -> torch.Tensor:
    """``image`` at 1/2^level by repeated 2×2 average pooling (images for the pyramid losses)."""
    for _ in range(level):
        image = F.avg_pool2d(image, 2)
    return image
