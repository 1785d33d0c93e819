//! The commands that run the network (`flow`, `align`, `bench-network`) and the training gyro
//! fields they must agree with, on the runtime's fixtures (model/runtime/tests/fixtures/runtime/)
//! and the shipped int8 graph on the real recording.
//!
//! Outside references: the core's gyro field as `gyrofuse gyro-fields` writes it for training
//! (the identity network must return it bit for bit) and the core's warp (`align`).

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use support::Scratch;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime/tests/fixtures/runtime").join(name)
}

fn scratch(name: &str) -> Scratch {
    Scratch::new("gyrofuse-network", name)
}

fn gyrofuse(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofuse")).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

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

/// One synthetic sample (200×150, no movers) in `scratch(name)/d`: (the scratch folder,
/// dataset, sample folder).
fn tiny_sample(name: &str) -> (Scratch, PathBuf, PathBuf) {
    let dir = scratch(name);
    let profile = dir.join("quarter.toml");
    std::fs::write(&profile, QUARTER_PROFILE).unwrap();
    let data = dir.join("d");
    let _ = std::fs::remove_dir_all(&data);
    let args = [
        "synth",
        "--out",
        s(&data),
        "--count",
        "1",
        "--camera",
        s(&profile),
        "--no-movers",
        "--seed",
        "3",
    ];
    let run = gyrofuse(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let sample = data.join("sample_00000");
    assert!(sample.join("img1.png").is_file());
    (dir, data, sample)
}

/// `gyrofuse flow` of `model` on the sample's pair 1 → 2 into `out`, with `extra` arguments.
fn flow_of_pair_1(model: &Path, sample: &Path, out: &Path, extra: &[&str]) -> Output {
    let recording = sample.join("recording.txt");
    let mut args = vec!["flow", "--model", s(model), "--log", s(&recording), "--frames", s(sample)];
    args.extend(["--pair", "1", "--out", s(out)]);
    args.extend(extra);
    gyrofuse(&args)
}

fn read_flo(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn flow_with_a_gyro_keeping_network_writes_the_training_gyro_field() {
    let (dir, data, sample) = tiny_sample("flow");
    // The field the network is trained with: `gyrofuse gyro-fields` (mode slerp).
    let run = gyrofuse(&["gyro-fields", "--data", s(&data), "--split", "all", "--mode", "slerp"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let out = dir.join("flow.flo");
    let png = dir.join("flow.png");
    let run = flow_of_pair_1(&fixture("identity.onnx"), &sample, &out, &["--png", s(&png)]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(read_flo(&out), read_flo(&sample.join("gyro_slerp_forward.flo")));
    assert!(png.is_file());
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("homography 1→2") && stdout.lines().count() == 4, "{stdout}");
}

#[test]
fn flow_writes_the_network_flow_and_refuses_it_for_a_graph_without_it() {
    let (dir, _, sample) = tiny_sample("network-flow");
    let (out, network) = (dir.join("flow.flo"), dir.join("network.flo"));
    let run_with =
        |model: &Path| flow_of_pair_1(model, &sample, &out, &["--network-flow", s(&network)]);
    // The fixture's network_flow is its gyro field plus 1 px at 64×48: at 200×150 the flow
    // plus 200/64 and 150/48 px.
    let run = run_with(&fixture("network-flow.onnx"));
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let values = |path: &Path| -> Vec<f32> {
        read_flo(path)[12..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let (flow, net) = (values(&out), values(&network));
    assert_eq!(flow.len(), 2 * 200 * 150);
    assert_eq!(net.len(), flow.len());
    let step = [200.0 / 64.0, 150.0 / 48.0];
    for (i, (n, f)) in net.iter().zip(&flow).enumerate() {
        assert!((n - f - step[i % 2]).abs() < 1e-4, "value {i}: {n} − {f}");
    }
    std::fs::remove_file(&network).unwrap();
    let run = run_with(&fixture("identity.onnx"));
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("has no network_flow output"), "{stderr}");
    assert!(!network.exists());
}

#[test]
fn align_by_gyro_beats_no_alignment_and_the_flow_of_the_gyro_field_agrees() {
    let (dir, _, sample) = tiny_sample("align");
    let out = dir.join("out");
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
        let line = stdout
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{method}:")))
            .expect(method);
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
    std::env::var_os("GYROFUSE_DATA").map(PathBuf::from).unwrap_or_else(|| {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/xiaomi-cc9-20200109")
    })
}

/// The shipped int8 network on the real recording through `gyrofuse align`: on pairs 100 → 101
/// and 140 → 141 the fused flow aligns frame b onto frame a with a PSNR at least 0.2 dB above the
/// gyro field's. The outside reference is the gyro field of gyrofuse-core (the core's own
/// per-row warp); measured with `gyrofuse eval --real` over pairs 99–149: +0.59 to +1.86 dB,
/// every pair (docs/network.md), and here +0.99 and +0.94 dB. The network shipped before the
/// homography decoder's registration step returned the gyro field and fails (pair 100: 20.748
/// against 20.752 dB).
#[test]
#[ignore = "minutes in an unoptimised build: scripts/test-all.sh --only network runs it in release"]
fn the_shipped_network_aligns_the_real_recording_better_than_the_gyro_field() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let model = root.join("weights/gyroflow-mobile-int8.onnx");
    let camera = root.join("cameras/xiaomi-mi-cc9-pro.toml");
    let data = real_data();
    let (log, frames) = (data.join("gyro_dump.txt"), data.join("frames"));
    for pair in ["100", "140"] {
        let out = scratch(&format!("real-{pair}"));
        let args = [
            "align",
            "--model",
            s(&model),
            "--log",
            s(&log),
            "--camera",
            s(&camera),
            "--frames",
            s(&frames),
        ];
        let run =
            gyrofuse(&[&args[..], &["--pair", pair, "--by", "all", "--out", s(&out)]].concat());
        assert!(run.status.success(), "pair {pair}: {}", String::from_utf8_lossy(&run.stderr));
        let stdout = String::from_utf8_lossy(&run.stdout).to_string();
        let psnr = |method: &str| -> f64 {
            let line = stdout
                .lines()
                .find(|l| l.trim_start().starts_with(&format!("{method}:")))
                .expect(method);
            line.split("PSNR").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap()
        };
        let (gyro, flow) = (psnr("gyro"), psnr("flow"));
        eprintln!("pair {pair}: PSNR gyro field {gyro:.3} dB, fused flow {flow:.3} dB");
        assert!(
            flow > gyro + 0.2,
            "pair {pair}: fused flow {flow} dB against the gyro field's {gyro} dB\n{stdout}"
        );
    }
}

#[test]
fn bad_models_and_arguments_are_named_and_exit_non_zero() {
    let (dir, _, sample) = tiny_sample("bad");
    let text = dir.join("model.txt");
    std::fs::write(&text, "not a model").unwrap();
    let recording = sample.join("recording.txt");
    let out = dir.join("f.flo");
    let base = |model: &Path, pair: &str| {
        let mut v: Vec<String> =
            ["flow", "--model", s(model), "--log", s(&recording), "--frames", s(&sample)]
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
    let align: Vec<String> =
        ["align", "--log", s(&recording), "--frames", s(&sample), "--pair", "1", "--by", "flow"]
            .iter()
            .map(|x| x.to_string())
            .chain(["--out".into(), s(&dir.join("o")).into()])
            .collect();
    fails(align, "needs --model");
}

#[test]
fn bench_network_times_every_node_within_the_run() {
    let run = gyrofuse(&[
        "bench-network",
        "--model",
        s(&fixture("identity.onnx")),
        "--runs",
        "2",
        "--nodes",
        "3",
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(run.status.success(), "{stdout}{}", String::from_utf8_lossy(&run.stderr));
    // The load time and, on Linux, the peak memory: a positive number of MiB, and less than a
    // few GiB for a graph of four nodes (the tool and tract included).
    let peak: f64 = stdout
        .split("peak resident memory of the process so far: ")
        .nth(1)
        .and_then(|tail| tail.split(" MiB").next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no peak memory in {stdout}"));
    assert!(peak > 1.0 && peak < 4096.0, "peak {peak} MiB");
    assert!(stdout.contains(" ms (parse, optimise, plan)"), "{stdout}");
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
