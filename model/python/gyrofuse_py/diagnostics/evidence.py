"""``python -m gyrofuse_py evidence``: what a trained network's levels know of the camera's
motion and of the movers, on a split with ground truth.

The homography decoder (HD) reads the residual over the gyro field at its level, and the fusion
map chooses between the fused flow and the gyro field. This says, per pair averaged over the
split, in input pixels (the network's input size), where that evidence is:

- per decoded level (and the output flow, and the HD's field): the end-point error against the
  camera-motion field (``camera_flow.flo``, the static scene's flow) over its mask, and against
  the full truth, each beside the gyro field's;
- on the true background (pixels whose truth is within :data:`STATIC_PX` of the camera-motion
  field) and on the movers (the rest): the output flow's, the finest fusion's proposal's (its
  flow before the map blends in the gyro field) and the gyro field's errors, and the finest
  fusion map's mean;
- the camera-motion error of the gyro field plus a least-squares fit of the finest level's
  residual over the true background: on the HD's 8 polynomial bases, and a translation only.
  This is the best an HD that reads that residual could do, given the true background.

The scores are on the split the command is given: run it on validation.
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OMP_WAIT_POLICY", "ACTIVE")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from ..net import homography  # noqa: E402
from ..net.config import add_override_argument  # noqa: E402
from ..net.layers import resize_flow  # noqa: E402
from ..training.checkpoint import load_network  # noqa: E402
from ..training.data import PairSet  # noqa: E402

STATIC_PX = 0.05
"""Where the truth is within this of the camera-motion field (px at the level), a pixel is
background."""


def nearest_mask(mask: torch.Tensor, size) -> torch.Tensor:
    """A ``(1, 1, H, W)`` 0/1 mask at ``size`` (nearest) as a bool ``(h, w)``."""
    return (torch.nn.functional.interpolate(mask, size=tuple(size), mode="nearest") > 0.5)[0, 0]


def basis_matrix(size, input_size) -> torch.Tensor:
    """``(2·h·w, 8)`` float64: the HD's polynomial bases (unnormalised,
    :func:`~gyrofuse_py.net.homography.raw_bases`) on a ``size`` grid, x components first."""
    h, w = size
    raw = homography.raw_bases(h, w, homography.basis_scale(input_size) * h / input_size[0])
    return torch.from_numpy(raw.reshape(homography.BASES, -1).T.copy())


def fitted(residual: torch.Tensor, where: torch.Tensor, bases: torch.Tensor, columns: int) -> torch.Tensor:
    """The least-squares fit of ``residual`` ``(2, h, w)`` over the pixels ``where`` on the first
    ``columns`` bases, as a ``(1, 2, h, w)`` field."""
    h, w = residual.shape[-2:]
    target = torch.cat([residual[0].flatten(), residual[1].flatten()]).double()
    keep = torch.cat([where.flatten(), where.flatten()])
    solution = torch.linalg.lstsq(bases[keep][:, :columns], target[keep]).solution
    field = (bases[:, :columns] @ solution).float()
    return torch.stack([field[: h * w].view(h, w), field[h * w :].view(h, w)])[None]


def pair_scores(net, pair) -> dict:
    """The scores of one pair (see the module docs), in input pixels."""
    size = tuple(net.cfg.input_size)
    captured = {}
    finest = net.sgf[-1]
    plain = finest.forward

    def keep_proposal(*args):
        out = plain(*args)
        captured["proposal"] = out[2]
        return out

    finest.forward = keep_proposal
    try:
        with torch.no_grad():
            out = net(pair.frame_a[None], pair.frame_b[None], pair.gyro_forward[None])
    finally:
        finest.forward = plain
    scores = {}

    def epe(field, target, where, div):
        return float((field - target).norm(dim=1)[0][where].mean()) * div

    fields = [(f"level {i}", flow) for i, flow in enumerate(out.levels)]
    fields += [("output flow", out.flow), ("HD field", out.homography_field)]
    for name, field in fields:
        s = field.shape[-2:]
        div = size[0] / s[0]
        gyro = resize_flow(pair.gyro_forward[None], s)
        camera, truth = resize_flow(pair.camera[None], s), resize_flow(pair.truth[None], s)
        cam_valid, valid = nearest_mask(pair.camera_valid[None], s), nearest_mask(pair.valid[None], s)
        scores[f"{name}: camera"] = epe(field, camera, cam_valid, div)
        scores[f"{name}: camera, gyro"] = epe(gyro, camera, cam_valid, div)
        scores[f"{name}: truth"] = epe(field, truth, valid, div)
        scores[f"{name}: truth, gyro"] = epe(gyro, truth, valid, div)
    flow = out.levels[-1]
    s = flow.shape[-2:]
    div = size[0] / s[0]
    gyro = resize_flow(pair.gyro_forward[None], s)
    camera, truth = resize_flow(pair.camera[None], s), resize_flow(pair.truth[None], s)
    cam_valid = nearest_mask(pair.camera_valid[None], s) & nearest_mask(pair.valid[None], s)
    background = cam_valid & ((truth - camera).norm(dim=1)[0] < STATIC_PX)
    movers = cam_valid & ~background
    fusion_map = torch.nn.functional.interpolate(out.fusion_map, size=s, mode="bilinear", align_corners=False)[0, 0]
    for part, where, target in (("background", background, camera), ("movers", movers, truth)):
        if not bool(where.any()):
            continue
        scores[f"{part}: flow"] = epe(flow, target, where, div)
        scores[f"{part}: proposal"] = epe(captured["proposal"], target, where, div)
        scores[f"{part}: gyro"] = epe(gyro, target, where, div)
        scores[f"{part}: fusion map"] = float(fusion_map[where].mean())
    scores["background share"] = float(background.float().sum() / cam_valid.float().sum())
    bases = basis_matrix(s, size)
    residual = (flow - gyro)[0]
    scores["fit on 8 bases: camera"] = epe(gyro + fitted(residual, background, bases, 8), camera, cam_valid, div)
    scores["fit, translation: camera"] = epe(gyro + fitted(residual, background, bases, 2), camera, cam_valid, div)
    scores["fit: camera, gyro"] = epe(gyro, camera, cam_valid, div)
    return scores


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py evidence", description=__doc__.split("\n")[0])
    p.add_argument("--checkpoint", required=True, help="a checkpoint.pt or weights file of train")
    p.add_argument("--data", required=True, help="a gyrofuse synth folder with camera_flow.flo (validation)")
    p.add_argument("--split", default="val")
    p.add_argument("--limit", type=int, default=50)
    p.add_argument("--gyro-mode", default="slerp")
    p.add_argument("--threads", type=int, default=1)
    add_override_argument(p)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    # The learned layers alone unless --set puts a weightless stage (or a learned registration) back.
    net, _ = load_network(args.checkpoint, overrides=["motion_search=false", "hd_solver=false", *args.set])
    pairs = PairSet(args.data, args.split, args.gyro_mode, tuple(net.cfg.input_size), args.limit, truth=True, camera=True)
    rows = [pair_scores(net, pair) for pair in pairs.pairs]
    names = list(dict.fromkeys(k for row in rows for k in row))
    print(f"{args.checkpoint}: {len(rows)} pairs of {args.data} ({args.split}), input px, mean over pairs")
    for name in names:
        values = [row[name] for row in rows if name in row]
        print(f"  {name:32s} {np.mean(values):.4f}")
    categories = list(dict.fromkeys(pair.sample.category for pair in pairs.pairs))
    print("  per category:", " / ".join(categories))
    for name in ("HD field: camera", "HD field: camera, gyro"):
        means = [np.mean([row[name] for row, pair in zip(rows, pairs.pairs) if pair.sample.category == c]) for c in categories]
        print(f"  {name:32s} " + " / ".join(f"{m:.4f}" for m in means))
    return 0


if __name__ == "__main__":
    sys.exit(main())
