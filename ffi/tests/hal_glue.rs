//! The C glue a vendor camera HAL links (`android-shim/hal/`), built with gcc (C11,
//! `-Wall -Wextra -Werror`, AddressSanitizer and UndefinedBehaviorSanitizer) against
//! `libgyrofuse.a`:
//!
//! - `hal/tests/replay_hal.c` replays the real recording (`../shared/data/xiaomi-cc9-20200109`,
//!   or `$GYROFUSE_DATA`) as `ASensorEvent` batches with other sensors mixed in and capture
//!   results, with the recorder on. Its recording, read back with gyrofuse_core's
//!   `RecordingParser`, must hold exactly the events and frames fed (same bits); the session's
//!   homographies must equal, bit for bit, gyrofuse_core's on the same samples and the
//!   `gyrofuse homographies` replay of the recorder's file.
//! - `hal/tests/recorder_stress.c` checks bad input, then overflows the recorder's rings from two
//!   producer threads while the disk stalls (also run under ThreadSanitizer); every line it wrote
//!   must parse and match the generator below, and written + dropped must be all that was fed.
//! - The headers compile as C99, C11 and C++11; the layout checks accept an NDK-style
//!   `<android/sensor.h>` and refuse one with a field out of place.
//!
//! Needs gcc and g++ with libasan, libubsan and libtsan.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use gyrofuse_core::log::recording::RecordingParser;
use gyrofuse_core::log::{CameraRecord, FrameRecord, GyroKind, LogError, Record, TextReader};
use gyrofuse_core::{
    CameraModel, DeviceToCamera, Engine, FieldSettings, Frame, GyroSample, HistoryConfig,
    Intrinsics, LensFacing, ReadoutDirection, RowInstant,
};
use gyrofuse_io::replay::Replay;

// Keep in sync with replay_hal.c.
const LAST_FRAME: u64 = 130;
const PAIR_FROM: u64 = 100;
const PAIR_TO: u64 = 110;
const FRAME_DURATION: i64 = 33_333_333;
const BIAS: [f32; 3] = [1e-3, -2e-3, 5e-4];
// Keep in sync with recorder_stress.c.
const STRESS_EVENTS: u64 = 200_000;
const STRESS_FRAMES: u64 = 5000;
const STRESS_FIRST_RING: u64 = 1024;
const T0: i64 = 1_000_000_000;
const DT: i64 = 1000;

fn ffi_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn hal_dir() -> PathBuf {
    ffi_dir().join("../android-shim/hal")
}

fn tmp() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("hal_glue");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn data_dir() -> PathBuf {
    std::env::var_os("GYROFUSE_DATA")
        .map_or_else(|| ffi_dir().join("../../shared/data/xiaomi-cc9-20200109"), PathBuf::from)
}

fn output(cmd: &mut Command) -> Output {
    cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"))
}

fn run(cmd: &mut Command) -> Output {
    let out = output(cmd);
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `libgyrofuse.a` (default features), built before the tests: from `GYROFUSE_LIB_DIR`.
fn staticlib() -> PathBuf {
    let dir = std::env::var_os("GYROFUSE_LIB_DIR").map(PathBuf::from).unwrap_or_else(|| {
        panic!("GYROFUSE_LIB_DIR is not set: scripts/test.sh --only c-abi builds libgyrofuse.a")
    });
    let lib = dir.join("libgyrofuse.a");
    assert!(lib.is_file(), "GYROFUSE_LIB_DIR: no libgyrofuse.a in {}", dir.display());
    lib
}

/// The real HAL dump converted to a recording as `gyrofuse convert` does (gyrofuse-io).
fn recording() -> &'static Path {
    static REC: OnceLock<PathBuf> = OnceLock::new();
    REC.get_or_init(|| {
        let out = tmp().join("recording.txt");
        let log = data_dir().join("gyro_dump.txt");
        assert!(
            log.exists(),
            "{} is missing (set GYROFUSE_DATA to the recording's folder)",
            log.display()
        );
        let camera = ffi_dir().join("../model/cameras/xiaomi-mi-cc9-pro.toml");
        let (loaded, profile) = gyrofuse_io::input::load(&log, None, Some(&camera)).unwrap();
        std::fs::write(
            &out,
            gyrofuse_io::input::recording_text(&loaded, &profile, "gyrofuse-ffi's tests"),
        )
        .unwrap();
        out
    })
}

/// A C program of `hal/tests/` with the glue and `libgyrofuse.a`, under `sanitizers`.
fn build_c(name: &str, sanitizers: &[&str]) -> PathBuf {
    let exe = tmp().join(format!("{name}-{}", sanitizers.join("-").replace(['=', ','], "_")));
    let hal = hal_dir();
    run(Command::new("gcc")
        .args([
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-g",
            "-O1",
            "-fno-omit-frame-pointer",
        ])
        .args(sanitizers)
        .arg("-I")
        .arg(ffi_dir().join("include"))
        .arg("-I")
        .arg(&hal)
        .arg(hal.join("gyrofuse_hal.c"))
        .arg(hal.join("gyrofuse_recorder.c"))
        .arg(hal.join(format!("tests/{name}.c")))
        .arg(staticlib())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe));
    exe
}

const ASAN_UBSAN: &[&str] = &["-fsanitize=address,undefined", "-fno-sanitize-recover=all"];

fn sanitized(cmd: &mut Command) -> &mut Command {
    cmd.env("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=1")
        .env("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
        .env("TSAN_OPTIONS", "halt_on_error=1")
}

/// Every record of a recording file, in file order; panics on any refused line.
fn read_recording(path: &Path) -> Vec<Record> {
    let bytes = std::fs::read(path).unwrap();
    let mut reader = TextReader::<RecordingParser, 4096>::new(RecordingParser::default());
    let mut records = Vec::new();
    let mut errors: Vec<LogError> = Vec::new();
    let mut sink = |r: Result<Record, LogError>| match r {
        Ok(r) => records.push(r),
        Err(e) => errors.push(e),
    };
    // Odd chunks, so that lines split across feeds too.
    for chunk in bytes.chunks(4093) {
        reader.feed(chunk, &mut sink);
    }
    reader.finish(&mut sink);
    assert!(
        errors.is_empty(),
        "{}: {} refused lines, first {:?}",
        path.display(),
        errors.len(),
        errors.first()
    );
    records
}

fn gyro_of(records: &[Record]) -> Vec<(GyroKind, GyroSample)> {
    records
        .iter()
        .filter_map(|r| if let Record::Gyro(s, k) = r { Some((*k, *s)) } else { None })
        .collect()
}

fn frames_of(records: &[Record]) -> Vec<FrameRecord> {
    records.iter().filter_map(|r| if let Record::Frame(f) = r { Some(*f) } else { None }).collect()
}

fn camera_of(records: &[Record]) -> Vec<CameraRecord> {
    records.iter().filter_map(|r| if let Record::Camera(c) = r { Some(*c) } else { None }).collect()
}

fn bits(rate: [f64; 3]) -> [u64; 3] {
    rate.map(f64::to_bits)
}

#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn hal_glue_replays_the_recording_and_records_it_bit_exactly() {
    // The core engine (256 KiB) is built on the stack, several copies deep in a debug build.
    let body = std::thread::Builder::new().stack_size(64 << 20).spawn(replay).unwrap();
    body.join().unwrap();
}

fn replay() {
    let exe = build_c("replay_hal", ASAN_UBSAN);
    let (recorded, results) = (tmp().join("hal-recorded.txt"), tmp().join("hal-results.txt"));
    run(sanitized(Command::new(&exe).arg(recording()).arg(&recorded).arg(&results)));

    // What replay_hal.c fed, derived from the input recording here.
    let input = read_recording(recording());
    let fed_frames: Vec<FrameRecord> = frames_of(&input)
        .into_iter()
        .filter(|f| (1..=LAST_FRAME).contains(&f.number.unwrap()))
        .collect();
    assert_eq!(fed_frames.len() as u64, LAST_FRAME);
    let until = fed_frames.last().unwrap().timestamp_ns;
    let fed_gyro: Vec<GyroSample> = gyro_of(&input)
        .into_iter()
        .filter(|(k, s)| *k == GyroKind::Calibrated && s.t_ns <= until)
        .map(|(_, s)| GyroSample::new(s.t_ns, s.rate.map(|v| f64::from(v as f32))))
        .collect();
    let mut want_gyro = Vec::new();
    for (i, s) in fed_gyro.iter().enumerate() {
        want_gyro.push((GyroKind::Calibrated, *s));
        if i % 7 == 3 {
            let raw = [0, 1, 2].map(|k| f64::from(s.rate[k] as f32 + BIAS[k]));
            want_gyro.push((GyroKind::Uncalibrated, GyroSample::new(s.t_ns, raw)));
        }
    }
    let want_frames: Vec<FrameRecord> = fed_frames
        .iter()
        .map(|f| {
            let n = f.number.unwrap();
            FrameRecord {
                frame_duration_ns: (n % 2 == 0).then_some(FRAME_DURATION),
                rolling_shutter_skew_ns: (n % 3 == 0).then_some(33_312_000),
                ..*f
            }
        })
        .collect();

    // The recorder's file carries exactly that, bit for bit, and the input's camera.
    let got = read_recording(&recorded);
    let got_gyro = gyro_of(&got);
    assert_eq!(got_gyro.len(), want_gyro.len(), "gyro events recorded");
    for (i, ((gk, gs), (wk, ws))) in got_gyro.iter().zip(&want_gyro).enumerate() {
        assert!(
            gk == wk && gs.t_ns == ws.t_ns && bits(gs.rate) == bits(ws.rate),
            "event {i}: {gk:?} {gs:?} != {wk:?} {ws:?}"
        );
    }
    assert_eq!(frames_of(&got), want_frames);
    let (got_camera, input_camera) = (camera_of(&got), camera_of(&input));
    assert_eq!(got_camera.len(), input_camera.len(), "{got_camera:?}");
    for c in &input_camera {
        assert!(got_camera.contains(c), "{c:?} not recorded");
    }

    // The session's engine against gyrofuse_core on the same samples.
    let text = std::fs::read_to_string(&results).unwrap();
    let mut lines = text.lines();
    let uncal = want_gyro.len() - fed_gyro.len();
    assert_eq!(
        lines.next().unwrap(),
        format!(
            "fed gyro {} uncal {uncal} other {} frames {LAST_FRAME}",
            fed_gyro.len(),
            fed_gyro.len().div_ceil(5) + fed_gyro.len().div_ceil(11)
        )
    );
    let camera = CameraModel::from_stream_intrinsics(
        800,
        600,
        Intrinsics { fx: 573.8534, fy: 575.0448, cx: 406.0101, cy: 309.0112, skew: -0.6974 },
        DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back },
        0,
        ReadoutDirection::TopToBottom,
        RowInstant::ExposureStart,
    )
    .unwrap();
    let mut engine: Engine =
        Engine::new(camera, FieldSettings::default(), HistoryConfig::default()).unwrap();
    for s in &fed_gyro {
        let _ = engine.push_gyro(*s);
    }
    assert_eq!(lines.next().unwrap(), format!("accepted {}", engine.stats().accepted));
    let frame = |n: u64| {
        let f = fed_frames.iter().find(|f| f.number == Some(n)).unwrap();
        Frame {
            number: n,
            timestamp_ns: f.timestamp_ns,
            exposure_ns: f.exposure_ns.unwrap(),
            rolling_shutter_skew_ns: 33_312_000,
        }
    };
    let mut c_bits = Vec::new();
    for n in PAIR_FROM..=PAIR_TO {
        let h = engine.patch_homographies(&frame(n), &frame(n + 1)).unwrap();
        let want: Vec<u64> = h.homographies().flatten().map(f64::to_bits).collect();
        let line = lines.next().unwrap();
        let got: Vec<u64> = line
            .strip_prefix(&format!("pair {n} "))
            .unwrap_or_else(|| panic!("{line}"))
            .split(' ')
            .map(|v| u64::from_str_radix(v, 16).unwrap())
            .collect();
        assert_eq!(got, want, "pair {n}");
        c_bits.extend(got);
    }
    assert!(lines.next().is_none());

    // A host replay of the recorder's file alone (its camera included), as `gyrofuse
    // homographies` replays a log, gives the same bits.
    let (loaded, profile) = gyrofuse_io::input::load(&recorded, None, None).unwrap();
    let mut replay =
        Replay::new(&loaded.log.gyro, &loaded.frames, profile, HistoryConfig::default()).unwrap();
    let replayed: Vec<u64> = (PAIR_FROM..=PAIR_TO)
        .flat_map(|a| {
            let set = replay.homographies(a, &FieldSettings::default()).unwrap();
            assert_eq!(set.homographies().count(), 14);
            set.homographies().flatten().map(f64::to_bits).collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(replayed, c_bits);
}

/// recorder_stress.c's generator: the bits of rate `k` of event `i`.
fn rate_bits(i: u32, k: u32) -> u32 {
    let mut x = i.wrapping_mul(3).wrapping_add(k).wrapping_add(1);
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// `key N` pairs of a results line.
fn numbers(line: &str) -> Vec<u64> {
    line.split(' ').skip(1).step_by(2).map(|v| v.parse().unwrap()).collect()
}

#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn recorder_under_pressure_drops_and_counts_but_never_corrupts() {
    let exe = build_c("recorder_stress", ASAN_UBSAN);
    let (recorded, results) = (tmp().join("stress-recorded.txt"), tmp().join("stress-results.txt"));
    run(sanitized(Command::new(&exe).arg(&recorded).arg(&results)));
    let text = std::fs::read_to_string(&results).unwrap();
    let mut lines = text.lines();
    let [fed, queued, dropped] = numbers(lines.next().unwrap())[..] else { panic!("{text}") };
    assert!(fed == STRESS_EVENTS && queued + dropped == fed && dropped > 0, "{text}");
    let [ffed, fqueued, fdropped] = numbers(lines.next().unwrap())[..] else { panic!("{text}") };
    assert!(ffed == STRESS_FRAMES && fqueued + fdropped == ffed, "{text}");

    let got = read_recording(&recorded);
    let gyro = gyro_of(&got);
    assert_eq!(gyro.len() as u64, queued);
    let mut last = None;
    for (n, (kind, s)) in gyro.iter().enumerate() {
        assert_eq!((s.t_ns - T0) % DT, 0, "{s:?}");
        let i = u64::try_from((s.t_ns - T0) / DT).unwrap();
        assert!(i < STRESS_EVENTS && last.is_none_or(|l| i > l), "event {i} after {last:?}");
        // The first ring's worth went in while the disk stalled: none of it may be missing.
        assert!(n as u64 >= STRESS_FIRST_RING || i == n as u64, "line {n} holds event {i}");
        last = Some(i);
        let want_kind = if i % 3 == 1 { GyroKind::Uncalibrated } else { GyroKind::Calibrated };
        assert_eq!(*kind, want_kind, "event {i}");
        for k in 0..3 {
            let want = f32::from_bits(rate_bits(i as u32, k as u32));
            let got = s.rate[k];
            let same = if want.is_nan() {
                got.is_nan() && got.is_sign_negative() == want.is_sign_negative()
            } else {
                got.to_bits() == f64::from(want).to_bits()
            };
            assert!(same, "event {i} rate {k}: {got:?} != {want:?}");
        }
    }
    let frames = frames_of(&got);
    assert_eq!(frames.len() as u64, fqueued);
    let mut last = None;
    for f in &frames {
        let i = f.number.unwrap();
        assert!(i < STRESS_FRAMES && last.is_none_or(|l| i > l), "frame {i} after {last:?}");
        last = Some(i);
        let want = FrameRecord {
            number: Some(i),
            timestamp_ns: T0 + i as i64 * 33_000_000,
            exposure_ns: Some((i % 7) as i64 * 1000),
            frame_duration_ns: (i % 5 == 0).then_some(FRAME_DURATION),
            rolling_shutter_skew_ns: (i % 2 == 1).then_some(33_312_000),
            intrinsics: None,
        };
        assert_eq!(*f, want);
    }

    // The same program under ThreadSanitizer: the rings' ordering must hold up.
    let tsan = build_c("recorder_stress", &["-fsanitize=thread"]);
    run(sanitized(
        Command::new(&tsan)
            .arg(tmp().join("stress-tsan.txt"))
            .arg(tmp().join("stress-tsan-results.txt")),
    ));
}

/// Issue 24: a full disk (RLIMIT_FSIZE), a pipe whose reader is gone, a descriptor that would
/// block, two producers at once, the frees' flushes (recorder_abuse.c checks each). The file the
/// full disk cut short must read back, every line, with the host's parser: a last line cut
/// mid-number used to read back as another value.
#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn recorder_survives_a_full_disk_a_closed_pipe_eagain_and_two_producers() {
    let exe = build_c("recorder_abuse", ASAN_UBSAN);
    let dir = tmp().join("abuse");
    std::fs::create_dir_all(&dir).unwrap();
    let out = run(sanitized(Command::new(&exe).arg(&dir)));
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(printed.contains("recorder_abuse ok"), "{printed}");
    eprint!("{printed}");
    let records = read_recording(&dir.join("full-disk.txt"));
    let gyro = gyro_of(&records);
    assert!(gyro.len() > 100, "{}", gyro.len());
    for (i, (_, s)) in gyro.iter().enumerate() {
        let want =
            i as u64 + if i < gyro.len() - 100 { 0 } else { 500 - (gyro.len() as u64 - 100) };
        assert_eq!(s.t_ns, T0 + want as i64 * 1000, "line {i}");
        assert_eq!(
            s.rate[1].to_bits(),
            f64::from(-1.0f32 / 3.0).to_bits(),
            "line {i}: every digit"
        );
    }
}

fn syntax_check(compiler: &str, std: &str, lang: &str, extra: &[&str], header: &Path) -> Output {
    output(
        Command::new(compiler)
            .args([
                &format!("-std={std}"),
                "-pedantic",
                "-Wall",
                "-Wextra",
                "-Werror",
                "-fsyntax-only",
            ])
            .args(extra)
            .arg("-I")
            .arg(ffi_dir().join("include"))
            .arg("-I")
            .arg(hal_dir())
            .args(["-x", lang])
            .arg(header),
    )
}

#[test]
fn headers_compile_as_c99_c11_and_cxx11_and_the_layout_checks_bite() {
    let hal = hal_dir();
    for h in ["asensor_event_compat.h", "gyrofuse_recorder.h", "gyrofuse_hal.h"] {
        for (compiler, std, lang) in
            [("gcc", "c99", "c"), ("gcc", "c11", "c"), ("g++", "c++11", "c++")]
        {
            let out = syntax_check(compiler, std, lang, &[], &hal.join(h));
            assert!(
                out.status.success(),
                "{h} as {std}:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
    // An NDK-style <android/sensor.h> is taken and checked ...
    // -isystem, as the NDK's sysroot is: its anonymous structs are not ours to warn about.
    let ndk = ["-DGYROFUSE_HAVE_ANDROID_SENSOR_H=1", "-isystem"];
    for std in ["c11", "c++11"] {
        let lang = if std == "c11" { "c" } else { "c++" };
        let compiler = if std == "c11" { "gcc" } else { "g++" };
        let fake = hal.join("tests/fake-ndk").display().to_string();
        let out = syntax_check(
            compiler,
            std,
            lang,
            &[ndk[0], ndk[1], &fake],
            &hal.join("gyrofuse_hal.h"),
        );
        assert!(
            out.status.success(),
            "NDK layout as {std}:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // ... and one with the timestamp out of place is refused, by the check that names it.
        let wrong = hal.join("tests/fake-ndk-wrong").display().to_string();
        let out = syntax_check(
            compiler,
            std,
            lang,
            &[ndk[0], ndk[1], &wrong],
            &hal.join("gyrofuse_hal.h"),
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && stderr.contains("asensor_event_timestamp"),
            "wrong layout as {std}:\n{stderr}"
        );
    }
}

#[test]
fn cmake_config_version_is_the_crate_version() {
    let text = std::fs::read_to_string(
        ffi_dir().join("../android-shim/cmake/gyrofuseConfigVersion.cmake"),
    )
    .unwrap();
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("set(PACKAGE_VERSION "))
        .expect("PACKAGE_VERSION");
    assert_eq!(line.trim(), format!("set(PACKAGE_VERSION \"{}\")", env!("CARGO_PKG_VERSION")));
}
