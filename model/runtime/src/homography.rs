//! One 3×3 homography fitted to a dense homography field, as
//! `gyrofuse_py.net.homography.fit_homography` does it: the grid of every `step`-th pixel
//! (`x, y = 0, step, 2·step, …`), `p ↦ p + field(p)`, both point sets normalised (centroid to
//! the origin, mean distance √2), the direct linear transform `A h = 0` in least squares, then
//! denormalised and scaled to `h33 = 1`.
//!
//! The null vector of `A` is taken as the eigenvector of the smallest eigenvalue of the 9×9
//! `AᵀA` (nalgebra's symmetric eigen-decomposition, f64): the same vector as the SVD's last right
//! singular vector, at a 9×9 cost however many points there are. Normalisation keeps `AᵀA` well
//! conditioned (its entries are O(1) per point).

use nalgebra::{Matrix3, SMatrix, SymmetricEigen, Vector3};

/// The homography (row-major, `h33 = 1`) mapping `p` to `p + field(p)` for an interleaved
/// `height × width × 2` field, fitted on every `step`-th pixel (module doc). `None` when fewer
/// than 4 grid points exist, a value is not finite or the fit is degenerate.
pub fn fit_homography(field: &[f32], width: usize, height: usize, step: usize) -> Option<[f64; 9]> {
    let step = step.max(1);
    let mut pairs = Vec::with_capacity(width.div_ceil(step) * height.div_ceil(step));
    for y in (0..height).step_by(step) {
        for x in (0..width).step_by(step) {
            let i = 2 * (y * width + x);
            let (u, v) = (f64::from(*field.get(i)?), f64::from(*field.get(i + 1)?));
            pairs.push([x as f64, y as f64, x as f64 + u, y as f64 + v]);
        }
    }
    fit_homography_to_points(&pairs)
}

/// The least-squares homography (normalised DLT, row-major, `h33 = 1`) mapping each
/// `[x, y, x', y']`'s `(x, y)` to `(x', y')`. `None` for fewer than 4 points, a non-finite
/// value or a degenerate configuration.
pub fn fit_homography_to_points(pairs: &[[f64; 4]]) -> Option<[f64; 9]> {
    if pairs.len() < 4 || pairs.iter().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    let ts = normaliser(pairs.iter().map(|p| (p[0], p[1])), pairs.len());
    let td = normaliser(pairs.iter().map(|p| (p[2], p[3])), pairs.len());
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for p in pairs {
        let s = ts * Vector3::new(p[0], p[1], 1.0);
        let d = td * Vector3::new(p[2], p[3], 1.0);
        let (sx, sy, dx, dy) = (s.x / s.z, s.y / s.z, d.x / d.z, d.y / d.z);
        let rows = [
            [sx, sy, 1.0, 0.0, 0.0, 0.0, -dx * sx, -dx * sy, -dx],
            [0.0, 0.0, 0.0, sx, sy, 1.0, -dy * sx, -dy * sy, -dy],
        ];
        for r in &rows {
            for i in 0..9 {
                for j in 0..9 {
                    ata[(i, j)] += r[i] * r[j];
                }
            }
        }
    }
    let eigen = SymmetricEigen::new(ata);
    let k = eigen.eigenvalues.imin();
    let v = eigen.eigenvectors.column(k);
    let hn = Matrix3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
    let h = td.try_inverse()? * hn * ts;
    let h33 = h[(2, 2)];
    if h33.abs() < 1e-300 || !h33.is_finite() {
        return None;
    }
    let out: [f64; 9] = std::array::from_fn(|i| h[(i / 3, i % 3)] / h33);
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// The similarity taking the points' centroid to 0 and their mean distance from it to √2.
fn normaliser(points: impl Iterator<Item = (f64, f64)> + Clone, n: usize) -> Matrix3<f64> {
    let (sx, sy) = points.clone().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (cx, cy) = (sx / n as f64, sy / n as f64);
    let spread = points.map(|(x, y)| (x - cx).hypot(y - cy)).sum::<f64>()
        / n as f64
        / std::f64::consts::SQRT_2;
    let k = 1.0 / spread.max(1e-12);
    Matrix3::new(k, 0.0, -k * cx, 0.0, k, -k * cy, 0.0, 0.0, 1.0)
}
