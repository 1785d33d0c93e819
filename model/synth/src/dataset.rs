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

/// Writes one sample's folder `<out>/sample_<index>/`.
pub fn write_sample(out: &Path, sample: &Sample) -> Result<(), SynthError> {
    let dir = out.join(sample_name(sample.index));
    std::fs::create_dir_all(&dir).map_err(|e| FileError::new(&dir, e))?;
    let t = &sample.truth;
    let (w, h) = (t.width, t.height);
    for (name, data) in [("img1.png", &sample.frames[0]), ("img2.png", &sample.frames[1])] {
        let path = dir.join(name);
        write_png(&path, w, h, 3, data).map_err(SynthError::Image)?;
    }
    for (name, mask) in [("valid.png", &t.valid), ("camera_valid.png", &t.camera_valid)] {
        let path = dir.join(name);
        let bytes: Vec<u8> = mask.iter().map(|v| if *v { 255 } else { 0 }).collect();
        write_png(&path, w, h, 1, &bytes).map_err(SynthError::Image)?;
    }
    write_file(&dir.join("flow.flo"), |f| flo::write(f, w, h, &t.flow))?;
    write_file(&dir.join("camera_flow.flo"), |f| flo::write(f, w, h, &t.camera_flow))?;
    let json = |v: &serde_json::Value| serde_json::to_string_pretty(v).unwrap_or_default() + "\n";
    write_file(&dir.join("points.json"), |f| {
        std::io::Write::write_all(f, json(&serde_json::json!(t.points)).as_bytes())
    })?;
    write_file(&dir.join("meta.json"), |f| {
        std::io::Write::write_all(f, json(&sample.meta).as_bytes())
    })?;
    write_file(&dir.join("recording.txt"), |f| {
        std::io::Write::write_all(f, sample.recording.as_bytes())
    })?;
    Ok(())
}

/// `sample_<index>`, zero-padded to 5 digits so that names sort in order.
pub fn sample_name(index: usize) -> String {
    format!("sample_{index:05}")
}

/// Writes `<out>/index.json` for `entries` (one per sample, as the module doc says).
pub fn write_index(out: &Path, entries: &[serde_json::Value]) -> Result<(), SynthError> {
    let index = serde_json::json!({ "format": "gyrofuse-synth", "version": 1, "samples": entries });
    let text = serde_json::to_string_pretty(&index).unwrap_or_default() + "\n";
    write_file(&out.join("index.json"), |f| std::io::Write::write_all(f, text.as_bytes()))?;
    Ok(())
}
