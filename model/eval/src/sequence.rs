//! Sequence benchmarks: the folders `gyrofuse synth --sequence N` writes (docs/synth.md,
//! "Sequences"), each pair folder `sequence_<S>/pair_<k>` scored as a sample, and the gyro
//! methods' recordings of a sequence: as declared, synced from the sequence's own frames, and
//! with the truth of its `meta.json`.
//!
//! Pair `k` is frames `frame_<k+1>.png` → `frame_<k+2>.png`, the recording's frames `k + 1` →
//! `k + 2`; its truth is read as a pair sample's ([`crate::dataset::Truth::load`]). A sequence
//! is synced once, from all its pairs, by `gyrofuse_io::sync::sync_recording` with the default
//! tracker and estimator; the estimate against the truth is kept as a [`SequenceSync`]. Where the
//! estimator refuses, the `-synced` methods use the declared recording and say so per sample.
//! Nothing here scores: the caller does, as for pair benchmarks.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use gyrofuse_core::{SyncConfig, TrackerConfig};
use gyrofuse_io::sync::{SyncRunError, sync_recording};
use serde::{Deserialize, Serialize};

use crate::dataset::{Entry, malformed};
use crate::error::EvalError;
use crate::methods::{Method, Outcome, Prediction, SampleRecording, Timing, read_prediction};

/// The `format` of a sequence dataset's `index.json`.
pub const INDEX_FORMAT: &str = "gyrofuse-synth-sequence";

/// One entry of a sequence dataset's `index.json`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SequenceEntry {
    /// Folder name, `sequence_<S>`.
    pub sequence: String,
    /// Category (RE, Dark, Fog, Rain, Snow).
    pub category: String,
    /// Split (train, val, test).
    pub split: String,
    /// Frames in the sequence (≥ 2); its pairs are `0..frames − 1`.
    pub frames: usize,
}

/// A sequence's truth and what its recording declares, from its `meta.json`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SequenceMeta {
    /// The true gyro time offset, gyro clock − camera clock, ns.
    pub time_offset_ns: i64,
    /// The true readout, ns.
    pub readout_ns: i64,
    /// The offset the recording declares, ns.
    pub declared_time_offset_ns: i64,
    /// The readout the recording declares, ns.
    pub declared_readout_ns: i64,
}

/// One sequence's sync against its truth, as the report keeps it (`sequences` in the JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SequenceSync {
    /// `sequence_<S>`.
    pub sequence: String,
    /// Its category.
    pub category: String,
    /// The estimator's model: `rotation` or `translation` (`gyrofuse eval --sync-translation`),
    /// `+bias` with the gyro bias estimated too (`--sync-bias`).
    #[serde(default)]
    pub model: String,
    /// Why the estimator refused (the `-synced` methods then use the declared recording), or
    /// `None` where it estimated.
    pub refused: Option<String>,
    /// Pairs fed to the estimator (all of the sequence's).
    pub pairs: usize,
    /// Pairs the estimate used (0 when refused).
    pub pairs_used: usize,
    /// Pairs held whose search window the gyro history did not cover (0 when refused).
    pub pairs_uncovered: usize,
    /// Point matches the estimate used (0 when refused).
    pub points_used: usize,
    /// The tracker's matches per pair, in order.
    pub matches: Vec<usize>,
    /// The matches the estimator kept per pair, in order (0: the pair was not usable).
    pub kept: Vec<usize>,
    /// meta.json's true offset, ns.
    pub true_offset_ns: i64,
    /// meta.json's true readout, ns.
    pub true_readout_ns: i64,
    /// The recording's declared offset, ns.
    pub declared_offset_ns: i64,
    /// The recording's declared readout, ns.
    pub declared_readout_ns: i64,
    /// The estimated offset, ns.
    pub offset_ns: Option<i64>,
    /// The estimated readout, ns.
    pub readout_ns: Option<i64>,
    /// The estimate's offset standard deviation (jackknife), ns.
    pub offset_std_ns: Option<f64>,
    /// The estimate's readout standard deviation, ns.
    pub readout_std_ns: Option<f64>,
    /// Estimated − true offset, ns.
    pub offset_error_ns: Option<i64>,
    /// 100 × (estimated − true readout) / true readout, %.
    pub readout_error_pct: Option<f64>,
    /// Declared − true offset, ns: what the sync had to correct.
    pub declared_offset_error_ns: i64,
    /// 100 × (declared − true readout) / true readout, %.
    pub declared_readout_error_pct: f64,
    /// Wall time of this sequence's sync (reading the frames, tracking, estimating), s.
    pub seconds: f64,
}

/// A sequence's recordings for the gyro methods: as declared, synced (when asked for) and with
/// the truth put back.
pub struct SequenceGyro {
    declared: SampleRecording,
    truth: SampleRecording,
    /// The synced recording, or why the declared one stands in for it.
    synced: Result<SampleRecording, String>,
}

/// Whether `<data>/index.json` is a sequence dataset's (`"format": "gyrofuse-synth-sequence"`).
pub fn is_sequence_index(data: &Path) -> Result<bool, EvalError> {
    let path = data.join("index.json");
    let json = read_json(&path)?;
    Ok(json.get("format").and_then(|f| f.as_str()) == Some(INDEX_FORMAT))
}

/// Reads a sequence dataset's `<data>/index.json`, keeping the sequences of `split` (every split
/// when it is `all`).
pub fn read_sequence_index(data: &Path, split: &str) -> Result<Vec<SequenceEntry>, EvalError> {
    let path = data.join("index.json");
    let json = read_json(&path)?;
    if json.get("format").and_then(|f| f.as_str()) != Some(INDEX_FORMAT) {
        return Err(malformed(&path, format!("\"format\" is not {INDEX_FORMAT:?}")));
    }
    let sequences = json
        .get("sequences")
        .and_then(|s| s.as_array())
        .ok_or_else(|| malformed(&path, "no \"sequences\" array"))?;
    let mut entries = Vec::new();
    for (i, s) in sequences.iter().enumerate() {
        let field = |k: &str| {
            s.get(k)
                .and_then(|v| v.as_str())
                .map(str::to_string)
                .ok_or_else(|| malformed(&path, format!("sequences[{i}] has no string \"{k}\"")))
        };
        let frames =
            s.get("frames").and_then(serde_json::Value::as_u64).filter(|n| *n >= 2).ok_or_else(
                || malformed(&path, format!("sequences[{i}]: \"frames\" is not ≥ 2")),
            )?;
        let entry = SequenceEntry {
            sequence: field("sequence")?,
            category: field("category")?,
            split: field("split")?,
            frames: frames as usize,
        };
        if entry.sequence.contains(['/', '\\']) || entry.sequence.starts_with('.') {
            return Err(malformed(
                &path,
                format!("sequences[{i}]: {:?} is not a folder name", entry.sequence),
            ));
        }
        if split == "all" || entry.split == split {
            entries.push(entry);
        }
    }
    Ok(entries)
}

impl SequenceEntry {
    /// `<data>/sequence_<S>`.
    pub fn dir(&self, data: &Path) -> PathBuf {
        data.join(&self.sequence)
    }

    /// Its pairs as samples: `sequence_<S>/pair_<k>` (the predictions of an external method are
    /// looked up at `<predictions>/sequence_<S>/pair_<k>/`), of the sequence's category.
    pub fn pairs(&self) -> Vec<Entry> {
        (0..self.frames - 1)
            .map(|k| Entry {
                sample: format!("{}/{}", self.sequence, pair_name(k)),
                category: self.category.clone(),
                split: self.split.clone(),
            })
            .collect()
    }

    /// The frames by recording number: `n` → `frame_<n>.png`.
    pub fn frame_files(&self, data: &Path) -> BTreeMap<u64, PathBuf> {
        let dir = self.dir(data);
        (1..=self.frames).map(|n| (n as u64, dir.join(format!("frame_{n:05}.png")))).collect()
    }
}

/// `pair_<k>`, zero-padded to 5 digits as `gyrofuse synth` names them.
pub fn pair_name(k: usize) -> String {
    format!("pair_{k:05}")
}

impl SequenceMeta {
    /// Reads `meta.json`'s `time_offset_ns`, `readout_ns`, `declared_time_offset_ns` and
    /// `declared_readout_ns`.
    pub fn load(path: &Path) -> Result<Self, EvalError> {
        let json = read_json(path)?;
        let int = |k: &str| {
            json.get(k)
                .and_then(serde_json::Value::as_i64)
                .ok_or_else(|| malformed(path, format!("no integer \"{k}\"")))
        };
        Ok(Self {
            time_offset_ns: int("time_offset_ns")?,
            readout_ns: int("readout_ns")?,
            declared_time_offset_ns: int("declared_time_offset_ns")?,
            declared_readout_ns: int("declared_readout_ns")?,
        })
    }
}

impl SequenceGyro {
    /// Loads the sequence's `recording.txt` as declared and with the truth of its `meta.json`;
    /// with `sync`, also syncs it from all its pairs (one run of `sync_recording` with that
    /// configuration) and gives the estimate against the truth. An estimator's refusal (or the tracker's, or a pair the gyro
    /// does not cover) is no error: the declared recording stands in for the synced one. A
    /// frame missing, unreadable or of another size than the camera's is an error.
    pub fn load(
        data: &Path,
        entry: &SequenceEntry,
        sync: Option<SyncConfig>,
    ) -> Result<(Self, Option<SequenceSync>), EvalError> {
        let dir = entry.dir(data);
        let recording = dir.join("recording.txt");
        let meta = SequenceMeta::load(&dir.join("meta.json"))?;
        let declared = SampleRecording::load(&recording)?;
        let truth =
            SampleRecording::load(&recording)?.with_timing(meta.time_offset_ns, meta.readout_ns)?;
        let Some(config) = sync else {
            let synced = Err("not synced".to_string());
            return Ok((Self { declared, truth, synced }, None));
        };
        let start = Instant::now();
        let frames = entry.frame_files(data);
        let last = entry.frames as u64 - 1;
        let run = sync_recording(
            declared.loaded(),
            declared.profile(),
            &frames,
            (1, last),
            &TrackerConfig::default(),
            config,
        );
        let seconds = start.elapsed().as_secs_f64();
        let pct =
            |readout: i64| 100.0 * (readout - meta.readout_ns) as f64 / meta.readout_ns as f64;
        let mut record = SequenceSync {
            sequence: entry.sequence.clone(),
            category: entry.category.clone(),
            model: format!(
                "{}{}",
                if config.estimate_translation { "translation" } else { "rotation" },
                if config.estimate_bias { "+bias" } else { "" }
            ),
            refused: None,
            pairs: 0,
            pairs_used: 0,
            pairs_uncovered: 0,
            points_used: 0,
            matches: Vec::new(),
            kept: Vec::new(),
            true_offset_ns: meta.time_offset_ns,
            true_readout_ns: meta.readout_ns,
            declared_offset_ns: declared.declared_offset_ns(),
            declared_readout_ns: declared.declared_readout_ns(1)?,
            offset_ns: None,
            readout_ns: None,
            offset_std_ns: None,
            readout_std_ns: None,
            offset_error_ns: None,
            readout_error_pct: None,
            declared_offset_error_ns: declared.declared_offset_ns() - meta.time_offset_ns,
            declared_readout_error_pct: pct(declared.declared_readout_ns(1)?),
            seconds,
        };
        let estimate = match run {
            Ok(run) => {
                record.pairs = run.pairs.len();
                record.matches = run.pairs.iter().map(|p| p.matches.len()).collect();
                record.kept = run.pairs.iter().map(|p| p.kept).collect();
                run.estimate.map_err(|e| e.to_string())
            }
            Err(
                e @ (SyncRunError::MissingFrame(..)
                | SyncRunError::Image(_)
                | SyncRunError::FrameSize { .. }),
            ) => return Err(EvalError::Sync(e)),
            Err(e) => Err(e.to_string()),
        };
        let synced = match estimate {
            Ok(e) => {
                record.pairs_used = e.pairs_used;
                record.pairs_uncovered = e.pairs_uncovered;
                record.points_used = e.points_used;
                record.offset_ns = Some(e.gyro_time_offset_ns);
                record.readout_ns = Some(e.readout_ns);
                record.offset_std_ns = Some(e.offset_std_ns);
                record.readout_std_ns = Some(e.readout_std_ns);
                record.offset_error_ns = Some(e.gyro_time_offset_ns - meta.time_offset_ns);
                record.readout_error_pct = Some(pct(e.readout_ns));
                Ok(SampleRecording::load(&recording)?
                    .with_timing(e.gyro_time_offset_ns, e.readout_ns)?)
            }
            Err(why) => {
                record.refused = Some(why.clone());
                Err(format!(
                    "sync of {} refused ({why}): the declared recording's field",
                    entry.sequence
                ))
            }
        };
        Ok((Self { declared, truth, synced }, Some(record)))
    }

    /// `method`'s prediction for pair `k` (frames `k + 1` → `k + 2` of the recording), at
    /// `width × height`, with the reason a `-synced` method used the declared recording
    /// instead (its sequence's sync refused). `sample` is the pair's name in the index, where
    /// an external method's predictions are looked up.
    pub fn predict(
        &self,
        method: &Method,
        sample: &str,
        k: usize,
        width: usize,
        height: usize,
    ) -> Result<(Outcome, Option<String>), EvalError> {
        let a = k as u64 + 1;
        let (recording, fallback) = match method {
            Method::Identity => {
                let zero = Prediction::Flow(vec![0.0; 2 * width * height]);
                return Ok((Outcome::Predicted(zero), None));
            }
            Method::Predictions { dir, kind, .. } => {
                let outcome =
                    read_prediction(&dir.join(sample), kind == "homography", width, height)?;
                return Ok((outcome, None));
            }
            Method::Gyro(..) => (&self.declared, None),
            Method::GyroTimed(_, _, Timing::True) => (&self.truth, None),
            Method::GyroTimed(_, _, Timing::Synced) => match &self.synced {
                Ok(synced) => (synced, None),
                Err(why) => (&self.declared, Some(why.clone())),
            },
        };
        let settings = method.field_settings().unwrap_or_default();
        let field = recording.forward_field(a, settings, width, height)?;
        let outcome = Outcome::checked(Prediction::Flow(field), || {
            format!("the {} field of pair {a}→{}", method.name(), a + 1)
        });
        Ok((outcome, fallback))
    }
}

fn read_json(path: &Path) -> Result<serde_json::Value, EvalError> {
    let bytes = gyrofuse_io::read_file(path)?;
    serde_json::from_slice(&bytes).map_err(|e| malformed(path, format!("not JSON: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("gyrofuse-eval-seq-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_sequence_index_lists_its_pairs_with_the_sequence_category() {
        let dir = scratch("index");
        let index = r#"{"format": "gyrofuse-synth-sequence", "version": 1, "sequences": [
            {"sequence": "sequence_00000", "category": "Fog", "split": "test", "seed": 1, "frames": 3},
            {"sequence": "sequence_00001", "category": "RE", "split": "val", "seed": 2, "frames": 4}]}"#;
        std::fs::write(dir.join("index.json"), index).unwrap();
        assert!(is_sequence_index(&dir).unwrap());
        let all = read_sequence_index(&dir, "all").unwrap();
        assert_eq!(all.len(), 2);
        let test = read_sequence_index(&dir, "test").unwrap();
        assert_eq!(test.len(), 1);
        let pairs: Vec<(String, String)> =
            all.iter().flat_map(|s| s.pairs()).map(|e| (e.sample, e.category)).collect();
        let expected = [
            ("sequence_00000/pair_00000", "Fog"),
            ("sequence_00000/pair_00001", "Fog"),
            ("sequence_00001/pair_00000", "RE"),
            ("sequence_00001/pair_00001", "RE"),
            ("sequence_00001/pair_00002", "RE"),
        ];
        assert_eq!(pairs, expected.map(|(a, b)| (a.to_string(), b.to_string())));
        let frames = all[0].frame_files(&dir);
        assert_eq!(frames[&1], dir.join("sequence_00000/frame_00001.png"));
        assert_eq!(frames[&3], dir.join("sequence_00000/frame_00003.png"));
        assert_eq!(frames.len(), 3);
    }

    #[test]
    fn a_pair_index_is_not_a_sequence_index_and_bad_entries_are_named() {
        let dir = scratch("bad");
        std::fs::write(dir.join("index.json"), r#"{"samples": []}"#).unwrap();
        assert!(!is_sequence_index(&dir).unwrap());
        for (body, needle) in [
            (
                r#""sequences": [{"sequence": "s", "category": "RE", "split": "test", "frames": 1}]"#,
                "≥ 2",
            ),
            (
                r#""sequences": [{"sequence": "../s", "category": "RE", "split": "test", "frames": 3}]"#,
                "not a folder name",
            ),
            (r#""sequences": [{"sequence": "s", "split": "test", "frames": 3}]"#, "\"category\""),
            (r#""samples": []"#, "no \"sequences\""),
        ] {
            let text = format!(r#"{{"format": "gyrofuse-synth-sequence", {body}}}"#);
            std::fs::write(dir.join("index.json"), text).unwrap();
            let e = read_sequence_index(&dir, "all").unwrap_err().to_string();
            assert!(e.contains(needle), "{e:?} does not name {needle:?}");
        }
    }
}
