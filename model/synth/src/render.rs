//! The rolling-shutter renderer: every row is seen at its own time, through a ray cast into the
//! scene at that instant, with `n × n` supersampling (sub-rows at their own times too) and,
//! optionally, motion blur (the row's exposure window sampled uniformly). Output is linear RGB
//! plus the depth along each pixel's centre ray (for fog).

use crate::motion::CameraMotion;
use crate::scene::{Hit, Scene};
use crate::texture::Rgb;
use crate::view::{Capture, Pinhole, Pose};

/// Rendering quality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderOptions {
    /// Supersamples per pixel side (1 = one ray through the centre; 2 = 2×2).
    pub supersample: usize,
    /// Time samples over each row's exposure (1 = no motion blur: the row's instant only).
    pub blur_samples: usize,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { supersample: 2, blur_samples: 1 }
    }
}

/// A rendered frame.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// Linear RGB, row-major.
    pub rgb: Vec<Rgb>,
    /// Distance along the centre ray of each pixel, m; infinite for the background.
    pub depth: Vec<f32>,
}

/// Renders `scene` seen by `camera` moving along `motion` during capture `capture`.
pub fn render(
    scene: &Scene,
    motion: &CameraMotion,
    camera: &Pinhole,
    capture: &Capture,
    opt: &RenderOptions,
) -> Rendered {
    let (w, h) = (camera.width, camera.height);
    let n = opt.supersample.max(1);
    let blur = opt.blur_samples.max(1);
    let mut rgb = vec![[0.0f32; 3]; w * h];
    let mut depth = vec![f32::INFINITY; w * h];
    let weight = 1.0 / (n * n * blur) as f32;
    let offsets: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64 - 0.5).collect();
    for y in 0..h {
        let row = &mut rgb[y * w..(y + 1) * w];
        for dy in &offsets {
            let sy = y as f64 + dy;
            for b in 0..blur {
                let t = if blur == 1 {
                    capture.row_time(sy, h)
                } else {
                    capture.row_exposure_start(sy, h)
                        + capture.exposure * (b as f64 + 0.5) / blur as f64
                };
                let pose = Pose::at(motion, t);
                let posed = scene.at(t);
                for (x, px) in row.iter_mut().enumerate() {
                    for dx in &offsets {
                        let dir = pose.rotation * camera.ray(x as f64 + dx, sy);
                        let c = scene.colour(&posed.cast(&pose.centre, &dir, true));
                        for (acc, v) in px.iter_mut().zip(c) {
                            *acc += v * weight;
                        }
                    }
                }
            }
        }
        let t = capture.row_time(y as f64, h);
        let (pose, posed) = (Pose::at(motion, t), scene.at(t));
        for (x, d) in depth[y * w..(y + 1) * w].iter_mut().enumerate() {
            let dir = pose.rotation * camera.ray(x as f64, y as f64);
            if let Hit::Surface { distance, .. } = posed.cast(&pose.centre, &dir, true) {
                *d = distance as f32;
            }
        }
    }
    Rendered { width: w, height: h, rgb, depth }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::ObjectMotion;
    use crate::scene::{Background, Shape, Surface};
    use crate::texture::Texture;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn a_flat_plane_renders_flat_and_its_depth() {
        let grey = Texture::Flat { colour: [0.25; 3], grain: 0.0, seed: 0 };
        let white = Texture::Flat { colour: [1.0; 3], grain: 0.0, seed: 0 };
        let scene = Scene {
            background: Background {
                sky: white.clone(),
                land: white,
                horizon: 0.0,
                units_per_radian: 10.0,
            },
            surfaces: vec![Surface {
                shape: Shape::Rect { half_width: 100.0, half_height: 100.0 },
                motion: ObjectMotion::fixed(
                    Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0),
                    Vector3::new(0.0, 0.0, 5.0),
                ),
                texture: grey,
                units_per_metre: 1.0,
            }],
        };
        let cam = Pinhole::new(40, 30, [30.0, 30.0, 19.5, 14.5, 0.0]);
        let cap = Capture { start: 0.0, skew: 0.03, exposure: 0.01, mid_exposure: false };
        let r = render(&scene, &CameraMotion::still(), &cam, &cap, &RenderOptions::default());
        assert!(r.rgb.iter().all(|c| c.iter().all(|v| (v - 0.25).abs() < 1e-6)));
        // The centre pixel looks straight at the plane 5 m away.
        assert!(
            (r.depth[14 * 40 + 19] - 5.0 * (1.0f32 + 2.0 * (0.5 / 30.0f32).powi(2)).sqrt()).abs()
                < 1e-4
        );
    }
}
