//! Checks of `gyrofuse synth --sequence`'s sequences (model/synth/src/sequence.rs):
//!
//! - The same seed gives the same files, byte for byte; another seed differs.
//! - The drawn truth stays within its ranges, and the recording, read by gyrofuse-io's loader
//!   (the core's recording parser), declares the profile's nominal offset and readout, frames
//!   1..=N at the frame interval, and a gyro whose timestamps carry the true offset over the
//!   frames ± 100 ms.
//! - An outside check of the truth: on a rotation-only sequence (static scene, ideal gyro),
//!   gyrofuse-core's per-row field (landing row solved) from the recording, with the true offset
//!   and readout of meta.json put back, matches each pair's camera flow (from the scene geometry,
//!   truth.rs) within 0.02 px; with the declared values it is off by far more.
//! - At rest the gyro reads its bias and noise only, and the camera flow is zero.

use std::path::{Path, PathBuf};

use gyrofuse_core::log::{Format, FrameRecord};
use gyrofuse_core::{FieldMode, FieldSettings, HistoryConfig, LandingRow};
use gyrofuse_io::logs::{LoadedLog, read_into};
use gyrofuse_io::profile::{CameraProfile, CameraSpec};
use gyrofuse_io::replay::Replay;
use gyrofuse_synth::sample::SynthConfig;
use gyrofuse_synth::scene::SceneRanges;
use gyrofuse_synth::sequence::{Sequence, SequenceConfig, TruthRanges, write_sequence};
use gyrofuse_synth::weather::Category;

const PROFILE: &str = include_str!("../../cameras/xiaomi-mi-cc9-pro.toml");
/// The profile's readout_ns.
const NOMINAL_READOUT_NS: i64 = 33_312_000;
/// The first frame's timestamp: 1000.2 s after boot (docs/synth.md).
const FIRST_NS: i64 = 1_000_200_000_000;
/// 30 fps.
const INTERVAL_NS: i64 = 33_333_333;

fn base(seed: u64) -> SynthConfig {
    let mut config = SynthConfig::new(CameraProfile::parse(PROFILE).unwrap(), seed);
    config.render.supersample = 1;
    config
}

fn sequences(
    config: SynthConfig,
    frames: usize,
    ranges: TruthRanges,
    at_rest: bool,
) -> SequenceConfig {
    SequenceConfig::new(config, frames, ranges, at_rest).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrofuse-sequence-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The recording as gyrofuse-io reads a recording file.
fn parse(recording: &str) -> LoadedLog {
    let mut log = LoadedLog::default();
    read_into(&mut log, Path::new("recording.txt"), Format::Recording, recording.as_bytes());
    assert!(log.errors.is_empty(), "{:?}", log.errors);
    log
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let config = sequences(base(5), 3, TruthRanges::DEFAULT, false);
    let (a, b) = (scratch("a"), scratch("b"));
    for dir in [&a, &b] {
        let s = Sequence::draw(&config, 1, Category::Rain).unwrap();
        write_sequence(dir, &s).unwrap();
    }
    let mut want = vec![
        "frame_00001.png".to_string(),
        "frame_00002.png".into(),
        "frame_00003.png".into(),
        "meta.json".into(),
        "recording.txt".into(),
    ];
    for k in ["pair_00000", "pair_00001"] {
        for f in ["camera_flow.flo", "camera_valid.png", "flow.flo", "points.json", "valid.png"] {
            want.push(format!("{k}/{f}"));
        }
    }
    let dir = |root: &Path| root.join("sequence_00001");
    assert_eq!(std::fs::read_dir(dir(&a)).unwrap().count(), 3 + 2 + 2, "frames, files, pairs");
    for name in &want {
        let bytes = |root: &Path| std::fs::read(dir(root).join(name)).unwrap();
        assert!(bytes(&a) == bytes(&b), "{name}: the same seed wrote other bytes");
    }

    let s = Sequence::draw(&config, 1, Category::Rain).unwrap();
    let other =
        Sequence::draw(&sequences(base(6), 3, TruthRanges::DEFAULT, false), 1, Category::Rain)
            .unwrap();
    assert_ne!(s.recording, other.recording);
    assert_ne!(s.time_offset_ns, other.time_offset_ns);
    assert_ne!(s.frame(0), other.frame(0));
    // The weather's random part is the frame's own: two frames of a still camera differ.
    let still =
        Sequence::draw(&sequences(base(5), 2, TruthRanges::DEFAULT, true), 0, Category::Snow)
            .unwrap();
    assert_ne!(still.frame(0), still.frame(1));
    for dir in [a, b] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn the_truth_is_within_its_ranges_and_the_recording_declares_the_nominal_values() {
    let narrow = TruthRanges { offset_ns: 3_000_000, readout: 0.05, gyro_rate_hz: (200.0, 250.0) };
    for ranges in [TruthRanges::DEFAULT, narrow] {
        let config = sequences(base(11), 4, ranges, false);
        let mut offsets = Vec::new();
        for index in 0..8 {
            let s = Sequence::draw(&config, index, Category::ALL[index % 5]).unwrap();
            let (lo, hi) = ranges.gyro_rate_hz;
            assert!(s.time_offset_ns.abs() <= ranges.offset_ns, "{}", s.time_offset_ns);
            let scale = s.readout_ns as f64 / NOMINAL_READOUT_NS as f64 - 1.0;
            assert!(scale.abs() <= ranges.readout + 1e-7, "{scale}");
            assert!((lo..hi).contains(&s.gyro.rate_hz), "{}", s.gyro.rate_hz);
            assert_eq!(s.gyro.offset_ns, s.time_offset_ns);
            offsets.push(s.time_offset_ns);

            let m = &s.meta;
            assert_eq!(m["time_offset_ns"], s.time_offset_ns);
            assert_eq!(m["readout_ns"], s.readout_ns);
            assert_eq!(m["gyro_rate_hz"], s.gyro.rate_hz);
            assert_eq!(m["declared_time_offset_ns"], 0);
            assert_eq!(m["declared_readout_ns"], NOMINAL_READOUT_NS);
            let exposure = m["exposure_ns"].as_i64().unwrap();

            let log = parse(&s.recording);
            let spec = CameraSpec::from_records(&log.camera).unwrap();
            assert_eq!((spec.gyro_time_offset_ns, spec.readout_ns), (0, NOMINAL_READOUT_NS));
            let frames = log.frames().unwrap();
            assert_eq!(frames.len(), 4);
            for (k, f) in frames.iter().enumerate() {
                let want = FrameRecord {
                    number: Some(k as u64 + 1),
                    exposure_ns: Some(exposure),
                    frame_duration_ns: Some(INTERVAL_NS),
                    rolling_shutter_skew_ns: Some(NOMINAL_READOUT_NS),
                    ..FrameRecord::at(FIRST_NS + k as i64 * INTERVAL_NS)
                };
                assert_eq!(*f, want);
            }
            // The gyro's timestamps: a regular grid on the gyro clock, true offset included,
            // from 100 ms before the first frame to 100 ms past the last one's last row.
            let t: Vec<i64> = log.gyro.iter().map(|g| g.t_ns).collect();
            assert_eq!(t[0] - s.time_offset_ns, FIRST_NS - 100_000_000);
            let last_end = FIRST_NS + 3 * INTERVAL_NS + s.readout_ns + exposure;
            assert!(t[t.len() - 1] - s.time_offset_ns >= last_end + 100_000_000);
            let period = 1e9 / s.gyro.rate_hz;
            assert!(t.windows(2).all(|w| ((w[1] - w[0]) as f64 - period).abs() <= 0.5));
        }
        offsets.sort();
        assert!(
            offsets[0] < -ranges.offset_ns / 4 && offsets[7] > ranges.offset_ns / 4,
            "the offsets spread over their range: {offsets:?}"
        );
    }
}

/// Max and mean distance of the core's field (PerRow, landing row solved) of pair `k` from
/// `camera_flow` over `camera_valid`, with the offset and readout `(offset_ns, readout_ns)` put
/// in place of the recording's.
fn field_error(
    recording: &Path,
    k: usize,
    (offset_ns, readout_ns): (i64, i64),
    truth: &gyrofuse_synth::truth::Truth,
) -> (f64, f64) {
    let (loaded, profile) = gyrofuse_io::input::load(recording, None, None).unwrap();
    let profile =
        CameraProfile { camera: profile.camera.with_gyro_time_offset(offset_ns), ..profile };
    let frames: Vec<FrameRecord> = loaded
        .frames
        .iter()
        .map(|f| FrameRecord { rolling_shutter_skew_ns: Some(readout_ns), ..*f })
        .collect();
    let mut replay =
        Replay::new(&loaded.log.gyro, &frames, profile, HistoryConfig::default()).unwrap();
    let settings = FieldSettings {
        mode: FieldMode::PerRow,
        landing: LandingRow::Solved,
        ..Default::default()
    };
    let field = replay.forward_field(k as u64 + 1, &settings, (truth.width, truth.height)).unwrap();
    let (mut worst, mut sum, mut n) = (0.0f64, 0.0f64, 0usize);
    for (i, valid) in truth.camera_valid.iter().enumerate() {
        if *valid {
            let du = f64::from(field[2 * i] - truth.camera_flow[2 * i]);
            let dv = f64::from(field[2 * i + 1] - truth.camera_flow[2 * i + 1]);
            worst = worst.max(du.hypot(dv));
            sum += du.hypot(dv);
            n += 1;
        }
    }
    assert!(n > truth.width * truth.height / 2, "{n} valid pixels");
    (worst, sum / n as f64)
}

#[test]
fn the_core_field_with_the_true_offset_and_readout_matches_the_camera_flow() {
    let mut config = base(23);
    config.translation = false;
    config.scene = SceneRanges::STATIC;
    config.ideal_gyro = true;
    let config = sequences(config, 3, TruthRanges::DEFAULT, false);
    let dir = scratch("rotation");
    for index in [0, 1] {
        let s = Sequence::draw(&config, index, Category::Re).unwrap();
        let recording = dir.join(format!("recording_{index}.txt"));
        std::fs::write(&recording, &s.recording).unwrap();
        for k in 0..2 {
            let truth = s.pair_truth(k);
            let (max_true, mean_true) =
                field_error(&recording, k, (s.time_offset_ns, s.readout_ns), &truth);
            let (max_declared, mean_declared) =
                field_error(&recording, k, (0, NOMINAL_READOUT_NS), &truth);
            eprintln!(
                "sequence {index} pair {k} (offset {:.3} ms, readout {:.3} ms, gyro {:.0} Hz): \
                 core field vs camera flow, true values {max_true:.4} px max {mean_true:.5} \
                 mean; declared {max_declared:.4} px max {mean_declared:.4} mean",
                s.time_offset_ns as f64 * 1e-6,
                s.readout_ns as f64 * 1e-6,
                s.gyro.rate_hz
            );
            assert!(max_true < 0.02, "{max_true} px");
            assert!(mean_declared > 0.05 && mean_declared > 20.0 * mean_true, "{mean_declared} px");
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn at_rest_the_gyro_reads_bias_and_noise_and_the_camera_does_not_move() {
    let config = sequences(base(31), 3, TruthRanges::DEFAULT, true);
    let s = Sequence::draw(&config, 2, Category::Re).unwrap();
    let log = parse(&s.recording);
    let g = s.gyro;
    assert!(g.noise > 0.0, "a drawn gyro, not an ideal one");
    // The bias walks by bias_walk·√T over the ~0.3 s the gyro covers: 6 σ of it and of the noise.
    let span_s = (log.gyro[log.gyro.len() - 1].t_ns - log.gyro[0].t_ns) as f64 * 1e-9;
    let bound = 6.0 * (g.noise + g.bias_walk * span_s.sqrt());
    for sample in &log.gyro {
        for axis in 0..3 {
            let off = sample.rate[axis] - g.bias[axis];
            assert!(off.abs() < bound, "{off} rad/s off the bias, bound {bound}");
        }
    }
    let mean: Vec<f64> = (0..3)
        .map(|a| log.gyro.iter().map(|s| s.rate[a]).sum::<f64>() / log.gyro.len() as f64)
        .collect();
    eprintln!("at rest: gyro mean {mean:?} rad/s, bias {:?}, noise {:.4}", g.bias, g.noise);

    let truth = s.pair_truth(0);
    let moving = s.meta["moving_surfaces"].as_u64().unwrap();
    let biggest = truth
        .camera_flow
        .iter()
        .zip(truth.camera_valid.iter().flat_map(|v| [v, v]))
        .filter(|(_, v)| **v)
        .fold(0.0f32, |m, (f, _)| m.max(f.abs()));
    let valid = truth.camera_valid.iter().filter(|v| **v).count();
    eprintln!(
        "at rest: camera flow {biggest:e} px at most over {valid} valid pixels, {moving} movers"
    );
    assert!(biggest < 1e-6, "{biggest} px");
    assert_eq!(valid, truth.width * truth.height, "a still camera sees its whole frame again");

    let ideal = SequenceConfig::new(
        SynthConfig { ideal_gyro: true, ..base(31) },
        2,
        TruthRanges::DEFAULT,
        true,
    )
    .unwrap();
    let s = Sequence::draw(&ideal, 2, Category::Re).unwrap();
    assert!(parse(&s.recording).gyro.iter().all(|g| g.rate == [0.0; 3]));
}

#[test]
fn bad_settings_are_refused() {
    let make = |frames, ranges| SequenceConfig::new(base(1), frames, ranges, false).is_err();
    let d = TruthRanges::DEFAULT;
    assert!(make(1, d));
    assert!(make(2, TruthRanges { offset_ns: 60_000_000, ..d }));
    assert!(make(2, TruthRanges { readout: 1.0, ..d }));
    assert!(make(2, TruthRanges { gyro_rate_hz: (1000.0, 400.0), ..d }));
    assert!(!make(2, d));
}
