//! `gyrofuse sync` end to end on `gyrofuse synth` sequences, whose recordings declare a wrong
//! offset and readout and whose meta.json holds the truth (docs/synth.md): the estimate comes
//! near the truth, `--apply` declares it in a recording that a second sync leaves where it is,
//! and a camera at rest is refused with the reason, not guessed.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use support::Scratch;

fn gyrofuse(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofuse")).args(args).output().unwrap()
}

fn scratch(name: &str) -> Scratch {
    Scratch::new("gyrofuse-cli-sync", name)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// One 12-frame RE sequence of `seed` with the extra synth options, rendered at one ray per
/// pixel; its folder.
fn sequence(dir: &Path, seed: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join("data");
    let mut args = vec![
        "synth",
        "--out",
        out.to_str().unwrap(),
        "--sequence",
        "12",
        "--count",
        "1",
        "--seed",
        seed,
        "--categories",
        "RE",
        "--supersample",
        "1",
    ];
    args.extend_from_slice(extra);
    let o = gyrofuse(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out.join("sequence_00000")
}

fn sync(seq: &Path, log: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "sync",
        "--log",
        log.to_str().unwrap(),
        "--frames",
        seq.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    gyrofuse(&args)
}

#[test]
fn a_hand_held_sequence_is_synced_and_the_applied_recording_stays_synced() {
    let dir = scratch("shake");
    // Rotation only, a static scene and an ideal gyro: what is left is the offset, the
    // readout and the tracker.
    let seq = sequence(&dir, "777", &["--ideal-gyro", "--no-translation", "--no-movers"]);
    let meta = json(&seq.join("meta.json"));
    let (true_offset, true_readout) =
        (meta["time_offset_ns"].as_f64().unwrap(), meta["readout_ns"].as_f64().unwrap());
    let declared = meta["declared_time_offset_ns"].as_f64().unwrap();
    let (out, applied) = (dir.join("sync.json"), dir.join("synced.txt"));
    let matches = dir.join("matches.json");
    let extra = ["--apply", applied.to_str().unwrap(), "--matches", matches.to_str().unwrap()];
    let o = sync(&seq, &seq.join("recording.txt"), &out, &extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e = json(&out);
    check_matches(&json(&matches), &e, &seq);
    assert_eq!(e["pairs"], "1..11", "every pair of the folder by default");
    assert_eq!(e["pairs_used"], 11);
    let offset = e["gyro_time_offset_ns"].as_f64().unwrap();
    let readout = e["readout_ns"].as_f64().unwrap();
    // The declared offset is several ms off; the estimate within half a ms and a third of that.
    let (error, declared_error) = ((offset - true_offset).abs(), (declared - true_offset).abs());
    assert!(declared_error > 2e6, "the test needs a wrong declaration: {declared_error} ns");
    assert!(error < 5e5 && error < declared_error / 3.0, "{error} ns off: {e}");
    assert!((readout / true_readout - 1.0).abs() < 0.02, "readout {readout} vs {true_readout}");

    // The applied recording declares the estimate in the camera and in every frame.
    let (loaded, profile) = gyrofuse_io::input::load(&applied, None, None).unwrap();
    assert_eq!(profile.spec.gyro_time_offset_ns as f64, offset);
    assert!(loaded.frames.iter().all(|f| f.rolling_shutter_skew_ns == Some(readout as i64)));
    let original = gyrofuse_io::input::load(&seq.join("recording.txt"), None, None).unwrap().0;
    assert_eq!(loaded.log.gyro, original.log.gyro, "the gyro is carried over as it was");
    // Synced again from there, the estimate stays (the search starts at the declared values).
    let again = dir.join("again.json");
    let o = sync(&seq, &applied, &again, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e2 = json(&again);
    assert!((e2["gyro_time_offset_ns"].as_f64().unwrap() - offset).abs() < 20_000.0, "{e2}");
    assert!((e2["readout_ns"].as_f64().unwrap() / readout - 1.0).abs() < 0.002, "{e2}");
}

/// `--matches` lists every pair's tracked matches, as many as `sync.json` counts, and they
/// follow the sequence's ground-truth flow (outside reference: `gyrofuse synth`'s exact flow of
/// each pair, bilinear at the point).
fn check_matches(matches: &serde_json::Value, estimate: &serde_json::Value, seq: &Path) {
    assert_eq!(matches["format"], "gyrofuse-sync-matches");
    let pairs = matches["pairs"].as_array().unwrap();
    let per_pair = estimate["per_pair"].as_array().unwrap();
    assert_eq!(pairs.len(), per_pair.len());
    let mut errors = Vec::new();
    for (k, (p, counted)) in pairs.iter().zip(per_pair).enumerate() {
        assert_eq!(p["a"], counted["a"]);
        assert_eq!(p["a"].as_u64(), Some(k as u64 + 1));
        let points = p["matches"].as_array().unwrap();
        assert_eq!(Some(points.len() as u64), counted["matches"].as_u64());
        let flo = std::fs::read(seq.join(format!("pair_{k:05}/flow.flo"))).unwrap();
        let (w, h, flow) = gyrofuse_io::flo::read(&flo).unwrap();
        for m in points {
            let v: Vec<f64> = m.as_array().unwrap().iter().map(|c| c.as_f64().unwrap()).collect();
            let (x, y) = (v[0], v[1]);
            assert!((0.0..w as f64 - 1.0).contains(&x) && (0.0..h as f64 - 1.0).contains(&y));
            let (x0, y0) = (x.floor() as usize, y.floor() as usize);
            let (fx, fy) = (x - x0 as f64, y - y0 as f64);
            let at = |xi: usize, yi: usize, c: usize| f64::from(flow[(yi * w + xi) * 2 + c]);
            let bilinear = |c| {
                at(x0, y0, c) * (1.0 - fx) * (1.0 - fy)
                    + at(x0 + 1, y0, c) * fx * (1.0 - fy)
                    + at(x0, y0 + 1, c) * (1.0 - fx) * fy
                    + at(x0 + 1, y0 + 1, c) * fx * fy
            };
            errors.push((x + bilinear(0) - v[2]).hypot(y + bilinear(1) - v[3]));
        }
    }
    errors.sort_by(f64::total_cmp);
    let median = errors[errors.len() / 2];
    assert!(errors.len() > 300 && median < 0.3, "{} matches, median {median} px", errors.len());
}

#[test]
fn a_camera_at_rest_is_refused_with_the_reason() {
    let dir = scratch("rest");
    let seq = sequence(&dir, "99", &["--at-rest"]);
    let out = dir.join("sync.json");
    let o = sync(&seq, &seq.join("recording.txt"), &out, &["--pairs", "1..11"]);
    assert_eq!(o.status.code(), Some(1), "a refusal is a failure of the command");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("sync refused"), "{stderr}");
    let e = json(&out);
    let reason = e["refused"].as_str().unwrap();
    assert!(reason.contains("motion too weak") || reason.contains("disagree"), "{reason}");
    assert!(e.get("gyro_time_offset_ns").is_none(), "no estimate is given: {e}");
}

#[test]
fn bad_arguments_are_usage_errors() {
    let dir = scratch("usage");
    let empty = dir.join("frames");
    std::fs::create_dir_all(&empty).unwrap();
    let log = dir.join("r.txt");
    std::fs::write(&log, "gyrofuse-recording 1\n").unwrap();
    let out = dir.join("s.json");
    for (extra, want) in [
        (vec!["--pairs", "5..2"], "--pairs"),
        (vec!["--range-ms=-3"], "--range-ms"),
        (vec!["--robust-px=0"], "robust_scale_px"),
    ] {
        let o = sync(&empty, &log, &out, &extra);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && stderr.contains(want), "{extra:?}: {stderr}");
    }
}
