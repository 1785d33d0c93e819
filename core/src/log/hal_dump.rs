//! The camera-HAL gyro dump of the Mi CC9 recording (`gyro_dump.txt`): two kinds of line,
//! times in integer µs, exposure in decimal seconds.
//!
//! ```text
//! SOF  4328040426246,  frameNum :1 exp time 0.005248
//! frameid:1 gyro:0 x 0.003973 y 0.038338 z 0.014778 ts 4328040426741
//! ```
//!
//! Every line is one record: a SOF line a [`FrameRecord`] (number, start of frame = first row,
//! exposure), a gyro line a sample in device axes. The dump repeats both (each SOF line twice, a
//! gyro sample under every frame whose window holds it); the reader passes the repeats on and
//! the history drops exact duplicates, so the counts match a live feed.

use super::timestamp::{self, TimeUnit};
use super::{FrameRecord, GyroKind, LineParser, LogErrorKind, Record};
use crate::gyro::GyroSample;

/// Parser of HAL-dump lines.
#[derive(Clone, Copy, Debug, Default)]
pub struct HalDumpParser;

impl LineParser for HalDumpParser {
    fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
        let mut fields = line.split_ascii_whitespace();
        match fields.next() {
            Some("SOF") => parse_sof(fields).map(|f| Some(Record::Frame(f))),
            Some(first) => match first.strip_prefix("frameid:") {
                Some(_) => parse_gyro(fields).map(|s| Some(Record::Gyro(s, GyroKind::Calibrated))),
                None => Err(LogErrorKind::UnknownLine),
            },
            None => Ok(None),
        }
    }
}

/// `SOF <µs>, frameNum :<n> exp time <s>` after the `SOF`.
fn parse_sof<'a>(mut f: impl Iterator<Item = &'a str>) -> Result<FrameRecord, LogErrorKind> {
    let ts = f.next().ok_or(LogErrorKind::MissingField("SOF time"))?;
    let ts = ts.strip_suffix(',').ok_or(LogErrorKind::BadValue("SOF time"))?;
    let timestamp_ns = timestamp::parse(ts, TimeUnit::Micros)
        .map_err(|e| LogErrorKind::BadTimestamp("SOF time", e))?;
    expect(f.next(), "frameNum")?;
    let number = f.next().ok_or(LogErrorKind::MissingField("frameNum"))?;
    let number = number.strip_prefix(':').ok_or(LogErrorKind::BadValue("frameNum"))?;
    let number: u64 = number.parse().map_err(|_| LogErrorKind::BadNumber("frameNum"))?;
    expect(f.next(), "exp")?;
    expect(f.next(), "time")?;
    let exp = f.next().ok_or(LogErrorKind::MissingField("exp time"))?;
    let exposure_ns = timestamp::parse(exp, TimeUnit::Seconds)
        .map_err(|e| LogErrorKind::BadTimestamp("exp time", e))?;
    if f.next().is_some() {
        return Err(LogErrorKind::ExtraField);
    }
    Ok(FrameRecord {
        number: Some(number),
        exposure_ns: Some(exposure_ns),
        ..FrameRecord::at(timestamp_ns)
    })
}

/// `gyro:<i> x <rad/s> y <rad/s> z <rad/s> ts <µs>` after the `frameid:<n>`.
fn parse_gyro<'a>(mut f: impl Iterator<Item = &'a str>) -> Result<GyroSample, LogErrorKind> {
    let index = f.next().ok_or(LogErrorKind::MissingField("gyro"))?;
    if !index.starts_with("gyro:") {
        return Err(LogErrorKind::BadValue("gyro"));
    }
    let mut rate = [0.0f64; 3];
    for (key, slot) in ["x", "y", "z"].into_iter().zip(rate.iter_mut()) {
        expect(f.next(), key)?;
        let v = f.next().ok_or(LogErrorKind::MissingField(key))?;
        *slot = v.parse().map_err(|_| LogErrorKind::BadNumber(key))?;
    }
    expect(f.next(), "ts")?;
    let ts = f.next().ok_or(LogErrorKind::MissingField("ts"))?;
    let t_ns =
        timestamp::parse(ts, TimeUnit::Micros).map_err(|e| LogErrorKind::BadTimestamp("ts", e))?;
    if f.next().is_some() {
        return Err(LogErrorKind::ExtraField);
    }
    Ok(GyroSample::new(t_ns, rate))
}

fn expect(token: Option<&str>, key: &'static str) -> Result<(), LogErrorKind> {
    match token {
        Some(t) if t == key => Ok(()),
        Some(_) => Err(LogErrorKind::BadValue(key)),
        None => Err(LogErrorKind::MissingField(key)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::TimestampError;

    fn parse(line: &str) -> Result<Option<Record>, LogErrorKind> {
        HalDumpParser.parse_line(line)
    }

    #[test]
    fn both_line_kinds_parse_exactly() {
        let sof = parse("SOF  4328040426246,  frameNum :1 exp time 0.005248").unwrap().unwrap();
        let expected = FrameRecord {
            number: Some(1),
            exposure_ns: Some(5_248_000),
            ..FrameRecord::at(4_328_040_426_246_000)
        };
        assert_eq!(sof, Record::Frame(expected));
        let gyro = parse("frameid:1 gyro:0 x 0.003973 y 0.038338 z 0.014778 ts 4328040426741")
            .unwrap()
            .unwrap();
        let sample = GyroSample::new(4_328_040_426_741_000, [0.003973, 0.038338, 0.014778]);
        assert_eq!(gyro, Record::Gyro(sample, GyroKind::Calibrated));
    }

    #[test]
    fn malformed_lines_say_what_is_wrong() {
        assert_eq!(parse("hello"), Err(LogErrorKind::UnknownLine));
        assert_eq!(
            parse("SOF 12 frameNum :1 exp time 0.1"),
            Err(LogErrorKind::BadValue("SOF time"))
        );
        assert_eq!(
            parse("SOF 12, frameNum :x exp time 0.1"),
            Err(LogErrorKind::BadNumber("frameNum"))
        );
        assert_eq!(
            parse("SOF -12, frameNum :1 exp time 0.1"),
            Err(LogErrorKind::BadTimestamp("SOF time", TimestampError::Sign))
        );
        assert_eq!(
            parse("SOF 12, frameNum :1 exp time"),
            Err(LogErrorKind::MissingField("exp time"))
        );
        assert_eq!(parse("SOF 12, frameNum :1 exp time 0.1 extra"), Err(LogErrorKind::ExtraField));
        assert_eq!(
            parse("frameid:1 gyro:0 x 0.1 y oops z 0.1 ts 5"),
            Err(LogErrorKind::BadNumber("y"))
        );
        assert_eq!(
            parse("frameid:1 gyro:0 x 0.1 y 0.1 z 0.1"),
            Err(LogErrorKind::MissingField("ts"))
        );
        assert_eq!(
            parse("frameid:1 gyro:0 x 0.1 y 0.1 z 0.1 ts 99999999999999999999"),
            Err(LogErrorKind::BadTimestamp("ts", TimestampError::Overflow))
        );
    }
}
