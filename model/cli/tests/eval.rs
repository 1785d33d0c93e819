//! `gyrofuse eval` checked against answers computed here, independently of the harness:
//!
//! - (the metrics on hand-made fields and points: model/eval/tests/metrics.rs);
//! - end to end on a tiny synthetic dataset (200×150, rendered by `gyrofuse synth` with a
//!   quarter-size Mi CC9 profile, no movers): identity's AEPE is the mean ground-truth flow
//!   magnitude over valid pixels; a predictions folder holding the ground truth scores AEPE 0
//!   and a PME equal to the bilinear-sampling error computed here (bounded by 1e-3 px); the gyro
//!   fields beat identity on RE; a missing prediction is a failure scored as identity; Avg is
//!   the mean of the category means; the JSON round-trips and `--compare` shows every method;
//! - a prediction with one NaN (in a .flo, a homography.json, or H's field) is a failure
//!   scored exactly as identity, and the category mean is worked out here from that;
//! - `--model`: the runtime's fixtures run in-process score their outputs exactly as the
//!   fields they are known to return (the gyro field that `gyrofuse gyro-fields` writes for
//!   training; that field plus a constant), worked out here;
//! - every kind of bad input exits non-zero with its cause named;
//! - on 3 pairs of the real recording, the SLERP gyro field raises the PSNR of frame a warped
//!   onto b above identity's (the known figures on pairs 99..=149: 18.96 → 22.02 dB,
//!   docs/real-recording.md), every method scored over the same pixels; with a 5 px shift and
//!   no margin, both methods' PSNRs equal `photometric::psnr_rgb8` of the frames cropped here
//!   to the common 795 columns.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use support::Scratch;

use gyrofuse_eval::report::Report;

fn gyrofuse(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofuse")).args(args).output().unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = gyrofuse(args);
    assert!(
        out.status.success(),
        "gyrofuse {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn fails_with(args: &[&str], needle: &str) {
    let out = gyrofuse(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "gyrofuse {args:?} succeeded");
    assert!(stderr.contains(needle), "gyrofuse {args:?}: {stderr:?} does not name {needle:?}");
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn scratch(name: &str) -> Scratch {
    Scratch::new("gyrofuse-eval", name)
}

// ---------------------------------------------------------------- metrics by hand

// ---------------------------------------------------------------- end to end on synth

/// A quarter-size Mi CC9 Pro: K scaled by 1/4 about the pixel-centre convention,
/// c' = (c + ½)/4 − ½.
const SMALL_PROFILE: &str = r#"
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

/// Samples in the tiny dataset: two per category.
const COUNT: usize = 10;

/// The tiny dataset, rendered once for every test of this file.
fn dataset() -> &'static Path {
    static DATA: OnceLock<PathBuf> = OnceLock::new();
    DATA.get_or_init(|| {
        let dir = scratch("data").keep();
        let profile = dir.join("small.toml");
        std::fs::write(&profile, SMALL_PROFILE).unwrap();
        let data = dir.join("synth");
        let count = COUNT.to_string();
        ok(&[
            "synth",
            "--out",
            s(&data),
            "--count",
            &count,
            "--camera",
            s(&profile),
            "--no-movers",
            "--seed",
            "5",
        ]);
        data
    })
}

fn read_mask(path: &Path) -> Vec<bool> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Grayscale);
    buf[..info.buffer_size()].iter().map(|v| *v == 255).collect()
}

fn read_flo(path: &Path) -> (usize, usize, Vec<f32>) {
    gyrofuse_io::flo::read(&std::fs::read(path).unwrap()).unwrap()
}

fn samples(data: &Path) -> Vec<(String, String)> {
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data.join("index.json")).unwrap()).unwrap();
    index["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (e["sample"].as_str().unwrap().to_string(), e["category"].as_str().unwrap().to_string())
        })
        .collect()
}

fn value(report: &Report, method: &str, sample: &str, key: &str) -> Option<f64> {
    let m = report.methods.iter().find(|m| m.name == method).unwrap();
    let s = m.per_sample.iter().find(|s| s.sample == sample).unwrap();
    s.values[key]
}

/// Bilinear sample of an interleaved field at a sub-pixel point, written here independently.
fn bilinear(flow: &[f32], w: usize, x: f64, y: f64) -> (f64, f64) {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let at = |xi: f64, yi: f64, c: usize| f64::from(flow[2 * (yi as usize * w + xi as usize) + c]);
    let c = |c| {
        (1.0 - fy) * ((1.0 - fx) * at(x0, y0, c) + fx * at(x0 + 1.0, y0, c))
            + fy * ((1.0 - fx) * at(x0, y0 + 1.0, c) + fx * at(x0 + 1.0, y0 + 1.0, c))
    };
    (c(0), c(1))
}

fn runtime_fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../runtime/tests/fixtures/runtime").join(name)
}

/// Mean end-point error of `flow` against `truth` over the `valid` pixels, written here.
fn aepe_of(flow: &[f32], truth: &[f32], valid: &[bool]) -> f64 {
    let (sum, n) = flow
        .chunks_exact(2)
        .zip(truth.chunks_exact(2))
        .zip(valid)
        .filter(|(_, v)| **v)
        .fold((0.0f64, 0usize), |(s, n), ((f, t), _)| {
            (s + f64::from(f[0] - t[0]).hypot(f64::from(f[1] - t[1])), n + 1)
        });
    sum / n as f64
}

#[test]
fn a_model_runs_in_process_and_each_output_is_scored_as_a_method() {
    let data = dataset();
    let work = scratch("model");
    // The training's gyro fields, written beside each sample: what the identity fixture
    // returns and the network-flow fixture's network_flow adds 1 px (at 64×48) to.
    ok(&["gyro-fields", "--data", s(data), "--split", "all", "--mode", "slerp"]);
    let json = work.join("report.json");
    let (identity, network) =
        (runtime_fixture("identity.onnx"), runtime_fixture("network-flow.onnx"));
    let run = gyrofuse(&[
        "eval",
        "--data",
        s(data),
        "--method",
        "gyro-slerp",
        "--model",
        s(&identity),
        "--model",
        s(&network),
        "--threads",
        "2",
        "--out",
        s(&json),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("identity.onnx: no network_flow output"), "{stderr}");
    let report = Report::load(&json).unwrap();
    let names: Vec<&str> = report.methods.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "gyro-slerp",
            "identity flow",
            "identity homography field",
            "network-flow flow",
            "network-flow network flow",
            "network-flow homography field"
        ]
    );
    let step = [200.0f32 / 64.0, 150.0 / 48.0];
    for (name, _) in samples(data) {
        let dir = data.join(&name);
        let (_, _, gyro) = read_flo(&dir.join("gyro_slerp_forward.flo"));
        let (_, _, truth) = read_flo(&dir.join("flow.flo"));
        let valid = read_mask(&dir.join("valid.png"));
        let expected = aepe_of(&gyro, &truth, &valid);
        for method in
            ["gyro-slerp", "identity flow", "identity homography field", "network-flow flow"]
        {
            let got = value(&report, method, &name, "aepe").unwrap();
            assert!(
                (got - expected).abs() <= 1e-9 * expected,
                "{name} {method}: {got} vs {expected}"
            );
        }
        for key in ["pme", "camera_epe"] {
            assert_eq!(
                value(&report, "identity flow", &name, key),
                value(&report, "gyro-slerp", &name, key)
            );
        }
        let shifted: Vec<f32> = gyro.iter().enumerate().map(|(i, g)| g + step[i % 2]).collect();
        let expected = aepe_of(&shifted, &truth, &valid);
        let got = value(&report, "network-flow network flow", &name, "aepe").unwrap();
        assert!(
            (got - expected).abs() <= 1e-5 * expected,
            "{name}: network flow {got} vs {expected}"
        );
    }

    // Bad input names its cause.
    fails_with(
        &["eval", "--data", s(data), "--model", "/nonexistent/m.onnx"],
        "/nonexistent/m.onnx",
    );
    fails_with(
        &["eval", "--data", s(data), "--model", s(&identity), "--model", s(&identity)],
        "\"identity flow\" is named twice",
    );
}

#[test]
fn end_to_end_on_a_tiny_synthetic_dataset() {
    let data = dataset();
    let work = scratch("e2e");
    let list = samples(data);
    assert_eq!(list.len(), COUNT);

    // A predictions folder holding the ground truth itself, and one missing two samples.
    let gt_pred = work.join("gt");
    let partial = work.join("partial");
    for (i, (name, _)) in list.iter().enumerate() {
        std::fs::create_dir_all(gt_pred.join(name)).unwrap();
        std::fs::copy(data.join(name).join("flow.flo"), gt_pred.join(name).join("flow.flo"))
            .unwrap();
        if i >= 2 {
            std::fs::create_dir_all(partial.join(name)).unwrap();
            std::fs::write(
                partial.join(name).join("homography.json"),
                r#"{"h": [1,0,0, 0,1,0, 0,0,1]}"#,
            )
            .unwrap();
        }
    }
    std::fs::write(
        partial.join("method.json"),
        r#"{"name": "I", "kind": "homography", "details": "identity H"}"#,
    )
    .unwrap();
    let (json, md) = (work.join("report.json"), work.join("report.md"));
    let gt_arg = format!("truth={}", s(&gt_pred));
    let partial_arg = format!("partial={}", s(&partial));
    let stdout = ok(&[
        "eval",
        "--data",
        s(data),
        "--method",
        "identity",
        "--method",
        "gyro-banded",
        "--method",
        "gyro-slerp",
        "--method",
        "gyro-per-row",
        "--predictions",
        &gt_arg,
        "--predictions",
        &partial_arg,
        "--threads",
        "2",
        "--out",
        s(&json),
        "--markdown",
        s(&md),
    ]);
    let report = Report::load(&json).unwrap();
    assert_eq!(report.categories, ["RE", "Dark", "Fog", "Rain", "Snow"]);
    assert_eq!(std::fs::read_to_string(&md).unwrap(), stdout);

    let mut worst_pme_gt = 0.0f64;
    for (name, category) in &list {
        let dir = data.join(name);
        let (w, _, gt) = read_flo(&dir.join("flow.flo"));
        let valid = read_mask(&dir.join("valid.png"));
        // Identity's AEPE: the mean ground-truth magnitude over valid pixels.
        let (sum, n) = gt
            .chunks_exact(2)
            .zip(&valid)
            .filter(|(_, v)| **v)
            .fold((0.0f64, 0usize), |(s, n), (uv, _)| {
                (s + f64::from(uv[0]).hypot(f64::from(uv[1])), n + 1)
            });
        let expected = sum / n as f64;
        let got = value(&report, "identity", name, "aepe").unwrap();
        assert!(
            (got - expected).abs() <= 1e-9 * expected,
            "{name}: identity AEPE {got} vs {expected}"
        );

        // The ground truth as a prediction: AEPE 0, and PME the bilinear-sampling error of the
        // flow at the sub-pixel points, computed here.
        assert_eq!(value(&report, "truth", name, "aepe"), Some(0.0));
        assert_eq!(value(&report, "truth", name, "pck1"), Some(1.0));
        let points: Vec<[f64; 4]> =
            serde_json::from_slice(&std::fs::read(dir.join("points.json")).unwrap()).unwrap();
        let pme: f64 = points
            .iter()
            .map(|p| {
                let (u, v) = bilinear(&gt, w, p[0], p[1]);
                (p[0] + u - p[2]).hypot(p[1] + v - p[3])
            })
            .sum::<f64>()
            / points.len() as f64;
        let got = value(&report, "truth", name, "pme").unwrap();
        assert!((got - pme).abs() < 1e-9, "{name}: PME of the truth {got} vs {pme} computed here");
        worst_pme_gt = worst_pme_gt.max(got);

        // The gyro fields beat identity on RE (no movers in this dataset).
        if category == "RE" {
            for m in ["gyro-banded", "gyro-slerp", "gyro-per-row"] {
                for key in ["aepe", "pme", "camera_epe"] {
                    let (g, i) = (
                        value(&report, m, name, key).unwrap(),
                        value(&report, "identity", name, key).unwrap(),
                    );
                    assert!(g < i, "{name}: {m} {key} {g} is not below identity's {i}");
                }
            }
        }
    }
    eprintln!("largest PME of the ground truth sampled bilinearly: {worst_pme_gt:.2e} px");
    assert!(worst_pme_gt < 1e-3, "bilinear sampling of the truth at the points: {worst_pme_gt} px");

    // The partial homography method: two failures, scored as identity; the others equal
    // identity too (identity H).
    let partial = report.methods.iter().find(|m| m.name == "partial").unwrap();
    assert_eq!((partial.failures, partial.kind.as_str()), (2, "homography"));
    assert!(
        partial.per_sample[0].failure.as_ref().unwrap().contains("no flow.flo or homography.json")
    );
    for (name, _) in &list {
        for key in ["aepe", "pme", "camera_epe"] {
            let (p, i) = (
                value(&report, "partial", name, key).unwrap(),
                value(&report, "identity", name, key).unwrap(),
            );
            assert!((p - i).abs() < 1e-9, "{name} {key}: {p} vs identity {i}");
        }
    }

    // Avg is the mean of the category means, each the mean over that category's samples.
    for m in &report.methods {
        let mut means = Vec::new();
        for c in &report.categories {
            let v: Vec<f64> = m
                .per_sample
                .iter()
                .filter(|s| &s.category == c)
                .map(|s| s.values["aepe"].unwrap())
                .collect();
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            assert!((m.scores["aepe"][c].unwrap() - mean).abs() < 1e-12);
            means.push(mean);
        }
        let avg = means.iter().sum::<f64>() / means.len() as f64;
        assert!((m.scores["aepe"]["Avg"].unwrap() - avg).abs() < 1e-12);
    }

    // JSON round trip, and --compare shows every method of both reports.
    let again = work.join("again.json");
    report.save(&again).unwrap();
    assert_eq!(Report::load(&again).unwrap(), report);
    let original: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let rewritten: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&again).unwrap()).unwrap();
    assert_eq!(original, rewritten);
    let re_only = work.join("re.json");
    let renamed = format!("truth-again={}", s(&gt_pred));
    ok(&[
        "eval",
        "--data",
        s(data),
        "--categories",
        "re",
        "--predictions",
        &renamed,
        "--out",
        s(&re_only),
    ]);
    let second = Report::load(&re_only).unwrap();
    assert_eq!(second.categories, ["RE"]);
    assert_eq!(second.methods[0].samples, 2);
    let compare = ok(&["eval", "--compare", s(&json), s(&re_only)]);
    for m in report.methods.iter().chain(&second.methods) {
        assert!(compare.contains(&format!("| {} |", m.name)), "--compare lacks {}", m.name);
    }
    for title in ["AEPE", "PCK-1px", "PCK-5px", "PME", "Camera-motion"] {
        assert!(compare.contains(title), "--compare lacks the {title} table");
    }
    assert!(compare.contains("| method | RE | Dark | Fog | Rain | Snow | Avg |"));
}

#[test]
fn a_non_finite_prediction_is_a_failure_scored_as_identity() {
    // The ground truth as predictions, with one NaN in sample 0's flow: that sample must be a
    // failure scored exactly as identity (not averaged over the other samples only), the
    // others score AEPE 0. A homography method: sample 0's H has a NaN written as Python's
    // json.dump writes it, sample 1's null (JavaScript's NaN), sample 2's maps every pixel
    // through infinity (last row 0 0 0: a finite H whose field is not), the rest are identity.
    let data = dataset();
    let work = scratch("nan");
    let list = samples(data);
    let (flows, homs) = (work.join("flows"), work.join("homs"));
    for (i, (name, _)) in list.iter().enumerate() {
        std::fs::create_dir_all(flows.join(name)).unwrap();
        std::fs::create_dir_all(homs.join(name)).unwrap();
        let (w, h, mut gt) = read_flo(&data.join(name).join("flow.flo"));
        if i == 0 {
            gt[2 * (h / 2 * w + w / 2) + 1] = f32::NAN;
        }
        let mut bytes = Vec::new();
        gyrofuse_io::flo::write(&mut bytes, w, h, &gt).unwrap();
        std::fs::write(flows.join(name).join("flow.flo"), bytes).unwrap();
        let hm = match i {
            0 => r#"{"h": [NaN, 0, 0, 0, 1, 0, 0, 0, 1], "note": "NaN in a string stays"}"#,
            1 => r#"{"h": [1, 0, 0, 0, 1, 0, 0, 0, null]}"#,
            2 => r#"{"h": [1, 0, 0, 0, 1, 0, 0, 0, 0]}"#,
            _ => r#"{"h": [1, 0, 0, 0, 1, 0, 0, 0, 1]}"#,
        };
        std::fs::write(homs.join(name).join("homography.json"), hm).unwrap();
    }
    std::fs::write(homs.join("method.json"), r#"{"kind": "homography"}"#).unwrap();
    let json = work.join("r.json");
    let (fa, ha) = (format!("nan-flow={}", s(&flows)), format!("nan-h={}", s(&homs)));
    let stdout = ok(&[
        "eval",
        "--data",
        s(data),
        "--method",
        "identity",
        "--predictions",
        &fa,
        "--predictions",
        &ha,
        "--out",
        s(&json),
    ]);
    let report = Report::load(&json).unwrap();
    let method = |n: &str| report.methods.iter().find(|m| m.name == n).unwrap();
    let (flow_m, h_m, identity) = (method("nan-flow"), method("nan-h"), method("identity"));
    assert_eq!((flow_m.failures, h_m.failures), (1, 3));
    let why = flow_m.per_sample[0].failure.as_deref().unwrap();
    assert!(why.contains("non-finite values in") && why.contains("flow.flo"), "{why}");
    for (i, what) in [(0, "homography.json"), (1, "homography.json"), (2, "the field of")] {
        let why = h_m.per_sample[i].failure.as_deref().unwrap();
        assert!(why.contains("non-finite values in") && why.contains(what), "sample {i}: {why}");
    }
    assert!(flow_m.non_finite.is_empty() && h_m.non_finite.is_empty());
    // The failed samples score as identity, every metric; the others as predicted.
    for (i, (name, _)) in list.iter().enumerate() {
        for key in ["aepe", "pck1", "pck5", "pme", "pme_pck1", "camera_epe"] {
            let id = value(&report, "identity", name, key);
            assert!(id.is_some_and(f64::is_finite), "{name} {key}: identity {id:?}");
            if i == 0 {
                assert_eq!(value(&report, "nan-flow", name, key), id, "{name} {key}");
            }
            if i < 3 || key == "aepe" {
                assert_eq!(value(&report, "nan-h", name, key), id, "{name} {key}");
            }
        }
        if i > 0 {
            assert_eq!(value(&report, "nan-flow", name, "aepe"), Some(0.0));
        }
    }
    // So the category mean of sample 0's category is the mean of identity's AEPE on sample 0
    // and truth's (0) on the others, worked out here.
    let category = &list[0].1;
    let in_category: Vec<&String> =
        list.iter().filter(|(_, c)| c == category).map(|(n, _)| n).collect();
    let expected =
        value(&report, "identity", &list[0].0, "aepe").unwrap() / in_category.len() as f64;
    let got = flow_m.scores["aepe"][category].unwrap();
    assert!((got - expected).abs() < 1e-12, "{category}: {got} vs {expected}");
    assert!(identity.scores["aepe"]["Avg"].is_some());
    assert!(stdout.contains("| nan-flow | flow | 10 | 1 | 0 |"), "{stdout}");

    // A non-finite ground truth at a pixel its mask counts is an error naming the file.
    let bad = work.join("bad-truth");
    let (name, _) = &list[0];
    std::fs::create_dir_all(bad.join(name)).unwrap();
    for f in ["valid.png", "points.json"] {
        std::fs::copy(data.join(name).join(f), bad.join(name).join(f)).unwrap();
    }
    let valid = read_mask(&data.join(name).join("valid.png"));
    let (w, h, mut gt) = read_flo(&data.join(name).join("flow.flo"));
    let at = valid.iter().position(|v| *v).unwrap();
    gt[2 * at] = f32::INFINITY;
    let mut bytes = Vec::new();
    gyrofuse_io::flo::write(&mut bytes, w, h, &gt).unwrap();
    std::fs::write(bad.join(name).join("flow.flo"), bytes).unwrap();
    let index =
        serde_json::json!({"samples": [{"sample": name, "category": "RE", "split": "test"}]});
    std::fs::write(bad.join("index.json"), index.to_string()).unwrap();
    fails_with(&["eval", "--data", s(&bad), "--method", "identity"], "non-finite flow at pixel");
}

// ---------------------------------------------------------------- bad input

#[test]
fn every_bad_input_names_its_cause() {
    let data = dataset();
    let work = scratch("bad");
    let d = s(data);
    let sample = &samples(data)[0].0;
    fails_with(&["eval", "--data", d, "--method", "raft"], "unknown method \"raft\"");
    fails_with(&["eval", "--data", s(&work.join("nowhere")), "--method", "identity"], "index.json");
    fails_with(&["eval", "--data", d, "--predictions", "x"], "NAME=DIR");
    fails_with(&["eval", "--data", d, "--predictions", "x=/nonexistent/folder"], "is not a folder");
    fails_with(&["eval", "--data", d, "--split", "train"], "no samples of split \"train\"");

    // A malformed .flo, and a .flo of the wrong size, in a predictions folder.
    let bad = work.join("bad");
    std::fs::create_dir_all(bad.join(sample)).unwrap();
    std::fs::write(bad.join(sample).join("flow.flo"), b"PIEH0000").unwrap();
    let arg = format!("bad={}", s(&bad));
    fails_with(&["eval", "--data", d, "--predictions", &arg], "malformed .flo");
    let mut small = Vec::new();
    gyrofuse_io::flo::write(&mut small, 10, 10, &[0.0; 200]).unwrap();
    std::fs::write(bad.join(sample).join("flow.flo"), small).unwrap();
    fails_with(
        &["eval", "--data", d, "--predictions", &arg],
        "the flow is 10×10 but the sample is 200×150",
    );
    std::fs::remove_file(bad.join(sample).join("flow.flo")).unwrap();
    std::fs::write(bad.join(sample).join("homography.json"), r#"{"h": [1, 2]}"#).unwrap();
    fails_with(&["eval", "--data", d, "--predictions", &arg], "needs {\"h\": [9 numbers");

    // --compare on something that is not a report; a bad --pairs in real mode.
    let junk = work.join("junk.json");
    std::fs::write(&junk, "{\"format\": 3}").unwrap();
    fails_with(&["eval", "--compare", s(&junk)], "not a gyrofuse eval report");
    fails_with(&["eval", "--compare", s(&work.join("missing.json"))], "missing.json");
    fails_with(
        &["eval", "--real", "--log", s(&junk), "--frames", s(&work), "--pairs", "5..2"],
        "--pairs must be A..B",
    );
}

// ---------------------------------------------------------------- the real recording

fn data_dir() -> PathBuf {
    std::env::var_os("GYROFUSE_DATA").map(PathBuf::from).unwrap_or_else(|| {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/xiaomi-cc9-20200109")
    })
}

fn frame_rgb(n: u64) -> (usize, usize, Vec<u8>) {
    let path = data_dir().join(format!("frames/RE_frame-{n}.jpg"));
    let mut decoder =
        jpeg_decoder::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let rgb = decoder.decode().unwrap();
    let info = decoder.info().unwrap();
    (usize::from(info.width), usize::from(info.height), rgb)
}

fn write_flow(path: &Path, w: usize, h: usize, uv: [f32; 2]) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let data: Vec<f32> = (0..w * h).flat_map(|_| uv).collect();
    let mut bytes = Vec::new();
    gyrofuse_io::flo::write(&mut bytes, w, h, &data).unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// Columns `x0..x0 + width` of an RGB8 frame `w` wide.
fn columns(rgb: &[u8], w: usize, x0: usize, width: usize) -> Vec<u8> {
    rgb.chunks_exact(3 * w).flat_map(|row| row[3 * x0..3 * (x0 + width)].iter().copied()).collect()
}

#[test]
fn the_gyro_field_improves_the_photometric_score_on_real_pairs() {
    let work = scratch("real");
    let json = work.join("real.json");
    let profile = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cameras/xiaomi-mi-cc9-pro.toml");
    let (log, frames) = (data_dir().join("gyro_dump.txt"), data_dir().join("frames"));
    let real = |pairs: &str, margin: &str, extra: &[&str], out: &Path| {
        let mut args = vec![
            "eval",
            "--real",
            "--log",
            s(&log),
            "--camera",
            s(&profile),
            "--frames",
            s(&frames),
            "--pairs",
            pairs,
            "--margin",
            margin,
            "--out",
            s(out),
        ];
        args.extend_from_slice(extra);
        ok(&args);
        Report::load(out).unwrap()
    };
    // An external method with one pair predicted (the identity flow) and two missing.
    let pred = work.join("pred");
    write_flow(&pred.join("pair_100/flow.flo"), 800, 600, [0.0, 0.0]);
    let arg = format!("zero={}", s(&pred));
    let extra = ["--method", "identity", "--method", "gyro-slerp", "--predictions", &arg];
    let report = real("99..101", "40", &extra, &json);
    let mut gain = 0.0;
    for a in 99..=101u64 {
        let pair = format!("pair_{a}");
        let (identity, slerp) = (
            value(&report, "identity", &pair, "psnr").unwrap(),
            value(&report, "gyro-slerp", &pair, "psnr").unwrap(),
        );
        eprintln!("{pair}: identity {identity:.2} dB, gyro-slerp {slerp:.2} dB");
        assert!(slerp > identity + 0.5, "{pair}: gyro-slerp {slerp} dB vs identity {identity} dB");
        gain += (slerp - identity) / 3.0;
        assert!(
            value(&report, "gyro-slerp", &pair, "l1").unwrap()
                < value(&report, "identity", &pair, "l1").unwrap()
        );
        // Every method is scored over the same pixels, within its own mask.
        let scored = value(&report, "identity", &pair, "scored").unwrap();
        for m in ["identity", "gyro-slerp", "zero"] {
            assert_eq!(value(&report, m, &pair, "scored"), Some(scored), "{pair} {m}");
            assert!(scored <= value(&report, m, &pair, "coverage").unwrap(), "{pair} {m}");
        }
        // Identity's own mask is the 40 px margin alone.
        let own = value(&report, "identity", &pair, "coverage").unwrap();
        assert!((own - (720.0 * 520.0) / (800.0 * 600.0)).abs() < 1e-12, "{pair}: {own}");
        assert_eq!(value(&report, "zero", &pair, "psnr").unwrap(), identity);
    }
    // Over pairs 99..=149 the mean gain is 3.06 dB (docs/real-recording.md); these three gain less.
    assert!(gain > 1.5, "mean gain {gain} dB");
    let zero = report.methods.iter().find(|m| m.name == "zero").unwrap();
    assert_eq!(zero.failures, 2);

    // Without a margin, a method shifting by 5 px loses b's first 5 columns (their source is
    // outside a): identity is then scored over columns 5.. too, and both PSNRs are
    // photometric::psnr_rgb8's of the frames cropped here to the same 795 columns (a's
    // columns 0..795 for the shift, exact since the shift is whole pixels).
    let shift = work.join("shift");
    write_flow(&shift.join("pair_100/flow.flo"), 800, 600, [5.0, 0.0]);
    let arg = format!("shift={}", s(&shift));
    let report = real(
        "100..100",
        "0",
        &["--method", "identity", "--predictions", &arg],
        &work.join("shift.json"),
    );
    let ((w, h, fa), (_, _, fb)) = (frame_rgb(100), frame_rgb(101));
    let b_cropped = columns(&fb, w, 5, w - 5);
    let references =
        [("identity", columns(&fa, w, 5, w - 5)), ("shift", columns(&fa, w, 0, w - 5))];
    for (m, a_cropped) in references {
        let reference = gyrofuse_eval::photometric::psnr_rgb8(&a_cropped, &b_cropped, w - 5, h, 0);
        let got = value(&report, m, "pair_100", "psnr").unwrap();
        assert!(
            (got - reference).abs() < 1e-9,
            "{m}: {got} vs psnr_rgb8 of the cropped frames {reference}"
        );
        let scored = value(&report, m, "pair_100", "scored").unwrap();
        assert_eq!((scored * (w * h) as f64).round() as usize, (w - 5) * h, "{m}");
    }
    assert_eq!(value(&report, "identity", "pair_100", "coverage"), Some(1.0));
    let own = value(&report, "shift", "pair_100", "coverage").unwrap();
    assert!((own - (w - 5) as f64 / w as f64).abs() < 1e-12, "{own}");
    // Identity alone on that pair: its PSNR over the whole frame, which differs.
    let alone = real("100..100", "0", &["--method", "identity"], &work.join("alone.json"));
    let whole = value(&alone, "identity", "pair_100", "psnr").unwrap();
    assert!((whole - gyrofuse_eval::photometric::psnr_rgb8(&fa, &fb, w, h, 0)).abs() < 1e-9);
    assert_ne!(whole, value(&report, "identity", "pair_100", "psnr").unwrap());
}

#[test]
fn gyro_homo_npy_gives_the_banded_field_and_slerp_needs_the_recording() {
    // One sample in GHOF's shape: the truth files and gyro_homo.npy, no recording.txt. Its
    // homographies are translations by (0.5 + i, 0) per band: the banded field's AEPE against
    // the truth is computed here.
    let data = dataset();
    let (name, _) = &samples(data)[0];
    let ghof = scratch("ghof");
    let dir = ghof.join(name);
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["flow.flo", "valid.png", "camera_flow.flo", "camera_valid.png", "points.json"] {
        std::fs::copy(data.join(name).join(f), dir.join(f)).unwrap();
    }
    let index = serde_json::json!({"format": "gyrofuse-synth", "version": 1,
        "samples": [{"sample": name, "category": "RE", "split": "test", "seed": 0}]});
    std::fs::write(ghof.join("index.json"), index.to_string()).unwrap();
    let p = 4;
    let hs: Vec<f64> =
        (0..p).flat_map(|i| [1.0, 0.0, 0.5 + i as f64, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]).collect();
    let mut npy = Vec::new();
    gyrofuse_io::npy::write_f64(&mut npy, &[p, 3, 3], &hs).unwrap();
    std::fs::write(dir.join("gyro_homo.npy"), npy).unwrap();
    let json = ghof.join("r.json");
    ok(&[
        "eval",
        "--data",
        s(&ghof),
        "--method",
        "gyro-banded",
        "--method",
        "gyro-slerp",
        "--out",
        s(&json),
    ]);
    let report = Report::load(&json).unwrap();

    let (w, h, gt) = read_flo(&dir.join("flow.flo"));
    let valid = read_mask(&dir.join("valid.png"));
    let band = h / p; // 150 / 4 = 37 rows, the last band 39.
    let (mut sum, mut n) = (0.0, 0);
    for y in 0..h {
        let u = 0.5 + (y / band).min(p - 1) as f64;
        for x in 0..w {
            let i = y * w + x;
            if valid[i] {
                sum += (u - f64::from(gt[2 * i])).hypot(f64::from(gt[2 * i + 1]));
                n += 1;
            }
        }
    }
    let got = value(&report, "gyro-banded", name, "aepe").unwrap();
    assert!((got - sum / n as f64).abs() < 1e-9, "{got} vs {}", sum / n as f64);
    let slerp = report.methods.iter().find(|m| m.name == "gyro-slerp").unwrap();
    assert_eq!(slerp.failures, 1);
    assert!(slerp.per_sample[0].failure.as_ref().unwrap().contains("no recording.txt"));
}

#[test]
fn a_homography_method_is_read_by_its_homography() {
    use gyrofuse_eval::methods::{Outcome, Prediction, read_prediction};
    let dir = std::env::temp_dir().join(format!("gyrofuse-eval-prefer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (8usize, 6usize);
    let zeros = vec![0.0f32; 2 * w * h];
    let mut f = std::fs::File::create(dir.join("flow.flo")).unwrap();
    gyrofuse_io::flo::write(&mut f, w, h, &zeros).unwrap();
    std::fs::write(dir.join("homography.json"), r#"{"h": [1, 0, 2, 0, 1, -1, 0, 0, 1]}"#).unwrap();
    match read_prediction(&dir, true, w, h).unwrap() {
        Outcome::Predicted(Prediction::Homography(m, field)) => {
            assert_eq!(m[2], 2.0);
            assert!(
                field.chunks_exact(2).all(|uv| uv == [2.0, -1.0]),
                "the field of a translation"
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        read_prediction(&dir, false, w, h).unwrap(),
        Outcome::Predicted(Prediction::Flow(_))
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}
