//! The methods `gyrofuse eval` scores and how each one's prediction for a sample is obtained:
//! identity (zero flow), the gyro field of `gyrofuse-core` (banded, SLERP, per-row; from the
//! sample's `recording.txt`, or for banded from `gyro_homo.npy` when present), the same field
//! with the gyro time offset and readout replaced (`-synced`: estimated from a sequence's frames,
//! [`crate::sequence`]; `-true`: the truth of `meta.json`), and external predictions read from a
//! folder (`flow.flo` or `homography.json` per sample). Nothing here computes a gyro field
//! itself: the core does, with `FieldSettings::default()` and the mode changed, forward field,
//! level 0, of the recording's first frame into the next (a sequence's pair: its own frames).

use std::path::{Path, PathBuf};

use gyrofuse_core::{FieldDirection, FieldMode, FieldSettings, HistoryConfig, LandingRow};

use crate::dataset::{malformed, read_flo_sized, read_gyro_homo};
use crate::error::EvalError;
use crate::metrics::{banded_field, homography_field};
use gyrofuse_io::input::Loaded;
use gyrofuse_io::profile::{CameraProfile, CameraSpec};
use gyrofuse_io::replay::Replay;

/// A method to score.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// Zero flow everywhere, the identity homography.
    Identity,
    /// The gyro field in this mode, with this landing row (`-solved` names: the rolling-shutter
    /// landing row solved per pixel, `LandingRow::Solved`).
    Gyro(FieldMode, LandingRow),
    /// The same gyro field from the recording with another gyro time offset and readout
    /// (`-synced`, `-true` names).
    GyroTimed(FieldMode, LandingRow, Timing),
    /// An external method's predictions folder.
    Predictions {
        /// Its name in the report.
        name: String,
        /// The folder.
        dir: PathBuf,
        /// `flow` or `homography`, from `method.json` (`flow` without one).
        kind: String,
        /// `details` from `method.json`.
        details: Option<String>,
    },
}

/// Where a [`Method::GyroTimed`] takes the gyro time offset and readout from, in place of
/// what the recording declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Timing {
    /// `-synced`: what `gyrofuse_io::sync::sync_recording` estimates from a sequence's own
    /// frames (sequence benchmarks only; a refused sync falls back to the declared recording).
    Synced,
    /// `-true`: the truth of `meta.json` (a sequence's `time_offset_ns` and `readout_ns`; a pair
    /// sample's `gyro.time_offset_ns`, its readout being the declared one).
    True,
}

impl Timing {
    /// The suffix of the method's name.
    pub fn suffix(self) -> &'static str {
        match self {
            Self::Synced => "-synced",
            Self::True => "-true",
        }
    }
}

/// A method's answer for one sample.
#[derive(Clone, Debug)]
pub enum Prediction {
    /// A dense forward flow a → b at the frame size.
    Flow(Vec<f32>),
    /// A homography a → b (row-major) and its field.
    Homography([f64; 9], Vec<f32>),
}

/// What a method gives for a sample: its prediction, or why it has none (a failure: the
/// sample is then scored as identity and counted).
#[derive(Clone, Debug)]
pub enum Outcome {
    /// The method predicted.
    Predicted(Prediction),
    /// The method has no prediction for this sample, and why.
    Missing(String),
}

impl Outcome {
    /// `prediction`, or a [`Outcome::Missing`] naming `what` when its flow (the homography's
    /// field for a homography) or its homography has a non-finite value: such a prediction is
    /// a failure, scored as identity and counted, never averaged over its finite samples only.
    pub fn checked(prediction: Prediction, what: impl FnOnce() -> String) -> Self {
        let finite = match &prediction {
            Prediction::Flow(f) => f.iter().all(|v| v.is_finite()),
            Prediction::Homography(h, f) => {
                h.iter().all(|v| v.is_finite()) && f.iter().all(|v| v.is_finite())
            }
        };
        if finite {
            Self::Predicted(prediction)
        } else {
            Self::Missing(format!("non-finite values in {}", what()))
        }
    }
}

/// The built-in method names, as `--method` takes them.
pub const BUILT_IN: [&str; 7] = [
    "identity",
    "gyro-banded",
    "gyro-slerp",
    "gyro-per-row",
    "gyro-banded-solved",
    "gyro-slerp-solved",
    "gyro-per-row-solved",
];

impl Method {
    /// Parses a `--method` name: one of [`BUILT_IN`], or one of its gyro methods with
    /// `-synced` or `-true` after it.
    pub fn built_in(name: &str) -> Result<Self, EvalError> {
        for timing in [Timing::Synced, Timing::True] {
            if let Some(base) = name.strip_suffix(timing.suffix()) {
                return match Self::built_in(base) {
                    Ok(Self::Gyro(mode, landing)) => Ok(Self::GyroTimed(mode, landing, timing)),
                    _ => Err(EvalError::Method(format!(
                        "unknown method {name:?}: {} goes after a gyro method ({})",
                        timing.suffix(),
                        BUILT_IN[1..].join(", ")
                    ))),
                };
            }
        }
        match name {
            "identity" => Ok(Self::Identity),
            "gyro-banded" => Ok(Self::Gyro(FieldMode::Banded, LandingRow::SameRow)),
            "gyro-slerp" => Ok(Self::Gyro(FieldMode::Slerp, LandingRow::SameRow)),
            "gyro-per-row" => Ok(Self::Gyro(FieldMode::PerRow, LandingRow::SameRow)),
            "gyro-banded-solved" => Ok(Self::Gyro(FieldMode::Banded, LandingRow::Solved)),
            "gyro-slerp-solved" => Ok(Self::Gyro(FieldMode::Slerp, LandingRow::Solved)),
            "gyro-per-row-solved" => Ok(Self::Gyro(FieldMode::PerRow, LandingRow::Solved)),
            other => Err(EvalError::Method(format!(
                "unknown method {other:?}: built in are {}, each gyro one also with -synced or -true; external ones \
                 come with --predictions NAME=DIR",
                BUILT_IN.join(", ")
            ))),
        }
    }

    /// Parses `--predictions NAME=DIR`, reading `DIR/method.json` when there is one.
    pub fn predictions(spec: &str) -> Result<Self, EvalError> {
        let (name, dir) =
            spec.split_once('=').filter(|(n, d)| !n.is_empty() && !d.is_empty()).ok_or_else(
                || EvalError::Method(format!("--predictions must be NAME=DIR, not {spec:?}")),
            )?;
        let dir = PathBuf::from(dir);
        if !dir.is_dir() {
            return Err(EvalError::Method(format!(
                "--predictions {name}: {} is not a folder",
                dir.display()
            )));
        }
        let (mut kind, mut details) = ("flow".to_string(), None);
        let meta = dir.join("method.json");
        if meta.exists() {
            let bytes = gyrofuse_io::read_file(&meta)?;
            let json: serde_json::Value = serde_json::from_slice(&bytes)
                .map_err(|e| malformed(&meta, format!("not JSON: {e}")))?;
            if let Some(k) = json.get("kind") {
                match k.as_str() {
                    Some(k @ ("flow" | "homography")) => kind = k.to_string(),
                    _ => {
                        return Err(malformed(
                            &meta,
                            "\"kind\" must be \"flow\" or \"homography\"",
                        ));
                    }
                }
            }
            details = json.get("details").and_then(|d| d.as_str()).map(str::to_string);
        }
        Ok(Self::Predictions { name: name.to_string(), dir, kind, details })
    }

    /// The method's name in reports.
    pub fn name(&self) -> String {
        match self {
            Self::Identity => "identity".into(),
            Self::Gyro(mode, landing) => {
                let mode = match mode {
                    FieldMode::Banded => "banded",
                    FieldMode::Slerp => "slerp",
                    _ => "per-row",
                };
                let solved = if *landing == LandingRow::Solved { "-solved" } else { "" };
                format!("gyro-{mode}{solved}")
            }
            Self::GyroTimed(mode, landing, timing) => {
                format!("{}{}", Self::Gyro(*mode, *landing).name(), timing.suffix())
            }
            Self::Predictions { name, .. } => name.clone(),
        }
    }

    /// The gyro field's settings of a gyro method (`None` for the others).
    pub fn field_settings(&self) -> Option<FieldSettings> {
        match self {
            Self::Gyro(mode, landing) | Self::GyroTimed(mode, landing, _) => {
                Some(FieldSettings { mode: *mode, landing: *landing, ..FieldSettings::default() })
            }
            _ => None,
        }
    }

    /// `identity`, `gyro` or the predictions' kind.
    pub fn kind(&self) -> String {
        match self {
            Self::Identity => "identity".into(),
            Self::Gyro(..) | Self::GyroTimed(..) => "gyro".into(),
            Self::Predictions { kind, .. } => kind.clone(),
        }
    }

    /// A line on where the predictions come from.
    pub fn details(&self) -> Option<String> {
        match self {
            Self::Identity => None,
            Self::Gyro(..) => Some(
                "gyrofuse-core forward field, level 0, FieldSettings::default() with this mode and \
                 landing row (gyro-banded: gyro_homo.npy's bands when present)"
                    .into(),
            ),
            Self::GyroTimed(_, _, Timing::Synced) => Some(
                "gyrofuse-core forward field, level 0, FieldSettings::default() with this mode and \
                 landing row, from the recording with the gyro time offset and readout that \
                 gyrofuse_io::sync::sync_recording (TrackerConfig and SyncConfig defaults, the \
                 bias and the translating model as --sync-bias and --sync-translation ask: \
                 `sequences[].model`) estimates from all pairs of the sample's sequence, once per \
                 sequence; where the sync refuses, the declared recording: such samples are \
                 counted in `fallbacks`, their reason in the sample's `fallback`, the sequence's \
                 in `sequences`"
                    .into(),
            ),
            Self::GyroTimed(_, _, Timing::True) => Some(
                "gyrofuse-core forward field, level 0, FieldSettings::default() with this mode and \
                 landing row, from the recording with meta.json's true gyro time offset and \
                 readout (a sequence's time_offset_ns and readout_ns; a pair sample's \
                 gyro.time_offset_ns and the declared readout)"
                    .into(),
            ),
            Self::Predictions { dir, details, .. } => {
                Some(details.clone().unwrap_or_else(|| format!("predictions from {}", dir.display())))
            }
        }
    }

    /// The method's prediction for the sample folder `dir` (named `sample`) of `width ×
    /// height`. Hard errors (a malformed or mis-sized file) are `Err`.
    pub fn predict(
        &self,
        dir: &Path,
        sample: &str,
        width: usize,
        height: usize,
    ) -> Result<Outcome, EvalError> {
        match self {
            Self::Identity => {
                Ok(Outcome::Predicted(Prediction::Flow(vec![0.0; 2 * width * height])))
            }
            Self::Gyro(mode, landing) => {
                let npy = dir.join("gyro_homo.npy");
                if uses_gyro_homo(*mode, *landing) && npy.exists() {
                    let field = gyro_homo_field(&npy, FieldDirection::Forward, width, height)?;
                    return Ok(Outcome::checked(Prediction::Flow(field), || {
                        format!("the banded field of {}", npy.display())
                    }));
                }
                let recording = dir.join("recording.txt");
                if !recording.exists() {
                    return Ok(Outcome::Missing(format!(
                        "{}: no recording.txt{}",
                        dir.display(),
                        if *mode == FieldMode::Banded { " or gyro_homo.npy" } else { "" }
                    )));
                }
                let settings =
                    FieldSettings { mode: *mode, landing: *landing, ..FieldSettings::default() };
                let field = gyro_field(&recording, settings, width, height)?;
                Ok(Outcome::checked(Prediction::Flow(field), || {
                    format!("the gyro field of {}", recording.display())
                }))
            }
            Self::GyroTimed(_, _, Timing::Synced) => Err(EvalError::Method(format!(
                "{}: one pair cannot tell the gyro time offset; -synced methods score sequences \
                 (gyrofuse synth --sequence N)",
                self.name()
            ))),
            Self::GyroTimed(mode, landing, Timing::True) => {
                let recording = dir.join("recording.txt");
                if !recording.exists() {
                    return Ok(Outcome::Missing(format!("{}: no recording.txt", dir.display())));
                }
                let offset = pair_true_offset(&dir.join("meta.json"))?;
                let declared = SampleRecording::load(&recording)?;
                let readout = declared.declared_readout_ns(declared.first())?;
                let timed = declared.with_timing(offset, readout)?;
                let settings =
                    FieldSettings { mode: *mode, landing: *landing, ..FieldSettings::default() };
                let field =
                    timed.fields(settings, &[FieldDirection::Forward], width, height)?.remove(0);
                Ok(Outcome::checked(Prediction::Flow(field), || {
                    format!("the gyro field of {} with the true offset", recording.display())
                }))
            }
            Self::Predictions { dir: pred, kind, .. } => {
                read_prediction(&pred.join(sample), kind == "homography", width, height)
            }
        }
    }
}

/// An external prediction in `dir` for a `width × height` frame: `flow.flo`, else
/// `homography.json` — or the other way round for a homography method (`prefer_homography`),
/// whose points are then mapped by H itself rather than by its sampled field. Neither file, or
/// a non-finite value in the file or in H's field, is a [`Outcome::Missing`].
pub fn read_prediction(
    dir: &Path,
    prefer_homography: bool,
    width: usize,
    height: usize,
) -> Result<Outcome, EvalError> {
    let flo = dir.join("flow.flo");
    let homography = dir.join("homography.json");
    let read_h = || -> Result<Outcome, EvalError> {
        let h = read_homography(&homography)?;
        if h.iter().any(|v| !v.is_finite()) {
            return Ok(Outcome::Missing(format!("non-finite values in {}", homography.display())));
        }
        let field = homography_field(&h, width, height);
        Ok(Outcome::checked(Prediction::Homography(h, field), || {
            format!("the field of {}", homography.display())
        }))
    };
    if prefer_homography && homography.exists() {
        return read_h();
    }
    if flo.exists() {
        let flow = read_flo_sized(&flo, width, height)?;
        return Ok(Outcome::checked(Prediction::Flow(flow), || flo.display().to_string()));
    }
    if homography.exists() {
        return read_h();
    }
    Ok(Outcome::Missing(format!("{}: no flow.flo or homography.json", dir.display())))
}

/// Reads `{"h": [9 numbers]}`. The non-finite values a JSON writer may emit are read as NaN
/// (the caller turns them into a failure): `NaN`, `Infinity` and `-Infinity` (Python's
/// `json.dump`) and `null` (JavaScript's `JSON.stringify`).
pub fn read_homography(path: &Path) -> Result<[f64; 9], EvalError> {
    let bytes = gyrofuse_io::read_file(path)?;
    let text = String::from_utf8(bytes).map_err(|_| malformed(path, "not UTF-8 JSON"))?;
    let json: serde_json::Value = serde_json::from_str(&non_finite_as_null(&text))
        .map_err(|e| malformed(path, format!("not JSON: {e}")))?;
    let h: [Option<f64>; 9] = json
        .get("h")
        .and_then(|h| serde_json::from_value(h.clone()).ok())
        .ok_or_else(|| malformed(path, "needs {\"h\": [9 numbers, row-major]}"))?;
    Ok(h.map(|v| v.unwrap_or(f64::NAN)))
}

/// `text` with the bare tokens `NaN`, `Infinity` and `-Infinity` outside strings replaced by
/// `null`, so that serde_json reads them.
fn non_finite_as_null(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let (mut in_string, mut escaped) = (false, false);
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            (in_string, escaped) = (escaped || c != '"', !escaped && c == '\\');
        } else if c == '"' {
            in_string = true;
        } else if let Some(token) =
            ["-Infinity", "Infinity", "NaN"].into_iter().find(|t| rest.starts_with(t))
        {
            out.push_str("null");
            rest = &rest[token.len()..];
            continue;
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

/// Whether the gyro method of `mode` and `landing` takes a sample's `gyro_homo.npy` when it
/// has one: banded with the same landing row (the authors' field of their homographies).
pub fn uses_gyro_homo(mode: FieldMode, landing: LandingRow) -> bool {
    mode == FieldMode::Banded && landing == LandingRow::SameRow
}

/// The authors' banded field of `gyro_homo.npy`'s homographies a → b at `width × height`;
/// backward (b → a): the banded field of each homography's inverse. Only `Forward` and
/// `Backward` are taken; a singular homography is an error naming the file.
pub fn gyro_homo_field(
    npy: &Path,
    direction: FieldDirection,
    width: usize,
    height: usize,
) -> Result<Vec<f32>, EvalError> {
    let hs = read_gyro_homo(npy)?;
    match direction {
        FieldDirection::Forward => Ok(banded_field(&hs, width, height)),
        FieldDirection::Backward => {
            let inverses = hs
                .iter()
                .enumerate()
                .map(|(i, h)| {
                    nalgebra::Matrix3::from_row_slice(h)
                        .try_inverse()
                        .filter(|m| m.iter().all(|v| v.is_finite()))
                        .map(|m| std::array::from_fn(|k| m[(k / 3, k % 3)]))
                        .ok_or_else(|| {
                            malformed(npy, format!("homography {i} is singular: it has no inverse"))
                        })
                })
                .collect::<Result<Vec<[f64; 9]>, EvalError>>()?;
            Ok(banded_field(&inverses, width, height))
        }
        other => Err(malformed(npy, format!("no {other:?} field of gyro_homo.npy"))),
    }
}

/// The core's forward gyro field (level 0, `settings`) of the recording's first frame into the
/// next; the recording's camera must be `width × height`.
pub fn gyro_field(
    recording: &Path,
    settings: FieldSettings,
    width: usize,
    height: usize,
) -> Result<Vec<f32>, EvalError> {
    let mut fields = SampleRecording::load(recording)?.fields(
        settings,
        &[FieldDirection::Forward],
        width,
        height,
    )?;
    Ok(fields.remove(0))
}

/// A pair sample's true gyro time offset, `gyro.time_offset_ns` of its `meta.json` (pairs
/// draw an offset that their recording does not declare).
pub fn pair_true_offset(meta: &Path) -> Result<i64, EvalError> {
    if !meta.exists() {
        return Err(malformed(meta, "missing: -true methods need the sample's true offset"));
    }
    let bytes = gyrofuse_io::read_file(meta)?;
    let json: serde_json::Value =
        serde_json::from_slice(&bytes).map_err(|e| malformed(meta, format!("not JSON: {e}")))?;
    json.pointer("/gyro/time_offset_ns").and_then(serde_json::Value::as_i64).ok_or_else(|| {
        malformed(meta, "no integer gyro.time_offset_ns: -true methods need the true offset")
    })
}

/// A sample's `recording.txt`, loaded for the gyro fields of its first frame pair.
pub struct SampleRecording {
    loaded: Loaded,
    profile: CameraProfile,
    first: u64,
}

impl SampleRecording {
    /// Reads the recording, its frames and the camera it carries.
    pub fn load(recording: &Path) -> Result<Self, EvalError> {
        let (loaded, profile) =
            gyrofuse_io::input::load(recording, None, None).map_err(EvalError::Recording)?;
        let first = loaded
            .frames
            .first()
            .and_then(|f| f.number)
            .ok_or_else(|| EvalError::NoFrames(recording.to_path_buf()))?;
        Ok(Self { loaded, profile, first })
    }

    /// The recording with `offset_ns` declared as the camera's gyro time offset and
    /// `readout_ns` as the profile's readout and every frame's rolling-shutter skew (what
    /// `gyrofuse_io::sync::apply` does with an estimate).
    pub fn with_timing(mut self, offset_ns: i64, readout_ns: i64) -> Result<Self, EvalError> {
        let spec = CameraSpec { gyro_time_offset_ns: offset_ns, readout_ns, ..self.profile.spec };
        self.profile =
            CameraProfile::from_spec(self.profile.name.clone(), spec).map_err(EvalError::Timing)?;
        for f in &mut self.loaded.frames {
            f.rolling_shutter_skew_ns = Some(readout_ns);
        }
        Ok(self)
    }

    /// The recording as read.
    pub fn loaded(&self) -> &Loaded {
        &self.loaded
    }

    /// The camera it carries.
    pub fn profile(&self) -> &CameraProfile {
        &self.profile
    }

    /// The camera's declared gyro time offset, ns.
    pub fn declared_offset_ns(&self) -> i64 {
        self.profile.camera.gyro_time_offset_ns()
    }

    /// Frame `number`'s declared readout (its rolling-shutter skew, else the profile's), ns.
    pub fn declared_readout_ns(&self, number: u64) -> Result<i64, EvalError> {
        Ok(self.replay()?.frame(number)?.rolling_shutter_skew_ns)
    }

    /// The core's forward gyro field (level 0, `settings`) of frame `a` into `a + 1`, `width ×
    /// height` (the camera's size).
    pub fn forward_field(
        &self,
        a: u64,
        settings: FieldSettings,
        width: usize,
        height: usize,
    ) -> Result<Vec<f32>, EvalError> {
        Ok(self.replay()?.forward_field(a, &settings, (width, height))?)
    }

    /// The camera's stream size (level 0).
    pub fn size(&self) -> Result<(usize, usize), EvalError> {
        gyrofuse_core::level_size(&self.profile.camera, 0).map_err(EvalError::Field)
    }

    /// The core's gyro fields (level 0, `settings`) of the first frame into the next, one per
    /// entry of `directions`, each `width × height` (the camera's size).
    pub fn fields(
        &self,
        settings: FieldSettings,
        directions: &[FieldDirection],
        width: usize,
        height: usize,
    ) -> Result<Vec<Vec<f32>>, EvalError> {
        Ok(self.replay()?.fields(self.first, &settings, 0, directions, (width, height))?)
    }

    /// The number of the recording's first frame (its pair is `first` → `first + 1`).
    pub fn first(&self) -> u64 {
        self.first
    }

    /// A fresh replay of the recording through a core history of the core's default limits.
    pub fn replay(&self) -> Result<Replay<'_>, EvalError> {
        Replay::new(
            &self.loaded.log.gyro,
            &self.loaded.frames,
            self.profile.clone(),
            HistoryConfig::default(),
        )
        .map_err(EvalError::History)
    }
}

#[cfg(test)]
mod tests {
    use super::{FieldMode, LandingRow, Method, Timing, non_finite_as_null};

    #[test]
    fn synced_and_true_names_follow_a_gyro_method_and_read_back() {
        let cases = [
            ("gyro-slerp-synced", FieldMode::Slerp, LandingRow::SameRow, Timing::Synced),
            ("gyro-per-row-solved-true", FieldMode::PerRow, LandingRow::Solved, Timing::True),
            ("gyro-banded-solved-synced", FieldMode::Banded, LandingRow::Solved, Timing::Synced),
        ];
        for (name, mode, landing, timing) in cases {
            let m = Method::built_in(name).unwrap();
            assert_eq!(m, Method::GyroTimed(mode, landing, timing));
            assert_eq!(m.name(), name);
            assert_eq!(m.kind(), "gyro");
        }
        for bad in ["identity-true", "gyro-synced", "gyro-slerp-true-synced", "gyro-slerp-solved-"]
        {
            let e = Method::built_in(bad).unwrap_err().to_string();
            assert!(e.contains(bad), "{e:?} does not name {bad:?}");
        }
    }

    #[test]
    fn non_finite_tokens_become_null_outside_strings_only() {
        let text = r#"{"h": [NaN, -Infinity, Infinity, -1.5e3], "s": "NaN \" Infinity\\", "t": "-Infinity"}"#;
        let expected =
            r#"{"h": [null, null, null, -1.5e3], "s": "NaN \" Infinity\\", "t": "-Infinity"}"#;
        assert_eq!(non_finite_as_null(text), expected);
    }
}
