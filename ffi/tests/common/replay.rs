//! What `tests/c/replay.c` is given and what its output must be, shared by the host run
//! (`tests/c_client.rs`) and the aarch64 run under qemu-user (`tests/c_aarch64.rs`).
//!
//! The input: the real recording (`../shared/data/xiaomi-cc9-20200109`, or `$GYROFUSE_DATA`)
//! converted into a gyrofuse recording as `gyrofuse convert` does (gyrofuse-io), and a source plane
//! for
//! the warps. The reference: gyrofuse_core's engine on the host, fed the same samples (rates
//! rounded to f32 as the C API takes them) and frames, parsed here as replay.c parses them.
//! Tolerance: none, every homography, field and warp value must have the same bits.
#![allow(dead_code)] // Reason: each test binary uses a different part of these helpers.

use std::path::{Path, PathBuf};

use gyrofuse_core::{
    Border, CameraModel, DeviceToCamera, Engine, FieldDirection, FieldSettings, Frame, GyroSample,
    HistoryConfig, Intrinsics, LensFacing, Plane, PlaneMut, ReadoutDirection, RowInstant,
};

/// The frames replay.c pushes, and the pairs it writes.
pub const FIRST_FRAME: u64 = 90;
pub const LAST_FRAME: u64 = 120;
pub const PAIR_FROM: u64 = 100;
pub const PAIR_TO: u64 = 110;
/// replay.c's constant border for the 8-bit warp (`WARP_BORDER_U8`).
pub const WARP_BORDER_U8: u8 = 17;

/// The recording's folder.
pub fn data_dir() -> PathBuf {
    std::env::var_os("GYROFUSE_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/xiaomi-cc9-20200109"),
        PathBuf::from,
    )
}

/// Converts the real HAL log into a gyrofuse recording at `out` as `gyrofuse convert` does.
pub fn convert_recording(out: &Path) {
    let log = data_dir().join("gyro_dump.txt");
    assert!(
        log.exists(),
        "{} is missing (set GYROFUSE_DATA to the recording's folder)",
        log.display()
    );
    let camera =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../model/cameras/xiaomi-mi-cc9-pro.toml");
    let (loaded, profile) = gyrofuse_io::input::load(&log, None, Some(&camera)).unwrap();
    std::fs::write(
        out,
        gyrofuse_io::input::recording_text(&loaded, &profile, "gyrofuse-ffi's tests"),
    )
    .unwrap();
}

/// The 8-bit source plane of the warps: `channels` interleaved samples per pixel, rows packed.
pub struct SourcePlane {
    pub level: u32,
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub data: Vec<u8>,
}

impl SourcePlane {
    /// A synthetic RGB texture at level 1 (400×300): diagonal ramps of a different slope per
    /// channel under a 25 px checkerboard, so that every bilinear tap and the border matter.
    /// Synthetic because the recording's frames are JPEG and this crate has no JPEG decoder.
    pub fn synthetic() -> Self {
        let (width, height, channels) = (400, 300, 3);
        let mut data = Vec::with_capacity(width * height * channels);
        for y in 0..height {
            for x in 0..width {
                let check = if (x / 25 + y / 25) % 2 == 1 { 0x55 } else { 0 };
                for c in 0..channels {
                    data.push(((x * (c + 2) + y * (5 - c)) % 256) as u8 ^ check);
                }
            }
        }
        Self { level: 1, width, height, channels, data }
    }

    /// Writes the plane as replay.c reads it: `gyrofuse-plane LEVEL W H C\n`, then the bytes.
    pub fn write(&self, path: &Path) {
        let mut bytes = format!(
            "gyrofuse-plane {} {} {} {}\n",
            self.level, self.width, self.height, self.channels
        )
        .into_bytes();
        bytes.extend_from_slice(&self.data);
        std::fs::write(path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }

    /// replay.c's float plane: channel 0 as `v / 255 - 0.5`.
    fn float_plane(&self) -> Vec<f32> {
        self.data.chunks_exact(self.channels).map(|p| f32::from(p[0]) / 255.0 - 0.5).collect()
    }
}

/// The recording's gyro samples up to `LAST_FRAME`'s timestamp, frames
/// `FIRST_FRAME..=LAST_FRAME` and camera: what a replay feeds the engine (replay.c and
/// ReplayTest.java parse it the same way).
pub struct Recording {
    /// The camera of the recording's camera records.
    pub camera: CameraModel,
    /// `readout_time_ns`.
    pub readout_ns: i64,
    /// Gyro samples, rates rounded to f32 as the C and Java APIs take them.
    pub gyro: Vec<GyroSample>,
    /// Frames `FIRST_FRAME..=LAST_FRAME`.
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
        line.split_ascii_whitespace()
            .find_map(|t| t.strip_prefix(key))
            .map(|v| v.parse::<i64>().unwrap())
    };
    let camera_value = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix("camera ")?.strip_prefix(key))
            .unwrap_or_else(|| panic!("{key}"))
    };
    let nums =
        |s: &str| s.split_ascii_whitespace().map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>();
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

/// Checks replay.c's output `out` (see replay.c for its lines) against gyrofuse_core fed from
/// `recording`, bit for bit; `plane` is the source plane replay.c was given. `who` names the
/// run in failure messages. Needs a large stack (the core engine is 256 KiB, several copies
/// deep in a debug build): call it on a thread with 64 MiB.
pub fn check_output(recording: &Path, plane: &SourcePlane, out: &str, who: &str) {
    let rec = parse(&std::fs::read_to_string(recording).unwrap());
    assert_eq!(rec.readout_ns, 33_312_000);
    let mut engine: Engine =
        Engine::new(rec.camera, FieldSettings::default(), HistoryConfig::default()).unwrap();
    for s in &rec.gyro {
        let _ = engine.push_gyro(*s);
    }
    let frame = |n: u64| *rec.frames.iter().find(|f| f.number == n).unwrap();
    let (a, b) = (frame(PAIR_FROM), frame(PAIR_FROM + 1));
    let mut lines = out.lines();
    let mut next =
        |what: &str| lines.next().unwrap_or_else(|| panic!("{who}: output ends before {what}"));

    assert_eq!(next("accepted"), format!("accepted {}", engine.stats().accepted), "{who}");
    for n in PAIR_FROM..=PAIR_TO {
        let h = engine.patch_homographies(&frame(n), &frame(n + 1)).unwrap();
        let want: String = std::iter::once(format!("pair {n}"))
            .chain(h.homographies().flatten().map(|v| format!("{:016x}", v.to_bits())))
            .collect::<Vec<_>>()
            .join(" ");
        assert_eq!(next("a pair"), want, "{who}: homographies of pair {n}");
    }

    let (w, h) = (rec.camera.width() as usize >> 2, rec.camera.height() as usize >> 2);
    assert_eq!(next("the field"), format!("field {w} {h}"), "{who}");
    let mut field = vec![0.0f32; 2 * w * h];
    engine.write_field(&a, &b, 2, FieldDirection::Forward, &mut field, w, h, 2 * w).unwrap();
    let got: Vec<u32> =
        (0..field.len()).map(|_| u32::from_str_radix(next("a field value"), 16).unwrap()).collect();
    same_bits(who, "level-2 field", &field.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), &got);

    let (pw, ph, pc) = (plane.width, plane.height, plane.channels);
    let src = Plane { data: &plane.data, width: pw, height: ph, stride: pw * pc, channels: pc };
    let mut warped = vec![0u8; pw * ph * pc];
    let mut dst =
        PlaneMut { data: &mut warped, width: pw, height: ph, stride: pw * pc, channels: pc };
    engine.warp(&a, &b, plane.level, &src, &mut dst, Border::Constant(WARP_BORDER_U8)).unwrap();
    assert_eq!(next("the u8 warp"), format!("warp_u8 {pw} {ph} {pc}"), "{who}");
    let got: Vec<u32> = (0..ph)
        .flat_map(|_| {
            let row = next("a u8 warp row");
            assert_eq!(row.len(), 2 * pw * pc, "{who}: a u8 warp row");
            (0..pw * pc)
                .map(|i| u32::from_str_radix(&row[2 * i..2 * i + 2], 16).unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    same_bits(who, "u8 warp", &warped.iter().map(|v| u32::from(*v)).collect::<Vec<_>>(), &got);

    let fsrc = plane.float_plane();
    let src = Plane { data: &fsrc, width: pw, height: ph, stride: pw, channels: 1 };
    let mut fwarped = vec![0.0f32; pw * ph];
    let mut dst = PlaneMut { data: &mut fwarped, width: pw, height: ph, stride: pw, channels: 1 };
    engine.warp(&a, &b, plane.level, &src, &mut dst, Border::Replicate).unwrap();
    assert_eq!(next("the f32 warp"), format!("warp_f32 {pw} {ph} 1"), "{who}");
    let got: Vec<u32> = (0..ph)
        .flat_map(|_| {
            next("an f32 warp row")
                .split(' ')
                .map(|v| u32::from_str_radix(v, 16).unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    same_bits(who, "f32 warp", &fwarped.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), &got);
    assert_eq!(lines.next(), None, "{who}: output goes on after the f32 warp");
}

/// Every value the same bits; on failure, how many differ and the first few.
fn same_bits(who: &str, what: &str, want: &[u32], got: &[u32]) {
    assert_eq!(got.len(), want.len(), "{who}: {what}: value count");
    let differ: Vec<_> = want.iter().zip(got).enumerate().filter(|(_, (a, b))| a != b).collect();
    assert!(
        differ.is_empty(),
        "{who}: {what}: {} of {} values differ from gyrofuse_core's; first (index, (core, C)): {:x?}",
        differ.len(),
        want.len(),
        &differ[..differ.len().min(5)]
    );
}
