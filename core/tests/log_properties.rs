//! Properties of the log readers: every time written in any notation the readers accept parses
//! back to the same nanosecond, recordings round-trip any records, and no reader minds how its
//! input is cut into chunks.

use gyrofuse_core::GyroSample;
use gyrofuse_core::log::hal_dump::HalDumpParser;
use gyrofuse_core::log::recording::{RecordingParser, write_header, write_record};
use gyrofuse_core::log::sensor_event::{SensorEventReader, encode};
use gyrofuse_core::log::timestamp::{self, TimeUnit};
use gyrofuse_core::log::{
    FrameRecord, GyroKind, LineParser, LogError, ReadStats, Reader, Record, TextReader,
};
use proptest::prelude::*;

/// Everything `reader` hands out for `bytes` fed in pieces cut at `cuts`, and its counters.
fn read_chunked(
    mut reader: impl Reader,
    bytes: &[u8],
    cuts: &[usize],
) -> (Vec<Result<Record, LogError>>, ReadStats) {
    let mut out = Vec::new();
    let mut sink = |r| out.push(r);
    let mut rest = bytes;
    for &c in cuts {
        let (head, tail) = rest.split_at(c.min(rest.len()));
        reader.feed(head, &mut sink);
        rest = tail;
    }
    reader.feed(rest, &mut sink);
    reader.finish(&mut sink);
    (out, *reader.stats())
}

fn read_text<P: LineParser>(
    parser: P,
    bytes: &[u8],
    cuts: &[usize],
) -> Vec<Result<Record, LogError>> {
    read_chunked(TextReader::<P, 256>::new(parser), bytes, cuts).0
}

/// The same records in writer text (bit-exact for floats).
fn text(records: &[Result<Record, LogError>]) -> String {
    let mut s = String::new();
    for r in records {
        match r {
            Ok(r) => write_record(&mut s, r).unwrap(),
            Err(e) => s.push_str(&format!("error {e}\n")),
        }
    }
    s
}

fn any_record() -> impl Strategy<Value = Record> {
    let rate = prop_oneof![any::<f64>(), -50.0f64..50.0];
    let gyro = (any::<i64>(), rate.clone(), rate.clone(), rate, any::<bool>()).prop_map(
        |(t, x, y, z, uncal)| {
            Record::Gyro(
                GyroSample::new(t, [x, y, z]),
                if uncal { GyroKind::Uncalibrated } else { GyroKind::Calibrated },
            )
        },
    );
    let frame = (
        any::<i64>(),
        proptest::option::of(any::<u64>()),
        proptest::option::of(0i64..i64::MAX),
        proptest::option::of(0i64..1_000_000_000),
        proptest::option::of(prop::array::uniform5(any::<f64>())),
    )
        .prop_map(|(t, number, exposure_ns, skew, intrinsics)| {
            Record::Frame(FrameRecord {
                number,
                exposure_ns,
                rolling_shutter_skew_ns: skew,
                intrinsics,
                ..FrameRecord::at(t)
            })
        });
    prop_oneof![gyro, frame]
}

proptest! {
    #[test]
    fn times_round_trip_through_every_notation(ns in 0i64..i64::MAX) {
        let (s, frac) = (ns / 1_000_000_000, ns % 1_000_000_000);
        prop_assert_eq!(timestamp::parse(&format!("{s}.{frac:09}"), TimeUnit::Seconds), Ok(ns));
        prop_assert_eq!(timestamp::parse(&ns.to_string(), TimeUnit::Nanos), Ok(ns));
        // Scientific: d.ddddd…e+E with every significant digit.
        let digits = ns.to_string();
        let sci = format!("{}.{}e{}", &digits[..1], &digits[1..], digits.len() as i64 - 1 - 9);
        prop_assert_eq!(timestamp::parse(&sci, TimeUnit::Seconds), Ok(ns), "{}", sci);
        if ns % 1000 == 0 {
            prop_assert_eq!(timestamp::parse(&(ns / 1000).to_string(), TimeUnit::Micros), Ok(ns));
        }
        if ns % 1_000_000 == 0 {
            prop_assert_eq!(timestamp::parse(&(ns / 1_000_000).to_string(), TimeUnit::Millis), Ok(ns));
        }
    }

    #[test]
    fn seconds_with_more_digits_round_to_the_nearest_nanosecond(ns in 0i64..(i64::MAX / 10), extra in 0u32..10, more in "[0-9]{0,12}") {
        // ns + extra/10 (+ a tail): rounds up above .5, down below, ties to even at exactly .5.
        let (s, frac) = (ns / 1_000_000_000, ns % 1_000_000_000);
        let text = format!("{s}.{frac:09}{extra}{more}");
        let tail_nonzero = more.bytes().any(|b| b != b'0');
        let up = extra > 5 || (extra == 5 && (tail_nonzero || ns % 2 == 1));
        prop_assert_eq!(timestamp::parse(&text, TimeUnit::Seconds), Ok(ns + i64::from(up)), "{}", text);
    }

    #[test]
    fn recordings_round_trip_any_records(records in proptest::collection::vec(any_record(), 0..40), cut in 0usize..4000) {
        let mut file = String::new();
        write_header(&mut file).unwrap();
        for r in &records {
            write_record(&mut file, r).unwrap();
        }
        let back = read_text(RecordingParser::default(), file.as_bytes(), &[cut]);
        prop_assert!(back.iter().all(Result::is_ok));
        let expected: Vec<Result<Record, LogError>> = records.into_iter().map(Ok).collect();
        prop_assert_eq!(text(&back), text(&expected));
    }

    #[test]
    fn text_readers_do_not_mind_the_chunking(lines in proptest::collection::vec("[ -~]{0,80}", 0..30), cuts in proptest::collection::vec(0usize..64, 0..10)) {
        let mut bytes = String::new();
        for (i, l) in lines.iter().enumerate() {
            // Mix real dump lines with arbitrary ones.
            if i % 3 == 0 {
                bytes.push_str(&format!("frameid:1 gyro:{i} x 0.1 y 0.2 z 0.3 ts {}\n", 1000 + i));
            }
            bytes.push_str(l);
            bytes.push('\n');
        }
        let whole = read_text(HalDumpParser, bytes.as_bytes(), &[]);
        let cut = read_text(HalDumpParser, bytes.as_bytes(), &cuts);
        prop_assert_eq!(text(&whole), text(&cut));
    }

    #[test]
    fn binary_events_do_not_mind_the_chunking(
        events in proptest::collection::vec((0i64..i64::MAX, any::<[f32; 3]>(), any::<bool>()), 0..30),
        cuts in proptest::collection::vec(0usize..300, 0..10),
        junk in proptest::collection::vec(any::<u8>(), 0..120),
    ) {
        let mut bytes = Vec::new();
        for (t, rate, uncal) in &events {
            let kind = if *uncal { GyroKind::Uncalibrated } else { GyroKind::Calibrated };
            bytes.extend_from_slice(&encode(kind, 3, *t, *rate, [0.0; 3]));
        }
        bytes.extend_from_slice(&junk);
        let read = |cuts: &[usize]| read_chunked(SensorEventReader::new(), &bytes, cuts);
        let (whole, stats) = read(&[]);
        let (cut, cut_stats) = read(&cuts);
        prop_assert_eq!(text(&whole), text(&cut));
        prop_assert_eq!(stats, cut_stats);
        // Every encoded event comes back first, exactly (f32 rates widen to f64 losslessly).
        for ((t, rate, _), r) in events.iter().zip(&whole) {
            let Ok(Record::Gyro(s, _)) = r else { return Err(TestCaseError::fail("not a gyro record")) };
            prop_assert_eq!(s.t_ns, *t);
            prop_assert_eq!(s.rate.map(f64::to_bits), rate.map(|v| f64::from(v).to_bits()));
        }
    }
}
