//! Image motion between two frames as the estimator takes it: points seen in both, with the
//! rows they were read out on.

/// One scene point seen in frame a at `a` and in frame b at `b`: pixel coordinates at the
/// camera's stream size (x right, y down, the centre of pixel `(i, j)` at `(i, j)`, as the gyro
/// field's), so that `y` also says which row, hence which instant of the rolling-shutter
/// readout, saw it: row `y` is read at stream fraction `y / height`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PointMatch {
    /// Position in frame a, px.
    pub a: [f32; 2],
    /// Position in frame b, px.
    pub b: [f32; 2],
}

impl PointMatch {
    /// Matches found on a plane `1/scale` the stream's size brought to the stream's pixels
    /// (`scale = 2` for a half-size luma plane): `(v + 0.5) · scale − 0.5`, so that pixel
    /// centres stay centres.
    pub fn scaled(self, scale: f32) -> Self {
        let up = |v: f32| (v + 0.5) * scale - 0.5;
        Self { a: self.a.map(up), b: self.b.map(up) }
    }

    /// Whether every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.a.iter().chain(&self.b).all(|v| v.is_finite())
    }
}
