//! The network runtime (gyrofuse-runtime): resizes, the homography fit, the graph contract and
//! runs of real graphs.
//!
//! Outside references here are hand-computed values (the resizes), a homography's own exact
//! field (the DLT fit) and the frame-size gyro field the identity network must return bit for
//! bit. Parity of tract with onnxruntime and PyTorch on the real graph is model/python/tests/
//! test_runtime_parity.py; the commands that run the network are tested in
//! model/cli/tests/network.rs. The fixtures and the script that writes them are in
//! tests/fixtures/runtime/. With `GYROFUSE_TINY_GYROFLOW=<onnx>` (a small GyroFlowPlus,
//! `make_fixtures.py --tiny-gyroflow`) the real graph also runs here, and
//! `GYROFUSE_RUNTIME_DUMP` / `GYROFUSE_RUNTIME_REFERENCE` write or compare its outputs
//! (scripts/test-runtime-aarch64.sh: aarch64 under qemu against x86).

use std::path::{Path, PathBuf};

use gyrofuse_runtime::homography::{fit_homography, fit_homography_to_points};
use gyrofuse_runtime::resize::{Taps, flow_to_planar, resize_planar, rgb8_to_planar};
use gyrofuse_runtime::{FlowModel, Options, Precision, RgbView, RuntimeError};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/runtime").join(name)
}

fn load(name: &str) -> Result<FlowModel, RuntimeError> {
    FlowModel::from_path(fixture(name), &Options::default())
}
/// A textured RGB8 frame with values over the whole range.
fn frame(w: usize, h: usize, seed: u32) -> Vec<u8> {
    (0..w * h * 3)
        .map(|i| {
            let (x, y, c) = ((i / 3) % w, (i / 3) / w, i % 3);
            let v = (x as f32 * 0.31 + seed as f32).sin() * (y as f32 * 0.17 + c as f32).cos();
            (127.5 + 127.0 * v) as u8
        })
        .collect()
}

/// The forward field `H p − p` of a homography on a `w × h` grid, interleaved.
fn field_of(hm: &[f64; 9], w: usize, h: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(2 * w * h);
    for y in 0..h {
        for x in 0..w {
            let (xf, yf) = (x as f64, y as f64);
            let z = hm[6] * xf + hm[7] * yf + hm[8];
            out.push(((hm[0] * xf + hm[1] * yf + hm[2]) / z - xf) as f32);
            out.push(((hm[3] * xf + hm[4] * yf + hm[5]) / z - yf) as f32);
        }
    }
    out
}

const KNOWN_H: [f64; 9] = [1.01, 0.012, -3.5, -0.008, 0.995, 2.25, 2.0e-5, -1.5e-5, 1.0];

// ------------------------------------------------------------------------------- resizes

#[test]
fn upsampling_matches_hand_computed_half_pixel_values() {
    // 2 → 4 along x: sources −0.25 (clamped to 0), 0.25, 0.75, 1.25 (upper tap clamped to 1).
    let row = [0.0f32, 10.0];
    assert_eq!(resize_planar(&row, 1, (2, 1), (4, 1), &[1.0]), [0.0, 2.5, 7.5, 10.0]);
    // 2×2 → 4×4: separable, so the (1, 1) output is 0.25·(0.75·a + 0.25·b) + ... by hand.
    let (a, b, c, d) = (0.0f32, 4.0, 8.0, 16.0);
    let out = resize_planar(&[a, b, c, d], 1, (2, 2), (4, 4), &[1.0]);
    let lerp = |p: f32, q: f32, t: f32| p * (1.0 - t) + q * t;
    let expect = |tx: f32, ty: f32| lerp(lerp(a, b, tx), lerp(c, d, tx), ty);
    assert!((out[5] - expect(0.25, 0.25)).abs() < 1e-6);
    assert!((out[4 + 2] - expect(0.75, 0.25)).abs() < 1e-6);
    assert!((out[15] - d).abs() < 1e-6);
    assert!((out[0] - a).abs() < 1e-6);
}

#[test]
fn downsampling_matches_hand_computed_half_pixel_values() {
    // 3 → 2: scale 1.5, sources 0.25 and 1.75.
    let out = resize_planar(&[0.0, 8.0, 16.0], 1, (3, 1), (2, 1), &[1.0]);
    assert_eq!(out, [2.0, 14.0]);
    // 800 → 384 (the mobile network's width): source of output 383 is 383.5·800/384 − 0.5.
    let t = Taps::new(800, 384);
    let src = 383.5f64 * 800.0 / 384.0 - 0.5;
    assert_eq!(t.lo[383], src.floor() as usize);
    assert!((f64::from(t.w_hi[383]) - src.fract()).abs() < 1e-4);
}

#[test]
fn frames_are_divided_by_255_and_fields_scaled_to_the_network_pixels() {
    // A 4×2 RGB frame to 2×1: each output averages a 2×2 block (sources 0.5, 2.5 and 0.5).
    let (w, h) = (4usize, 2usize);
    let data: Vec<u8> = (0..w * h * 3).map(|i| (i * 10) as u8).collect();
    let out = rgb8_to_planar(&data, (w, h), 3 * w, (2, 1));
    let px = |x: usize, y: usize, c: usize| f32::from(data[3 * (y * w + x) + c]) / 255.0;
    let block =
        |x: usize, c: usize| (px(x, 0, c) + px(x + 1, 0, c) + px(x, 1, c) + px(x + 1, 1, c)) / 4.0;
    for c in 0..3 {
        for x in 0..2 {
            assert!((out[c * 2 + x] - block(2 * x, c)).abs() < 1e-6, "channel {c} x {x}");
        }
    }
    // A constant field (3, −2) px at 8×6 is (1.5, −1.5) px at 4×4.5…: at 4×3 it is (1.5, −1).
    let field: Vec<f32> = (0..8 * 6).flat_map(|_| [3.0f32, -2.0]).collect();
    let g = flow_to_planar(&field, (8, 6), (4, 3));
    assert!(g[..12].iter().all(|v| (v - 1.5).abs() < 1e-6));
    assert!(g[12..].iter().all(|v| (v + 1.0).abs() < 1e-6));
}

// ------------------------------------------------------------------------------- DLT fit

#[test]
fn the_dlt_fit_recovers_a_homography_from_its_exact_field() {
    let (w, h) = (800usize, 600usize);
    let mut pairs = Vec::new();
    for y in (0..h).step_by(8) {
        for x in (0..w).step_by(8) {
            let (xf, yf) = (x as f64, y as f64);
            let z = KNOWN_H[6] * xf + KNOWN_H[7] * yf + 1.0;
            pairs.push([
                xf,
                yf,
                (KNOWN_H[0] * xf + KNOWN_H[1] * yf + KNOWN_H[2]) / z,
                (KNOWN_H[3] * xf + KNOWN_H[4] * yf + KNOWN_H[5]) / z,
            ]);
        }
    }
    let fit = fit_homography_to_points(&pairs).unwrap();
    for (got, want) in fit.iter().zip(&KNOWN_H) {
        assert!((got - want).abs() < 1e-6 * want.abs().max(1.0), "{fit:?}");
    }
    // From the f32 field the points move by at most f32 rounding: they still land within 1e-3 px.
    let fit = fit_homography(&field_of(&KNOWN_H, w, h), w, h, 8).unwrap();
    let map = |m: &[f64; 9], x: f64, y: f64| {
        let z = m[6] * x + m[7] * y + m[8];
        ((m[0] * x + m[1] * y + m[2]) / z, (m[3] * x + m[4] * y + m[5]) / z)
    };
    for (x, y) in [(0.0, 0.0), (799.0, 0.0), (0.0, 599.0), (799.0, 599.0), (400.0, 300.0)] {
        let (a, b) = (map(&fit, x, y), map(&KNOWN_H, x, y));
        assert!((a.0 - b.0).hypot(a.1 - b.1) < 1e-3, "({x}, {y}): {a:?} vs {b:?}");
    }
}

#[test]
fn the_dlt_fit_refuses_too_few_or_non_finite_points() {
    assert!(fit_homography_to_points(&[[0.0, 0.0, 1.0, 1.0]; 3]).is_none());
    let mut field = field_of(&KNOWN_H, 40, 40);
    field[0] = f32::NAN;
    assert!(fit_homography(&field, 40, 40, 8).is_none());
}

// ------------------------------------------------------------------------------- loading

#[test]
fn bytes_that_are_not_onnx_are_not_onnx() {
    for bytes in [&b"this is a text file, not a model"[..], &[], &[0xff; 64]] {
        let e = FlowModel::from_bytes(bytes, &Options::default()).unwrap_err();
        assert!(matches!(e, RuntimeError::NotOnnx(_)), "{e}");
        assert!(e.to_string().starts_with("not an ONNX model"), "{e}");
    }
}

#[test]
fn a_wrong_input_shape_is_a_shape_mismatch() {
    let e = load("wrong-shape.onnx").unwrap_err();
    match &e {
        RuntimeError::ShapeMismatch { name, expected, found } => {
            assert_eq!(name, "gyro_field");
            assert_eq!(expected, &[1, 2, 48, 64]);
            assert_eq!(found, "[1, 3, 48, 64]");
        }
        other => panic!("{other}"),
    }
    assert!(e.to_string().contains("gyro_field"), "{e}");
}

#[test]
fn missing_metadata_and_unsupported_operators_are_named() {
    let e = load("no-metadata.onnx").unwrap_err();
    assert!(matches!(e, RuntimeError::MissingMetadata("gyrofuse.gyro_mode")), "{e}");
    let e = load("unsupported.onnx").unwrap_err();
    assert!(matches!(&e, RuntimeError::UnsupportedOp(ops) if ops == &["NoSuchOperator"]), "{e}");
    assert!(e.to_string().contains("NoSuchOperator"), "{e}");
    let e = FlowModel::from_path("/nonexistent/model.onnx", &Options::default()).unwrap_err();
    assert!(
        matches!(e, RuntimeError::Io(..)) && e.to_string().contains("/nonexistent/model.onnx"),
        "{e}"
    );
}

#[test]
fn the_metadata_is_read() {
    let m = load("identity.onnx").unwrap();
    let info = m.info();
    assert_eq!((info.input_width, info.input_height), (64, 48));
    assert_eq!(info.gyro_mode, gyrofuse_core::FieldMode::Slerp);
    assert_eq!(info.precision, Precision::F32);
    assert_eq!(m.field_settings().mode, gyrofuse_core::FieldMode::Slerp);
}

// ------------------------------------------------------------------------------- running

#[test]
fn a_network_that_keeps_its_gyro_input_returns_the_frame_size_gyro_field_exactly() {
    // 100×70 frames into the 64×48 network and back: the residual is exactly 0, so the
    // frame-size outputs are the frame-size field bit for bit, whatever the resizes do.
    let (w, h) = (100usize, 70usize);
    let (a, b) = (frame(w, h, 1), frame(w, h, 2));
    let gyro = field_of(&KNOWN_H, w, h);
    for threads in [1, 2] {
        let m = FlowModel::from_path(fixture("identity.onnx"), &Options { threads }).unwrap();
        assert_eq!(m.info().threads, threads);
        let out =
            m.run(RgbView::new(&a, w, h).unwrap(), RgbView::new(&b, w, h).unwrap(), &gyro).unwrap();
        assert_eq!((out.width, out.height), (w, h));
        assert_eq!(out.flow, gyro);
        assert_eq!(out.homography_field, gyro);
        assert!(!m.info().has_network_flow);
        assert_eq!(out.network_flow, None);
        // fusion_map is the channel mean of the resized frame a: in [0, 1], frame size.
        assert_eq!(out.fusion_map.len(), w * h);
        assert!(out.fusion_map.iter().all(|v| (0.0..=1.0).contains(v)));
        let map = |m: &[f64; 9], x: f64, y: f64| {
            let z = m[6] * x + m[7] * y + m[8];
            ((m[0] * x + m[1] * y + m[2]) / z, (m[3] * x + m[4] * y + m[5]) / z)
        };
        for (x, y) in [(0.0, 0.0), (99.0, 69.0), (50.0, 10.0)] {
            let (p, q) = (map(&out.homography, x, y), map(&KNOWN_H, x, y));
            assert!((p.0 - q.0).hypot(p.1 - q.1) < 1e-3, "{p:?} vs {q:?}");
        }
    }
}

#[test]
fn the_optional_network_flow_output_is_read_and_resized_like_the_flow() {
    // network_flow = gyro_field + 1 px on both axes at 64×48: at 100×70 the residual is the
    // resize of a constant, so it is exactly 100/64 and 70/48 px on every pixel (to rounding).
    let (w, h) = (100usize, 70usize);
    let (a, b) = (frame(w, h, 1), frame(w, h, 2));
    let gyro = field_of(&KNOWN_H, w, h);
    let m = load("network-flow.onnx").unwrap();
    assert!(m.info().has_network_flow);
    let out =
        m.run(RgbView::new(&a, w, h).unwrap(), RgbView::new(&b, w, h).unwrap(), &gyro).unwrap();
    assert_eq!(out.flow, gyro);
    let network = out.network_flow.expect("the graph has network_flow");
    assert_eq!(network.len(), gyro.len());
    let step = [w as f32 / 64.0, h as f32 / 48.0];
    for (i, (n, g)) in network.iter().zip(&gyro).enumerate() {
        assert!((n - g - step[i % 2]).abs() < 1e-4, "value {i}: {n} − {g} is not {}", step[i % 2]);
    }
}

#[test]
fn frames_and_fields_of_the_wrong_size_are_refused() {
    let m = load("identity.onnx").unwrap();
    let (a, b) = (frame(10, 8, 1), frame(12, 8, 2));
    let e = m
        .run(RgbView::new(&a, 10, 8).unwrap(), RgbView::new(&b, 12, 8).unwrap(), &[0.0; 160])
        .unwrap_err();
    assert!(matches!(e, RuntimeError::FrameSize(_)) && e.to_string().contains("12×8"), "{e}");
    let e = m
        .run(RgbView::new(&a, 10, 8).unwrap(), RgbView::new(&a, 10, 8).unwrap(), &[0.0; 10])
        .unwrap_err();
    assert!(matches!(e, RuntimeError::FrameSize(_)), "{e}");
    assert!(matches!(RgbView::new(&a, 11, 8), Err(RuntimeError::FrameSize(_))));
    assert!(matches!(RgbView::with_stride(&a, 10, 8, 20), Err(RuntimeError::FrameSize(_))));
    assert!(matches!(RgbView::new(&[], 0, 8), Err(RuntimeError::FrameSize(_))));
}

/// The real graph (a tiny GyroFlowPlus) when `GYROFUSE_TINY_GYROFLOW` names it: it loads, its
/// outputs are finite, 2 threads agree with 1 within 1e-4 px, and its outputs are written to
/// `GYROFUSE_RUNTIME_DUMP` or compared with `GYROFUSE_RUNTIME_REFERENCE` (another machine's
/// dump) within 1e-4 px (flow, homography field) and 1e-5 (fusion map); measured x86-64 against
/// aarch64 under qemu: 5.7e-6 px, 4.8e-6 px, 1.8e-7.
#[test]
fn the_real_graph_runs_when_given() {
    let Some(path) = std::env::var_os("GYROFUSE_TINY_GYROFLOW") else {
        eprintln!("GYROFUSE_TINY_GYROFLOW not set: the real-graph run is skipped");
        return;
    };
    let (w, h) = (160usize, 120usize);
    let (a, b) = (frame(w, h, 3), frame(w, h, 4));
    let gyro = field_of(&[1.0, 0.004, 2.0, -0.003, 1.0, -1.0, 1e-5, 0.0, 1.0], w, h);
    let run = |threads| {
        let m = FlowModel::from_path(&path, &Options { threads }).unwrap();
        m.run(RgbView::new(&a, w, h).unwrap(), RgbView::new(&b, w, h).unwrap(), &gyro).unwrap()
    };
    let one = run(1);
    let two = run(2);
    let outputs = |o: &gyrofuse_runtime::FlowOutput| {
        let mut v = o.flow.clone();
        v.extend_from_slice(&o.fusion_map);
        v.extend_from_slice(&o.homography_field);
        v
    };
    let (v1, v2) = (outputs(&one), outputs(&two));
    assert!(v1.iter().all(|v| v.is_finite()));
    let worst = v1.iter().zip(&v2).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "1 vs 2 threads differ by {worst}");
    let residual = one.flow.iter().zip(&gyro).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max);
    eprintln!("real graph: max |flow − gyro| {residual:.4} px, 1 vs 2 threads {worst:.2e}");
    if let Some(dump) = std::env::var_os("GYROFUSE_RUNTIME_DUMP") {
        let bytes: Vec<u8> = v1.iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(&dump, bytes).unwrap();
    }
    if let Some(reference) = std::env::var_os("GYROFUSE_RUNTIME_REFERENCE") {
        let bytes = std::fs::read(&reference).unwrap();
        let r: Vec<f32> =
            bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(r.len(), v1.len());
        let n = one.flow.len();
        let part = |range: std::ops::Range<usize>| {
            v1[range.clone()]
                .iter()
                .zip(&r[range])
                .map(|(p, q)| (p - q).abs())
                .fold(0.0f32, f32::max)
        };
        let (flow, fusion, hfield) = (part(0..n), part(n..n + w * h), part(n + w * h..v1.len()));
        eprintln!(
            "against the reference: flow {flow:.2e} px, fusion map {fusion:.2e}, homography field {hfield:.2e} px"
        );
        assert!(flow < 1e-4 && hfield < 1e-4 && fusion < 1e-5, "{flow} {fusion} {hfield}");
    }
}

// ------------------------------------------------------------------------------- commands
