//! Sync on a host: the gyro time offset and readout of a recorded log estimated from its
//! frames (`gyrofuse sync`, the `gyro-*-synced` methods of `gyrofuse eval`).
//!
//! Each frame is turned into BT.601 luma and halved (2×2 means), as a HAL would feed its
//! low-resolution luma; the core's tracker ([`gyrofuse_core::track`]) matches consecutive
//! frames, the matches are brought to the stream's pixels, and the core's
//! [`SyncEstimator`] does the rest. The on-line C path (`gyrofuse_sync_*` in gyrofuse-ffi)
//! holds the same estimator type and takes the same planes, so it gives the same estimate.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use gyrofuse_core::{
    Frame, Plane, PointMatch, SyncConfig, SyncError, SyncEstimate, TrackError, TrackerConfig,
};

use crate::image::{ImageError, read_rgb8};
use crate::input::Loaded;
use crate::profile::{CameraProfile, ProfileError};
use crate::replay::{Replay, ReplayError};

/// The estimator of the host and of the C ABI (more pairs than it holds: the last ones are
/// used).
pub type Estimator = gyrofuse_core::sync::StandardSyncEstimator;

/// Why a recording could not be synced (the estimator's own refusals are
/// [`SyncRunError::Sync`]).
#[derive(Debug)]
#[non_exhaustive]
pub enum SyncRunError {
    /// The folder has no frame with this number.
    MissingFrame(PathBuf, u64),
    /// A frame could not be read.
    Image(ImageError),
    /// A frame's size is not the camera stream's.
    FrameSize {
        /// The frame.
        path: PathBuf,
        /// Its size.
        size: (usize, usize),
        /// The stream's.
        stream: (usize, usize),
    },
    /// The log could not be replayed for a pair.
    Replay(ReplayError),
    /// The tracker refused a pair.
    Track(u64, TrackError),
    /// The estimator refused a pair or the estimate.
    Sync(SyncError),
    /// The estimate could not be written into the camera profile.
    Profile(ProfileError),
}

impl fmt::Display for SyncRunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::MissingFrame(dir, n) => {
                write!(
                    f,
                    "{}: no frame numbered {n} (frames are numbered by the digits ending their names)",
                    dir.display()
                )
            }
            Self::Image(e) => write!(f, "{e}"),
            Self::FrameSize { path, size, stream } => write!(
                f,
                "{}: {}×{} but the camera's stream is {}×{}",
                path.display(),
                size.0,
                size.1,
                stream.0,
                stream.1
            ),
            Self::Replay(e) => write!(f, "{e}"),
            Self::Track(n, e) => write!(f, "pair {n}→{}: tracker: {e}", n + 1),
            Self::Sync(e) => write!(f, "sync: {e}"),
            Self::Profile(e) => write!(f, "the synced camera: {e}"),
        }
    }
}

impl std::error::Error for SyncRunError {}

/// A plane of 8-bit luma, row-major, no padding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Luma {
    /// Samples.
    pub data: Vec<u8>,
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
}

impl Luma {
    /// BT.601 luma of interleaved RGB8 (`Y = (77 R + 150 G + 29 B + 128) >> 8`).
    pub fn from_rgb(rgb: &[u8], width: usize, height: usize) -> Self {
        let data = rgb
            .chunks_exact(3)
            .take(width * height)
            .map(|p| {
                ((77 * u32::from(p[0]) + 150 * u32::from(p[1]) + 29 * u32::from(p[2]) + 128) >> 8)
                    as u8
            })
            .collect();
        Self { data, width, height }
    }

    /// Half the size (odd last rows and columns dropped), each sample the rounded mean of 2×2.
    pub fn half(&self) -> Self {
        let (w, h) = (self.width / 2, self.height / 2);
        let mut data = Vec::with_capacity(w * h);
        for y in 0..h {
            let (r0, r1) =
                (&self.data[2 * y * self.width..], &self.data[(2 * y + 1) * self.width..]);
            for x in 0..w {
                let s = u32::from(r0[2 * x])
                    + u32::from(r0[2 * x + 1])
                    + u32::from(r1[2 * x])
                    + u32::from(r1[2 * x + 1]);
                data.push(((s + 2) / 4) as u8);
            }
        }
        Self { data, width: w, height: h }
    }

    /// The plane as the core takes it.
    pub fn plane(&self) -> Plane<'_, u8> {
        Plane {
            data: &self.data,
            width: self.width,
            height: self.height,
            stride: self.width,
            channels: 1,
        }
    }
}

/// The tracker's matches of `a` → `b` (half-size luma of frames at the stream size), in the
/// stream's pixels.
pub fn match_planes(
    a: &Luma,
    b: &Luma,
    tracker: &TrackerConfig,
) -> Result<Vec<PointMatch>, TrackError> {
    let mut workspace = vec![0f32; gyrofuse_core::workspace_len(a.width, a.height, tracker)?];
    let mut out = vec![PointMatch::default(); tracker.max_corners];
    let n = gyrofuse_core::track(&a.plane(), &b.plane(), tracker, &mut workspace, &mut out)?;
    out.truncate(n);
    Ok(out.into_iter().map(|m| m.scaled(2.0)).collect())
}

/// One pair as the estimator got it.
#[derive(Clone, Debug)]
pub struct SyncedPair {
    /// Frame a's number.
    pub a: u64,
    /// The tracker's matches, in stream pixels.
    pub matches: Vec<PointMatch>,
    /// Matches the estimator kept.
    pub kept: usize,
}

/// What [`sync_recording`] found.
#[derive(Debug)]
pub struct SyncRun {
    /// The estimate, or the estimator's reason for refusing.
    pub estimate: Result<SyncEstimate, SyncError>,
    /// The pairs fed, in order.
    pub pairs: Vec<SyncedPair>,
    /// The camera's declared offset, ns (the search's centre).
    pub declared_offset_ns: i64,
    /// The frames' declared readout (of the first pair's frame a), ns.
    pub declared_readout_ns: i64,
}

/// Estimates the offset and readout of `loaded` (with `profile`) from the frames `frames`
/// (number → image file, as [`crate::image::frame_files`] gives them) of the pairs
/// `first..=last` (`a` → `a + 1`).
pub fn sync_recording(
    loaded: &Loaded,
    profile: &CameraProfile,
    frames: &BTreeMap<u64, PathBuf>,
    (first, last): (u64, u64),
    tracker: &TrackerConfig,
    config: SyncConfig,
) -> Result<SyncRun, SyncRunError> {
    let camera = profile.camera;
    let stream = (camera.width() as usize, camera.height() as usize);
    let mut replay = Replay::new(
        &loaded.log.gyro,
        &loaded.frames,
        profile.clone(),
        gyrofuse_core::HistoryConfig::default(),
    )
    .expect("the default history configuration is valid");
    let mut sync = Box::new(Estimator::new(config).map_err(SyncRunError::Sync)?);
    let dir =
        frames.values().next().and_then(|p| p.parent()).unwrap_or(Path::new(".")).to_path_buf();
    let read = |n: u64| -> Result<Luma, SyncRunError> {
        let path = frames.get(&n).ok_or_else(|| SyncRunError::MissingFrame(dir.clone(), n))?;
        let (w, h, rgb) = read_rgb8(path).map_err(SyncRunError::Image)?;
        if (w, h) != stream {
            return Err(SyncRunError::FrameSize { path: path.clone(), size: (w, h), stream });
        }
        Ok(Luma::from_rgb(&rgb, w, h).half())
    };
    let mut pairs = Vec::new();
    let mut previous: Option<Luma> = None;
    let mut declared_readout_ns = profile.readout_ns;
    for n in first..=last {
        let (fa, fb): (Frame, Frame) = replay.prepare_pair(n).map_err(SyncRunError::Replay)?;
        if n == first {
            declared_readout_ns = fa.rolling_shutter_skew_ns;
        }
        let a = match previous.take() {
            Some(luma) => luma,
            None => read(n)?,
        };
        let b = read(n + 1)?;
        let matches = match_planes(&a, &b, tracker).map_err(|e| SyncRunError::Track(n, e))?;
        let kept = match sync.add_pair(&camera, &fa, &fb, &matches) {
            Ok(added) => added.kept,
            Err(SyncError::NoUsableMatches) => 0,
            Err(e) => return Err(SyncRunError::Sync(e)),
        };
        pairs.push(SyncedPair { a: n, matches, kept });
        previous = Some(b);
    }
    let estimate = sync.estimate(replay.history(), &camera);
    Ok(SyncRun {
        estimate,
        pairs,
        declared_offset_ns: camera.gyro_time_offset_ns(),
        declared_readout_ns,
    })
}

/// `loaded` and `profile` with the estimate declared: the camera's offset, and every frame's
/// rolling-shutter skew (and the profile's readout) set to the estimated readout.
pub fn apply(
    loaded: &mut Loaded,
    profile: &CameraProfile,
    estimate: &SyncEstimate,
) -> Result<CameraProfile, SyncRunError> {
    let spec = crate::profile::CameraSpec {
        gyro_time_offset_ns: estimate.gyro_time_offset_ns,
        readout_ns: estimate.readout_ns,
        ..profile.spec
    };
    for f in &mut loaded.frames {
        f.rolling_shutter_skew_ns = Some(estimate.readout_ns);
    }
    CameraProfile::from_spec(profile.name.clone(), spec).map_err(SyncRunError::Profile)
}
