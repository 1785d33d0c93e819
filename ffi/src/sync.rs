//! On-line gyro–camera sync in the engine: the C types (`gyrofuse_sync_config`,
//! `gyrofuse_point_match`, `gyrofuse_sync_estimate`), their checks, and [`SyncState`], the
//! estimator, tracker workspace and match buffer an engine made by
//! `gyrofuse_engine_new_with_sync` holds. The engine calls ([`crate::engine::Engine`]'s
//! `sync_*`) run it under the engine's lock.
//!
//! It holds the same estimator as the host tool ([`gyrofuse_core::sync::StandardSyncEstimator`],
//! 64 pairs × 256 matches) and tracks with the same tracker, so that the same planes give the
//! same estimate on the phone and on the host (tests/sync_parity.rs checks it on the real
//! recording). What it does not do: convert images to luma or halve them (the caller gives the
//! luma plane it has), estimate a gyro bias, or apply an estimate on its own.
//!
//! Memory: everything at creation, about 330 KiB of estimator, `workspace_len` f32 of tracker
//! workspace for the largest plane (about 1.3 MB at 400×300), [`GYROFUSE_SYNC_MAX_MATCHES`]
//! matches (64 KiB) and a copy of the engine's gyro history (32 bytes a sample: 256 KiB at the
//! default 8192); nothing after.
//!
//! Why the copy: an estimate takes long (0.79 s for the real recording's 51 pairs on one core of
//! the x86 test host, release), and the gyro history lives behind the engine's compute lock,
//! which the camera thread's fields and homographies take every frame. The estimate copies the
//! history into its own (a fraction of a ms under the lock) and runs on the copy under the sync
//! state's own lock, so that it never holds up the per-frame calls.

use gyrofuse_core::sync::StandardSyncEstimator;
use gyrofuse_core::{
    CameraModel, CoverageError, GyroHistory, HistoryConfig, PointMatch, SyncConfig, SyncError,
    SyncEstimate, TrackError, TrackerConfig,
};

use crate::alloc::{try_box, try_zeroed};
use crate::result::gyrofuse_result::{self, *};

/// The most point matches one `gyrofuse_engine_sync_add_matches` call takes (and the most a
/// configuration's tracker may find per pair).
pub const GYROFUSE_SYNC_MAX_MATCHES: u32 = 4096;

/// Sync settings for `gyrofuse_engine_new_with_sync`. Start from
/// `gyrofuse_sync_config_default()`, whose values are the estimator's own defaults. Times in
/// ns, image errors in stream px; flags are 0 (false) or non-zero (true).
#[allow(non_camel_case_types)] // The C name.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct gyrofuse_sync_config {
    /// The offset is searched in ± this around the current offset, ns (at most 1 s).
    pub search_range_ns: i64,
    /// Spacing of the coarse grid over that range, ns (at most 1001 grid points).
    pub search_step_ns: i64,
    /// The readout to start from, ns; negative: the mean skew of the pairs' frames.
    pub readout_start_ns: i64,
    /// Scale of the Cauchy loss on each match's transfer error, px.
    pub robust_scale_px: f64,
    /// The readout stays within `[readout_min_factor, readout_max_factor]` × the start readout
    /// (the interval must hold 1, within 0..=10).
    pub readout_min_factor: f64,
    /// See `readout_min_factor`.
    pub readout_max_factor: f64,
    /// Refuse (`GYROFUSE_SYNC_MOTION_TOO_WEAK`) when 1 ms of offset moves the predicted points
    /// by less than this RMS, px.
    pub min_sensitivity_px_per_ms: f64,
    /// Refuse (`GYROFUSE_SYNC_UNCERTAIN`) when the offset's jackknife deviation is above
    /// this, ns.
    pub max_offset_std_ns: f64,
    /// Largest luma plane `gyrofuse_engine_sync_add_luma` takes, px (default 400 × 300, a
    /// half-size 800 × 600 stream): the tracker's workspace is allocated for it at creation.
    pub max_plane_width: u32,
    /// See `max_plane_width`.
    pub max_plane_height: u32,
    /// Non-zero: estimate the readout; zero: keep the frames' skew.
    pub estimate_readout: u32,
    /// Fewest usable frame pairs, at least 2.
    pub min_pairs: u32,
    /// Fewest usable point matches over all pairs.
    pub min_points: u32,
    /// Solver iterations at most, 1..=100.
    pub iterations: u32,
    /// Most matches the tracker finds per pair, 1..=`GYROFUSE_SYNC_MAX_MATCHES` (default
    /// 300, the host tool's). The tracker's other settings are its defaults.
    pub tracker_max_corners: u32,
    /// Non-zero: the camera also travels (a walk, a drive); estimate one direction of travel
    /// and measure each match across its epipolar line (docs/sync.md). Zero: rotation only.
    pub estimate_translation: u32,
}

impl gyrofuse_sync_config {
    /// Every field zero: refused by [`gyrofuse_sync_config::check`].
    ///
    /// cbindgen:ignore
    pub(crate) const ZEROED: Self = Self {
        search_range_ns: 0,
        search_step_ns: 0,
        readout_start_ns: 0,
        robust_scale_px: 0.0,
        readout_min_factor: 0.0,
        readout_max_factor: 0.0,
        min_sensitivity_px_per_ms: 0.0,
        max_offset_std_ns: 0.0,
        max_plane_width: 0,
        max_plane_height: 0,
        estimate_readout: 0,
        min_pairs: 0,
        min_points: 0,
        iterations: 0,
        tracker_max_corners: 0,
        estimate_translation: 0,
    };

    /// The defaults: the core's [`SyncConfig`] and [`TrackerConfig`] defaults, read from them
    /// (so that they are the host tool's `gyrofuse sync` settings whatever the core changes),
    /// planes up to 400 × 300. C gets them from `gyrofuse_sync_config_default()`.
    pub fn defaults() -> Self {
        let s = SyncConfig::default();
        let t = TrackerConfig::default();
        let count = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
        Self {
            search_range_ns: s.search_range_ns,
            search_step_ns: s.search_step_ns,
            readout_start_ns: s.readout_start_ns.unwrap_or(-1),
            robust_scale_px: s.robust_scale_px,
            readout_min_factor: s.readout_bounds.0,
            readout_max_factor: s.readout_bounds.1,
            min_sensitivity_px_per_ms: s.min_sensitivity_px_per_ms,
            max_offset_std_ns: s.max_offset_std_ns,
            max_plane_width: 400,
            max_plane_height: 300,
            estimate_readout: u32::from(s.estimate_readout),
            min_pairs: count(s.min_pairs),
            min_points: count(s.min_points),
            iterations: count(s.iterations),
            tracker_max_corners: count(t.max_corners),
            estimate_translation: u32::from(s.estimate_translation),
        }
    }

    /// The core configurations, or `GYROFUSE_BAD_CONFIG` for any field out of range.
    pub fn check(&self) -> Result<(SyncConfig, TrackerConfig), gyrofuse_result> {
        let sync = SyncConfig {
            search_range_ns: self.search_range_ns,
            search_step_ns: self.search_step_ns,
            robust_scale_px: self.robust_scale_px,
            estimate_readout: self.estimate_readout != 0,
            estimate_bias: false,
            estimate_translation: self.estimate_translation != 0,
            readout_bounds: (self.readout_min_factor, self.readout_max_factor),
            readout_start_ns: (self.readout_start_ns >= 0).then_some(self.readout_start_ns),
            min_pairs: self.min_pairs as usize,
            min_points: self.min_points as usize,
            min_sensitivity_px_per_ms: self.min_sensitivity_px_per_ms,
            max_offset_std_ns: self.max_offset_std_ns,
            iterations: self.iterations as usize,
        };
        sync.validate().map_err(|_| GYROFUSE_BAD_CONFIG)?;
        if !(1..=GYROFUSE_SYNC_MAX_MATCHES).contains(&self.tracker_max_corners)
            || self.max_plane_width == 0
            || self.max_plane_height == 0
            || self.max_plane_width > 65535
            || self.max_plane_height > 65535
        {
            return Err(GYROFUSE_BAD_CONFIG);
        }
        let tracker = TrackerConfig {
            max_corners: self.tracker_max_corners as usize,
            ..TrackerConfig::default()
        };
        Ok((sync, tracker))
    }
}

impl Default for gyrofuse_sync_config {
    fn default() -> Self {
        Self::defaults()
    }
}

/// One scene point seen at `a` in frame a and at `b` in frame b, stream px (x right, y down,
/// the centre of pixel (0, 0) at (0, 0)), e.g. from an ISP's motion vectors.
#[allow(non_camel_case_types)] // The C name.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct gyrofuse_point_match {
    /// `{x, y}` in frame a, px.
    pub a: [f32; 2],
    /// `{x, y}` in frame b, px.
    pub b: [f32; 2],
}

/// An estimate of the gyro time offset and the rolling-shutter readout, as
/// `gyrofuse_engine_sync_estimate` gives it and `gyrofuse_engine_sync_apply` takes it.
#[allow(non_camel_case_types)] // The C name.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct gyrofuse_sync_estimate {
    /// Gyro clock minus camera clock, ns (what `gyro_time_offset_ns` of the configuration
    /// declares).
    pub gyro_time_offset_ns: i64,
    /// Rolling-shutter readout, first row to one past the last, ns.
    pub readout_ns: i64,
    /// The offset's standard deviation, ns (a jackknife over up to 8 groups of pairs).
    pub offset_std_ns: f64,
    /// The readout's standard deviation, ns (0 when the readout is not estimated).
    pub readout_std_ns: f64,
    /// Share of the matches within 3 robust scales of their prediction.
    pub inlier_fraction: f64,
    /// RMS transfer error of those inliers, px.
    pub inlier_rms_px: f64,
    /// RMS movement of the predictions per ms of offset, px: how much the motion told.
    pub sensitivity_px_per_ms: f64,
    /// Frame pairs used.
    pub pairs_used: u64,
    /// Pairs held whose search window the gyro history no longer (or not yet) covers.
    pub pairs_uncovered: u64,
    /// Point matches used.
    pub points_used: u64,
}

impl From<SyncEstimate> for gyrofuse_sync_estimate {
    fn from(e: SyncEstimate) -> Self {
        Self {
            gyro_time_offset_ns: e.gyro_time_offset_ns,
            readout_ns: e.readout_ns,
            offset_std_ns: e.offset_std_ns,
            readout_std_ns: e.readout_std_ns,
            inlier_fraction: e.inlier_fraction,
            inlier_rms_px: e.inlier_rms_px,
            sensitivity_px_per_ms: e.sensitivity_px_per_ms,
            pairs_used: e.pairs_used as u64,
            pairs_uncovered: e.pairs_uncovered as u64,
            points_used: e.points_used as u64,
        }
    }
}

/// The estimator and the buffers of an engine with sync.
pub struct SyncState {
    /// The estimator (boxed: about 330 KiB).
    pub estimator: Box<StandardSyncEstimator>,
    /// The tracker's settings.
    pub tracker: TrackerConfig,
    /// The tracker's workspace, for planes up to `max_plane`.
    pub workspace: Vec<f32>,
    /// Matches of one pair: the tracker's output, or a C caller's matches converted.
    pub matches: Vec<PointMatch>,
    /// Largest plane (width, height), px.
    pub max_plane: (usize, usize),
    /// The gyro history the estimate runs on: a copy of the engine's, made at each estimate.
    pub history: ScratchHistory,
}

/// A gyro history of the engine's capacity (a const generic in the core), for the estimate.
#[derive(Debug)]
pub enum ScratchHistory {
    /// 2048 samples.
    Small(Box<GyroHistory<2048>>),
    /// 8192 samples.
    Default(Box<GyroHistory<8192>>),
    /// 16384 samples.
    Large(Box<GyroHistory<16384>>),
}

impl ScratchHistory {
    /// An empty history of `capacity` samples (2048, 8192 or 16384) and `config`'s limits.
    pub fn new(capacity: u32, config: HistoryConfig) -> Result<Self, gyrofuse_result> {
        fn boxed<const N: usize>(
            config: HistoryConfig,
        ) -> Result<Box<GyroHistory<N>>, gyrofuse_result> {
            let h = GyroHistory::new(config).map_err(|_| GYROFUSE_BAD_CONFIG)?;
            try_box(h).ok_or(GYROFUSE_OUT_OF_MEMORY)
        }
        Ok(match capacity {
            2048 => Self::Small(boxed(config)?),
            8192 => Self::Default(boxed(config)?),
            16384 => Self::Large(boxed(config)?),
            _ => return Err(GYROFUSE_BAD_CONFIG),
        })
    }

    /// Heap bytes of a history of `capacity` samples (0 for an unsupported capacity).
    pub const fn footprint_bytes(capacity: u32) -> usize {
        match capacity {
            2048 => size_of::<GyroHistory<2048>>(),
            8192 => size_of::<GyroHistory<8192>>(),
            16384 => size_of::<GyroHistory<16384>>(),
            _ => 0,
        }
    }

    /// Holds exactly `source`'s samples: cleared, then each pushed in order (the same samples
    /// into a history of the same capacity and limits: the same windows). No allocation.
    pub fn copy_from<const N: usize>(&mut self, source: &GyroHistory<N>) {
        fn refill<const M: usize, const N: usize>(h: &mut GyroHistory<M>, s: &GyroHistory<N>) {
            h.clear();
            for sample in s.iter() {
                // Each was accepted by a history of the same limits, in this order.
                let _ = h.push(*sample);
            }
        }
        match self {
            Self::Small(h) => refill(h, source),
            Self::Default(h) => refill(h, source),
            Self::Large(h) => refill(h, source),
        }
    }

    /// The estimate of `estimator` on this history under `camera`.
    pub fn estimate(
        &self,
        estimator: &mut StandardSyncEstimator,
        camera: &CameraModel,
    ) -> Result<SyncEstimate, SyncError> {
        match self {
            Self::Small(h) => estimator.estimate(&**h, camera),
            Self::Default(h) => estimator.estimate(&**h, camera),
            Self::Large(h) => estimator.estimate(&**h, camera),
        }
    }
}

impl core::fmt::Debug for SyncState {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SyncState")
            .field("pairs", &self.estimator.len())
            .field("tracker", &self.tracker)
            .field("max_plane", &self.max_plane)
            .finish_non_exhaustive()
    }
}

impl SyncState {
    /// Allocates everything sync needs, once, for an engine whose history holds `capacity`
    /// samples under `history`'s limits. Builds the estimator and the history by value (330
    /// and up to 512 KiB of stack): call it on the engine's build thread.
    pub fn new(
        config: &gyrofuse_sync_config,
        capacity: u32,
        history: HistoryConfig,
    ) -> Result<Box<Self>, gyrofuse_result> {
        let (sync, tracker) = config.check()?;
        let max_plane = (config.max_plane_width as usize, config.max_plane_height as usize);
        let len = gyrofuse_core::workspace_len(max_plane.0, max_plane.1, &tracker)
            .map_err(|_| GYROFUSE_BAD_CONFIG)?;
        let estimator = StandardSyncEstimator::new(sync).map_err(|_| GYROFUSE_BAD_CONFIG)?;
        let estimator = try_box(estimator).ok_or(GYROFUSE_OUT_OF_MEMORY)?;
        let workspace = try_zeroed::<f32>(len).ok_or(GYROFUSE_OUT_OF_MEMORY)?;
        let matches = try_zeroed::<PointMatch>(GYROFUSE_SYNC_MAX_MATCHES as usize)
            .ok_or(GYROFUSE_OUT_OF_MEMORY)?;
        let history = ScratchHistory::new(capacity, history)?;
        try_box(Self { estimator, tracker, workspace, matches, max_plane, history })
            .ok_or(GYROFUSE_OUT_OF_MEMORY)
    }

    /// Heap bytes of the sync state for `config` beside an engine of history `capacity` (0 if
    /// it is invalid).
    pub fn footprint_bytes(config: &gyrofuse_sync_config, capacity: u32) -> usize {
        let Ok((_, tracker)) = config.check() else { return 0 };
        let (w, h) = (config.max_plane_width as usize, config.max_plane_height as usize);
        let workspace = gyrofuse_core::workspace_len(w, h, &tracker).unwrap_or(0);
        size_of::<Self>()
            + size_of::<StandardSyncEstimator>()
            + workspace * size_of::<f32>()
            + GYROFUSE_SYNC_MAX_MATCHES as usize * size_of::<PointMatch>()
            + ScratchHistory::footprint_bytes(capacity)
    }

    /// Tracks luma plane `a` into `b` (`width × height`, rows `stride` bytes apart) into
    /// [`SyncState::matches`], scaled by `scale` to stream px; returns how many.
    pub fn track(
        &mut self,
        a: &[u8],
        b: &[u8],
        width: usize,
        height: usize,
        stride: usize,
        scale: f32,
    ) -> Result<usize, gyrofuse_result> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(GYROFUSE_SYNC_BAD_SCALE);
        }
        if width > self.max_plane.0 || height > self.max_plane.1 {
            return Err(GYROFUSE_SYNC_PLANE_TOO_LARGE);
        }
        let len = gyrofuse_core::workspace_len(width, height, &self.tracker).map_err(track_code)?;
        let workspace = self.workspace.get_mut(..len).ok_or(GYROFUSE_SYNC_PLANE_TOO_LARGE)?;
        let plane = |data| gyrofuse_core::Plane { data, width, height, stride, channels: 1 };
        let out = self.matches.get_mut(..self.tracker.max_corners).ok_or(GYROFUSE_INTERNAL)?;
        let n = gyrofuse_core::track(&plane(a), &plane(b), &self.tracker, workspace, out)
            .map_err(track_code)?;
        for m in out.iter_mut().take(n) {
            *m = m.scaled(scale);
        }
        Ok(n)
    }

    /// Copies matches given as `{ax, ay, bx, by}` floats (Java's layout) into
    /// [`SyncState::matches`]; returns how many.
    pub fn take_xy(&mut self, xy: &[f32]) -> Result<usize, gyrofuse_result> {
        if !xy.len().is_multiple_of(4) {
            return Err(GYROFUSE_BAD_LENGTH);
        }
        let out = self.matches.get_mut(..xy.len() / 4).ok_or(GYROFUSE_BAD_LENGTH)?;
        for (dst, v) in out.iter_mut().zip(xy.chunks_exact(4)) {
            *dst = PointMatch { a: [v[0], v[1]], b: [v[2], v[3]] };
        }
        Ok(xy.len() / 4)
    }

    /// Copies C's matches into [`SyncState::matches`]; returns how many.
    pub fn take_matches(&mut self, m: &[gyrofuse_point_match]) -> Result<usize, gyrofuse_result> {
        let out = self.matches.get_mut(..m.len()).ok_or(GYROFUSE_BAD_LENGTH)?;
        for (dst, src) in out.iter_mut().zip(m) {
            *dst = PointMatch { a: src.a, b: src.b };
        }
        Ok(m.len())
    }
}

/// The result code of a tracker refusal.
fn track_code(e: TrackError) -> gyrofuse_result {
    match e {
        TrackError::WorkspaceTooSmall { .. } => GYROFUSE_SYNC_PLANE_TOO_LARGE,
        TrackError::BadPlane { .. } => GYROFUSE_SYNC_BAD_PLANE,
        TrackError::SizeMismatch { .. } => GYROFUSE_SIZE_MISMATCH,
        _ => GYROFUSE_INTERNAL,
    }
}

impl From<SyncError> for gyrofuse_result {
    fn from(e: SyncError) -> Self {
        match e {
            SyncError::BadConfig(_) => GYROFUSE_BAD_CONFIG,
            SyncError::FrameA(_) | SyncError::FrameB(_) => GYROFUSE_BAD_FRAME,
            SyncError::FramesOutOfOrder => GYROFUSE_SYNC_FRAMES_OUT_OF_ORDER,
            SyncError::Coverage(CoverageError::Gap { .. }) => GYROFUSE_GAP,
            SyncError::Coverage(_) => GYROFUSE_NOT_COVERED,
            SyncError::GyroTooDense => GYROFUSE_SYNC_GYRO_TOO_DENSE,
            SyncError::NoUsableMatches => GYROFUSE_SYNC_NO_USABLE_MATCHES,
            SyncError::NoReadout => GYROFUSE_SYNC_NO_READOUT,
            SyncError::TooFewPairs { .. } => GYROFUSE_SYNC_TOO_FEW_PAIRS,
            SyncError::TooFewPoints { .. } => GYROFUSE_SYNC_TOO_FEW_POINTS,
            SyncError::MotionTooWeak { .. } => GYROFUSE_SYNC_MOTION_TOO_WEAK,
            SyncError::AtSearchEdge { .. } => GYROFUSE_SYNC_AT_SEARCH_EDGE,
            SyncError::ReadoutAtBound { .. } => GYROFUSE_SYNC_READOUT_AT_BOUND,
            SyncError::Uncertain { .. } => GYROFUSE_SYNC_UNCERTAIN,
            _ => GYROFUSE_INTERNAL,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_the_core_default() {
        let d = gyrofuse_sync_config::defaults();
        let (sync, tracker) = d.check().unwrap();
        assert_eq!(sync, SyncConfig::default());
        assert_eq!(tracker, TrackerConfig::default());
        for bad in [
            gyrofuse_sync_config { min_pairs: 1, ..d },
            gyrofuse_sync_config { max_plane_width: 0, ..d },
            gyrofuse_sync_config { tracker_max_corners: 5000, ..d },
            gyrofuse_sync_config { search_step_ns: 0, ..d },
        ] {
            assert_eq!(bad.check().unwrap_err(), GYROFUSE_BAD_CONFIG, "{bad:?}");
        }
    }

    #[test]
    fn each_refusal_has_its_own_code() {
        let refusals = [
            SyncError::FramesOutOfOrder,
            SyncError::GyroTooDense,
            SyncError::NoUsableMatches,
            SyncError::NoReadout,
            SyncError::TooFewPairs { have: 1, need: 3 },
            SyncError::TooFewPoints { have: 1, need: 3 },
            SyncError::MotionTooWeak { sensitivity_px_per_ms: 0.0 },
            SyncError::AtSearchEdge { offset_ns: 0 },
            SyncError::ReadoutAtBound { readout_ns: 0 },
            SyncError::Uncertain { offset_std_ns: 0.0 },
        ];
        let codes: Vec<gyrofuse_result> =
            refusals.iter().map(|e| gyrofuse_result::from(*e)).collect();
        for (i, c) in codes.iter().enumerate() {
            assert!((500..600).contains(&(*c as i32)), "{c:?}");
            assert!(!codes[..i].contains(c), "{c:?} twice");
        }
    }
}
