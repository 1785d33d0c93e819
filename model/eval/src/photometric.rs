//! Photometric scores of an alignment: PSNR and an absolute-difference heat map of two RGB8
//! images of the same size.

/// PSNR (dB, peak 255) of two interleaved RGB8 images of `width × height` over the pixels at
/// least `margin` px from every border (where an alignment has no border effects). Infinite for
/// identical images; NaN when the margin leaves no pixel.
pub fn psnr_rgb8(a: &[u8], b: &[u8], width: usize, height: usize, margin: usize) -> f64 {
    let (mut squared, mut count) = (0.0f64, 0usize);
    for y in margin..height.saturating_sub(margin) {
        let span = (y * width + margin) * 3..(y * width + width.saturating_sub(margin)) * 3;
        let (Some(ra), Some(rb)) = (a.get(span.clone()), b.get(span)) else { continue };
        for (p, q) in ra.iter().zip(rb) {
            let d = f64::from(*p) - f64::from(*q);
            squared += d * d;
            count += 1;
        }
    }
    10.0 * (255.0f64 * 255.0 / (squared / count as f64)).log10()
}

/// Gray heat map of |a − b| for interleaved RGB8 images: the channel sum ×4/3 (the mean ×4),
/// saturated at 255.
pub fn error_map_rgb8(a: &[u8], b: &[u8]) -> Vec<u8> {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| {
            let d: i32 = p.iter().zip(q).map(|(x, y)| (i32::from(*x) - i32::from(*y)).abs()).sum();
            (d * 4 / 3).min(255) as u8
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_of_a_known_difference() {
        // Every value off by 16 inside the margin: MSE 256, PSNR = 20·log10(255/16).
        let (w, h) = (10, 8);
        let a = vec![100u8; w * h * 3];
        let mut b = a.clone();
        b.iter_mut().for_each(|v| *v = 116);
        let expected = 20.0 * (255.0f64 / 16.0).log10();
        assert!((psnr_rgb8(&a, &b, w, h, 2) - expected).abs() < 1e-12);
        assert_eq!(psnr_rgb8(&a, &a, w, h, 2), f64::INFINITY);
        // Differences only in the margin do not count.
        let mut c = a.clone();
        c[0] = 0;
        assert_eq!(psnr_rgb8(&a, &c, w, h, 1), f64::INFINITY);
    }

    #[test]
    fn error_map_scales_and_saturates() {
        assert_eq!(error_map_rgb8(&[10, 10, 10, 0, 0, 0], &[13, 10, 10, 255, 255, 255]), [4, 255]);
    }
}
