//! [`SyncEstimator`]: a sliding window of frame pairs with their point matches, and the
//! estimate of the gyro time offset and readout they give.
//!
//! Cost: [`SyncEstimator::add_pair`] is O(matches); [`SyncEstimator::estimate`] is
//! O(pairs · points · (grid points + iterations · (pairs + 1))) with every factor bounded by
//! the capacities and [`SyncConfig`]'s limits, and it allocates nothing.

use heapless::{Deque, Vec};
use nalgebra::Vector3;

use crate::camera::CameraModel;
use crate::frame::Frame;
use crate::gyro::GyroHistory;
use crate::integrate::{Integrator, relative_rotation};
use crate::rotation;
use crate::sync::config::{MAX_GRID_POINTS, SyncConfig, SyncError};
use crate::sync::observation::PointMatch;
use crate::sync::orientations::{OrientationTable, TableError, table_origin};
use crate::sync::solve::{Geometry, Motion, PairView, Problem, Skip, UNKNOWNS, Unknowns};

/// Golden-section steps after the grid: the bracket of two grid steps shrinks by 0.618 each.
const GOLDEN_STEPS: usize = 30;
/// Solver steps of each jackknife refit (it starts at the full estimate).
const JACKKNIFE_ITERATIONS: usize = 6;
/// Directions of travel the coarse search tries: a spiral over the half sphere (a direction
/// and its opposite give the same epipolar lines), about 18° apart.
const DIRECTION_GRID: usize = 48;
/// Most jackknife groups: with more pairs than this, each group leaves out every
/// `groups`-th pair (the delete-d jackknife), which bounds the refits.
const JACKKNIFE_GROUPS: usize = 8;

/// The estimate and how far to trust it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SyncEstimate {
    /// Gyro clock minus camera clock, ns: the camera's declared offset plus the correction.
    pub gyro_time_offset_ns: i64,
    /// Rolling-shutter readout (first row to one past the last row), ns.
    pub readout_ns: i64,
    /// The offset's standard deviation, ns: a jackknife over (up to 8 groups of) the pairs.
    pub offset_std_ns: f64,
    /// The readout's standard deviation, ns (0 when the readout is not estimated).
    pub readout_std_ns: f64,
    /// The gyro's bias, rad/s in device axes (measured = true + bias; zeros when not
    /// estimated).
    pub gyro_bias_rad_s: [f64; 3],
    /// Pairs the estimate used.
    pub pairs_used: usize,
    /// Pairs held whose search window the gyro history no longer (or not yet) covers.
    pub pairs_uncovered: usize,
    /// Point matches used.
    pub points_used: usize,
    /// Share of the matches within 3 robust scales of their prediction.
    pub inlier_fraction: f64,
    /// RMS transfer error of those inliers, px.
    pub inlier_rms_px: f64,
    /// RMS movement of the predictions per ms of offset, px: the motion's information.
    pub sensitivity_px_per_ms: f64,
}

impl SyncEstimate {
    /// `camera` with the estimated offset.
    pub fn camera(&self, camera: &CameraModel) -> CameraModel {
        camera.with_gyro_time_offset(self.gyro_time_offset_ns)
    }

    /// `frame` with the estimated readout as its rolling-shutter skew.
    pub fn frame(&self, frame: &Frame) -> Frame {
        Frame { rolling_shutter_skew_ns: self.readout_ns, ..*frame }
    }
}

/// What [`SyncEstimator::add_pair`] did with a pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AddedPair {
    /// Matches kept.
    pub kept: usize,
    /// Matches dropped: not finite, outside the frame, or beyond the capacity per pair.
    pub dropped: usize,
    /// Whether the oldest pair was let go to make room.
    pub evicted: bool,
}

/// One stored pair.
#[derive(Clone, Debug)]
struct StoredPair<const POINTS: usize> {
    a: Frame,
    b: Frame,
    matches: Vec<PointMatch, POINTS>,
}

/// The last `PAIRS` frame pairs with up to `POINTS` matches each, and the scratch the estimate
/// needs. It is large (about 64 KiB plus 16 B per match): put it in a `static` or a `Box`.
pub struct SyncEstimator<const PAIRS: usize, const POINTS: usize> {
    config: SyncConfig,
    pairs: Deque<StoredPair<POINTS>, PAIRS>,
    table: OrientationTable,
}

impl<const PAIRS: usize, const POINTS: usize> SyncEstimator<PAIRS, POINTS> {
    const CAPACITIES: () = assert!(PAIRS >= 2 && POINTS > 0, "at least two pairs, one point");

    /// An empty estimator.
    pub fn new(config: SyncConfig) -> Result<Self, SyncError> {
        let () = Self::CAPACITIES;
        config.validate()?;
        Ok(Self { config, pairs: Deque::new(), table: OrientationTable::new() })
    }

    /// The configuration.
    pub fn config(&self) -> &SyncConfig {
        &self.config
    }

    /// Pairs held.
    pub fn len(&self) -> usize {
        self.pairs.iter().count()
    }

    /// Whether no pair is held.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Forgets every pair.
    pub fn clear(&mut self) {
        self.pairs.clear();
    }

    /// Holds frames `a` → `b` (their capture results as the camera reported them) with the
    /// points matched between them (stream pixels, see [`PointMatch`]). Matches that are not
    /// finite or fall outside the frame are dropped; beyond `POINTS`, an even subset is kept.
    /// When full, the oldest pair goes. The gyro need not cover the pair yet: [`estimate`]
    /// uses the pairs it covers then.
    ///
    /// [`estimate`]: SyncEstimator::estimate
    pub fn add_pair(
        &mut self,
        camera: &CameraModel,
        a: &Frame,
        b: &Frame,
        matches: &[PointMatch],
    ) -> Result<AddedPair, SyncError> {
        a.validate_with_offset(camera.gyro_time_offset_ns()).map_err(SyncError::FrameA)?;
        b.validate_with_offset(camera.gyro_time_offset_ns()).map_err(SyncError::FrameB)?;
        if b.timestamp_ns <= a.timestamp_ns {
            return Err(SyncError::FramesOutOfOrder);
        }
        let (w, h) = (camera.width() as f32, camera.height() as f32);
        let inside =
            |p: &[f32; 2]| (-0.5..=w - 0.5).contains(&p[0]) && (-0.5..=h - 0.5).contains(&p[1]);
        let usable = || matches.iter().filter(|m| m.is_finite() && inside(&m.a) && inside(&m.b));
        let total = usable().count();
        if total == 0 {
            return Err(SyncError::NoUsableMatches);
        }
        let mut kept = Vec::<PointMatch, POINTS>::new();
        // An even subset: match i is kept when it crosses the next multiple of total / POINTS.
        for (i, m) in usable().enumerate() {
            if (i + 1) * POINTS.min(total) / total > i * POINTS.min(total) / total {
                let _ = kept.push(*m);
            }
        }
        let evicted = self.pairs.is_full();
        if evicted {
            self.pairs.pop_front();
        }
        let added = AddedPair { kept: kept.len(), dropped: matches.len() - kept.len(), evicted };
        let _ = self.pairs.push_back(StoredPair { a: *a, b: *b, matches: kept });
        Ok(added)
    }

    /// The offset and readout that best explain the held pairs under `camera` (whose declared
    /// offset is the search's centre) and the gyro in `history`: the grid over the offset, a
    /// golden-section refinement, then Levenberg–Marquardt on every configured unknown, and a
    /// jackknife over pairs for the deviation. Refuses with the reason when the motion does
    /// not decide (see [`SyncError`]).
    pub fn estimate<const N: usize>(
        &mut self,
        history: &GyroHistory<N>,
        camera: &CameraModel,
    ) -> Result<SyncEstimate, SyncError> {
        let config = self.config;
        let geometry =
            Geometry::new(camera).ok_or(SyncError::BadConfig("intrinsics not invertible"))?;
        if self.pairs.is_empty() {
            return Err(SyncError::TooFewPairs { have: 0, need: config.min_pairs });
        }
        let readout0 = self.start_readout()?;
        let range_ms = config.search_range_ns as f64 * 1e-6;
        let step_ms = config.search_step_ns as f64 * 1e-6;
        let readout_bounds = if config.estimate_readout {
            (readout0 * config.readout_bounds.0, readout0 * config.readout_bounds.1)
        } else {
            (readout0, readout0)
        };
        // The centre fraction over every held match (the decorrelating parametrisation).
        let (mut fractions, mut held_points) = (0.0, 0usize);
        for m in self.pairs.iter().flat_map(|p| p.matches.iter()) {
            fractions += 0.5 * (geometry.fraction(m.a[1]) + geometry.fraction(m.b[1]));
            held_points += 1;
        }
        let u_c = if held_points > 0 { fractions / held_points as f64 } else { 0.5 };
        // x[0] is the centre row's correction, and the declared offset puts that row at
        // readout0 · u_c: the search is centred there, so that it spans ± range around the
        // declared offset of the first row, which is what the estimate reports.
        let centre_ms = readout0 * u_c;
        // Every time the unknowns can ask for lies inside the window (plus 10 µs for the
        // derivatives): frame a's rows at least (range + step) + r_max · u_c − centre before its
        // base, frame b's at most (range + step) + centre + r_max · (1 − u_c) after.
        let before_ns = ((range_ms + step_ms + readout_bounds.1 * u_c - centre_ms + 0.01).max(0.01)
            * 1e6) as i64;
        let after_ns =
            ((range_ms + step_ms + centre_ms + readout_bounds.1 * (1.0 - u_c) + 0.01) * 1e6) as i64;
        let mut views = Vec::<PairView<'_>, PAIRS>::new();
        for pair in self.pairs.iter() {
            let (Some(base_a_ns), Some(base_b_ns)) =
                (geometry.base_ns(&pair.a), geometry.base_ns(&pair.b))
            else {
                continue;
            };
            let window = (base_a_ns.saturating_sub(before_ns), base_b_ns.saturating_add(after_ns));
            let _ = views.push(PairView { base_a_ns, base_b_ns, window, matches: &pair.matches });
        }
        // The pairs whose window the history covers now.
        let mut covered = Vec::<PairView<'_>, PAIRS>::new();
        let mut too_dense = false;
        for view in &views {
            let mut probe = Problem {
                history,
                geometry,
                pairs: core::slice::from_ref(view),
                u_c: 0.5,
                scale_px: config.robust_scale_px,
                free: [false; UNKNOWNS],
                motion: Motion::Rotation,
                offset_bounds: (0.0, 0.0),
                readout_bounds: (0.0, 0.0),
                table: &mut self.table,
                table_for: None,
            };
            match probe.check_pair(0) {
                Ok(()) => {
                    let _ = covered.push(*view);
                }
                Err(TableError::TooManySamples) => too_dense = true,
                Err(TableError::Coverage(_)) => {}
            }
        }
        let pairs_uncovered = views.len() - covered.len();
        if covered.len() < config.min_pairs {
            if too_dense {
                return Err(SyncError::GyroTooDense);
            }
            return Err(SyncError::TooFewPairs { have: covered.len(), need: config.min_pairs });
        }
        let points: usize = covered.iter().map(|p| p.matches.len()).sum();
        if points < config.min_points {
            return Err(SyncError::TooFewPoints { have: points, need: config.min_points });
        }
        // The translating model's direction is one in the world: each pair's rotation from
        // the first pair's table axes to its own, at the declared time base (an offset error
        // turns them by its rate times the error, a fraction of a degree).
        let mut references = Vec::<nalgebra::Matrix3<f64>, PAIRS>::new();
        if config.estimate_translation {
            // The instants each pair's table is the identity at. Every covered pair's window is
            // in the history, so none fails; if one did, the references would no longer line up
            // with the pairs, so it is an error, not a skip.
            let origin = |view: &PairView<'_>| {
                table_origin(history, view.window.0, view.window.1).map_err(SyncError::Coverage)
            };
            let first = match covered.first() {
                Some(view) => origin(view)?,
                None => 0,
            };
            for view in &covered {
                let at = origin(view)?;
                let g = relative_rotation(
                    history,
                    &geometry.device_to_camera,
                    Integrator::default(),
                    first,
                    at,
                )
                .map_err(SyncError::Coverage)?;
                let _ = references.push(rotation::to_matrix(&g));
            }
        }
        let mut problem = Problem {
            history,
            geometry,
            pairs: &covered,
            u_c,
            scale_px: config.robust_scale_px,
            free: [
                true,
                config.estimate_readout,
                config.estimate_bias,
                config.estimate_bias,
                config.estimate_bias,
                config.estimate_translation,
                config.estimate_translation,
            ],
            motion: if config.estimate_translation {
                Motion::Translation(&references)
            } else {
                Motion::Rotation
            },
            offset_bounds: (centre_ms - range_ms - step_ms, centre_ms + range_ms + step_ms),
            readout_bounds,
            table: &mut self.table,
            table_for: None,
        };

        // The grid over the offset at the declared readout (translating: at the best direction
        // for the declared offset, the offset's grid, then the best direction again there).
        let mut heading = (0.0, 0.0);
        if config.estimate_translation {
            heading = best_heading(&mut problem, [centre_ms, readout0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        }
        let steps = (config.search_range_ns / config.search_step_ns) as usize;
        let offset_grid = |problem: &mut Problem<'_, '_, N>, heading: (f64, f64)| {
            let (mut best, mut best_cost) = (0usize, f64::INFINITY);
            for i in 0..(2 * steps + 1).min(MAX_GRID_POINTS) {
                let offset = centre_ms + (i as f64 - steps as f64) * step_ms;
                let x = [offset, readout0, 0.0, 0.0, 0.0, heading.0, heading.1];
                let cost = problem.cost(&x, None);
                if cost < best_cost {
                    (best, best_cost) = (i, cost);
                }
            }
            best
        };
        let best = offset_grid(&mut problem, heading);
        let grid_offset = centre_ms + (best as f64 - steps as f64) * step_ms;
        if config.estimate_translation {
            heading = best_heading(&mut problem, [grid_offset, readout0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        }
        let start =
            |offset: f64| -> Unknowns { [offset, readout0, 0.0, 0.0, 0.0, heading.0, heading.1] };
        // The first row's correction of a centre-row correction and a readout, ms.
        let first_row = |x: &Unknowns| x[0] - x[1] * u_c;
        let at_edge = |first_row_ms: f64| SyncError::AtSearchEdge {
            offset_ns: camera.gyro_time_offset_ns().saturating_add((first_row_ms * 1e6) as i64),
        };
        let sensitivity = |totals: &crate::sync::solve::Totals| {
            if totals.weight > 0.0 {
                libm::sqrt(totals.offset_information / totals.weight)
            } else {
                0.0
            }
        };
        if best == 0 || best == 2 * steps {
            // A flat cost (a still camera) has its minimum anywhere, at an edge too: say which.
            let (_, totals) = problem.minimise(start(grid_offset), None, 0);
            let at = sensitivity(&totals);
            if at < config.min_sensitivity_px_per_ms {
                return Err(SyncError::MotionTooWeak { sensitivity_px_per_ms: at });
            }
            return Err(at_edge(first_row(&start(grid_offset))));
        }
        // Golden section inside the grid minimum's two neighbours.
        let (mut lo, mut hi) = (grid_offset - step_ms, grid_offset + step_ms);
        let ratio = 0.5 * (libm::sqrt(5.0) - 1.0);
        let (mut c, mut d) = (hi - ratio * (hi - lo), lo + ratio * (hi - lo));
        let (mut fc, mut fd) = (problem.cost(&start(c), None), problem.cost(&start(d), None));
        for _ in 0..GOLDEN_STEPS {
            if fc < fd {
                (hi, d, fd) = (d, c, fc);
                c = hi - ratio * (hi - lo);
                fc = problem.cost(&start(c), None);
            } else {
                (lo, c, fc) = (c, d, fd);
                d = lo + ratio * (hi - lo);
                fd = problem.cost(&start(d), None);
            }
        }
        let (x, totals) = problem.minimise(start(0.5 * (lo + hi)), None, config.iterations);
        let sensitivity = sensitivity(&totals);
        if sensitivity < config.min_sensitivity_px_per_ms {
            return Err(SyncError::MotionTooWeak { sensitivity_px_per_ms: sensitivity });
        }
        if first_row(&x).abs() >= range_ms {
            return Err(at_edge(first_row(&x)));
        }

        // Jackknife over groups of pairs: the variance of the g leave-one-group-out refits
        // times (g − 1) / g.
        let groups = covered.len().min(JACKKNIFE_GROUPS);
        let n = groups as f64;
        let (mut sum, mut sum_r) = (0.0, 0.0);
        let mut refits = Vec::<(f64, f64), JACKKNIFE_GROUPS>::new();
        for group in 0..groups {
            let skip = Skip { group, groups };
            let (xp, _) =
                problem.minimise(x, Some(skip), JACKKNIFE_ITERATIONS.min(config.iterations));
            sum += first_row(&xp);
            sum_r += xp[1];
            let _ = refits.push((first_row(&xp), xp[1]));
        }
        let (mean, mean_r) = (sum / n, sum_r / n);
        let spread = |f: &dyn Fn(&(f64, f64)) -> f64, mean: f64| {
            let s: f64 = refits.iter().map(|r| (f(r) - mean) * (f(r) - mean)).sum();
            libm::sqrt((n - 1.0) / n * s) * 1e6
        };
        let offset_std_ns = spread(&|r| r.0, mean);
        let readout_std_ns = if config.estimate_readout { spread(&|r| r.1, mean_r) } else { 0.0 };
        if offset_std_ns.is_nan() || offset_std_ns > config.max_offset_std_ns {
            return Err(SyncError::Uncertain { offset_std_ns });
        }
        if config.estimate_readout {
            let r = x[1];
            let (rlo, rhi) = readout_bounds;
            if r <= rlo + 1e-9 || r >= rhi - 1e-9 {
                return Err(SyncError::ReadoutAtBound { readout_ns: (r * 1e6) as i64 });
            }
        }
        let bias_device =
            geometry.device_to_camera.transpose() * Vector3::new(x[2], x[3], x[4]) * 1e-3;
        Ok(SyncEstimate {
            gyro_time_offset_ns: camera
                .gyro_time_offset_ns()
                .saturating_add(libm::round(first_row(&x) * 1e6) as i64),
            readout_ns: libm::round(x[1] * 1e6) as i64,
            offset_std_ns,
            readout_std_ns,
            gyro_bias_rad_s: [bias_device.x, bias_device.y, bias_device.z],
            pairs_used: covered.len(),
            pairs_uncovered,
            points_used: totals.points,
            inlier_fraction: if totals.points > 0 {
                totals.inliers as f64 / totals.points as f64
            } else {
                0.0
            },
            inlier_rms_px: if totals.inliers > 0 {
                libm::sqrt(totals.inlier_square_px / totals.inliers as f64)
            } else {
                0.0
            },
            sensitivity_px_per_ms: sensitivity,
        })
    }

    /// The readout to start from, ms: the configured one, else the mean the frames declare.
    fn start_readout(&self) -> Result<f64, SyncError> {
        if let Some(r) = self.config.readout_start_ns {
            return Ok(r as f64 * 1e-6);
        }
        let (mut sum, mut count) = (0.0, 0usize);
        for p in self.pairs.iter() {
            sum += (p.a.rolling_shutter_skew_ns + p.b.rolling_shutter_skew_ns) as f64;
            count += 2;
        }
        if count == 0 || sum <= 0.0 {
            return Err(SyncError::NoReadout);
        }
        Ok(sum / count as f64 * 1e-6)
    }
}

/// The direction of travel (azimuth, elevation, rad) of the spiral grid with the lowest cost
/// at `x`'s other unknowns.
fn best_heading<const N: usize>(problem: &mut Problem<'_, '_, N>, mut x: Unknowns) -> (f64, f64) {
    let (mut best, mut best_cost) = ((0.0, 0.0), f64::INFINITY);
    // The golden-angle spiral: point i at height z = 1 − (i + ½)/n over the half sphere z > 0.
    let golden = core::f64::consts::PI * (3.0 - libm::sqrt(5.0));
    for i in 0..DIRECTION_GRID {
        let z = 1.0 - (i as f64 + 0.5) / DIRECTION_GRID as f64;
        let r = libm::sqrt(1.0 - z * z);
        let (dx, dy) = (r * libm::cos(golden * i as f64), r * libm::sin(golden * i as f64));
        let heading = (libm::atan2(dx, z), libm::asin(dy.clamp(-1.0, 1.0)));
        (x[5], x[6]) = heading;
        let cost = problem.cost(&x, None);
        if cost < best_cost {
            (best, best_cost) = (heading, cost);
        }
    }
    best
}
