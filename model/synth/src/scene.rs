//! The 3-D scene: a far background at infinity (sky above a horizon, textured land below),
//! textured planes at middle depth, and foreground objects that move on their own. A ray is
//! cast against every surface; the nearest hit wins.
//!
//! Units: metres and seconds; world axes are the camera's at `t = 0` (x right, y down, z
//! forward). Surface textures are addressed in feature units, `units_per_metre` per metre,
//! chosen when the scene is made so that one unit spans `feature_px` pixels at the surface's
//! depth: the textures carry nothing finer than a few pixels, which the renderer's 2×2
//! supersampling then integrates without aliasing.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use crate::motion::{ObjectMotion, exp_so3};
use crate::rng::Rng;
use crate::texture::{Photo, Rgb, Texture, random_colour};

/// The outline of a planar surface in its local (u, v) plane, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// `|u| ≤ half_width`, `|v| ≤ half_height`.
    Rect {
        /// Half extent along u, m.
        half_width: f64,
        /// Half extent along v, m.
        half_height: f64,
    },
    /// `u² + v² ≤ radius²`.
    Disc {
        /// Radius, m.
        radius: f64,
    },
}

impl Shape {
    fn contains(&self, u: f64, v: f64) -> bool {
        match *self {
            Self::Rect { half_width, half_height } => {
                u.abs() <= half_width && v.abs() <= half_height
            }
            Self::Disc { radius } => u * u + v * v <= radius * radius,
        }
    }
}

/// A textured planar surface: local axes u, v in its plane, normal along local z.
#[derive(Clone, Debug)]
pub struct Surface {
    /// Its outline.
    pub shape: Shape,
    /// Its pose over time (fixed for static surfaces).
    pub motion: ObjectMotion,
    /// Its texture.
    pub texture: Texture,
    /// Feature units per metre.
    pub units_per_metre: f64,
}

/// The far background, seen at infinity: a direction's colour.
#[derive(Clone, Debug)]
pub struct Background {
    /// Sky above the horizon (nearly uniform: a large homogeneous region).
    pub sky: Texture,
    /// Land below it.
    pub land: Texture,
    /// Horizon: directions with `y / |d| < horizon` are sky (y points down).
    pub horizon: f64,
    /// Feature units per radian of view angle.
    pub units_per_radian: f64,
}

impl Background {
    /// The colour seen along world direction `d`.
    pub fn colour(&self, d: &Vector3<f64>) -> Rgb {
        let n = d.norm();
        let (lon, lat) = (d.x.atan2(d.z), (d.y / n).clamp(-1.0, 1.0).asin());
        let (u, v) = (lon * self.units_per_radian, lat * self.units_per_radian);
        if d.y / n < self.horizon { self.sky.sample(u, v) } else { self.land.sample(u, v) }
    }
}

/// What a ray hits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hit {
    /// The background at infinity, along this (unnormalised) world direction.
    Infinity(Vector3<f64>),
    /// Surface `index` at local (u, v), m, `distance` along the unit ray, m.
    Surface {
        /// Index into [`Scene::surfaces`].
        index: usize,
        /// Local coordinates of the hit, m.
        local: (f64, f64),
        /// Distance from the ray's origin, m.
        distance: f64,
    },
}

/// The scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The far background.
    pub background: Background,
    /// Every surface, static and moving.
    pub surfaces: Vec<Surface>,
}

/// How a random scene is built (ranges documented in `docs/synth.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneRanges {
    /// Planes at middle depth: count range, depth range, m.
    pub planes: (usize, usize),
    /// Depth of middle planes, m.
    pub plane_depth: (f64, f64),
    /// Independently moving foreground objects: count range.
    pub movers: (usize, usize),
    /// Depth of the movers, m.
    pub mover_depth: (f64, f64),
    /// Speed of the movers, m/s.
    pub mover_speed: (f64, f64),
    /// Size of one texture feature, px at the surface's depth.
    pub feature_px: (f64, f64),
}

impl SceneRanges {
    /// The default mix: 1–3 planes, 0–2 movers.
    pub const DEFAULT: Self = Self {
        planes: (1, 3),
        plane_depth: (2.5, 12.0),
        movers: (0, 2),
        mover_depth: (1.2, 4.0),
        mover_speed: (0.3, 2.0),
        feature_px: (4.0, 10.0),
    };

    /// Only the background and static planes (for the pure-rotation checks).
    pub const STATIC: Self = Self { movers: (0, 0), ..Self::DEFAULT };
}

impl Scene {
    /// A random scene seen by a camera of focal length `focal_px` whose view is
    /// `half_fov` (tan of the half-angles, x and y). Textures come from `photos` when any are
    /// given (half of the surfaces), procedural ones otherwise.
    pub fn random(
        rng: &mut Rng,
        ranges: &SceneRanges,
        focal_px: f64,
        half_fov: (f64, f64),
        photos: &[Arc<Photo>],
    ) -> Self {
        let texture = |rng: &mut Rng, homogeneous: bool| -> Texture {
            if homogeneous {
                return Texture::Flat {
                    colour: random_colour(rng),
                    grain: rng.range(0.0, 0.04) as f32,
                    seed: rng.next_u64() as u32,
                };
            }
            if !photos.is_empty() && rng.chance(0.5) {
                let photo = Arc::clone(&photos[rng.below(photos.len())]);
                return Texture::Photo {
                    photo,
                    pixels_per_unit: rng.range(0.6, 1.0),
                    offset: (rng.range(0.0, 500.0), rng.range(0.0, 500.0)),
                };
            }
            Texture::random_procedural(rng)
        };
        let feature = |rng: &mut Rng| rng.range(ranges.feature_px.0, ranges.feature_px.1);
        let sky_colour =
            [rng.range(0.45, 0.75) as f32, rng.range(0.6, 0.85) as f32, rng.range(0.8, 1.0) as f32];
        let background = Background {
            sky: Texture::Flat {
                colour: sky_colour,
                grain: rng.range(0.0, 0.05) as f32,
                seed: rng.next_u64() as u32,
            },
            land: texture(rng, false),
            horizon: rng.range(-0.35, 0.1),
            units_per_radian: focal_px / feature(rng),
        };
        let mut surfaces = Vec::new();
        let planes = ranges.planes.0 + rng.below(ranges.planes.1 - ranges.planes.0 + 1);
        for i in 0..planes {
            let depth = rng.range(ranges.plane_depth.0, ranges.plane_depth.1);
            // Within the view, a quarter to most of it wide; the first may be a wall.
            let centre = Vector3::new(
                rng.range(-0.8, 0.8) * half_fov.0 * depth,
                rng.range(-0.6, 0.8) * half_fov.1 * depth,
                depth,
            );
            let half_width = rng.range(0.25, 0.8) * half_fov.0 * depth;
            let half_height = rng.range(0.25, 0.8) * half_fov.1 * depth;
            let homogeneous = i == 0 && rng.chance(0.4);
            surfaces.push(Surface {
                shape: Shape::Rect { half_width, half_height },
                motion: ObjectMotion::fixed(facing_camera(rng, 0.6), centre),
                texture: texture(rng, homogeneous),
                units_per_metre: focal_px / (depth * feature(rng)),
            });
        }
        let movers = ranges.movers.0 + rng.below(ranges.movers.1 - ranges.movers.0 + 1);
        for _ in 0..movers {
            let depth = rng.range(ranges.mover_depth.0, ranges.mover_depth.1);
            let centre = Vector3::new(
                rng.range(-0.7, 0.7) * half_fov.0 * depth,
                rng.range(-0.5, 0.6) * half_fov.1 * depth,
                depth,
            );
            let size = rng.range(0.12, 0.4) * half_fov.0 * depth;
            let shape = if rng.chance(0.3) {
                Shape::Disc { radius: size }
            } else {
                Shape::Rect {
                    half_width: size * rng.range(0.8, 1.8),
                    half_height: size * rng.range(0.5, 1.2),
                }
            };
            let speed = rng.range(ranges.mover_speed.0, ranges.mover_speed.1);
            let heading = rng.range(0.0, std::f64::consts::TAU);
            let velocity =
                Vector3::new(heading.cos(), 0.4 * heading.sin(), rng.range(-0.3, 0.3)) * speed;
            let angular_velocity =
                Vector3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), rng.range(-0.6, 0.6));
            // A car panel: half of the movers are nearly uniform.
            let homogeneous = rng.chance(0.5);
            surfaces.push(Surface {
                shape,
                motion: ObjectMotion {
                    angular_velocity,
                    velocity,
                    ..ObjectMotion::fixed(facing_camera(rng, 0.4), centre)
                },
                texture: texture(rng, homogeneous),
                units_per_metre: focal_px / (depth * feature(rng)),
            });
        }
        Self { background, surfaces }
    }

    /// Every surface's pose at time `t` s, for casting rays at that instant.
    pub fn at(&self, t: f64) -> Posed<'_> {
        Posed { scene: self, poses: self.surfaces.iter().map(|s| s.motion.pose(t)).collect() }
    }

    /// The colour at a hit.
    pub fn colour(&self, hit: &Hit) -> Rgb {
        match hit {
            Hit::Infinity(d) => self.background.colour(d),
            Hit::Surface { index, local, .. } => match self.surfaces.get(*index) {
                Some(s) => {
                    s.texture.sample(local.0 * s.units_per_metre, local.1 * s.units_per_metre)
                }
                None => [0.0; 3],
            },
        }
    }

    /// Where the scene point of `hit` is at time `t`: a world point, or a direction at infinity
    /// (`None` for the point, `Some` for the direction).
    pub fn point_at(&self, hit: &Hit, t: f64) -> ScenePoint {
        match hit {
            Hit::Infinity(d) => ScenePoint::Direction(*d),
            Hit::Surface { index, local, .. } => match self.surfaces.get(*index) {
                Some(s) => {
                    let (r, o) = s.motion.pose(t);
                    ScenePoint::Point(o + r * Vector3::new(local.0, local.1, 0.0))
                }
                None => ScenePoint::Direction(Vector3::z()),
            },
        }
    }

    /// Whether surface `index` moves on its own.
    pub fn is_moving(&self, index: usize) -> bool {
        self.surfaces.get(index).is_some_and(|s| s.motion.is_moving())
    }
}

/// The scene frozen at one instant: every surface posed.
#[derive(Clone, Debug)]
pub struct Posed<'a> {
    scene: &'a Scene,
    poses: Vec<(Matrix3<f64>, Vector3<f64>)>,
}

impl Posed<'_> {
    /// The nearest hit of the ray from `origin` along the unit world direction `dir`; `moving`
    /// false ignores the moving surfaces (the static scene).
    pub fn cast(&self, origin: &Vector3<f64>, dir: &Vector3<f64>, moving: bool) -> Hit {
        let mut best = Hit::Infinity(*dir);
        let mut nearest = f64::INFINITY;
        for (index, (s, (r, o))) in self.scene.surfaces.iter().zip(&self.poses).enumerate() {
            if !moving && s.motion.is_moving() {
                continue;
            }
            let n = r.column(2);
            let denom = n.dot(dir);
            if denom.abs() < 1e-12 {
                continue;
            }
            let distance = n.dot(&(o - origin)) / denom;
            if !(distance > 1e-6 && distance < nearest) {
                continue;
            }
            let rel = origin + dir * distance - o;
            let local = (rel.dot(&r.column(0)), rel.dot(&r.column(1)));
            if s.shape.contains(local.0, local.1) {
                nearest = distance;
                best = Hit::Surface { index, local, distance };
            }
        }
        best
    }
}

/// A scene point in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScenePoint {
    /// A point, m.
    Point(Vector3<f64>),
    /// A direction at infinity.
    Direction(Vector3<f64>),
}

/// A local → world rotation whose normal (local z) points back at the camera (−z), tilted by
/// up to `tilt` rad about x and y, spun freely about the normal.
fn facing_camera(rng: &mut Rng, tilt: f64) -> Matrix3<f64> {
    let flip = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    let spin = exp_so3(&Vector3::new(0.0, 0.0, rng.range(-0.3, 0.3)));
    let lean = exp_so3(&Vector3::new(rng.range(-tilt, tilt), rng.range(-tilt, tilt), 0.0));
    lean * flip * spin
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_plane(depth: f64) -> Scene {
        let flat = Texture::Flat { colour: [0.5; 3], grain: 0.0, seed: 0 };
        Scene {
            background: Background {
                sky: flat.clone(),
                land: flat.clone(),
                horizon: 0.0,
                units_per_radian: 50.0,
            },
            surfaces: vec![Surface {
                shape: Shape::Rect { half_width: 1.0, half_height: 1.0 },
                motion: ObjectMotion::fixed(
                    Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0),
                    Vector3::new(0.0, 0.0, depth),
                ),
                texture: flat,
                units_per_metre: 1.0,
            }],
        }
    }

    #[test]
    fn rays_hit_the_plane_inside_and_infinity_outside() {
        let s = one_plane(4.0);
        let o = Vector3::zeros();
        match s.at(0.0).cast(&o, &Vector3::new(0.1, 0.0, 1.0).normalize(), true) {
            Hit::Surface { index: 0, local, distance } => {
                assert!((distance - 4.0 * (1.0f64 + 0.01).sqrt()).abs() < 1e-12);
                assert!((local.0 - 0.4).abs() < 1e-12 && local.1.abs() < 1e-12);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            s.at(0.0).cast(&o, &Vector3::new(0.5, 0.0, 1.0).normalize(), true),
            Hit::Infinity(_)
        ));
        assert!(
            matches!(s.at(0.0).cast(&o, &Vector3::new(0.0, 0.0, -1.0), true), Hit::Infinity(_)),
            "behind"
        );
    }

    #[test]
    fn nearest_surface_wins_and_static_casts_skip_movers() {
        let mut s = one_plane(6.0);
        let mut near = s.surfaces[0].clone();
        near.motion.origin.z = 3.0;
        near.motion.velocity = Vector3::new(0.1, 0.0, 0.0);
        s.surfaces.push(near);
        let d = Vector3::z();
        assert!(matches!(
            s.at(0.0).cast(&Vector3::zeros(), &d, true),
            Hit::Surface { index: 1, .. }
        ));
        assert!(matches!(
            s.at(0.0).cast(&Vector3::zeros(), &d, false),
            Hit::Surface { index: 0, .. }
        ));
        assert!(s.is_moving(1) && !s.is_moving(0));
    }

    #[test]
    fn random_scenes_put_something_in_view() {
        for seed in 0..20 {
            let s = Scene::random(
                &mut Rng::new(seed, 0),
                &SceneRanges::DEFAULT,
                574.0,
                (0.7, 0.52),
                &[],
            );
            assert!(!s.surfaces.is_empty());
            let centre = s.surfaces[0].motion.origin;
            let hit = s.at(0.0).cast(&Vector3::zeros(), &centre.normalize(), true);
            assert!(
                matches!(hit, Hit::Surface { .. }),
                "seed {seed}: the first plane's centre is visible or covered"
            );
        }
    }
}
