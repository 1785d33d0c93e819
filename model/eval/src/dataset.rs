//! Reading the dataset folder of `docs/eval.md` (written by `gyrofuse synth` or the GHOF
//! converter): `index.json`, and per sample the ground-truth flow and its mask, the
//! camera-motion field and its mask, the matched points and the optional `gyro_homo.npy`.
//! Frames are not read here: the dataset metrics need only the truth. Every error names the
//! file and what is wrong with it.

use std::path::{Path, PathBuf};

use gyrofuse_io::image::{Image, read_png};

use crate::error::EvalError;

/// The paper's categories in the order of its tables.
pub const CATEGORIES: [&str; 5] = ["RE", "Dark", "Fog", "Rain", "Snow"];

/// One entry of `index.json`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// Folder name, `sample_<N>`.
    pub sample: String,
    /// Category (RE, Dark, Fog, Rain, Snow).
    pub category: String,
    /// Split (train, val, test).
    pub split: String,
}

/// A dense field and its validity mask.
#[derive(Clone, Debug)]
pub struct MaskedFlow {
    /// Interleaved `u, v`, px.
    pub flow: Vec<f32>,
    /// Whether each pixel's flow counts.
    pub valid: Vec<bool>,
}

/// What a sample holds for scoring; a missing optional file is `None`.
#[derive(Clone, Debug)]
pub struct Truth {
    /// Frame width, px.
    pub width: usize,
    /// Frame height, px.
    pub height: usize,
    /// `flow.flo` + `valid.png`.
    pub flow: Option<MaskedFlow>,
    /// `camera_flow.flo` + `camera_valid.png`.
    pub camera: Option<MaskedFlow>,
    /// `points.json`.
    pub points: Option<Vec<[f64; 4]>>,
}

/// A malformed-file error naming the file.
pub fn malformed(path: &Path, what: impl std::fmt::Display) -> EvalError {
    EvalError::Malformed { path: path.to_path_buf(), what: what.to_string() }
}

fn read(path: &Path) -> Result<Vec<u8>, EvalError> {
    Ok(gyrofuse_io::read_file(path)?)
}

/// Reads `<data>/index.json`, keeping the entries of `split` (every split when it is `all`).
pub fn read_index(data: &Path, split: &str) -> Result<Vec<Entry>, EvalError> {
    let path = data.join("index.json");
    let bytes = read(&path)?;
    let json: serde_json::Value =
        serde_json::from_slice(&bytes).map_err(|e| malformed(&path, format!("not JSON: {e}")))?;
    let samples = json
        .get("samples")
        .and_then(|s| s.as_array())
        .ok_or_else(|| malformed(&path, "no \"samples\" array"))?;
    let mut entries = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let field = |k: &str| {
            s.get(k)
                .and_then(|v| v.as_str())
                .map(str::to_string)
                .ok_or_else(|| malformed(&path, format!("samples[{i}] has no string \"{k}\"")))
        };
        let entry = Entry {
            sample: field("sample")?,
            category: field("category")?,
            split: field("split")?,
        };
        if entry.sample.contains(['/', '\\']) || entry.sample.starts_with('.') {
            return Err(malformed(
                &path,
                format!("samples[{i}]: {:?} is not a folder name", entry.sample),
            ));
        }
        if split == "all" || entry.split == split {
            entries.push(entry);
        }
    }
    Ok(entries)
}

/// Reads a Middlebury `.flo` into (width, height, interleaved u, v).
pub fn read_flo(path: &Path) -> Result<(usize, usize, Vec<f32>), EvalError> {
    let bytes = read(path)?;
    gyrofuse_io::flo::read(&bytes).map_err(|e| malformed(path, format!("malformed .flo: {e}")))
}

/// Reads a `.flo` that must be `width × height`.
pub fn read_flo_sized(path: &Path, width: usize, height: usize) -> Result<Vec<f32>, EvalError> {
    let (w, h, data) = read_flo(path)?;
    if (w, h) != (width, height) {
        return Err(malformed(
            path,
            format!("the flow is {w}×{h} but the sample is {width}×{height}"),
        ));
    }
    Ok(data)
}

/// Reads a mask PNG of `width × height`: a pixel counts where its first channel is above 127.
pub fn read_mask(path: &Path, width: usize, height: usize) -> Result<Vec<bool>, EvalError> {
    let Image { width: w, height: h, channels, data } = read_png(path)?;
    if (w, h) != (width, height) {
        return Err(malformed(
            path,
            format!("the mask is {w}×{h} but the sample is {width}×{height}"),
        ));
    }
    Ok(data.chunks_exact(channels).map(|p| p[0] > 127).collect())
}

/// Reads `points.json`: `[[x_a, y_a, x_b, y_b], ...]`.
pub fn read_points(path: &Path) -> Result<Vec<[f64; 4]>, EvalError> {
    let bytes = read(path)?;
    let points: Vec<[f64; 4]> = serde_json::from_slice(&bytes)
        .map_err(|e| malformed(path, format!("not a list of [x_a, y_a, x_b, y_b]: {e}")))?;
    if points.iter().flatten().any(|v| !v.is_finite()) {
        return Err(malformed(path, "a point is not finite"));
    }
    Ok(points)
}

/// Reads `gyro_homo.npy`: float64 `(P, 9)` or `(P, 3, 3)`, row-major homographies a → b.
pub fn read_gyro_homo(path: &Path) -> Result<Vec<[f64; 9]>, EvalError> {
    let bytes = read(path)?;
    let npy = gyrofuse_io::npy::read_f64(&bytes).map_err(|e| malformed(path, e))?;
    let p = match npy.shape.as_slice() {
        [p, 9] | [p, 3, 3] if *p > 0 => *p,
        other => {
            return Err(malformed(path, format!("shape {other:?}, (P, 9) or (P, 3, 3) expected")));
        }
    };
    let hs: Vec<[f64; 9]> =
        npy.data.chunks_exact(9).map(|c| std::array::from_fn(|i| c[i])).collect();
    if hs.len() != p || hs.iter().flatten().any(|v| !v.is_finite()) {
        return Err(malformed(path, "homographies are not finite"));
    }
    Ok(hs)
}

/// The frame size of a sample: from `flow.flo`, else `camera_flow.flo`, else `img1.png`.
fn sample_size(dir: &Path) -> Result<(usize, usize), EvalError> {
    for name in ["flow.flo", "camera_flow.flo"] {
        let path = dir.join(name);
        if path.exists() {
            let (w, h, _) = read_flo(&path)?;
            return Ok((w, h));
        }
    }
    let path = dir.join("img1.png");
    let image = read_png(&path)?;
    Ok((image.width, image.height))
}

impl Truth {
    /// Reads the truth of the sample folder `dir`. A `.flo` without its mask is an error, and
    /// so is a non-finite value at a pixel its mask counts.
    pub fn load(dir: &Path) -> Result<Self, EvalError> {
        if !dir.is_dir() {
            return Err(malformed(dir, "the sample folder is missing"));
        }
        let (width, height) = sample_size(dir)?;
        let masked = |flo: &str, mask: &str| -> Result<Option<MaskedFlow>, EvalError> {
            let path = dir.join(flo);
            if !path.exists() {
                return Ok(None);
            }
            let flow = read_flo_sized(&path, width, height)?;
            let valid = read_mask(&dir.join(mask), width, height)?;
            if let Some(i) = flow
                .chunks_exact(2)
                .zip(&valid)
                .position(|(uv, v)| *v && !uv.iter().all(|c| c.is_finite()))
            {
                return Err(malformed(
                    &path,
                    format!(
                        "non-finite flow at pixel ({}, {}), which {mask} counts",
                        i % width,
                        i / width
                    ),
                ));
            }
            Ok(Some(MaskedFlow { flow, valid }))
        };
        let points_path = dir.join("points.json");
        Ok(Self {
            width,
            height,
            flow: masked("flow.flo", "valid.png")?,
            camera: masked("camera_flow.flo", "camera_valid.png")?,
            points: if points_path.exists() { Some(read_points(&points_path)?) } else { None },
        })
    }
}

/// `<data>/<sample>`.
pub fn sample_dir(data: &Path, entry: &Entry) -> PathBuf {
    data.join(&entry.sample)
}

/// Column order of a report: the paper's categories first, then any other in order of
/// appearance.
pub fn category_order<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    for n in names {
        if !seen.iter().any(|s| s == n) {
            seen.push(n.to_string());
        }
    }
    let rank = |s: &String| CATEGORIES.iter().position(|c| c == s).unwrap_or(CATEGORIES.len());
    // A stable sort keeps the appearance order among the unknown ones.
    seen.sort_by_key(rank);
    seen
}
