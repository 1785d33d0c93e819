//! The split text pair of the authors' recordings: `gyro.txt` (`wx,wy,wz,t` per line, rad/s and
//! seconds, written as `%.18e`) and `framestamp.txt` (one frame start time per line, seconds;
//! the N-th non-blank line is frame N, counting from 1). Times are parsed exactly
//! ([`super::timestamp`]), so the
//! pair agrees with the HAL dump it was made from to the nanosecond.

use super::timestamp::{self, TimeUnit};
use super::{FrameRecord, GyroKind, LineParser, LogErrorKind, Record};
use crate::gyro::GyroSample;

/// Parser of `gyro.txt` lines.
#[derive(Clone, Copy, Debug, Default)]
pub struct GyroTxtParser;

impl LineParser for GyroTxtParser {
    fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
        let mut f = line.split(',').map(str::trim);
        let mut rate = [0.0f64; 3];
        for (name, slot) in ["wx", "wy", "wz"].into_iter().zip(rate.iter_mut()) {
            let v = f.next().ok_or(LogErrorKind::MissingField(name))?;
            *slot = v.parse().map_err(|_| LogErrorKind::BadNumber(name))?;
        }
        let t = f.next().ok_or(LogErrorKind::MissingField("t"))?;
        let t_ns = timestamp::parse(t, TimeUnit::Seconds)
            .map_err(|e| LogErrorKind::BadTimestamp("t", e))?;
        if f.next().is_some() {
            return Err(LogErrorKind::ExtraField);
        }
        Ok(Some(Record::Gyro(GyroSample::new(t_ns, rate), GyroKind::Calibrated)))
    }
}

/// Parser of `framestamp.txt` lines: frame N is the N-th non-blank line, counted from 1, a
/// rejected line included (so one damaged line does not renumber the frames after it; the
/// OpenCamera reader counts the same way).
#[derive(Clone, Copy, Debug, Default)]
pub struct FramestampTxtParser {
    lines: u64,
}

impl LineParser for FramestampTxtParser {
    fn rejected_line(&mut self) {
        self.lines += 1;
    }

    fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
        self.lines += 1;
        let t_ns = timestamp::parse(line, TimeUnit::Seconds)
            .map_err(|e| LogErrorKind::BadTimestamp("t", e))?;
        Ok(Some(Record::Frame(FrameRecord { number: Some(self.lines), ..FrameRecord::at(t_ns) })))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_authors_lines_parse_to_the_dump_s_values() {
        let line = "3.972999999999999969e-03,3.833799999999999708e-02,1.477799999999999947e-02,4.328040426741000265e+06";
        let Ok(Some(Record::Gyro(s, _))) = GyroTxtParser.parse_line(line) else { panic!() };
        assert_eq!(s, GyroSample::new(4_328_040_426_741_000, [0.003973, 0.038338, 0.014778]));
        let mut frames = FramestampTxtParser::default();
        let Ok(Some(Record::Frame(f))) = frames.parse_line("4.328040426246000454e+06") else {
            panic!()
        };
        assert_eq!((f.number, f.timestamp_ns), (Some(1), 4_328_040_426_246_000));
        let Ok(Some(Record::Frame(f))) = frames.parse_line("4.328040459559000097e+06") else {
            panic!()
        };
        assert_eq!(f.number, Some(2));
    }

    #[test]
    fn lines_the_reader_refuses_keep_their_frame_number() {
        use crate::log::{LogError, TextReader};
        let mut reader = TextReader::<_, 64>::new(FramestampTxtParser::default());
        let mut numbers = std::vec::Vec::new();
        let mut sink = |r: Result<Record, LogError>| {
            if let Ok(Record::Frame(f)) = r {
                numbers.push(f.number);
            }
        };
        reader.feed(b"1.0\n2\xff.0\n3\x00\n4.0\n", &mut sink);
        reader.finish(&mut sink);
        assert_eq!(numbers, [Some(1), Some(4)]);
    }

    #[test]
    fn malformed_lines_are_refused() {
        assert_eq!(GyroTxtParser.parse_line("1,2,3"), Err(LogErrorKind::MissingField("t")));
        assert_eq!(GyroTxtParser.parse_line("1,2,3,4,5"), Err(LogErrorKind::ExtraField));
        assert_eq!(GyroTxtParser.parse_line("1,x,3,4"), Err(LogErrorKind::BadNumber("wy")));
        assert!(matches!(
            GyroTxtParser.parse_line("1,2,3,-4"),
            Err(LogErrorKind::BadTimestamp("t", _))
        ));
        let mut frames = FramestampTxtParser::default();
        assert!(frames.parse_line("abc").is_err());
        let Ok(Some(Record::Frame(f))) = frames.parse_line("1.5") else { panic!() };
        assert_eq!(f.number, Some(2), "the damaged line keeps its number");
    }
}
