//! The logic of gyrofuse-core's fuzz targets, one `pub fn fuzz_*(data: &[u8])` per target.
//!
//! `fuzz_targets/<target>.rs` only hands libFuzzer's input to its function here, so the unit
//! tests at the bottom can run every entry on every seed of `corpus/<target>/` on stable.
//! Every function panics (that is, reports a finding) only when an invariant of the core
//! crate is broken: a reader that panics, counts wrong, or reads differently when the same bytes
//! come in other chunks; a timestamp that disagrees with the reference; a history that loses
//! its order.

use gyrofuse_core::log::gcsv::GcsvParser;
use gyrofuse_core::log::hal_dump::HalDumpParser;
use gyrofuse_core::log::opencamera::{GyroCsvParser, TimestampsCsvParser};
use gyrofuse_core::log::split_text::{FramestampTxtParser, GyroTxtParser};
use gyrofuse_core::log::timestamp::{self, TimeUnit};
use gyrofuse_core::log::{
    CameraRecord, LineParser, LogError, LogErrorKind, Position, ReadStats, Reader, Record,
    TextReader,
};

pub mod timestamp_ref;

/// Line buffer of the readers under test: small, so that long lines are common.
pub const LINE: usize = 256;

/// What a reader gave, comparable across runs: a record by [`key`], an error as it is.
pub type Item = Result<String, LogError>;

fn item(r: Result<Record, LogError>) -> Item {
    r.map(|rec| key(&rec))
}

/// Every f64 of a record, as bits (`Debug` prints every NaN alike).
pub fn float_bits(r: &Record) -> Vec<u64> {
    let f: Vec<f64> = match r {
        Record::Gyro(s, _) => s.rate.to_vec(),
        Record::Frame(f) => f.intrinsics.map(|k| k.to_vec()).unwrap_or_default(),
        Record::Camera(c) => match c {
            CameraRecord::IntrinsicCalibration(k)
            | CameraRecord::StreamIntrinsics(k)
            | CameraRecord::Distortion(k) => k.to_vec(),
            CameraRecord::PreCorrectionActiveArray(r)
            | CameraRecord::ActiveArray(r)
            | CameraRecord::CropRegion(r) => {
                vec![r.left, r.top, r.width, r.height]
            }
            CameraRecord::PoseRotation(q) => q.to_vec(),
            CameraRecord::AxisMap(m) => m.concat(),
            _ => Vec::new(),
        },
    };
    f.into_iter().map(f64::to_bits).collect()
}

/// A record as `Debug` text plus its floats' bits in hex: equal keys are bit-identical records.
pub fn key(r: &Record) -> String {
    let bits: Vec<String> = float_bits(r).iter().map(|b| format!("{b:#018x}")).collect();
    format!("{r:?} bits [{}]", bits.join(", "))
}

/// A small deterministic generator seeded from the input, for chunk boundaries: the input's
/// own bytes decide where it is cut, so every mutation also moves the cuts.
struct SplitMix(u64);

impl SplitMix {
    fn from_bytes(data: &[u8]) -> Self {
        // FNV-1a.
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for &b in data {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        Self(h)
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// `data` cut into chunks of 0 to a little more than [`LINE`] bytes (empty chunks included).
pub fn chunks(data: &[u8]) -> Vec<&[u8]> {
    let mut rng = SplitMix::from_bytes(data);
    let mut out = Vec::new();
    let mut rest = data;
    while !rest.is_empty() {
        let r = rng.next();
        let len = match r % 8 {
            0 => 0,
            1..=4 => (r >> 8) as usize % 8,
            5 | 6 => (r >> 8) as usize % 64,
            _ => (r >> 8) as usize % (2 * LINE + 2),
        };
        let (head, tail) = rest.split_at(len.min(rest.len()));
        out.push(head);
        rest = tail;
    }
    out
}

/// Reads `parts` in order with `reader`: every record or error, and the stats.
pub fn read_parts(mut reader: impl Reader, parts: &[&[u8]]) -> (Vec<Item>, ReadStats) {
    let mut out = Vec::new();
    let mut sink = |r| out.push(item(r));
    for part in parts {
        reader.feed(part, &mut sink);
    }
    reader.finish(&mut sink);
    (out, *reader.stats())
}

/// Reads `parts` in order with a fresh text reader.
pub fn read_text<P: LineParser>(parser: P, parts: &[&[u8]]) -> (Vec<Item>, ReadStats) {
    read_parts(TextReader::<P, LINE>::new(parser), parts)
}

/// What the reader must give, from its documented rules, line by line: a line is the bytes up
/// to a `\n`, the last one only if non-empty; one longer than [`LINE`] bytes is `LineTooLong`;
/// a trailing `\r` goes; NUL or non-UTF-8 is `NotText`; a blank line gives nothing.
fn reference_text<P: LineParser>(mut parser: P, data: &[u8]) -> (Vec<Item>, ReadStats) {
    let mut out = Vec::new();
    let mut stats = ReadStats::default();
    let mut lines: Vec<&[u8]> = data.split(|&b| b == b'\n').collect();
    if lines.last().is_some_and(|l| l.is_empty()) {
        lines.pop();
    }
    for (i, line) in lines.into_iter().enumerate() {
        stats.units += 1;
        let position = Position::Line(i as u64 + 1);
        let result = if line.len() > LINE {
            parser.rejected_line();
            Err(LogErrorKind::LineTooLong { limit: LINE })
        } else {
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            // A byte-order mark opening the file is not part of the first line.
            let line = if i == 0 {
                line.strip_prefix("\u{feff}".as_bytes()).unwrap_or(line)
            } else {
                line
            };
            match std::str::from_utf8(line) {
                Ok(t) if !line.contains(&0) && t.trim().is_empty() => Ok(None),
                Ok(t) if !line.contains(&0) => parser.parse_line(t),
                _ => {
                    // Refused before parsing: the parser is told, so line numbering holds.
                    parser.rejected_line();
                    Err(LogErrorKind::NotText)
                }
            }
        };
        match result {
            Ok(None) => {}
            Ok(Some(rec)) => {
                stats.records += 1;
                out.push(Ok(key(&rec)));
            }
            Err(kind) => {
                stats.rejected += 1;
                out.push(Err(LogError { position, kind }));
            }
        }
    }
    (out, stats)
}

/// The checks every reader gets: `(items, stats)` of the same bytes read whole and in chunks
/// are the same; stats count what was given; error positions increase.
pub fn check_consistent(whole: &(Vec<Item>, ReadStats), split: &(Vec<Item>, ReadStats), how: &str) {
    assert_eq!(whole.0, split.0, "{how}: records differ from the one-chunk read");
    assert_eq!(whole.1, split.1, "{how}: stats differ from the one-chunk read");
    let (items, stats) = whole;
    let records = items.iter().filter(|i| i.is_ok()).count() as u64;
    assert_eq!(stats.records, records, "records counted");
    assert_eq!(stats.rejected, items.len() as u64 - records, "rejections counted");
    assert!(
        stats.records + stats.rejected + stats.skipped <= stats.units,
        "more outcomes than units: {stats:?}"
    );
    let mut last = None;
    for e in items.iter().filter_map(|i| i.as_ref().err()) {
        let at = match e.position {
            Position::Line(n) => n,
            Position::Byte(b) => b,
        };
        assert!(last.is_none_or(|l| at > l), "error positions must increase: {e:?} after {last:?}");
        last = Some(at);
    }
}

/// A text format's checks: one chunk, pseudo-random chunks and one byte at a time all give the
/// same records, errors and stats, and these are what the line rules give.
pub fn check_text_reader<P: LineParser>(make: impl Fn() -> P, data: &[u8]) {
    let whole = read_text(make(), &[data]);
    let split = read_text(make(), &chunks(data));
    check_consistent(&whole, &split, "chunked");
    if data.len() <= 4096 {
        let bytes: Vec<&[u8]> = data.chunks(1).collect();
        check_consistent(&whole, &read_text(make(), &bytes), "byte by byte");
    }
    let reference = reference_text(make(), data);
    assert_eq!(whole, reference, "the reader differs from the line rules");
}

/// `hal_dump`: the camera-HAL dump reader.
pub fn fuzz_hal_dump(data: &[u8]) {
    check_text_reader(|| HalDumpParser, data);
}

/// `gyro_txt`: the split `gyro.txt` reader.
pub fn fuzz_gyro_txt(data: &[u8]) {
    check_text_reader(|| GyroTxtParser, data);
}

/// `framestamp_txt`: the split `framestamp.txt` reader (frame numbers count across lines).
pub fn fuzz_framestamp_txt(data: &[u8]) {
    check_text_reader(FramestampTxtParser::default, data);
}

/// `gcsv`: the Gyroflow `.gcsv` reader (header state carries across lines).
pub fn fuzz_gcsv(data: &[u8]) {
    check_text_reader(GcsvParser::new, data);
}

/// `opencamera_gyro`: the OpenCamera Sensors `gyro.csv` reader.
pub fn fuzz_opencamera_gyro(data: &[u8]) {
    check_text_reader(GyroCsvParser::new, data);
}

/// `opencamera_timestamps`: the OpenCamera Sensors `_timestamps.csv` reader.
pub fn fuzz_opencamera_timestamps(data: &[u8]) {
    check_text_reader(TimestampsCsvParser::new, data);
}

const UNITS: [TimeUnit; 4] =
    [TimeUnit::Seconds, TimeUnit::Millis, TimeUnit::Micros, TimeUnit::Nanos];

/// `timestamp`: exact decimal parsing against [`timestamp_ref`], and write → parse round trips.
///
/// The input as text (lossy UTF-8), and each of its first 16 lines and comma fields, is parsed
/// in every unit; acceptance, error and value must match the reference. Accepted values, and
/// the input's first 32 bytes read as non-negative i64s (up to 16 values in all), are then
/// written in several exact notations and must parse back to themselves.
pub fn fuzz_timestamp(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let mut values = Vec::new();
    let fields = std::iter::once(&*text).chain(text.split(['\n', ',']).take(16));
    for field in fields {
        for unit in UNITS {
            let got = timestamp::parse(field, unit);
            let want = timestamp_ref::parse(field, unit);
            assert_eq!(got, want, "timestamp::parse({field:?}, {unit:?})");
            if let Ok(ns) = got {
                values.push(ns);
            }
        }
    }
    values.extend(
        data.chunks_exact(8).take(4).map(|c| i64::from_le_bytes(c.try_into().unwrap()) & i64::MAX),
    );
    values.sort_unstable();
    values.dedup();
    for ns in values.into_iter().take(16) {
        round_trip(ns);
    }
}

/// `ns` written as seconds with 9 fraction digits, in scientific notation, and in each unit
/// with its exact fraction, parses back to `ns`.
pub fn round_trip(ns: i64) {
    assert!(ns >= 0);
    let digits = ns.to_string();
    let (lead, rest) = digits.split_at(1);
    let e = digits.len() as i64 - 1 - 9;
    let (s, frac) = (ns / 1_000_000_000, ns % 1_000_000_000);
    let forms = [
        (format!("{s}.{frac:09}"), TimeUnit::Seconds),
        (format!("{lead}.{rest}e{e}"), TimeUnit::Seconds),
        (format!("{lead}.{rest}E{e:+03}"), TimeUnit::Seconds),
        (format!("{digits}e-9"), TimeUnit::Seconds),
        (format!(" \t{lead}.{rest}000e{}\t ", e + 6), TimeUnit::Micros),
        (format!("{}.{:06}", ns / 1_000_000, ns % 1_000_000), TimeUnit::Millis),
        (format!("{}.{:03}", ns / 1_000, ns % 1_000), TimeUnit::Micros),
        (format!("000{digits}.000"), TimeUnit::Nanos),
        (format!(".{digits}e{}", digits.len()), TimeUnit::Nanos),
    ];
    for (text, unit) in forms {
        assert_eq!(timestamp::parse(&text, unit), Ok(ns), "{text:?} in {unit:?}");
    }
}

pub mod capi;
pub mod ingest;
pub mod recording;
pub mod sensor_events;
pub mod sync;
pub use capi::fuzz_capi;
pub use ingest::fuzz_ingest;
pub use recording::fuzz_recording_roundtrip;
pub use sensor_events::fuzz_sensor_events;
pub use sync::fuzz_sync;

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// Calls `entry` on every seed of `corpus/<target>/` (there must be some).
    fn run_corpus(target: &str, entry: fn(&[u8])) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus").join(target);
        let mut seeds = 0;
        for file in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = file.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy();
            if path.is_file() && !name.starts_with('.') {
                entry(&std::fs::read(&path).unwrap());
                seeds += 1;
            }
        }
        assert!(seeds > 0, "no seeds in {}", dir.display());
        entry(&[]);
    }

    #[test]
    fn sync_seeds() {
        run_corpus("sync", fuzz_sync);
    }

    /// 300 deterministic random inputs, so that stable meets more than the seeds.
    #[test]
    fn sync_random_inputs() {
        let mut rng = SplitMix(26);
        for _ in 0..300 {
            let len = 8 + (rng.next() % 1200) as usize;
            let data: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
            fuzz_sync(&data);
        }
    }

    #[test]
    fn capi_seeds() {
        run_corpus("capi", fuzz_capi);
    }

    /// 300 deterministic random call sequences of 2 to 400 calls, so that the model meets more
    /// than the seeds on stable too (the fuzzer itself needs nightly).
    #[test]
    fn capi_random_sequences() {
        let mut rng = SplitMix(24);
        for _ in 0..300 {
            let len = 4 + (rng.next() % 800) as usize;
            let data: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
            fuzz_capi(&data);
        }
    }

    #[test]
    fn timestamp_seeds() {
        run_corpus("timestamp", fuzz_timestamp);
    }

    #[test]
    fn hal_dump_seeds() {
        run_corpus("hal_dump", fuzz_hal_dump);
    }

    #[test]
    fn gyro_txt_seeds() {
        run_corpus("gyro_txt", fuzz_gyro_txt);
    }

    #[test]
    fn framestamp_txt_seeds() {
        run_corpus("framestamp_txt", fuzz_framestamp_txt);
    }

    #[test]
    fn gcsv_seeds() {
        run_corpus("gcsv", fuzz_gcsv);
    }

    #[test]
    fn opencamera_gyro_seeds() {
        run_corpus("opencamera_gyro", fuzz_opencamera_gyro);
    }

    #[test]
    fn opencamera_timestamps_seeds() {
        run_corpus("opencamera_timestamps", fuzz_opencamera_timestamps);
    }

    #[test]
    fn sensor_events_seeds() {
        run_corpus("sensor_events", fuzz_sensor_events);
    }

    #[test]
    fn recording_roundtrip_seeds() {
        run_corpus("recording_roundtrip", fuzz_recording_roundtrip);
    }

    #[test]
    fn ingest_seeds() {
        run_corpus("ingest", fuzz_ingest);
    }

    #[test]
    fn the_ingest_seeds_reach_the_field() {
        for seed in ["steady", "official_banded_2", "per_row_wrapped"] {
            let data = std::fs::read(
                Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/ingest").join(seed),
            )
            .unwrap();
            assert_eq!(ingest::ingest(&data), (Ok(()), Ok(())), "{seed}");
        }
        let data =
            std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/ingest/gap_235ms"))
                .unwrap();
        assert!(ingest::ingest(&data).0.is_err(), "the gap is inside the pair's window");
    }

    #[test]
    fn round_trips_at_the_edges() {
        for ns in [0, 1, 9, 10, 999_999_999, 1_000_000_000, 4_328_040_426_741_000, i64::MAX] {
            round_trip(ns);
        }
    }

    #[test]
    fn the_hal_seed_reads_records() {
        let data = include_bytes!("../corpus/hal_dump/head.txt");
        let (items, stats) = read_text(HalDumpParser, &[data]);
        assert!(stats.records > 30 && stats.rejected == 0, "{stats:?}");
        assert_eq!(items.len() as u64, stats.records);
    }

    /// Every seed holds at least one good record, so the fuzzer starts from the format itself.
    #[test]
    fn every_reader_seed_reads_records() {
        fn records(target: &str, read: &dyn Fn(&[u8]) -> ReadStats) {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus").join(target);
            for file in std::fs::read_dir(&dir).unwrap() {
                let path = file.unwrap().path();
                let stats = read(&std::fs::read(&path).unwrap());
                assert!(stats.records > 0, "{}: {stats:?}", path.display());
            }
        }
        records("hal_dump", &|d| read_text(HalDumpParser, &[d]).1);
        records("gyro_txt", &|d| read_text(GyroTxtParser, &[d]).1);
        records("framestamp_txt", &|d| read_text(FramestampTxtParser::default(), &[d]).1);
        records("gcsv", &|d| read_text(GcsvParser::new(), &[d]).1);
        records("opencamera_gyro", &|d| read_text(GyroCsvParser::new(), &[d]).1);
        records("opencamera_timestamps", &|d| read_text(TimestampsCsvParser::new(), &[d]).1);
        records("recording_roundtrip", &|d| {
            read_text(gyrofuse_core::log::recording::RecordingParser::default(), &[d]).1
        });
        records("sensor_events", &|d| sensor_events::read_events(&[d]).1);
    }

    /// Finding of the first 90 s fuzz run: `recording::write_record` wrote every NaN as `NaN`,
    /// so a negative NaN (`-nan` in the input, which `f64::from_str` reads with the sign bit set)
    /// read back positive. The writer now writes `-NaN`; the input is also a seed.
    #[test]
    fn a_negative_nan_survives_the_recording_round_trip() {
        fuzz_recording_roundtrip(b"gyrofuse-recording 1\ngyro 1 -nan 0 0\n");
    }
}

/// The generated seeds: `cargo test --manifest-path fuzz/Cargo.toml -- --ignored write_seeds`
/// rewrites them.
#[cfg(test)]
mod seeds {
    use gyrofuse_core::log::GyroKind;
    use gyrofuse_core::log::sensor_event;
    use std::path::Path;

    fn write(target: &str, name: &str, bytes: &[u8]) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus").join(target);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(name), bytes).unwrap();
    }

    /// An `ingest` input: header, then `n` samples `step_us` apart with a `gap_us` step at
    /// sample `gap_at`, rates a slow wobble in mrad/s.
    fn ingest(
        settings: u8,
        frame_a_10us: i16,
        frame_b_10us: i16,
        n: usize,
        gap_at: usize,
        gap_us: i16,
    ) -> Vec<u8> {
        let mut v = vec![settings, 1];
        v.extend(0i16.to_le_bytes()); // gyro time offset
        for t in [frame_a_10us, frame_b_10us] {
            v.push(0); // near the oldest sample, small exposure and skew
            v.extend(t.to_le_bytes());
            v.push(52); // 5.2 ms exposure
            v.push(166); // 33.2 ms skew
        }
        v.push(0); // level 0, forward, tight stride
        for i in 0..n {
            v.push(2); // a step forward, i16 rates
            let step: i16 = if i == gap_at { gap_us } else { 2426 };
            v.extend(step.to_le_bytes());
            for axis in 0..3 {
                let rate = (200.0 * ((i + 7 * axis) as f64 * 0.3).sin()) as i16;
                v.extend(rate.to_le_bytes());
            }
        }
        v
    }

    /// `sensor_events` seeds: gyro events `step` ns apart, every `other`-th of another sensor
    /// type (accelerometer, 1).
    fn events(n: usize, kind: GyroKind, other: usize) -> Vec<u8> {
        let mut v = Vec::new();
        for i in 0..n {
            let t = 132_408_617_146_000 + i as i64 * 2_500_000;
            let rate = [0.01 * (i as f32 * 0.3).sin(), -0.02, 0.5 - 0.01 * i as f32];
            let mut e = sensor_event::encode(kind, 3, t, rate, [0.001, -0.002, 0.003]);
            if other != 0 && i % other == other - 1 {
                e[8..12].copy_from_slice(&1i32.to_le_bytes());
            }
            v.extend_from_slice(&e);
        }
        v
    }

    #[test]
    #[ignore = "rewrites the generated seed files"]
    fn write_seeds() {
        write("sensor_events", "calibrated", &events(20, GyroKind::Calibrated, 0));
        write("sensor_events", "uncalibrated_with_accel", &events(20, GyroKind::Uncalibrated, 4));
        let mut damaged = events(6, GyroKind::Calibrated, 0);
        damaged[2 * 104] = 100; // a bad version field
        damaged.truncate(damaged.len() - 30); // a record cut short
        write("sensor_events", "damaged", &damaged);
        write("ingest", "steady", &ingest(0, 1000, 4333, 60, usize::MAX, 0));
        write(
            "ingest",
            "official_banded_2",
            &ingest(0x80 | 0x10 | 0x20, 1000, 4333, 60, usize::MAX, 0),
        );
        write(
            "ingest",
            "per_row_wrapped",
            &ingest(0x80 | 0x04 | 0x01, 1000, 4333, 150, usize::MAX, 0),
        );
        write("ingest", "gap_235ms", &ingest(0, 1000, 4333, 60, 20, 23535));
        write("sync", "wobble_4_pairs", &sync(0x10 | 0x01, 400, 4, 20));
        write("sync", "wobble_bias_wide", &sync(0x10 | 0x20 | 0x02, 255, 3, 24));
        write("sync", "still_short", &sync(0x02, 100, 2, 6));
    }

    /// A `sync` input: `samples` 1 ms apart with a wobbling rate, then `pairs` frame pairs
    /// 33.3 ms apart from 60 ms in, each with `matches` grid points carried by the gyro's own
    /// rotation (the core's integrator, at a true offset of 0), so that the seed reaches the
    /// solver instead of stopping at a refusal.
    fn sync(flags: u8, samples: usize, pairs: usize, matches: usize) -> Vec<u8> {
        use gyrofuse_core::*;
        let samples = samples.min(255);
        let mut v = vec![flags, 0, 1];
        v.extend(0i16.to_le_bytes()); // declared offset
        v.push(u8::try_from(samples).unwrap());
        let mut history = GyroHistory::<256>::new(HistoryConfig::default()).unwrap();
        for i in 0..samples {
            v.push(2); // a step forward, i16 rates
            v.extend(10_000i16.to_le_bytes()); // 1 ms in 100 ns
            let rate = [0, 1, 2].map(|axis| (300.0 * ((i + 5 * axis) as f64 * 0.05).sin()) as i16);
            for r in rate {
                v.extend(r.to_le_bytes());
            }
            let t = 1_000_000_000 + (i as i64 + 1) * 1_000_000;
            history.push(GyroSample::new(t, rate.map(|r| f64::from(r) / 1000.0))).unwrap();
        }
        let k = Intrinsics { fx: 28.7, fy: 28.75, cx: 15.5, cy: 11.5, skew: 0.0 };
        let m = camera::device_to_camera_matrix(&DeviceToCamera::SensorOrientation {
            degrees: 90,
            facing: LensFacing::Back,
        })
        .unwrap();
        let base = 1_001_000_000i64;
        for p in 0..pairs {
            let start = |frame: usize| base + (6_000 + 3_333 * frame as i64) * 10_000;
            for frame in [p, p + 1] {
                v.push(0); // near the oldest sample, small exposure and skew
                v.extend((6_000 + 3_333 * frame as i16).to_le_bytes()); // 10 µs units
                v.push(40); // 4 ms exposure
                v.push(150); // 30 ms skew
            }
            v.push(u8::try_from(matches).unwrap() & !1); // even: i16 coordinates
            for j in 0..matches & !1 {
                let (x, y) = ((2 + (j % 6) * 5) as f64, (2 + (j / 6) * 5) as f64);
                let row = |frame: usize| start(frame) + (30_000_000.0 * y / 24.0) as i64;
                // Past the gyro's end (the short seed) the point stays where it was.
                let g = relative_rotation(&history, &m, Integrator::default(), row(p), row(p + 1))
                    .unwrap_or_else(|_| rotation::Rotation::identity());
                let km = k.matrix();
                let q = km
                    * (rotation::to_matrix(&g)
                        * (km.try_inverse().unwrap() * nalgebra::Vector3::new(x, y, 1.0)));
                for c in [x, y, q.x / q.z, q.y / q.z] {
                    v.extend(((c * 16.0).round() as i16).to_le_bytes());
                }
            }
        }
        v
    }
}
