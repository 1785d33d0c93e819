//! `gyrofuse eval` on a sequence benchmark (`gyrofuse synth --sequence N`), checked against
//! answers worked out here:
//!
//! - every `sequence_<S>/pair_<k>` folder on disk is a sample, of its sequence's category in
//!   index.json, in order, under every method asked for;
//! - the `-true` field equals, value for value, the declared field of a copy of the dataset
//!   whose recordings declare meta.json's true offset and readout (edited here as text), and
//!   the `-synced` field that of a copy declaring each sequence's estimate from the report;
//!   the `-true` field scores better than the declared one on the camera-motion error (the
//!   declared offset and readout are wrong);
//! - a sequence whose camera is at rest is refused by the sync, listed as refused, and its
//!   pairs are scored with the declared field, each marked and counted in `fallbacks`;
//! - on a pair benchmark `-synced` is a usage error, `-true` takes meta.json's
//!   `gyro.time_offset_ns` (or names its absence), and the report has none of the sequence
//!   fields.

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
    Scratch::new("gyrofuse-eval-seq", name)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_dir(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}

/// Folder names under `dir` starting with `prefix`, sorted.
fn folders(dir: &Path, prefix: &str) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .map(|p| p.file_name().unwrap().to_str().unwrap().to_string())
        .filter(|n| n.starts_with(prefix))
        .collect();
    names.sort();
    names
}

/// `recording` with `offset_ns` as the camera's gyro time offset and, when given, `readout_ns`
/// as its readout and every frame's skew: the gyrofuse recording format's lines, edited as text.
fn declare(recording: &Path, offset_ns: i64, readout_ns: Option<i64>) {
    let text = std::fs::read_to_string(recording).unwrap();
    let mut out = String::new();
    let (mut offsets, mut skews) = (0, 0);
    for line in text.lines() {
        let line = if line.starts_with("camera gyro_time_offset_ns ") {
            offsets += 1;
            format!("camera gyro_time_offset_ns {offset_ns}")
        } else if let (Some(r), true) = (readout_ns, line.starts_with("camera readout_time_ns ")) {
            format!("camera readout_time_ns {r}")
        } else if let (Some(r), true) = (readout_ns, line.starts_with("frame ")) {
            skews += 1;
            line.split(' ')
                .map(|w| if w.starts_with("skew_ns=") { format!("skew_ns={r}") } else { w.into() })
                .collect::<Vec<_>>()
                .join(" ")
        } else {
            line.to_string()
        };
        out.push_str(&line);
        out.push('\n');
    }
    assert_eq!(offsets, 1, "{}: one camera gyro_time_offset_ns line", recording.display());
    assert!(readout_ns.is_none() || skews > 0, "{}: frames with skew_ns", recording.display());
    std::fs::write(recording, out).unwrap();
}

/// Pairs in each hand-held sequence (12 frames).
const PAIRS: usize = 11;
/// Pairs in the sequence at rest (5 frames: more than the 3 pairs the sync needs).
const REST_PAIRS: usize = 4;

/// The benchmark: two hand-held RE sequences of 12 frames at the default 800×600 size without
/// supersampling, rotating about the camera centre through a static scene with an ideal gyro
/// (what the sync then has to find is only the offset and readout, so that both are synced and
/// `-synced` is tested against real estimates), and a third, `sequence_00002`, of 5 frames of a
/// camera at rest (Snow), from a second `synth --at-rest` run moved in here with its index entry
/// written here. With weather, movers and translation, or fewer frames, the estimator refuses
/// many sequences (docs/sync.md).
fn sequences() -> &'static Path {
    static DATA: OnceLock<PathBuf> = OnceLock::new();
    DATA.get_or_init(|| {
        let dir = scratch("data").keep();
        let (moving, rest) = (dir.join("seq"), dir.join("rest"));
        let synth = |out: &Path, frames: usize, extra: &[&str]| {
            let frames = (frames + 1).to_string();
            let mut args = vec!["synth", "--out", s(out), "--sequence", &frames];
            args.extend_from_slice(&["--supersample", "1", "--threads", "2"]);
            args.extend_from_slice(extra);
            ok(&args);
        };
        let clean = ["--ideal-gyro", "--no-translation", "--no-movers", "--categories", "RE"];
        synth(&moving, PAIRS, &[&["--count", "2", "--seed", "777"][..], &clean].concat());
        let at_rest = ["--count", "1", "--seed", "9", "--categories", "Snow", "--at-rest"];
        synth(&rest, REST_PAIRS, &at_rest);
        std::fs::rename(rest.join("sequence_00000"), moving.join("sequence_00002")).unwrap();
        let mut index = json(&moving.join("index.json"));
        let mut entry = json(&rest.join("index.json"))["sequences"][0].clone();
        entry["sequence"] = "sequence_00002".into();
        index["sequences"].as_array_mut().unwrap().push(entry);
        std::fs::write(moving.join("index.json"), index.to_string()).unwrap();
        moving
    })
}

const METHODS: [&str; 4] = ["identity", "gyro-slerp", "gyro-slerp-synced", "gyro-slerp-true"];

/// The report of [`METHODS`] on [`sequences`], and its Markdown.
fn report() -> &'static (Report, String) {
    static REPORT: OnceLock<(Report, String)> = OnceLock::new();
    REPORT.get_or_init(|| {
        let data = sequences();
        let out = data.parent().unwrap().join("report.json");
        let mut args = vec!["eval", "--data", s(data), "--out", s(&out), "--threads", "2"];
        for m in METHODS {
            args.extend_from_slice(&["--method", m]);
        }
        let markdown = ok(&args);
        (Report::load(&out).unwrap(), markdown)
    })
}

fn method<'a>(report: &'a Report, name: &str) -> &'a gyrofuse_eval::report::MethodReport {
    report.methods.iter().find(|m| m.name == name).unwrap()
}

/// Each sample's values under `name`, in order.
fn values(report: &Report, name: &str) -> Vec<Vec<(String, Option<f64>)>> {
    method(report, name)
        .per_sample
        .iter()
        .map(|s| s.values.iter().map(|(k, v)| (k.clone(), *v)).collect())
        .collect()
}

/// The mean of `key` over the samples of `name` whose name starts with `prefix`.
fn mean(report: &Report, name: &str, prefix: &str, key: &str) -> f64 {
    let v: Vec<f64> = method(report, name)
        .per_sample
        .iter()
        .filter(|s| s.sample.starts_with(prefix))
        .map(|s| s.values[key].unwrap())
        .collect();
    assert!(!v.is_empty());
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn every_pair_folder_is_scored_and_a_refused_sync_falls_back_visibly() {
    let data = sequences();
    let (report, markdown) = report();
    assert_eq!(report.mode, "sequence");
    let names: Vec<&str> = report.methods.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, METHODS);

    // The samples, from the folders on disk and the categories of index.json.
    let index = json(&data.join("index.json"));
    let mut expected = Vec::new();
    for sequence in folders(data, "sequence_") {
        let entry =
            index["sequences"].as_array().unwrap().iter().find(|e| e["sequence"] == *sequence);
        let category = entry.unwrap()["category"].as_str().unwrap().to_string();
        for pair in folders(&data.join(&sequence), "pair_") {
            expected.push((format!("{sequence}/{pair}"), category.clone()));
        }
    }
    let samples = 2 * PAIRS + REST_PAIRS;
    assert_eq!(expected.len(), samples);
    for m in &report.methods {
        let got: Vec<(String, String)> =
            m.per_sample.iter().map(|s| (s.sample.clone(), s.category.clone())).collect();
        assert_eq!(got, expected, "{}", m.name);
        assert_eq!((m.samples, m.failures), (samples, 0), "{}", m.name);
    }
    assert_eq!(report.categories, ["RE", "Snow"]);

    // The sync records: the truth and declared values as meta.json has them.
    let syncs = &report.sequences;
    assert_eq!(syncs.len(), 3);
    for (i, sync) in syncs.iter().enumerate() {
        let meta = json(&data.join(&sync.sequence).join("meta.json"));
        assert_eq!(sync.sequence, format!("sequence_{i:05}"));
        assert_eq!(sync.true_offset_ns, meta["time_offset_ns"].as_i64().unwrap());
        assert_eq!(sync.true_readout_ns, meta["readout_ns"].as_i64().unwrap());
        assert_eq!(sync.declared_offset_ns, meta["declared_time_offset_ns"].as_i64().unwrap());
        assert_eq!(sync.declared_readout_ns, meta["declared_readout_ns"].as_i64().unwrap());
        assert_eq!(sync.pairs, if i == 2 { REST_PAIRS } else { PAIRS });
        match (sync.offset_ns, sync.readout_ns) {
            (Some(offset), Some(readout)) => {
                assert!(sync.refused.is_none());
                assert_eq!(sync.offset_error_ns, Some(offset - sync.true_offset_ns));
                let pct =
                    100.0 * (readout - sync.true_readout_ns) as f64 / sync.true_readout_ns as f64;
                assert!((sync.readout_error_pct.unwrap() - pct).abs() < 1e-9);
                assert!((3..=PAIRS).contains(&sync.pairs_used), "{sync:?}");
            }
            _ => assert!(sync.refused.is_some(), "{sync:?}"),
        }
    }
    // Both hand-held sequences sync (so that -synced is tested against a real estimate); the
    // camera at rest cannot tell its offset.
    assert!(syncs[0].refused.is_none() && syncs[1].refused.is_none(), "{syncs:?}");
    assert!(syncs[2].refused.is_some() && syncs[2].pairs_used == 0, "{:?}", syncs[2]);

    // The refused sequence's pairs: the declared field, each marked, counted.
    let synced = method(report, "gyro-slerp-synced");
    assert_eq!(synced.fallbacks, Some(REST_PAIRS));
    for s in &synced.per_sample {
        assert_eq!(s.fallback.is_some(), s.sample.starts_with("sequence_00002/"), "{s:?}");
    }
    for name in ["identity", "gyro-slerp", "gyro-slerp-true"] {
        let m = method(report, name);
        assert_eq!(m.fallbacks, None, "{name}");
        assert!(m.per_sample.iter().all(|s| s.fallback.is_none()), "{name}");
    }
    let (declared, synced) = (values(report, "gyro-slerp"), values(report, "gyro-slerp-synced"));
    assert_eq!(declared[2 * PAIRS..], synced[2 * PAIRS..], "the fallback is the declared field");
    assert_ne!(declared[..PAIRS], synced[..PAIRS], "an accepted sync changes the field");
    let row = format!("| gyro-slerp-synced | gyro | {samples} | 0 | 0 | {REST_PAIRS} |");
    assert!(markdown.contains(&row), "{markdown}");
    assert!(markdown.contains("Sync per sequence (rotation model): 1 of 3 refused"), "{markdown}");
    assert!(markdown.contains("Accepted: |offset error| median"), "{markdown}");
    assert!(syncs.iter().all(|s| s.model == "rotation"), "{syncs:?}");

    // The truth beats the declared offset and readout on the camera's motion, per hand-held
    // sequence and on average.
    for seq in ["sequence_00000/", "sequence_00001/"] {
        let (t, d) = (
            mean(report, "gyro-slerp-true", seq, "camera_epe"),
            mean(report, "gyro-slerp", seq, "camera_epe"),
        );
        assert!(t < d, "{seq}: true {t} px, declared {d} px");
    }
    let avg = |name: &str| method(report, name).scores["camera_epe"]["Avg"].unwrap();
    assert!(avg("gyro-slerp-true") < avg("gyro-slerp"));
    eprintln!(
        "camera EPE Avg: declared {:.4}, synced {:.4}, true {:.4} px",
        avg("gyro-slerp"),
        avg("gyro-slerp-synced"),
        avg("gyro-slerp-true")
    );
}

#[test]
fn the_sync_options_reach_every_sequence_s_estimator() {
    let data = sequences();
    let dir = scratch("eval-seq-options");
    let out = dir.join("report.json");
    let args = ["eval", "--data", s(data), "--out", s(&out), "--threads", "2"];
    let options = ["--method", "gyro-slerp-synced", "--sync-bias", "--sync-translation"];
    let markdown = ok(&[&args[..], &options].concat());
    let report = Report::load(&out).unwrap();
    assert_eq!(report.sequences.len(), 3);
    assert!(report.sequences.iter().all(|s| s.model == "translation+bias"), "{report:?}");
    assert!(markdown.contains("Sync per sequence (translation+bias model)"), "{markdown}");
    // The camera at rest is refused whatever the model.
    assert!(report.sequences[2].refused.is_some(), "{:?}", report.sequences[2]);
}

#[test]
fn true_and_synced_fields_are_the_declared_field_of_a_recording_declaring_them() {
    let data = sequences();
    let (report, _) = report();
    let work = scratch("declared");
    let score = |name: &str, edit: &dyn Fn(&Path, &gyrofuse_eval::sequence::SequenceSync)| {
        let copy = work.join(name);
        copy_dir(data, &copy);
        for sync in &report.sequences {
            edit(&copy.join(&sync.sequence).join("recording.txt"), sync);
        }
        let out = work.join(format!("{name}.json"));
        ok(&["eval", "--data", s(&copy), "--method", "gyro-slerp", "--out", s(&out)]);
        values(&Report::load(&out).unwrap(), "gyro-slerp")
    };
    let truth =
        score("truth", &|rec, sync| declare(rec, sync.true_offset_ns, Some(sync.true_readout_ns)));
    assert_eq!(truth, values(report, "gyro-slerp-true"));
    let synced = score("synced", &|rec, sync| {
        if let (Some(offset), Some(readout)) = (sync.offset_ns, sync.readout_ns) {
            declare(rec, offset, Some(readout));
        }
    });
    assert_eq!(synced, values(report, "gyro-slerp-synced"));
}

#[test]
fn a_missing_frame_is_an_error_for_a_synced_method_only() {
    let work = scratch("missing");
    let copy = work.join("data");
    copy_dir(sequences(), &copy);
    std::fs::remove_file(copy.join("sequence_00001/frame_00003.png")).unwrap();
    let data = s(&copy);
    fails_with(
        &["eval", "--data", data, "--method", "gyro-slerp-synced"],
        "sequence_00001/frame_00003.png",
    );
    ok(&["eval", "--data", data, "--method", "gyro-slerp", "--method", "gyro-slerp-true"]);
}

/// A quarter-size Mi CC9 Pro, as model/cli/tests/eval.rs renders its pair benchmark with.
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

#[test]
fn on_pairs_synced_is_refused_and_true_takes_the_drawn_offset() {
    let work = scratch("pairs");
    let profile = work.join("small.toml");
    std::fs::write(&profile, SMALL_PROFILE).unwrap();
    let data = work.join("data");
    let d = s(&data);
    ok(&["synth", "--out", d, "--count", "3", "--camera", s(&profile), "--seed", "5"]);
    let out = gyrofuse(&["eval", "--data", d, "--method", "gyro-slerp-solved-synced"]);
    assert_eq!(out.status.code(), Some(2), "a usage error");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("one pair cannot tell the gyro time offset"), "{stderr}");

    let report = work.join("true.json");
    let args = ["eval", "--data", d, "--method", "gyro-slerp", "--method", "gyro-slerp-true"];
    ok(&[&args[..], &["--out", s(&report)]].concat());
    let text = std::fs::read_to_string(&report).unwrap();
    for key in ["fallback", "sequences"] {
        assert!(!text.contains(key), "a pair report has no {key:?}");
    }
    let report = Report::load(&report).unwrap();
    assert_eq!(report.mode, "dataset");

    // The same field from copies of the recordings declaring meta.json's offset.
    let copy = work.join("declared");
    copy_dir(&data, &copy);
    let mut offsets = Vec::new();
    for sample in folders(&copy, "sample_") {
        let offset =
            json(&copy.join(&sample).join("meta.json"))["gyro"]["time_offset_ns"].as_i64().unwrap();
        offsets.push(offset);
        declare(&copy.join(&sample).join("recording.txt"), offset, None);
    }
    assert!(offsets.iter().all(|o| *o != 0), "pairs draw an undeclared offset: {offsets:?}");
    let declared = work.join("declared.json");
    ok(&["eval", "--data", s(&copy), "--method", "gyro-slerp", "--out", s(&declared)]);
    let declared = Report::load(&declared).unwrap();
    assert_eq!(values(&declared, "gyro-slerp"), values(&report, "gyro-slerp-true"));
    assert_ne!(values(&report, "gyro-slerp"), values(&report, "gyro-slerp-true"));

    // Without the drawn offset, -true says what it lacks.
    let meta = copy.join("sample_00001/meta.json");
    let mut m = json(&meta);
    m["gyro"].as_object_mut().unwrap().remove("time_offset_ns");
    std::fs::write(&meta, m.to_string()).unwrap();
    let c = s(&copy);
    fails_with(&["eval", "--data", c, "--method", "gyro-slerp-true"], "gyro.time_offset_ns");
}
