//! The network's pre- and post-processing resizes, exactly PyTorch's
//! `F.interpolate(mode="bilinear", align_corners=False, antialias=False)`: output index `d` reads
//! the source at `s = (d + 0.5)·in/out − 0.5`, a negative `s` clamped to 0, the lower neighbour
//! `floor(s)`, the upper one `floor(s) + 1` clamped to `in − 1`, weights in f32 as PyTorch's CPU
//! kernel computes them. Flow resizes also scale the values: x by `out_w / in_w`, y by
//! `out_h / in_h` (`gyrofuse_py.net.layers.resize_flow`).
//!
//! Planes here are planar (`c · h · w`, the network's NCHW without the batch) or interleaved
//! (`h · w · c`, frames and fields as the rest of gyrofuse holds them); each function says which.

/// The taps of one axis: for each output index, the two source indices and their weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Taps {
    /// Lower source index per output index.
    pub lo: Vec<usize>,
    /// Upper source index (`lo + 1`, or `lo` at the last source index).
    pub hi: Vec<usize>,
    /// Weight of `lo`.
    pub w_lo: Vec<f32>,
    /// Weight of `hi` (`1 − w_lo`).
    pub w_hi: Vec<f32>,
}

impl Taps {
    /// The taps resizing an axis of `input` samples to `output` (both > 0).
    pub fn new(input: usize, output: usize) -> Self {
        let mut taps = Self {
            lo: Vec::with_capacity(output),
            hi: Vec::with_capacity(output),
            w_lo: Vec::with_capacity(output),
            w_hi: Vec::with_capacity(output),
        };
        // PyTorch: scale = (float)input / output; src = scale * (dst + 0.5) - 0.5, clamped at 0.
        let scale = input as f32 / output as f32;
        for d in 0..output {
            let src = (scale * (d as f32 + 0.5) - 0.5).max(0.0);
            let lo = (src as usize).min(input - 1);
            let hi = if lo < input - 1 { lo + 1 } else { lo };
            let frac = src - lo as f32;
            taps.lo.push(lo);
            taps.hi.push(hi);
            taps.w_lo.push(1.0 - frac);
            taps.w_hi.push(frac);
        }
        taps
    }
}

/// Resizes planar `channels × in_h × in_w` f32 `src` to `channels × out_h × out_w`, each channel
/// multiplied by `scale[c]` (1 for images, the size ratio for flow components).
pub fn resize_planar(
    src: &[f32],
    channels: usize,
    (in_w, in_h): (usize, usize),
    (out_w, out_h): (usize, usize),
    scale: &[f32],
) -> Vec<f32> {
    let (tx, ty) = (Taps::new(in_w, out_w), Taps::new(in_h, out_h));
    let mut out = vec![0.0f32; channels * out_w * out_h];
    for c in 0..channels {
        let plane = &src[c * in_w * in_h..(c + 1) * in_w * in_h];
        let k = scale[c];
        for (y, row) in
            out[c * out_w * out_h..(c + 1) * out_w * out_h].chunks_exact_mut(out_w).enumerate()
        {
            let (r0, r1) = (&plane[ty.lo[y] * in_w..][..in_w], &plane[ty.hi[y] * in_w..][..in_w]);
            let (h0, h1) = (ty.w_lo[y], ty.w_hi[y]);
            for (x, o) in row.iter_mut().enumerate() {
                let (x0, x1, w0, w1) = (tx.lo[x], tx.hi[x], tx.w_lo[x], tx.w_hi[x]);
                *o = (h0 * (w0 * r0[x0] + w1 * r0[x1]) + h1 * (w0 * r1[x0] + w1 * r1[x1])) * k;
            }
        }
    }
    out
}

/// An interleaved RGB8 frame (`stride` bytes per row) as the network's planar `3 × out_h × out_w`
/// input in [0, 1]: each byte divided by 255 (as `gyrofuse_py.training.data.to_tensor`), then
/// resized.
pub fn rgb8_to_planar(
    data: &[u8],
    (in_w, in_h): (usize, usize),
    stride: usize,
    (out_w, out_h): (usize, usize),
) -> Vec<f32> {
    let (tx, ty) = (Taps::new(in_w, out_w), Taps::new(in_h, out_h));
    let plane = out_w * out_h;
    let mut out = vec![0.0f32; 3 * plane];
    let v = |row: &[u8], x: usize, c: usize| f32::from(row[3 * x + c]) / 255.0;
    for y in 0..out_h {
        let (r0, r1) = (&data[ty.lo[y] * stride..], &data[ty.hi[y] * stride..]);
        let (h0, h1) = (ty.w_lo[y], ty.w_hi[y]);
        for x in 0..out_w {
            let (x0, x1, w0, w1) = (tx.lo[x], tx.hi[x], tx.w_lo[x], tx.w_hi[x]);
            for c in 0..3 {
                out[c * plane + y * out_w + x] = h0 * (w0 * v(r0, x0, c) + w1 * v(r0, x1, c))
                    + h1 * (w0 * v(r1, x0, c) + w1 * v(r1, x1, c));
            }
        }
    }
    out
}

/// An interleaved frame-size flow (`in_h × in_w × 2`, px) as the network's planar
/// `2 × out_h × out_w` input, in the network's pixels (x scaled by `out_w / in_w`, y by
/// `out_h / in_h`).
pub fn flow_to_planar(
    flow: &[f32],
    (in_w, in_h): (usize, usize),
    (out_w, out_h): (usize, usize),
) -> Vec<f32> {
    let planar = interleaved_to_planar(flow, 2);
    let scale = [out_w as f32 / in_w as f32, out_h as f32 / in_h as f32];
    if (in_w, in_h) == (out_w, out_h) {
        return planar;
    }
    resize_planar(&planar, 2, (in_w, in_h), (out_w, out_h), &scale)
}

/// Planar `channels × h × w` as interleaved `h × w × channels`.
pub fn planar_to_interleaved(planar: &[f32], channels: usize) -> Vec<f32> {
    let n = planar.len() / channels;
    let mut out = vec![0.0f32; planar.len()];
    for c in 0..channels {
        for (i, v) in planar[c * n..(c + 1) * n].iter().enumerate() {
            out[i * channels + c] = *v;
        }
    }
    out
}

/// Interleaved `h × w × channels` as planar `channels × h × w`.
pub fn interleaved_to_planar(interleaved: &[f32], channels: usize) -> Vec<f32> {
    let n = interleaved.len() / channels;
    let mut out = vec![0.0f32; interleaved.len()];
    for (i, px) in interleaved.chunks_exact(channels).enumerate() {
        for (c, v) in px.iter().enumerate() {
            out[c * n + i] = *v;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taps_of_a_doubling_follow_half_pixel_centres() {
        // 2 → 4: src = 0.5·(d + 0.5) − 0.5 = −0.25 (clamped to 0), 0.25, 0.75, 1.25 (upper
        // neighbour clamped to 1).
        let t = Taps::new(2, 4);
        assert_eq!(t.lo, [0, 0, 0, 1]);
        assert_eq!(t.hi, [1, 1, 1, 1]);
        assert_eq!(t.w_hi, [0.0, 0.25, 0.75, 0.25]);
    }

    #[test]
    fn identity_size_is_exact() {
        let src: Vec<f32> = (0..12).map(|v| v as f32 * 0.37).collect();
        assert_eq!(resize_planar(&src, 1, (4, 3), (4, 3), &[1.0]), src);
    }

    #[test]
    fn interleaving_round_trips() {
        let src: Vec<f32> = (0..24).map(|v| v as f32).collect();
        assert_eq!(interleaved_to_planar(&planar_to_interleaved(&src, 2), 2), src);
        assert_eq!(planar_to_interleaved(&[1.0, 2.0, 3.0, 4.0], 2), [1.0, 3.0, 2.0, 4.0]);
    }
}
