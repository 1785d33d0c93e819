"""Image-only baselines of the GHOF comparison, through OpenCV, writing predictions folders.

``python -m gyrofuse_py baselines --data DIR --method dis|dis-gyro|farneback|sift|orb --out PRED``
runs one method on every sample of a dataset folder (:mod:`gyrofuse_py.dataset`) and writes the
predictions folder ``gyrofuse eval --predictions NAME=PRED`` reads (the eval contract):

- ``PRED/<sample>/flow.flo``: the forward flow a → b at the frame size (every method: the dense
  methods' own flow, the homography methods' field of H);
- ``PRED/<sample>/homography.json``: ``{"h": [9 numbers, row-major]}`` mapping frame a's pixels to
  frame b's, ``H[2][2] = 1`` (homography methods only);
- ``PRED/method.json``: ``{"name", "kind": "flow"|"homography", "details", ...}`` with the
  parameters, the OpenCV version, the failed samples and the time per pair.

A homography method that fails on a sample (fewer than :data:`MIN_MATCHES` ratio-test matches,
no RANSAC model, or a degenerate one) writes nothing for it; it is listed in ``method.json``
under ``failures`` and ``gyrofuse eval`` scores it as identity and counts it.

Every method sees the 8-bit luma of the two frames (``cv2.COLOR_BGR2GRAY``, BT.601), nothing
else: no gyro, no camera — except ``dis-gyro``, a classical gyro-and-image reference (not one of
the paper's baselines): DIS on frame a and frame b pre-warped by the sample's SLERP gyro field
(``gyro_slerp_forward.flo``, written by ``gyrofuse gyro-fields`` from gyrofuse-core), its flow
the gyro field plus DIS's residual. It shows what the frames hold beyond the gyro field.

Pixel convention: OpenCV's flows and keypoints use the centre of the top-left pixel as origin,
x right, y down, the same as gyrofuse's.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .dataset import DatasetError, Sample, load_index
from .flo import FloError, read_flo, write_flo

DIS_PRESET = cv2.DISOPTICAL_FLOW_PRESET_MEDIUM
"""DIS preset: MEDIUM (OpenCV's middle preset: patch 8, stride 3, gradient-descent 25 iterations,
variational refinement 5 iterations, finest scale 1). ULTRAFAST/FAST lose accuracy on the large
motions of shaking phones; MEDIUM is the preset OpenCV's own optical-flow sample runs."""

FARNEBACK = {
    "pyr_scale": 0.5,
    "levels": 5,
    "winsize": 15,
    "iterations": 3,
    "poly_n": 5,
    "poly_sigma": 1.2,
    "flags": 0,
}
"""Farneback parameters: OpenCV's tutorial values (0.5, 15, 3, 5, 1.2, 0) except ``levels = 5``
instead of 3, so that the coarsest level (1/16 scale) still sees motions of 30-60 px at 800×600
inside one window; with 3 levels such motions are beyond the pyramid's reach."""

RATIO = 0.75
"""Lowe's ratio test: a match is kept when its distance is under 0.75 of the second best
(the value of OpenCV's feature-matching tutorial; Lowe's paper suggests 0.8)."""

RANSAC_THRESHOLD_PX = 3.0
"""RANSAC reprojection threshold, px (``cv2.findHomography``'s default)."""

RANSAC_MAX_ITERS = 2000
"""RANSAC iterations (``cv2.findHomography``'s default)."""

RANSAC_CONFIDENCE = 0.995
"""RANSAC confidence (``cv2.findHomography``'s default)."""

MIN_MATCHES = 10
"""Fewest ratio-test matches a homography is fitted to; fewer is a failure of the method."""

ORB_FEATURES = 2000
"""ORB keypoints per frame (OpenCV's default is 500, too few for 800×600 weather scenes)."""


@dataclass(frozen=True)
class Method:
    """One baseline: the CLI key, the report name, the predictions kind, a one-line summary."""

    key: str
    name: str
    kind: str
    details: str


METHODS: dict[str, Method] = {
    m.key: m
    for m in (
        Method("dis", "DIS", "flow", "cv2.DISOpticalFlow, preset MEDIUM, on 8-bit luma"),
        Method(
            "dis-gyro",
            "DIS on gyro-warped b",
            "flow",
            "the SLERP gyro field plus cv2.DISOpticalFlow (preset MEDIUM, 8-bit luma) from frame a "
            "to frame b warped by that field (cv2.remap bilinear, border replicated)",
        ),
        Method(
            "farneback",
            "Farneback",
            "flow",
            "cv2.calcOpticalFlowFarneback pyr_scale 0.5, levels 5, winsize 15, iterations 3, "
            "poly_n 5, poly_sigma 1.2, on 8-bit luma",
        ),
        Method(
            "sift",
            "SIFT+RANSAC",
            "homography",
            f"cv2.SIFT defaults, brute-force L2 2-NN, ratio {RATIO}, cv2.findHomography RANSAC "
            f"{RANSAC_THRESHOLD_PX} px, at least {MIN_MATCHES} matches, on 8-bit luma",
        ),
        Method(
            "orb",
            "ORB+RANSAC",
            "homography",
            f"cv2.ORB {ORB_FEATURES} features, brute-force Hamming 2-NN, ratio {RATIO}, "
            f"cv2.findHomography RANSAC {RANSAC_THRESHOLD_PX} px, at least {MIN_MATCHES} matches, "
            "on 8-bit luma",
        ),
    )
}


class MethodFailure(Exception):
    """A homography method found no usable model for a sample (the reason is the message)."""


def dis_flow(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """DIS flow a → b of two ``(H, W)`` uint8 images, ``(H, W, 2)`` float32 px."""
    dis = cv2.DISOpticalFlow_create(DIS_PRESET)
    return dis.calc(a, b, None)


GYRO_FIELD_FILE = "gyro_slerp_forward.flo"
"""The gyro field ``dis-gyro`` reads from each sample folder (frame a → b, px)."""


def warp_backward(image: np.ndarray, flow: np.ndarray) -> np.ndarray:
    """``out(p) = image(p + flow(p))``, bilinear, the border replicated: frame b seen from a."""
    h, w = flow.shape[:2]
    x, y = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    return cv2.remap(image, x + flow[..., 0], y + flow[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def dis_gyro_flow(a: np.ndarray, b: np.ndarray, gyro: np.ndarray) -> np.ndarray:
    """The gyro field plus DIS's flow from ``a`` to ``b`` warped by it, ``(H, W, 2)`` float32 px.
    (``b_w(p) = b(p + g(p))`` and ``a(p) ≈ b_w(p + r(p))`` give ``a(p) ≈ b(p + g(p) + r(p))``
    to first order in the residual ``r``.)"""
    if gyro.shape != a.shape + (2,):
        raise DatasetError(f"gyro field is {gyro.shape[1]}x{gyro.shape[0]}, the frames {a.shape[1]}x{a.shape[0]}")
    return (gyro + dis_flow(a, warp_backward(b, gyro))).astype(np.float32)


def farneback_flow(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Farneback flow a → b of two ``(H, W)`` uint8 images, ``(H, W, 2)`` float32 px."""
    return cv2.calcOpticalFlowFarneback(a, b, None, **FARNEBACK)


def feature_homography(a: np.ndarray, b: np.ndarray, key: str) -> tuple[np.ndarray, dict]:
    """Fits the homography mapping a's pixels to b's from ``key`` ("sift" or "orb") features.

    Returns ``(H, info)`` with ``H`` float64 3×3, ``H[2, 2] = 1``, and ``info`` the match and
    inlier counts; raises :class:`MethodFailure` when there is no usable model.
    """
    if key == "sift":
        detector, norm = cv2.SIFT_create(), cv2.NORM_L2
    elif key == "orb":
        detector, norm = cv2.ORB_create(nfeatures=ORB_FEATURES), cv2.NORM_HAMMING
    else:
        raise ValueError(f"not a feature method: {key!r}")
    kp_a, desc_a = detector.detectAndCompute(a, None)
    kp_b, desc_b = detector.detectAndCompute(b, None)
    info: dict = {"keypoints": [len(kp_a), len(kp_b)], "matches": 0, "inliers": 0}
    if desc_a is None or desc_b is None or len(kp_a) < 2 or len(kp_b) < 2:
        raise MethodFailure(f"too few keypoints ({len(kp_a)}, {len(kp_b)})")
    pairs = cv2.BFMatcher(norm).knnMatch(desc_a, desc_b, k=2)
    good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < RATIO * p[1].distance]
    info["matches"] = len(good)
    if len(good) < MIN_MATCHES:
        raise MethodFailure(f"{len(good)} matches after the ratio test, fewer than {MIN_MATCHES}")
    src = np.float32([kp_a[m.queryIdx].pt for m in good])
    dst = np.float32([kp_b[m.trainIdx].pt for m in good])
    h, mask = cv2.findHomography(
        src, dst, cv2.RANSAC, RANSAC_THRESHOLD_PX, maxIters=RANSAC_MAX_ITERS, confidence=RANSAC_CONFIDENCE
    )
    if h is None or mask is None:
        raise MethodFailure("RANSAC found no homography")
    info["inliers"] = int(mask.sum())
    h = np.asarray(h, np.float64)
    if not np.all(np.isfinite(h)) or abs(h[2, 2]) < 1e-12:
        raise MethodFailure("degenerate homography")
    return h / h[2, 2], info


def homography_flow(h: np.ndarray, width: int, height: int) -> np.ndarray:
    """The field of ``h`` (a's pixels → b's) on the ``width × height`` pixel grid: for pixel
    centre p = (x, y), ``(H p)_xy / (H p)_z − p``, float32 ``(height, width, 2)`` px.

    Raises :class:`MethodFailure` when the plane's horizon crosses the frame (``(H p)_z ≤ 0``
    somewhere), where the field is undefined.
    """
    x, y = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    den = h[2, 0] * x + h[2, 1] * y + h[2, 2]
    if not np.all(den > 1e-9):
        raise MethodFailure("homography maps part of the frame to infinity")
    u = (h[0, 0] * x + h[0, 1] * y + h[0, 2]) / den - x
    v = (h[1, 0] * x + h[1, 1] * y + h[1, 2]) / den - y
    return np.stack([u, v], axis=-1).astype(np.float32)


DENSE: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "dis": dis_flow,
    "farneback": farneback_flow,
}


def run_sample(key: str, sample: Sample, out: Path) -> dict:
    """Runs method ``key`` on one sample and writes its predictions under ``out/<sample>/``.

    Returns ``{"sample", "ok", "seconds" (luma conversion + method, no file I/O), ...}``; a failure
    leaves no files for the sample (stale ones from an earlier run are removed).
    """
    a_bgr, b_bgr = sample.image(1), sample.image(2)
    if a_bgr.shape != b_bgr.shape:
        raise DatasetError(f"{sample.folder}: img1 is {a_bgr.shape}, img2 is {b_bgr.shape}")
    height, width = a_bgr.shape[:2]
    folder = out / sample.name
    folder.mkdir(parents=True, exist_ok=True)
    for stale in ("flow.flo", "homography.json"):
        (folder / stale).unlink(missing_ok=True)
    start = time.perf_counter()
    a = cv2.cvtColor(a_bgr, cv2.COLOR_BGR2GRAY)
    b = cv2.cvtColor(b_bgr, cv2.COLOR_BGR2GRAY)
    result: dict = {"sample": sample.name, "category": sample.category}
    try:
        if key == "dis-gyro":
            path = sample.folder / GYRO_FIELD_FILE
            if not path.exists():
                raise DatasetError(f"{path}: missing (dis-gyro needs the gyro field: gyrofuse gyro-fields --data ...)")
            try:
                gyro = read_flo(path)
            except FloError as e:
                raise DatasetError(str(e)) from None
            flow, h, info = dis_gyro_flow(a, b, gyro), None, {}
        elif key in DENSE:
            flow, h, info = DENSE[key](a, b), None, {}
        else:
            h, info = feature_homography(a, b, key)
            flow = homography_flow(h, width, height)
    except MethodFailure as e:
        result.update(ok=False, reason=str(e), seconds=time.perf_counter() - start)
        return result
    result.update(ok=True, seconds=time.perf_counter() - start, **info)
    write_flo(folder / "flow.flo", flow)
    if h is not None:
        (folder / "homography.json").write_text(json.dumps({"h": [float(v) for v in h.ravel()]}) + "\n")
    return result


def _init_worker(threads: int) -> None:
    cv2.setNumThreads(threads)


def _run_one(args: tuple[str, Sample, Path]) -> dict:
    return run_sample(*args)


def run(data: Path, key: str, out: Path, split: str | None, jobs: int, threads: int) -> dict:
    """Runs method ``key`` on the samples of ``data`` in ``split`` (all when ``None``), ``jobs``
    processes with ``threads`` OpenCV threads each; writes ``out`` and returns ``method.json``."""
    method = METHODS[key]
    samples = [s for s in load_index(data) if split is None or s.split == split]
    if not samples:
        raise DatasetError(f"{data}: no samples in split {split!r}")
    out.mkdir(parents=True, exist_ok=True)
    tasks = [(key, s, out) for s in samples]
    wall = time.perf_counter()
    if jobs <= 1:
        _init_worker(threads)
        results = [_progress(i, len(tasks), _run_one(t)) for i, t in enumerate(tasks)]
    else:
        with ProcessPoolExecutor(jobs, initializer=_init_worker, initargs=(threads,)) as pool:
            results = [_progress(i, len(tasks), r) for i, r in enumerate(pool.map(_run_one, tasks))]
    wall = time.perf_counter() - wall
    failures = [{"sample": r["sample"], "reason": r["reason"]} for r in results if not r["ok"]]
    seconds = [r["seconds"] for r in results]
    report = {
        "name": method.name,
        "kind": method.kind,
        "details": method.details,
        "opencv": cv2.__version__,
        "parameters": _parameters(key),
        "samples": len(results),
        "failures": len(failures),
        "failed": failures,
        "seconds_per_pair": float(np.mean(seconds)),
        "opencv_threads": threads,
        "jobs": jobs,
        "wall_seconds": wall,
    }
    if method.kind == "homography":
        ok = [r for r in results if r["ok"]]
        report["median_matches"] = float(np.median([r["matches"] for r in ok])) if ok else None
        report["median_inliers"] = float(np.median([r["inliers"] for r in ok])) if ok else None
    (out / "method.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


def _parameters(key: str) -> dict:
    if key == "dis":
        return {"preset": "MEDIUM"}
    if key == "dis-gyro":
        return {"preset": "MEDIUM", "gyro_field": GYRO_FIELD_FILE}
    if key == "farneback":
        return dict(FARNEBACK)
    common = {
        "ratio": RATIO,
        "ransac_threshold_px": RANSAC_THRESHOLD_PX,
        "ransac_max_iters": RANSAC_MAX_ITERS,
        "ransac_confidence": RANSAC_CONFIDENCE,
        "min_matches": MIN_MATCHES,
    }
    return {"detector": "SIFT (defaults)", **common} if key == "sift" else {"orb_features": ORB_FEATURES, **common}


def _progress(i: int, n: int, result: dict) -> dict:
    if sys.stderr.isatty() or i + 1 == n or (i + 1) % 50 == 0:
        print(f"\r{i + 1}/{n} samples", end="\n" if i + 1 == n else "", file=sys.stderr, flush=True)
    return result


def main(argv: list[str] | None = None) -> int:
    """The ``baselines`` command; returns the exit status (0, or 1 on a dataset error)."""
    p = argparse.ArgumentParser(prog="python -m gyrofuse_py baselines", description=__doc__.split("\n")[0])
    p.add_argument("--data", type=Path, required=True, help="dataset folder (index.json)")
    p.add_argument("--method", choices=sorted(METHODS), required=True)
    p.add_argument("--out", type=Path, required=True, help="predictions folder (created)")
    p.add_argument("--split", default="test", help="index split to run on; 'all' for every sample")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--threads", type=int, default=1, help="OpenCV threads per worker (default 1: one core)")
    args = p.parse_args(argv)
    try:
        report = run(
            args.data,
            args.method,
            args.out,
            None if args.split == "all" else args.split,
            max(1, args.jobs),
            max(1, args.threads),
        )
    except DatasetError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(
        f"{report['name']}: {report['samples']} samples, {report['failures']} failures, "
        f"{report['seconds_per_pair'] * 1000:.0f} ms per pair ({report['opencv_threads']} OpenCV "
        f"thread(s)), wrote {args.out}",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")
    sys.exit(main())
