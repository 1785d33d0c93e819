//! Middlebury `.flo` optical-flow files: the f32 magic 202021.25, i32 width, i32 height, then
//! row-major interleaved `u, v` f32, all little-endian.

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

/// Reads a `.flo` file into (width, height, interleaved u, v).
pub fn read(bytes: &[u8]) -> Result<(usize, usize, Vec<f32>), String> {
    let word = |i: usize| -> Result<[u8; 4], String> {
        bytes.get(i..i + 4).and_then(|b| b.try_into().ok()).ok_or_else(|| "truncated .flo header".to_string())
    };
    if f32::from_le_bytes(word(0)?) != MAGIC {
        return Err("not a .flo file (bad magic)".into());
    }
    let (w, h) = (i32::from_le_bytes(word(4)?), i32::from_le_bytes(word(8)?));
    let (w, h) =
        (usize::try_from(w).map_err(|_| "negative width")?, usize::try_from(h).map_err(|_| "negative height")?);
    let body = &bytes[12..];
    if body.len() != w * h * 8 {
        return Err(format!(".flo body holds {} bytes, {}x{} needs {}", body.len(), w, h, w * h * 8));
    }
    let data = body.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    Ok((w, h, data))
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
        assert!(super::read(&bytes[..20]).is_err());
    }
}
