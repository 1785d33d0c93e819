"""The ``checkpoint.pt`` of a training run: written by :mod:`.train`, read by :mod:`.train`
(``--resume``, ``--init``), :mod:`.predict` and :mod:`.export`.

A checkpoint is a ``torch.save`` dict: ``config`` (``NetConfig.to_dict()``), ``model`` (the state
dict), ``optimiser``, ``step``, ``rng`` (numpy's bit generator state), ``torch_rng`` and
``gyro_mode``; the shipped ``model/weights/gyroflow-mobile.pt`` keeps only ``config``, ``model``,
``step`` and ``gyro_mode`` (``export --save-weights``), as do the weights ``train`` keeps at each
validation (:func:`save_weights`). Nothing here trains or runs a network.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import torch

from ..net.config import with_overrides
from ..net.model import GyroFlowPlus


def save(path: Path, cfg, net: torch.nn.Module, optimiser: torch.optim.Optimizer, step: int,
         rng: np.random.Generator, gyro_mode: str) -> None:
    """Writes the checkpoint of a run at ``step`` to ``path``, through a temporary file beside it
    so that a run stopped while writing keeps its previous checkpoint."""
    tmp = path.with_suffix(".tmp")
    torch.save({"config": cfg.to_dict(), "model": net.state_dict(), "optimiser": optimiser.state_dict(), "step": step,
                "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(), "gyro_mode": gyro_mode}, tmp)
    os.replace(tmp, path)


def save_weights(path: Path, cfg, net: torch.nn.Module, step: int, gyro_mode: str, **extra) -> None:
    """The weights alone at ``step`` (``config``, ``model``, ``step``, ``gyro_mode`` and ``extra``:
    what ``export`` and ``--init`` read) to ``path``, through a temporary file beside it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    torch.save({"config": cfg.to_dict(), "model": net.state_dict(), "step": step, "gyro_mode": gyro_mode, **extra}, tmp)
    os.replace(tmp, path)


def of_shape(path: str | Path, cfg, option: str, device) -> dict | None:
    """The checkpoint dict at ``path`` if it holds a network of ``cfg``'s shape; else ``None``,
    with the reason printed for ``option``."""
    if not Path(path).is_file():
        print(f"{option}: no checkpoint at {path}", file=sys.stderr)
        return None
    ckpt = torch.load(path, map_location=device, weights_only=False)
    if ckpt["config"] != cfg.to_dict():
        print(f"{option}: {path} is a {ckpt['config']['name']} network of another shape", file=sys.stderr)
        return None
    return ckpt


def load_weights(path: str | Path, net: torch.nn.Module, option: str, device) -> dict | None:
    """Loads the weights of the checkpoint at ``path`` into ``net`` and returns its dict; ``None``,
    with the reason printed for ``option``, when there is none or its weights do not fit. The
    weights must fit, not the config: a fine-tuning may change the fields that have no weights
    (the input size, the fusion floors, the registration step)."""
    if not Path(path).is_file():
        print(f"{option}: no checkpoint at {path}", file=sys.stderr)
        return None
    ckpt = torch.load(path, map_location=device, weights_only=False)
    try:
        net.load_state_dict(ckpt["model"])
    except (KeyError, RuntimeError) as e:
        print(f"{option}: the weights of {path} do not fit this network: {str(e).splitlines()[0]}", file=sys.stderr)
        return None
    return ckpt


def load_network(path: str | Path, device: str = "cpu", overrides: list[str] | None = None) -> tuple[GyroFlowPlus, dict]:
    """A network (in eval mode) and its checkpoint dict from ``checkpoint.pt``; ``overrides``
    (``KEY=VALUE``, :func:`~gyrofuse_py.net.config.parse_override`) change its config first (for
    fields without weights, such as ``hd_solver``), and the returned dict's ``config`` says what
    was built."""
    ckpt = torch.load(path, map_location=device, weights_only=False)
    cfg = with_overrides(ckpt["config"], overrides)
    ckpt["config"] = cfg.to_dict()
    net = GyroFlowPlus(cfg)
    net.load_state_dict(ckpt["model"])
    net.eval()
    return net, ckpt
