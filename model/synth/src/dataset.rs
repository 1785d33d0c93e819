//! The dataset folder format (documented in `docs/synth.md`):
//!
//! ```text
//! <out>/index.json                 {"format": "gyrofuse-synth", "version": 1, "samples": [...]}
//! <out>/sample_<N>/img1.png        frame a, RGB8 sRGB
//! <out>/sample_<N>/img2.png        frame b
//! <out>/sample_<N>/recording.txt   gyrofuse recording: camera, frames 1 and 2, the gyro
//! <out>/sample_<N>/flow.flo        ground-truth forward flow a → b (0 where invalid)
//! <out>/sample_<N>/valid.png       8-bit mask, 255 where the flow is valid
//! <out>/sample_<N>/camera_flow.flo the camera-motion field (static scene), a → b
//! <out>/sample_<N>/camera_valid.png
//! <out>/sample_<N>/points.json     [[x_a, y_a, x_b, y_b], ...] static matched pairs, px
//! <out>/sample_<N>/meta.json       category, seed, every drawn parameter
//! ```
//!
//! Each index entry is `{"sample": "sample_<N>", "category": "Fog", "split": "test", "seed": …}`.

use std::path::Path;

use gyrofuse_io::image::write_png;
use gyrofuse_io::{FileError, flo, write_file};

use crate::error::SynthError;
use crate::sample::Sample;
use crate::truth::Truth;

/// Writes one sample's folder `<out>/sample_<index>/`.
pub fn write_sample(out: &Path, sample: &Sample) -> Result<(), SynthError> {
    let dir = out.join(sample_name(sample.index));
    create_dir(&dir)?;
    let t = &sample.truth;
    write_rgb(&dir.join("img1.png"), t.width, t.height, &sample.frames[0])?;
    write_rgb(&dir.join("img2.png"), t.width, t.height, &sample.frames[1])?;
    write_truth(&dir, t)?;
    write_json(&dir.join("meta.json"), &sample.meta)?;
    write_text(&dir.join("recording.txt"), &sample.recording)
}

/// Writes the ground truth of one pair into `dir`: `flow.flo`, `valid.png`, `camera_flow.flo`,
/// `camera_valid.png` and `points.json`, as the module doc describes them.
pub fn write_truth(dir: &Path, t: &Truth) -> Result<(), SynthError> {
    let (w, h) = (t.width, t.height);
    for (name, mask) in [("valid.png", &t.valid), ("camera_valid.png", &t.camera_valid)] {
        let path = dir.join(name);
        let bytes: Vec<u8> = mask.iter().map(|v| if *v { 255 } else { 0 }).collect();
        write_png(&path, w, h, 1, &bytes).map_err(SynthError::Image)?;
    }
    write_file(&dir.join("flow.flo"), |f| flo::write(f, w, h, &t.flow))?;
    write_file(&dir.join("camera_flow.flo"), |f| flo::write(f, w, h, &t.camera_flow))?;
    write_json(&dir.join("points.json"), &serde_json::json!(t.points))
}

/// `sample_<index>`, zero-padded to 5 digits so that names sort in order.
pub fn sample_name(index: usize) -> String {
    format!("sample_{index:05}")
}

/// Writes `<out>/index.json` for `entries` (one per sample, as the module doc says).
pub fn write_index(out: &Path, entries: &[serde_json::Value]) -> Result<(), SynthError> {
    let index = serde_json::json!({ "format": "gyrofuse-synth", "version": 1, "samples": entries });
    write_json(&out.join("index.json"), &index)
}

/// Creates `dir` and its parents.
pub(crate) fn create_dir(dir: &Path) -> Result<(), SynthError> {
    std::fs::create_dir_all(dir).map_err(|e| FileError::new(dir, e).into())
}

/// Writes an interleaved 8-bit sRGB frame as an RGB8 PNG.
pub(crate) fn write_rgb(path: &Path, w: usize, h: usize, rgb: &[u8]) -> Result<(), SynthError> {
    write_png(path, w, h, 3, rgb).map_err(SynthError::Image)
}

/// Writes `value` as pretty JSON with a final newline.
pub(crate) fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), SynthError> {
    write_text(path, &(serde_json::to_string_pretty(value).unwrap_or_default() + "\n"))
}

/// Writes `text` to `path`.
pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), SynthError> {
    Ok(write_file(path, |f| std::io::Write::write_all(f, text.as_bytes()))?)
}
