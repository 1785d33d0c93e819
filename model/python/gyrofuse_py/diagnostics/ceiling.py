"""``python -m gyrofuse_py loss-ceiling``: how far the unsupervised loss itself can take the flow.

No network: for each pair of a ``gyrofuse synth`` folder, a residual over the gyro field is fitted
directly to that pair by gradient descent on the training loss (the photometric L1 + SSIM term of
:mod:`~gyrofuse_py.training.losses`, relative to the gyro field's own as with ``--loss normalised``,
plus the edge-aware smoothness of the residual; ``--term census`` fits the census loss instead),
at the network's input size and with the residual at 1/4 of it, as the network's finest level. The fitted flow is then scored against the
ground truth at frame size, next to the gyro field.

What it tells: a network trained on this loss can at best learn what the loss rewards. Where the
fit lowers the loss but raises the AEPE (sensor noise, snowflakes), the loss is not aligned with
the ground truth, and no amount of training makes the network beat the gyro field there. Where the
fit lowers the AEPE, the images carry the correction and the question is the network's training.
The fit is a local descent from the gyro field: it does not find large displacements (fast
movers) that a cost volume could, so it is a ceiling for the sub-pixel corrections only.

Ground truth is read only to score the fit, never by the fit.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..flo import read_flo
from ..net.layers import in_view, resize_flow, warp
from ..training.data import flow_to_tensor, gyro_fields, preprocess, read_rgb, select, to_frame_flow
from ..training.losses import DATA_TERMS, LossWeights, photometric, smoothness
from ..training.losses import data_term as loss_data_term
from ..training.predict import aepe, read_mask


@dataclass(frozen=True)
class FitSettings:
    """The per-pair fit: ``steps`` Adam steps of ``lr`` px (at 1/4 of the input) on the residual,
    smoothness weight ``smooth`` in units of the gyro field's data term (``term``)."""

    steps: int = 150
    lr: float = 0.05
    smooth: float = 200.0
    smooth_alpha: float = 10.0
    floor: float = 1e-3
    term: str = "l1-ssim"
    """The data term fitted: ``l1-ssim`` (the photometric loss) or ``census`` (the census loss)."""

    def data_term(self, a: torch.Tensor, b_warped: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return loss_data_term(a, b_warped, mask, LossWeights(data=self.term))


def fit_residual(a: torch.Tensor, b: torch.Tensor, gyro: torch.Tensor, settings: FitSettings) -> torch.Tensor:
    """The flow ``gyro + residual`` (1, 2, H, W) that minimises the data term of warping ``b``
    onto ``a``, relative to the gyro field's, plus the residual's smoothness, the residual living
    at 1/4 of (H, W)."""
    h, wd = a.shape[-2:]
    with torch.no_grad():
        scale = float(settings.data_term(a, warp(b, gyro), in_view(gyro))) + settings.floor
    residual = torch.zeros(1, 2, h // 4, wd // 4, requires_grad=True)
    opt = torch.optim.Adam([residual], lr=settings.lr)
    for _ in range(settings.steps):
        flow = gyro + resize_flow(residual, (h, wd))
        loss = settings.data_term(a, warp(b, flow), in_view(flow).detach()) / scale
        loss = loss + settings.smooth * smoothness(residual, a, settings.smooth_alpha)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return gyro + resize_flow(residual, (h, wd))


def evaluate(data: str | Path, split: str, mode: str, size: tuple[int, int], settings: FitSettings, limit: int | None = None, progress=None) -> list[dict]:
    """One row per pair: category, AEPE (frame size) of the gyro field and of the fit, and the
    photometric loss (input size) of the gyro field, the ground truth and the fit."""
    w = LossWeights()
    rows = []
    samples = select(data, split, limit)
    fields = gyro_fields(samples, mode)
    for s, gyro, _ in fields if progress is None else progress(fields, total=len(samples)):
        a, b, g = preprocess(read_rgb(s.folder / "img1.png"), read_rgb(s.folder / "img2.png"), gyro, size)
        truth = read_flo(s.folder / "flow.flo")
        valid = read_mask(s.folder / "valid.png")
        fitted = fit_residual(a, b, g, settings)
        truth_in = resize_flow(flow_to_tensor(truth), size)
        with torch.no_grad():
            losses = {name: float(photometric(a, warp(b, f), in_view(f), w)) for name, f in (("gyro", g), ("truth", truth_in), ("fit", fitted))}
        rows.append({
            "sample": s.name,
            "category": s.category,
            "aepe_gyro": aepe(gyro, truth, valid),
            "aepe_fit": aepe(to_frame_flow(fitted, g, gyro), truth, valid),
            **{f"loss_{k}": v for k, v in losses.items()},
        })
    return rows


def summary(rows: list[dict]) -> dict:
    """Means per category and ``Avg`` (mean of the category means, as the benchmark)."""
    keys = ("aepe_gyro", "aepe_fit", "loss_gyro", "loss_truth", "loss_fit")
    cats = sorted({r["category"] for r in rows})
    out = {c: {k: float(np.mean([r[k] for r in rows if r["category"] == c])) for k in keys} for c in cats}
    for c in cats:
        out[c]["pairs"] = sum(r["category"] == c for r in rows)
    out["Avg"] = {k: float(np.mean([out[c][k] for c in cats])) for k in keys}
    out["Avg"]["pairs"] = len(rows)
    return out


def markdown(table: dict) -> str:
    """The summary as a Markdown table."""
    lines = [
        "| category | pairs | AEPE gyro | AEPE fit | change | loss gyro | loss truth | loss fit |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c, v in table.items():
        change = 100.0 * (v["aepe_fit"] / v["aepe_gyro"] - 1.0)
        lines.append(f"| {c} | {v['pairs']} | {v['aepe_gyro']:.3f} | {v['aepe_fit']:.3f} | {change:+.1f} % | "
                     f"{v['loss_gyro']:.4f} | {v['loss_truth']:.4f} | {v['loss_fit']:.4f} |")
    return "\n".join(lines) + "\n"


def build_parser() -> argparse.ArgumentParser:
    from ..training.train import parse_size

    p = argparse.ArgumentParser(prog="python -m gyrofuse_py loss-ceiling", description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True, help="a gyrofuse synth folder (with ground truth)")
    p.add_argument("--split", default="all")
    p.add_argument("--limit", type=int, help="only the first N samples")
    p.add_argument("--gyro-mode", default="slerp")
    p.add_argument("--input-size", type=parse_size, default=(288, 384), help="WIDTHxHEIGHT (default 384x288, the mobile size)")
    p.add_argument("--steps", type=int, default=FitSettings.steps)
    p.add_argument("--lr", type=float, default=FitSettings.lr)
    p.add_argument("--smooth", type=float, default=FitSettings.smooth)
    p.add_argument("--term", default=FitSettings.term, choices=DATA_TERMS, help="the data term fitted (the losses reported stay L1 + SSIM)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", help="write every row and the summary here")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    torch.set_num_threads(args.threads)
    settings = FitSettings(steps=args.steps, lr=args.lr, smooth=args.smooth, term=args.term)
    progress = None
    if not args.quiet:
        from tqdm import tqdm

        progress = lambda items, total: tqdm(items, total=total, desc="fitting", unit="pair")  # noqa: E731
    rows = evaluate(args.data, args.split, args.gyro_mode, args.input_size, settings, args.limit, progress)
    table = summary(rows)
    print(markdown(table), end="")
    if args.json:
        Path(args.json).write_text(json.dumps({"settings": vars(settings), "summary": table, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
