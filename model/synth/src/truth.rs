//! Exact ground truth from the scene geometry, independent of the gyro-field code.
//!
//! For pixel `p_a` (row `y_a`) of frame a: cast its ray at the row's instant `t_a(y_a)`, take
//! the scene point it hits (a surface point that moves with its surface, or a direction at
//! infinity), then solve frame b's rolling shutter: the landing row `y_b` must satisfy
//! `y_b = π_y(point at t_b(y_b), camera pose at t_b(y_b))`, a fixed point found by iteration
//! (a contraction: the image moves far less than a row per row of readout). The flow is
//! `p_b − p_a`. It is valid when `p_b` is inside frame b and the ray through `p_b` at `t_b(y_b)`
//! hits the same point (not occluded, by a surface or by another part of the scene).
//!
//! The camera-motion field is the same computation on the static scene (moving objects
//! removed): the motion the camera alone causes, parallax included. Matched point pairs are
//! taken on static scene points spread over a 3 × 3 grid of the image.

use crate::motion::{CameraMotion, MotionTable};
use crate::rng::Rng;
use crate::scene::{Hit, Posed, Scene, ScenePoint};
use crate::view::{Capture, Pinhole, Pose};

/// Iterations of the landing-row solve before giving up.
const MAX_ITERATIONS: usize = 50;
/// The landing row's solve stops when a step moves it less than this, px. The iteration
/// contracts by c ≈ 0.01 per step (the image moves far less than a row per row of readout), so
/// the solution is then within c/(1 − c) · 1e-5 ≈ 1e-7 px, far below f32's resolution of the
/// stored flow.
const ROW_TOLERANCE: f64 = 1e-5;
/// Local-coordinate agreement for "the same surface point", m.
const SAME_POINT_M: f64 = 1e-6;
/// Rounding allowance at the frame's edge, px (an edge pixel that stays put is in view).
const EDGE_PX: f64 = 1e-6;

/// Whether (`x`, `y`) lies on the grid of pixel centres `0..=w−1 × 0..=h−1`.
fn in_frame(x: f64, y: f64, w: usize, h: usize) -> bool {
    (-EDGE_PX..=(w - 1) as f64 + EDGE_PX).contains(&x)
        && (-EDGE_PX..=(h - 1) as f64 + EDGE_PX).contains(&y)
}

/// Ground truth of one frame pair.
#[derive(Clone, Debug)]
pub struct Truth {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// Forward flow of frame a's pixels into frame b, interleaved u, v, px (0 where invalid).
    pub flow: Vec<f32>,
    /// Whether each pixel's flow is valid (in view in b and not occluded).
    pub valid: Vec<bool>,
    /// The camera-motion field: forward flow of the static scene, interleaved u, v, px.
    pub camera_flow: Vec<f32>,
    /// Whether each pixel's camera-motion flow is defined and in view.
    pub camera_valid: Vec<bool>,
    /// Matched static point pairs `[x_a, y_a, x_b, y_b]`, px.
    pub points: Vec<[f64; 4]>,
    /// Share of frame a's pixels that see a moving object.
    pub moving_fraction: f64,
}

/// The inputs every ground-truth query needs.
#[derive(Clone, Copy, Debug)]
pub struct Pair<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The camera's trajectory.
    pub motion: &'a CameraMotion,
    /// The camera.
    pub camera: &'a Pinhole,
    /// Frame a's capture.
    pub a: &'a Capture,
    /// Frame b's capture.
    pub b: &'a Capture,
}

/// Where one pixel of frame a goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Landing {
    /// Seen at `(x, y)` in frame b, visibly.
    Visible(f64, f64),
    /// Lands at `(x, y)` (maybe outside the frame) but something else is seen there.
    Hidden(f64, f64),
    /// Behind the camera, or the solve did not converge.
    Lost,
}

impl Pair<'_> {
    /// Where the point seen at frame a's pixel (`x`, `y`) is seen in frame b; `moving` false
    /// uses the static scene only. Also returns what frame a's ray hit.
    pub fn land(&self, x: f64, y: f64, moving: bool) -> (Landing, Hit) {
        let t_a = self.a.row_time(y, self.camera.height);
        let (pose_a, posed_a) = (Pose::at(self.motion, t_a), self.scene.at(t_a));
        self.land_from(&pose_a, &posed_a, (x, y), y, moving, None)
    }

    /// As [`Pair::land`] with frame a's pose and posed scene at row `y`'s instant given, and the
    /// landing solve started from row `y_guess` of frame b (any start converges; a neighbour's
    /// landing row converges fastest).
    /// `table_b`, when given, evaluates frame b's poses (exactly, faster).
    fn land_from(
        &self,
        pose_a: &Pose,
        posed_a: &Posed<'_>,
        (x, y): (f64, f64),
        y_guess: f64,
        moving: bool,
        table_b: Option<&MotionTable<'_>>,
    ) -> (Landing, Hit) {
        let hit = posed_a.cast(&pose_a.centre, &(pose_a.rotation * self.camera.ray(x, y)), moving);
        (self.land_hit(&hit, y_guess, moving, table_b), hit)
    }

    /// Frame b's tabulated trajectory: a knot per row from half a frame before it to half after.
    fn table_b(&self) -> MotionTable<'_> {
        let h = self.camera.height;
        let row = self.b.skew / h as f64;
        let t0 = self.b.row_time(-(h as f64) / 2.0, h);
        MotionTable::new(self.motion, t0, row.max(1e-9), 2 * h + 1)
    }

    fn land_hit(
        &self,
        hit: &Hit,
        y_start: f64,
        moving: bool,
        table_b: Option<&MotionTable<'_>>,
    ) -> Landing {
        let (w, h) = (self.camera.width, self.camera.height);
        let mut y_b = y_start;
        let mut found = None;
        for _ in 0..MAX_ITERATIONS {
            let t = self.b.row_time(y_b, h);
            let pose = table_b
                .map_or_else(|| Pose::at(self.motion, t), |table| Pose::from_table(table, t));
            let in_camera = match self.scene.point_at(hit, t) {
                ScenePoint::Point(p) => pose.to_camera(&p),
                ScenePoint::Direction(d) => pose.direction_to_camera(&d),
            };
            let Some((px, py)) = self.camera.project(&in_camera) else { return Landing::Lost };
            if !(px.is_finite() && py.is_finite()) || py.abs() > 1e7 {
                return Landing::Lost;
            }
            let converged = (py - y_b).abs() < ROW_TOLERANCE;
            y_b = py;
            if converged {
                found = Some((px, py, t, pose));
                break;
            }
        }
        let Some((px, py, t, pose)) = found else { return Landing::Lost };
        if !in_frame(px, py, w, h) {
            return Landing::Hidden(px, py);
        }
        let seen =
            self.scene.at(t).cast(&pose.centre, &(pose.rotation * self.camera.ray(px, py)), moving);
        let same = match (hit, seen) {
            (Hit::Infinity(_), Hit::Infinity(_)) => true,
            (Hit::Surface { index: i, local: a, .. }, Hit::Surface { index: j, local: b, .. }) => {
                *i == j && (a.0 - b.0).abs() < SAME_POINT_M && (a.1 - b.1).abs() < SAME_POINT_M
            }
            _ => false,
        };
        if same { Landing::Visible(px, py) } else { Landing::Hidden(px, py) }
    }

    /// The whole ground truth; `rng` picks the matched points.
    pub fn truth(&self, rng: &mut Rng) -> Truth {
        let (w, h) = (self.camera.width, self.camera.height);
        let mut flow = vec![0.0f32; 2 * w * h];
        let mut valid = vec![false; w * h];
        let mut camera_flow = vec![0.0f32; 2 * w * h];
        let mut camera_valid = vec![false; w * h];
        let mut moving_pixels = 0usize;
        let table_b = self.table_b();
        for y in 0..h {
            let yf = y as f64;
            let t_a = self.a.row_time(yf, h);
            let (pose_a, posed_a) = (Pose::at(self.motion, t_a), self.scene.at(t_a));
            let mut guess = yf;
            for x in 0..w {
                let i = y * w + x;
                let xf = x as f64;
                let (landing, hit) =
                    self.land_from(&pose_a, &posed_a, (xf, yf), guess, true, Some(&table_b));
                if let Landing::Visible(_, py) | Landing::Hidden(_, py) = landing {
                    guess = py;
                }
                if let Landing::Visible(px, py) = landing {
                    flow[2 * i] = (px - xf) as f32;
                    flow[2 * i + 1] = (py - yf) as f32;
                    valid[i] = true;
                }
                let moving =
                    matches!(hit, Hit::Surface { index, .. } if self.scene.is_moving(index));
                moving_pixels += usize::from(moving);
                // The static scene's landing is the same as above wherever a static point is seen.
                let static_landing = if moving {
                    self.land_from(&pose_a, &posed_a, (xf, yf), guess, false, Some(&table_b)).0
                } else {
                    landing
                };
                let in_view = match static_landing {
                    Landing::Visible(px, py) => Some((px, py)),
                    // Hidden by a mover in b is still the camera's motion.
                    Landing::Hidden(px, py) if in_frame(px, py, w, h) => Some((px, py)),
                    _ => None,
                };
                if let Some((px, py)) = in_view {
                    camera_flow[2 * i] = (px - xf) as f32;
                    camera_flow[2 * i + 1] = (py - yf) as f32;
                    camera_valid[i] = true;
                }
            }
        }
        let points = self.points(rng);
        Truth {
            width: w,
            height: h,
            flow,
            valid,
            camera_flow,
            camera_valid,
            points,
            moving_fraction: moving_pixels as f64 / (w * h) as f64,
        }
    }

    /// Up to one static, visible point pair per cell of a 3 × 3 grid (sub-pixel positions in a).
    pub fn points(&self, rng: &mut Rng) -> Vec<[f64; 4]> {
        let (w, h) = (self.camera.width as f64, self.camera.height as f64);
        let mut points = Vec::new();
        for cy in 0..3 {
            for cx in 0..3 {
                for _ in 0..60 {
                    let x = (cx as f64 + rng.range(0.1, 0.9)) * (w - 1.0) / 3.0;
                    let y = (cy as f64 + rng.range(0.1, 0.9)) * (h - 1.0) / 3.0;
                    let (landing, hit) = self.land(x, y, true);
                    let is_static =
                        !matches!(hit, Hit::Surface { index, .. } if self.scene.is_moving(index));
                    if let (Landing::Visible(px, py), true) = (landing, is_static) {
                        points.push([x, y, px, py]);
                        break;
                    }
                }
            }
        }
        points
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{ObjectMotion, ShakeRanges};
    use crate::scene::{Background, Shape, Surface};
    use crate::texture::Texture;
    use nalgebra::{Matrix3, Vector3};

    fn flat() -> Texture {
        Texture::Flat { colour: [0.5; 3], grain: 0.0, seed: 0 }
    }

    fn background_only() -> Scene {
        Scene {
            background: Background {
                sky: flat(),
                land: flat(),
                horizon: 0.0,
                units_per_radian: 10.0,
            },
            surfaces: vec![],
        }
    }

    const CAMERA: [f64; 5] = [573.85, 575.04, 406.0, 309.0, -0.7];

    #[test]
    fn still_camera_still_scene_has_zero_flow_everywhere() {
        let cam = Pinhole::new(80, 60, CAMERA.map(|v| v / 10.0));
        let a = Capture { start: 0.0, skew: 0.033, exposure: 0.01, mid_exposure: false };
        let b = Capture { start: 0.0333, ..a };
        let scene = background_only();
        let pair =
            Pair { scene: &scene, motion: &CameraMotion::still(), camera: &cam, a: &a, b: &b };
        let t = pair.truth(&mut Rng::new(0, 0));
        assert!(t.valid.iter().all(|v| *v));
        assert!(t.flow.iter().all(|v| v.abs() < 1e-9));
        assert_eq!(t.points.len(), 9);
    }

    #[test]
    fn the_landing_row_satisfies_frame_b_rolling_shutter() {
        let cam = Pinhole::new(800, 600, CAMERA);
        let motion = CameraMotion::shake(&mut Rng::new(11, 0), &ShakeRanges::HANDHELD, true);
        let a = Capture { start: 0.1, skew: 0.0333, exposure: 0.01, mid_exposure: false };
        let b = Capture { start: 0.1 + 1.0 / 30.0, ..a };
        let scene = Scene::random(
            &mut Rng::new(11, 1),
            &crate::scene::SceneRanges::DEFAULT,
            574.0,
            cam.half_fov(),
            &[],
        );
        let pair = Pair { scene: &scene, motion: &motion, camera: &cam, a: &a, b: &b };
        for (x, y) in [(100.0, 50.0), (400.0, 300.0), (700.0, 550.0)] {
            let (landing, hit) = pair.land(x, y, true);
            let (Landing::Visible(px, py) | Landing::Hidden(px, py)) = landing else {
                panic!("lost")
            };
            // Re-project the hit point with the pose at frame b's time of row py.
            let t = b.row_time(py, 600);
            let pose = Pose::at(&motion, t);
            let q = match scene.point_at(&hit, t) {
                ScenePoint::Point(p) => pose.to_camera(&p),
                ScenePoint::Direction(d) => pose.direction_to_camera(&d),
            };
            let (qx, qy) = cam.project(&q).unwrap();
            assert!((qx - px).abs() < 1e-6 && (qy - py).abs() < 1e-6);
        }
    }

    #[test]
    fn an_object_in_front_hides_what_was_behind_it() {
        // A plane at 2 m sliding right at 3 m/s in front of the background: background pixels
        // that it covers in frame b are hidden; its own pixels move with it.
        let cam = Pinhole::new(80, 60, CAMERA.map(|v| v / 10.0));
        let a = Capture { start: 0.0, skew: 0.0, exposure: 0.01, mid_exposure: false };
        let b = Capture { start: 0.1, ..a };
        let mut scene = background_only();
        scene.surfaces.push(Surface {
            shape: Shape::Rect { half_width: 0.3, half_height: 0.3 },
            motion: ObjectMotion {
                velocity: Vector3::new(3.0, 0.0, 0.0),
                ..ObjectMotion::fixed(
                    Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0),
                    Vector3::new(-0.15, 0.0, 2.0),
                )
            },
            texture: flat(),
            units_per_metre: 1.0,
        });
        let pair =
            Pair { scene: &scene, motion: &CameraMotion::still(), camera: &cam, a: &a, b: &b };
        let t = pair.truth(&mut Rng::new(0, 0));
        // Moving 0.3 m at 2 m depth with f = 57.4 px: 8.6 px to the right.
        let centre = 30 * 80 + 36; // on the plane in a
        assert!(t.valid[centre], "the plane's own pixel is visible in b");
        assert!((t.flow[2 * centre] - 8.61).abs() < 0.02, "{}", t.flow[2 * centre]);
        let covered = 30 * 80 + 47; // background in a, under the plane in b
        assert!(
            !t.valid[covered] && t.camera_valid[covered],
            "hidden in b, but the camera's motion is defined"
        );
        assert!(t.moving_fraction > 0.0);
    }
}
