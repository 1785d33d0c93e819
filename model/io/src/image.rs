//! Image files: 8-bit PNG and baseline JPEG decoded to bytes, PNG written, and the numbered
//! frames of a folder.

use std::collections::BTreeMap;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

use crate::file::{FileError, read_file};

/// A decoded 8-bit image, rows top to bottom, channels interleaved.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// 1 gray, 2 gray+alpha, 3 RGB, 4 RGBA.
    pub channels: usize,
    /// `width · height · channels` bytes.
    pub data: Vec<u8>,
}

impl Image {
    /// The pixels as RGB8 (gray repeated, alpha dropped); `None` for gray+alpha.
    pub fn into_rgb8(self) -> Option<Vec<u8>> {
        match self.channels {
            3 => Some(self.data),
            4 => Some(self.data.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect()),
            1 => Some(self.data.iter().flat_map(|v| [*v; 3]).collect()),
            _ => None,
        }
    }
}

/// Why an image file could not be read or written.
#[derive(Debug)]
#[non_exhaustive]
pub enum ImageError {
    /// The file could not be read or created.
    File(FileError),
    /// The bytes are not a valid PNG or JPEG.
    Malformed {
        /// The file.
        path: PathBuf,
        /// The decoder's or encoder's words.
        reason: String,
    },
    /// A valid image of a kind this reader does not take (16-bit, indexed, CMYK, ...), or a
    /// write of a channel count PNG writing does not take.
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What kind it is.
        what: String,
    },
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::File(e) => write!(f, "{e}"),
            Self::Malformed { path, reason } => write!(f, "{}: {reason}", path.display()),
            Self::Unsupported { path, what } => {
                write!(f, "{}: {what} is not supported", path.display())
            }
        }
    }
}

impl std::error::Error for ImageError {}

impl From<FileError> for ImageError {
    fn from(e: FileError) -> Self {
        Self::File(e)
    }
}

fn malformed(path: &Path, reason: impl fmt::Display) -> ImageError {
    ImageError::Malformed { path: path.to_path_buf(), reason: reason.to_string() }
}

fn unsupported(path: &Path, what: impl fmt::Display) -> ImageError {
    ImageError::Unsupported { path: path.to_path_buf(), what: what.to_string() }
}

/// Decodes an 8-bit PNG or a baseline JPEG, told apart by their first bytes.
pub fn read_image(path: &Path) -> Result<Image, ImageError> {
    let bytes = read_file(path)?;
    if bytes.starts_with(b"\x89PNG") { decode_png(path, &bytes) } else { decode_jpeg(path, &bytes) }
}

/// Decodes an 8-bit PNG.
pub fn read_png(path: &Path) -> Result<Image, ImageError> {
    decode_png(path, &read_file(path)?)
}

/// Decodes a PNG or JPEG to RGB8: (width, height, pixels).
pub fn read_rgb8(path: &Path) -> Result<(usize, usize, Vec<u8>), ImageError> {
    let image = read_image(path)?;
    let (w, h) = (image.width, image.height);
    let rgb = image.into_rgb8().ok_or_else(|| unsupported(path, "a gray+alpha image"))?;
    Ok((w, h, rgb))
}

fn decode_png(path: &Path, bytes: &[u8]) -> Result<Image, ImageError> {
    let decoder = png::Decoder::new(io::Cursor::new(bytes));
    let mut reader =
        decoder.read_info().map_err(|e| malformed(path, format!("malformed PNG: {e}")))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| unsupported(path, "a PNG too large for memory"))?;
    let mut buf = vec![0; size];
    let info =
        reader.next_frame(&mut buf).map_err(|e| malformed(path, format!("malformed PNG: {e}")))?;
    if info.bit_depth != png::BitDepth::Eight {
        return Err(unsupported(
            path,
            format!("a PNG of bit depth {:?} (8 expected)", info.bit_depth),
        ));
    }
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err(unsupported(path, "an indexed-colour PNG")),
    };
    buf.truncate(info.buffer_size());
    Ok(Image { width: info.width as usize, height: info.height as usize, channels, data: buf })
}

fn decode_jpeg(path: &Path, bytes: &[u8]) -> Result<Image, ImageError> {
    let mut decoder = jpeg_decoder::Decoder::new(io::Cursor::new(bytes));
    let data = decoder.decode().map_err(|e| malformed(path, format!("malformed JPEG: {e}")))?;
    let info = decoder.info().ok_or_else(|| malformed(path, "no JPEG header"))?;
    let channels = match info.pixel_format {
        jpeg_decoder::PixelFormat::RGB24 => 3,
        jpeg_decoder::PixelFormat::L8 => 1,
        other => return Err(unsupported(path, format!("a JPEG of pixel format {other:?}"))),
    };
    Ok(Image { width: usize::from(info.width), height: usize::from(info.height), channels, data })
}

/// Writes an 8-bit PNG with 1 (gray) or 3 (RGB) channels.
pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    channels: usize,
    data: &[u8],
) -> Result<(), ImageError> {
    let colour = match channels {
        1 => png::ColorType::Grayscale,
        3 => png::ColorType::Rgb,
        n => return Err(unsupported(path, format!("writing a PNG of {n} channels (1 or 3)"))),
    };
    let (Ok(w), Ok(h)) = (u32::try_from(width), u32::try_from(height)) else {
        return Err(unsupported(path, format!("a {width}×{height} PNG")));
    };
    let file = std::fs::File::create(path).map_err(|e| FileError::new(path, e))?;
    let mut encoder = png::Encoder::new(io::BufWriter::new(file), w, h);
    encoder.set_color(colour);
    encoder.set_depth(png::BitDepth::Eight);
    // fdeflate's fast mode: several times faster than the default, files a little larger
    // (the synthetic benchmark writes four PNGs per sample).
    encoder.set_compression(png::Compression::Fast);
    let encode = |e: png::EncodingError| match e {
        png::EncodingError::IoError(e) => ImageError::File(FileError::new(path, e)),
        other => malformed(path, other),
    };
    let mut writer = encoder.write_header().map_err(encode)?;
    writer.write_image_data(data).map_err(encode)?;
    writer.finish().map_err(encode)
}

/// The `.png`, `.jpg` and `.jpeg` files of `dir` (any case), sorted by name.
pub fn image_files(dir: &Path) -> Result<Vec<PathBuf>, FileError> {
    let entries = std::fs::read_dir(dir).map_err(|e| FileError::new(dir, e))?;
    let mut paths: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let ext = p.extension().and_then(|x| x.to_str()).unwrap_or("").to_ascii_lowercase();
            matches!(ext.as_str(), "jpg" | "jpeg" | "png")
        })
        .collect();
    paths.sort();
    Ok(paths)
}

/// The frames of a folder by number: the trailing digits of each [`image_files`] name's stem
/// (`RE_frame-100.jpg` is frame 100).
pub fn frame_files(dir: &Path) -> Result<BTreeMap<u64, PathBuf>, FileError> {
    let mut frames = BTreeMap::new();
    for path in image_files(dir)? {
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else { continue };
        let digits = stem.len() - stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        if let Ok(n) = stem[stem.len() - digits..].parse::<u64>() {
            frames.insert(n, path);
        }
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("gyrofuse-io-image-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_written_png_reads_back_and_bad_files_are_typed_errors() {
        let dir = scratch("png");
        let path = dir.join("a.png");
        let rgb: Vec<u8> = (0..4 * 3 * 3).map(|i| i as u8 * 7).collect();
        write_png(&path, 4, 3, 3, &rgb).unwrap();
        assert_eq!(
            read_image(&path).unwrap(),
            Image { width: 4, height: 3, channels: 3, data: rgb.clone() }
        );
        assert_eq!(read_rgb8(&path).unwrap(), (4, 3, rgb));
        assert!(matches!(write_png(&path, 1, 1, 2, &[0, 0]), Err(ImageError::Unsupported { .. })));
        std::fs::write(dir.join("bad.jpg"), b"not an image").unwrap();
        assert!(matches!(read_image(&dir.join("bad.jpg")), Err(ImageError::Malformed { .. })));
        assert!(matches!(read_image(&dir.join("missing.png")), Err(ImageError::File(_))));
        std::fs::write(dir.join("frame-7.png"), b"").unwrap();
        std::fs::write(dir.join("notes.txt"), b"").unwrap();
        let frames = frame_files(&dir).unwrap();
        assert_eq!(frames.keys().copied().collect::<Vec<_>>(), [7]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
