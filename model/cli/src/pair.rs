//! A frame pair of a recording loaded for the network or a warp, and the network run on it:
//! shared by `gyrofuse flow`, `align`, `bench-network` and the demo.
//!
//! Frames are found as `gyrofuse eval --real` finds them: the trailing digits of each
//! `.jpg`/`.jpeg`/`.png` name in the frames folder are its frame number (`img1.png` is frame 1,
//! so a `gyrofuse synth` sample folder is pair 1 of its `recording.txt`; `RE_frame-100.jpg`
//! frame 100).

use std::path::Path;
use std::time::{Duration, Instant};

use gyrofuse_core::HistoryConfig;
use gyrofuse_io::image::{frame_files, read_rgb8};
use gyrofuse_io::input::Loaded;
use gyrofuse_io::profile::CameraProfile;
use gyrofuse_io::replay::Replay;
use gyrofuse_runtime::{FlowModel, FlowOutput, Options, RgbView, RuntimeError};

use crate::args::InputArgs;
use crate::error::CliError;

/// A frame pair loaded with its recording, ready for the network or a warp.
pub struct PairInput {
    /// The log and its frames.
    pub loaded: Loaded,
    /// The camera.
    pub profile: CameraProfile,
    /// Frame N, RGB8.
    pub frame_a: Vec<u8>,
    /// Frame N+1, RGB8.
    pub frame_b: Vec<u8>,
    /// Frame width, px.
    pub width: usize,
    /// Frame height, px.
    pub height: usize,
}

impl PairInput {
    /// Loads the log, the camera and frames `pair` and `pair + 1` of `frames`.
    pub fn load(input: &InputArgs, frames: &Path, pair: u64) -> Result<Self, CliError> {
        let (loaded, profile) = input.load()?;
        let files = frame_files(frames)?;
        let read = |n: u64| {
            let path = files.get(&n).ok_or_else(|| {
                CliError::Usage(format!(
                    "{}: no frame numbered {n}, which pair {pair}→{} needs (frames are numbered by the digits ending their names)",
                    frames.display(),
                    pair + 1
                ))
            })?;
            Ok::<_, CliError>(read_rgb8(path)?)
        };
        let ((w, h, frame_a), (wb, hb, frame_b)) = (read(pair)?, read(pair + 1)?);
        if (w, h) != (wb, hb) {
            return Err(CliError::Usage(format!(
                "frames {pair} ({w}×{h}) and {} ({wb}×{hb}) differ in size",
                pair + 1
            )));
        }
        let (cw, ch) = gyrofuse_core::level_size(&profile.camera, 0)?;
        if (cw, ch) != (w, h) {
            return Err(CliError::Usage(format!(
                "the camera's stream is {cw}×{ch} but the frames are {w}×{h}: the gyro field is only defined at the stream size"
            )));
        }
        Ok(Self { loaded, profile, frame_a, frame_b, width: w, height: h })
    }

    /// A replay of the log (fed up to the pairs asked for).
    pub fn replay(&self) -> Result<Replay<'_>, CliError> {
        Ok(Replay::new(
            &self.loaded.log.gyro,
            &self.loaded.frames,
            self.profile.clone(),
            HistoryConfig::default(),
        )?)
    }
}

/// Loads `path` as a [`FlowModel`] with `threads`, the error naming the file.
pub fn load_model(path: &Path, threads: usize) -> Result<FlowModel, CliError> {
    FlowModel::from_path(path, &Options { threads }).map_err(|e| model_error(path, e))
}

/// A runtime error as a command error naming the model file.
pub fn model_error(path: &Path, error: RuntimeError) -> CliError {
    CliError::Model { path: path.to_path_buf(), error }
}

/// The network on pair `n` → `n + 1`: the core's gyro field of the pair with the model's field
/// settings, then the network; with the time the gyro field took.
pub fn run_model(
    model: &FlowModel,
    model_path: &Path,
    pair: &PairInput,
    n: u64,
) -> Result<(FlowOutput, Duration), CliError> {
    let t0 = Instant::now();
    let gyro =
        pair.replay()?.forward_field(n, &model.field_settings(), (pair.width, pair.height))?;
    let gyro_time = t0.elapsed();
    let a = RgbView::new(&pair.frame_a, pair.width, pair.height)
        .map_err(|e| model_error(model_path, e))?;
    let b = RgbView::new(&pair.frame_b, pair.width, pair.height)
        .map_err(|e| model_error(model_path, e))?;
    let out = model.run(a, b, &gyro).map_err(|e| model_error(model_path, e))?;
    Ok((out, gyro_time))
}
