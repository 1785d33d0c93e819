//! `gyrofuse synth --sequence N` end to end: the folder format of docs/synth.md, the same bytes
//! from the same seed whatever the thread count, the options' ranges in meta.json, pair folders
//! that gyrofuse-eval's sample reader takes, and a clear refusal of bad options.

mod support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use support::Scratch;

fn gyrofuse(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofuse")).args(args).output().unwrap()
}

fn scratch(name: &str) -> Scratch {
    Scratch::new("gyrofuse-cli-seq", name)
}

/// Every file under `dir`, by relative path.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                out.insert(path.strip_prefix(dir).unwrap().to_path_buf(), bytes);
            }
        }
    }
    out
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn sequences_follow_the_documented_format_and_repeat_byte_for_byte() {
    let run = |name: &str, threads: &str| {
        let out = scratch(name);
        let o = out.to_str().unwrap();
        let args = [
            "synth",
            "--out",
            o,
            "--sequence",
            "3",
            "--count",
            "2",
            "--seed",
            "4",
            "--categories",
            "Fog,Snow",
            "--split",
            "val",
            "--supersample",
            "1",
            "--offset-range-ms",
            "4",
            "--readout-range",
            "0.1",
            "--gyro-rate-range",
            "300,350",
            "--threads",
            threads,
        ];
        let r = gyrofuse(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        out
    };
    let (a, b) = (run("a", "1"), run("b", "2"));
    let fa = files(&a);
    assert!(fa == files(&b), "one thread and two wrote other bytes");
    assert_eq!(
        fa.len(),
        1 + 2 * (3 + 2 + 2 * 5),
        "index, then per sequence 3 frames, recording, meta, 2 pairs of 5 files"
    );

    let index = json(&a.join("index.json"));
    assert_eq!(index["format"], "gyrofuse-synth-sequence");
    assert_eq!(index["version"], 1);
    let entries = index["sequences"].as_array().unwrap();
    assert_eq!(entries.len(), 2);
    for (i, (entry, category)) in entries.iter().zip(["Fog", "Snow"]).enumerate() {
        let name = format!("sequence_{i:05}");
        assert_eq!(entry["sequence"], name.as_str());
        assert_eq!(entry["category"], category);
        assert_eq!(entry["split"], "val");
        assert_eq!(entry["frames"], 3);
        let dir = a.join(&name);
        let meta = json(&dir.join("meta.json"));
        assert_eq!(meta["seed"], entry["seed"]);
        assert_eq!(meta["category"], category);
        assert!(meta["time_offset_ns"].as_i64().unwrap().abs() <= 4_000_000);
        let scale = meta["readout_ns"].as_f64().unwrap() / 33_312_000.0 - 1.0;
        assert!(scale.abs() <= 0.1 + 1e-7, "{scale}");
        assert!((300.0..350.0).contains(&meta["gyro_rate_hz"].as_f64().unwrap()));

        let (loaded, profile) =
            gyrofuse_io::input::load(&dir.join("recording.txt"), None, None).unwrap();
        assert_eq!(loaded.frames.len(), 3);
        assert_eq!((profile.readout_ns, profile.spec.gyro_time_offset_ns), (33_312_000, 0));
        for k in 0..3 {
            let file = std::fs::File::open(dir.join(format!("frame_{:05}.png", k + 1))).unwrap();
            let info = png::Decoder::new(std::io::BufReader::new(file)).read_info().unwrap();
            let info = info.info();
            assert_eq!((info.width, info.height), (800, 600));
            assert_eq!(info.color_type, png::ColorType::Rgb);
        }
        for k in 0..2 {
            // The scoring code's reader of a sample folder takes a pair folder.
            let truth =
                gyrofuse_eval::dataset::Truth::load(&dir.join(format!("pair_{k:05}"))).unwrap();
            assert_eq!((truth.width, truth.height), (800, 600));
            assert!(truth.flow.is_some() && truth.camera.is_some());
            assert!(truth.points.is_some_and(|p| p.len() >= 6));
        }
    }
    for dir in [a, b] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn bad_sequence_options_are_refused_with_a_reason() {
    let dir = scratch("bad");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    for (args, says) in [
        (vec!["--sequence", "1"], "at least 2 frames"),
        (vec!["--sequence", "3", "--gyro-rate", "500"], "cannot be used with"),
        (vec!["--at-rest"], "--sequence"),
        (vec!["--sequence", "3", "--gyro-rate-range", "400"], "LO,HI"),
        (vec!["--sequence", "3", "--gyro-rate-range", "900,400"], "lo ≤ hi"),
        (vec!["--sequence", "3", "--readout-range", "1.5"], "[0, 1)"),
        (vec!["--sequence", "3", "--offset-range-ms", "80"], "0..=50 ms"),
    ] {
        let mut all = vec!["synth", "--out", o];
        all.extend(&args);
        let r = gyrofuse(&all);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?} succeeded");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
    assert!(!out.exists(), "nothing is written before the options are checked");
}
