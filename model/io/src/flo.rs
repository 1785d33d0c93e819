//! Middlebury `.flo` optical-flow files: the f32 magic 202021.25, i32 width, i32 height, then
//! row-major interleaved `u, v` f32, all little-endian.

use std::fmt;
use std::io::{self, Write};

/// The f32 tag at the start of every `.flo` file.
pub const MAGIC: f32 = 202021.25;

/// Writes a `width × height` field of interleaved `u, v` (`data.len() == 2·width·height`).
pub fn write(out: &mut impl Write, width: usize, height: usize, data: &[f32]) -> io::Result<()> {
    let bad = |m| io::Error::new(io::ErrorKind::InvalidInput, m);
    if data.len() != 2 * width * height {
        return Err(bad("flow data length is not 2·width·height"));
    }
    let w = i32::try_from(width).map_err(|_| bad("width too large for .flo"))?;
    let h = i32::try_from(height).map_err(|_| bad("height too large for .flo"))?;
    out.write_all(&MAGIC.to_le_bytes())?;
    out.write_all(&w.to_le_bytes())?;
    out.write_all(&h.to_le_bytes())?;
    let mut bytes = Vec::with_capacity(data.len() * 4);
    for v in data {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    out.write_all(&bytes)
}

/// Why bytes are not a `.flo` file.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FloError {
    /// Fewer than the 12 bytes of the header.
    TruncatedHeader,
    /// The first 4 bytes are not [`MAGIC`].
    BadMagic,
    /// The header's width or height is negative.
    NegativeSize,
    /// The body is not `8·width·height` bytes.
    BodyLength {
        /// The header's width.
        width: usize,
        /// The header's height.
        height: usize,
        /// The body's length in bytes.
        bytes: usize,
    },
}

impl fmt::Display for FloError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TruncatedHeader => f.write_str("truncated .flo header"),
            Self::BadMagic => f.write_str("not a .flo file (bad magic)"),
            Self::NegativeSize => f.write_str(".flo header has a negative width or height"),
            Self::BodyLength { width, height, bytes } => {
                write!(
                    f,
                    ".flo body holds {bytes} bytes, {width}x{height} needs {}",
                    width * height * 8
                )
            }
        }
    }
}

impl std::error::Error for FloError {}

/// Reads a `.flo` file into (width, height, interleaved u, v).
pub fn read(bytes: &[u8]) -> Result<(usize, usize, Vec<f32>), FloError> {
    let word = |i: usize| -> Result<[u8; 4], FloError> {
        bytes.get(i..i + 4).and_then(|b| b.try_into().ok()).ok_or(FloError::TruncatedHeader)
    };
    if f32::from_le_bytes(word(0)?) != MAGIC {
        return Err(FloError::BadMagic);
    }
    let (w, h) = (i32::from_le_bytes(word(4)?), i32::from_le_bytes(word(8)?));
    let (width, height) = (
        usize::try_from(w).map_err(|_| FloError::NegativeSize)?,
        usize::try_from(h).map_err(|_| FloError::NegativeSize)?,
    );
    let body = &bytes[12..];
    if Some(body.len()) != width.checked_mul(height).and_then(|n| n.checked_mul(8)) {
        return Err(FloError::BodyLength { width, height, bytes: body.len() });
    }
    let data = body.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    Ok((width, height, data))
}

#[cfg(test)]
mod tests {
    #[test]
    fn write_then_read_round_trips() {
        let data: Vec<f32> = (0..2 * 3 * 2).map(|i| i as f32 * 0.25).collect();
        let mut bytes = Vec::new();
        super::write(&mut bytes, 3, 2, &data).unwrap();
        assert_eq!(bytes.len(), 12 + data.len() * 4);
        assert_eq!(super::read(&bytes).unwrap(), (3, 2, data));
        assert!(matches!(
            super::read(&bytes[..20]),
            Err(super::FloError::BodyLength { width: 3, height: 2, bytes: 8 })
        ));
        assert_eq!(super::read(&bytes[..8]), Err(super::FloError::TruncatedHeader));
        bytes[0] ^= 1;
        assert_eq!(super::read(&bytes), Err(super::FloError::BadMagic));
    }
}
