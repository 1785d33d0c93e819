//! Flow fields as pictures: the Middlebury colour wheel (Baker et al., "A Database and
//! Evaluation Methodology for Optical Flow"): hue is the direction of motion, saturation its
//! length relative to a maximum, and PNG writing for RGB8 and gray images.

use std::f32::consts::PI;
use std::io;
use std::path::Path;

/// Wheel segments: red→yellow, yellow→green, green→cyan, cyan→blue, blue→magenta, magenta→red.
const SEGMENTS: [usize; 6] = [15, 6, 4, 11, 13, 6];

fn colour_wheel() -> Vec<[f32; 3]> {
    let mut wheel = Vec::new();
    for (seg, &n) in SEGMENTS.iter().enumerate() {
        for i in 0..n {
            let t = i as f32 / n as f32;
            wheel.push(match seg {
                0 => [1.0, t, 0.0],
                1 => [1.0 - t, 1.0, 0.0],
                2 => [0.0, 1.0, t],
                3 => [0.0, 1.0 - t, 1.0],
                4 => [t, 0.0, 1.0],
                _ => [1.0, 0.0, 1.0 - t],
            });
        }
    }
    wheel
}

/// RGB8 picture of a `width × height` field of interleaved `u, v`. Lengths are scaled by
/// `max_len` (px), or by the longest finite vector when `None`; longer vectors are darkened.
/// Non-finite vectors are black.
pub fn flow_to_rgb(data: &[f32], width: usize, height: usize, max_len: Option<f32>) -> Vec<u8> {
    let wheel = colour_wheel();
    let n = wheel.len();
    let longest = data.chunks_exact(2).map(|uv| uv[0].hypot(uv[1])).filter(|l| l.is_finite()).fold(0.0f32, f32::max);
    let max_len = max_len.unwrap_or(longest).max(1e-6);
    let mut rgb = Vec::with_capacity(width * height * 3);
    for uv in data.chunks_exact(2).take(width * height) {
        let (u, v) = (uv[0], uv[1]);
        if !(u.is_finite() && v.is_finite()) {
            rgb.extend_from_slice(&[0, 0, 0]);
            continue;
        }
        let rad = u.hypot(v) / max_len;
        let angle = (-v).atan2(-u) / PI;
        let fk = (angle + 1.0) / 2.0 * (n - 1) as f32;
        let k0 = (fk.floor() as usize).min(n - 1);
        let k1 = (k0 + 1) % n;
        let f = fk - k0 as f32;
        for (c0, c1) in wheel[k0].iter().zip(&wheel[k1]) {
            let col = (1.0 - f) * c0 + f * c1;
            let col = if rad <= 1.0 { 1.0 - rad * (1.0 - col) } else { col * 0.75 };
            rgb.push((255.0 * col).round().clamp(0.0, 255.0) as u8);
        }
    }
    rgb
}

/// Writes an 8-bit PNG with 1 (gray) or 3 (RGB) channels.
pub fn write_png(path: &Path, width: usize, height: usize, channels: usize, data: &[u8]) -> io::Result<()> {
    let colour = match channels {
        1 => png::ColorType::Grayscale,
        3 => png::ColorType::Rgb,
        _ => return Err(io::Error::new(io::ErrorKind::InvalidInput, "PNG needs 1 or 3 channels")),
    };
    let (w, h) = (
        u32::try_from(width).map_err(|_| io::Error::other("PNG too wide"))?,
        u32::try_from(height).map_err(|_| io::Error::other("PNG too tall"))?,
    );
    let file = std::fs::File::create(path)?;
    let mut encoder = png::Encoder::new(io::BufWriter::new(file), w, h);
    encoder.set_color(colour);
    encoder.set_depth(png::BitDepth::Eight);
    // fdeflate's fast mode: several times faster than the default, files a little larger
    // (the synthetic benchmark writes four PNGs per sample).
    encoder.set_compression(png::Compression::Fast);
    let mut writer = encoder.write_header().map_err(io::Error::other)?;
    writer.write_image_data(data).map_err(io::Error::other)?;
    writer.finish().map_err(io::Error::other)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_get_the_wheel_colours() {
        // Unit vectors right, down, left, up, then zero motion.
        let data = [1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0, 0.0, 0.0];
        let rgb = flow_to_rgb(&data, 5, 1, Some(1.0));
        let px = |i: usize| [rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]];
        // Motion to the right (+u) is red; to the left cyan-blue; zero motion white.
        assert_eq!(px(0), [255, 0, 0]);
        let left = px(2);
        assert!(left[0] == 0 && left[2] > 200, "{left:?}");
        assert_eq!(px(4), [255, 255, 255]);
        // Down (+v in image coordinates) and up are on opposite sides of the wheel.
        assert_ne!(px(1), px(3));
    }
}
