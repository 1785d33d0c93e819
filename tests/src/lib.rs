//! Shared helpers of the whole-system tests: where the real recording lives and how to load it.
//!
//! The recording is read from `../shared/data/xiaomi-cc9-20200109` beside the workspace, or
//! from the folder in `GYROFUSE_DATA`; it is never copied into this repository.

#![forbid(unsafe_code)]

use std::path::PathBuf;

use gyrofuse_core::GyroSample;
use gyrofuse_core::log::{Format, FrameRecord};
use gyrofuse_io::logs::{self, LoadedLog};
use gyrofuse_io::profile::CameraProfile;

/// A log with its frames, one per number, in order.
pub struct Log {
    /// Gyro samples in file order, repeats included.
    pub gyro: Vec<GyroSample>,
    /// Frames by number.
    pub frames: Vec<FrameRecord>,
    /// Everything the loader read.
    pub log: LoadedLog,
}

/// Loads a file of the recording's folder in `format` (detected when `None`).
pub fn load(name: &str, format: Option<Format>) -> Log {
    let path = data_dir().join(name);
    let log = logs::load(&path, format)
        .unwrap_or_else(|e| panic!("{e} (set GYROFUSE_DATA to the recording's folder)"));
    let frames = log.frames().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Log { gyro: log.gyro.clone(), frames, log }
}

/// The recording's folder.
pub fn data_dir() -> PathBuf {
    match std::env::var_os("GYROFUSE_DATA") {
        Some(dir) => PathBuf::from(dir),
        None => {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/xiaomi-cc9-20200109")
        }
    }
}

/// The HAL dump, parsed.
pub fn hal_dump() -> Log {
    load("gyro_dump.txt", Some(Format::HalDump))
}

/// The shipped Mi CC9 Pro profile.
pub fn cc9_profile() -> CameraProfile {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../model/cameras/xiaomi-mi-cc9-pro.toml");
    CameraProfile::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The authors' homographies `gyro_homo_h33_source.npy`: (101, 10, 9) for pairs 100..=200.
pub fn authors_homographies() -> gyrofuse_io::npy::NpyF64 {
    let path = data_dir().join("gyro_homo_h33_source.npy");
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    gyrofuse_io::npy::read_f64(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Frame `n` of the recording as RGB8 (800×600).
pub fn frame_rgb(n: u64) -> (usize, usize, Vec<u8>) {
    let path = data_dir().join(format!("frames/RE_frame-{n}.jpg"));
    let image = gyrofuse_io::image::read_image(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(image.channels, 3, "{}: an RGB JPEG", path.display());
    (image.width, image.height, image.data)
}

/// Max end-point distance (px) between the fields of two homographies over the integer pixel
/// grid of a `w × h` image, every `step` px.
pub fn field_distance(a: &[f64; 9], b: &[f64; 9], w: usize, h: usize, step: usize) -> f64 {
    let map = |m: &[f64; 9], x: f64, y: f64| {
        let z = m[6] * x + m[7] * y + m[8];
        ((m[0] * x + m[1] * y + m[2]) / z, (m[3] * x + m[4] * y + m[5]) / z)
    };
    let mut worst = 0.0f64;
    for y in (0..h).step_by(step) {
        for x in (0..w).step_by(step) {
            let (p, q) = (map(a, x as f64, y as f64), map(b, x as f64, y as f64));
            worst = worst.max((p.0 - q.0).hypot(p.1 - q.1));
        }
    }
    worst
}
