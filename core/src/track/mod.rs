//! A small pyramidal point tracker: Shi–Tomasi corners in frame a, tracked into frame b by
//! pyramidal Lucas–Kanade and kept only where tracking back from b lands where it started. It
//! feeds the time-offset estimator of [`crate::sync`] with [`PointMatch`]es.
//!
//! What it does, in order:
//! 1. builds an f32 pyramid of each luma plane (level `k + 1` is level `k` smoothed by the
//!    5×5 binomial `[1 4 6 4 1]ᵀ[1 4 6 4 1] / 256` and sampled at every second pixel, so that level `k`
//!    coordinates are level-0 coordinates divided by `2^k`);
//! 2. scores every pixel of frame a by the minimum eigenvalue of its structure tensor (central
//!    differences summed over a 3×3 block), keeps the best pixel of each `min_distance`-px
//!    grid cell, and takes at most `max_corners` of them above `quality` × the best score,
//!    **round-robin over the grid's rows** (each row's best, then each row's second best, …),
//!    so that every row band of the rolling shutter keeps points even when the texture is
//!    uneven;
//! 3. tracks each corner coarse to fine by forward-additive Lucas–Kanade (bilinear sub-pixel
//!    sampling, Gauss–Newton steps until one is below `stop_step_px` or `iterations` are
//!    done), refusing a point whose window leaves the image at any level or whose 2×2 system's
//!    smaller eigenvalue (per window pixel) is below `min_eigenvalue`;
//! 4. tracks the found point back from b to a the same way and keeps the match only if it
//!    lands within `max_forward_backward_px` of the corner.
//!
//! What it does not: colour, descriptors, outlier rejection by a motion model (the estimator's
//! job), sub-pixel corner refinement (corners sit on pixel centres of frame a), affine or
//! illumination-compensated windows, or any state between calls.
//!
//! Conventions: pixel coordinates of the planes given, x right, y down, the centre of pixel
//! `(i, j)` at `(i, j)`, as [`PointMatch`] has them; scale half-size results with
//! [`PointMatch::scaled`]. Intensities are the u8 values as f32 (0..=255), so eigenvalues are in
//! (levels/px)². Matches come out in the grid's order, cell row by cell row (top to bottom),
//! left to right within a row: deterministic for the same input.
//!
//! Cost and memory: the caller gives [`workspace_len`] f32 of scratch (both pyramids, about
//! `2 · 4/3 · W · H`, plus 12 f32 per column, 4 per grid cell and one window's scratch);
//! [`track`] takes O(W·H·levels + max_corners · levels · iterations · (2r + 1)²) time, plus
//! O(C log C) to rank the C = ⌈W/d⌉·⌈H/d⌉ grid cells, and no heap.
//!
//! Panics: none. Bad planes, sizes, configs and workspaces are a [`TrackError`]; once those
//! checks pass, [`track`] returns `Ok` for any pixel values.
//!
//! ```
//! use gyrofuse_core::{Plane, PointMatch, TrackerConfig, track, workspace_len};
//!
//! // A blobby texture, and the same moved by (3, 2) px.
//! let (w, h) = (96, 80);
//! let tex = |x: f32, y: f32| 128.0 + 60.0 * (0.31 * x).sin() * (0.23 * y).cos()
//!     + 40.0 * (0.17 * x + 0.29 * y).sin();
//! let a: Vec<u8> = (0..w * h).map(|i| tex((i % w) as f32, (i / w) as f32) as u8).collect();
//! let b: Vec<u8> =
//!     (0..w * h).map(|i| tex((i % w) as f32 - 3.0, (i / w) as f32 - 2.0) as u8).collect();
//! let plane = |data| Plane { data, width: w, height: h, stride: w, channels: 1 };
//! let config = TrackerConfig { levels: 2, min_distance: 12, ..TrackerConfig::default() };
//! let mut workspace = vec![0.0f32; workspace_len(w, h, &config)?];
//! let mut out = [PointMatch::default(); 64];
//! let n = track(&plane(&a), &plane(&b), &config, &mut workspace, &mut out)?;
//! assert!(n > 10);
//! let good = out[..n].iter()
//!     .filter(|m| (m.b[0] - m.a[0] - 3.0).abs() < 0.3 && (m.b[1] - m.a[1] - 2.0).abs() < 0.3)
//!     .count();
//! assert!(good * 10 >= n * 9, "{good} of {n}");
//! # Ok::<(), gyrofuse_core::TrackError>(())
//! ```

mod corners;
mod lk;
mod pyramid;

use core::fmt;

use crate::sync::PointMatch;
use crate::warp::Plane;

/// Deepest pyramid accepted ([`TrackerConfig::levels`]).
pub const MAX_LEVELS: usize = 8;
/// Largest window radius accepted ([`TrackerConfig::window_radius`]), px.
pub const MAX_WINDOW_RADIUS: usize = 15;
/// Most Gauss–Newton iterations accepted per level ([`TrackerConfig::iterations`]).
pub const MAX_ITERATIONS: usize = 100;

/// How corners are chosen and tracked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerConfig {
    /// Pyramid levels including the full-size one, 1..=[`MAX_LEVELS`]. Motion up to about
    /// `window_radius · (2^levels − 1)` px is found.
    pub levels: usize,
    /// Half-size of the square Lucas–Kanade window, px at every level, 1..=[`MAX_WINDOW_RADIUS`]:
    /// the window is `2r + 1` px wide.
    pub window_radius: usize,
    /// Most Gauss–Newton steps per level, 1..=[`MAX_ITERATIONS`].
    pub iterations: usize,
    /// Most matches returned, ≥ 1.
    pub max_corners: usize,
    /// Grid spacing that spreads the corners, px ≥ 1: at most one corner per cell.
    pub min_distance: usize,
    /// A corner's score must be at least this share of the best score, 0..=1.
    pub quality: f32,
    /// Most distance between a corner and the point tracked back from frame b, px, finite ≥ 0.
    pub max_forward_backward_px: f32,
    /// Iterations stop once a step is shorter than this, px, finite > 0.
    pub stop_step_px: f32,
    /// Smallest accepted eigenvalue of the Lucas–Kanade system per window pixel,
    /// (levels/px)², finite ≥ 0: flatter windows are refused as ill-conditioned.
    pub min_eigenvalue: f32,
    /// Largest accepted standard deviation of a match along its least certain direction, px,
    /// positive (infinite keeps every match): the Lucas–Kanade system's own covariance, from
    /// the converged window's residual and gradients. Refuses matches that noise or weak
    /// texture make uncertain, which the forward–backward check passes.
    pub max_match_std_px: f32,
}

impl Default for TrackerConfig {
    /// The defaults and why:
    /// - `levels: 3`, `window_radius: 4`: a 9×9 window finds motion up to about 4 · 7 = 28 px,
    ///   above a hand-held phone's frame-to-frame motion at 800×600 (the real recording moves
    ///   a few px per frame), while the window stays small enough to follow rolling-shutter
    ///   shear;
    /// - `iterations: 20`, `stop_step_px: 0.01`: Gauss–Newton usually stops after 3–6 steps;
    ///   20 bounds the cost of the few that oscillate, and 0.01 px is far below what the
    ///   estimator resolves;
    /// - `max_corners: 300`, `min_distance: 20`: a few hundred well-spread points (an
    ///   800×600 frame has 30 grid rows of 40 cells) constrain the offset and readout well and
    ///   cost little to track;
    /// - `quality: 0.01`: the usual Shi–Tomasi share; low so that weakly textured row bands
    ///   still give points;
    /// - `max_forward_backward_px: 0.5`: a correct track returns within a few hundredths of a
    ///   pixel, an occluded or mismatched one usually by several pixels;
    /// - `min_eigenvalue: 0.1`: a window whose weakest direction has an rms gradient below
    ///   about 0.3 level/px is flat to u8 luma and gives no reliable step; weak but real
    ///   texture above that is kept (the forward–backward check weeds out what goes wrong);
    /// - `max_match_std_px: 0.2`: a match whose own covariance allows more than a fifth of a
    ///   pixel is noise or weak texture; on the noisy and low-contrast `gyrofuse synth`
    ///   validation sequences it halves the matches more than 1 px wrong, and on clean frames it
    ///   keeps nine in ten (choices in docs/sync.md).
    fn default() -> Self {
        Self {
            levels: 3,
            window_radius: 4,
            iterations: 20,
            max_corners: 300,
            min_distance: 20,
            quality: 0.01,
            max_forward_backward_px: 0.5,
            stop_step_px: 0.01,
            min_eigenvalue: 0.1,
            max_match_std_px: 0.2,
        }
    }
}

/// Which field of a [`TrackerConfig`] is out of range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConfigField {
    /// [`TrackerConfig::levels`].
    Levels,
    /// [`TrackerConfig::window_radius`].
    WindowRadius,
    /// [`TrackerConfig::iterations`].
    Iterations,
    /// [`TrackerConfig::max_corners`].
    MaxCorners,
    /// [`TrackerConfig::min_distance`].
    MinDistance,
    /// [`TrackerConfig::quality`].
    Quality,
    /// [`TrackerConfig::max_forward_backward_px`].
    MaxForwardBackward,
    /// [`TrackerConfig::stop_step_px`].
    StopStep,
    /// [`TrackerConfig::min_eigenvalue`].
    MinEigenvalue,
    /// [`TrackerConfig::max_match_std_px`].
    MaxMatchStd,
}

/// Which of the two planes an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlaneId {
    /// The first plane, where corners are found.
    A,
    /// The second plane, where they are tracked to.
    B,
}

/// What is wrong with a plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PlaneFault {
    /// Width or height is zero.
    Empty,
    /// Not a luma plane: `channels` is not 1.
    NotLuma {
        /// The plane's channel count.
        channels: usize,
    },
    /// The row stride is below the width.
    StrideTooSmall,
    /// `data` is shorter than `stride · (height − 1) + width`.
    DataTooShort {
        /// Elements needed.
        needed: usize,
        /// Elements given.
        got: usize,
    },
    /// The smallest pyramid level has no room for a window: each side of the plane must be
    /// at least `min` px for this config.
    TooSmall {
        /// Smallest width and height, px, for these levels and window radius.
        min: usize,
    },
    /// Its size overflows the workspace's arithmetic.
    TooLarge,
}

/// Why [`track`] or [`workspace_len`] refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TrackError {
    /// A plane is unusable.
    BadPlane {
        /// Which plane.
        frame: PlaneId,
        /// What is wrong with it.
        fault: PlaneFault,
    },
    /// The two planes differ in size.
    SizeMismatch {
        /// Frame a's (width, height).
        a: (usize, usize),
        /// Frame b's (width, height).
        b: (usize, usize),
    },
    /// The workspace is shorter than [`workspace_len`].
    WorkspaceTooSmall {
        /// f32 elements needed.
        needed: usize,
        /// f32 elements given.
        got: usize,
    },
    /// A config field is out of range.
    BadConfig(ConfigField),
}

impl TrackerConfig {
    /// Checks every field's range (see each field's doc).
    ///
    /// ```
    /// use gyrofuse_core::TrackerConfig;
    /// use gyrofuse_core::track::ConfigField;
    /// use gyrofuse_core::TrackError;
    ///
    /// assert_eq!(TrackerConfig::default().validate(), Ok(()));
    /// let deep = TrackerConfig { levels: 12, ..TrackerConfig::default() };
    /// assert_eq!(deep.validate(), Err(TrackError::BadConfig(ConfigField::Levels)));
    /// ```
    pub fn validate(&self) -> Result<(), TrackError> {
        let bad = |field| Err(TrackError::BadConfig(field));
        if !(1..=MAX_LEVELS).contains(&self.levels) {
            return bad(ConfigField::Levels);
        }
        if !(1..=MAX_WINDOW_RADIUS).contains(&self.window_radius) {
            return bad(ConfigField::WindowRadius);
        }
        if !(1..=MAX_ITERATIONS).contains(&self.iterations) {
            return bad(ConfigField::Iterations);
        }
        if self.max_corners == 0 {
            return bad(ConfigField::MaxCorners);
        }
        if self.min_distance == 0 {
            return bad(ConfigField::MinDistance);
        }
        if !(0.0..=1.0).contains(&self.quality) {
            return bad(ConfigField::Quality);
        }
        if !(self.max_forward_backward_px.is_finite() && self.max_forward_backward_px >= 0.0) {
            return bad(ConfigField::MaxForwardBackward);
        }
        if !(self.stop_step_px.is_finite() && self.stop_step_px > 0.0) {
            return bad(ConfigField::StopStep);
        }
        if !(self.min_eigenvalue.is_finite() && self.min_eigenvalue >= 0.0) {
            return bad(ConfigField::MinEigenvalue);
        }
        if self.max_match_std_px.is_nan() || self.max_match_std_px <= 0.0 {
            return bad(ConfigField::MaxMatchStd);
        }
        Ok(())
    }
}

impl fmt::Display for ConfigField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Levels => "levels must be 1..=8",
            Self::WindowRadius => "window_radius must be 1..=15",
            Self::Iterations => "iterations must be 1..=100",
            Self::MaxCorners => "max_corners must be at least 1",
            Self::MinDistance => "min_distance must be at least 1 px",
            Self::Quality => "quality must be 0..=1",
            Self::MaxForwardBackward => "max_forward_backward_px must be finite and >= 0",
            Self::StopStep => "stop_step_px must be finite and > 0",
            Self::MinEigenvalue => "min_eigenvalue must be finite and >= 0",
            Self::MaxMatchStd => "max_match_std_px must be > 0 (or infinite)",
        })
    }
}

impl fmt::Display for TrackError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::BadPlane { frame, fault } => {
                let name = match frame {
                    PlaneId::A => "plane a",
                    PlaneId::B => "plane b",
                };
                match fault {
                    PlaneFault::Empty => write!(f, "{name} is empty"),
                    PlaneFault::NotLuma { channels } => {
                        write!(f, "{name} has {channels} channels, the tracker takes luma (1)")
                    }
                    PlaneFault::StrideTooSmall => write!(f, "{name}'s stride is below its width"),
                    PlaneFault::DataTooShort { needed, got } => {
                        write!(f, "{name} holds {got} samples but {needed} are needed")
                    }
                    PlaneFault::TooSmall { min } => write!(
                        f,
                        "{name} is too small for the levels and window: each side needs {min} px"
                    ),
                    PlaneFault::TooLarge => write!(f, "{name} is too large"),
                }
            }
            Self::SizeMismatch { a, b } => {
                write!(f, "plane a is {}x{} but plane b is {}x{}", a.0, a.1, b.0, b.1)
            }
            Self::WorkspaceTooSmall { needed, got } => {
                write!(f, "workspace holds {got} f32 but {needed} are needed")
            }
            Self::BadConfig(field) => write!(f, "bad tracker config: {field}"),
        }
    }
}

impl core::error::Error for TrackError {}

/// f32 elements of scratch that [`track`] needs for `width` × `height` planes with `config`:
/// both pyramids, the corner scorer's rows, the grid's cells and one point's window scratch.
/// Errors as [`track`] would for the config or the size (naming plane a).
///
/// ```
/// use gyrofuse_core::{TrackerConfig, workspace_len};
///
/// let n = workspace_len(800, 600, &TrackerConfig::default())?;
/// // Dominated by the two pyramids of 3 levels: 800×600 + 400×300 + 200×150 f32 each.
/// let pyramids = 2 * (480_000 + 120_000 + 30_000);
/// assert!(n > pyramids && n < pyramids + 20_000);
/// # Ok::<(), gyrofuse_core::TrackError>(())
/// ```
pub fn workspace_len(
    width: usize,
    height: usize,
    config: &TrackerConfig,
) -> Result<usize, TrackError> {
    config.validate()?;
    Layout::new(width, height, config)
        .map(|l| l.total)
        .map_err(|fault| TrackError::BadPlane { frame: PlaneId::A, fault })
}

/// Finds corners in `a` and tracks them into `b`, writing up to `out.len()` (and at most
/// `config.max_corners`) matches to the front of `out`; returns how many. Both planes luma
/// (`channels == 1`) and the same size; `workspace` at least [`workspace_len`] f32, its
/// contents on return unspecified. Nothing is written to `out` on error.
pub fn track(
    a: &Plane<'_, u8>,
    b: &Plane<'_, u8>,
    config: &TrackerConfig,
    workspace: &mut [f32],
    out: &mut [PointMatch],
) -> Result<usize, TrackError> {
    config.validate()?;
    check_plane(a, PlaneId::A)?;
    check_plane(b, PlaneId::B)?;
    if (a.width, a.height) != (b.width, b.height) {
        return Err(TrackError::SizeMismatch { a: (a.width, a.height), b: (b.width, b.height) });
    }
    let layout = Layout::new(a.width, a.height, config)
        .map_err(|fault| TrackError::BadPlane { frame: PlaneId::A, fault })?;
    if workspace.len() < layout.total {
        return Err(TrackError::WorkspaceTooSmall { needed: layout.total, got: workspace.len() });
    }
    // The layout's parts fit in `workspace` (checked above); a short split ends the call empty.
    let Some((pyr_a, rest)) = workspace.split_at_mut_checked(layout.pyramid) else { return Ok(0) };
    let Some((pyr_b, rest)) = rest.split_at_mut_checked(layout.pyramid) else { return Ok(0) };
    let Some((rows, rest)) = rest.split_at_mut_checked(layout.rows) else { return Ok(0) };
    let Some((cells, rest)) = rest.split_at_mut_checked(layout.cells) else { return Ok(0) };
    let Some(scratch) = rest.get_mut(..layout.scratch) else { return Ok(0) };
    let (Some(pyr_a), Some(pyr_b)) = (
        pyramid::Pyramid::build(a, config.levels, pyr_a, rows),
        pyramid::Pyramid::build(b, config.levels, pyr_b, rows),
    ) else {
        return Ok(0);
    };
    let limit = out.len().min(config.max_corners);
    let margin = lk::margins(&pyr_a, config.window_radius);
    let corners = corners::Corners::find(&pyr_a, margin, config, limit, rows, cells);
    let max_fb2 = config.max_forward_backward_px * config.max_forward_backward_px;
    let mut written = 0;
    for p in corners.iter() {
        let Some(forward) = lk::track_point(&pyr_a, &pyr_b, p, config, scratch, true) else {
            continue;
        };
        if forward.std_px > config.max_match_std_px {
            continue;
        }
        let q = forward.at;
        let Some(back) = lk::track_point(&pyr_b, &pyr_a, q, config, scratch, false) else {
            continue;
        };
        let back = back.at;
        let (dx, dy) = (back[0] - p[0], back[1] - p[1]);
        if dx * dx + dy * dy > max_fb2 {
            continue;
        }
        let Some(slot) = out.get_mut(written) else { break };
        *slot = PointMatch { a: p, b: q };
        written += 1;
    }
    Ok(written)
}

/// How the workspace is cut: two pyramids, the corner scorer's rows, the grid's cells, then one
/// point's Lucas–Kanade scratch.
struct Layout {
    pyramid: usize,
    rows: usize,
    cells: usize,
    scratch: usize,
    total: usize,
}

impl Layout {
    fn new(width: usize, height: usize, config: &TrackerConfig) -> Result<Self, PlaneFault> {
        if width == 0 || height == 0 {
            return Err(PlaneFault::Empty);
        }
        let min = lk::min_side(config.levels, config.window_radius);
        let (cw, ch) = pyramid::level_size(width, height, config.levels.saturating_sub(1));
        if cw < lk::min_level_side(config.window_radius)
            || ch < lk::min_level_side(config.window_radius)
        {
            return Err(PlaneFault::TooSmall { min });
        }
        let pyramid = pyramid::len(width, height, config.levels).ok_or(PlaneFault::TooLarge)?;
        let rows = corners::rows_len(width).ok_or(PlaneFault::TooLarge)?;
        let cells =
            corners::cells_len(width, height, config.min_distance).ok_or(PlaneFault::TooLarge)?;
        let scratch = lk::scratch_len(config.window_radius);
        let total = pyramid
            .checked_mul(2)
            .and_then(|v| v.checked_add(rows))
            .and_then(|v| v.checked_add(cells))
            .and_then(|v| v.checked_add(scratch))
            .ok_or(PlaneFault::TooLarge)?;
        Ok(Self { pyramid, rows, cells, scratch, total })
    }
}

fn check_plane(p: &Plane<'_, u8>, frame: PlaneId) -> Result<(), TrackError> {
    let fault = |fault| Err(TrackError::BadPlane { frame, fault });
    if p.width == 0 || p.height == 0 {
        return fault(PlaneFault::Empty);
    }
    if p.channels != 1 {
        return fault(PlaneFault::NotLuma { channels: p.channels });
    }
    if p.stride < p.width {
        return fault(PlaneFault::StrideTooSmall);
    }
    let Some(needed) = (p.height - 1).checked_mul(p.stride).and_then(|v| v.checked_add(p.width))
    else {
        return fault(PlaneFault::TooLarge);
    };
    if p.data.len() < needed {
        return fault(PlaneFault::DataTooShort { needed, got: p.data.len() });
    }
    Ok(())
}
