//! Sequences: `N` consecutive frames of one hand-shake trajectory through one scene, with a
//! known gyro time offset and rolling-shutter readout, for estimators of both (issue 26).
//!
//! A sequence draws, from its own seed, what a sample draws (trajectory, scene, exposure,
//! category, weather; [`crate::sample`]) and then its truth: the gyro clock's offset from the
//! camera clock, uniform in ±`offset_range_ns`; the readout, the profile's × (1 + u) with u
//! uniform in ±`readout_range`; the gyro rate, uniform in `gyro_rate_hz`. The frames are rendered
//! with the true readout and the gyro is sampled with the true offset, but the recording declares
//! the profile's nominal offset and readout, as a phone whose metadata is off would. Frames are
//! `frame_interval_ns` apart; movers keep moving across the sequence; the weather's parameters
//! are drawn once and its random parts (noise, streaks, flakes) per frame. `at_rest` holds the
//! camera still (no rotation, no translation) for checking that an estimator refuses.
//! A readout drawn longer than the frame interval (the Mi CC9's 33.312 ms × 1.2 at 30 fps)
//! overlaps consecutive frames, which no real sensor does; the geometry does not mind.
//!
//! [`Sequence::draw`] draws everything and writes the recording, which is cheap; the frames and
//! the pairs' ground truth are rendered one at a time ([`Sequence::frame`],
//! [`Sequence::pair_truth`]), so that a caller can spread them over threads and hold little.
//!
//! The folder format (documented in `docs/synth.md`):
//!
//! ```text
//! <out>/index.json                          {"format": "gyrofuse-synth-sequence", "version": 1,
//!                                            "sequences": [...]}
//! <out>/sequence_<S>/frame_<n>.png          frame n = 1..=N as the recording numbers it, RGB8 sRGB
//! <out>/sequence_<S>/recording.txt          gyrofuse recording: camera, frames 1..=N, the gyro
//! <out>/sequence_<S>/meta.json              the truth and every drawn parameter
//! <out>/sequence_<S>/pair_<k>/flow.flo      frames k → k+1 (recording frames k+1 → k+2), as a
//! <out>/sequence_<S>/pair_<k>/valid.png     sample folder has them (crate::dataset)
//! <out>/sequence_<S>/pair_<k>/camera_flow.flo
//! <out>/sequence_<S>/pair_<k>/camera_valid.png
//! <out>/sequence_<S>/pair_<k>/points.json
//! ```
//!
//! Each index entry is `{"sequence": "sequence_<S>", "category": "Fog", "split": "test",
//! "seed": …, "frames": N}`.

use std::fmt;
use std::path::Path;

use crate::dataset::{create_dir, write_json, write_rgb, write_text, write_truth};
use crate::error::SynthError;
use crate::imu::{self, GyroModel};
use crate::motion::CameraMotion;
use crate::render::{RenderOptions, render};
use crate::sample::{
    ATTEMPTS, FRAME_A_AFTER_ORIGIN_NS, GYRO_MARGIN_NS, MIN_POINTS, ORIGIN_NS, Shot, Streams,
    SynthConfig, recording_text, sample_seed,
};
use crate::truth::{Pair, Truth};
use crate::view::{Capture, Pinhole};
use crate::weather::{Category, Weather};

/// Where a sequence's truth is drawn from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthRanges {
    /// The gyro time offset is uniform in ± this, ns (0..=50 ms).
    pub offset_ns: i64,
    /// The readout is the profile's × (1 + u), u uniform in ± this (0 ≤ it < 1).
    pub readout: f64,
    /// The gyro rate is uniform in `[lo, hi)`, Hz (1 ≤ lo ≤ hi ≤ 10 000).
    pub gyro_rate_hz: (f64, f64),
}

impl TruthRanges {
    /// ±10 ms, ±20 %, 400–1000 Hz.
    pub const DEFAULT: Self =
        Self { offset_ns: 10_000_000, readout: 0.2, gyro_rate_hz: (400.0, 1000.0) };
}

/// What every sequence of a dataset shares.
#[derive(Clone, Debug)]
pub struct SequenceConfig {
    base: SynthConfig,
    frames: usize,
    ranges: TruthRanges,
    at_rest: bool,
}

/// Why a [`SequenceConfig`] was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum SequenceConfigError {
    /// A sequence needs at least 2 frames.
    Frames(usize),
    /// The offset range is outside 0..=50 ms (the gyro covers 100 ms beyond the frames).
    OffsetRange(i64),
    /// The readout range is outside `[0, 1)`.
    ReadoutRange(f64),
    /// The gyro rate range is not `1 ≤ lo ≤ hi ≤ 10 000` Hz.
    GyroRate(f64, f64),
}

impl fmt::Display for SequenceConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Frames(n) => write!(f, "a sequence needs at least 2 frames, not {n}"),
            Self::OffsetRange(ns) => {
                write!(f, "offset range ±{} ms: must be within 0..=50 ms", *ns as f64 * 1e-6)
            }
            Self::ReadoutRange(u) => write!(f, "readout range ±{u}: must be in [0, 1)"),
            Self::GyroRate(lo, hi) => {
                write!(f, "gyro rate range {lo},{hi} Hz: must be 1 ≤ lo ≤ hi ≤ 10000")
            }
        }
    }
}

impl std::error::Error for SequenceConfigError {}

impl SequenceConfig {
    /// Sequences of `frames` frames of `base`'s camera, scenes, shake, frame interval and
    /// rendering (its `gyro_rate_hz` is not used: the rate is drawn), with their truth drawn
    /// from `ranges`; `at_rest` holds the camera still.
    pub fn new(
        base: SynthConfig,
        frames: usize,
        ranges: TruthRanges,
        at_rest: bool,
    ) -> Result<Self, SequenceConfigError> {
        let (lo, hi) = ranges.gyro_rate_hz;
        if frames < 2 {
            return Err(SequenceConfigError::Frames(frames));
        }
        if !(0..=50_000_000).contains(&ranges.offset_ns) {
            return Err(SequenceConfigError::OffsetRange(ranges.offset_ns));
        }
        if !(0.0..1.0).contains(&ranges.readout) {
            return Err(SequenceConfigError::ReadoutRange(ranges.readout));
        }
        if !(1.0 <= lo && lo <= hi && hi <= 10_000.0) {
            return Err(SequenceConfigError::GyroRate(lo, hi));
        }
        Ok(Self { base, frames, ranges, at_rest })
    }

    /// What the sequences share with pair samples.
    pub fn base(&self) -> &SynthConfig {
        &self.base
    }
}

/// One drawn sequence: its truth and recording, and what its frames and pairs are rendered from.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// Its index in the dataset.
    pub index: usize,
    /// Its own seed (from the dataset's seed and the index, as a sample's).
    pub seed: u64,
    /// Its category.
    pub category: Category,
    /// Each frame's `android.sensor.timestamp` on the camera clock, ns.
    pub timestamps_ns: Vec<i64>,
    /// The true gyro time offset, gyro clock − camera clock, ns.
    pub time_offset_ns: i64,
    /// The true readout (rolling-shutter skew), ns.
    pub readout_ns: i64,
    /// The gyroscope (its `offset_ns` is `time_offset_ns`).
    pub gyro: GyroModel,
    /// The gyrofuse recording: camera and frames 1..=N as declared, the gyro.
    pub recording: String,
    /// Everything drawn, for `meta.json`.
    pub meta: serde_json::Value,
    camera: Pinhole,
    shot: Shot,
    weather: Weather,
    captures: Vec<Capture>,
    streams: Streams,
    render: RenderOptions,
}

/// One file or folder of a sequence's folder, to be rendered and written on its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// `frame_<k + 1>.png`.
    Frame(usize),
    /// `pair_<k>/`, frames k → k+1.
    Pair(usize),
}

impl Sequence {
    /// Draws sequence `index` of `category`: the scene is redrawn while a pair of consecutive
    /// frames shows fewer than [`MIN_POINTS`] matchable static points.
    pub fn draw(
        config: &SequenceConfig,
        index: usize,
        category: Category,
    ) -> Result<Self, SynthError> {
        let base = &config.base;
        let (camera, degrees, back) = base.camera()?;
        let seed = sample_seed(base.seed, index);
        let nominal = base.profile.readout_ns;
        let n = config.frames;
        for attempt in 0..ATTEMPTS {
            let streams = Streams { seed, attempt };
            let mut shot = Shot::draw(base, &camera, category, &streams);
            if config.at_rest {
                shot.motion = CameraMotion::still();
            }
            let mut truth = streams.get(10);
            let r = &config.ranges;
            let offset = r.offset_ns as f64;
            let time_offset_ns = truth.range(-offset, offset).round() as i64;
            let readout_ns =
                (nominal as f64 * (1.0 + truth.range(-r.readout, r.readout))).round() as i64;
            let rate_hz = truth.range(r.gyro_rate_hz.0, r.gyro_rate_hz.1);

            let first_ns = ORIGIN_NS + FRAME_A_AFTER_ORIGIN_NS;
            let timestamps_ns: Vec<i64> =
                (0..n).map(|k| first_ns + k as i64 * base.frame_interval_ns).collect();
            let captures: Vec<Capture> =
                timestamps_ns.iter().map(|&t| shot.capture(base, t, readout_ns)).collect();
            let pair = |k: usize| Pair {
                scene: &shot.scene,
                motion: &shot.motion,
                camera: &camera,
                a: &captures[k],
                b: &captures[k + 1],
            };
            // The matched points alone (the dense truth is rendered later, with the same stream).
            if (0..n - 1).any(|k| pair(k).points(&mut streams.of(4, k)).len() < MIN_POINTS) {
                continue;
            }
            let weather = Weather::draw(category, &mut streams.get(5));
            let gyro = GyroModel {
                offset_ns: time_offset_ns,
                ..base.gyro_model(rate_hz, &mut streams.get(8))
            };
            let last_end = timestamps_ns[n - 1] + readout_ns + shot.exposure_ns;
            let samples = imu::sample(
                &shot.motion,
                &imu::device_to_camera(degrees, back),
                &gyro,
                ORIGIN_NS,
                (first_ns - GYRO_MARGIN_NS, last_end + GYRO_MARGIN_NS),
                &mut streams.get(9),
            );
            let spec = base.declared_spec();
            let numbered: Vec<(u64, i64)> =
                timestamps_ns.iter().enumerate().map(|(k, &t)| (k as u64 + 1, t)).collect();
            let recording = recording_text(
                &spec,
                &numbered,
                shot.exposure_ns,
                base.frame_interval_ns,
                spec.readout_ns,
                &samples,
            );
            let mut meta = shot.meta(base, &camera, &streams, category, &weather, &gyro);
            for (key, value) in [
                ("sequence", index.into()),
                ("frames", n.into()),
                ("frame_timestamps_ns", timestamps_ns.clone().into()),
                ("time_offset_ns", time_offset_ns.into()),
                ("readout_ns", readout_ns.into()),
                ("declared_time_offset_ns", spec.gyro_time_offset_ns.into()),
                ("declared_readout_ns", spec.readout_ns.into()),
                ("gyro_rate_hz", rate_hz.into()),
                ("at_rest", config.at_rest.into()),
                ("offset_range_ns", r.offset_ns.into()),
                ("readout_range", r.readout.into()),
                ("gyro_rate_range_hz", vec![r.gyro_rate_hz.0, r.gyro_rate_hz.1].into()),
            ] {
                meta[key] = value;
            }
            meta["gyro"]["time_offset_ns"] = time_offset_ns.into();
            return Ok(Self {
                index,
                seed,
                category,
                timestamps_ns,
                time_offset_ns,
                readout_ns,
                gyro,
                recording,
                meta,
                camera,
                shot,
                weather,
                captures,
                streams,
                render: base.render,
            });
        }
        Err(SynthError::NoMatchableScene { index, attempts: ATTEMPTS, min_points: MIN_POINTS })
    }

    /// Frames in the sequence.
    pub fn len(&self) -> usize {
        self.captures.len()
    }

    /// Always false: a sequence has at least 2 frames.
    pub fn is_empty(&self) -> bool {
        self.captures.is_empty()
    }

    /// Frame `k` (0-based; the recording's frame `k + 1`), interleaved 8-bit sRGB, with the
    /// weather and its own noise.
    pub fn frame(&self, k: usize) -> Vec<u8> {
        let s = &self.shot;
        let rendered = render(&s.scene, &s.motion, &self.camera, &self.captures[k], &self.render);
        self.weather.apply(&rendered, &mut self.streams.of(6, k))
    }

    /// The ground truth of frames `k` → `k + 1` (`k + 1 < len()`).
    pub fn pair_truth(&self, k: usize) -> Truth {
        let pair = Pair {
            scene: &self.shot.scene,
            motion: &self.shot.motion,
            camera: &self.camera,
            a: &self.captures[k],
            b: &self.captures[k + 1],
        };
        pair.truth(&mut self.streams.of(4, k))
    }

    /// Every part of the sequence's folder: the frames, then the pairs.
    pub fn parts(&self) -> impl Iterator<Item = Part> + use<> {
        let n = self.len();
        (0..n).map(Part::Frame).chain((0..n - 1).map(Part::Pair))
    }

    /// The sequence's entry of `index.json`.
    pub fn index_entry(&self, split: &str) -> serde_json::Value {
        serde_json::json!({
            "sequence": sequence_name(self.index),
            "category": self.category.name(),
            "split": split,
            "seed": self.seed,
            "frames": self.len(),
        })
    }
}

/// `sequence_<index>`, zero-padded to 5 digits so that names sort in order.
pub fn sequence_name(index: usize) -> String {
    format!("sequence_{index:05}")
}

/// `frame_<n>.png` of 0-based frame `k`, `n = k + 1` its number in the recording (as
/// `RE_frame-<n>.jpg` of the real recording, so that `gyrofuse sync --frames` pairs the files
/// with the recording's frames), zero-padded to 5 digits.
pub fn frame_name(k: usize) -> String {
    format!("frame_{:05}.png", k + 1)
}

/// `pair_<k>`, zero-padded to 5 digits.
pub fn pair_name(k: usize) -> String {
    format!("pair_{k:05}")
}

/// Creates `<out>/sequence_<index>/` with its `recording.txt` and `meta.json`.
pub fn write_head(out: &Path, sequence: &Sequence) -> Result<(), SynthError> {
    let dir = out.join(sequence_name(sequence.index));
    create_dir(&dir)?;
    write_text(&dir.join("recording.txt"), &sequence.recording)?;
    write_json(&dir.join("meta.json"), &sequence.meta)
}

/// Renders and writes one part into the folder [`write_head`] made.
pub fn write_part(out: &Path, sequence: &Sequence, part: Part) -> Result<(), SynthError> {
    let dir = out.join(sequence_name(sequence.index));
    let (w, h) = (sequence.camera.width, sequence.camera.height);
    match part {
        Part::Frame(k) => write_rgb(&dir.join(frame_name(k)), w, h, &sequence.frame(k)),
        Part::Pair(k) => {
            let pair_dir = dir.join(pair_name(k));
            create_dir(&pair_dir)?;
            write_truth(&pair_dir, &sequence.pair_truth(k))
        }
    }
}

/// Writes the whole folder of one sequence, one part after the other.
pub fn write_sequence(out: &Path, sequence: &Sequence) -> Result<(), SynthError> {
    write_head(out, sequence)?;
    sequence.parts().try_for_each(|part| write_part(out, sequence, part))
}

/// Writes `<out>/index.json` for `entries` ([`Sequence::index_entry`], one per sequence).
pub fn write_index(out: &Path, entries: &[serde_json::Value]) -> Result<(), SynthError> {
    let index = serde_json::json!({
        "format": "gyrofuse-synth-sequence",
        "version": 1,
        "sequences": entries,
    });
    write_json(&out.join("index.json"), &index)
}
