//! Unit-quaternion helpers that never produce NaN from finite input: the exponential of a
//! rotation vector (exact at θ = 0), its logarithm, and SLERP/extrapolation along the shortest
//! arc. nalgebra supplies the types and products; these functions replace the few nalgebra
//! calls that can panic (`slerp` on antipodal inputs) or lose precision near θ = 0.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::math;

/// A rotation as a unit quaternion, f64.
pub type Rotation = UnitQuaternion<f64>;

/// Below this angle (rad) the logarithm uses its Taylor series; the first omitted term is below
/// 1e-28 there.
const SMALL_ANGLE: f64 = 1e-4;

/// Unit quaternion of the rotation vector `v` (axis × angle, rad): `exp(v/2)`.
///
/// Exact for θ → 0 (identity at `v = 0`, never NaN for finite `v`). Below θ = 0.1 rad, which
/// holds for nearly every gyro interval, the series avoids `sqrt`, `sin` and `cos`.
#[inline]
pub fn from_rotation_vector(v: Vector3<f64>) -> Rotation {
    let theta2 = v.norm_squared();
    let (w, k) = if theta2 < 0.01 {
        // cos(θ/2) and sin(θ/2)/θ by their Taylor series to θ⁸ (first omitted term < 3e-20).
        let x = theta2 * 0.25;
        // Horner form with constant coefficients: multiplications only (a division by a
        // constant is not turned into a multiplication without fast-math, and eight of them
        // in a chain dominated the cost of an integration step).
        let c =
            1.0 + x * (-1.0 / 2.0 + x * (1.0 / 24.0 + x * (-1.0 / 720.0 + x * (1.0 / 40320.0))));
        let sk = 0.5
            * (1.0
                + x * (-1.0 / 6.0
                    + x * (1.0 / 120.0 + x * (-1.0 / 5040.0 + x * (1.0 / 362880.0)))));
        (c, sk)
    } else {
        let theta = math::sqrt(theta2);
        let half = 0.5 * theta;
        (math::cos(half), math::sin(half) / theta)
    };
    UnitQuaternion::new_unchecked(Quaternion::new(w, k * v.x, k * v.y, k * v.z))
}

/// Rotation vector (axis × angle, rad, angle in [0, π]) of `q`, along the shortest arc.
#[inline]
pub fn to_rotation_vector(q: &Rotation) -> Vector3<f64> {
    let q = q.quaternion();
    // q and -q are the same rotation; take the one with w >= 0 so the angle is <= π.
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
    let (w, v) = (sign * q.w, q.imag() * sign);
    let s2 = v.norm_squared();
    let k = if s2 < SMALL_ANGLE * SMALL_ANGLE {
        // θ = 2 atan2(s, w) ≈ 2 s / w (1 - s²/(3 w²)) for small s.
        let w = if w > 0.0 { w } else { 1.0 };
        2.0 / w * (1.0 - s2 / (3.0 * w * w))
    } else {
        let s = math::sqrt(s2);
        2.0 * math::atan2(s, w) / s
    };
    v * k
}

/// Rotation angle of `q` in rad, in [0, π].
#[inline]
pub fn angle(q: &Rotation) -> f64 {
    to_rotation_vector(q).norm()
}

/// Spherical linear interpolation from `a` (s = 0) to `b` (s = 1) along the shortest arc;
/// `s` outside [0, 1] extrapolates along the same geodesic. Never panics, also for antipodal
/// inputs (then one of the two shortest arcs is taken).
#[inline]
pub fn slerp(a: &Rotation, b: &Rotation, s: f64) -> Rotation {
    let delta = a.inverse() * b;
    a * from_rotation_vector(to_rotation_vector(&delta) * s)
}

/// The 3×3 rotation matrix of `q`.
#[inline]
pub fn to_matrix(q: &Rotation) -> Matrix3<f64> {
    q.to_rotation_matrix().into_inner()
}

/// Multiplies and renormalises, so that long products stay unit length. The product of two
/// unit quaternions is off unit length by rounding only (|q|² = 1 + δ, δ ~ 1e-16), so the
/// first-order step `q · (3 − |q|²)/2` restores it to O(δ²) without a square root.
#[inline]
pub(crate) fn compose(a: &Rotation, b: &Rotation) -> Rotation {
    let q = (a * b).into_inner();
    UnitQuaternion::new_unchecked(q * (1.5 - 0.5 * q.norm_squared()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Rotation, b: &Rotation, tol: f64) -> bool {
        angle(&(a.inverse() * b)) <= tol
    }

    #[test]
    fn exp_of_zero_is_identity() {
        let q = from_rotation_vector(Vector3::zeros());
        assert_eq!(*q.quaternion(), Quaternion::identity());
    }

    #[test]
    fn exp_matches_nalgebra_for_large_and_small_angles() {
        for v in [
            Vector3::new(0.3, -1.2, 2.0),
            Vector3::new(1e-5, 2e-5, -3e-5),
            Vector3::new(1e-12, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 3.1),
        ] {
            let ours = from_rotation_vector(v);
            let theirs = UnitQuaternion::from_scaled_axis(v);
            assert!(close(&ours, &theirs, 1e-15), "{v:?}");
            assert!((ours.norm() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn log_inverts_exp() {
        for v in [
            Vector3::new(0.3, -1.2, 0.5),
            Vector3::new(1e-7, -2e-7, 5e-8),
            Vector3::new(0.0, 3.0, 0.0),
        ] {
            let back = to_rotation_vector(&from_rotation_vector(v));
            assert!((back - v).norm() < 1e-14 * (1.0 + v.norm()), "{v:?} -> {back:?}");
        }
    }

    #[test]
    fn long_products_stay_unit_length() {
        let step = from_rotation_vector(Vector3::new(1e-3, -2e-3, 7e-4));
        let mut q = Rotation::identity();
        for _ in 0..1_000_000 {
            q = compose(&q, &step);
        }
        assert!((q.norm() - 1.0).abs() < 1e-14, "{}", q.norm() - 1.0);
    }

    #[test]
    fn slerp_of_antipodal_rotations_does_not_panic() {
        let a = Rotation::identity();
        let b = from_rotation_vector(Vector3::new(core::f64::consts::PI, 0.0, 0.0));
        let m = slerp(&a, &b, 0.5);
        assert!((angle(&m) - core::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
