"""``python -m gyrofuse_py hd-alone``: can the homography decoder learn by itself?

The HD of a fresh network is trained apart from the rest: its inputs are made up (random
non-negative features for both frames, a small constant gyro field, a fusion map of 0.5 — the
mask half open — and, with ``hd_flow_input``, the decoder's residual set to the truth), and
its loss is its field's end-point error against a constant offset, uniform in ±3 px per axis
at a 128×96 input. Scored on 16 pairs the training never sees as the field's EPE over the
offset's length (1 = nothing learned). Inside the whole network the HD learns little of such
an offset (``brakes --task offset --loss hd``); this says whether the HD itself can, given
the evidence, and at which gain of its last layer (docs/network.md, "The homography decoder
does not learn").
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OMP_WAIT_POLICY", "ACTIVE")

import torch  # noqa: E402

from ..net.config import add_override_argument, preset  # noqa: E402
from ..net.model import GyroFlowPlus  # noqa: E402

SIZE = (96, 128)
"""The input size (height, width), px."""

OFFSET_PX = 3.0
"""The offset's bound per axis, px."""


def train_hd_alone(overrides: list[str], steps: int = 300, lr: float = 3e-4, seed: int = 0) -> dict:
    """Trains the HD of a fresh mobile network with ``overrides`` for ``steps`` Adam steps of
    batch 4; returns ``{"before": r, "after": r}``, ``r`` the held-out EPE over the offset."""
    torch.manual_seed(seed)
    cfg = preset("mobile", input_size=SIZE, overrides=["motion_search=false", "hd_solver=false", *overrides])
    hd = GyroFlowPlus(cfg, "he").hd
    level = 2 ** (cfg.levels - cfg.hd_level)
    h, w = SIZE[0] // level, SIZE[1] // level
    channels = cfg.decoder_channels

    def batch(n: int, gen: torch.Generator):
        fa = torch.randn(n, channels, h, w, generator=gen).relu()
        fb = torch.randn(n, channels, h, w, generator=gen).relu()
        gyro = (torch.randn(n, 2, 1, 1, generator=gen) * 0.2).expand(n, 2, h, w)
        offset = (torch.rand(n, 2, generator=gen) * 2 - 1) * OFFSET_PX
        residual = offset.view(n, 2, 1, 1).expand(n, 2, h, w).contiguous()
        return fa, fb, gyro, torch.full((n, 1, h, w), 0.5), residual, offset

    def error(inputs) -> tuple[torch.Tensor, torch.Tensor]:
        fa, fb, gyro, fusion_map, residual, offset = inputs
        coeffs, _ = hd(fa, fb, gyro, fusion_map, residual)
        field = hd.field(coeffs, SIZE[0], SIZE[1], 1.0)
        return (field - offset.view(-1, 2, 1, 1)).norm(dim=1).mean(), offset.norm(dim=1).mean()

    held_out = batch(16, torch.Generator().manual_seed(seed + 1000))

    def score() -> float:
        with torch.no_grad():
            epe, length = error(held_out)
        return float(epe / length)

    before = score()
    gen = torch.Generator().manual_seed(seed + 1)
    opt = torch.optim.Adam(hd.parameters(), lr=lr, betas=(0.9, 0.999), eps=1e-7)
    for _ in range(steps):
        epe, _ = error(batch(4, gen))
        opt.zero_grad(set_to_none=True)
        epe.backward()
        opt.step()
    return {"before": before, "after": score()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py hd-alone", description=__doc__.split("\n")[0])
    add_override_argument(p)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    scores = train_hd_alone(args.set, args.steps, args.lr, args.seed)
    print(f"{' '.join(args.set) or 'preset'}: EPE over the offset {scores['before']:.3f} -> {scores['after']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
