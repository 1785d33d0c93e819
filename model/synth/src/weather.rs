//! Scene categories as in the paper (RE, Dark, Fog, Rain, Snow) applied to a rendered frame,
//! and the final 8-bit sRGB coding. Parameters are drawn once per pair (a fog's density is the
//! same in both frames); the random parts that differ between the two frames (photon noise,
//! rain streaks, snow flakes) are drawn per frame. Ranges are documented in `docs/synth.md`.

use std::fmt;
use std::str::FromStr;

use crate::render::Rendered;
use crate::rng::Rng;
use crate::texture::linear_to_srgb;

/// A scene category of GHOF.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Category {
    /// Regular: daylight, clear.
    Re,
    /// Low light: photon shot noise and read noise, 8-bit quantisation of a dim signal.
    Dark,
    /// Fog: depth-dependent scattering toward an airlight.
    Fog,
    /// Rain: streaks and a veil that differ between the two frames.
    Rain,
    /// Snow: flakes and a veil that differ between the two frames.
    Snow,
}

impl Category {
    /// Every category, in the paper's order.
    pub const ALL: [Self; 5] = [Self::Re, Self::Dark, Self::Fog, Self::Rain, Self::Snow];

    /// The name used in files and reports (GHOF's split names).
    pub fn name(self) -> &'static str {
        match self {
            Self::Re => "RE",
            Self::Dark => "Dark",
            Self::Fog => "Fog",
            Self::Rain => "Rain",
            Self::Snow => "Snow",
        }
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Category {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown category {s:?} (RE, Dark, Fog, Rain, Snow)"))
    }
}

/// The per-pair parameters of a category.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Weather {
    /// Clear.
    Clear,
    /// Low light.
    Dark {
        /// Photo-electrons a white surface gives in the exposure (20–150).
        electrons_at_white: f64,
        /// Read noise, electrons RMS (1.5–4).
        read_noise: f64,
        /// Output brightness of white after the digital gain (0.12–0.4: under-exposed).
        brightness: f64,
    },
    /// Fog.
    Fog {
        /// Extinction coefficient, 1/m (0.05–0.5).
        beta: f64,
        /// Airlight, linear (0.55–0.9).
        airlight: f64,
        /// Distance given to the background at infinity, m (60).
        far_m: f64,
    },
    /// Rain.
    Rain {
        /// Streaks per frame (150–700).
        streaks: usize,
        /// Fall direction from vertical, rad (±0.3).
        angle: f64,
        /// Streak length, px (8–40).
        length: f64,
        /// Streak opacity (0.08–0.3).
        opacity: f64,
        /// Veil: blend toward grey (0.05–0.25).
        veil: f64,
    },
    /// Snow.
    Snow {
        /// Flakes per frame (200–1500).
        flakes: usize,
        /// Largest flake radius, px (1–3.5).
        radius: f64,
        /// Veil: blend toward white (0.05–0.3).
        veil: f64,
    },
}

impl Weather {
    /// Draws the parameters of `category`.
    pub fn draw(category: Category, rng: &mut Rng) -> Self {
        match category {
            Category::Re => Self::Clear,
            Category::Dark => Self::Dark {
                electrons_at_white: rng.log_range(20.0, 150.0),
                read_noise: rng.range(1.5, 4.0),
                brightness: rng.range(0.12, 0.4),
            },
            Category::Fog => Self::Fog {
                beta: rng.log_range(0.05, 0.5),
                airlight: rng.range(0.55, 0.9),
                far_m: 60.0,
            },
            Category::Rain => Self::Rain {
                streaks: 150 + rng.below(551),
                angle: rng.range(-0.3, 0.3),
                length: rng.range(8.0, 40.0),
                opacity: rng.range(0.08, 0.3),
                veil: rng.range(0.05, 0.25),
            },
            Category::Snow => Self::Snow {
                flakes: 200 + rng.below(1301),
                radius: rng.range(1.0, 3.5),
                veil: rng.range(0.05, 0.3),
            },
        }
    }

    /// Applies the weather to one rendered frame (`rng`: this frame's own stream) and codes it
    /// as interleaved 8-bit sRGB.
    pub fn apply(&self, frame: &Rendered, rng: &mut Rng) -> Vec<u8> {
        let (w, h) = (frame.width, frame.height);
        let mut rgb: Vec<[f32; 3]> = frame.rgb.clone();
        match *self {
            Self::Clear => {}
            Self::Dark { electrons_at_white, read_noise, brightness } => {
                let gain = (brightness / electrons_at_white) as f32;
                for px in &mut rgb {
                    for v in px.iter_mut() {
                        let e = rng.poisson(f64::from(*v) * electrons_at_white)
                            + read_noise * rng.normal();
                        *v = e as f32 * gain;
                    }
                }
            }
            Self::Fog { beta, airlight, far_m } => {
                for (px, d) in rgb.iter_mut().zip(&frame.depth) {
                    let d = if d.is_finite() { f64::from(*d) } else { far_m };
                    let t = (-beta * d).exp() as f32;
                    px.iter_mut().for_each(|v| *v = *v * t + airlight as f32 * (1.0 - t));
                }
            }
            Self::Rain { streaks, angle, length, opacity, veil } => {
                let grey = 0.6f32;
                veil_toward(&mut rgb, grey, veil as f32);
                let (dx, dy) = (angle.sin(), angle.cos());
                for _ in 0..streaks {
                    let (x0, y0) = (rng.range(-length, w as f64), rng.range(-length, h as f64));
                    let len = length * rng.range(0.6, 1.4);
                    let a = (opacity * rng.range(0.5, 1.5)) as f32;
                    draw_segment(
                        &mut rgb,
                        w,
                        h,
                        (x0, y0),
                        (x0 + dx * len, y0 + dy * len),
                        0.7,
                        a,
                        0.85,
                    );
                }
            }
            Self::Snow { flakes, radius, veil } => {
                veil_toward(&mut rgb, 0.9, veil as f32);
                for _ in 0..flakes {
                    let (cx, cy) = (rng.range(0.0, w as f64), rng.range(0.0, h as f64));
                    let r = rng.range(0.4, radius);
                    let a = rng.range(0.5, 0.95) as f32;
                    draw_disc(&mut rgb, w, h, (cx, cy), r, a, 0.95);
                }
            }
        }
        rgb.iter().flat_map(|px| px.map(linear_to_srgb)).collect()
    }
}

fn veil_toward(rgb: &mut [[f32; 3]], colour: f32, amount: f32) {
    for px in rgb {
        px.iter_mut().for_each(|v| *v = *v * (1.0 - amount) + colour * amount);
    }
}

/// Blends `colour` at `alpha` over an anti-aliased segment of half-width `half_width` px.
#[allow(clippy::too_many_arguments)] // A segment, its width, its paint.
fn draw_segment(
    rgb: &mut [[f32; 3]],
    w: usize,
    h: usize,
    a: (f64, f64),
    b: (f64, f64),
    half_width: f64,
    alpha: f32,
    colour: f32,
) {
    let (x_lo, x_hi) = (a.0.min(b.0) - 2.0, a.0.max(b.0) + 2.0);
    let (y_lo, y_hi) = (a.1.min(b.1) - 2.0, a.1.max(b.1) + 2.0);
    let (vx, vy) = (b.0 - a.0, b.1 - a.1);
    let len2 = (vx * vx + vy * vy).max(1e-12);
    for y in (y_lo.max(0.0) as usize)..(y_hi.min(h as f64).max(0.0) as usize) {
        for x in (x_lo.max(0.0) as usize)..(x_hi.min(w as f64).max(0.0) as usize) {
            let (px, py) = (x as f64 - a.0, y as f64 - a.1);
            let s = ((px * vx + py * vy) / len2).clamp(0.0, 1.0);
            let d = ((px - s * vx).powi(2) + (py - s * vy).powi(2)).sqrt();
            let cover = (half_width + 0.5 - d).clamp(0.0, 1.0) as f32;
            if cover > 0.0 {
                let k = alpha * cover;
                rgb[y * w + x].iter_mut().for_each(|v| *v = *v * (1.0 - k) + colour * k);
            }
        }
    }
}

/// Blends `colour` at `alpha` over an anti-aliased disc.
fn draw_disc(
    rgb: &mut [[f32; 3]],
    w: usize,
    h: usize,
    c: (f64, f64),
    r: f64,
    alpha: f32,
    colour: f32,
) {
    for y in ((c.1 - r - 1.0).max(0.0) as usize)..((c.1 + r + 2.0).min(h as f64) as usize) {
        for x in ((c.0 - r - 1.0).max(0.0) as usize)..((c.0 + r + 2.0).min(w as f64) as usize) {
            let d = ((x as f64 - c.0).powi(2) + (y as f64 - c.1).powi(2)).sqrt();
            let cover = (r + 0.5 - d).clamp(0.0, 1.0) as f32;
            if cover > 0.0 {
                let k = alpha * cover;
                rgb[y * w + x].iter_mut().for_each(|v| *v = *v * (1.0 - k) + colour * k);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(w: usize, h: usize, depth: f32) -> Rendered {
        Rendered { width: w, height: h, rgb: vec![[0.2; 3]; w * h], depth: vec![depth; w * h] }
    }

    #[test]
    fn names_round_trip() {
        for c in Category::ALL {
            assert_eq!(c.name().to_lowercase().parse::<Category>(), Ok(c));
        }
        assert!("haze".parse::<Category>().is_err());
    }

    #[test]
    fn fog_thickens_with_depth_and_clear_is_the_srgb_coding() {
        let fog = Weather::Fog { beta: 0.2, airlight: 0.8, far_m: 60.0 };
        let near = fog.apply(&grey(4, 4, 1.0), &mut Rng::new(0, 0))[0];
        let far = fog.apply(&grey(4, 4, 20.0), &mut Rng::new(0, 0))[0];
        let clear = Weather::Clear.apply(&grey(4, 4, 1.0), &mut Rng::new(0, 0))[0];
        assert!(clear < near && near < far, "{clear} {near} {far}");
        assert_eq!(clear, linear_to_srgb(0.2));
    }

    #[test]
    fn dark_noise_has_the_photon_statistics() {
        // A flat 0.2 patch with 100 e- at white: 20 e- mean, sd √(20 + r²) e-, scaled by the gain.
        let dark = Weather::Dark { electrons_at_white: 100.0, read_noise: 2.0, brightness: 0.5 };
        let out = dark.apply(&grey(200, 200, 1.0), &mut Rng::new(1, 0));
        let lin: Vec<f64> =
            out.iter().map(|v| f64::from(super::super::texture::srgb_to_linear(*v))).collect();
        let mean = lin.iter().sum::<f64>() / lin.len() as f64;
        let sd = (lin.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / lin.len() as f64).sqrt();
        let (want_mean, want_sd) = (0.2 * 0.5, (20.0f64 + 4.0).sqrt() * 0.5 / 100.0);
        assert!((mean / want_mean - 1.0).abs() < 0.05, "mean {mean} vs {want_mean}");
        assert!((sd / want_sd - 1.0).abs() < 0.12, "sd {sd} vs {want_sd}");
    }

    #[test]
    fn rain_and_snow_differ_between_frames() {
        for c in [Category::Rain, Category::Snow] {
            let wx = Weather::draw(c, &mut Rng::new(3, 0));
            let (a, b) = (
                wx.apply(&grey(64, 48, 5.0), &mut Rng::new(3, 1)),
                wx.apply(&grey(64, 48, 5.0), &mut Rng::new(3, 2)),
            );
            assert_ne!(a, b, "{c}");
        }
    }
}
