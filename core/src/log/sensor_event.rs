//! Binary Android sensor events: a stream of `ASensorEvent` / `sensors_event_t` records as a
//! logger on the phone (or the camera HAL) copies them out of the event queue, 104 bytes each,
//! little-endian, back to back:
//!
//! | offset | type        | field                                                          |
//! |-------:|-------------|----------------------------------------------------------------|
//! | 0      | `int32`     | `version`: the record size, 104                                |
//! | 4      | `int32`     | `sensor`: the sensor handle                                    |
//! | 8      | `int32`     | `type`: 4 gyroscope, 16 uncalibrated gyroscope, …              |
//! | 12     | `int32`     | `reserved0`                                                    |
//! | 16     | `int64`     | `timestamp`: ns, CLOCK_BOOTTIME                                |
//! | 24     | `float[16]` | `data`: x, y, z in rad/s; uncalibrated: then bias x, y, z      |
//! | 88     | `uint32`    | `flags`                                                        |
//! | 92     | `int32[3]`  | `reserved1`                                                    |
//!
//! [`SensorEventReader`] turns gyroscope events into [`Record::Gyro`] samples in Android device
//! axes (x right, y up, z out of the screen; counter-clockwise positive):
//! - `TYPE_GYROSCOPE` (4) → [`GyroKind::Calibrated`], the rate as given.
//! - `TYPE_GYROSCOPE_UNCALIBRATED` (16) → [`GyroKind::Uncalibrated`] with the **raw** rate
//!   (`data[0..3]`, Android's "angular speed without drift compensation"); the driver's bias
//!   estimate (`data[3..6]`) is dropped, not subtracted, because a [`Record`] has no place for it
//!   and the calibrated sensor, where there is one, already gives `raw − bias`.
//! - Any other type is counted in [`ReadStats::skipped`] and produces nothing.
//! - A record whose `version` is not 104 is [`LogErrorKind::BadRecordSize`]. The reader does not
//!   search for the next good record: it goes on 104 bytes later, so a stream that lost its
//!   alignment reports every record.
//! - Input that ends inside a record is [`LogErrorKind::Truncated`] at
//!   [`SensorEventReader::finish`].
//!
//! Positions are [`Position::Byte`] offsets of the record's first byte. Values are passed on as
//! the file has them: non-finite rates and negative times are the [`crate::GyroHistory`]'s to
//! reject. The sensor handle, flags and reserved fields are not checked.
//!
//! Whole records are decoded in place from the fed slice; only a record split between two feeds
//! is copied, into the reader's one 104-byte buffer.
//!
//! ```
//! use gyrofuse_core::log::sensor_event::{self, SensorEventReader};
//! use gyrofuse_core::log::{GyroKind, Record};
//!
//! let event = sensor_event::encode(GyroKind::Calibrated, 3, 5_000_000, [0.5, 0.25, -1.0], [0.0; 3]);
//! assert!(sensor_event::looks_like(&event));
//! let mut reader = SensorEventReader::new();
//! let mut out = Vec::new();
//! let mut sink = |r| out.push(r);
//! reader.feed(&event[..50], &mut sink);
//! reader.feed(&event[50..], &mut sink);
//! reader.finish(&mut sink);
//! let Ok(Record::Gyro(sample, GyroKind::Calibrated)) = out[0] else { panic!() };
//! assert_eq!((sample.t_ns, sample.rate), (5_000_000, [0.5, 0.25, -1.0]));
//! assert_eq!(reader.stats().records, 1);
//! ```

use super::{GyroKind, LogError, LogErrorKind, Position, ReadStats, Record};
use crate::gyro::GyroSample;

/// Size of one record, bytes (`sizeof(ASensorEvent)`, also its `version` field).
pub const RECORD_LEN: usize = 104;
/// `ASENSOR_TYPE_GYROSCOPE`.
pub const TYPE_GYROSCOPE: i32 = 4;
/// `ASENSOR_TYPE_GYROSCOPE_UNCALIBRATED`.
pub const TYPE_GYROSCOPE_UNCALIBRATED: i32 = 16;
/// The `version` field of every record: its size.
const SIZE_FIELD: i32 = 104;
const _: () = assert!(SIZE_FIELD as usize == RECORD_LEN);
/// The highest public Android sensor type (`TYPE_HEADING`, API 33).
const LAST_KNOWN_TYPE: i32 = 42;

const VERSION: usize = 0;
const SENSOR: usize = 4;
const TYPE: usize = 8;
const TIMESTAMP: usize = 16;
const DATA: usize = 24;

/// Whether `prefix` starts with a sensor event record: a `version` of 104 and a public Android
/// sensor type (1 to 42). Needs the first 12 bytes.
pub fn looks_like(prefix: &[u8]) -> bool {
    let Some(head) = prefix.first_chunk::<12>() else { return false };
    let word = |at: usize| {
        head.get(at..).and_then(|s| s.first_chunk::<4>()).map(|b| i32::from_le_bytes(*b))
    };
    word(VERSION) == Some(SIZE_FIELD)
        && word(TYPE).is_some_and(|t| (1..=LAST_KNOWN_TYPE).contains(&t))
}

/// Decodes one record: `Ok(None)` for a sensor type other than the two gyroscopes.
pub fn decode(record: &[u8; RECORD_LEN]) -> Result<Option<(GyroSample, GyroKind)>, LogErrorKind> {
    if i32_at::<VERSION>(record) != SIZE_FIELD {
        return Err(LogErrorKind::BadRecordSize);
    }
    let kind = match i32_at::<TYPE>(record) {
        TYPE_GYROSCOPE => GyroKind::Calibrated,
        TYPE_GYROSCOPE_UNCALIBRATED => GyroKind::Uncalibrated,
        _ => return Ok(None),
    };
    let t_ns = i64::from_le_bytes(bytes::<TIMESTAMP, 8>(record));
    let rate =
        [f32_at::<DATA>(record), f32_at::<{ DATA + 4 }>(record), f32_at::<{ DATA + 8 }>(record)];
    Ok(Some((GyroSample::new(t_ns, rate), kind)))
}

/// One record for `kind` from sensor handle `sensor` at `t_ns` (ns) with `rate` (rad/s); `bias`
/// is written for [`GyroKind::Uncalibrated`] only. Every other field is zero. For tests and fuzz
/// seeds.
pub fn encode(
    kind: GyroKind,
    sensor: i32,
    t_ns: i64,
    rate: [f32; 3],
    bias: [f32; 3],
) -> [u8; RECORD_LEN] {
    let mut r = [0u8; RECORD_LEN];
    put::<VERSION, 4>(&mut r, SIZE_FIELD.to_le_bytes());
    put::<SENSOR, 4>(&mut r, sensor.to_le_bytes());
    let sensor_type = match kind {
        GyroKind::Calibrated => TYPE_GYROSCOPE,
        GyroKind::Uncalibrated => TYPE_GYROSCOPE_UNCALIBRATED,
    };
    put::<TYPE, 4>(&mut r, sensor_type.to_le_bytes());
    put::<TIMESTAMP, 8>(&mut r, t_ns.to_le_bytes());
    let mut data = [0u8; 24];
    let values =
        rate.into_iter().chain(bias.into_iter().filter(|_| kind == GyroKind::Uncalibrated));
    for (dst, v) in data.chunks_exact_mut(4).zip(values) {
        dst.copy_from_slice(&v.to_le_bytes());
    }
    put::<DATA, 24>(&mut r, data);
    r
}

/// A streaming reader of sensor event records: feed bytes in any chunks.
#[derive(Clone, Debug)]
pub struct SensorEventReader {
    /// The start of a record split between feeds.
    partial: [u8; RECORD_LEN],
    /// Bytes in `partial`, below [`RECORD_LEN`].
    len: usize,
    /// Byte offset of the next record to complete.
    offset: u64,
    stats: ReadStats,
}

impl SensorEventReader {
    /// A reader at the start of a stream.
    pub const fn new() -> Self {
        Self {
            partial: [0; RECORD_LEN],
            len: 0,
            offset: 0,
            stats: ReadStats { units: 0, records: 0, rejected: 0, skipped: 0 },
        }
    }

    /// Reads `bytes`, the next part of the stream, handing every record or error to `sink`.
    pub fn feed(&mut self, mut bytes: &[u8], sink: &mut impl FnMut(Result<Record, LogError>)) {
        if self.len > 0 {
            let space = self.partial.get_mut(self.len..).unwrap_or_default();
            let take = space.len().min(bytes.len());
            let (head, rest) = bytes.split_at_checked(take).unwrap_or((bytes, &[]));
            for (dst, src) in space.iter_mut().zip(head) {
                *dst = *src;
            }
            self.len += head.len();
            bytes = rest;
            if self.len < RECORD_LEN {
                return;
            }
            self.len = 0;
            let record = self.partial;
            self.record(&record, sink);
        }
        let (records, rest) = bytes.as_chunks::<RECORD_LEN>();
        for record in records {
            self.record(record, sink);
        }
        for (dst, src) in self.partial.iter_mut().zip(rest) {
            *dst = *src;
        }
        self.len = rest.len();
    }

    /// Ends the stream: a record cut short is [`LogErrorKind::Truncated`].
    pub fn finish(&mut self, sink: &mut impl FnMut(Result<Record, LogError>)) {
        if self.len == 0 {
            return;
        }
        let len = core::mem::take(&mut self.len);
        self.stats.units += 1;
        self.stats.rejected += 1;
        sink(Err(LogError {
            position: Position::Byte(self.offset),
            kind: LogErrorKind::Truncated { len },
        }));
        self.offset = self.offset.saturating_add(len as u64);
    }

    /// Records seen, gyro samples produced, records rejected, records of other sensors skipped.
    pub fn stats(&self) -> &ReadStats {
        &self.stats
    }

    fn record(
        &mut self,
        record: &[u8; RECORD_LEN],
        sink: &mut impl FnMut(Result<Record, LogError>),
    ) {
        let at = self.offset;
        self.offset = at.saturating_add(RECORD_LEN as u64);
        self.stats.units += 1;
        match decode(record) {
            Ok(Some((sample, kind))) => {
                self.stats.records += 1;
                sink(Ok(Record::Gyro(sample, kind)));
            }
            Ok(None) => self.stats.skipped += 1,
            Err(kind) => {
                self.stats.rejected += 1;
                sink(Err(LogError { position: Position::Byte(at), kind }));
            }
        }
    }
}

impl Default for SensorEventReader {
    fn default() -> Self {
        Self::new()
    }
}

/// `N` bytes at `AT` (checked at compile time to lie inside a record).
fn bytes<const AT: usize, const N: usize>(record: &[u8; RECORD_LEN]) -> [u8; N] {
    const { assert!(AT + N <= RECORD_LEN) };
    record.get(AT..).and_then(|s| s.first_chunk::<N>()).copied().unwrap_or([0; N])
}

fn i32_at<const AT: usize>(record: &[u8; RECORD_LEN]) -> i32 {
    i32::from_le_bytes(bytes::<AT, 4>(record))
}

fn f32_at<const AT: usize>(record: &[u8; RECORD_LEN]) -> f64 {
    f64::from(f32::from_le_bytes(bytes::<AT, 4>(record)))
}

fn put<const AT: usize, const N: usize>(record: &mut [u8; RECORD_LEN], value: [u8; N]) {
    const { assert!(AT + N <= RECORD_LEN) };
    if let Some(dst) = record.get_mut(AT..).and_then(|s| s.first_chunk_mut::<N>()) {
        *dst = value;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{Format, detect};
    use std::vec::Vec;

    type Out = Vec<Result<(i64, [f64; 3], GyroKind), (u64, LogErrorKind)>>;

    fn read(chunks: &[&[u8]]) -> (Out, ReadStats) {
        let mut reader = SensorEventReader::new();
        let mut out = Vec::new();
        let mut sink = |r: Result<Record, LogError>| {
            out.push(match r {
                Ok(Record::Gyro(s, kind)) => Ok((s.t_ns, s.rate, kind)),
                Ok(other) => panic!("not a gyro record: {other:?}"),
                Err(LogError { position: Position::Byte(at), kind }) => Err((at, kind)),
                Err(e) => panic!("not a byte position: {e:?}"),
            })
        };
        for chunk in chunks {
            reader.feed(chunk, &mut sink);
        }
        reader.finish(&mut sink);
        (out, *reader.stats())
    }

    fn with_type(mut record: [u8; RECORD_LEN], sensor_type: i32) -> [u8; RECORD_LEN] {
        record[8..12].copy_from_slice(&sensor_type.to_le_bytes());
        record
    }

    /// Gyro, uncalibrated gyro, an accelerometer event, a record with a bad size, gyro again.
    fn stream() -> Vec<u8> {
        let gyro = encode(GyroKind::Calibrated, 1, 1_000, [0.5, -0.25, 2.0], [9.0; 3]);
        let raw = encode(GyroKind::Uncalibrated, 2, 2_000, [1.5, 0.0, -1.0], [0.125, 0.25, 0.5]);
        let accel = with_type(gyro, 1);
        let mut bad = gyro;
        bad[0] = 100;
        let last = encode(GyroKind::Calibrated, 1, i64::MAX, [0.0; 3], [0.0; 3]);
        [gyro, raw, accel, bad, last].concat()
    }

    fn expected() -> Out {
        std::vec![
            Ok((1_000, [0.5, -0.25, 2.0], GyroKind::Calibrated)),
            Ok((2_000, [1.5, 0.0, -1.0], GyroKind::Uncalibrated)),
            Err((312, LogErrorKind::BadRecordSize)),
            Ok((i64::MAX, [0.0; 3], GyroKind::Calibrated)),
        ]
    }

    #[test]
    fn the_layout_is_android_s() {
        let r = encode(
            GyroKind::Uncalibrated,
            -7,
            0x0102_0304_0506_0708,
            [1.0, 2.0, 3.0],
            [4.0, 5.0, 6.0],
        );
        assert_eq!(r[0..4], 104i32.to_le_bytes());
        assert_eq!(r[4..8], (-7i32).to_le_bytes());
        assert_eq!(r[8..12], 16i32.to_le_bytes());
        assert_eq!(r[12..16], [0; 4]);
        assert_eq!(r[16..24], [8, 7, 6, 5, 4, 3, 2, 1]);
        for (i, v) in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0].into_iter().enumerate() {
            assert_eq!(r[24 + 4 * i..28 + 4 * i], v.to_le_bytes());
        }
        assert!(r[48..].iter().all(|&b| b == 0));
        // A calibrated event carries no bias.
        let r = encode(GyroKind::Calibrated, 0, 0, [1.0; 3], [4.0; 3]);
        assert_eq!(r[8..12], 4i32.to_le_bytes());
        assert!(r[36..].iter().all(|&b| b == 0));
    }

    #[test]
    fn decode_gives_the_raw_uncalibrated_rate() {
        let r = encode(GyroKind::Uncalibrated, 0, 42, [0.1, 0.2, 0.3], [0.01, 0.02, 0.03]);
        let (s, kind) = decode(&r).unwrap().unwrap();
        assert_eq!(kind, GyroKind::Uncalibrated);
        assert_eq!(
            s,
            GyroSample::new(42, [f64::from(0.1f32), f64::from(0.2f32), f64::from(0.3f32)])
        );
        assert_eq!(decode(&with_type(r, 1)), Ok(None));
        assert_eq!(decode(&with_type(r, 0x1_0000)), Ok(None));
        let mut bad = r;
        bad[0..4].copy_from_slice(&208i32.to_le_bytes());
        assert_eq!(decode(&bad), Err(LogErrorKind::BadRecordSize));
    }

    #[test]
    fn a_stream_reads_the_same_in_chunks_of_every_size() {
        let bytes = stream();
        let stats = ReadStats { units: 5, records: 3, rejected: 1, skipped: 1 };
        assert_eq!(read(&[&bytes]), (expected(), stats));
        for size in 1..=bytes.len() {
            let chunks: Vec<&[u8]> = bytes.chunks(size).collect();
            assert_eq!(read(&chunks), (expected(), stats), "chunks of {size}");
        }
        // Empty feeds change nothing.
        let (a, b) = bytes.split_at(150);
        assert_eq!(read(&[&[], a, &[], &[], b, &[]]), (expected(), stats));
    }

    #[test]
    fn a_record_cut_short_is_truncated_at_its_start() {
        let mut bytes = stream();
        bytes.extend_from_slice(&encode(GyroKind::Calibrated, 1, 5, [1.0; 3], [0.0; 3])[..30]);
        let mut want = expected();
        want.push(Err((520, LogErrorKind::Truncated { len: 30 })));
        let stats = ReadStats { units: 6, records: 3, rejected: 2, skipped: 1 };
        for size in [1, 7, 104, 200, bytes.len()] {
            let chunks: Vec<&[u8]> = bytes.chunks(size).collect();
            assert_eq!(read(&chunks), (want.clone(), stats), "chunks of {size}");
        }
        assert_eq!(read(&[&[0u8; 3]]).0, [Err((0, LogErrorKind::Truncated { len: 3 }))]);
    }

    #[test]
    fn finish_reports_once_and_the_reader_goes_on() {
        let mut reader = SensorEventReader::default();
        let mut out = Vec::new();
        let mut sink = |r: Result<Record, LogError>| out.push(r);
        reader.finish(&mut sink);
        reader.feed(&[1, 2, 3], &mut sink);
        reader.finish(&mut sink);
        reader.finish(&mut sink);
        reader.feed(&encode(GyroKind::Calibrated, 0, 9, [0.0; 3], [0.0; 3]), &mut sink);
        reader.finish(&mut sink);
        assert_eq!(out.len(), 2);
        assert_eq!(
            out[0],
            Err(LogError { position: Position::Byte(0), kind: LogErrorKind::Truncated { len: 3 } })
        );
        assert_eq!(out[1], Ok(Record::Gyro(GyroSample::new(9, [0.0; 3]), GyroKind::Calibrated)));
        assert_eq!(*reader.stats(), ReadStats { units: 2, records: 1, rejected: 1, skipped: 0 });
    }

    #[test]
    fn values_are_passed_on_as_the_file_has_them() {
        let r = encode(GyroKind::Calibrated, 0, -5, [f32::NAN, f32::INFINITY, -0.0], [0.0; 3]);
        let (out, _) = read(&[&r]);
        let Ok((t, rate, _)) = out[0] else { panic!() };
        assert_eq!(t, -5);
        assert!(rate[0].is_nan() && rate[1] == f64::INFINITY && rate[2].is_sign_negative());
    }

    #[test]
    fn looks_like_wants_the_size_and_a_known_type() {
        let gyro = encode(GyroKind::Calibrated, 0, 0, [0.0; 3], [0.0; 3]);
        assert!(looks_like(&gyro));
        assert!(looks_like(&gyro[..12]));
        assert!(looks_like(&with_type(gyro, 1)));
        assert!(looks_like(&with_type(gyro, 42)));
        assert!(!looks_like(&gyro[..11]));
        assert!(!looks_like(&with_type(gyro, 0)));
        assert!(!looks_like(&with_type(gyro, 43)));
        assert!(!looks_like(&with_type(gyro, -4)));
        assert!(!looks_like(&with_type(gyro, 0x1_0004)));
        let mut big_endian = gyro;
        big_endian[0..4].copy_from_slice(&104i32.to_be_bytes());
        assert!(!looks_like(&big_endian));
        assert!(!looks_like(b"GYROFLOW IMU LOG\n"));
        assert!(!looks_like(b""));
        assert_eq!(detect(&stream()), Some(Format::SensorEvents));
    }
}
