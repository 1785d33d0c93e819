//! Rolling-shutter row patches: the frame's rows split into P bands read out one after the
//! other, one rotation-only homography `H_n = K G_n K⁻¹` per patch.
//!
//! Patch `n` of `P` sits at the stream fraction `φ_n` of the readout (in readout order):
//! [`PatchAnchor::BandStart`] puts it at the band's first row, `φ_n = n / P`, which with a
//! stream covering the whole readout is the authors' time `t + readout · n / P`;
//! [`PatchAnchor::BandCenter`] at the band's middle, `φ_n = (n + ½) / P`.

use core::fmt;

use heapless::Vec;
use nalgebra::Matrix3;

use crate::camera::{CameraModel, Intrinsics};
use crate::frame::Frame;
use crate::gyro::GyroHistory;
use crate::integrate::{Integrator, Pair, PairError};
use crate::rotation::Rotation;

/// Largest number of row patches.
pub const MAX_PATCHES: usize = 64;
/// The paper's number of row patches.
pub const DEFAULT_PATCHES: usize = 14;

/// Where on the image a patch's rotation is taken.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PatchAnchor {
    /// The band's first row (the authors' patch times).
    BandStart,
    /// The band's middle row (the default: half the error of `BandStart` against per-row
    /// fields, docs/accuracy.md).
    #[default]
    BandCenter,
}

impl PatchAnchor {
    /// Offset of the anchor inside its band, in bands.
    pub(crate) fn offset(self) -> f64 {
        match self {
            Self::BandStart => 0.0,
            Self::BandCenter => 0.5,
        }
    }
}

/// How the rows are split into patches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PatchLayout {
    count: usize,
    anchor: PatchAnchor,
}

/// Why a patch layout was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PatchLayoutError {
    /// The count must be 1..=[`MAX_PATCHES`].
    BadCount,
}

impl fmt::Display for PatchLayoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the number of row patches must be 1..={MAX_PATCHES}")
    }
}

impl core::error::Error for PatchLayoutError {}

impl PatchLayout {
    /// `count` patches (1..=[`MAX_PATCHES`]) anchored at `anchor`.
    pub const fn new(count: usize, anchor: PatchAnchor) -> Result<Self, PatchLayoutError> {
        if count == 0 || count > MAX_PATCHES {
            return Err(PatchLayoutError::BadCount);
        }
        Ok(Self { count, anchor })
    }

    /// Number of patches.
    pub const fn count(&self) -> usize {
        self.count
    }

    /// Where each patch's rotation is taken.
    pub const fn anchor(&self) -> PatchAnchor {
        self.anchor
    }

    /// Stream fraction (readout order) of patch `n`.
    pub fn fraction(&self, n: usize) -> f64 {
        (n as f64 + self.anchor.offset()) / self.count as f64
    }
}

impl Default for PatchLayout {
    /// 14 patches (the paper) at the band centres.
    fn default() -> Self {
        Self { count: DEFAULT_PATCHES, anchor: PatchAnchor::BandCenter }
    }
}

/// The per-patch rotations and homographies of one frame pair.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchHomographies {
    layout: PatchLayout,
    intrinsics: Intrinsics,
    rotations: Vec<Rotation, MAX_PATCHES>,
}

impl PatchHomographies {
    /// Integrates frame pair `a` → `b`: one rotation `G_n` per patch, with `x_b ~ K G_n K⁻¹ x_a`.
    pub fn compute<const N: usize>(
        history: &GyroHistory<N>,
        camera: &CameraModel,
        integrator: Integrator,
        layout: PatchLayout,
        a: &Frame,
        b: &Frame,
    ) -> Result<Self, PairError> {
        let rows = camera.row_timing();
        let count = layout.count();
        let u_lo = rows.readout_fraction(layout.fraction(0));
        let u_hi = rows.readout_fraction(layout.fraction(count - 1));
        let mut pair = Pair::new(history, camera, integrator, a, b, u_lo, u_hi)?;
        // `count` <= MAX_PATCHES, so every push fits.
        let (mut fractions, mut rotations) = (Vec::<f64, MAX_PATCHES>::new(), Vec::new());
        for n in 0..count {
            let _ = fractions.push(rows.readout_fraction(layout.fraction(n)));
            let _ = rotations.push(Rotation::identity());
        }
        pair.rotations_same_fraction(&fractions, &mut rotations);
        Ok(Self { layout, intrinsics: *camera.intrinsics(), rotations })
    }

    /// The layout the patches were computed for.
    pub fn layout(&self) -> &PatchLayout {
        &self.layout
    }

    /// Number of patches.
    pub fn len(&self) -> usize {
        self.rotations.len()
    }

    /// Whether there is no patch (never, for a computed set).
    pub fn is_empty(&self) -> bool {
        self.rotations.is_empty()
    }

    /// `G_n`, the rotation of patch `n` (`x_b ~ K G_n K⁻¹ x_a`).
    pub fn rotations(&self) -> &[Rotation] {
        &self.rotations
    }

    /// `H_n = K G_n K⁻¹` divided by `H[2][2]`, row-major, at the stream's size.
    pub fn homography(&self, n: usize) -> Option<[f64; 9]> {
        self.rotations.get(n).map(|g| homography(&self.intrinsics, g))
    }

    /// All homographies in patch order, as [`PatchHomographies::homography`].
    pub fn homographies(&self) -> impl Iterator<Item = [f64; 9]> + '_ {
        self.rotations.iter().map(|g| homography(&self.intrinsics, g))
    }
}

/// `K G K⁻¹` divided by its `[2][2]` element (kept as is when that is 0), row-major.
pub fn homography(intrinsics: &Intrinsics, g: &Rotation) -> [f64; 9] {
    let m = homography_matrix(intrinsics, g);
    let d = m.m33;
    let d = if d != 0.0 && d.is_finite() { d } else { 1.0 };
    let m = m / d;
    [m.m11, m.m12, m.m13, m.m21, m.m22, m.m23, m.m31, m.m32, m.m33]
}

/// `K G K⁻¹` (not normalised).
pub(crate) fn homography_matrix(k: &Intrinsics, g: &Rotation) -> Matrix3<f64> {
    let km = k.matrix();
    km * crate::rotation::to_matrix(g) * inverse_intrinsics(k)
}

/// `K⁻¹` in closed form (K is upper triangular with positive focal lengths).
pub(crate) fn inverse_intrinsics(k: &Intrinsics) -> Matrix3<f64> {
    let (ifx, ify) = (1.0 / k.fx, 1.0 / k.fy);
    let s = -k.skew * ifx * ify;
    Matrix3::new(ifx, s, -k.cx * ifx - k.cy * s, 0.0, ify, -k.cy * ify, 0.0, 0.0, 1.0)
}
