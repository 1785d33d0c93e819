"""``python -m gyrofuse_py brakes``: what keeps the network from learning, part by part.

The network is taken down to a plain coarse-to-fine decoder (one estimator per level, no
Self-Guided Fusion, no homography decoder, no registration step, no motion search) and trained,
supervised on the end-point error of its output flow, on the tasks of :mod:`.tasks`; then the
parts are put back one at a time (:data:`RUNGS`), each rung a list of ``--set`` overrides of the
size's :class:`~gyrofuse_py.net.config.NetConfig`. Each rung is scored on a fixed batch the
training never sees, before and after:

- ``shift``: the output's EPE over the identity's (1 = nothing learned);
- ``offset``: the output's EPE over the gyro field's, and the homography decoder's field's (the
  offset is a homography: a learning HD finds it);
- ``mover``: the EPE on the moving square over the gyro field's there, the EPE on the static
  background (px; the gyro field's is 0 there), and the finest fusion map's mean on each (a
  fusion that selects is near 1 on the mover and near 0 on the background);
- ``fusion``: the finest fusion map's mean on the textured pairs (gyro field wrong) and on the
  noise pairs (gyro field right), and the EPE on each over the gyro field's;
- a mixture ``a+b`` is trained on batches split between its tasks and scored on each.

``--save PATH`` keeps the weights of a single run as a checkpoint of the network at its size's
input size (the weights do not depend on it; the homography decoder's basis, which does, is
rebuilt from the input size of the network that loads them), for ``train --init`` and ``oracle
--init``: a pretraining on these tasks.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Callable

os.environ.setdefault("OMP_WAIT_POLICY", "ACTIVE")

import torch  # noqa: E402

from ..net.config import add_override_argument, preset  # noqa: E402
from ..net.layers import resize_flow  # noqa: E402
from ..net.model import GyroFlowPlus, Outputs  # noqa: E402
from ..training.losses import levels_epe, map_choice  # noqa: E402
from .tasks import TASKS, Pair  # noqa: E402
from .tasks import task as task_renderer  # noqa: E402

PLAIN = ["shared_estimator=false", "sgf=false", "hd=false", "hd_solver=false", "motion_search=false"]
"""A plain coarse-to-fine decoder: the mobile size's encoder, cost volumes, one estimator per
level and the context network, nothing of GyroFlow+'s own."""

RUNGS = {
    "plain": PLAIN,
    "+shared estimator": PLAIN + ["shared_estimator=true"],
    "+sgf": PLAIN + ["sgf=true"],
    "+sgf, map at its middle": PLAIN + ["sgf=true", "map_gain=0"],
    "+heads at 1/10": PLAIN + ["head_gain=0.1"],
    "+state flow": PLAIN + ["state=flow"],
    "+hd": PLAIN + ["hd=true"],
    "+registration": PLAIN + ["hd_solver=true"],
    "preset (motion search off)": ["motion_search=false"],
}
"""The ladder: the plain decoder, then one part added at a time, then the preset itself."""


def evaluate(net: GyroFlowPlus, task: str, pair: Pair) -> dict:
    """The task's scores of ``net`` on ``pair`` (see the module docs)."""
    net.eval()
    with torch.no_grad():
        out = net(pair.frame_a, pair.frame_b, pair.gyro)
    net.train()
    epe = (out.flow - pair.truth).norm(dim=1, keepdim=True)
    gyro_epe = (pair.gyro - pair.truth).norm(dim=1, keepdim=True)
    marked, rest = pair.marked, 1 - pair.marked

    def mean(x, m):
        return float((x * m).sum() / m.sum().clamp_min(1))

    if task == "shift":
        return {"epe_over_identity": mean(epe, marked) / mean(pair.truth.norm(dim=1, keepdim=True), marked)}
    if task == "offset":
        hd_epe = (out.homography_field - pair.truth).norm(dim=1, keepdim=True)
        return {"epe_over_gyro": mean(epe, marked) / mean(gyro_epe, marked),
                "hd_over_gyro": mean(hd_epe, marked) / mean(gyro_epe, marked)}
    if task == "mover":
        return {"mover_over_gyro": mean(epe, marked) / mean(gyro_epe, marked), "static_epe_px": mean(epe, rest),
                "map_mover": mean(out.fusion_map, marked), "map_static": mean(out.fusion_map, rest)}
    fusion = out.fusion_map
    return {
        "map_textured": mean(fusion, marked),
        "map_noise": mean(fusion, rest),
        "textured_over_gyro": mean(epe, marked) / mean(gyro_epe, marked),
        "noise_epe_px": mean(epe, rest),
    }


LOSSES = ("epe", "squared", "levels", "hd", "levels+hd", "proposal", "proposal+map")
"""The supervised losses :func:`train_rung` may take: ``epe``, the mean end-point error of the
output flow (px); ``squared``, the mean squared end-point error (px², whose gradient vanishes
where a pixel is already right, so that the right majority of a frame does not hold back the
wrong rest); ``levels``, the output's EPE plus every decoded level's against the truth at that
level (input pixels; PWC-Net's multi-scale supervision, equal weights); ``hd``, the output's EPE
plus the homography decoder's field's (on the ``offset`` task, whose truth is a homography);
``levels+hd``, both; ``proposal``, the output's EPE plus the finest fusion's own flow's before its
map blends in the gyro field (so that a map that closes does not starve the flow);
``proposal+map``, that plus the binary cross-entropy of the finest fusion map against where the
proposal is nearer the truth than the gyro field (the map taught to choose)."""


def supervised_loss(out: Outputs, truth: torch.Tensor, kind: str, gyro: torch.Tensor | None = None) -> torch.Tensor:
    """The loss ``kind`` (:data:`LOSSES`) of ``out`` against ``truth`` ``(n, 2, h, w)``, px;
    ``gyro``, the gyro field the network saw, for ``proposal+map``."""
    if kind not in LOSSES:
        raise ValueError(f"unknown loss {kind!r} ({', '.join(LOSSES)})")
    error = out.flow - truth
    if kind == "squared":
        return error.square().sum(dim=1).mean()
    loss = error.norm(dim=1).mean()
    if kind in ("levels", "levels+hd"):
        # The sum over the levels, every pixel valid.
        loss = loss + levels_epe(out.levels, truth, torch.ones_like(truth[:, :1])) * len(out.levels)
    if kind in ("hd", "levels+hd"):
        loss = loss + (out.homography_field - truth).norm(dim=1).mean()
    if kind in ("proposal", "proposal+map"):
        loss = loss + (out.proposal - truth).norm(dim=1).mean()
    if kind == "proposal+map":
        loss = loss + map_choice(out, gyro, truth, torch.ones_like(truth[:, :1]))
    return loss


def feed_true_residual(net: GyroFlowPlus) -> Callable[[Pair], None]:
    """Makes ``net``'s homography decoder read the true residual over the gyro field at its level
    (input px) in place of the decoder's own (an oracle: what the HD learns when its evidence is
    right; needs ``hd_flow_input``). Returns the setter of the pair whose truth it reads; the
    caller names each pair before running the network on it."""
    current = {}
    plain = net.hd.forward

    def forward(fa, fb, gyro, fusion_map, residual=None):
        pair = current["pair"]
        size = fa.shape[-2:]
        true = (resize_flow(pair.truth, size) - resize_flow(pair.gyro, size)) * (pair.truth.shape[-2] / size[0])
        return plain(fa, fb, gyro, fusion_map, true)

    net.hd.forward = forward
    return lambda pair: current.__setitem__("pair", pair)


def train_rung(overrides: list[str], task: str, steps: int, crop: tuple[int, int], batch: int = 4, lr: float = 3e-4,
               seed: int = 0, size: str = "mobile", loss: str = "epe", save: Path | None = None,
               true_residual: bool = False) -> dict:
    """Trains a fresh network of ``size`` with ``overrides`` on ``task`` for ``steps`` steps with
    the supervised ``loss`` (:data:`LOSSES`) and returns its scores before and after (a fixed
    batch of 8 pairs drawn from another seed). ``task`` may be a mixture ``"a+b"``
    (:func:`.tasks.task`); its parts are then scored each on a batch of its own, the scores'
    names prefixed ``"a."``. ``save``: where to write the trained weights as a checkpoint of the
    network at ``size``'s own input size (``config``, ``model``, ``step``, ``pretrained``).
    ``true_residual``: the HD reads the true residual (:func:`feed_true_residual`)."""
    cfg = preset(size, input_size=crop, overrides=overrides)
    torch.manual_seed(seed)
    net = GyroFlowPlus(cfg, "he")
    if true_residual and not cfg.hd_flow_input:
        raise ValueError("true_residual needs hd_flow_input=true: the HD reads no residual otherwise")
    name_pair = feed_true_residual(net) if true_residual else (lambda pair: None)
    render = task_renderer(task)
    parts = task.split("+")
    held_out = {part: TASKS[part](8, crop, torch.Generator().manual_seed(seed + 1000)) for part in parts}

    def scored(part: str) -> dict:
        name_pair(held_out[part])
        return evaluate(net, part, held_out[part])

    def scores() -> dict:
        if len(parts) == 1:
            return scored(task)
        return {f"{part}.{k}": v for part in parts for k, v in scored(part).items()}

    before = scores()
    gen = torch.Generator().manual_seed(seed + 1)
    opt = torch.optim.Adam(net.parameters(), lr=lr, betas=(0.9, 0.999), eps=1e-7)
    for _ in range(steps):
        pair = render(batch, crop, gen)
        name_pair(pair)
        out = net(pair.frame_a, pair.frame_b, pair.gyro)
        value = supervised_loss(out, pair.truth, loss, pair.gyro)
        opt.zero_grad(set_to_none=True)
        value.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
    if save is not None:
        full = preset(size, overrides=overrides)
        torch.save({"config": full.to_dict(), "model": net.state_dict(), "step": steps, "gyro_mode": "slerp",
                    "pretrained": {"task": task, "steps": steps, "crop": list(crop), "lr": lr, "seed": seed}}, save)
    return {"before": before, "after": scores()}


def task_argument(text: str) -> str:
    """``argparse`` type of ``--task``: ``text`` once :func:`.tasks.task` knows it."""
    try:
        task_renderer(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def parse_crop(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` → ``(height, width)``."""
    w, h = (int(v) for v in text.lower().split("x"))
    return h, w


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py brakes", description=__doc__.split("\n")[0])
    p.add_argument("--task", action="append", type=task_argument,
                   help=f"one of {', '.join(TASKS)} or a mixture a+b; repeatable (default: shift, mover, fusion)")
    p.add_argument("--rung", action="append", choices=tuple(RUNGS), help="repeatable (default: the whole ladder)")
    add_override_argument(p)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--crop", type=parse_crop, default=(96, 128), help="WIDTHxHEIGHT, multiples of 32 (default 128x96)")
    p.add_argument("--seed", action="append", type=int, help="repeatable (default: 0)")
    p.add_argument("--loss", choices=LOSSES, default="epe")
    p.add_argument("--lr", type=float, default=3e-4, help="Adam's learning rate (default 3e-4; at 1e-3 the network stalls on some seeds)")
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", help="append one line per run here")
    p.add_argument("--true-residual", action="store_true",
                   help="the homography decoder reads the true residual over the gyro field at its level (an oracle; "
                        "needs --set hd_flow_input=true)")
    p.add_argument("--save", type=Path, help="write the weights of the run here (one task, rung and seed only)")
    args = p.parse_args(argv)
    runs = len(args.task or [1, 2, 3]) * len(args.rung or RUNGS) * len(args.seed or [0])
    if args.save is not None and runs != 1:
        p.error(f"--save keeps one run's weights; this command trains {runs} (name one --task, --rung and --seed)")
    torch.set_num_threads(args.threads)
    for task in args.task or ["shift", "mover", "fusion"]:
        for name in args.rung or RUNGS:
            for seed in args.seed or [0]:
                started = time.time()
                scores = train_rung(RUNGS[name] + args.set, task, args.steps, args.crop, args.batch, args.lr, seed,
                                    loss=args.loss, save=args.save, true_residual=args.true_residual)
                row = {"task": task, "rung": name, "overrides": RUNGS[name] + args.set, "seed": seed, "steps": args.steps,
                       "true_residual": args.true_residual,
                       "crop": list(args.crop), "loss": args.loss, "lr": args.lr, "batch": args.batch,
                       "seconds": round(time.time() - started, 1), **scores}
                after = ", ".join(f"{k} {v:.3f}" for k, v in scores["after"].items())
                print(f"{task:6s} {name:28s} seed {seed}: {after}", flush=True)
                if args.json:
                    with Path(args.json).open("a") as f:
                        f.write(json.dumps(row) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
