//! A slow reference for `gyrofuse_core::log::timestamp::parse`, written from its documented
//! rules and not from its code: the number is kept as a vector of decimal digits (any length)
//! and a power of ten, and rounded digit by digit to nearest, ties to even.

use gyrofuse_core::log::TimestampError;
use gyrofuse_core::log::timestamp::TimeUnit;

/// Power of ten from `unit` to ns.
pub fn ns_power(unit: TimeUnit) -> i64 {
    match unit {
        TimeUnit::Seconds => 9,
        TimeUnit::Millis => 6,
        TimeUnit::Micros => 3,
        TimeUnit::Nanos => 0,
    }
}

/// `text` in `unit` as ns, by the documented grammar:
/// `[ \t]* digits? ('.' digits?)? ([eE] [+-]? digits)? [ \t]*` with at least one mantissa digit,
/// no leading sign and an exponent of at most 9999.
pub fn parse(text: &str, unit: TimeUnit) -> Result<i64, TimestampError> {
    let s = text.trim_matches(|c| c == ' ' || c == '\t').as_bytes();
    let Some(&first) = s.first() else { return Err(TimestampError::Empty) };
    if first == b'+' || first == b'-' {
        return Err(TimestampError::Sign);
    }
    let (mantissa, exponent) = match s.iter().position(|&c| c == b'e' || c == b'E') {
        Some(i) => (&s[..i], Some(&s[i + 1..])),
        None => (s, None),
    };
    let mut digits: Vec<u8> = Vec::new();
    let mut fraction_digits = 0i64;
    let mut point = false;
    for &c in mantissa {
        match c {
            b'0'..=b'9' => {
                digits.push(c - b'0');
                if point {
                    fraction_digits += 1;
                }
            }
            b'.' if !point => point = true,
            _ => return Err(TimestampError::Junk),
        }
    }
    if digits.is_empty() {
        return Err(TimestampError::NoDigits);
    }
    let mut e = 0i64;
    if let Some(x) = exponent {
        let (negative, body) = match x.first() {
            Some(b'-') => (true, &x[1..]),
            Some(b'+') => (false, &x[1..]),
            _ => (false, x),
        };
        for &c in body {
            if !c.is_ascii_digit() {
                return Err(TimestampError::Junk);
            }
            e = e * 10 + i64::from(c - b'0');
            if e > 9999 {
                return Err(TimestampError::Overflow);
            }
        }
        if body.is_empty() {
            return Err(TimestampError::NoDigits);
        }
        if negative {
            e = -e;
        }
    }
    // value = digits · 10^power ns
    let power = e - fraction_digits + ns_power(unit);
    let Some(nz) = digits.iter().position(|&d| d != 0) else { return Ok(0) };
    let digits = &digits[nz..];
    let n = digits.len() as i64;
    let (integer, round_up): (Vec<u8>, bool) = if power >= 0 {
        if n + power > 19 {
            return Err(TimestampError::Overflow);
        }
        let mut v = digits.to_vec();
        v.extend(std::iter::repeat_n(0, power as usize));
        (v, false)
    } else {
        let k = -power; // digits below 1 ns
        let (integer, fraction): (&[u8], Vec<u8>) = if k <= n {
            (&digits[..(n - k) as usize], digits[(n - k) as usize..].to_vec())
        } else {
            // 0.000ddd: the first fraction digit is a 0, so below one half.
            (&[], vec![0])
        };
        let odd = integer.last().is_some_and(|d| d % 2 == 1);
        let up = match fraction[0] {
            0..=4 => false,
            6..=9 => true,
            _ => fraction[1..].iter().any(|&d| d != 0) || odd,
        };
        (integer.to_vec(), up)
    };
    let Some(nz) = integer.iter().position(|&d| d != 0) else {
        return Ok(i64::from(round_up));
    };
    let integer = &integer[nz..];
    if integer.len() > 20 {
        return Err(TimestampError::Overflow);
    }
    let mut v = 0u128;
    for &d in integer {
        v = v * 10 + u128::from(d);
    }
    v += u128::from(round_up);
    i64::try_from(v).map_err(|_| TimestampError::Overflow)
}

#[cfg(test)]
mod tests {
    use super::*;
    use TimeUnit::*;

    #[test]
    fn the_reference_follows_the_documented_examples() {
        assert_eq!(parse("4.328040426741000265e+06", Seconds), Ok(4_328_040_426_741_000));
        assert_eq!(parse("0.0000000015", Seconds), Ok(2));
        assert_eq!(parse("0.0000000025", Seconds), Ok(2));
        assert_eq!(parse("0.00000000250000000000000000000000000000000001", Seconds), Ok(3));
        assert_eq!(parse("9223372036854775807.4", Nanos), Ok(i64::MAX));
        assert_eq!(parse("9223372036854775807.5", Nanos), Err(TimestampError::Overflow));
        assert_eq!(parse("0.5", Nanos), Ok(0));
        assert_eq!(parse("0.51", Nanos), Ok(1));
        assert_eq!(parse("0e99999", Nanos), Err(TimestampError::Overflow));
        assert_eq!(parse("1e5x", Seconds), Err(TimestampError::Junk));
        assert_eq!(parse("ex", Seconds), Err(TimestampError::NoDigits));
        assert_eq!(parse("1e", Seconds), Err(TimestampError::NoDigits));
        assert_eq!(parse(" \t", Seconds), Err(TimestampError::Empty));
    }
}
