//! Gyro ingestion: validated samples in a fixed-capacity, time-ordered history.
//!
//! Samples are `t` in ns on CLOCK_BOOTTIME (i64) and angular rates in rad/s in Android device
//! axes (x right, y up, z out of the screen in natural orientation; positive is
//! counter-clockwise looking down the axis). The history
//! - drops exact duplicates (same time, same rates: HAL dumps repeat samples),
//! - rejects negative times, non-finite or absurd rates, samples older than the newest one
//!   (unless they are exact duplicates of a held sample) and same-time samples with other rates,
//!   each with a typed reason and the sample handed back,
//! - drops the oldest sample when full and counts it,
//! - counts gaps longer than [`HistoryConfig::max_gap_ns`]; a frame pair whose window contains
//!   such a gap is refused by [`GyroHistory::window`], never integrated across.
//!
//! Nothing here allocates or panics.

use core::fmt;

/// Default history capacity: 8192 samples, 8.19 s at 1 kHz.
pub const DEFAULT_CAPACITY: usize = 8192;

/// One gyroscope reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GyroSample {
    /// Sample time in ns on CLOCK_BOOTTIME (Android `SensorEvent.timestamp`).
    pub t_ns: i64,
    /// Angular rate in rad/s about the device x, y, z axes.
    pub rate: [f64; 3],
}

impl GyroSample {
    /// A sample at `t_ns` (ns, CLOCK_BOOTTIME) with rates `rate` (rad/s, device axes).
    pub const fn new(t_ns: i64, rate: [f64; 3]) -> Self {
        Self { t_ns, rate }
    }
}

/// Limits applied to incoming samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HistoryConfig {
    /// A spacing between consecutive samples longer than this (ns) is a gap: frame pairs whose
    /// window contains it are refused. Default 20 ms (the real Mi CC9 log runs at 2.4 ms).
    pub max_gap_ns: i64,
    /// Largest accepted |rate| on any axis, rad/s. Default 70 rad/s (about 4000 °/s, twice the
    /// range of common phone gyros).
    pub max_abs_rate: f64,
}

impl Default for HistoryConfig {
    fn default() -> Self {
        Self { max_gap_ns: 20_000_000, max_abs_rate: 70.0 }
    }
}

/// Why a [`HistoryConfig`] was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum HistoryConfigError {
    /// `max_gap_ns` must be positive.
    NonPositiveMaxGap,
    /// `max_abs_rate` must be finite and positive.
    BadMaxRate,
}

impl fmt::Display for HistoryConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonPositiveMaxGap => f.write_str("max_gap_ns must be positive"),
            Self::BadMaxRate => f.write_str("max_abs_rate must be finite and positive"),
        }
    }
}

impl core::error::Error for HistoryConfigError {}

/// What [`GyroHistory::push`] did with an accepted sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PushOutcome {
    /// Stored.
    Accepted,
    /// Stored, after a gap of `gap_ns` since the previous sample (longer than the limit).
    AcceptedAfterGap {
        /// ns between the previous sample and this one.
        gap_ns: i64,
    },
    /// An exact duplicate of a held sample; dropped.
    Duplicate,
}

/// Why a sample was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum GyroRejectReason {
    /// `t_ns` < 0: CLOCK_BOOTTIME never is.
    NegativeTimestamp,
    /// A rate is NaN or infinite.
    NonFiniteRate,
    /// |rate| exceeds [`HistoryConfig::max_abs_rate`].
    AbsurdRate,
    /// Older than the newest held sample (`newest_ns`) and not a duplicate of a held sample.
    OutOfOrder {
        /// Time of the newest held sample, ns.
        newest_ns: i64,
    },
    /// Same time as a held sample but other rates.
    ConflictingDuplicate,
}

/// A rejected sample, handed back with the reason.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GyroRejected {
    /// The sample as it was pushed.
    pub sample: GyroSample,
    /// Why it was not stored.
    pub reason: GyroRejectReason,
}

impl fmt::Display for GyroRejected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.sample.t_ns;
        match self.reason {
            GyroRejectReason::NegativeTimestamp => {
                write!(f, "gyro sample at t = {t} ns: negative timestamp")
            }
            GyroRejectReason::NonFiniteRate => {
                write!(f, "gyro sample at t = {t} ns: non-finite rate")
            }
            GyroRejectReason::AbsurdRate => {
                write!(f, "gyro sample at t = {t} ns: rate beyond the configured limit")
            }
            GyroRejectReason::OutOfOrder { newest_ns } => {
                write!(
                    f,
                    "gyro sample at t = {t} ns is older than the newest sample ({newest_ns} ns)"
                )
            }
            GyroRejectReason::ConflictingDuplicate => {
                write!(f, "gyro sample at t = {t} ns repeats a held time with other rates")
            }
        }
    }
}

impl core::error::Error for GyroRejected {}

/// Counters of everything [`GyroHistory::push`] has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GyroStats {
    /// Samples stored.
    pub accepted: u64,
    /// Exact duplicates dropped.
    pub duplicates: u64,
    /// Samples rejected (any [`GyroRejectReason`]).
    pub rejected: u64,
    /// Oldest samples dropped because the history was full.
    pub dropped_oldest: u64,
    /// Gaps longer than the limit seen between consecutive accepted samples.
    pub gaps: u64,
    /// The longest spacing between consecutive accepted samples, ns.
    pub longest_spacing_ns: i64,
    /// The most recent gap as (start, end) sample times in ns.
    pub last_gap: Option<(i64, i64)>,
}

/// A sample range of the history that covers a time interval without gaps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// Index of the last sample at or before the interval start.
    pub first: usize,
    /// Index of the first sample at or after the interval end.
    pub last: usize,
}

/// Why a time interval is not usable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CoverageError {
    /// The history holds no samples.
    Empty,
    /// The samples held do not reach over the interval.
    NotCovered {
        /// Interval needed, ns.
        need_from_ns: i64,
        /// Interval needed, ns.
        need_to_ns: i64,
        /// Oldest sample held, ns.
        have_from_ns: i64,
        /// Newest sample held, ns.
        have_to_ns: i64,
    },
    /// Two consecutive samples inside the interval are further apart than the gap limit.
    Gap {
        /// The sample before the gap, ns.
        from_ns: i64,
        /// The sample after the gap, ns.
        to_ns: i64,
    },
}

impl fmt::Display for CoverageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Empty => f.write_str("no gyro samples held"),
            Self::NotCovered { need_from_ns, need_to_ns, have_from_ns, have_to_ns } => write!(
                f,
                "gyro samples cover {have_from_ns}..{have_to_ns} ns but {need_from_ns}..{need_to_ns} ns is needed"
            ),
            Self::Gap { from_ns, to_ns } => write!(
                f,
                "gyro gap of {} ns ({from_ns}..{to_ns} ns) inside the frame pair's window",
                to_ns.saturating_sub(from_ns)
            ),
        }
    }
}

impl core::error::Error for CoverageError {}

/// A fixed-capacity ring of gyro samples in strictly increasing time order.
///
/// `N` is the capacity (checked > 0 at compile time). The struct holds `N` samples inline
/// (32 bytes each): put large histories in a `static` or a `Box`.
#[derive(Clone, Debug)]
pub struct GyroHistory<const N: usize = DEFAULT_CAPACITY> {
    buf: [GyroSample; N],
    /// Index in `buf` of the oldest sample.
    head: usize,
    len: usize,
    config: HistoryConfig,
    stats: GyroStats,
}

impl<const N: usize> GyroHistory<N> {
    /// An empty history with the given limits.
    pub fn new(config: HistoryConfig) -> Result<Self, HistoryConfigError> {
        const { assert!(N > 0, "a gyro history needs a capacity above zero") };
        if config.max_gap_ns <= 0 {
            return Err(HistoryConfigError::NonPositiveMaxGap);
        }
        if !(config.max_abs_rate.is_finite() && config.max_abs_rate > 0.0) {
            return Err(HistoryConfigError::BadMaxRate);
        }
        Ok(Self {
            buf: [GyroSample::new(0, [0.0; 3]); N],
            head: 0,
            len: 0,
            config,
            stats: GyroStats::default(),
        })
    }

    /// Validates and stores one sample (ns on CLOCK_BOOTTIME, rad/s in device axes).
    pub fn push(&mut self, sample: GyroSample) -> Result<PushOutcome, GyroRejected> {
        match self.classify(&sample) {
            Err(reason) => {
                self.stats.rejected = self.stats.rejected.saturating_add(1);
                Err(GyroRejected { sample, reason })
            }
            Ok(PushOutcome::Duplicate) => {
                self.stats.duplicates = self.stats.duplicates.saturating_add(1);
                Ok(PushOutcome::Duplicate)
            }
            Ok(outcome) => {
                if let Some(newest_ns) = self.newest().map(|n| n.t_ns) {
                    // Both times are >= 0, so the difference cannot overflow.
                    let spacing = sample.t_ns - newest_ns;
                    self.stats.longest_spacing_ns = self.stats.longest_spacing_ns.max(spacing);
                    if let PushOutcome::AcceptedAfterGap { .. } = outcome {
                        self.stats.gaps = self.stats.gaps.saturating_add(1);
                        self.stats.last_gap = Some((newest_ns, sample.t_ns));
                    }
                }
                self.store(sample);
                self.stats.accepted = self.stats.accepted.saturating_add(1);
                Ok(outcome)
            }
        }
    }

    /// Number of samples held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Capacity `N`.
    pub const fn capacity(&self) -> usize {
        N
    }

    /// The limits in force.
    pub fn config(&self) -> &HistoryConfig {
        &self.config
    }

    /// Counters of accepted, duplicate, rejected and dropped samples and of gaps.
    pub fn stats(&self) -> &GyroStats {
        &self.stats
    }

    /// The `i`-th oldest sample held (0 = oldest).
    #[inline]
    pub fn get(&self, i: usize) -> Option<&GyroSample> {
        if i >= self.len {
            return None;
        }
        let mut j = self.head + i;
        if j >= N {
            j -= N;
        }
        self.buf.get(j)
    }

    /// The oldest sample held.
    pub fn oldest(&self) -> Option<&GyroSample> {
        self.get(0)
    }

    /// The newest sample held.
    pub fn newest(&self) -> Option<&GyroSample> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// Samples from oldest to newest.
    pub fn iter(&self) -> impl Iterator<Item = &GyroSample> + '_ {
        (0..self.len).filter_map(move |i| self.get(i))
    }

    /// Forgets every sample; the counters stay.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Number of held samples with time <= `t_ns` (binary search).
    pub fn count_at_or_before(&self, t_ns: i64) -> usize {
        let (mut lo, mut hi) = (0usize, self.len);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            match self.get(mid) {
                Some(s) if s.t_ns <= t_ns => lo = mid + 1,
                _ => hi = mid,
            }
        }
        lo
    }

    /// The samples that cover `[from_ns, to_ns]`: the last sample at or before `from_ns`, the
    /// first at or after `to_ns`, and no gap longer than the limit between any two of them.
    pub fn window(&self, from_ns: i64, to_ns: i64) -> Result<Window, CoverageError> {
        let (oldest, newest) = match (self.oldest(), self.newest()) {
            (Some(o), Some(n)) => (o.t_ns, n.t_ns),
            _ => return Err(CoverageError::Empty),
        };
        let not_covered = CoverageError::NotCovered {
            need_from_ns: from_ns,
            need_to_ns: to_ns,
            have_from_ns: oldest,
            have_to_ns: newest,
        };
        if from_ns > to_ns || from_ns < oldest || to_ns > newest {
            return Err(not_covered);
        }
        let first = self.count_at_or_before(from_ns).saturating_sub(1);
        let before_end = self.count_at_or_before(to_ns);
        // The first sample at or after `to_ns`.
        let last = match before_end.checked_sub(1).and_then(|i| self.get(i)) {
            Some(s) if s.t_ns == to_ns => before_end - 1,
            _ => before_end,
        };
        if last >= self.len {
            return Err(not_covered);
        }
        let mut previous = self.get(first).map_or(from_ns, |s| s.t_ns);
        for i in first + 1..=last {
            let Some(s) = self.get(i) else { break };
            if s.t_ns - previous > self.config.max_gap_ns {
                return Err(CoverageError::Gap { from_ns: previous, to_ns: s.t_ns });
            }
            previous = s.t_ns;
        }
        Ok(Window { first, last })
    }

    fn classify(&self, s: &GyroSample) -> Result<PushOutcome, GyroRejectReason> {
        if s.t_ns < 0 {
            return Err(GyroRejectReason::NegativeTimestamp);
        }
        if !s.rate.iter().all(|r| r.is_finite()) {
            return Err(GyroRejectReason::NonFiniteRate);
        }
        if s.rate.iter().any(|r| r.abs() > self.config.max_abs_rate) {
            return Err(GyroRejectReason::AbsurdRate);
        }
        let Some(newest) = self.newest() else {
            return Ok(PushOutcome::Accepted);
        };
        if s.t_ns > newest.t_ns {
            let gap_ns = s.t_ns - newest.t_ns;
            return Ok(if gap_ns > self.config.max_gap_ns {
                PushOutcome::AcceptedAfterGap { gap_ns }
            } else {
                PushOutcome::Accepted
            });
        }
        // Not newer: only an exact duplicate of a held sample is fine.
        let at = self.count_at_or_before(s.t_ns);
        match at.checked_sub(1).and_then(|i| self.get(i)) {
            Some(held) if held.t_ns == s.t_ns => {
                if held.rate == s.rate {
                    Ok(PushOutcome::Duplicate)
                } else {
                    Err(GyroRejectReason::ConflictingDuplicate)
                }
            }
            _ => Err(GyroRejectReason::OutOfOrder { newest_ns: newest.t_ns }),
        }
    }

    fn store(&mut self, s: GyroSample) {
        if self.len == N {
            // Full: the new sample takes the oldest one's slot.
            if let Some(slot) = self.buf.get_mut(self.head) {
                *slot = s;
            }
            self.head = if self.head + 1 == N { 0 } else { self.head + 1 };
            self.stats.dropped_oldest = self.stats.dropped_oldest.saturating_add(1);
        } else {
            let mut j = self.head + self.len;
            if j >= N {
                j -= N;
            }
            if let Some(slot) = self.buf.get_mut(j) {
                *slot = s;
            }
            self.len += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: i64, x: f64) -> GyroSample {
        GyroSample::new(t, [x, 0.0, 0.0])
    }

    fn history<const N: usize>() -> GyroHistory<N> {
        GyroHistory::new(HistoryConfig { max_gap_ns: 10, max_abs_rate: 10.0 }).unwrap()
    }

    #[test]
    fn duplicates_are_dropped_and_counted() {
        let mut h = history::<8>();
        assert_eq!(h.push(s(1, 0.1)), Ok(PushOutcome::Accepted));
        assert_eq!(h.push(s(2, 0.2)), Ok(PushOutcome::Accepted));
        assert_eq!(h.push(s(1, 0.1)), Ok(PushOutcome::Duplicate));
        assert_eq!(h.push(s(2, 0.2)), Ok(PushOutcome::Duplicate));
        assert_eq!(h.len(), 2);
        assert_eq!(h.stats().duplicates, 2);
    }

    #[test]
    fn bad_samples_are_rejected_with_their_reason_and_handed_back() {
        let mut h = history::<8>();
        h.push(s(5, 0.0)).unwrap();
        let cases = [
            (s(-1, 0.0), GyroRejectReason::NegativeTimestamp),
            (s(6, f64::NAN), GyroRejectReason::NonFiniteRate),
            (s(6, f64::INFINITY), GyroRejectReason::NonFiniteRate),
            (s(6, 11.0), GyroRejectReason::AbsurdRate),
            (s(4, 0.0), GyroRejectReason::OutOfOrder { newest_ns: 5 }),
            (s(5, 1.0), GyroRejectReason::ConflictingDuplicate),
        ];
        for (sample, reason) in cases {
            let err = h.push(sample).unwrap_err();
            assert_eq!(err.reason, reason);
            assert_eq!(err.sample.t_ns, sample.t_ns);
        }
        assert_eq!(h.len(), 1, "nothing accepted is lost");
        assert_eq!(h.stats().rejected, cases.len() as u64);
    }

    #[test]
    fn overflow_drops_the_oldest_and_counts_it() {
        let mut h = history::<3>();
        for t in 1..=5 {
            h.push(s(t, 0.0)).unwrap();
        }
        assert_eq!(h.len(), 3);
        assert_eq!(h.oldest().unwrap().t_ns, 3);
        assert_eq!(h.newest().unwrap().t_ns, 5);
        assert_eq!(h.stats().dropped_oldest, 2);
        let times: [i64; 3] = core::array::from_fn(|i| h.get(i).unwrap().t_ns);
        assert_eq!(times, [3, 4, 5]);
    }

    #[test]
    fn gaps_are_remembered_and_refuse_windows_that_span_them() {
        let mut h = history::<16>();
        for t in [0, 5, 10, 40, 45, 50] {
            h.push(s(t, 0.0)).unwrap();
        }
        assert_eq!(h.stats().gaps, 1);
        assert_eq!(h.stats().last_gap, Some((10, 40)));
        assert_eq!(h.window(0, 10), Ok(Window { first: 0, last: 2 }));
        assert_eq!(h.window(41, 50), Ok(Window { first: 3, last: 5 }));
        assert_eq!(h.window(2, 42), Err(CoverageError::Gap { from_ns: 10, to_ns: 40 }));
        assert_eq!(h.window(12, 13), Err(CoverageError::Gap { from_ns: 10, to_ns: 40 }));
    }

    #[test]
    fn windows_outside_the_history_are_not_covered() {
        let mut h = history::<16>();
        assert_eq!(h.window(0, 1), Err(CoverageError::Empty));
        for t in [10, 15, 20] {
            h.push(s(t, 0.0)).unwrap();
        }
        assert!(matches!(h.window(9, 15), Err(CoverageError::NotCovered { .. })));
        assert!(matches!(h.window(15, 21), Err(CoverageError::NotCovered { .. })));
        assert!(matches!(h.window(16, 14), Err(CoverageError::NotCovered { .. })));
        assert_eq!(h.window(12, 17), Ok(Window { first: 0, last: 2 }));
        assert_eq!(h.window(15, 15), Ok(Window { first: 1, last: 1 }));
    }

    #[test]
    fn bad_configs_are_refused() {
        let bad_gap = HistoryConfig { max_gap_ns: 0, ..HistoryConfig::default() };
        assert_eq!(
            GyroHistory::<4>::new(bad_gap).err(),
            Some(HistoryConfigError::NonPositiveMaxGap)
        );
        let bad_rate = HistoryConfig { max_abs_rate: f64::NAN, ..HistoryConfig::default() };
        assert_eq!(GyroHistory::<4>::new(bad_rate).err(), Some(HistoryConfigError::BadMaxRate));
    }
}
