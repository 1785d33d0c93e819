//! Reader of the camera-HAL gyro dump of the Mi CC9 recording (`gyro_dump.txt`): two kinds of
//! line, times in integer µs (converted exactly to ns), exposure in decimal seconds (converted
//! exactly, never through f64).
//!
//! ```text
//! SOF  4328040426246,  frameNum :1 exp time 0.005248
//! frameid:1 gyro:0 x 0.003973 y 0.038338 z 0.014778 ts 4328040426741
//! ```
//!
//! Samples come back in file order, repeats included (the dump lists a sample under each frame
//! whose window holds it; [`gyrofuse_core::GyroHistory`] drops the exact duplicates). SOF lines
//! appear twice; a repeat with other values is an error.

use std::collections::BTreeMap;
use std::fmt;

use gyrofuse_core::GyroSample;

/// A frame as the dump records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRecord {
    /// 1-based frame number (`frameNum`).
    pub number: u64,
    /// Start of frame (first row), ns.
    pub timestamp_ns: i64,
    /// Exposure time, ns.
    pub exposure_ns: i64,
}

/// Everything in a dump.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HalDump {
    /// Gyro samples in file order (repeats included).
    pub gyro: Vec<GyroSample>,
    /// Frames by number, each once.
    pub frames: Vec<FrameRecord>,
    /// SOF lines that repeated an earlier one exactly.
    pub repeated_sof_lines: usize,
}

/// A line that is not what the format says.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DumpError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub what: String,
}

impl fmt::Display for DumpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.what)
    }
}

impl std::error::Error for DumpError {}

/// Whether `text` looks like a HAL dump (its first non-empty line starts with `SOF` or
/// `frameid:`).
pub fn looks_like_hal_dump(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .is_some_and(|l| l.starts_with("SOF") || l.starts_with("frameid:"))
}

/// Parses a whole dump.
pub fn parse(text: &str) -> Result<HalDump, DumpError> {
    let mut dump = HalDump::default();
    let mut frames: BTreeMap<u64, FrameRecord> = BTreeMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let err = |what: String| DumpError { line, what };
        let tokens: Vec<&str> = raw.split_whitespace().collect();
        match tokens.first() {
            None => continue,
            Some(&"SOF") => {
                let frame = parse_sof(&tokens).map_err(err)?;
                match frames.get(&frame.number) {
                    Some(held) if *held == frame => dump.repeated_sof_lines += 1,
                    Some(held) => {
                        return Err(err(format!(
                            "frame {} repeats with other values ({} µs vs {} µs)",
                            frame.number,
                            frame.timestamp_ns / 1000,
                            held.timestamp_ns / 1000
                        )));
                    }
                    None => {
                        frames.insert(frame.number, frame);
                    }
                }
            }
            Some(t) if t.starts_with("frameid:") => dump.gyro.push(parse_gyro(&tokens).map_err(err)?),
            Some(t) => return Err(err(format!("unknown line kind {t:?}"))),
        }
    }
    dump.frames = frames.into_values().collect();
    Ok(dump)
}

/// `SOF <µs>, frameNum :<n> exp time <s>`
fn parse_sof(t: &[&str]) -> Result<FrameRecord, String> {
    let [_, ts, key_frame, num, key_exp, key_time, exp] = t else {
        return Err(format!("SOF line needs 7 fields, has {}", t.len()));
    };
    if *key_frame != "frameNum" || *key_exp != "exp" || *key_time != "time" {
        return Err("SOF line is not `SOF <µs>, frameNum :<n> exp time <s>`".into());
    }
    let ts = ts.strip_suffix(',').ok_or("SOF time must end with ','")?;
    let number = num.strip_prefix(':').ok_or("frameNum must be written ':<n>'")?;
    Ok(FrameRecord {
        number: number.parse().map_err(|_| format!("bad frame number {number:?}"))?,
        timestamp_ns: micros_to_ns(ts)?,
        exposure_ns: decimal_seconds_to_ns(exp).ok_or_else(|| format!("bad exposure time {exp:?}"))?,
    })
}

/// `frameid:<n> gyro:<i> x <rad/s> y <rad/s> z <rad/s> ts <µs>`
fn parse_gyro(t: &[&str]) -> Result<GyroSample, String> {
    let [_, _, kx, x, ky, y, kz, z, kts, ts] = t else {
        return Err(format!("gyro line needs 10 fields, has {}", t.len()));
    };
    if (*kx, *ky, *kz, *kts) != ("x", "y", "z", "ts") {
        return Err("gyro line is not `frameid:<n> gyro:<i> x <> y <> z <> ts <µs>`".into());
    }
    let rate = |s: &str| s.parse::<f64>().map_err(|_| format!("bad rate {s:?}"));
    Ok(GyroSample::new(micros_to_ns(ts)?, [rate(x)?, rate(y)?, rate(z)?]))
}

fn micros_to_ns(s: &str) -> Result<i64, String> {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("bad µs timestamp {s:?}"));
    }
    s.parse::<i64>()
        .ok()
        .and_then(|us| us.checked_mul(1000))
        .ok_or_else(|| format!("µs timestamp {s:?} overflows i64 ns"))
}

/// Decimal seconds (`[digits][.digits]`, no sign, no exponent) to ns exactly; digits past the
/// ninth decimal round half up. `None` for anything else or on overflow.
pub fn decimal_seconds_to_ns(s: &str) -> Option<i64> {
    let (int, frac) = s.split_once('.').unwrap_or((s, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    if !int.bytes().chain(frac.bytes()).all(|b| b.is_ascii_digit()) {
        return None;
    }
    let whole: i64 = if int.is_empty() { 0 } else { int.parse().ok()? };
    let mut ns: i64 = 0;
    for (i, b) in frac.bytes().enumerate() {
        let d = i64::from(b - b'0');
        if i < 9 {
            ns += d * 10i64.pow(8 - i as u32);
        } else {
            if d >= 5 {
                ns += 1;
            }
            break;
        }
    }
    whole.checked_mul(1_000_000_000)?.checked_add(ns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_line_kinds_parse_exactly() {
        let text = "SOF  4328040426246,  frameNum :1 exp time 0.005248\n\
                    SOF  4328040426246,  frameNum :1 exp time 0.005248\n\
                    frameid:1 gyro:0 x 0.003973 y 0.038338 z 0.014778 ts 4328040426741\n";
        let d = parse(text).unwrap();
        assert_eq!(d.frames, [FrameRecord { number: 1, timestamp_ns: 4_328_040_426_246_000, exposure_ns: 5_248_000 }]);
        assert_eq!(d.repeated_sof_lines, 1);
        assert_eq!(d.gyro, [GyroSample::new(4_328_040_426_741_000, [0.003973, 0.038338, 0.014778])]);
    }

    #[test]
    fn decimal_seconds_are_exact() {
        assert_eq!(decimal_seconds_to_ns("0.005248"), Some(5_248_000));
        assert_eq!(decimal_seconds_to_ns("12"), Some(12_000_000_000));
        assert_eq!(decimal_seconds_to_ns(".5"), Some(500_000_000));
        assert_eq!(decimal_seconds_to_ns("0.0000000015"), Some(2));
        assert_eq!(decimal_seconds_to_ns("0.0000000014"), Some(1));
        for bad in ["", ".", "-1", "1e3", "1.2.3", "abc", "99999999999999999999"] {
            assert_eq!(decimal_seconds_to_ns(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn bad_lines_name_their_line_number() {
        let text = "SOF  1,  frameNum :1 exp time 0.005\nframeid:1 gyro:0 x 0.1 y oops z 0.1 ts 5\n";
        let e = parse(text).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.what.contains("oops"));
        let conflicting = "SOF  1,  frameNum :1 exp time 0.005\nSOF  2,  frameNum :1 exp time 0.005\n";
        assert_eq!(parse(conflicting).unwrap_err().line, 2);
        assert!(parse("hello\n").is_err());
        assert!(parse("frameid:1 gyro:0 x 0.1 y 0.1 z 0.1 ts -5\n").is_err());
    }
}
