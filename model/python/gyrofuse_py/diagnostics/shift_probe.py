"""``python -m gyrofuse_py shift-probe``: a diagnosis, not a training recipe — can the network
learn to *match* at all, on the easiest supervised task there is?

Frame b is frame a moved by one constant shift per pair (uniform in ±``--max-shift`` input pixels
on each axis, ``b(p + d) = a(p)``, bilinear), the gyro field input is zero, and the network is
trained on the end-point error against that shift. Frame a is either value noise (uniform random
values on a grid of 4 px, bilinearly upsampled: texture everywhere) or, with ``--frames``, the
first frames of a ``gyrofuse synth`` folder at the network's input size (the benchmark's
content: uniform sky, walls and panels, low-contrast textures, weather). Each block of 100 steps
prints the network's mean EPE over the identity's (1 = nothing learned, 0 = the shift found).

``--weight-init pytorch`` starts from PyTorch's default initialisation instead of He's, the
comparison of docs/network.md ("Initialisation"). Weights trained here are never saved.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "ACTIVE")

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

from ..net.config import add_override_argument, preset  # noqa: E402
from ..net.layers import resize, warp  # noqa: E402
from ..net.model import WEIGHT_INITS, GyroFlowPlus  # noqa: E402
from ..training.data import read_rgb, select, to_tensor  # noqa: E402
from ..training.train import json_settings, parse_size  # noqa: E402

MARGIN = 8
"""Pixels kept around each crop, so that frame b is sampled inside frame a's source image."""


def value_noise(n: int, h: int, w: int, gen: torch.Generator) -> torch.Tensor:
    """``(n, 3, h, w)`` in ``[0, 1]``: uniform random values every 4 px, bilinearly upsampled."""
    coarse = torch.rand(n, 3, h // 4 + 2, w // 4 + 2, generator=gen)
    return F.interpolate(coarse, size=(h, w), mode="bilinear", align_corners=False)


def benchmark_frames(data: str | Path, split: str, limit: int, size: tuple[int, int]) -> torch.Tensor:
    """``(N, 3, H, W)``: frame a of the first ``limit`` pairs of a synth folder, at ``size``."""
    return torch.cat([resize(to_tensor(read_rgb(s.folder / "img1.png")), size) for s in select(data, split, limit)])


def shifted_pair(source: torch.Tensor, crop: tuple[int, int], max_shift: float, gen: torch.Generator):
    """Crops of ``source`` ``(n, 3, H, W)``: frame a, frame b = a moved by a constant shift per
    image, and that shift as a flow ``(n, 2, h, w)``."""
    n, _, height, width = source.shape
    ch, cw = crop
    y0 = int(torch.randint(MARGIN, height - ch - MARGIN + 1, (1,), generator=gen))
    x0 = int(torch.randint(MARGIN, width - cw - MARGIN + 1, (1,), generator=gen))
    shift = (torch.rand(n, 2, 1, 1, generator=gen) * 2 - 1) * max_shift
    whole = shift.expand(n, 2, height, width)
    moved = warp(source, -whole)  # b(q) = a(q - d)
    rows, cols = slice(y0, y0 + ch), slice(x0, x0 + cw)
    return source[:, :, rows, cols], moved[:, :, rows, cols], shift.expand(n, 2, ch, cw).contiguous()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py shift-probe", description=__doc__.split("\n")[0])
    p.add_argument("--frames", help="a gyrofuse synth folder whose frames to shift (default: value noise)")
    p.add_argument("--split", default="train")
    p.add_argument("--limit", type=int, default=300, help="pairs of --frames to use")
    p.add_argument("--size", default="mobile")
    add_override_argument(p)
    p.add_argument("--crop", type=parse_size, default=(224, 320), help="WIDTHxHEIGHT (default 320x224, as train)")
    p.add_argument("--max-shift", type=float, default=4.0, help="input pixels on each axis")
    p.add_argument("--weight-init", choices=WEIGHT_INITS, default="he")
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--json", help="write the ratios per block of 100 steps here")
    args = p.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    # What the learned layers learn: the motion search (no weights) off unless --set turns it on.
    cfg = preset(args.size, overrides=["motion_search=false", *(args.set or [])])
    torch.manual_seed(args.seed)
    net = GyroFlowPlus(cfg, args.weight_init)
    gen = torch.Generator().manual_seed(args.seed + 1)
    ch, cw = args.crop
    if args.frames and (ch + 2 * MARGIN > cfg.input_size[0] or cw + 2 * MARGIN > cfg.input_size[1]):
        print(f"shift-probe: the crop {cw}x{ch} and {MARGIN} px around it do not fit the {args.size} input "
              f"{cfg.input_size[1]}x{cfg.input_size[0]}", file=sys.stderr)
        return 2
    frames = benchmark_frames(args.frames, args.split, args.limit, cfg.input_size) if args.frames else None
    opt = torch.optim.Adam(net.parameters(), lr=args.lr, betas=(0.9, 0.999), eps=1e-7)
    ratios, blocks = [], []
    for step in range(1, args.steps + 1):
        if frames is None:
            source = value_noise(args.batch, ch + 2 * MARGIN, cw + 2 * MARGIN, gen)
        else:
            source = frames[torch.randint(0, frames.shape[0], (args.batch,), generator=gen)]
        a, b, truth = shifted_pair(source, (ch, cw), args.max_shift, gen)
        out = net(a, b, torch.zeros_like(truth))
        loss = (out.flow - truth).norm(dim=1).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        ratios.append(float(loss.detach()) / float(truth.norm(dim=1).mean()))
        if step % 100 == 0 or step == args.steps:
            block = ratios[100 * len(blocks):]
            blocks.append({"steps": step, "epe_over_identity": round(sum(block) / len(block), 4)})
            print(f"steps {step - len(block) + 1}-{step}: EPE / identity {blocks[-1]['epe_over_identity']:.3f}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"settings": json_settings(args), "blocks": blocks}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
