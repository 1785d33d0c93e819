//! The network runtime (`gyrofuse_model::runtime`) and the `flow` and `align` commands.
//!
//! Outside references here are hand-computed values (the resizes), a homography's own exact
//! field (the DLT fit), the core's gyro field as `gyrofuse gyro-fields` writes it for training
//! (the identity network must return it bit for bit) and the core's warp (`align`). Parity of
//! tract with onnxruntime and PyTorch on the real graph is model/python/tests/
//! test_runtime_parity.py. The fixtures and the script that writes them are in
//! tests/fixtures/runtime/. With `GYROFUSE_TINY_GYROFLOW=<onnx>` (a small GyroFlowPlus,
//! `make_fixtures.py --tiny-gyroflow`) the real graph also runs here, and
//! `GYROFUSE_RUNTIME_DUMP` / `GYROFUSE_RUNTIME_REFERENCE` write or compare its outputs
//! (scripts/test-runtime-aarch64.sh: aarch64 under qemu against x86).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gyrofuse_model::runtime::homography::{fit_homography, fit_homography_to_points};
use gyrofuse_model::runtime::resize::{Taps, flow_to_planar, resize_planar, rgb8_to_planar};
use gyrofuse_model::runtime::{FlowModel, Options, Precision, RgbView, RuntimeError};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/runtime").join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrofuse-runtime-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn gyrofuse(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofuse")).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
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
    let block = |x: usize, c: usize| (px(x, 0, c) + px(x + 1, 0, c) + px(x, 1, c) + px(x + 1, 1, c)) / 4.0;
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
    assert!(matches!(e, RuntimeError::Io(..)) && e.to_string().contains("/nonexistent/model.onnx"), "{e}");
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
        let out = m.run(RgbView::new(&a, w, h).unwrap(), RgbView::new(&b, w, h).unwrap(), &gyro).unwrap();
        assert_eq!((out.width, out.height), (w, h));
        assert_eq!(out.flow, gyro);
        assert_eq!(out.homography_field, gyro);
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
fn frames_and_fields_of_the_wrong_size_are_refused() {
    let m = load("identity.onnx").unwrap();
    let (a, b) = (frame(10, 8, 1), frame(12, 8, 2));
    let e = m.run(RgbView::new(&a, 10, 8).unwrap(), RgbView::new(&b, 12, 8).unwrap(), &[0.0; 160]).unwrap_err();
    assert!(matches!(e, RuntimeError::FrameSize(_)) && e.to_string().contains("12×8"), "{e}");
    let e = m.run(RgbView::new(&a, 10, 8).unwrap(), RgbView::new(&a, 10, 8).unwrap(), &[0.0; 10]).unwrap_err();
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
    let outputs = |o: &gyrofuse_model::runtime::FlowOutput| {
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
        let r: Vec<f32> = bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(r.len(), v1.len());
        let n = one.flow.len();
        let part = |range: std::ops::Range<usize>| {
            v1[range.clone()].iter().zip(&r[range]).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max)
        };
        let (flow, fusion, hfield) = (part(0..n), part(n..n + w * h), part(n + w * h..v1.len()));
        eprintln!(
            "against the reference: flow {flow:.2e} px, fusion map {fusion:.2e}, homography field {hfield:.2e} px"
        );
        assert!(flow < 1e-4 && hfield < 1e-4 && fusion < 1e-5, "{flow} {fusion} {hfield}");
    }
}

// ------------------------------------------------------------------------------- commands

/// A Mi CC9 Pro at 200×150 for a fast synthetic sample.
const QUARTER_PROFILE: &str = r#"
name = "mi-cc9-quarter"
[stream]
width = 200
height = 150
[intrinsics]
fx = 143.46335
fy = 143.7612
cx = 101.127525
cy = 76.8778
skew = -0.17435
[orientation]
sensor_orientation = 90
facing = "back"
[timing]
readout_ns = 33312000
gyro_time_offset_ns = 0
readout_direction = "top-to-bottom"
row_instant = "exposure-start"
"#;

/// One synthetic sample (200×150, no movers) in `scratch(name)/d`: (dataset, sample folder).
fn tiny_sample(name: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let profile = dir.join("quarter.toml");
    std::fs::write(&profile, QUARTER_PROFILE).unwrap();
    let data = dir.join("d");
    let _ = std::fs::remove_dir_all(&data);
    let args = ["synth", "--out", s(&data), "--count", "1", "--camera", s(&profile), "--no-movers", "--seed", "3"];
    let run = gyrofuse(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let sample = data.join("sample_00000");
    assert!(sample.join("img1.png").is_file());
    (data, sample)
}

fn read_flo(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn flow_with_a_gyro_keeping_network_writes_the_training_gyro_field() {
    let (data, sample) = tiny_sample("flow");
    // The field the network is trained with: `gyrofuse gyro-fields` (mode slerp).
    let run = gyrofuse(&["gyro-fields", "--data", s(&data), "--split", "all", "--mode", "slerp"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let out = scratch("flow").join("flow.flo");
    let png = scratch("flow").join("flow.png");
    let model = fixture("identity.onnx");
    let recording = sample.join("recording.txt");
    let args = [
        "flow",
        "--model",
        s(&model),
        "--log",
        s(&recording),
        "--frames",
        s(&sample),
        "--pair",
        "1",
        "--out",
        s(&out),
        "--png",
        s(&png),
    ];
    let run = gyrofuse(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(read_flo(&out), read_flo(&sample.join("gyro_slerp_forward.flo")));
    assert!(png.is_file());
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("homography 1→2") && stdout.lines().count() == 4, "{stdout}");
}

#[test]
fn align_by_gyro_beats_no_alignment_and_the_flow_of_the_gyro_field_agrees() {
    let (_, sample) = tiny_sample("align");
    let out = scratch("align").join("out");
    let model = fixture("identity.onnx");
    let recording = sample.join("recording.txt");
    let args = [
        "align",
        "--model",
        s(&model),
        "--log",
        s(&recording),
        "--frames",
        s(&sample),
        "--pair",
        "1",
        "--by",
        "all",
        "--margin",
        "8",
        "--out",
        s(&out),
    ];
    let run = gyrofuse(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    let psnr = |method: &str| -> f64 {
        let line = stdout.lines().find(|l| l.trim_start().starts_with(&format!("{method}:"))).expect(method);
        line.split("PSNR").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap()
    };
    for method in ["none", "gyro", "homography", "flow"] {
        for kind in ["aligned", "ghost", "error"] {
            assert!(out.join(format!("{kind}-{method}.png")).is_file(), "{kind}-{method}.png");
        }
    }
    // The gyro field explains the camera's rotation: aligned frames are far closer than raw ones.
    assert!(psnr("gyro") > psnr("none") + 3.0, "{stdout}");
    // The identity network's flow is the gyro field: resampling by it (here) and the core's
    // per-row homography warp must agree closely.
    assert!((psnr("flow") - psnr("gyro")).abs() < 0.5, "{stdout}");
    assert!(psnr("homography") > psnr("none"), "{stdout}");
}

/// The real recording (`$GYROFUSE_DATA`, else `../shared/data/xiaomi-cc9-20200109`).
fn real_data() -> PathBuf {
    std::env::var_os("GYROFUSE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/xiaomi-cc9-20200109"))
}

/// The shipped int8 network on the real recording through `gyrofuse align`: on pairs 100 → 101
/// and 140 → 141 the fused flow aligns frame b onto frame a with a PSNR at least 0.2 dB above the
/// gyro field's. The outside reference is the gyro field of gyrofuse-core (the core's own
/// per-row warp); measured with `gyrofuse eval --real` over pairs 99–149: +0.59 to +1.86 dB,
/// every pair (docs/network.md), and here +0.99 and +0.94 dB. The network shipped before the
/// homography decoder's registration step returned the gyro field and fails (pair 100: 20.748
/// against 20.752 dB).
#[test]
fn the_shipped_network_aligns_the_real_recording_better_than_the_gyro_field() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = root.join("weights/gyroflow-mobile-int8.onnx");
    let camera = root.join("cameras/xiaomi-mi-cc9-pro.toml");
    let data = real_data();
    let (log, frames) = (data.join("gyro_dump.txt"), data.join("frames"));
    for pair in ["100", "140"] {
        let out = scratch(&format!("real-{pair}"));
        let args = ["align", "--model", s(&model), "--log", s(&log), "--camera", s(&camera), "--frames", s(&frames)];
        let run = gyrofuse(&[&args[..], &["--pair", pair, "--by", "all", "--out", s(&out)]].concat());
        assert!(run.status.success(), "pair {pair}: {}", String::from_utf8_lossy(&run.stderr));
        let stdout = String::from_utf8_lossy(&run.stdout).to_string();
        let psnr = |method: &str| -> f64 {
            let line = stdout.lines().find(|l| l.trim_start().starts_with(&format!("{method}:"))).expect(method);
            line.split("PSNR").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap()
        };
        let (gyro, flow) = (psnr("gyro"), psnr("flow"));
        eprintln!("pair {pair}: PSNR gyro field {gyro:.3} dB, fused flow {flow:.3} dB");
        assert!(flow > gyro + 0.2, "pair {pair}: fused flow {flow} dB against the gyro field's {gyro} dB\n{stdout}");
    }
}

#[test]
fn bad_models_and_arguments_are_named_and_exit_non_zero() {
    let (_, sample) = tiny_sample("bad");
    let dir = scratch("bad");
    let text = dir.join("model.txt");
    std::fs::write(&text, "not a model").unwrap();
    let recording = sample.join("recording.txt");
    let out = dir.join("f.flo");
    let base = |model: &Path, pair: &str| {
        let mut v: Vec<String> = ["flow", "--model", s(model), "--log", s(&recording), "--frames", s(&sample)]
            .iter()
            .map(|x| x.to_string())
            .collect();
        v.extend(["--pair".into(), pair.into(), "--out".into(), s(&out).into()]);
        v
    };
    let fails = |args: Vec<String>, needle: &str| {
        let run = Command::new(env!("CARGO_BIN_EXE_gyrofuse")).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&run.stderr).to_string();
        assert!(!run.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    fails(base(&text, "1"), "not an ONNX model");
    fails(base(&dir.join("missing.onnx"), "1"), "missing.onnx");
    fails(base(&fixture("wrong-shape.onnx"), "1"), "gyro_field");
    fails(base(&fixture("identity.onnx"), "5"), "no frame numbered 5");
    let align: Vec<String> = ["align", "--log", s(&recording), "--frames", s(&sample), "--pair", "1", "--by", "flow"]
        .iter()
        .map(|x| x.to_string())
        .chain(["--out".into(), s(&dir.join("o")).into()])
        .collect();
    fails(align, "needs --model");
}

#[test]
fn bench_network_times_every_node_within_the_run() {
    let run = gyrofuse(&["bench-network", "--model", s(&fixture("identity.onnx")), "--runs", "2", "--nodes", "3"]);
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(run.status.success(), "{stdout}{}", String::from_utf8_lossy(&run.stderr));
    let total: f64 = stdout
        .split(" ms per run")
        .next()
        .and_then(|head| head.rsplit(": ").next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no total in {stdout}"));
    // The operator table: | op | nodes | ms | share |, shares summing to 100 %.
    let rows: Vec<Vec<&str>> = stdout
        .lines()
        .skip_while(|l| !l.starts_with("| operator"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| l.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    assert!(!rows.is_empty(), "no operator rows in {stdout}");
    let ms: f64 = rows.iter().map(|r| r[2].parse::<f64>().unwrap()).sum();
    let share: f64 = rows.iter().map(|r| r[3].trim_end_matches(" %").parse::<f64>().unwrap()).sum();
    assert!((share - 100.0).abs() < 0.5, "shares sum to {share}:\n{stdout}");
    // Medians of nodes against the median of totals: loose, but a node timed outside the run fails.
    assert!(ms <= total * 1.5 + 1.0, "nodes {ms} ms within the run's {total} ms:\n{stdout}");
    assert!(stdout.contains("| slowest node | operator | ms |"), "{stdout}");
    let bad = gyrofuse(&["bench-network", "--model", s(&fixture("identity.onnx")), "--runs", "0"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--runs"));
}
