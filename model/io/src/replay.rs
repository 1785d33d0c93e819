//! Replaying a recorded log through the core engine, pair by pair, the way a camera HAL feeds
//! it: gyro samples are pushed in file order (duplicates dropped, bad samples counted) into a
//! fixed-capacity history only as far as each requested frame pair needs.

use std::fmt;

use gyrofuse_core::{
    FieldDirection, FieldError, FieldSettings, Frame, GyroHistory, GyroRejected, GyroSample,
    GyroStats, HistoryConfig, PairError, PatchHomographies,
};

use crate::profile::CameraProfile;
use gyrofuse_core::log::FrameRecord;

/// History capacity used for replays: the core's default, 8192 samples (8 s at 1 kHz, 20 s at
/// the Mi CC9's 412 Hz), far more than a pair's window.
pub const REPLAY_CAPACITY: usize = gyrofuse_core::gyro::DEFAULT_CAPACITY;

/// Samples pushed past the end of a pair's window before it is computed, ns (covers the
/// rolling shutter of frame b, its exposure and a time offset up to this much).
const LOOKAHEAD_NS: i64 = 200_000_000;

/// Why a pair could not be replayed.
#[derive(Debug)]
#[non_exhaustive]
pub enum ReplayError {
    /// The log has no frame with this number.
    UnknownFrame(u64),
    /// The core refused the pair.
    Pair {
        /// Frame a's number.
        a: u64,
        /// The core's reason.
        error: PairError,
    },
    /// The pair's window reaches back past samples the history already dropped (pairs must be
    /// requested in increasing order).
    NotInOrder(u64),
    /// A field of another size than the camera's stream (at its level) was asked for.
    FrameSize {
        /// The camera's stream size at the level, (width, height).
        expected: (usize, usize),
        /// The size asked for.
        given: (usize, usize),
    },
    /// The core refused the field request for another reason.
    Field(FieldError),
}

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownFrame(n) => write!(f, "the log has no frame {n}"),
            Self::Pair { a, error } => write!(f, "pair {a}→{}: {error}", a + 1),
            Self::NotInOrder(n) => {
                write!(f, "pair {n} requested after later pairs; replay pairs in order")
            }
            Self::FrameSize { expected, given } => write!(
                f,
                "the camera's stream is {}×{} but the frames are {}×{}",
                expected.0, expected.1, given.0, given.1
            ),
            Self::Field(e) => write!(f, "gyro field: {e}"),
        }
    }
}

impl std::error::Error for ReplayError {}

/// A log being replayed into a core history.
pub struct Replay<'log> {
    samples: std::slice::Iter<'log, GyroSample>,
    frames: &'log [FrameRecord],
    history: Box<GyroHistory<REPLAY_CAPACITY>>,
    /// The first sample rejected, kept for the report.
    pub first_rejection: Option<GyroRejected>,
    profile: CameraProfile,
}

impl<'log> Replay<'log> {
    /// Starts a replay of `samples` (file order) and `frames` (sorted by number, each with one,
    /// as [`crate::logs::LoadedLog::frames`] gives them).
    pub fn new(
        samples: &'log [GyroSample],
        frames: &'log [FrameRecord],
        profile: CameraProfile,
        config: HistoryConfig,
    ) -> Result<Self, gyrofuse_core::HistoryConfigError> {
        Ok(Self {
            samples: samples.iter(),
            frames,
            history: Box::new(GyroHistory::new(config)?),
            first_rejection: None,
            profile,
        })
    }

    /// The frame numbered `number`; without a skew in the log it gets the profile's readout,
    /// without
    /// an exposure 0.
    pub fn frame(&self, number: u64) -> Result<Frame, ReplayError> {
        let i = self
            .frames
            .binary_search_by_key(&Some(number), |f| f.number)
            .map_err(|_| ReplayError::UnknownFrame(number))?;
        let r = self.frames[i];
        Ok(Frame {
            number,
            timestamp_ns: r.timestamp_ns,
            exposure_ns: r.exposure_ns.unwrap_or(0),
            rolling_shutter_skew_ns: r.rolling_shutter_skew_ns.unwrap_or(self.profile.readout_ns),
        })
    }

    /// Pushes samples until the history holds everything up to `t_ns` plus the look-ahead.
    fn feed_until(&mut self, t_ns: i64) {
        let target = t_ns.saturating_add(LOOKAHEAD_NS);
        while self.history.newest().is_none_or(|s| s.t_ns <= target) {
            let Some(sample) = self.samples.next() else { break };
            if let Err(rejected) = self.history.push(*sample) {
                self.first_rejection.get_or_insert(rejected);
            }
        }
    }

    /// Frames `a` and `a + 1` with the history fed far enough for them.
    pub fn prepare_pair(&mut self, a: u64) -> Result<(Frame, Frame), ReplayError> {
        let (fa, fb) = (self.frame(a)?, self.frame(a + 1)?);
        self.feed_until(
            fb.timestamp_ns
                .saturating_add(fb.rolling_shutter_skew_ns)
                .saturating_add(fb.exposure_ns),
        );
        if self.history.oldest().is_some_and(|s| s.t_ns > fa.timestamp_ns)
            && self.history.stats().dropped_oldest > 0
        {
            return Err(ReplayError::NotInOrder(a));
        }
        Ok((fa, fb))
    }

    /// Per-patch homographies of pair `a` → `a + 1`.
    pub fn homographies(
        &mut self,
        a: u64,
        settings: &FieldSettings,
    ) -> Result<PatchHomographies, ReplayError> {
        let (fa, fb) = self.prepare_pair(a)?;
        PatchHomographies::compute(
            &self.history,
            &self.profile.camera,
            settings.integrator,
            settings.layout,
            &fa,
            &fb,
        )
        .map_err(|error| ReplayError::Pair { a, error })
    }

    /// The core's gyro fields of pair `a` → `a + 1` at pyramid `level`, one per entry of
    /// `directions`, each `width × height` interleaved `u, v` in that level's pixels (the
    /// camera's stream size at the level).
    pub fn fields(
        &mut self,
        a: u64,
        settings: &FieldSettings,
        level: u32,
        directions: &[FieldDirection],
        (width, height): (usize, usize),
    ) -> Result<Vec<Vec<f32>>, ReplayError> {
        let (fa, fb) = self.prepare_pair(a)?;
        let camera = self.profile.camera;
        directions
            .iter()
            .map(|&direction| {
                let mut out = vec![0.0f32; 2 * width * height];
                gyrofuse_core::write_field(
                    &self.history,
                    &camera,
                    settings,
                    &fa,
                    &fb,
                    level,
                    direction,
                    &mut out,
                    width,
                    height,
                    2 * width,
                )
                .map_err(|e| match e {
                    FieldError::Pair(error) => ReplayError::Pair { a, error },
                    FieldError::SizeMismatch { expected, given } => {
                        ReplayError::FrameSize { expected, given }
                    }
                    other => ReplayError::Field(other),
                })?;
                Ok(out)
            })
            .collect()
    }

    /// The core's forward gyro field of pair `a` → `a + 1` at the stream size `width × height`
    /// (level 0).
    pub fn forward_field(
        &mut self,
        a: u64,
        settings: &FieldSettings,
        size: (usize, usize),
    ) -> Result<Vec<f32>, ReplayError> {
        let mut fields = self.fields(a, settings, 0, &[FieldDirection::Forward], size)?;
        Ok(fields.pop().unwrap_or_default())
    }

    /// The history as fed so far.
    pub fn history(&self) -> &GyroHistory<REPLAY_CAPACITY> {
        &self.history
    }

    /// The camera profile.
    pub fn profile(&self) -> &CameraProfile {
        &self.profile
    }

    /// Push counters so far.
    pub fn stats(&self) -> &GyroStats {
        self.history.stats()
    }
}
