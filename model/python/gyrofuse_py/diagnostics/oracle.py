"""``python -m gyrofuse_py oracle``: a diagnosis, not a training recipe — how far the network gets in
a given number of CPU steps when it is *told* the answer.

The network of ``--size`` is trained with the ground-truth flow of a ``gyrofuse synth`` folder
(the end-point error of the final flow, at the input size, over the valid pixels), on the same
gyro field input, crops and optimiser as ``train``, and scored on the validation split like
``train``'s validation. The unsupervised runs of ``train`` stay at the gyro field for hundreds of
steps; this separates the two possible reasons:

- if the supervised run beats the gyro field within the same steps, the architecture and the
  budget suffice and the unsupervised loss is what holds the network back;
- if it does not, the steps (or the architecture's resolution) are what is missing, whatever the
  loss.

Weights trained here use the ground truth and must never be shipped or reported as GyroFlow+
results; the run folder gets ``ORACLE`` in its config for that reason. The weights are kept in
``<out>/weights.pt`` at every validation (``config``, ``model``, ``step``, ``gyro_mode`` and
``oracle``): what ``export`` and ``--init`` read, for scoring them through the runtime or
pretraining a run on them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_WAIT_POLICY", "ACTIVE")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from ..dataset import DatasetError  # noqa: E402
from ..net.config import add_override_argument, preset  # noqa: E402
from ..net.model import WEIGHT_INITS, GyroFlowPlus  # noqa: E402
from ..training import checkpoint  # noqa: E402
from ..training.data import gyro_fields, jitter_gyro, preprocess, read_rgb, read_truth, select  # noqa: E402
from ..training.losses import mean_epe  # noqa: E402
from ..training.predict import validate, validation_line  # noqa: E402
from ..training.train import json_settings, keep_freed_memory, learning_rate, parse_size  # noqa: E402


def load_supervised(data: str | Path, split: str, mode: str, size: tuple[int, int], limit: int | None):
    """``(frame_a, frame_b, gyro, truth, valid)`` tensors ``(N, C, H, W)`` at the input ``size``
    (:func:`~gyrofuse_py.training.data.read_truth`)."""
    rows = []
    for s, gyro, _ in gyro_fields(select(data, split, limit), mode):
        a, b, g = preprocess(read_rgb(s.folder / "img1.png"), read_rgb(s.folder / "img2.png"), gyro, size)
        rows.append((a, b, g, *read_truth(s.folder, size)))
    return [torch.cat(parts) for parts in zip(*rows)]


GYRO_OFF_PX = 1.0
"""Where the gyro field input is farther than this from the truth (px at the input size), the
``gyro-balanced`` loss counts a pixel as one that teaches matching."""


def gyro_balanced_epe(flow: torch.Tensor, truth: torch.Tensor, valid: torch.Tensor, gyro: torch.Tensor) -> torch.Tensor:
    """The mean of two mean end-point errors: over the valid pixels where the gyro field input
    ``gyro`` is off the truth by more than :data:`GYRO_OFF_PX`, and over the rest (either alone
    when the other is empty). The movers are a tenth of the benchmark's pixels and half its gyro
    field's error; with the plain mean their gradient is a tenth of the whole."""
    epe = (flow - truth).norm(dim=1, keepdim=True)
    off = ((gyro - truth).norm(dim=1, keepdim=True) > GYRO_OFF_PX).float() * valid
    parts = [(epe * m).sum() / m.sum() for m in (off, valid - off) if float(m.sum()) > 0]
    return torch.stack(parts).mean()


LOSSES = ("epe", "gyro-balanced")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py oracle", description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True, help="a gyrofuse synth folder with ground truth (flow.flo, valid.png)")
    p.add_argument("--split", default="train")
    p.add_argument("--limit", type=int)
    p.add_argument("--val", required=True, help="validation folder (gyrofuse synth)")
    p.add_argument("--val-split", default="val")
    p.add_argument("--val-limit", type=int, default=50)
    p.add_argument("--out", required=True, help="run folder: log.jsonl, config.json")
    p.add_argument("--size", default="mobile")
    add_override_argument(p)
    p.add_argument("--input-size", type=parse_size, help="network input WIDTHxHEIGHT (default: the size's)")
    p.add_argument("--crop", type=parse_size, default=(224, 320), help="WIDTHxHEIGHT (default 320x224, as train)")
    p.add_argument("--gyro-mode", default="slerp")
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--lr", type=float, default=2e-4)
    p.add_argument("--lr-final", type=float, default=2e-5)
    p.add_argument("--val-every", type=int, default=200)
    p.add_argument("--seed", type=int, default=20241213)
    p.add_argument("--weight-init", choices=WEIGHT_INITS, default="he")
    p.add_argument("--zero-gyro", action="store_true",
                   help="the gyro input replaced by zeros (pure optical flow; epe_gyro is then the identity's); no validation")
    p.add_argument("--gyro-jitter", type=float, default=0.0, metavar="PX",
                   help="add to each training pair's gyro field input a constant error, uniform in ±PX px per axis "
                        "at the input size (data.jitter_gyro); validation sees the gyro field as it is")
    p.add_argument("--gyro-jitter-share", type=float, default=1.0, metavar="F",
                   help="the share of training pairs that get the --gyro-jitter error (default: all)")
    p.add_argument("--loss", choices=LOSSES, default="epe",
                   help="epe: the mean end-point error; gyro-balanced: gyro_balanced_epe (the pixels where the gyro "
                        "field input is off weigh as much as the rest)")
    p.add_argument("--init", help="start from the weights of this checkpoint (a train run's, or brakes --save's pretraining)")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--log-every", type=int, default=20)
    args = p.parse_args(argv)
    keep_freed_memory()
    if args.threads:
        torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # What the learned layers learn: the motion search (no weights) off unless --set turns it on.
    cfg = preset(args.size, args.input_size, ["motion_search=false", *(args.set or [])])
    (out / "config.json").write_text(json.dumps({"ORACLE": "trained on the ground truth: a diagnosis, never shipped",
                                                 "network": cfg.to_dict(), "settings": json_settings(args)}, indent=2) + "\n")
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    net = GyroFlowPlus(cfg, args.weight_init)
    if args.init:
        if checkpoint.load_weights(args.init, net, "--init", "cpu") is None:
            return 2
    opt = torch.optim.Adam(net.parameters(), lr=args.lr, betas=(0.9, 0.999), eps=1e-7)
    try:
        a_all, b_all, g_all, t_all, v_all = load_supervised(args.data, args.split, args.gyro_mode, cfg.input_size, args.limit)
    except DatasetError as e:
        print(f"--data: {e}", file=sys.stderr)
        return 2
    if args.zero_gyro:
        g_all = torch.zeros_like(g_all)
    h, w = cfg.input_size
    ch, cw = args.crop
    log = (out / "log.jsonl").open("a")
    started = time.time()
    net.train()
    for step in range(1, args.steps + 1):
        for group in opt.param_groups:
            group["lr"] = learning_rate(step - 1, args.steps, args.lr, args.lr_final)
        picks = rng.integers(0, a_all.shape[0], size=args.batch)
        y0, x0 = int(rng.integers(0, h - ch + 1)), int(rng.integers(0, w - cw + 1))
        crop = (picks, slice(None), slice(y0, y0 + ch), slice(x0, x0 + cw))
        seen = jitter_gyro(g_all[crop], args.gyro_jitter, rng, args.gyro_jitter_share)
        out_f = net(a_all[crop], b_all[crop], seen)
        truth, valid = t_all[crop], v_all[crop]
        if args.loss == "gyro-balanced":
            loss = gyro_balanced_epe(out_f.flow, truth, valid, seen)
        else:
            loss = mean_epe(out_f.flow, truth, valid)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        if step % args.log_every == 0:
            gyro_loss = float(mean_epe(g_all[crop], truth, valid))
            log.write(json.dumps({"step": step, "seconds": round(time.time() - started, 1), "epe": float(loss.detach()), "epe_gyro": gyro_loss}) + "\n")
            log.flush()
        if not args.zero_gyro and (step % args.val_every == 0 or step == args.steps):
            report = validate(net, args.val, args.val_split, args.gyro_mode, args.val_limit)
            log.write(json.dumps({"step": step, "validation": report}) + "\n")
            log.flush()
            checkpoint.save_weights(out / "weights.pt", cfg, net, step, args.gyro_mode,
                                    oracle="trained on the ground truth: a diagnosis, never shipped")
            print(f"step {step} {validation_line(report)}", flush=True)
    log.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
