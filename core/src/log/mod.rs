//! Streaming readers of recorded gyro logs, without allocation: feed bytes in any chunks, get
//! typed [`Record`]s or [`LogError`]s that carry the line (text) or byte offset (binary) and
//! what was wrong. Memory is bounded by the reader's line buffer `L`; nothing panics on any
//! input, and a bad line costs only that line: the reader goes on with the next.
//!
//! Formats ([`Format`]), each detected from its first bytes by [`detect`] or chosen by name:
//! the camera-HAL dump, the split `gyro.txt` + `framestamp.txt` pair, Gyroflow `.gcsv`,
//! OpenCamera Sensors CSVs, binary `ASensorEvent` records and the gyrofuse recording format
//! (which also has a writer). Timestamps are parsed exactly into i64 ns ([`timestamp`]).
//!
//! Readers report what the file says; they do not judge it. Ordering, duplicates and gaps are
//! the [`crate::GyroHistory`]'s business, so a replay sees the same verdicts as a live feed.

use core::fmt;

use crate::camera::{LensFacing, ReadoutDirection, Rect, RowInstant};
use crate::gyro::GyroSample;

pub mod gcsv;
pub mod hal_dump;
mod lines;
pub mod opencamera;
pub mod recording;
pub mod sensor_event;
pub mod split_text;
pub mod timestamp;

pub use lines::{LineParser, TextReader};
pub use timestamp::TimestampError;

/// Default line buffer: lines up to 4 KiB.
pub const DEFAULT_LINE_CAPACITY: usize = 4096;

/// One frame's capture result as a log gives it; what the log does not say is `None`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameRecord {
    /// Frame number as the log numbers it, if it does.
    pub number: Option<u64>,
    /// `android.sensor.timestamp` (start of exposure of the first row), ns.
    pub timestamp_ns: i64,
    /// `android.sensor.exposureTime`, ns.
    pub exposure_ns: Option<i64>,
    /// `android.sensor.frameDuration`, ns.
    pub frame_duration_ns: Option<i64>,
    /// `android.sensor.rollingShutterSkew`, ns.
    pub rolling_shutter_skew_ns: Option<i64>,
    /// Per-frame `android.lens.intrinsicCalibration` `[fx, fy, cx, cy, s]`.
    pub intrinsics: Option<[f64; 5]>,
}

impl FrameRecord {
    /// A frame known only by its timestamp (ns).
    pub const fn at(timestamp_ns: i64) -> Self {
        Self {
            number: None,
            timestamp_ns,
            exposure_ns: None,
            frame_duration_ns: None,
            rolling_shutter_skew_ns: None,
            intrinsics: None,
        }
    }
}

/// `android.sensor.info.timestampSource`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimestampSource {
    /// `UNKNOWN` (0): camera times are on CLOCK_MONOTONIC, not comparable with the gyro's.
    Unknown,
    /// `REALTIME` (1): camera times are on CLOCK_BOOTTIME, like the gyro's.
    Realtime,
}

/// Which gyroscope a sample came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GyroKind {
    /// `TYPE_GYROSCOPE` (4): bias-compensated.
    Calibrated,
    /// `TYPE_GYROSCOPE_UNCALIBRATED` (16): raw, with the driver's bias estimate beside it.
    Uncalibrated,
}

/// One camera characteristic (or log header value) as a log gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum CameraRecord {
    /// Output stream size, px.
    StreamSize {
        /// Width, px.
        width: u32,
        /// Height, px.
        height: u32,
    },
    /// `android.lens.intrinsicCalibration` `[fx, fy, cx, cy, s]`, pre-correction array pixels.
    IntrinsicCalibration([f64; 5]),
    /// Intrinsics already at the stream size `[fx, fy, cx, cy, s]`, origin at the centre of the
    /// top-left pixel, the stream covering the whole readout (as the authors' profiles).
    StreamIntrinsics([f64; 5]),
    /// Which instant of a row's exposure the gyro is read at.
    RowInstant(RowInstant),
    /// `android.sensor.info.preCorrectionActiveArraySize`.
    PreCorrectionActiveArray(Rect),
    /// `android.sensor.info.activeArraySize`.
    ActiveArray(Rect),
    /// `android.scaler.cropRegion` (active-array coordinates).
    CropRegion(Rect),
    /// `android.sensor.orientation`, degrees.
    SensorOrientation(u32),
    /// `android.lens.facing`.
    LensFacing(LensFacing),
    /// `android.lens.poseRotation` `(x, y, z, w)`.
    PoseRotation([f64; 4]),
    /// `android.lens.distortion` `[k1, k2, k3, k4, k5]`.
    Distortion([f64; 5]),
    /// `android.sensor.info.timestampSource`.
    TimestampSource(TimestampSource),
    /// Rolling-shutter readout time for frames that carry none, ns.
    ReadoutTimeNs(i64),
    /// Readout order of the rows.
    ReadoutDirection(ReadoutDirection),
    /// Gyro clock minus camera clock, ns.
    GyroTimeOffsetNs(i64),
    /// The map from the log's gyro axes to camera axes as a proper rotation, row-major
    /// (`ω_cam = M ω_log`): an explicit device→camera rotation in a recording, or for `.gcsv`
    /// the fixed map from Gyroflow's camera axes (in which its samples are given once the file's
    /// orientation string is applied) to ours.
    AxisMap([[f64; 3]; 3]),
}

/// One item of a log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Record {
    /// A gyro sample (ns, rad/s in the log's axes) and which sensor gave it.
    Gyro(GyroSample, GyroKind),
    /// A frame's capture result.
    Frame(FrameRecord),
    /// A camera characteristic.
    Camera(CameraRecord),
}

/// Where an error is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Position {
    /// 1-based line of a text log.
    Line(u64),
    /// Byte offset of the record in a binary log.
    Byte(u64),
}

impl fmt::Display for Position {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Line(n) => write!(f, "line {n}"),
            Self::Byte(n) => write!(f, "byte {n}"),
        }
    }
}

/// What was wrong with a line or record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum LogErrorKind {
    /// The line is longer than the reader's buffer (`limit` bytes); it was skipped.
    LineTooLong {
        /// The buffer size, bytes.
        limit: usize,
    },
    /// The line holds a NUL byte or is not UTF-8.
    NotText,
    /// The line is not of any kind the format has.
    UnknownLine,
    /// A field is missing.
    MissingField(&'static str),
    /// More fields than the format has.
    ExtraField,
    /// A number field is malformed or out of range.
    BadNumber(&'static str),
    /// A time field is malformed or out of range.
    BadTimestamp(&'static str, TimestampError),
    /// A keyword or enumerated value is not one the format knows.
    BadValue(&'static str),
    /// A header value is malformed (e.g. a `.gcsv` scale that is not a positive number).
    BadHeader(&'static str),
    /// A value repeats an earlier one with other content (e.g. a SOF line).
    Conflict(&'static str),
    /// The file's first line is not this format's (or its version is unsupported).
    BadMagic,
    /// The input ended inside a binary record of `len` bytes.
    Truncated {
        /// Bytes of the incomplete record.
        len: usize,
    },
    /// A binary record's size field is not the format's.
    BadRecordSize,
}

impl fmt::Display for LogErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LineTooLong { limit } => write!(f, "line longer than {limit} bytes, skipped"),
            Self::NotText => f.write_str("line holds a NUL byte or is not UTF-8"),
            Self::UnknownLine => f.write_str("not a line of this format"),
            Self::MissingField(name) => write!(f, "missing field `{name}`"),
            Self::ExtraField => f.write_str("more fields than the format has"),
            Self::BadNumber(name) => write!(f, "field `{name}` is not a valid number"),
            Self::BadTimestamp(name, e) => write!(f, "field `{name}`: {e}"),
            Self::BadValue(name) => write!(f, "field `{name}` has an unknown value"),
            Self::BadHeader(name) => write!(f, "header `{name}` is malformed"),
            Self::Conflict(what) => write!(f, "{what} repeats with other values"),
            Self::BadMagic => {
                f.write_str("not this format's first line, or an unsupported version")
            }
            Self::Truncated { len } => write!(f, "input ends inside a record ({len} bytes)"),
            Self::BadRecordSize => f.write_str("record size field is not the format's"),
        }
    }
}

/// An error with its position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogError {
    /// Where.
    pub position: Position,
    /// What.
    pub kind: LogErrorKind,
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.position, self.kind)
    }
}

impl core::error::Error for LogError {}

/// Counters of a reader.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadStats {
    /// Lines (text) or records (binary) seen, blank lines included.
    pub units: u64,
    /// Records produced.
    pub records: u64,
    /// Lines or records rejected with an error.
    pub rejected: u64,
    /// Binary records of other sensor types, skipped.
    pub skipped: u64,
}

/// What every reader does: take the next bytes of a file, hand out what they hold, and be
/// told when the file ends. Implemented by [`TextReader`] and
/// [`sensor_event::SensorEventReader`], so code can stay generic over the format.
pub trait Reader {
    /// Reads `bytes`, the next part of the file, handing every record or error to `sink`.
    fn feed(&mut self, bytes: &[u8], sink: &mut impl FnMut(Result<Record, LogError>));
    /// Ends the file: what is still buffered is read (or reported as truncated) now.
    fn finish(&mut self, sink: &mut impl FnMut(Result<Record, LogError>));
    /// Counters so far.
    fn stats(&self) -> &ReadStats;
}

impl<P: LineParser, const L: usize> Reader for TextReader<P, L> {
    fn feed(&mut self, bytes: &[u8], sink: &mut impl FnMut(Result<Record, LogError>)) {
        TextReader::feed(self, bytes, sink);
    }
    fn finish(&mut self, sink: &mut impl FnMut(Result<Record, LogError>)) {
        TextReader::finish(self, sink);
    }
    fn stats(&self) -> &ReadStats {
        TextReader::stats(self)
    }
}

impl Reader for sensor_event::SensorEventReader {
    fn feed(&mut self, bytes: &[u8], sink: &mut impl FnMut(Result<Record, LogError>)) {
        sensor_event::SensorEventReader::feed(self, bytes, sink);
    }
    fn finish(&mut self, sink: &mut impl FnMut(Result<Record, LogError>)) {
        sensor_event::SensorEventReader::finish(self, sink);
    }
    fn stats(&self) -> &ReadStats {
        sensor_event::SensorEventReader::stats(self)
    }
}

/// The supported formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Camera-HAL dump (`SOF …` and `frameid:… gyro:…` lines, µs).
    HalDump,
    /// `gyro.txt`: `wx,wy,wz,t` per line, t in seconds.
    GyroTxt,
    /// `framestamp.txt`: one frame start time per line, seconds.
    FramestampTxt,
    /// Gyroflow `.gcsv`.
    Gcsv,
    /// OpenCamera Sensors `*_gyro.csv`: `x,y,z,timestamp_ns`.
    OpenCameraGyro,
    /// OpenCamera Sensors `*_timestamps.csv`: frame timestamps, ns.
    OpenCameraTimestamps,
    /// Binary `ASensorEvent` / `sensors_event_t` records, 104 bytes, little-endian.
    SensorEvents,
    /// The gyrofuse recording format.
    Recording,
}

impl Format {
    /// Every format, in detection order.
    pub const ALL: [Format; 8] = [
        Format::Recording,
        Format::Gcsv,
        Format::HalDump,
        Format::SensorEvents,
        Format::OpenCameraGyro,
        Format::GyroTxt,
        Format::OpenCameraTimestamps,
        Format::FramestampTxt,
    ];

    /// The format's name on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::HalDump => "hal-dump",
            Self::GyroTxt => "gyro-txt",
            Self::FramestampTxt => "framestamp-txt",
            Self::Gcsv => "gcsv",
            Self::OpenCameraGyro => "opencamera-gyro",
            Self::OpenCameraTimestamps => "opencamera-timestamps",
            Self::SensorEvents => "sensor-events",
            Self::Recording => "gyrofuse-recording",
        }
    }

    /// The format called `name` (see [`Format::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }
}

/// Guesses the format from the first bytes of a file (a few hundred bytes are plenty).
pub fn detect(prefix: &[u8]) -> Option<Format> {
    if sensor_event::looks_like(prefix) {
        return Some(Format::SensorEvents);
    }
    let text = match core::str::from_utf8(prefix) {
        Ok(t) => t,
        // A prefix may end inside a multi-byte character.
        Err(e) => core::str::from_utf8(prefix.get(..e.valid_up_to())?).ok()?,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // No format gyrofuse reads starts a data line with `#`: those are a recording's comments.
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#'));
    let mut first = lines.next()?;
    if first.starts_with(recording::MAGIC) {
        return Some(Format::Recording);
    }
    if first.starts_with("GYROFLOW IMU LOG") || first.starts_with("CAMERA IMU LOG") {
        return Some(Format::Gcsv);
    }
    if first.starts_with("SOF") || first.starts_with("frameid:") {
        return Some(Format::HalDump);
    }
    let is_name =
        |f: &str| f.trim().chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    if first.split(',').all(is_name) {
        // A CSV column header (`x,y,z,timestamp`, `timestamp`): the data row below tells.
        first = lines.next()?;
    }
    let fields: heapless::Vec<&str, 8> = first.split(',').map(str::trim).take(8).collect();
    let integer = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let time = |s: &str| timestamp::Decimal::parse(s).is_ok();
    let rates = |r: &[&str]| r.iter().all(|v| v.parse::<f64>().is_ok());
    match fields.as_slice() {
        [x, y, z, t] if rates(&[x, y, z]) && integer(t) => Some(Format::OpenCameraGyro),
        [x, y, z, t] if rates(&[x, y, z]) && time(t) => Some(Format::GyroTxt),
        [t] if integer(t) => Some(Format::OpenCameraTimestamps),
        [t] if time(t) => Some(Format::FramestampTxt),
        _ => None,
    }
}

/// Test helper of the format modules: a whole text through a [`TextReader`], positions
/// flattened to line numbers.
#[cfg(test)]
pub(crate) fn read_text<P: LineParser>(
    parser: P,
    text: &str,
) -> std::vec::Vec<Result<Record, (u64, LogErrorKind)>> {
    let mut reader: TextReader<P> = TextReader::new(parser);
    let mut out = std::vec::Vec::new();
    let mut sink = |r: Result<Record, LogError>| {
        out.push(r.map_err(|e| match e.position {
            Position::Line(n) | Position::Byte(n) => (n, e.kind),
        }))
    };
    reader.feed(text.as_bytes(), &mut sink);
    reader.finish(&mut sink);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_format_is_detected_from_its_first_bytes() {
        let cases: [(&[u8], Format); 11] = [
            (b"gyrofuse-recording 1\ngyro 1 0 0 0\n", Format::Recording),
            (b"GYROFLOW IMU LOG\nversion,1.3\n", Format::Gcsv),
            ("\u{feff}CAMERA IMU LOG\n".as_bytes(), Format::Gcsv),
            (b"SOF  4328040426246,  frameNum :1 exp time 0.005248\n", Format::HalDump),
            (
                b"frameid:1 gyro:0 x 0.003973 y 0.038338 z 0.014778 ts 4328040426741\n",
                Format::HalDump,
            ),
            (b"3.97e-03,3.83e-02,1.47e-02,4.328040426741000265e+06\n", Format::GyroTxt),
            (b"4.328040426246000454e+06\n4.3e6\n", Format::FramestampTxt),
            (b"x,y,z,timestamp\n0.1,0.2,0.3,4328040426741000\n", Format::OpenCameraGyro),
            (b"4328040426246000\n", Format::OpenCameraTimestamps),
            (b"timestamp (ns)\n132408620000000\n", Format::OpenCameraTimestamps),
            (b"# converted\ngyrofuse-recording 1\n", Format::Recording),
        ];
        for (bytes, format) in cases {
            assert_eq!(detect(bytes), Some(format), "{:?}", core::str::from_utf8(bytes));
        }
        let event = sensor_event::encode(GyroKind::Calibrated, 1, 5, [0.0; 3], [0.0; 3]);
        assert_eq!(detect(&event), Some(Format::SensorEvents));
        assert_eq!(detect(b""), None);
        assert_eq!(detect(b"a,b\n"), None);
        assert_eq!(detect(b"1,2\n"), None);
        assert_eq!(detect(b"# a profile\nname = \"cam\"\n"), None);
        assert_eq!(detect(b"a,b,c,1\n"), None);
    }

    #[test]
    fn formats_are_named() {
        for f in Format::ALL {
            assert_eq!(Format::from_name(f.name()), Some(f));
        }
        assert_eq!(Format::from_name("jpeg"), None);
    }
}
