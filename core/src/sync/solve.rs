//! The objective and its minimisation: the robust per-row error of every point match under
//! the gyro's rotations, as a function of the time offset, the readout and (optionally) a gyro
//! bias and the camera's direction of travel.
//!
//! Unknowns `x` (scaled so that one unit moves the predictions by comparable amounts):
//! `x[0]` the offset correction at the centre row, ms; `x[1]` the readout, ms; `x[2..5]` the
//! bias in camera axes, mrad/s; `x[5..7]` the direction of travel (azimuth and elevation, rad,
//! in the first pair's reference axes). A point seen on readout fraction `u` of a frame was read at
//! `base + x[0] + x[1] · (u − u_c)` on the gyro clock, `base` being the frame's timestamp plus
//! the declared offset (plus half the exposure for mid-exposure rows), `u_c` the mean fraction
//! of all points: the offset of the centre row and the readout are then nearly uncorrelated,
//! where the first row's offset and the readout trade off against each other.
//!
//! **Two errors.** Rotation-only ([`Motion::Rotation`]): the transfer error `x̂_b − x_b`, 2-D.
//! Translating ([`Motion::Translation`]): a point at unknown depth seen from a camera that also
//! moves lands on its epipolar line, the line through the rotation-only prediction (the point
//! at infinity) and the epipole (the direction of travel seen from frame b's row); the error is
//! the distance from `x_b` to that line, so parallax along it costs nothing. The direction is
//! one for the whole window, fixed in the world: a walk, a drive or a pan past near surfaces
//! keeps its heading over a few hundred ms while the hand turns the camera around it, and the
//! gyro says how it turned. A direction per pair would take along with it the common shift an
//! offset error gives each pair, which is the offset's signal.

use nalgebra::{Matrix2x3, Matrix3, SMatrix, SVector, Vector2, Vector3};

use crate::camera::{CameraModel, ReadoutDirection, RowInstant};
use crate::frame::Frame;
use crate::gyro::GyroHistory;
use crate::rotation;
use crate::sync::observation::PointMatch;
use crate::sync::orientations::{OrientationTable, TableError};

/// How many unknowns there are.
pub(crate) const UNKNOWNS: usize = 7;
/// Unknowns: offset at the centre row (ms), readout (ms), bias (mrad/s, camera axes),
/// direction of travel (azimuth, elevation, rad).
pub(crate) type Unknowns = [f64; UNKNOWNS];
type Normal = SMatrix<f64, UNKNOWNS, UNKNOWNS>;
type Gradient = SVector<f64, UNKNOWNS>;
type Jacobian = SMatrix<f64, 2, UNKNOWNS>;

/// What moves the camera between the rows compared.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Motion<'a> {
    /// Rotation only: the transfer error.
    Rotation,
    /// Rotation and a translation along one world direction: the epipolar error. Per pair,
    /// the rotation `G_p` from the first pair's reference axes to this pair's table's axes.
    Translation(&'a [Matrix3<f64>]),
}

/// The unit direction of azimuth `x[5]` and elevation `x[6]`, rad (z forward, x right, y
/// down, as the camera's axes).
pub(crate) fn direction(x: &Unknowns) -> Vector3<f64> {
    let (sa, ca) = (libm::sin(x[5]), libm::cos(x[5]));
    let (se, ce) = (libm::sin(x[6]), libm::cos(x[6]));
    Vector3::new(ce * sa, se, ce * ca)
}

/// Finite-difference step of the time derivatives, ms (1 µs).
const TIME_STEP_MS: f64 = 1e-3;
/// Finite-difference step of the direction's derivatives, rad.
const DIRECTION_STEP_RAD: f64 = 1e-4;
/// Cost of a point whose prediction falls behind the camera: as if 100 px off.
const BEHIND_ERROR_PX: f64 = 100.0;

/// A jackknife group left out: the pairs `p` with `p % groups == group`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Skip {
    pub(crate) group: usize,
    pub(crate) groups: usize,
}

impl Skip {
    fn skips(&self, p: usize) -> bool {
        self.groups > 0 && p % self.groups == self.group
    }
}

/// What the objective needs of the camera: the projection and each row's readout fraction.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Geometry {
    k: Matrix3<f64>,
    k_inv: Matrix3<f64>,
    pub(crate) device_to_camera: Matrix3<f64>,
    camera: CameraModel,
    rows: f64,
}

impl Geometry {
    pub(crate) fn new(camera: &CameraModel) -> Option<Self> {
        let k = camera.intrinsics().matrix();
        Some(Self {
            k,
            k_inv: k.try_inverse()?,
            device_to_camera: *camera.device_to_camera(),
            camera: *camera,
            rows: f64::from(camera.height()),
        })
    }

    /// Readout fraction of stream row `y` (px, centre convention).
    #[inline]
    pub(crate) fn fraction(&self, y: f32) -> f64 {
        let y = f64::from(y);
        let i = match self.camera.readout_direction() {
            ReadoutDirection::TopToBottom => y,
            ReadoutDirection::BottomToTop => self.rows - 1.0 - y,
        };
        self.camera.row_timing().readout_fraction(i / self.rows)
    }

    /// Gyro-clock time of the frame's first row at the camera's declared offset, ns.
    pub(crate) fn base_ns(&self, frame: &Frame) -> Option<i64> {
        let mid = match self.camera.row_instant() {
            RowInstant::ExposureStart => 0,
            RowInstant::MidExposure => frame.exposure_ns / 2,
        };
        frame.timestamp_ns.checked_add(self.camera.gyro_time_offset_ns())?.checked_add(mid)
    }
}

/// One frame pair as the objective sees it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PairView<'a> {
    pub(crate) base_a_ns: i64,
    pub(crate) base_b_ns: i64,
    /// Gyro-clock interval every allowed unknown keeps the pair's times in, ns.
    pub(crate) window: (i64, i64),
    pub(crate) matches: &'a [PointMatch],
}

/// Sums over the points at one value of the unknowns.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Totals {
    pub(crate) cost: f64,
    pub(crate) weight: f64,
    /// Σ w |∂e/∂x₀|², px² per ms².
    pub(crate) offset_information: f64,
    pub(crate) points: usize,
    pub(crate) inliers: usize,
    pub(crate) inlier_square_px: f64,
}

/// The objective over a set of pairs.
pub(crate) struct Problem<'a, 'h, const N: usize> {
    pub(crate) history: &'h GyroHistory<N>,
    pub(crate) geometry: Geometry,
    pub(crate) pairs: &'a [PairView<'a>],
    pub(crate) u_c: f64,
    pub(crate) scale_px: f64,
    /// Which unknowns move.
    pub(crate) free: [bool; UNKNOWNS],
    /// The model of the camera's motion, and so of the error.
    pub(crate) motion: Motion<'a>,
    /// Bounds of `x[0]` and `x[1]`, ms.
    pub(crate) offset_bounds: (f64, f64),
    pub(crate) readout_bounds: (f64, f64),
    pub(crate) table: &'a mut OrientationTable,
    /// The pair and bias the table holds.
    pub(crate) table_for: Option<(usize, [f64; 3])>,
}

impl<const N: usize> Problem<'_, '_, N> {
    /// Makes the table hold pair `p` at bias `x[2..5]`.
    fn table_for_pair(&mut self, p: usize, x: &Unknowns) -> Result<(), TableError> {
        let bias = [x[2], x[3], x[4]];
        if self.table_for == Some((p, bias)) {
            return Ok(());
        }
        self.table_for = None;
        let Some(pair) = self.pairs.get(p) else { return Err(TableError::TooManySamples) };
        let bias_camera = Vector3::from(bias) * 1e-3;
        let m = self.geometry.device_to_camera;
        self.table.build(self.history, &m, &bias_camera, pair.window.0, pair.window.1)?;
        self.table_for = Some((p, bias));
        Ok(())
    }

    /// Whether every pair can be tabled (at zero bias).
    pub(crate) fn check_pair(&mut self, p: usize) -> Result<(), TableError> {
        self.table_for_pair(p, &[0.0; UNKNOWNS])
    }

    /// The cost summed over every pair but `skip`.
    pub(crate) fn cost(&mut self, x: &Unknowns, skip: Option<Skip>) -> f64 {
        let mut cost = 0.0;
        for p in 0..self.pairs.len() {
            if skip.is_some_and(|s| s.skips(p)) || self.table_for_pair(p, x).is_err() {
                continue;
            }
            let Some(pair) = self.pairs.get(p) else { continue };
            for m in pair.matches {
                let e = self.transfer(p, pair, x, m, (0.0, 0.0)).map(|t| t.error);
                cost += self.rho(e);
            }
        }
        cost
    }

    /// Gauss–Newton normal equations of the IRLS-weighted problem, and the totals at `x`.
    fn normal_equations(&mut self, x: &Unknowns, skip: Option<Skip>) -> (Normal, Gradient, Totals) {
        let (mut a, mut g, mut totals) = (Normal::zeros(), Gradient::zeros(), Totals::default());
        let c2 = self.scale_px * self.scale_px;
        for p in 0..self.pairs.len() {
            if skip.is_some_and(|s| s.skips(p)) || self.table_for_pair(p, x).is_err() {
                continue;
            }
            let Some(pair) = self.pairs.get(p) else { continue };
            for m in pair.matches {
                totals.points += 1;
                let Some(t0) = self.transfer(p, pair, x, m, (0.0, 0.0)) else {
                    totals.cost += self.rho(None);
                    continue;
                };
                let e = t0.error;
                let e2 = e[0] * e[0] + e[1] * e[1];
                let w = 1.0 / (1.0 + e2 / c2);
                totals.cost += self.rho(Some(e));
                totals.weight += w;
                if e2 < 9.0 * c2 {
                    totals.inliers += 1;
                    totals.inlier_square_px += e2;
                }
                let j = self.jacobian(p, pair, x, m, &t0);
                totals.offset_information += w * j.column(0).norm_squared();
                let ev = Vector2::new(e[0], e[1]);
                a += j.transpose() * j * w;
                g += j.transpose() * ev * w;
            }
        }
        (a, g, totals)
    }

    /// ∂e/∂x at `x`: time and direction derivatives by central differences on the table, the
    /// bias's to first order (`q'(t) ≈ q(t) exp(−b (t − t₀))` over a window of a few hundred
    /// ms; for the epipolar error, the transfer's derivative across the line).
    fn jacobian(
        &self,
        pair_index: usize,
        pair: &PairView<'_>,
        x: &Unknowns,
        m: &PointMatch,
        at: &Transfer,
    ) -> Jacobian {
        let mut columns = [Vector2::zeros(); UNKNOWNS];
        let h = TIME_STEP_MS * 1e6;
        let central =
            |plus: Option<Transfer>, minus: Option<Transfer>, step: f64| match (plus, minus) {
                (Some(p), Some(q)) => {
                    (Vector2::from(p.error) - Vector2::from(q.error)) / (2.0 * step)
                }
                _ => Vector2::zeros(),
            };
        let difference = |da: f64, db: f64| {
            central(
                self.transfer(pair_index, pair, x, m, (da, db)),
                self.transfer(pair_index, pair, x, m, (-da, -db)),
                TIME_STEP_MS,
            )
        };
        if self.free[0] {
            columns[0] = difference(h, h);
        }
        if self.free[1] {
            columns[1] = difference(h * (at.u_a - self.u_c), h * (at.u_b - self.u_c));
        }
        if self.free[2] {
            // v' = G r − (t_b − t₀)[G r]× b + (t_a − t₀) G [r]× b, b in rad/s, t in s.
            let (ta, tb) = (at.t_a * 1e-9, at.t_b * 1e-9);
            let dv = -cross_matrix(&at.v) * tb + at.g * cross_matrix(&at.ray) * ta;
            let p = self.geometry.k * at.v;
            let z = p.z;
            let dpi = Matrix2x3::new(1.0 / z, 0.0, -p.x / (z * z), 0.0, 1.0 / z, -p.y / (z * z));
            let d = dpi * self.geometry.k * dv * 1e-3;
            // The epipolar error is the transfer's component across the line (the line's own
            // turn with the bias is second order).
            let across = |c: Vector2<f64>| match at.normal {
                Some(n) => Vector2::new(-n.dot(&c), 0.0),
                None => c,
            };
            (columns[2], columns[3], columns[4]) = (
                across(d.column(0).into()),
                across(d.column(1).into()),
                across(d.column(2).into()),
            );
        }
        if let Motion::Translation(_) = self.motion {
            let (azimuth, elevation) = (self.free[5], self.free[6]);
            let along = |i: usize| {
                let (mut plus, mut minus) = (*x, *x);
                if let (Some(p), Some(q)) = (plus.get_mut(i), minus.get_mut(i)) {
                    *p += DIRECTION_STEP_RAD;
                    *q -= DIRECTION_STEP_RAD;
                }
                central(
                    self.transfer(pair_index, pair, &plus, m, (0.0, 0.0)),
                    self.transfer(pair_index, pair, &minus, m, (0.0, 0.0)),
                    DIRECTION_STEP_RAD,
                )
            };
            if azimuth {
                columns[5] = along(5);
            }
            if elevation {
                columns[6] = along(6);
            }
        }
        Jacobian::from_columns(&columns)
    }

    /// Levenberg–Marquardt from `x` on every pair but `skip`, at most `iterations` steps.
    pub(crate) fn minimise(
        &mut self,
        mut x: Unknowns,
        skip: Option<Skip>,
        iterations: usize,
    ) -> (Unknowns, Totals) {
        let mut lambda = 1e-3;
        for _ in 0..iterations {
            let (a, g, totals) = self.normal_equations(&x, skip);
            let mut stepped = false;
            for _ in 0..10 {
                let Some(step) = self.solve(&a, &g, lambda) else { break };
                let mut next = x;
                for (n, s) in next.iter_mut().zip(step.iter()) {
                    *n += s;
                }
                self.clamp(&mut next);
                if self.cost(&next, skip) < totals.cost {
                    let moved = (next[0] - x[0])
                        .abs()
                        .max((next[1] - x[1]).abs())
                        .max((next[5] - x[5]).abs() * 1e2)
                        .max((next[6] - x[6]).abs() * 1e2);
                    x = next;
                    lambda = (lambda / 3.0).max(1e-9);
                    stepped = moved > 1e-5;
                    break;
                }
                lambda *= 8.0;
            }
            if !stepped {
                break;
            }
        }
        let (_, _, totals) = self.normal_equations(&x, skip);
        (x, totals)
    }

    /// The damped step, only in the free unknowns.
    fn solve(&self, a: &Normal, g: &Gradient, lambda: f64) -> Option<Gradient> {
        let free = Gradient::from_iterator(self.free.iter().map(|&f| if f { 1.0 } else { 0.0 }));
        // Fixed unknowns: their rows and columns zeroed, 1 on the diagonal, 0 on the right.
        let mut m = a.component_mul(&(free * free.transpose()));
        let diagonal = a.diagonal().component_mul(&free) * lambda
            + free * 1e-12
            + (Gradient::repeat(1.0) - free);
        m += Normal::from_diagonal(&diagonal);
        let step = m.cholesky()?.solve(&-g.component_mul(&free));
        step.iter().all(|v| v.is_finite()).then_some(step)
    }

    pub(crate) fn clamp(&self, x: &mut Unknowns) {
        x[0] = x[0].clamp(self.offset_bounds.0, self.offset_bounds.1);
        x[1] = x[1].clamp(self.readout_bounds.0, self.readout_bounds.1);
    }

    /// The Cauchy loss of one error (`None`: behind the camera).
    #[inline]
    fn rho(&self, e: Option<[f64; 2]>) -> f64 {
        let c2 = self.scale_px * self.scale_px;
        let e2 = e.map_or(BEHIND_ERROR_PX * BEHIND_ERROR_PX, |e| e[0] * e[0] + e[1] * e[1]);
        c2 * libm::log1p(e2 / c2)
    }

    /// Where `m.a` lands in frame b at `x`, minus `m.b` (the rotation-only error), or the
    /// distance of `m.b` from its epipolar line (the translating one, as `[d, 0]`); `shift`
    /// moves frame a's and frame b's instants by that many ns (for the derivatives). `None`
    /// when it lands behind the camera.
    #[inline]
    fn transfer(
        &self,
        pair_index: usize,
        pair: &PairView<'_>,
        x: &Unknowns,
        m: &PointMatch,
        shift: (f64, f64),
    ) -> Option<Transfer> {
        let (u_a, u_b) = (self.geometry.fraction(m.a[1]), self.geometry.fraction(m.b[1]));
        let (offset, readout) = (x[0] * 1e6, x[1] * 1e6);
        let t_a = self.table.local(pair.base_a_ns) + offset + readout * (u_a - self.u_c) + shift.0;
        let t_b = self.table.local(pair.base_b_ns) + offset + readout * (u_b - self.u_c) + shift.1;
        let (q_a, q_b) = (self.table.at(t_a), self.table.at(t_b));
        let g = rotation::to_matrix(&(q_b.inverse() * q_a));
        let ray = self.geometry.k_inv * Vector3::new(f64::from(m.a[0]), f64::from(m.a[1]), 1.0);
        let v = g * ray;
        let p = self.geometry.k * v;
        if p.z.is_nan() || p.z <= 1e-9 {
            return None;
        }
        let landed = Vector2::new(p.x / p.z, p.y / p.z);
        let seen = Vector2::new(f64::from(m.b[0]), f64::from(m.b[1]));
        let mut error = [landed.x - seen.x, landed.y - seen.y];
        let mut normal = None;
        if let Motion::Translation(references) = self.motion {
            // The epipole: the direction of travel seen from frame b's row.
            let reference = references.get(pair_index).copied().unwrap_or_else(Matrix3::identity);
            let travel =
                self.geometry.k * q_b.inverse_transform_vector(&(reference * direction(x)));
            let line = Vector3::new(landed.x, landed.y, 1.0).cross(&travel);
            let across = libm::hypot(line.x, line.y);
            // At the epipole itself every line passes: the point is where it was predicted.
            if across > 1e-12 * travel.norm() {
                let n = Vector2::new(line.x, line.y) / across;
                // Signed distance of x_b from the line, along the line's normal.
                error = [n.dot(&(seen - landed)), 0.0];
                normal = Some(n);
            } else {
                error = [0.0, 0.0];
            }
        }
        error.iter().all(|e| e.is_finite()).then_some(Transfer {
            error,
            normal,
            u_a,
            u_b,
            t_a,
            t_b,
            g,
            ray,
            v,
        })
    }
}

/// One point's transfer and what its derivatives reuse.
#[derive(Clone, Copy, Debug)]
struct Transfer {
    error: [f64; 2],
    u_a: f64,
    u_b: f64,
    /// Table times, ns after its first sample.
    t_a: f64,
    t_b: f64,
    g: Matrix3<f64>,
    ray: Vector3<f64>,
    v: Vector3<f64>,
    /// The unit normal of the epipolar line in frame b (translating model).
    normal: Option<Vector2<f64>>,
}

fn cross_matrix(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}
