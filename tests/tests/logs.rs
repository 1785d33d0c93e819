//! Reading the real recording in every form it exists in: the HAL dump and the authors' split
//! `gyro.txt` + `framestamp.txt` pair, and what the readers do with broken input.

use gyrofuse_core::log::{Format, LogErrorKind};
use gyrofuse_core::{GyroHistory, HistoryConfig};
use gyrofuse_io::logs::{self, long_frame_intervals};
use gyrofuse_tests::{hal_dump, load};

#[test]
fn the_dump_holds_29466_unique_samples_and_2146_frames_with_exposures() {
    let dump = hal_dump();
    assert!(dump.log.errors.is_empty(), "{:?}", dump.log.errors.first());
    assert_eq!(dump.log.stats.units, 35_038, "lines");
    assert_eq!(dump.frames.len(), 2146);
    assert_eq!(dump.log.frame_records.len(), 2 * 2146, "every SOF line appears twice");
    // Every frame has its exposure; the data's README gives 4.9–5.7 ms, the dump's extremes are
    // 4.946 and 5.906 ms.
    let exposures: Vec<i64> = dump.frames.iter().map(|f| f.exposure_ns.unwrap()).collect();
    assert_eq!(exposures.iter().min(), Some(&4_946_000));
    assert_eq!(exposures.iter().max(), Some(&5_906_000));
    let mut history = Box::new(GyroHistory::<8192>::new(HistoryConfig::default()).unwrap());
    for s in &dump.gyro {
        history.push(*s).unwrap();
    }
    let stats = history.stats();
    assert_eq!(stats.accepted, 29_466);
    assert_eq!(stats.duplicates, dump.gyro.len() as u64 - 29_466);
    // The 235 ms gap near t = 70.6 s after the first sample.
    assert_eq!(stats.gaps, 1);
    let (from, to) = stats.last_gap.unwrap();
    assert!((235_000_000..236_000_000).contains(&(to - from)), "{}", to - from);
    assert!((70.0e9..71.5e9).contains(&((from - dump.gyro[0].t_ns) as f64)));
    // Dropped frames: one long interval, after frame 2119 (266.5 ms).
    let long = long_frame_intervals(&dump.frames);
    assert_eq!(long.len(), 1);
    assert_eq!(long[0].0, 2119);
    assert!((266_000_000..267_000_000).contains(&long[0].1));
}

#[test]
fn the_dump_and_the_split_text_pair_agree_to_the_nanosecond() {
    let dump = hal_dump();
    let split = load("gyro.txt", None);
    assert_eq!(split.log.files.len(), 2, "gyro.txt brings framestamp.txt");
    assert_eq!(split.log.files[0].1, Format::GyroTxt);
    assert_eq!(split.log.files[1].1, Format::FramestampTxt);
    assert!(split.log.errors.is_empty());
    // The dump's unique samples in time order are gyro.txt, line for line, bit for bit.
    let mut unique = dump.gyro.clone();
    unique.sort_by_key(|s| s.t_ns);
    unique.dedup();
    assert_eq!(unique.len(), split.gyro.len());
    for (a, b) in unique.iter().zip(&split.gyro) {
        assert_eq!(a.t_ns, b.t_ns);
        assert_eq!(a.rate.map(f64::to_bits), b.rate.map(f64::to_bits));
    }
    assert_eq!(dump.frames.len(), split.frames.len());
    for (a, b) in dump.frames.iter().zip(&split.frames) {
        assert_eq!((a.number, a.timestamp_ns), (b.number, b.timestamp_ns));
    }
}

/// Loads `bytes` written to a scratch file as `format`.
fn load_bytes(
    name: &str,
    bytes: &[u8],
    format: Option<Format>,
) -> Result<logs::LoadedLog, logs::LoadError> {
    let dir = std::env::temp_dir().join(format!("gyrofuse-logs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    logs::load(&path, format)
}

#[test]
fn broken_input_gives_its_error_and_the_rest_is_read() {
    let good = "frameid:1 gyro:0 x 0.1 y 0.2 z 0.3 ts 1000\n";
    let mut text = String::new();
    text.push_str(good);
    text.push_str("frameid:1 gyro:1 x 0.1 y 0.2 z\n"); // truncated
    text.push_str("frameid:1 gyro:2 x 0.1 y 0.\0 z 0.3 ts 1001\n"); // NUL byte
    text.push_str("frameid:1 gyro:3 x 1e999 y 0.2 z 0.3 ts 1002\n"); // absurd rate: parses as inf
    text.push_str("frameid:1 gyro:4 x 0.1 y 0.2 z 0.3 ts 99999999999999999999\n"); // absurd time
    text.push_str(&"7".repeat(10 << 20)); // a 10 MB line
    text.push('\n');
    text.push_str("frameid:1 gyro:5 x 0.1 y 0.2 z 0.3 ts 900\n"); // earlier than the first
    text.push_str("SOF  2000,  frameNum :1 exp time 0.005\n");
    text.push_str("frameid:1 gyro:6 x 0.1 y 0.2 z 0.3 ts 1003"); // no final newline
    let log = load_bytes("broken_dump.txt", text.as_bytes(), None).unwrap();
    assert_eq!(log.files[0].1, Format::HalDump, "detected");
    let kinds: Vec<(u64, LogErrorKind)> = log
        .errors
        .iter()
        .map(|(_, e)| match e.position {
            gyrofuse_core::log::Position::Line(n) => (n, e.kind),
            gyrofuse_core::log::Position::Byte(b) => (b, e.kind),
        })
        .collect();
    assert_eq!(kinds.len(), 4, "{kinds:?}");
    assert_eq!(kinds[0], (2, LogErrorKind::MissingField("z")));
    assert_eq!(kinds[1], (3, LogErrorKind::NotText));
    assert!(matches!(kinds[2], (5, LogErrorKind::BadTimestamp("ts", _))));
    assert_eq!(kinds[3], (6, LogErrorKind::LineTooLong { limit: logs::MAX_LINE }));
    assert_eq!(log.stats.rejected, 4);
    assert_eq!(log.gyro.len(), 4, "lines 1, 4, 7 and 9 are samples");
    assert_eq!(log.frame_records.len(), 1);
    // The history judges what the reader passed on: the infinite rate and the earlier time.
    let mut history = GyroHistory::<64>::new(HistoryConfig::default()).unwrap();
    let verdicts: Vec<bool> = log.gyro.iter().map(|s| history.push(*s).is_ok()).collect();
    assert_eq!(verdicts, [true, false, false, true]);
    assert_eq!(history.stats().rejected, 2);
}

#[test]
fn an_empty_file_is_an_unknown_format_and_an_empty_dump_has_nothing() {
    assert!(matches!(load_bytes("empty.txt", b"", None), Err(logs::LoadError::UnknownFormat(_))));
    let log = load_bytes("empty_dump.txt", b"", Some(Format::HalDump)).unwrap();
    assert!(log.gyro.is_empty() && log.frame_records.is_empty() && log.errors.is_empty());
    let log = load_bytes("blank.rec", b"\n\n\r\n", Some(Format::Recording)).unwrap();
    assert_eq!(log.stats.units, 3);
    assert_eq!(log.stats.records, 0);
}
