//! Surface textures: procedural ones (smooth value noise, bricks, stripes, soft checkers, flat
//! paint with grain) and photographs. Coordinates are in "feature units": one unit is the
//! finest detail a texture carries (the period of its finest noise octave, the blur of its
//! edges, one photo pixel), and the scene scales a surface's metres so that one unit spans
//! several pixels (see `scene.rs`): every texture is then smooth at the pixel scale, so
//! bilinear warping of the rendered frames is accurate. Colours are linear RGB in 0..1.

use std::path::Path;
use std::sync::Arc;

use crate::error::SynthError;
use crate::rng::Rng;
use gyrofuse_io::image::{image_files, read_rgb8};

/// Linear RGB.
pub type Rgb = [f32; 3];

/// An RGB photograph, linear, row-major.
#[derive(Debug)]
pub struct Photo {
    width: usize,
    height: usize,
    rgb: Vec<Rgb>,
}

impl Photo {
    /// From 8-bit sRGB-coded pixels (`3·width·height` bytes).
    pub fn from_srgb8(width: usize, height: usize, data: &[u8]) -> Option<Self> {
        if width < 2 || height < 2 || data.len() != 3 * width * height {
            return None;
        }
        let rgb = data.chunks_exact(3).map(|p| [0, 1, 2].map(|c| srgb_to_linear(p[c]))).collect();
        Some(Self { width, height, rgb })
    }

    /// Loads an 8-bit PNG (gray, RGB or RGBA) or a baseline JPEG.
    pub fn load(path: &Path) -> Result<Self, SynthError> {
        let (w, h, rgb) = read_rgb8(path).map_err(SynthError::Photo)?;
        Self::from_srgb8(w, h, &rgb).ok_or_else(|| SynthError::PhotoTooSmall(path.to_path_buf()))
    }

    /// Every PNG and JPEG in `dir`, sorted by name (so a seed picks the same photo everywhere).
    pub fn load_dir(dir: &Path) -> Result<Vec<Arc<Self>>, SynthError> {
        let files = image_files(dir).map_err(SynthError::File)?;
        if files.is_empty() {
            return Err(SynthError::NoPhotos(dir.to_path_buf()));
        }
        files.iter().map(|p| Self::load(p).map(Arc::new)).collect()
    }

    /// Bilinear sample at photo pixel (`x`, `y`), mirrored beyond the edges (no seams).
    fn sample(&self, x: f64, y: f64) -> Rgb {
        let mirror = |v: f64, n: usize| {
            let period = 2.0 * (n - 1) as f64;
            let m = v.rem_euclid(period);
            if m > (n - 1) as f64 { period - m } else { m }
        };
        let (x, y) = (mirror(x, self.width), mirror(y, self.height));
        let (x0, y0) =
            ((x.floor() as usize).min(self.width - 2), (y.floor() as usize).min(self.height - 2));
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let at = |xx: usize, yy: usize| self.rgb[yy * self.width + xx];
        let (a, b, c, d) = (at(x0, y0), at(x0 + 1, y0), at(x0, y0 + 1), at(x0 + 1, y0 + 1));
        [0, 1, 2].map(|i| {
            (a[i] * (1.0 - fx) + b[i] * fx) * (1.0 - fy) + (c[i] * (1.0 - fx) + d[i] * fx) * fy
        })
    }
}

/// sRGB code value → linear.
pub fn srgb_to_linear(v: u8) -> f32 {
    let c = f32::from(v) / 255.0;
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Linear → sRGB code value (rounded, saturated).
pub fn linear_to_srgb(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let c = if v <= 0.003_130_8 { v * 12.92 } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (c * 255.0 + 0.5) as u8
}

/// A texture.
#[derive(Clone, Debug)]
pub enum Texture {
    /// Fractal value noise between two colours: `octaves` octaves of periods 1, 2, 4, … units,
    /// the coarser ones stronger.
    Noise {
        /// The two colours.
        colours: [Rgb; 2],
        /// Octaves (1..=4).
        octaves: u32,
        /// Lattice seed.
        seed: u32,
    },
    /// Bricks 4 units high and 8 long, mortar lines half a unit wide blurred over one unit.
    Bricks {
        /// Brick colour, mortar colour.
        colours: [Rgb; 2],
        /// Seed of the per-brick shade.
        seed: u32,
    },
    /// Smooth sinusoidal stripes of period 4 units with noise.
    Stripes {
        /// The two colours.
        colours: [Rgb; 2],
        /// Direction of the stripes, rad.
        angle: f64,
        /// Lattice seed of the noise.
        seed: u32,
    },
    /// Checkers of 4 units with edges softened over about one unit.
    Checker {
        /// The two colours.
        colours: [Rgb; 2],
    },
    /// A nearly uniform paint (a wall, a car panel, the sky): the colour with faint grain.
    Flat {
        /// The colour.
        colour: Rgb,
        /// Grain amplitude (0 = perfectly uniform).
        grain: f32,
        /// Lattice seed of the grain.
        seed: u32,
    },
    /// A photograph, `pixels_per_unit` photo pixels per feature unit, offset into the photo.
    Photo {
        /// The image.
        photo: Arc<Photo>,
        /// Photo pixels per feature unit.
        pixels_per_unit: f64,
        /// Offset, photo pixels.
        offset: (f64, f64),
    },
}

impl Texture {
    /// A random procedural texture of any kind but flat.
    pub fn random_procedural(rng: &mut Rng) -> Self {
        let colours = [random_colour(rng), random_colour(rng)];
        let seed = rng.next_u64() as u32;
        match rng.below(4) {
            0 => Self::Noise { colours, octaves: 2 + rng.below(3) as u32, seed },
            1 => Self::Bricks { colours: [colours[0], [0.55, 0.55, 0.5]], seed },
            2 => Self::Stripes { colours, angle: rng.range(0.0, std::f64::consts::PI), seed },
            _ => Self::Checker { colours },
        }
    }

    /// The colour at feature coordinates (`u`, `v`).
    pub fn sample(&self, u: f64, v: f64) -> Rgb {
        match self {
            Self::Noise { colours, octaves, seed } => {
                let mut n = 0.0;
                let mut amp = 1.0;
                let mut norm = 0.0;
                for o in 0..*octaves {
                    let s = 1.0 / (1u32 << o) as f64;
                    n += amp * value_noise(u * s, v * s, seed.wrapping_add(o * 7919));
                    norm += amp;
                    amp *= 1.6;
                }
                mix(colours, (n / norm) as f32)
            }
            Self::Bricks { colours, seed } => {
                let (bu, bv) = (u / 4.0, v / 4.0);
                let row = bv.floor();
                let shift = if (row as i64).rem_euclid(2) == 0 { 0.0 } else { 1.0 };
                let x = bu * 0.5 + shift * 0.5;
                let (fx, fy) = (x - x.floor(), bv - row);
                // Distance to the nearest mortar line, in units.
                let d = (fx.min(1.0 - fx) * 8.0).min(fy.min(1.0 - fy) * 4.0);
                let mortar = 1.0 - smoothstep(0.0, 1.0, d - 0.25);
                let shade = 0.75 + 0.5 * hash(x.floor() as i64, row as i64, *seed);
                let brick = colours[0].map(|c| c * shade as f32);
                mix(&[brick, colours[1]], mortar as f32)
            }
            Self::Stripes { colours, angle, seed } => {
                let s = u * angle.cos() + v * angle.sin();
                let t = 0.5
                    + 0.35 * (std::f64::consts::TAU * s * 0.25).sin()
                    + 0.15 * (value_noise(u, v, *seed) - 0.5);
                mix(colours, t as f32)
            }
            Self::Checker { colours } => {
                let soft = |x: f64| (std::f64::consts::PI * x / 4.0).sin();
                let t = 0.5
                    + 0.5
                        * (soft(u) * soft(v)).clamp(-1.0, 1.0).signum()
                        * smoothstep(0.0, 0.6, (soft(u) * soft(v)).abs());
                mix(colours, t as f32)
            }
            Self::Flat { colour, grain, seed } => {
                let g = 1.0 + grain * (value_noise(u, v, *seed) as f32 - 0.5);
                colour.map(|c| (c * g).clamp(0.0, 1.0))
            }
            Self::Photo { photo, pixels_per_unit, offset } => {
                photo.sample(offset.0 + u * pixels_per_unit, offset.1 + v * pixels_per_unit)
            }
        }
    }
}

/// A random, not too dark, not too saturated colour.
pub fn random_colour(rng: &mut Rng) -> Rgb {
    let base = rng.range(0.08, 0.7);
    [0, 1, 2].map(|_| (base * rng.range(0.5, 1.5)).clamp(0.02, 0.95) as f32)
}

fn mix(c: &[Rgb; 2], t: f32) -> Rgb {
    let t = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|i| c[0][i] * (1.0 - t) + c[1][i] * t)
}

fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A lattice hash in 0..1.
fn hash(x: i64, y: i64, seed: u32) -> f64 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ u64::from(seed).wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Value noise of period 1 with quintic interpolation (C² smooth), in 0..1.
pub fn value_noise(u: f64, v: f64, seed: u32) -> f64 {
    let (x0, y0) = (u.floor(), v.floor());
    let fade = |t: f64| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let (fx, fy) = (fade(u - x0), fade(v - y0));
    let (xi, yi) = (x0 as i64, y0 as i64);
    let a = hash(xi, yi, seed) * (1.0 - fx) + hash(xi + 1, yi, seed) * fx;
    let b = hash(xi, yi + 1, seed) * (1.0 - fx) + hash(xi + 1, yi + 1, seed) * fx;
    a * (1.0 - fy) + b * fy
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_every_code() {
        for v in 0..=255u8 {
            assert_eq!(linear_to_srgb(srgb_to_linear(v)), v);
        }
    }

    #[test]
    fn textures_stay_in_range_and_noise_is_continuous() {
        let mut rng = Rng::new(1, 1);
        for _ in 0..20 {
            let t = Texture::random_procedural(&mut rng);
            for i in 0..200 {
                let c = t.sample(i as f64 * 0.173 - 9.0, i as f64 * 0.291 - 20.0);
                assert!(c.iter().all(|v| (0.0..=1.0).contains(v)), "{t:?}: {c:?}");
            }
        }
        let (a, b) = (value_noise(3.999_999, 1.5, 4), value_noise(4.000_001, 1.5, 4));
        assert!((a - b).abs() < 1e-5);
    }

    #[test]
    fn photos_sample_bilinearly_and_mirror() {
        let data: Vec<u8> = (0..2 * 2 * 3).map(|i| if i < 6 { 0 } else { 255 }).collect();
        let p = Photo::from_srgb8(2, 2, &data).unwrap();
        assert_eq!(p.sample(0.5, 0.0)[0], 0.0);
        assert!((p.sample(0.0, 0.5)[0] - 0.5).abs() < 1e-6);
        assert_eq!(p.sample(0.0, -1.0), p.sample(0.0, 1.0), "mirrored");
        assert!(Photo::from_srgb8(1, 2, &[0; 6]).is_none());
    }
}
