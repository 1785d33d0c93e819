//! NumPy `.npy` (format 1.0) for little-endian float64 C-order arrays: written for
//! `gyrofuse homographies`, read for parity tests against the authors' arrays.

use std::fmt;
use std::io::{self, Write};

/// A float64 array and its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyF64 {
    /// Dimensions, outermost first.
    pub shape: Vec<usize>,
    /// Elements in C (row-major) order.
    pub data: Vec<f64>,
}

/// Why bytes are not a `.npy` this reader takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum NpyError {
    /// The file does not start with `\x93NUMPY`.
    MissingMagic,
    /// A format version other than 1, 2 or 3.
    UnsupportedVersion,
    /// The header is cut short or is not text.
    MalformedHeader,
    /// The elements are not little-endian float64.
    NotFloat64,
    /// The array is in Fortran order.
    FortranOrder,
    /// The header's shape is missing or not a tuple of sizes.
    BadShape,
    /// The data is not the shape's element count of 8 bytes.
    DataLength,
}

impl fmt::Display for NpyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::MissingMagic => "bad .npy: missing magic",
            Self::UnsupportedVersion => "bad .npy: unsupported version",
            Self::MalformedHeader => "bad .npy: truncated or non-text header",
            Self::NotFloat64 => "bad .npy: only little-endian float64 is supported",
            Self::FortranOrder => "bad .npy: Fortran order is not supported",
            Self::BadShape => "bad .npy: no shape or a malformed one",
            Self::DataLength => "bad .npy: data length does not match the shape",
        })
    }
}

impl std::error::Error for NpyError {}

/// Writes `data` with `shape` as `<f8`, C order. `data.len()` must be the shape's product.
pub fn write_f64(out: &mut impl Write, shape: &[usize], data: &[f64]) -> io::Result<()> {
    if shape.iter().product::<usize>() != data.len() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "npy shape does not match the data length",
        ));
    }
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let shape_text = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_text}, }}");
    // Magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    out.write_all(b"\x93NUMPY\x01\x00")?;
    out.write_all(&(header.len() as u16).to_le_bytes())?;
    out.write_all(header.as_bytes())?;
    for v in data {
        out.write_all(&v.to_le_bytes())?;
    }
    Ok(())
}

/// Reads a `<f8` C-order array (format 1.0 or 2.0).
pub fn read_f64(bytes: &[u8]) -> Result<NpyF64, NpyError> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(NpyError::MissingMagic);
    }
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => {
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
        _ => return Err(NpyError::UnsupportedVersion),
    };
    let header = bytes.get(start..start + header_len).ok_or(NpyError::MalformedHeader)?;
    let header = std::str::from_utf8(header).map_err(|_| NpyError::MalformedHeader)?;
    if !header.contains("'descr': '<f8'") {
        return Err(NpyError::NotFloat64);
    }
    if header.contains("'fortran_order': True") {
        return Err(NpyError::FortranOrder);
    }
    let shape_text = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split_once('(').map(|(_, r)| r))
        .and_then(|s| s.split_once(')').map(|(l, _)| l))
        .ok_or(NpyError::BadShape)?;
    let shape = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>().map_err(|_| NpyError::BadShape))
        .collect::<Result<Vec<_>, _>>()?;
    let count = shape.iter().try_fold(8usize, |n, d| n.checked_mul(*d));
    let body = &bytes[start + header_len..];
    if Some(body.len()) != count {
        return Err(NpyError::DataLength);
    }
    let data =
        body.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect();
    Ok(NpyF64 { shape, data })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_then_read_round_trips() {
        let data: Vec<f64> = (0..24).map(|i| i as f64 * 0.5 - 3.0).collect();
        let mut bytes = Vec::new();
        write_f64(&mut bytes, &[2, 3, 4], &data).unwrap();
        assert_eq!((bytes.len() - data.len() * 8) % 64, 0, "header is 64-byte aligned");
        let back = read_f64(&bytes).unwrap();
        assert_eq!(back, NpyF64 { shape: vec![2, 3, 4], data });
    }

    #[test]
    fn malformed_files_are_refused() {
        assert_eq!(read_f64(b"not numpy"), Err(NpyError::MissingMagic));
        let mut bytes = Vec::new();
        write_f64(&mut bytes, &[3], &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!(read_f64(&bytes[..bytes.len() - 1]), Err(NpyError::DataLength));
        assert!(write_f64(&mut Vec::new(), &[2], &[1.0]).is_err());
    }
}
