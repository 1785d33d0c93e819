"""Parity of the device runtime (``gyrofuse flow``: tract-onnx 0.23.10 in
``gyrofuse_runtime``, its own resizes, residual and homography fit in Rust) with the same
pair run through ``gyrofuse_py.training.predict.run_pair`` — once on onnxruntime (the outside
reference for the graph) and once on PyTorch (the network the graph was exported from).

The network is the ``mobile`` preset (288×384) with every parameter perturbed by N(0, 0.02²)
(``torch.manual_seed(11)``), exported by ``gyrofuse_py.training.export.export``; the pair is a fresh
800×600 ``gyrofuse synth`` sample with its frame-size SLERP gyro field from
``gyrofuse gyro-fields``, so both sides get the same frames and field and each does its own
pre- and post-processing.

Tolerances: the frame-size flow, network flow (``--network-flow``, before the motion search) and
homography field within 1e-3 px of onnxruntime and of
PyTorch (max abs over 960,000 values; the f32 kernels sum in different orders), the fitted
homography mapping the four corners and the centre within 2e-4 px of the reference's. The flow's
tolerance was 2e-4 px until the network's input became its local contrast
(``layers.local_contrast``): that divides each pixel's difference from its 9×9 mean by the local
contrast, down to 0.01 of full scale, so the runtimes' different summation of the box means
(about 1e-7 relative) comes out up to 100× larger. Measured here (x86-64), with it: tract vs
onnxruntime 2.3e-4 px (flow), 7.6e-6 px (homography field), 8.8e-6 px (H); vs PyTorch 3.6e-4,
1.3e-5, 1.7e-5 px (without it, the shipped graph: 2.5e-5 px and 1.7e-5 px for the flow).

The registration step of the homography decoder (``hd_solver``, gyrofuse_py.net.registration)
and the motion search (``motion_search``) are left out of that perturbed graph: the step's
float32 Gauss–Newton solve divides the rounding of sums over the frame by the frame's contrast,
and with random weights its start is pixels off; the search is a decision that flips at a few
pixels for the runtimes' last-bit differences (below). The second test runs the shipped f32 model
(model/weights/, both on) on a synthetic pair with moving objects: the homography field, the
network flow before the search and the fitted homography's corners within 5e-2 px of onnxruntime and of PyTorch (measured 2.4e-3 and
6.3e-3 px; over the pairs of seeds 5–9 before the search, 5.4e-4 to 1.6e-2 px; PyTorch in
float64 against float32 differs by 0.5–2·10⁻³ px at the input size: the solve's four
iteratively reweighted steps stop short of their fixed point on purpose, docs/network.md, so a
last-bit difference in the first step comes out of the fourth larger), and the searched flow by
the rule of gyrofuse_py.training.parity (end points within 5e-2 px on average and 0.5 px at the
99th percentile; measured against onnxruntime 1.7e-3 and 2.4e-3 px, no pixel beyond 1 px). A
third test checks that rule on flows made here.
Skipped when torch or onnxruntime is not installed.
"""

from __future__ import annotations

import subprocess
import tempfile
import unittest
from pathlib import Path
from types import SimpleNamespace

import numpy as np

try:
    import onnxruntime as ort
    import torch
except ImportError:  # pragma: no cover - the environment decides
    ort = torch = None

from gyrofuse_py.flo import read_flo

FLOW_TOL_PX = 1e-3
POINT_TOL_PX = 2e-4
SOLVER_TOL_PX = 5e-2
"""Flow, homography field and corner tolerance of the shipped graph, registration step on."""


class OrtNet:
    """``run_pair``'s network interface (``cfg``, ``__call__``) over an onnxruntime session."""

    def __init__(self, path: Path, cfg):
        self.cfg = cfg
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])

    def __call__(self, a, b, g):
        flow, fmap, hfield, network = self.session.run(
            ["flow", "fusion_map", "homography_field", "network_flow"],
            {"frame_a": a.numpy(), "frame_b": b.numpy(), "gyro_field": g.numpy()},
        )
        return SimpleNamespace(flow=torch.from_numpy(flow), fusion_map=torch.from_numpy(fmap), homography_field=torch.from_numpy(hfield),
                               network_flow=torch.from_numpy(network))


def apply(h: np.ndarray, x: float, y: float) -> np.ndarray:
    p = h.reshape(3, 3) @ np.array([x, y, 1.0])
    return p[:2] / p[2]


@unittest.skipIf(torch is None, "torch or onnxruntime not installed")
class RuntimeParity(unittest.TestCase):
    def test_gyrofuse_flow_matches_onnxruntime_and_pytorch(self):
        from gyrofuse_py.net.config import preset
        from gyrofuse_py.training.export import export
        from gyrofuse_py.net.model import GyroFlowPlus

        with tempfile.TemporaryDirectory(prefix="gyrofuse-parity-") as tmp:
            tmp = Path(tmp)
            torch.manual_seed(11)
            net = GyroFlowPlus(preset("mobile", overrides=["hd_solver=false", "motion_search=false"]))
            with torch.no_grad():
                for p in net.parameters():
                    p.add_(torch.randn_like(p) * 0.02)
            net.eval()
            model = tmp / "mobile.onnx"
            export(net, model, "slerp")
            self.check(tmp, model, net, ["--no-movers"], FLOW_TOL_PX, POINT_TOL_PX)

    def test_the_shipped_graph_with_its_registration_step(self):
        from gyrofuse_py.training.checkpoint import load_network

        root = Path(__file__).resolve().parents[3]
        net, _ = load_network(root / "model" / "weights" / "gyroflow-mobile.pt")
        self.assertTrue(net.cfg.hd_solver)
        with tempfile.TemporaryDirectory(prefix="gyrofuse-parity-") as tmp:
            self.check(Path(tmp), root / "model" / "weights" / "gyroflow-mobile-f32.onnx", net, [], SOLVER_TOL_PX, SOLVER_TOL_PX)

    def test_the_searched_flow_rule_rejects_flips_and_offsets(self):
        """training/parity.py's rule, on flows made here: 1e-3 px of noise and 0.5 % of the pixels
        flipped by 3 px agree; 1.5 % flipped by 1.2 px (p99), every pixel off by 0.05 px on
        each axis (mean) or a NaN do not."""
        from gyrofuse_py.training.parity import disagreements, searched_gap

        rng = np.random.default_rng(2)
        flow = rng.normal(0.0, 2.0, (600, 800, 2))
        self.assertEqual(disagreements(searched_gap(flow, flow + rng.normal(0.0, 1e-3, flow.shape))), [])
        few, many = flow.copy(), flow.copy()
        few[:3, :, 0] += 3.0  # 3 of 600 rows: 0.5 % of the pixels
        many[:9, :, 1] += 1.2  # 1.5 %
        gap = searched_gap(flow, few)
        self.assertEqual(disagreements(gap), [])
        self.assertAlmostEqual(gap.flipped, 0.005)
        self.assertAlmostEqual(gap.largest, 3.0)
        self.assertEqual([m.split()[0] for m in disagreements(searched_gap(flow, many))], ["99th"])
        self.assertEqual([m.split()[0] for m in disagreements(searched_gap(flow, flow + 5e-2))], ["mean"])
        self.assertTrue(disagreements(searched_gap(flow, flow * np.nan)))

    def check(self, tmp: Path, model: Path, net, synth_flags: list, flow_tol: float, point_tol: float):
        """``gyrofuse flow`` on ``model`` against onnxruntime and PyTorch (``net``) on one fresh
        ``gyrofuse synth`` pair (seed 5, ``synth_flags``). The flow of a network with the motion
        search must meet the searched-flow rule of training/parity.py instead of ``flow_tol``."""
        from gyrofuse_py.training.data import gyro_fields, gyrofuse_binary, read_rgb, select
        from gyrofuse_py.training.parity import disagreements, searched_gap
        from gyrofuse_py.training.predict import run_pair

        data = tmp / "synth"
        run = subprocess.run(
            [gyrofuse_binary(), "synth", "--out", str(data), "--count", "1", *synth_flags, "--supersample", "1", "--seed", "5"],
            capture_output=True, text=True,
        )
        self.assertEqual(run.returncode, 0, run.stderr)
        (sample,) = select(data, "all")
        _, gyro, _ = next(gyro_fields([sample], "slerp", keep=True))
        a, b = read_rgb(sample.folder / "img1.png"), read_rgb(sample.folder / "img2.png")

        out, hfield, network = tmp / "flow.flo", tmp / "hfield.flo", tmp / "network.flo"
        run = subprocess.run(
            [gyrofuse_binary(), "flow", "--model", str(model), "--log", str(sample.folder / "recording.txt"),
             "--frames", str(sample.folder), "--pair", "1", "--out", str(out), "--homography-field", str(hfield),
             "--network-flow", str(network)],
            capture_output=True, text=True,
        )
        self.assertEqual(run.returncode, 0, run.stderr)
        rows = [line for line in run.stdout.splitlines() if line.startswith("[")]
        h_tract = np.array([[float(v) for v in r.strip("[]").split(",")] for r in rows])
        flow_tract, hfield_tract, network_tract = read_flo(out), read_flo(hfield), read_flo(network)

        refs = {"onnxruntime": run_pair(OrtNet(model, net.cfg), a, b, gyro), "pytorch": run_pair(net, a, b, gyro)}
        h, w = gyro.shape[:2]
        for name, ref in refs.items():
            with self.subTest(reference=name):
                d_flow = float(np.abs(flow_tract - ref["flow"]).max())
                d_hfield = float(np.abs(hfield_tract - ref["homography_field"]).max())
                d_network = float(np.abs(network_tract - ref["network_flow"]).max())
                corners = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1), (w / 2, h / 2)]
                d_h = max(float(np.linalg.norm(apply(h_tract, x, y) - apply(ref["homography"], x, y))) for x, y in corners)
                gap = searched_gap(flow_tract, ref["flow"]) if net.cfg.motion_search else None
                flow_text = f"{d_flow:.2e} px" if gap is None else str(gap)
                print(f"tract vs {name}: flow {flow_text}, network flow {d_network:.2e} px, homography field {d_hfield:.2e} px, "
                      f"H corners {d_h:.2e} px")
                # The network changes the flow (it is not the gyro field), so agreement is not trivial.
                self.assertGreater(float(np.abs(ref["flow"] - gyro).max()), 0.1)
                if gap is None:
                    self.assertLess(d_flow, flow_tol)
                else:
                    self.assertEqual(disagreements(gap), [])
                self.assertLess(d_hfield, flow_tol)
                # Before any search, the network's own flow is held to the flow's tolerance.
                self.assertLess(d_network, flow_tol)
                self.assertLess(d_h, point_tol)


if __name__ == "__main__":
    unittest.main()
