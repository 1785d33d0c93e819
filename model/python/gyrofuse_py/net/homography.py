"""Homographies in the network: the 8 motion bases of the homography decoder, the exportable
subspace projection, and the fit of one 3×3 homography to a dense homography field.

**Motion bases.** A small homography perturbation moves pixel ``p`` by a field in the span of 8
polynomial fields of the normalised coordinates ``x̂ = (x − cx)/s, ŷ = (y − cy)/s`` (``s`` =
half the larger side of the network's input size, so the bases mean the same on a crop):
translation ``(1, 0), (0, 1)``; affine ``(x̂, 0), (0, ŷ), (ŷ, 0), (0, x̂)``; perspective
``(x̂², x̂ŷ), (x̂ŷ, ŷ²)``. As in BasesHomo they are orthonormalised (QR over the pixels of the
decoder's level at the input size); the network predicts 8 weights on the orthonormal bases, and
``a = w @ T`` gives the polynomial coefficients, so the field is cheap to evaluate at any size.

**Subspace projection.** BasesHomo's low-rank block projects the features ``X`` (C × N pixels)
onto the row space of ``k`` learned maps ``V`` (k × N): ``X Vᵀ (V Vᵀ)⁻¹ V``. tract has no
``Inverse`` op, so the graph uses ``X Qᵀ Q`` with ``Q`` the Gram–Schmidt orthonormalisation of
``V``'s rows, which is the same projector; :func:`projection_with_inverse` is the original form,
kept for the test that measures the two agree.
"""

from __future__ import annotations

import numpy as np
import torch

BASES = 8
"""Number of motion bases."""


def basis_scale(input_size: tuple[int, int]) -> float:
    """``s``: half the larger side of the network's input size, px."""
    return max(input_size) / 2.0


def raw_bases(height: int, width: int, scale: float) -> np.ndarray:
    """``(8, 2, H, W)`` float64: the 8 polynomial fields (in units of ``s``) on an H×W grid."""
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    x = (xs - (width - 1) / 2.0) / scale
    y = (ys - (height - 1) / 2.0) / scale
    one, zero = np.ones_like(x), np.zeros_like(x)
    fields = [
        (one, zero), (zero, one),
        (x, zero), (zero, y), (y, zero), (zero, x),
        (x * x, x * y), (x * y, y * y),
    ]
    return np.stack([np.stack(f) for f in fields])


def orthonormalising_transform(height: int, width: int, scale: float) -> np.ndarray:
    """``T`` (8 × 8) with ``T @ raw`` orthonormal over the H×W pixels (QR of the flattened
    bases)."""
    raw = raw_bases(height, width, scale).reshape(BASES, -1)
    q, r = np.linalg.qr(raw.T)
    # q = raw.T @ inv(r): row i of q.T is sum_j inv(r)[j, i] raw_j.
    return np.linalg.inv(r).T


def normalised_coordinates(height: int, width: int, scale: float, dtype=torch.float32, device=None):
    """``(x̂, ŷ)``: the 1-D normalised coordinates ``(x − cx)/s`` of the ``width`` columns and
    ``(y − cy)/s`` of the ``height`` rows of a grid centred on itself."""
    xs = (torch.arange(width, dtype=dtype, device=device) - (width - 1) / 2.0) / scale
    ys = (torch.arange(height, dtype=dtype, device=device) - (height - 1) / 2.0) / scale
    return xs, ys


def coefficient_field(coeffs: torch.Tensor, height: int, width: int, scale: float) -> torch.Tensor:
    """``(N, 2, H, W)`` px: ``s · Σ a_j b_j`` for polynomial coefficients ``coeffs`` (N, 8)."""
    xs, ys = normalised_coordinates(height, width, scale, coeffs.dtype, coeffs.device)
    x = xs.view(1, 1, width)
    y = ys.view(1, height, 1)
    a = [coeffs[:, j].view(-1, 1, 1) for j in range(BASES)]
    dx = a[0] + a[2] * x + a[4] * y + a[6] * x * x + a[7] * x * y
    dy = a[1] + a[3] * y + a[5] * x + a[6] * x * y + a[7] * y * y
    return torch.stack([dx, dy], dim=1) * scale


def gram_schmidt_projection(features: torch.Tensor, maps: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """``X Qᵀ Q``: ``features`` (N, C, P) projected onto the row space of ``maps`` (N, k, P), with
    ``Q`` the rows of ``maps`` orthonormalised by modified Gram–Schmidt (k fixed steps)."""
    rows = []
    for i in range(maps.shape[1]):
        v = maps[:, i : i + 1, :]
        for q in rows:
            v = v - (v * q).sum(dim=2, keepdim=True) * q
        v = v / torch.sqrt((v * v).sum(dim=2, keepdim=True) + eps)
        rows.append(v)
    q = torch.cat(rows, dim=1)
    return torch.matmul(torch.matmul(features, q.transpose(1, 2)), q)


def projection_with_inverse(features: torch.Tensor, maps: torch.Tensor) -> torch.Tensor:
    """``X Vᵀ (V Vᵀ)⁻¹ V``, BasesHomo's form (not exportable to tract: ``torch.linalg.inv``)."""
    gram = torch.matmul(maps, maps.transpose(1, 2))
    return torch.matmul(torch.matmul(torch.matmul(features, maps.transpose(1, 2)), torch.linalg.inv(gram)), maps)


def fit_homography(field: np.ndarray, step: int = 8, rows: slice | None = None) -> np.ndarray:
    """The 3×3 homography (row-major, ``h[2,2] = 1``) that best maps ``p`` to ``p + field(p)``
    over a grid of every ``step``-th pixel (normalised DLT, least squares). ``field`` is
    ``(H, W, 2)`` px. ``rows`` limits the fit to a band of rows (e.g. the upper half, where the
    released code measures homography error)."""
    h, w = field.shape[:2]
    ys, xs = np.mgrid[0:h:step, 0:w:step]
    if rows is not None:
        keep = (ys >= (rows.start or 0)) & (ys < (rows.stop or h))
        ys, xs = ys[keep], xs[keep]
    xs = xs.ravel().astype(np.float64)
    ys = ys.ravel().astype(np.float64)
    u = field[ys.astype(int), xs.astype(int), 0].astype(np.float64)
    v = field[ys.astype(int), xs.astype(int), 1].astype(np.float64)
    src = np.stack([xs, ys], 1)
    dst = np.stack([xs + u, ys + v], 1)
    ts, td = _normaliser(src), _normaliser(dst)
    s = _apply(ts, src)
    d = _apply(td, dst)
    n = len(s)
    a = np.zeros((2 * n, 9))
    a[0::2, 0:2], a[0::2, 2] = s, 1
    a[0::2, 6:8], a[0::2, 8] = -d[:, 0:1] * s, -d[:, 0]
    a[1::2, 3:5], a[1::2, 5] = s, 1
    a[1::2, 6:8], a[1::2, 8] = -d[:, 1:2] * s, -d[:, 1]
    _, _, vt = np.linalg.svd(a, full_matrices=False)
    hn = vt[-1].reshape(3, 3)
    hmat = np.linalg.inv(td) @ hn @ ts
    return hmat / hmat[2, 2]


def _normaliser(points: np.ndarray) -> np.ndarray:
    centre = points.mean(0)
    spread = np.sqrt(((points - centre) ** 2).sum(1)).mean() / np.sqrt(2.0)
    k = 1.0 / max(spread, 1e-12)
    return np.array([[k, 0, -k * centre[0]], [0, k, -k * centre[1]], [0, 0, 1]])


def _apply(t: np.ndarray, points: np.ndarray) -> np.ndarray:
    hom = np.concatenate([points, np.ones((len(points), 1))], 1) @ t.T
    return hom[:, :2] / hom[:, 2:3]
