//! Exact time parsing: decimal text → i64 nanoseconds, never through floating point.
//!
//! Accepted: unsigned decimal numbers with an optional fraction and an optional exponent —
//! `4328040426741` (integer), `0.005248`, `.5`, `5.`, `4.328040426741000265e+06`, `1E-3`. The value
//! is read in a unit (`s`, `ms`, `µs`, `ns`) and converted to ns exactly; digits below 1 ns
//! **round to nearest, ties to even** (the rule of IEEE 754 and of NumPy's `round`), taking every
//! digit into account, however many there are.
//!
//! Refused, each with its own [`TimestampError`]: empty fields, a leading sign (times and
//! durations on these clocks are never negative; offsets are parsed as plain signed integers
//! elsewhere), any other character, a missing digit, an exponent beyond ±9999 or a value
//! beyond `i64::MAX` ns.

use core::fmt;

/// Why a time field was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TimestampError {
    /// Nothing (or only spaces) to parse.
    Empty,
    /// A leading `+` or `-`.
    Sign,
    /// No digit in the mantissa, or none after `e`.
    NoDigits,
    /// A character that is not part of a decimal number.
    Junk,
    /// The value is beyond `i64::MAX` ns (or the exponent beyond ±9999).
    Overflow,
}

impl fmt::Display for TimestampError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Empty => "empty time",
            Self::Sign => "a time must not carry a sign",
            Self::NoDigits => "a time needs digits",
            Self::Junk => "not a decimal time",
            Self::Overflow => "time out of the i64 nanosecond range",
        })
    }
}

impl core::error::Error for TimestampError {}

/// The unit a time field is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds.
    Seconds,
    /// Milliseconds.
    Millis,
    /// Microseconds.
    Micros,
    /// Nanoseconds.
    Nanos,
}

impl TimeUnit {
    /// Power of ten from this unit to ns.
    const fn ns_exponent(self) -> i32 {
        match self {
            Self::Seconds => 9,
            Self::Millis => 6,
            Self::Micros => 3,
            Self::Nanos => 0,
        }
    }
}

/// Significant digits kept exactly; further digits only count for rounding.
const KEPT_DIGITS: u32 = 36;
/// Significant digits the two factors of [`Decimal::times`] may hold together, so that the
/// product fits a u128 (< 3.4e38).
const PRODUCT_DIGITS: u32 = 38;

/// Decimal digits of `m` (0 has none).
fn digits(mut m: u128) -> u32 {
    let mut n = 0;
    while m > 0 {
        m /= 10;
        n += 1;
    }
    n
}

/// An unsigned decimal number `mantissa · 10^exponent`, exact to [`KEPT_DIGITS`] significant
/// digits, with a flag for a dropped non-zero tail (which only ever matters for rounding).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decimal {
    mantissa: u128,
    exponent: i64,
    sticky: bool,
}

impl Decimal {
    /// Parses an unsigned decimal (surrounding spaces and tabs ignored): digits, an optional
    /// point and fraction, an optional exponent `e±digits` (at most 9999).
    pub fn parse(text: &str) -> Result<Self, TimestampError> {
        let s = text.trim_matches(|c: char| c == ' ' || c == '\t').as_bytes();
        let (&first, _) = s.split_first().ok_or(TimestampError::Empty)?;
        if first == b'+' || first == b'-' {
            return Err(TimestampError::Sign);
        }
        let mut d = Decimal { mantissa: 0, exponent: 0, sticky: false };
        let mut kept = 0u32;
        let mut digits = 0usize;
        let mut seen_point = false;
        let mut i = 0usize;
        while let Some(&b) = s.get(i) {
            match b {
                b'0'..=b'9' => {
                    digits += 1;
                    let digit = u128::from(b - b'0');
                    if kept < KEPT_DIGITS {
                        if d.mantissa != 0 || digit != 0 {
                            kept += 1;
                        }
                        d.mantissa = d.mantissa * 10 + digit;
                        if seen_point {
                            d.exponent -= 1;
                        }
                    } else {
                        d.sticky |= digit != 0;
                        if !seen_point {
                            d.exponent += 1;
                        }
                    }
                }
                b'.' if !seen_point => seen_point = true,
                b'e' | b'E' => break,
                _ => return Err(TimestampError::Junk),
            }
            i += 1;
        }
        if digits == 0 {
            return Err(TimestampError::NoDigits);
        }
        if s.get(i).is_some() {
            i += 1;
            let negative = match s.get(i) {
                Some(b'-') => {
                    i += 1;
                    true
                }
                Some(b'+') => {
                    i += 1;
                    false
                }
                _ => false,
            };
            let (mut exponent, mut exp_digits) = (0i64, 0);
            while let Some(&b) = s.get(i) {
                if !b.is_ascii_digit() {
                    return Err(TimestampError::Junk);
                }
                exponent = exponent * 10 + i64::from(b - b'0');
                if exponent > 9999 {
                    return Err(TimestampError::Overflow);
                }
                exp_digits += 1;
                i += 1;
            }
            if exp_digits == 0 {
                return Err(TimestampError::NoDigits);
            }
            d.exponent += if negative { -exponent } else { exponent };
        }
        Ok(d)
    }

    /// Whether the number is exactly zero.
    pub fn is_zero(&self) -> bool {
        self.mantissa == 0 && !self.sticky
    }

    /// The product, exact when the two factors have at most 38 significant digits together
    /// (any time with a scale); beyond that the longer factor is cut and its tail rounds as a
    /// sticky digit, which is only exact where the tail falls below 1 ns.
    pub fn times(&self, other: &Decimal) -> Decimal {
        let (mut a, mut b) = (*self, *other);
        while digits(a.mantissa) + digits(b.mantissa) > PRODUCT_DIGITS {
            let longer = if digits(a.mantissa) >= digits(b.mantissa) { &mut a } else { &mut b };
            *longer = longer.truncated(digits(longer.mantissa) - 1);
        }
        Decimal {
            mantissa: a.mantissa * b.mantissa,
            exponent: a.exponent + b.exponent,
            sticky: (a.sticky && b.mantissa != 0) || (b.sticky && a.mantissa != 0),
        }
    }

    /// The value in `unit` as i64 ns, rounded to nearest, ties to even.
    pub fn to_ns(&self, unit: TimeUnit) -> Result<i64, TimestampError> {
        to_ns(self.mantissa, self.sticky, self.exponent + i64::from(unit.ns_exponent()))
    }

    fn truncated(&self, keep: u32) -> Decimal {
        let mut d = *self;
        while d.mantissa >= 10u128.pow(keep) {
            d.sticky |= !d.mantissa.is_multiple_of(10);
            d.mantissa /= 10;
            d.exponent += 1;
        }
        d
    }
}

/// Parses `text` (surrounding spaces ignored) written in `unit` into ns.
pub fn parse(text: &str, unit: TimeUnit) -> Result<i64, TimestampError> {
    Decimal::parse(text)?.to_ns(unit)
}

/// `mantissa · 10^power` (plus a dropped non-zero tail when `sticky`) rounded to an i64.
fn to_ns(mantissa: u128, sticky: bool, power: i64) -> Result<i64, TimestampError> {
    if mantissa == 0 {
        // Only a dropped tail can make it non-zero, and such a tail is below 1 here.
        return Ok(0);
    }
    let value = if power >= 0 {
        let mut v = mantissa;
        for _ in 0..power {
            v = v
                .checked_mul(10)
                .filter(|v| *v <= i64::MAX as u128)
                .ok_or(TimestampError::Overflow)?;
        }
        if v > i64::MAX as u128 {
            return Err(TimestampError::Overflow);
        }
        v
    } else {
        let shift = power.unsigned_abs();
        if shift > 38 {
            // mantissa < 10^36 <= 10^shift / 100: far below one half.
            return Ok(0);
        }
        let divisor = 10u128.pow(shift as u32);
        let (q, r) = (mantissa / divisor, mantissa % divisor);
        let twice = r * 2; // r < 10^38 < u128::MAX / 2
        let round_up = twice > divisor || (twice == divisor && (sticky || q % 2 == 1));
        q + u128::from(round_up)
    };
    i64::try_from(value).map_err(|_| TimestampError::Overflow)
}

#[cfg(test)]
mod tests {
    use super::*;
    use TimeUnit::*;

    #[test]
    fn the_real_files_parse_to_the_dump_s_nanoseconds() {
        // gyro.txt writes the dump's µs divided by 1e6 as %.18e of the nearest f64.
        assert_eq!(parse("4.328040426741000265e+06", Seconds), Ok(4_328_040_426_741_000));
        assert_eq!(parse("4.328040429166999646e+06", Seconds), Ok(4_328_040_429_167_000));
        assert_eq!(parse("4328040426741", Micros), Ok(4_328_040_426_741_000));
        assert_eq!(parse("0.005248", Seconds), Ok(5_248_000));
    }

    #[test]
    fn every_notation_and_unit() {
        assert_eq!(parse("12", Seconds), Ok(12_000_000_000));
        assert_eq!(parse(".5", Seconds), Ok(500_000_000));
        assert_eq!(parse("5.", Seconds), Ok(5_000_000_000));
        assert_eq!(parse("1E-3", Seconds), Ok(1_000_000));
        assert_eq!(parse("2.5e2", Millis), Ok(250_000_000));
        assert_eq!(parse(" 7 ", Nanos), Ok(7));
        assert_eq!(parse("000000000000000000000000000000000000000042", Nanos), Ok(42));
        assert_eq!(parse("9223372036854775807", Nanos), Ok(i64::MAX));
        assert_eq!(parse("9.223372036854775807e18", Nanos), Ok(i64::MAX));
    }

    #[test]
    fn digits_below_a_nanosecond_round_to_nearest_ties_to_even() {
        assert_eq!(parse("0.0000000014", Seconds), Ok(1));
        assert_eq!(parse("0.0000000016", Seconds), Ok(2));
        assert_eq!(parse("0.0000000015", Seconds), Ok(2), "tie to even");
        assert_eq!(parse("0.0000000025", Seconds), Ok(2), "tie to even");
        assert_eq!(
            parse("0.00000000250000000000000000000000000000000001", Seconds),
            Ok(3),
            "past the tie"
        );
        assert_eq!(parse("0.5", Nanos), Ok(0));
        assert_eq!(parse("1.5", Nanos), Ok(2));
        assert_eq!(parse("1e-400", Seconds), Ok(0));
        assert_eq!(parse("1e-50", Seconds), Ok(0));
    }

    #[test]
    fn products_of_decimals_are_exact() {
        // A .gcsv time of 1234567 with tscale 0.001 is 1234.567 s.
        let t = Decimal::parse("1234567").unwrap().times(&Decimal::parse("0.001").unwrap());
        assert_eq!(t.to_ns(Seconds), Ok(1_234_567_000_000));
        let t = Decimal::parse("3.3333333333333333333333")
            .unwrap()
            .times(&Decimal::parse("3").unwrap());
        assert_eq!(t.to_ns(Seconds), Ok(10_000_000_000));
        assert!(Decimal::parse("0.000").unwrap().is_zero());
        // 21 significant digits times a one-digit scale: nothing is cut, the tail rounds.
        let t =
            Decimal::parse("1234567890.12345678951").unwrap().times(&Decimal::parse("1").unwrap());
        assert_eq!(t.to_ns(Seconds), Ok(1_234_567_890_123_456_790));
    }

    #[test]
    fn bad_fields_get_their_own_error() {
        assert_eq!(parse("", Seconds), Err(TimestampError::Empty));
        assert_eq!(parse("  ", Seconds), Err(TimestampError::Empty));
        assert_eq!(parse("-1", Seconds), Err(TimestampError::Sign));
        assert_eq!(parse("+1", Seconds), Err(TimestampError::Sign));
        assert_eq!(parse(".", Seconds), Err(TimestampError::NoDigits));
        assert_eq!(parse("1e", Seconds), Err(TimestampError::NoDigits));
        assert_eq!(parse("e5", Seconds), Err(TimestampError::NoDigits));
        assert_eq!(parse("1.2.3", Seconds), Err(TimestampError::Junk));
        assert_eq!(parse("12abc", Seconds), Err(TimestampError::Junk));
        assert_eq!(parse("0x10", Seconds), Err(TimestampError::Junk));
        assert_eq!(parse("1e5x", Seconds), Err(TimestampError::Junk));
        assert_eq!(parse("nan", Seconds), Err(TimestampError::Junk));
        assert_eq!(parse("9223372036854775808", Nanos), Err(TimestampError::Overflow));
        assert_eq!(parse("1e10", Seconds), Err(TimestampError::Overflow));
        assert_eq!(parse("1e99999", Seconds), Err(TimestampError::Overflow));
    }
}
