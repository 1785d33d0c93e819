//! The phone's continuous trajectory: orientation and position as closed-form functions of
//! time, so that the renderer, the ground truth and the gyroscope all read the same motion
//! exactly, at any instant, with no integration error.
//!
//! Conventions (those of `docs/conventions.md`): camera axes x right, y down, z forward; the
//! orientation `R(t)` maps camera axes to world axes (`C(t) = R(t)ᵀ` maps world to camera), and
//! `R(t) = exp([θ(t)]×)` with `θ(t)` a rotation vector that is a constant plus a slow pan plus a
//! sum of sinusoids (the hand-shake spectrum). The body rate in camera axes,
//! `[ω]× = Rᵀ Ṙ`, is `ω = J_r(θ) θ̇` with `J_r` the right Jacobian of SO(3). Times are seconds
//! from the sample's origin.

use std::f64::consts::TAU;

use nalgebra::{Matrix3, Vector3};

use crate::rng::Rng;

/// `a · sin(2π f t + φ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sinusoid {
    /// Amplitude (rad for rotation, m for translation).
    pub amplitude: f64,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Phase, rad.
    pub phase: f64,
}

impl Sinusoid {
    fn value(&self, t: f64) -> f64 {
        self.amplitude * (TAU * self.frequency_hz * t + self.phase).sin()
    }

    fn derivative(&self, t: f64) -> f64 {
        self.amplitude * TAU * self.frequency_hz * (TAU * self.frequency_hz * t + self.phase).cos()
    }
}

/// One coordinate: `offset + rate · t + Σ sinusoids`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Signal {
    /// Value at `t = 0` apart from the sinusoids.
    pub offset: f64,
    /// Linear drift per second (a slow pan, a walk).
    pub rate: f64,
    /// The oscillating part.
    pub terms: Vec<Sinusoid>,
}

impl Signal {
    /// The value at `t` s.
    pub fn value(&self, t: f64) -> f64 {
        self.offset + self.rate * t + self.terms.iter().map(|s| s.value(t)).sum::<f64>()
    }

    /// The time derivative at `t` s.
    pub fn derivative(&self, t: f64) -> f64 {
        self.rate + self.terms.iter().map(|s| s.derivative(t)).sum::<f64>()
    }
}

/// The camera's motion: rotation vector `θ(t)` (rad) and centre `c(t)` (m), world axes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CameraMotion {
    /// `θ(t)` per axis.
    pub rotation: [Signal; 3],
    /// `c(t)` per axis.
    pub position: [Signal; 3],
}

/// The ranges the hand-shake generator draws from (documented in `docs/synth.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShakeRanges {
    /// Peak body rate of one sinusoid of the rotation, rad/s (log-uniform between the two).
    pub rate_amplitude: (f64, f64),
    /// Frequencies of the shake, Hz (physiological tremor and hand motion: 1–12 Hz).
    pub frequency_hz: (f64, f64),
    /// Sinusoids per axis.
    pub terms: usize,
    /// Slow pan per axis, rad/s (uniform in ± this).
    pub pan_rate: f64,
    /// Translation: peak speed of one sinusoid, m/s, and walking speed, m/s (uniform in ±).
    pub translation_speed: f64,
    /// Walking drift, m/s (uniform in ± this, per axis).
    pub walk_speed: f64,
}

impl ShakeRanges {
    /// A hand-held phone: up to ~0.6 rad/s of shake per term, a little pan and walk.
    pub const HANDHELD: Self = Self {
        rate_amplitude: (0.02, 0.25),
        frequency_hz: (1.0, 12.0),
        terms: 3,
        pan_rate: 0.05,
        translation_speed: 0.03,
        walk_speed: 0.3,
    };
}

impl CameraMotion {
    /// At rest, looking along the world's +z.
    pub fn still() -> Self {
        Self::default()
    }

    /// A random hand-shake trajectory; `translation` false gives a pure rotation about the
    /// camera centre.
    pub fn shake(rng: &mut Rng, ranges: &ShakeRanges, translation: bool) -> Self {
        let mut rotation: [Signal; 3] = Default::default();
        let mut position: [Signal; 3] = Default::default();
        for axis in 0..3 {
            // Roll (about the optical axis) is weaker in a hand than pitch and yaw.
            let weight = if axis == 2 { 0.5 } else { 1.0 };
            let r = &mut rotation[axis];
            r.offset = rng.range(-0.05, 0.05);
            r.rate = rng.range(-ranges.pan_rate, ranges.pan_rate) * weight;
            for _ in 0..ranges.terms {
                let f = rng.log_range(ranges.frequency_hz.0, ranges.frequency_hz.1);
                let peak_rate =
                    rng.log_range(ranges.rate_amplitude.0, ranges.rate_amplitude.1) * weight;
                r.terms.push(Sinusoid {
                    amplitude: peak_rate / (TAU * f),
                    frequency_hz: f,
                    phase: rng.range(0.0, TAU),
                });
            }
            if translation {
                let p = &mut position[axis];
                p.rate = rng.range(-ranges.walk_speed, ranges.walk_speed)
                    * if axis == 1 { 0.2 } else { 1.0 };
                for _ in 0..2 {
                    let f = rng.log_range(0.5, 4.0);
                    let speed = rng.range(0.0, ranges.translation_speed);
                    p.terms.push(Sinusoid {
                        amplitude: speed / (TAU * f),
                        frequency_hz: f,
                        phase: rng.range(0.0, TAU),
                    });
                }
            }
        }
        Self { rotation, position }
    }

    /// The rotation vector `θ(t)`.
    pub fn theta(&self, t: f64) -> Vector3<f64> {
        Vector3::new(
            self.rotation[0].value(t),
            self.rotation[1].value(t),
            self.rotation[2].value(t),
        )
    }

    /// Camera-to-world rotation `R(t)`.
    pub fn camera_to_world(&self, t: f64) -> Matrix3<f64> {
        exp_so3(&self.theta(t))
    }

    /// The camera centre `c(t)`, world, m.
    pub fn centre(&self, t: f64) -> Vector3<f64> {
        Vector3::new(
            self.position[0].value(t),
            self.position[1].value(t),
            self.position[2].value(t),
        )
    }

    /// Body rate in camera axes at `t`, rad/s: `ω = J_r(θ) θ̇`.
    pub fn body_rate(&self, t: f64) -> Vector3<f64> {
        let theta = self.theta(t);
        let dtheta = Vector3::new(
            self.rotation[0].derivative(t),
            self.rotation[1].derivative(t),
            self.rotation[2].derivative(t),
        );
        right_jacobian(&theta) * dtheta
    }
}

/// The trajectory tabulated at regular instants, for many exact evaluations near them (the
/// ground truth's landing-row solve evaluates the pose at every pixel): the sine and cosine of
/// every sinusoid's phase at each knot, then `sin(φ + x) = sin φ cos x + cos φ sin x` with the
/// Taylor series of the small phase offset `x`, exact to f64 rounding (|x| ≤ 0.05 rad, the
/// series to x⁹). Times far from every knot fall back to the direct evaluation.
#[derive(Clone, Debug)]
pub struct MotionTable<'a> {
    motion: &'a CameraMotion,
    t0: f64,
    dt: f64,
    /// Every sinusoid, rotation axes then position axes: (signal index 0..6, 2πf, amplitude).
    terms: Vec<(usize, f64, f64)>,
    /// Per knot, (sin, cos) of every term's phase.
    knots: Vec<Vec<(f64, f64)>>,
    /// The largest 2πf of the terms: how far from a knot the series stays exact.
    fastest: f64,
}

/// Largest phase offset from a knot the table serves, rad.
const TABLE_MAX_PHASE: f64 = 0.05;

impl<'a> MotionTable<'a> {
    /// Knots at `t0 + k·dt`, `k = 0..count`.
    pub fn new(motion: &'a CameraMotion, t0: f64, dt: f64, count: usize) -> Self {
        let signals = motion.rotation.iter().chain(&motion.position);
        let terms: Vec<(usize, f64, f64)> = signals
            .enumerate()
            .flat_map(|(i, s)| s.terms.iter().map(move |t| (i, TAU * t.frequency_hz, t.amplitude)))
            .collect();
        let phases: Vec<f64> = motion
            .rotation
            .iter()
            .chain(&motion.position)
            .flat_map(|s| s.terms.iter().map(|t| t.phase))
            .collect();
        let knots = (0..count)
            .map(|k| {
                let t = t0 + k as f64 * dt;
                terms.iter().zip(&phases).map(|((_, w, _), p)| (w * t + p).sin_cos()).collect()
            })
            .collect();
        let fastest = terms.iter().map(|(_, w, _)| *w).fold(0.0, f64::max);
        Self { motion, t0, dt, terms, knots, fastest }
    }

    /// The camera-to-world rotation and centre at `t` s, as [`CameraMotion::camera_to_world`]
    /// and [`CameraMotion::centre`] give them.
    pub fn pose(&self, t: f64) -> (Matrix3<f64>, Vector3<f64>) {
        let k = ((t - self.t0) / self.dt).round();
        let knot = (k >= 0.0).then(|| self.knots.get(k as usize)).flatten();
        let delta = t - (self.t0 + k * self.dt);
        let Some(knot) = knot.filter(|_| (self.fastest * delta).abs() <= TABLE_MAX_PHASE) else {
            return (self.motion.camera_to_world(t), self.motion.centre(t));
        };
        let m = self.motion;
        let mut v = [0.0; 6];
        for (i, s) in m.rotation.iter().chain(&m.position).enumerate() {
            v[i] = s.offset + s.rate * t;
        }
        for ((i, w, a), (sin_p, cos_p)) in self.terms.iter().zip(knot) {
            let x = w * delta;
            let x2 = x * x;
            let sin_x =
                x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
            let cos_x = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0)));
            v[*i] += a * (sin_p * cos_x + cos_p * sin_x);
        }
        (exp_so3(&Vector3::new(v[0], v[1], v[2])), Vector3::new(v[3], v[4], v[5]))
    }
}

/// A rigid object's own motion: `X(t) = exp([ω t]×) R₀ x + T₀ + v t` for a point `x` of its
/// local frame (constant angular and linear velocity, world axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectMotion {
    /// Local → world rotation at `t = 0`.
    pub rotation: Matrix3<f64>,
    /// Local origin in the world at `t = 0`, m.
    pub origin: Vector3<f64>,
    /// Angular velocity, world axes, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Linear velocity, m/s.
    pub velocity: Vector3<f64>,
}

impl ObjectMotion {
    /// An object that does not move.
    pub fn fixed(rotation: Matrix3<f64>, origin: Vector3<f64>) -> Self {
        Self { rotation, origin, angular_velocity: Vector3::zeros(), velocity: Vector3::zeros() }
    }

    /// Whether the object moves.
    pub fn is_moving(&self) -> bool {
        self.angular_velocity != Vector3::zeros() || self.velocity != Vector3::zeros()
    }

    /// Local → world rotation and origin at `t`.
    pub fn pose(&self, t: f64) -> (Matrix3<f64>, Vector3<f64>) {
        if !self.is_moving() {
            return (self.rotation, self.origin);
        }
        (exp_so3(&(self.angular_velocity * t)) * self.rotation, self.origin + self.velocity * t)
    }
}

/// `[v]×`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `exp([θ]×)` (Rodrigues), with the Taylor forms of the coefficients near 0.
pub fn exp_so3(theta: &Vector3<f64>) -> Matrix3<f64> {
    let a2 = theta.norm_squared();
    let (s, c) = if a2 < 1e-8 {
        (1.0 - a2 / 6.0 + a2 * a2 / 120.0, 0.5 - a2 / 24.0 + a2 * a2 / 720.0)
    } else {
        let a = a2.sqrt();
        (a.sin() / a, (1.0 - a.cos()) / a2)
    };
    let k = skew(theta);
    Matrix3::identity() + k * s + k * k * c
}

/// The right Jacobian `J_r(θ) = I − (1 − cos a)/a² [θ]× + (a − sin a)/a³ [θ]×²`.
pub fn right_jacobian(theta: &Vector3<f64>) -> Matrix3<f64> {
    let a2 = theta.norm_squared();
    let (b, c) = if a2 < 1e-8 {
        (0.5 - a2 / 24.0 + a2 * a2 / 720.0, 1.0 / 6.0 - a2 / 120.0 + a2 * a2 / 5040.0)
    } else {
        let a = a2.sqrt();
        ((1.0 - a.cos()) / a2, (a - a.sin()) / (a2 * a))
    };
    let k = skew(theta);
    Matrix3::identity() - k * b + k * k * c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_rate_is_the_derivative_of_the_orientation() {
        let mut rng = Rng::new(3, 0);
        let m = CameraMotion::shake(&mut rng, &ShakeRanges::HANDHELD, true);
        let h = 1e-6;
        for t in [0.0, 0.0371, 0.2, 0.5] {
            // [ω]× = Rᵀ Ṙ by a central difference.
            let d = (m.camera_to_world(t + h) - m.camera_to_world(t - h)) / (2.0 * h);
            let w = m.camera_to_world(t).transpose() * d;
            let numeric = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            assert!(
                (numeric - m.body_rate(t)).norm() < 1e-7,
                "t={t}: {numeric} vs {}",
                m.body_rate(t)
            );
        }
    }

    #[test]
    fn exp_is_orthonormal_and_small_angles_are_continuous() {
        for theta in [
            Vector3::new(1e-9, -2e-9, 3e-10),
            Vector3::new(1e-4, 0.0, 0.0),
            Vector3::new(0.3, -1.2, 2.0),
        ] {
            let r = exp_so3(&theta);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
            assert!((r.determinant() - 1.0).abs() < 1e-14);
            assert!((r * theta - theta).norm() < 1e-15 * (1.0 + theta.norm()), "the axis is fixed");
        }
        let near = Vector3::new(0.99e-4, 0.0, 0.0);
        let (a, b) = (exp_so3(&near), exp_so3(&(near * 1.0202)));
        assert!((a - b).norm() < 3e-6);
        assert!((right_jacobian(&near) - right_jacobian(&(near * 1.0202))).norm() < 3e-6);
    }

    #[test]
    fn the_table_gives_the_direct_pose() {
        let m = CameraMotion::shake(&mut Rng::new(8, 0), &ShakeRanges::HANDHELD, true);
        let table = MotionTable::new(&m, 0.2, 5.5e-5, 1200);
        for t in [0.2, 0.2 + 2.6e-5, 0.21234567, 0.2659, 0.19, 0.5] {
            let (r, c) = table.pose(t);
            assert!((r - m.camera_to_world(t)).norm() < 1e-14, "t={t}");
            assert!((c - m.centre(t)).norm() < 1e-14, "t={t}");
        }
    }

    #[test]
    fn object_motion_moves_only_when_asked() {
        let fixed = ObjectMotion::fixed(Matrix3::identity(), Vector3::new(0.0, 0.0, 5.0));
        assert!(!fixed.is_moving());
        assert_eq!(fixed.pose(1.0).1, Vector3::new(0.0, 0.0, 5.0));
        let moving = ObjectMotion { velocity: Vector3::new(1.0, 0.0, 0.0), ..fixed };
        assert_eq!(moving.pose(0.5).1, Vector3::new(0.5, 0.0, 5.0));
    }
}
