//! Camera orientations at every gyro sample of one time window, so that the estimator can ask
//! for the orientation at any instant inside it at the cost of a binary search and one step.
//!
//! The estimator moves every row's instant as it searches the offset and the readout; the
//! integrator's one-pass cursor (`integrate`) would restart for every point. Here the window is
//! integrated once (the physical model, [`crate::Integrator::Exact`] with a linear rate) and
//! each query adds one partial step to the orientation at the sample before it.

use nalgebra::{Matrix3, Vector3};

use crate::gyro::{CoverageError, GyroHistory, Window};
use crate::integrate::linear_step;
use crate::rotation::{self, Rotation};

/// Most gyro samples one pair's window may hold: 200 ms of search window at 5 kHz.
pub const MAX_WINDOW_SAMPLES: usize = 1024;

/// Why a window cannot be tabled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TableError {
    /// The history does not cover the window without a gap.
    Coverage(CoverageError),
    /// The window holds more than [`MAX_WINDOW_SAMPLES`] samples.
    TooManySamples,
}

/// Orientation `q_k` of the camera at each sample `k` of a window (identity at the first),
/// with the rates (camera axes, bias removed) that continue it.
pub(crate) struct OrientationTable {
    origin_ns: i64,
    len: usize,
    t: [f64; MAX_WINDOW_SAMPLES],
    q: [Rotation; MAX_WINDOW_SAMPLES],
    w: [Vector3<f64>; MAX_WINDOW_SAMPLES],
}

impl OrientationTable {
    /// An empty table.
    pub(crate) fn new() -> Self {
        Self {
            origin_ns: 0,
            len: 0,
            t: [0.0; MAX_WINDOW_SAMPLES],
            q: [Rotation::identity(); MAX_WINDOW_SAMPLES],
            w: [Vector3::zeros(); MAX_WINDOW_SAMPLES],
        }
    }

    /// Integrates the samples covering `[from_ns, to_ns]` (gyro clock) with the rates
    /// `M ω − bias` (rad/s, camera axes).
    pub(crate) fn build<const N: usize>(
        &mut self,
        history: &GyroHistory<N>,
        device_to_camera: &Matrix3<f64>,
        bias_camera: &Vector3<f64>,
        from_ns: i64,
        to_ns: i64,
    ) -> Result<(), TableError> {
        self.len = 0;
        let window = history.window(from_ns, to_ns).map_err(TableError::Coverage)?;
        let count = window.last.saturating_sub(window.first) + 1;
        if count > MAX_WINDOW_SAMPLES {
            return Err(TableError::TooManySamples);
        }
        self.origin_ns = origin_of(history, &window, from_ns);
        let mut q = Rotation::identity();
        let mut previous: Option<(f64, Vector3<f64>)> = None;
        let slots = self.t.iter_mut().zip(self.q.iter_mut()).zip(self.w.iter_mut());
        for (k, ((t, q_k), w)) in (window.first..=window.last).zip(slots) {
            let Some(s) = history.get(k) else { break };
            let t_k = s.t_ns.saturating_sub(self.origin_ns) as f64;
            let w_k = device_to_camera * Vector3::from(s.rate) - bias_camera;
            if let Some((t_prev, w_prev)) = previous {
                let span = t_k - t_prev;
                q = rotation::compose(&q, &linear_step(w_prev, w_k, span, span));
            }
            (*t, *q_k, *w) = (t_k, q, w_k);
            previous = Some((t_k, w_k));
            self.len += 1;
        }
        Ok(())
    }

    /// The gyro-clock time `t_ns` as the table's time (ns after its first sample).
    #[inline]
    pub(crate) fn local(&self, t_ns: i64) -> f64 {
        t_ns.saturating_sub(self.origin_ns) as f64
    }

    /// Orientation at `t` ns after the first sample. Times outside the table continue its
    /// first or last interval (the estimator builds windows that hold every time it asks for).
    #[inline]
    pub(crate) fn at(&self, t: f64) -> Rotation {
        let times = self.t.get(..self.len).unwrap_or(&[]);
        // The last sample at or before t, kept one short of the end so that k + 1 exists.
        let k =
            times.partition_point(|&s| s <= t).saturating_sub(1).min(self.len.saturating_sub(2));
        let (Some(&t0), Some(q0), Some(&w0)) = (self.t.get(k), self.q.get(k), self.w.get(k)) else {
            return Rotation::identity();
        };
        let (t1, w1) = match (self.t.get(k + 1), self.w.get(k + 1)) {
            (Some(&t1), Some(&w1)) if k + 1 < self.len => (t1, w1),
            _ => (t0, w0),
        };
        let step = if t >= t0 {
            linear_step(w0, w1, t1 - t0, t - t0)
        } else {
            // Before the first sample: its rate held backwards.
            rotation::from_rotation_vector(w0 * ((t - t0) * 1e-9))
        };
        rotation::compose(q0, &step)
    }
}

/// The instant a table of `window` (from `from_ns`) is the identity at: its first sample's, ns.
fn origin_of<const N: usize>(history: &GyroHistory<N>, window: &Window, from_ns: i64) -> i64 {
    history.get(window.first).map_or(from_ns, |s| s.t_ns)
}

/// The instant the table of `[from_ns, to_ns]` would be the identity at, ns (gyro clock).
pub(crate) fn table_origin<const N: usize>(
    history: &GyroHistory<N>,
    from_ns: i64,
    to_ns: i64,
) -> Result<i64, CoverageError> {
    Ok(origin_of(history, &history.window(from_ns, to_ns)?, from_ns))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gyro::{GyroSample, HistoryConfig};
    use crate::integrate::{Integrator, relative_rotation};

    fn wobbling() -> GyroHistory<512> {
        let mut h = GyroHistory::new(HistoryConfig::default()).unwrap();
        for i in 0..=300i64 {
            let t = i as f64 * 1e-3;
            let rate = [0.3 * (9.0 * t).sin(), 0.2 * (5.0 * t).cos(), 0.1];
            h.push(GyroSample::new(1_000_000_000 + i * 1_000_000, rate)).unwrap();
        }
        h
    }

    #[test]
    fn relative_orientations_match_the_integrator() {
        let h = wobbling();
        let m = Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
        let mut table = OrientationTable::new();
        table.build(&h, &m, &Vector3::zeros(), 1_010_000_000, 1_290_000_000).unwrap();
        for (ta, tb) in [(1_020_300_000, 1_053_633_333), (1_100_000_500, 1_100_000_000)] {
            let g = relative_rotation(&h, &m, Integrator::default(), ta, tb).unwrap();
            let (qa, qb) = (table.at(table.local(ta)), table.at(table.local(tb)));
            // The integrator's G is (q_a⁻¹ q_b)⁻¹ for the physical model.
            let mine = (qa.inverse() * qb).inverse();
            assert!(rotation::angle(&(g.inverse() * mine)) < 1e-12, "{ta} {tb}");
        }
    }

    #[test]
    fn a_bias_is_removed_from_every_rate() {
        let mut h = GyroHistory::<64>::new(HistoryConfig::default()).unwrap();
        for i in 0..=40i64 {
            h.push(GyroSample::new(i * 1_000_000, [0.0, 0.0, 0.5])).unwrap();
        }
        let mut table = OrientationTable::new();
        let m = Matrix3::identity();
        table.build(&h, &m, &Vector3::new(0.0, 0.0, 0.5), 0, 40_000_000).unwrap();
        assert!(rotation::angle(&table.at(35e6)) < 1e-15, "what is left of the rate is zero");
        assert!(matches!(
            table.build(&h, &m, &Vector3::zeros(), 0, 41_000_000),
            Err(TableError::Coverage(_))
        ));
    }
}
