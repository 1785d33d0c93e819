//! The real recording for the JVM test (`tests/jvm.rs`): converted from the HAL log
//! (`../shared/data/xiaomi-cc9-20200109`, or `$GYROFUSE_DATA`) by the `gyrofuse` tool's code,
//! and parsed as `ReplayTest.java` parses it: gyro samples up to frame [`LAST_FRAME`] (rates
//! rounded to f32, as the Java API takes them), frames [`FIRST_FRAME`]`..=`[`LAST_FRAME`],
//! camera. The same steps as tests/common/replay.rs does for replay.c; kept apart so that the
//! C and the Java clients can change their outputs independently.
#![allow(dead_code)] // Reason: included by `#[path]`; not every test uses every helper.

use std::path::{Path, PathBuf};

use clap::Parser;
use gyrofuse_core::{
    CameraModel, DeviceToCamera, Frame, GyroSample, Intrinsics, LensFacing, ReadoutDirection, RowInstant,
};

/// The frames the replay pushes, and the pairs it writes (ReplayTest.java: keep in sync).
pub const FIRST_FRAME: u64 = 90;
pub const LAST_FRAME: u64 = 120;
pub const PAIR_FROM: u64 = 100;
pub const PAIR_TO: u64 = 110;

/// The recording's folder.
pub fn data_dir() -> PathBuf {
    std::env::var_os("GYROFUSE_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/xiaomi-cc9-20200109"),
        PathBuf::from,
    )
}

/// Converts the real HAL log into a gyrofuse recording at `out`.
pub fn convert(out: &Path) {
    let log = data_dir().join("gyro_dump.txt");
    assert!(log.exists(), "{} is missing (set GYROFUSE_DATA to the recording's folder)", log.display());
    let camera = Path::new(env!("CARGO_MANIFEST_DIR")).join("../model/cameras/xiaomi-mi-cc9-pro.toml");
    let cli = gyrofuse_model::cli::Cli::parse_from([
        "gyrofuse".as_ref(),
        "convert".as_ref(),
        "--log".as_ref(),
        log.as_os_str(),
        "--camera".as_ref(),
        camera.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    gyrofuse_model::cli::run(cli).unwrap();
}

/// What a replay feeds the engine.
pub struct Recording {
    pub camera: CameraModel,
    pub readout_ns: i64,
    pub gyro: Vec<GyroSample>,
    pub frames: Vec<Frame>,
}

impl Recording {
    /// Frame `n` of the recording.
    pub fn frame(&self, n: u64) -> Frame {
        *self.frames.iter().find(|f| f.number == n).unwrap_or_else(|| panic!("frame {n}"))
    }
}

/// Parses a gyrofuse recording's text.
pub fn parse(text: &str) -> Recording {
    let field = |line: &str, key: &str| {
        line.split_ascii_whitespace().find_map(|t| t.strip_prefix(key)).map(|v| v.parse::<i64>().unwrap())
    };
    let camera_value = |key: &str| {
        text.lines().find_map(|l| l.strip_prefix("camera ")?.strip_prefix(key)).unwrap_or_else(|| panic!("{key}"))
    };
    let nums = |s: &str| s.split_ascii_whitespace().map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>();
    let size = nums(camera_value("stream_size "));
    let k = nums(camera_value("stream_intrinsics "));
    let degrees = camera_value("sensor_orientation ").trim().parse().unwrap();
    assert_eq!(camera_value("lens_facing ").trim(), "back");
    assert_eq!(camera_value("readout_direction ").trim(), "top-to-bottom");
    assert_eq!(camera_value("row_instant ").trim(), "exposure-start");
    let readout_ns: i64 = camera_value("readout_time_ns ").trim().parse().unwrap();
    let offset: i64 = camera_value("gyro_time_offset_ns ").trim().parse().unwrap();
    let camera = CameraModel::from_stream_intrinsics(
        size[0] as u32,
        size[1] as u32,
        Intrinsics { fx: k[0], fy: k[1], cx: k[2], cy: k[3], skew: k[4] },
        DeviceToCamera::SensorOrientation { degrees, facing: LensFacing::Back },
        offset,
        ReadoutDirection::TopToBottom,
        RowInstant::ExposureStart,
    )
    .unwrap();
    let mut frames = Vec::new();
    for line in text.lines().filter(|l| l.starts_with("frame ")) {
        let number = field(line, "number=").unwrap() as u64;
        if (FIRST_FRAME..=LAST_FRAME).contains(&number) {
            frames.push(Frame {
                number,
                timestamp_ns: line.split_ascii_whitespace().nth(1).unwrap().parse().unwrap(),
                exposure_ns: field(line, "exposure_ns=").unwrap_or(0),
                rolling_shutter_skew_ns: field(line, "skew_ns=").unwrap_or(readout_ns),
            });
        }
    }
    let until = frames.iter().find(|f| f.number == LAST_FRAME).unwrap().timestamp_ns;
    let gyro = text
        .lines()
        .filter_map(|l| l.strip_prefix("gyro "))
        .map(|l| {
            let mut f = l.split_ascii_whitespace();
            let t: i64 = f.next().unwrap().parse().unwrap();
            let rate = [0; 3].map(|_| f64::from(f.next().unwrap().parse::<f64>().unwrap() as f32));
            GyroSample::new(t, rate)
        })
        .filter(|s| s.t_ns <= until)
        .collect();
    Recording { camera, readout_ns, gyro, frames }
}
