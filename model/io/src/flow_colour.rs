//! Flow fields as pictures: the Middlebury colour wheel (Baker et al., "A Database and
//! Evaluation Methodology for Optical Flow"): hue is the direction of motion, saturation its
//! length relative to a maximum. [`crate::image::write_png`] writes the picture.

use std::f32::consts::PI;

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
    let longest = data
        .chunks_exact(2)
        .map(|uv| uv[0].hypot(uv[1]))
        .filter(|l| l.is_finite())
        .fold(0.0f32, f32::max);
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
