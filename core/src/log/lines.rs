//! The line splitter shared by the text formats: bytes in arbitrary chunks → complete lines,
//! each handed to a format's [`LineParser`], with a bounded buffer for lines that straddle two
//! chunks. A line longer than the buffer is reported once and skipped; the reader goes on.

use super::{DEFAULT_LINE_CAPACITY, LogError, LogErrorKind, Position, ReadStats, Record};

/// One text format's parser of single lines.
pub trait LineParser {
    /// Parses one line: UTF-8 without NUL, its newline and a trailing `\r` removed, not blank.
    /// `Ok(None)` for lines that carry no record (comments, headers already applied).
    fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind>;

    /// Told of a line the reader refused before parsing (too long, NUL, not UTF-8), so that
    /// parsers that number records by line keep counting.
    fn rejected_line(&mut self) {}
}

/// A streaming reader of a line-oriented format with lines of at most `L` bytes.
#[derive(Clone, Debug)]
pub struct TextReader<P, const L: usize = DEFAULT_LINE_CAPACITY> {
    parser: P,
    buf: [u8; L],
    len: usize,
    /// The line being assembled is longer than `L`: its bytes are dropped until its newline.
    overflow: bool,
    /// 1-based number of the line being assembled.
    line: u64,
    stats: ReadStats,
}

impl<P: LineParser, const L: usize> TextReader<P, L> {
    /// A reader at the start of a file.
    pub fn new(parser: P) -> Self {
        const { assert!(L > 0, "a line buffer needs room") };
        Self { parser, buf: [0; L], len: 0, overflow: false, line: 1, stats: ReadStats::default() }
    }

    /// Reads `bytes`, the next part of the file, handing every record or error to `sink`.
    pub fn feed(&mut self, mut bytes: &[u8], sink: &mut impl FnMut(Result<Record, LogError>)) {
        while !bytes.is_empty() {
            let Some(newline) = bytes.iter().position(|&b| b == b'\n') else {
                self.append(bytes);
                return;
            };
            let (line, rest) = bytes.split_at(newline);
            bytes = rest.get(1..).unwrap_or_default();
            if self.len == 0 && !self.overflow {
                // The whole line is in this chunk: parse it in place.
                let n = self.next_line_number();
                self.handle(line, n, sink);
            } else {
                self.append(line);
                self.end_buffered_line(sink);
            }
        }
    }

    /// Ends the file: a last line without a newline is read now.
    pub fn finish(&mut self, sink: &mut impl FnMut(Result<Record, LogError>)) {
        if self.len > 0 || self.overflow {
            self.end_buffered_line(sink);
        }
    }

    /// Lines seen, records produced, lines rejected.
    pub fn stats(&self) -> &ReadStats {
        &self.stats
    }

    /// The format's parser (for state such as a header it has read).
    pub fn parser(&self) -> &P {
        &self.parser
    }

    fn append(&mut self, part: &[u8]) {
        if self.overflow {
            return;
        }
        match self.buf.get_mut(self.len..self.len + part.len()) {
            Some(dst) => {
                dst.copy_from_slice(part);
                self.len += part.len();
            }
            None => self.overflow = true,
        }
    }

    fn end_buffered_line(&mut self, sink: &mut impl FnMut(Result<Record, LogError>)) {
        let n = self.next_line_number();
        if self.overflow {
            self.stats.rejected += 1;
            self.parser.rejected_line();
            sink(Err(LogError {
                position: Position::Line(n),
                kind: LogErrorKind::LineTooLong { limit: L },
            }));
        } else {
            let Self { parser, buf, len, stats, .. } = self;
            let line = buf.get(..*len).unwrap_or_default();
            handle_line(parser, stats, line, n, sink);
        }
        self.len = 0;
        self.overflow = false;
    }

    fn handle(&mut self, line: &[u8], n: u64, sink: &mut impl FnMut(Result<Record, LogError>)) {
        if line.len() > L {
            self.stats.rejected += 1;
            self.parser.rejected_line();
            sink(Err(LogError {
                position: Position::Line(n),
                kind: LogErrorKind::LineTooLong { limit: L },
            }));
            return;
        }
        handle_line(&mut self.parser, &mut self.stats, line, n, sink);
    }

    fn next_line_number(&mut self) -> u64 {
        let n = self.line;
        self.line = self.line.saturating_add(1);
        self.stats.units += 1;
        n
    }
}

fn handle_line<P: LineParser>(
    parser: &mut P,
    stats: &mut ReadStats,
    line: &[u8],
    n: u64,
    sink: &mut impl FnMut(Result<Record, LogError>),
) {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    // A byte-order mark may open the file; it is not part of the first line.
    let line = if n == 1 { line.strip_prefix("\u{feff}".as_bytes()).unwrap_or(line) } else { line };
    let text = if line.contains(&0) { None } else { core::str::from_utf8(line).ok() };
    let result = match text {
        None => {
            parser.rejected_line();
            Err(LogErrorKind::NotText)
        }
        Some(text) if text.trim().is_empty() => Ok(None),
        Some(text) => parser.parse_line(text),
    };
    match result {
        Ok(Some(record)) => {
            stats.records += 1;
            sink(Ok(record));
        }
        Ok(None) => {}
        Err(kind) => {
            stats.rejected += 1;
            sink(Err(LogError { position: Position::Line(n), kind }));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gyro::GyroSample;
    use crate::log::GyroKind;
    use std::vec::Vec;

    /// Lines are integers; "x" is an error; "#" lines carry nothing.
    struct Ints;

    impl LineParser for Ints {
        fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
            if line.starts_with('#') {
                return Ok(None);
            }
            let t = line.trim().parse().map_err(|_| LogErrorKind::BadNumber("t"))?;
            Ok(Some(Record::Gyro(GyroSample::new(t, [0.0; 3]), GyroKind::Calibrated)))
        }
    }

    type Outcome = Result<i64, (u64, LogErrorKind)>;

    fn read<const L: usize>(chunks: &[&[u8]]) -> (Vec<Outcome>, ReadStats) {
        let mut r = TextReader::<_, L>::new(Ints);
        let mut out = Vec::new();
        let mut sink = |x: Result<Record, LogError>| {
            out.push(match x {
                Ok(Record::Gyro(s, _)) => Ok(s.t_ns),
                Ok(_) => unreachable!(),
                Err(e) => Err((
                    match e.position {
                        Position::Line(n) => n,
                        Position::Byte(b) => b,
                    },
                    e.kind,
                )),
            })
        };
        for c in chunks {
            r.feed(c, &mut sink);
        }
        r.finish(&mut sink);
        (out, *r.stats())
    }

    #[test]
    fn lines_split_across_chunks_are_joined() {
        let (out, stats) = read::<16>(&[b"1\n2", b"3\n", b"\r\n", b"#c\n4", b"5"]);
        assert_eq!(out, [Ok(1), Ok(23), Ok(45)]);
        assert_eq!(stats, ReadStats { units: 5, records: 3, rejected: 0, skipped: 0 });
    }

    #[test]
    fn bad_lines_are_reported_with_their_number_and_reading_goes_on() {
        let long = [b'7'; 40];
        let (out, stats) = read::<16>(&[b"1\nx\n", &long, b"\n", b"2\x003\n\xff\n9\r\n"]);
        assert_eq!(
            out,
            [
                Ok(1),
                Err((2, LogErrorKind::BadNumber("t"))),
                Err((3, LogErrorKind::LineTooLong { limit: 16 })),
                Err((4, LogErrorKind::NotText)),
                Err((5, LogErrorKind::NotText)),
                Ok(9),
            ]
        );
        assert_eq!(stats.rejected, 4);
    }

    #[test]
    fn a_long_line_fed_byte_by_byte_is_skipped_once() {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&[b'5'; 100]);
        bytes.extend_from_slice(b"\n6");
        let chunks: Vec<&[u8]> = bytes.chunks(1).collect();
        let (out, _) = read::<8>(&chunks);
        assert_eq!(out, [Err((1, LogErrorKind::LineTooLong { limit: 8 })), Ok(6)]);
    }

    #[test]
    fn a_byte_order_mark_is_dropped_from_the_first_line_only() {
        let (out, _) = read::<16>(&["\u{feff}1\n\u{feff}2\n".as_bytes()]);
        assert_eq!(out, [Ok(1), Err((2, LogErrorKind::BadNumber("t")))]);
    }

    #[test]
    fn an_empty_input_gives_nothing() {
        let (out, stats) = read::<8>(&[]);
        assert!(out.is_empty());
        assert_eq!(stats.units, 0);
    }
}
