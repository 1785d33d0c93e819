//! The C client `tests/c/replay.c`, built with gcc (C99, `-Wall -Wextra -Werror`, AddressSanitizer
//! and UndefinedBehaviorSanitizer) against `libgyrofuse.a`, replays the real recording
//! (`../shared/data/xiaomi-cc9-20200109`, or `$GYROFUSE_DATA`) and checks bad input; its
//! homographies and field must equal, bit for bit, gyrofuse_core's computed here from the same
//! samples. Also: the header compiles as C99 and as C++.
//!
//! Needs gcc and g++ with libasan and libubsan.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::Parser;
use gyrofuse_core::{
    CameraModel, DeviceToCamera, Engine, FieldDirection, FieldSettings, Frame, GyroSample, HistoryConfig, Intrinsics,
    LensFacing, ReadoutDirection, RowInstant,
};

const FIRST_FRAME: u64 = 90;
const LAST_FRAME: u64 = 120;
const PAIR_FROM: u64 = 100;
const PAIR_TO: u64 = 110;

fn data_dir() -> PathBuf {
    std::env::var_os("GYROFUSE_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/xiaomi-cc9-20200109"),
        PathBuf::from,
    )
}

fn run(cmd: &mut Command) {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The recording's gyro samples up to `until_ns` (rates rounded to f32 as the C API takes
/// them), frames `FIRST_FRAME..=LAST_FRAME` and camera, parsed as replay.c parses them.
struct Recording {
    camera: CameraModel,
    readout_ns: i64,
    gyro: Vec<GyroSample>,
    frames: Vec<Frame>,
}

fn parse(text: &str) -> Recording {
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

#[test]
fn c_client_replays_the_recording_bit_identically() {
    // The core engine (256 KiB) is built on the stack, several copies deep in a debug build.
    let body = std::thread::Builder::new().stack_size(64 << 20).spawn(replay).unwrap();
    body.join().unwrap();
}

fn replay() {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("c_client");
    std::fs::create_dir_all(&tmp).unwrap();
    let recording = tmp.join("recording.txt");
    let data = data_dir();
    let log = data.join("gyro_dump.txt");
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
        recording.as_os_str(),
    ]);
    gyrofuse_model::cli::run(cli).unwrap();

    // `cargo test` links the tests against the rlib and leaves target/debug/libgyrofuse.a as
    // the last `cargo build` made it, so the static library is built here from the current
    // sources, in a target folder of its own (the outer cargo holds the main one's lock).
    let ffi = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = tmp.join("target");
    run(Command::new(env!("CARGO"))
        .args(["build", "--quiet", "-p", "gyrofuse-ffi", "--lib", "--target-dir"])
        .arg(&target)
        .current_dir(ffi));
    let lib = target.join("debug/libgyrofuse.a");
    let include = ffi.join("include");
    let header = include.join("gyrofuse.h");
    run(Command::new("gcc")
        .args(["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", "-x", "c"])
        .arg(&header));
    run(Command::new("g++")
        .args(["-std=c++11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", "-x", "c++"])
        .arg(&header));
    let replay = tmp.join("replay");
    run(Command::new("gcc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-fsanitize=address,undefined"])
        .args(["-fno-omit-frame-pointer", "-fno-sanitize-recover=all", "-I"])
        .arg(&include)
        .arg(ffi.join("tests/c/replay.c"))
        .arg(&lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&replay));
    let out = tmp.join("replay-out.txt");
    run(Command::new(&replay)
        .arg(&recording)
        .arg(&out)
        .arg(env!("CARGO_PKG_VERSION"))
        .env("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=1")
        .env("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1"));

    let rec = parse(&std::fs::read_to_string(&recording).unwrap());
    assert_eq!(rec.readout_ns, 33_312_000);
    let mut engine: Engine = Engine::new(rec.camera, FieldSettings::default(), HistoryConfig::default()).unwrap();
    for s in &rec.gyro {
        let _ = engine.push_gyro(*s);
    }
    let frame = |n: u64| *rec.frames.iter().find(|f| f.number == n).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), format!("accepted {}", engine.stats().accepted));
    for n in PAIR_FROM..=PAIR_TO {
        let h = engine.patch_homographies(&frame(n), &frame(n + 1)).unwrap();
        let want: String = std::iter::once(format!("pair {n}"))
            .chain(h.homographies().flatten().map(|v| format!("{:016x}", v.to_bits())))
            .collect::<Vec<_>>()
            .join(" ");
        assert_eq!(lines.next().unwrap(), want, "pair {n}");
    }
    let (w, h) = (rec.camera.width() as usize >> 2, rec.camera.height() as usize >> 2);
    assert_eq!(lines.next().unwrap(), format!("field {w} {h}"));
    let mut field = vec![0.0f32; 2 * w * h];
    engine
        .write_field(&frame(PAIR_FROM), &frame(PAIR_FROM + 1), 2, FieldDirection::Forward, &mut field, w, h, 2 * w)
        .unwrap();
    let got: Vec<u32> = lines.map(|l| u32::from_str_radix(l, 16).unwrap()).collect();
    assert_eq!(got.len(), field.len());
    let differ = field.iter().zip(&got).filter(|(a, b)| a.to_bits() != **b).count();
    assert_eq!(differ, 0, "{differ} field values differ");
}
