//! The CSV files of OpenCamera Sensors (`MobileRoboticsSkoltech/OpenCamera-Sensors`), recorded
//! beside a video:
//! - `{video}gyro.csv`: `x,y,z,timestamp` per row: rad/s about the Android device axes (x right,
//!   y up, z out of the screen, counter-clockwise positive) and `SensorEvent.timestamp` in
//!   integer ns on CLOCK_BOOTTIME. The app records `TYPE_GYROSCOPE`, so samples are
//!   [`GyroKind::Calibrated`]. Read by [`GyroCsvParser`].
//! - `{video}_timestamps.csv`: one frame timestamp (`android.sensor.timestamp`, ns) per row, in
//!   frame order. Read by [`TimestampsCsvParser`]; row `n` is frame `n`, counting from 1.
//!
//! The app writes no header row (Gyroflow's reader, `AdrianEddy/telemetry-parser`
//! `src/phone_apps/opencamera_sensors.rs`, relies on the files holding only numbers), but
//! spreadsheet round trips add one: a first line whose fields all start with a letter (such as
//! `x,y,z,timestamp` or `timestamp (ns)`) is skipped, at the first line only; later it is a bad
//! row. A UTF-8 byte-order mark before the first line is ignored. Times go through
//! [`timestamp::parse`] in ns: unsigned decimals, so a sign is refused.
//!
//! Refusals: too few fields [`LogErrorKind::MissingField`], too many
//! [`LogErrorKind::ExtraField`], a bad rate [`LogErrorKind::BadNumber`], a bad time
//! [`LogErrorKind::BadTimestamp`]. Non-finite rates (`nan`, `inf`) are passed on: the
//! [`crate::GyroHistory`] rejects them.
//!
//! ```
//! use gyrofuse_core::log::opencamera::{GyroCsvParser, TimestampsCsvParser};
//! use gyrofuse_core::log::{Record, TextReader};
//!
//! let mut gyro: TextReader<GyroCsvParser> = TextReader::new(GyroCsvParser::new());
//! let mut out = Vec::new();
//! gyro.feed(b"0.01,-0.02,0.5,132408617146000\n", &mut |r| out.push(r));
//! let Ok(Record::Gyro(s, _)) = out[0] else { panic!() };
//! assert_eq!((s.t_ns, s.rate), (132_408_617_146_000, [0.01, -0.02, 0.5]));
//!
//! let mut frames: TextReader<TimestampsCsvParser> = TextReader::new(TimestampsCsvParser::new());
//! let mut out = Vec::new();
//! frames.feed(b"132408620000000\n132408653333333\n", &mut |r| out.push(r));
//! let Ok(Record::Frame(f)) = out[1] else { panic!() };
//! assert_eq!((f.number, f.timestamp_ns), (Some(2), 132_408_653_333_333));
//! ```

use super::timestamp::{self, TimeUnit};
use super::{FrameRecord, GyroKind, LineParser, LogErrorKind, Record};
use crate::gyro::GyroSample;

/// Parser of `{video}gyro.csv` rows: `x,y,z,timestamp_ns`.
#[derive(Clone, Copy, Debug, Default)]
pub struct GyroCsvParser {
    started: bool,
}

impl GyroCsvParser {
    /// A parser at the start of a file.
    pub const fn new() -> Self {
        Self { started: false }
    }
}

impl LineParser for GyroCsvParser {
    fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
        let Some(line) = first_line(&mut self.started, line) else { return Ok(None) };
        let mut fields = line.split(',').map(str::trim);
        let mut rate = [0.0f64; 3];
        for (name, slot) in ["x", "y", "z"].into_iter().zip(rate.iter_mut()) {
            let text = fields.next().ok_or(LogErrorKind::MissingField(name))?;
            *slot = text.parse().map_err(|_| LogErrorKind::BadNumber(name))?;
        }
        let t = fields.next().ok_or(LogErrorKind::MissingField("timestamp"))?;
        let t_ns = timestamp::parse(t, TimeUnit::Nanos)
            .map_err(|e| LogErrorKind::BadTimestamp("timestamp", e))?;
        if fields.next().is_some() {
            return Err(LogErrorKind::ExtraField);
        }
        Ok(Some(Record::Gyro(GyroSample::new(t_ns, rate), GyroKind::Calibrated)))
    }
}

/// Parser of `{video}_timestamps.csv` rows: one frame timestamp in ns.
///
/// Frame numbers count the data rows from 1, rejected ones included, so that a damaged row
/// does not renumber the frames after it.
#[derive(Clone, Copy, Debug, Default)]
pub struct TimestampsCsvParser {
    started: bool,
    rows: u64,
}

impl TimestampsCsvParser {
    /// A parser at the start of a file.
    pub const fn new() -> Self {
        Self { started: false, rows: 0 }
    }
}

impl LineParser for TimestampsCsvParser {
    fn rejected_line(&mut self) {
        // A refused line is a data row that keeps its number (and is no header).
        self.started = true;
        self.rows = self.rows.saturating_add(1);
    }

    fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
        let Some(line) = first_line(&mut self.started, line) else { return Ok(None) };
        self.rows = self.rows.saturating_add(1);
        let mut fields = line.split(',');
        let t = fields.next().unwrap_or_default();
        let t_ns = timestamp::parse(t, TimeUnit::Nanos)
            .map_err(|e| LogErrorKind::BadTimestamp("timestamp", e))?;
        if fields.next().is_some() {
            return Err(LogErrorKind::ExtraField);
        }
        Ok(Some(Record::Frame(FrameRecord { number: Some(self.rows), ..FrameRecord::at(t_ns) })))
    }
}

/// `line` without a byte-order mark on the first line, or `None` for a header row there.
fn first_line<'a>(started: &mut bool, line: &'a str) -> Option<&'a str> {
    if *started {
        return Some(line);
    }
    *started = true;
    let line = line.strip_prefix('\u{feff}').unwrap_or(line);
    let is_name = |f: &str| f.trim().starts_with(|c: char| c.is_ascii_alphabetic());
    if line.split(',').all(is_name) { None } else { Some(line) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::TimestampError;
    use std::vec::Vec;

    fn read<P: LineParser>(parser: P, text: &str) -> Vec<Result<Record, (u64, LogErrorKind)>> {
        crate::log::read_text(parser, text)
    }

    fn gyro(t_ns: i64, rate: [f64; 3]) -> Result<Record, (u64, LogErrorKind)> {
        Ok(Record::Gyro(GyroSample::new(t_ns, rate), GyroKind::Calibrated))
    }

    fn frame(n: u64, t_ns: i64) -> Result<Record, (u64, LogErrorKind)> {
        Ok(Record::Frame(FrameRecord { number: Some(n), ..FrameRecord::at(t_ns) }))
    }

    #[test]
    fn gyro_rows_parse_exactly() {
        let text = "-0.0010652645,0.0021305289,0.0,132408617146000\r\n 1e-3 , -2 , +3 , 7 \n";
        assert_eq!(
            read(GyroCsvParser::new(), text),
            [
                gyro(132_408_617_146_000, [-0.0010652645, 0.0021305289, 0.0]),
                gyro(7, [0.001, -2.0, 3.0])
            ]
        );
        let out = read(GyroCsvParser::new(), "nan,inf,-inf,9223372036854775807\n");
        let Ok(Record::Gyro(s, _)) = out[0] else { panic!() };
        assert!(s.rate[0].is_nan() && s.rate[1].is_infinite() && s.t_ns == i64::MAX);
    }

    #[test]
    fn one_header_row_is_skipped_at_the_first_line_only() {
        for header in
            ["x,y,z,timestamp", "X-data, Y-data, Z-data, timestamp (ns)", "\u{feff}x,y,z,t", "gyro"]
        {
            let out = read(GyroCsvParser::new(), &std::format!("{header}\n1,2,3,4\n"));
            assert_eq!(out, [gyro(4, [1.0, 2.0, 3.0])], "{header:?}");
        }
        // Blank lines are not lines to the parser: the header may follow them.
        assert_eq!(
            read(GyroCsvParser::new(), "\n\nx,y,z,t\n1,2,3,4\n"),
            [gyro(4, [1.0, 2.0, 3.0])]
        );
        // A byte-order mark before a data row.
        assert_eq!(read(GyroCsvParser::new(), "\u{feff}1,2,3,4\n"), [gyro(4, [1.0, 2.0, 3.0])]);
        // The first line is data when one field is a number (nan is a name, the time is not).
        assert_eq!(
            read(GyroCsvParser::new(), "nan,y,z,4\n")[0],
            Err((1, LogErrorKind::BadNumber("y")))
        );
        assert_eq!(
            read(GyroCsvParser::new(), "1,2,3,4\nx,y,z,timestamp\n"),
            [gyro(4, [1.0, 2.0, 3.0]), Err((2, LogErrorKind::BadNumber("x")))]
        );
        assert_eq!(
            read(GyroCsvParser::new(), "x,y,z,t\nx,y,z,t\n"),
            [Err((2, LogErrorKind::BadNumber("x")))],
            "a second header row is a bad row"
        );
    }

    #[test]
    fn malformed_gyro_rows_say_what_is_wrong() {
        use LogErrorKind::*;
        let cases = [
            ("1,2,3", MissingField("timestamp")),
            ("1,2", MissingField("z")),
            ("1", MissingField("y")),
            ("1,2,3,4,5", ExtraField),
            ("1,2,3,4,", ExtraField),
            ("a1,2,3,4", BadNumber("x")),
            ("1,,3,4", BadNumber("y")),
            ("1,2,0x3,4", BadNumber("z")),
            ("1,2,3,-4", BadTimestamp("timestamp", TimestampError::Sign)),
            ("1,2,3,", BadTimestamp("timestamp", TimestampError::Empty)),
            ("1,2,3,4ns", BadTimestamp("timestamp", TimestampError::Junk)),
            ("1,2,3,9223372036854775808", BadTimestamp("timestamp", TimestampError::Overflow)),
        ];
        for (row, kind) in cases {
            let mut p = GyroCsvParser::new();
            assert_eq!(
                p.parse_line("0,0,0,0"),
                Ok(Some(Record::Gyro(GyroSample::new(0, [0.0; 3]), GyroKind::Calibrated)))
            );
            assert_eq!(p.parse_line(row), Err(kind), "{row:?}");
        }
    }

    #[test]
    fn frame_rows_are_numbered_from_1() {
        let out = read(
            TimestampsCsvParser::new(),
            "timestamp\n132408620000000\r\n 132408653333333 \n\n5e3\n",
        );
        assert_eq!(
            out,
            [frame(1, 132_408_620_000_000), frame(2, 132_408_653_333_333), frame(3, 5_000)]
        );
        assert_eq!(read(TimestampsCsvParser::new(), "\u{feff}10\n"), [frame(1, 10)]);
        assert_eq!(
            read(TimestampsCsvParser::new(), "\u{feff}frame_timestamp_ns\n10\n"),
            [frame(1, 10)]
        );
    }

    #[test]
    fn malformed_frame_rows_keep_their_number() {
        let out = read(TimestampsCsvParser::new(), "10\n-20\n30,40\nabc\n\n 1e99 \n50\n");
        assert_eq!(
            out,
            [
                frame(1, 10),
                Err((2, LogErrorKind::BadTimestamp("timestamp", TimestampError::Sign))),
                Err((3, LogErrorKind::ExtraField)),
                Err((4, LogErrorKind::BadTimestamp("timestamp", TimestampError::Junk))),
                Err((6, LogErrorKind::BadTimestamp("timestamp", TimestampError::Overflow))),
                frame(6, 50),
            ]
        );
        assert_eq!(
            read(TimestampsCsvParser::new(), "10\ntimestamp\n"),
            [frame(1, 10), Err((2, LogErrorKind::BadTimestamp("timestamp", TimestampError::Junk)))]
        );
        assert_eq!(
            read(TimestampsCsvParser::new(), ",\n")[0],
            Err((1, LogErrorKind::BadTimestamp("timestamp", TimestampError::Empty)))
        );
    }
}
