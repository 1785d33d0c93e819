//! The synthetic camera: pinhole intrinsics, rolling-shutter row times, and the pose of the
//! camera at any instant of the trajectory. Independent of `gyrofuse-core`'s camera model: it
//! restates the documented conventions (pixel centres at integer coordinates; row `y` of a
//! stream covering the whole readout starts exposing at `timestamp + skew · y / H`, plus half
//! the exposure when rows are taken at mid-exposure).

use nalgebra::{Matrix3, Vector3};

use crate::motion::CameraMotion;

/// Pinhole intrinsics and stream size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// Stream width, px.
    pub width: usize,
    /// Stream height, px.
    pub height: usize,
    /// `K` (fx, skew, cx; 0, fy, cy; 0, 0, 1), px.
    pub k: Matrix3<f64>,
    /// `K⁻¹`.
    pub k_inv: Matrix3<f64>,
}

impl Pinhole {
    /// From `fx, fy, cx, cy, skew` at the stream size.
    pub fn new(width: usize, height: usize, [fx, fy, cx, cy, s]: [f64; 5]) -> Self {
        let k = Matrix3::new(fx, s, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
        let k_inv = k.try_inverse().unwrap_or_else(Matrix3::identity);
        Self { width, height, k, k_inv }
    }

    /// Unit camera-axis ray through pixel (`x`, `y`).
    pub fn ray(&self, x: f64, y: f64) -> Vector3<f64> {
        (self.k_inv * Vector3::new(x, y, 1.0)).normalize()
    }

    /// The pixel a camera-axis point projects to, `None` behind the camera.
    pub fn project(&self, p: &Vector3<f64>) -> Option<(f64, f64)> {
        if p.z <= 1e-12 {
            return None;
        }
        let q = self.k * p;
        Some((q.x / q.z, q.y / q.z))
    }

    /// Tangents of the half fields of view, (x, y).
    pub fn half_fov(&self) -> (f64, f64) {
        let (fx, fy) = (self.k[(0, 0)], self.k[(1, 1)]);
        (0.5 * self.width as f64 / fx, 0.5 * self.height as f64 / fy)
    }
}

/// One frame's capture: times in seconds from the sample's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capture {
    /// `android.sensor.timestamp`: exposure start of the first row, s.
    pub start: f64,
    /// Rolling-shutter skew (first row to one past the last), s.
    pub skew: f64,
    /// Exposure time, s.
    pub exposure: f64,
    /// Rows are taken at mid-exposure (else at exposure start).
    pub mid_exposure: bool,
}

impl Capture {
    /// The instant row `y` (continuous, stream px) is taken, s.
    pub fn row_time(&self, y: f64, height: usize) -> f64 {
        let mid = if self.mid_exposure { 0.5 * self.exposure } else { 0.0 };
        self.start + self.skew * y / height as f64 + mid
    }

    /// The exposure window of row `y`: its start, s.
    pub fn row_exposure_start(&self, y: f64, height: usize) -> f64 {
        self.start + self.skew * y / height as f64
    }
}

/// The camera's pose at one instant: camera→world rotation and centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Camera → world.
    pub rotation: Matrix3<f64>,
    /// Centre, world, m.
    pub centre: Vector3<f64>,
}

impl Pose {
    /// The pose of `motion` at `t` s.
    pub fn at(motion: &CameraMotion, t: f64) -> Self {
        Self { rotation: motion.camera_to_world(t), centre: motion.centre(t) }
    }

    /// The pose from a table of the trajectory (see [`super::motion::MotionTable`]).
    pub fn from_table(table: &super::motion::MotionTable<'_>, t: f64) -> Self {
        let (rotation, centre) = table.pose(t);
        Self { rotation, centre }
    }

    /// A world point in camera axes.
    pub fn to_camera(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * (p - self.centre)
    }

    /// A world direction in camera axes.
    pub fn direction_to_camera(&self, d: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_and_projection_invert() {
        let cam = Pinhole::new(800, 600, [573.85, 575.04, 406.0, 309.0, -0.7]);
        let (x, y) = cam.project(&(cam.ray(123.25, 456.5) * 3.0)).unwrap();
        assert!((x - 123.25).abs() < 1e-9 && (y - 456.5).abs() < 1e-9);
        assert!(cam.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn row_times_follow_the_skew() {
        let c = Capture { start: 1.0, skew: 0.03, exposure: 0.01, mid_exposure: false };
        assert_eq!(c.row_time(0.0, 600), 1.0);
        assert!((c.row_time(300.0, 600) - 1.015).abs() < 1e-15);
        let m = Capture { mid_exposure: true, ..c };
        assert!((m.row_time(0.0, 600) - 1.005).abs() < 1e-15);
    }
}
