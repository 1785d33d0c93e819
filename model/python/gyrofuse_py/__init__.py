"""Python side of gyrofuse: the GyroFlow+ network and its training, and the benchmark tooling.

- :mod:`gyrofuse_py.net`: the network in PyTorch, what its exported graph holds.
- :mod:`gyrofuse_py.training`: data, losses, training, prediction, ONNX export, int8, parity.
- :mod:`gyrofuse_py.diagnostics`: probes of what the network can learn; nothing shipped.

- :mod:`gyrofuse_py.flo`: Middlebury ``.flo`` files (read, write).
- :mod:`gyrofuse_py.dataset`: the dataset folder of ``gyrofuse synth`` (``index.json``, samples).
- :mod:`gyrofuse_py.baselines`: image-only baselines through OpenCV (DIS, Farneback,
  SIFT/ORB + RANSAC homographies), writing the predictions folders that ``gyrofuse eval`` reads.
- :mod:`gyrofuse_py.ghof`: the converter from the official GHOF benchmark arrays to that folder
  format.

Conventions everywhere (docs/conventions.md, the eval contract): a flow is the forward flow
a → b in pixels, stored as float32 ``(H, W, 2)`` arrays of ``(u, v)``; pixel coordinates have
their origin at the centre of the top-left pixel, x right, y down; images are 8-bit. The
network's tensors follow the same conventions in ``(N, C, H, W)`` (:mod:`gyrofuse_py.net`).
"""

__all__ = ["flo", "dataset", "baselines", "ghof", "net", "training", "diagnostics"]
