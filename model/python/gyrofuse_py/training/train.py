"""``python -m gyrofuse_py train``: training of GyroFlow+ — the paper's two unsupervised stages and a
third, after an optional supervised one.

Stage 0 (``--supervised-steps``, default 0): the end-point error of the final flow against the
training folder's exact flow (``flow.flo``, over ``valid.png``), and with
``--supervised-hd-weight`` that of the homography field against the camera-motion field
(``camera_flow.flo``), with ``--supervised-levels-weight`` every decoded level's flow against
the truth at its size, with ``--supervised-proposal-weight`` the finest fusion's flow before
its map blends in the gyro field and with ``--supervised-map-weight`` the fusion map's choice
between the two, forward direction only — a pretraining on the ground truth of synthetic
pairs, as PWC-Net and RAFT pretrain on FlyingChairs; the paper's recipe is unsupervised
throughout (``--supervised-steps 0``).

Stage 1 (``--stage1-steps``): photometric (L1 + SSIM) on the final flow and two pyramid levels,
edge-aware smoothness, the homography field's photometric loss; only pixels that leave the image
are masked. Stage 2 (``--stage2-steps``): the same with UnFlow's forward–backward occlusion mask
and the census loss. Stage 3 (``--stage3-steps``, default 0): stage 2 with the paper's
smoothness weight (50) and an L1 prior on the residual over the gyro field
(:data:`~gyrofuse_py.training.losses.STAGE3`). Every unsupervised batch runs in both directions
(a → b with the forward gyro field, b → a with the backward one), so the occlusion test has both
flows. Ground truth is read only by stage 0 and the periodic validation (AEPE per category of the
validation split).

Checkpoints (``<out>/checkpoint.pt``, every ``--checkpoint-every`` steps and at the end) hold the
weights, the optimiser, the step and the random state: ``--resume`` continues bit-for-bit the
run that was stopped (same data, same seeds). ``<out>/log.jsonl`` gets one line per logged step
and per validation, and the weights at each validation are kept in ``<out>/validated/step-<N>.pt``
(to choose a step on validation and export it). CPU by default (``--threads``); ``--device cuda`` on a GPU; several processes
through ``torchrun --nproc_per_node N python -m gyrofuse_py train ...`` (PyTorch DDP: gloo on
CPU, NCCL on GPUs; each process takes its share of every batch, rank 0 writes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

# OpenMP threads that sleep between PyTorch's many small parallel regions wake up late when
# another process holds a core (a build beside the training): measured here 12 s a step instead
# of 1.4 s with 2 threads and a compiler at nice 19. Spinning keeps them. Read when torch loads.
os.environ.setdefault("OMP_WAIT_POLICY", "ACTIVE")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from ..dataset import DatasetError
from ..net.config import add_override_argument, preset
from ..net.model import WEIGHT_INITS, GyroFlowPlus, parameter_count, split_outputs
from . import checkpoint
from .data import GYRO_MODES, PairSet, jitter_gyro
from .losses import CENSUS, NORMALISED, STAGE3, LossTerms, LossWeights, levels_epe, map_choice, mean_epe, total_loss
from .predict import validate, validation_line


def keep_freed_memory() -> None:
    """Tell glibc's malloc to keep freed memory instead of returning it to the kernel. A training
    step allocates and frees tensors of 100 MB and more (the census signatures: 49 channels at
    the crop size); by default each is an mmap of its own, and the kernel zeroes its pages again
    at every step. Measured here (2 threads, mobile size, crop 320×224, batch 4, seconds a step
    by default → with this): stage 1 1.26 → 1.16, stage 2 2.69 → 1.96, ``--loss census`` 4.6 →
    2.8. The same as ``MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=…``; does nothing off glibc."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    if not name or not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(name)
        libc.mallopt(-4, 0)  # M_MMAP_MAX: no allocation through mmap
        libc.mallopt(-1, 2**30)  # M_TRIM_THRESHOLD: keep up to 1 GiB free at the top of the heap
    except (OSError, AttributeError):
        pass


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` → (height, width)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT") from None
    return (h, w)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py train", description=__doc__.split("\n")[0])
    p.add_argument("--data", required=True, nargs="+", metavar="DIR",
                   help="training dataset folder(s) (gyrofuse synth, or a GHOF training folder); several are one set, in order")
    p.add_argument("--train-split", default="train")
    p.add_argument("--val", help="validation dataset folder (gyrofuse synth, with ground truth)")
    p.add_argument("--val-split", default="val")
    p.add_argument("--val-limit", type=int, help="score only the first N validation samples")
    p.add_argument("--out", required=True, help="run folder: checkpoint.pt, log.jsonl, config.json")
    p.add_argument("--size", default="mobile", help="network size: mobile or full")
    add_override_argument(p)
    p.add_argument("--input-size", type=parse_size, help="network input WIDTHxHEIGHT (default: the size's)")
    p.add_argument("--crop", type=parse_size, help="random training crop WIDTHxHEIGHT (default: 5/6 of the input, multiples of 32)")
    p.add_argument("--gyro-mode", default="slerp", choices=GYRO_MODES, help="gyro field the network sees (gyrofuse-core)")
    p.add_argument("--supervised-steps", type=int, default=0,
                   help="stage 0, before the unsupervised stages: steps supervised on the training folder's exact flow")
    p.add_argument("--supervised-hd-weight", type=float, default=0.0, metavar="W",
                   help="stage 0 also supervises the homography field with the camera-motion field "
                        "(camera_flow.flo), at this weight beside the flow's error (default 0: the flow only)")
    p.add_argument("--supervised-proposal-weight", type=float, default=0.0, metavar="W",
                   help="stage 0 also supervises the finest fusion's own flow before its map blends in the gyro field "
                        "(Outputs.proposal), at this weight (default 0)")
    p.add_argument("--supervised-map-weight", type=float, default=0.0, metavar="W",
                   help="stage 0 also teaches the finest fusion map to choose: its binary cross-entropy against where the "
                        "fusion's own flow is nearer the truth than the gyro field the network saw (losses.map_choice), "
                        "at this weight (default 0)")
    p.add_argument("--supervised-map-base", choices=("gyro", "homography"), default="gyro",
                   help="what the map's choice weighs the fusion's own flow against: the gyro field the network saw "
                        "(default), or the homography field, the base the finest fusion blends in once the HD has run "
                        "(the gyro field plus the HD's field)")
    p.add_argument("--supervised-levels-weight", type=float, default=0.0, metavar="W",
                   help="stage 0 also supervises every decoded level's flow (losses.levels_epe), at this weight "
                        "(default 0: the final flow only)")
    p.add_argument("--supervised-flow-weight", type=float, default=1.0, metavar="W",
                   help="stage 0's weight of the final flow's error (0: train only what the other terms reach)")
    p.add_argument("--train-only", action="append", default=[], metavar="PREFIX",
                   help="train only the parameters whose names start with PREFIX (repeatable; "
                        "e.g. registration. for a learned registration step); the rest stay as loaded")
    p.add_argument("--stage1-steps", type=int, default=2000)
    p.add_argument("--stage2-steps", type=int, default=1000)
    p.add_argument("--stage3-steps", type=int, default=0, help="stage 2 plus the paper's smoothness weight and a prior on the residual over the gyro field")
    p.add_argument("--loss", default="plain", choices=tuple(LOSSES),
                   help="plain: photometric terms averaged over the batch's pixels (the shipped weights); normalised: each pair's relative to the gyro field's own (LossWeights.normalise); "
                        "census: the census loss in place of L1 + SSIM everywhere, normalised likewise (losses.CENSUS)")
    p.add_argument("--smooth", type=float, help="smoothness weight of stages 1–2 (default: 2 plain, %g normalised and census)" % NORMALISED.smooth)
    p.add_argument("--census", type=float, help="census weight of stage 2 (default: 1 plain, %g normalised)" % NORMALISED.census)
    p.add_argument("--stop-after", type=int, help="stop (with a checkpoint) after this many steps of the schedule; --resume goes on")
    p.add_argument("--batch", type=int, default=4, help="pairs per step (each run both ways)")
    p.add_argument("--gyro-jitter", type=float, default=0.0, metavar="PX",
                   help="add to the gyro field the network sees a constant error per pair, uniform in ±PX px per axis at the "
                        "input size (data.jitter_gyro); the losses keep the gyro field as it is")
    p.add_argument("--gyro-jitter-share", type=float, default=1.0, metavar="F",
                   help="the share of training pairs that get the --gyro-jitter error (default: all)")
    p.add_argument("--lr", type=float, default=2e-4)
    p.add_argument("--lr-final", type=float, default=2e-5, help="cosine decay to this at the last step")
    p.add_argument("--seed", type=int, default=20241213)
    p.add_argument("--threads", type=int, default=0, help="CPU threads (0: every core)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--limit", type=int, help="use only the first N training samples of each --data folder")
    p.add_argument("--log-every", type=int, default=20)
    p.add_argument("--val-every", type=int, default=500)
    p.add_argument("--checkpoint-every", type=int, default=200)
    p.add_argument("--resume", action="store_true", help="continue from <out>/checkpoint.pt")
    p.add_argument("--weight-init", choices=WEIGHT_INITS, default="he",
                   help="initialisation of a network trained from scratch: he (default) or pytorch (the shipped weights')")
    p.add_argument("--init", help="start from the weights of this checkpoint.pt (a fine-tuning: new optimiser, step 0, this run's schedule; the weights must fit, not the config)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


LOSSES = {"plain": LossWeights(), "normalised": NORMALISED, "census": CENSUS}
"""``--loss``: the weights of stages 1–2."""


def learning_rate(step: int, total: int, lr: float, lr_final: float, warmup: int = 100) -> float:
    """Linear warm-up over ``warmup`` steps, then cosine decay from ``lr`` to ``lr_final``."""
    if step < warmup:
        return lr * (step + 1) / warmup
    t = (step - warmup) / max(total - warmup, 1)
    return lr_final + 0.5 * (lr - lr_final) * (1 + math.cos(math.pi * min(t, 1.0)))


def supervised_loss(out, gyro, truth, valid, *camera, hd_weight: float = 0.0, levels_weight: float = 0.0,
                    proposal_weight: float = 0.0, map_weight: float = 0.0, seen: torch.Tensor | None = None,
                    flow_weight: float = 1.0, map_base: str = "gyro") -> LossTerms:
    """Stage 0's loss: ``flow_weight`` times the mean end-point error of the final flow against the truth, plus
    ``levels_weight`` times the decoded levels' (:func:`~.losses.levels_epe`), ``proposal_weight``
    times the finest fusion's proposal's (``Outputs.proposal``), ``map_weight`` times the fusion
    map's choice loss (:func:`~.losses.map_choice`, against ``seen``, the gyro field the network
    saw, ``gyro`` by default; with ``map_base="homography"`` against the homography field, the
    base the finest fusion blends in once the HD has run) and, given the
    camera-motion field and its mask (``camera``), plus ``hd_weight`` times that of the homography
    field against it (what the HD is for: the camera's motion, which the movers do not share);
    the gyro field's own errors are logged beside them."""
    epe = mean_epe(out.flow, truth, valid)
    parts = {"epe": float(epe.detach()), "epe_gyro": float(mean_epe(gyro, truth, valid))}
    total = flow_weight * epe
    if levels_weight > 0.0:
        levels = levels_epe(out.levels, truth, valid)
        total = total + levels_weight * levels
        parts["levels_epe"] = float(levels.detach())
    if proposal_weight > 0.0:
        proposal = mean_epe(out.proposal, truth, valid)
        total = total + proposal_weight * proposal
        parts["proposal_epe"] = float(proposal.detach())
    if map_weight > 0.0:
        base = gyro if seen is None else seen
        if map_base == "homography":
            base = out.homography_field.detach()
        choice = map_choice(out, base, truth, valid)
        total = total + map_weight * choice
        parts["map_choice"] = float(choice.detach())
    if camera:
        hd = mean_epe(out.homography_field, *camera)
        total = total + hd_weight * hd
        parts.update(hd_epe=float(hd.detach()), hd_epe_gyro=float(mean_epe(gyro, *camera)))
    parts["total"] = float(total.detach())
    return LossTerms(total, parts)


def stage_of(step: int, args: argparse.Namespace) -> int:
    """The stage (0 supervised, 1–3 unsupervised) of the schedule's ``step`` (0-based)."""
    ends = np.cumsum([args.supervised_steps, args.stage1_steps, args.stage2_steps])
    return next((k for k, end in enumerate(ends) if step < end), 3)


def json_settings(args: argparse.Namespace) -> dict:
    """The parsed options as JSON values (tuples as lists), for a run's ``config.json``."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(args).items()}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    keep_freed_memory()
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    distributed = world > 1
    device = torch.device(args.device)
    if distributed:
        backend = "nccl" if device.type == "cuda" else "gloo"
        torch.distributed.init_process_group(backend)
        if device.type == "cuda":
            device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
            torch.cuda.set_device(device)
    if args.threads:
        torch.set_num_threads(args.threads)
    lead = rank == 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    cfg = preset(args.size, args.input_size, args.set)
    crop = args.crop or (cfg.input_size[0] * 5 // 6 // 32 * 32, cfg.input_size[1] * 5 // 6 // 32 * 32)

    torch.manual_seed(args.seed)
    net = GyroFlowPlus(cfg, args.weight_init).to(device)
    model = torch.nn.parallel.DistributedDataParallel(net) if distributed else net
    for name, p in net.named_parameters():
        p.requires_grad_(not args.train_only or name.startswith(tuple(args.train_only)))
    trained = [p for p in net.parameters() if p.requires_grad]
    if not trained:
        print(f"--train-only {' '.join(args.train_only)}: no parameter of the network has that prefix", file=sys.stderr)
        return 2
    optimiser = torch.optim.Adam(trained, lr=args.lr, betas=(0.9, 0.999), eps=1e-7)
    total_steps = args.supervised_steps + args.stage1_steps + args.stage2_steps + args.stage3_steps
    step = 0
    rng = np.random.default_rng(args.seed)
    ckpt_path = out / "checkpoint.pt"
    if args.init and args.resume:
        print("--init and --resume exclude each other (--resume continues this run's own checkpoint)", file=sys.stderr)
        return 2
    if args.init:
        if checkpoint.load_weights(args.init, net, "--init", device) is None:
            return 2
    if args.resume:
        ckpt = checkpoint.of_shape(ckpt_path, cfg, "--resume", device)
        if ckpt is None:
            return 2
        net.load_state_dict(ckpt["model"])
        optimiser.load_state_dict(ckpt["optimiser"])
        step = ckpt["step"]
        rng.bit_generator.state = ckpt["rng"]
        torch.set_rng_state(ckpt["torch_rng"])
    settings = {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(args).items()}
    if lead:
        (out / "config.json").write_text(json.dumps({"network": cfg.to_dict(), "training": settings, "crop": list(crop)}, indent=2) + "\n")

    progress = None
    if lead and not args.quiet:
        from tqdm import tqdm

        progress = lambda items, total: tqdm(items, total=total, desc="loading", unit="pair", leave=False)  # noqa: E731
    try:
        sets = [PairSet(folder, args.train_split, args.gyro_mode, cfg.input_size, args.limit, progress,
                        truth=args.supervised_steps > 0 and step < args.supervised_steps,
                        camera=args.supervised_hd_weight > 0) for folder in args.data]
        train = sets[0]
        for more in sets[1:]:
            train.pairs += more.pairs
    except DatasetError as e:
        print(f"--data: {e}", file=sys.stderr)
        return 2
    if lead:
        print(f"{cfg.name}: {parameter_count(net)} parameters, input {cfg.input_size[1]}x{cfg.input_size[0]}, "
              f"crop {crop[1]}x{crop[0]}, {len(train)} training pairs, gyro {args.gyro_mode}, {world} process(es)", file=sys.stderr)
    weights = LOSSES[args.loss]
    if args.smooth is not None:
        weights = dataclasses.replace(weights, smooth=args.smooth)
    if args.census is not None:
        weights = dataclasses.replace(weights, census=args.census)
    log = (out / "log.jsonl").open("a") if lead else None
    bar = None
    if lead and not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=total_steps, initial=step, desc="training", unit="step")
    started = time.time()
    net.train()
    last_step = total_steps if args.stop_after is None else min(total_steps, args.stop_after)
    while step < last_step:
        stage = stage_of(step, args)
        for group in optimiser.param_groups:
            group["lr"] = learning_rate(step, total_steps, args.lr, args.lr_final)
        picks = rng.integers(0, len(train), size=args.batch * world)
        mine = picks[rank * args.batch : (rank + 1) * args.batch]
        a, b, gf, gb, *truth = (t.to(device) for t in train.batch(mine, crop, rng))
        if stage == 0:
            seen = jitter_gyro(gf, args.gyro_jitter, rng, args.gyro_jitter_share)
            loss = supervised_loss(model(a, b, seen), gf, *truth, hd_weight=args.supervised_hd_weight,
                                   levels_weight=args.supervised_levels_weight,
                                   proposal_weight=args.supervised_proposal_weight,
                                   map_weight=args.supervised_map_weight, seen=seen,
                                   flow_weight=args.supervised_flow_weight,
                                   map_base=args.supervised_map_base)
        else:
            seen = jitter_gyro(torch.cat([gf, gb]), args.gyro_jitter, rng, args.gyro_jitter_share)
            both = model(torch.cat([a, b]), torch.cat([b, a]), seen)
            forward, backward = split_outputs(both, a.shape[0])
            loss = total_loss(forward, backward, a, b, gf, gb, STAGE3 if stage == 3 else weights, use_occlusion=stage >= 2, use_census=stage >= 2)
        optimiser.zero_grad(set_to_none=True)
        loss.total.backward()
        torch.nn.utils.clip_grad_norm_(trained, 10.0)
        optimiser.step()
        step += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(stage=stage, loss=f"{loss.parts['total']:.4f}")
        if lead and (step % args.log_every == 0 or step == last_step):
            log.write(json.dumps({"step": step, "stage": stage, "lr": optimiser.param_groups[0]["lr"], "seconds": round(time.time() - started, 1), **loss.parts}) + "\n")
            log.flush()
        if lead and args.val and (step % args.val_every == 0 or step == last_step):
            report = validate(net, args.val, args.val_split, args.gyro_mode, args.val_limit)
            log.write(json.dumps({"step": step, "validation": report}) + "\n")
            log.flush()
            (bar.write if bar is not None else print)(f"step {step} {validation_line(report)}")
            checkpoint.save_weights(out / "validated" / f"step-{step}.pt", cfg, net, step, args.gyro_mode)
        if lead and (step % args.checkpoint_every == 0 or step == last_step):
            checkpoint.save(ckpt_path, cfg, net, optimiser, step, rng, args.gyro_mode)
    if bar is not None:
        bar.close()
    if log is not None:
        log.close()
    if distributed:
        torch.distributed.destroy_process_group()
    return 0


if __name__ == "__main__":
    sys.exit(main())
