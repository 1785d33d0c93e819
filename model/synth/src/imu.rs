//! The phone's gyroscope, sampled from the same continuous trajectory as the frames: the body
//! rate in device axes at each sample's true instant, plus white noise, a constant bias, a
//! random-walk bias drift and timestamp jitter; timestamps are written on the gyro clock
//! (`camera time + gyro_time_offset`). Times are integer ns, so that nothing is rounded between
//! the truth and the recording.

use nalgebra::{Matrix3, Vector3};

use crate::motion::CameraMotion;
use crate::rng::Rng;

/// How the gyroscope errs (ranges documented in `docs/synth.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GyroModel {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// White noise, rad/s RMS per sample.
    pub noise: f64,
    /// Constant bias per axis, rad/s.
    pub bias: [f64; 3],
    /// Bias random walk, rad/s per √s.
    pub bias_walk: f64,
    /// Timestamp jitter, ns RMS (each sample's true instant moves; its timestamp does not).
    pub jitter_ns: f64,
    /// Gyro clock minus camera clock, ns: the true offset of the sampled timestamps.
    pub offset_ns: i64,
}

impl GyroModel {
    /// A perfect gyroscope at `rate_hz`: no noise, bias, jitter or offset.
    pub fn ideal(rate_hz: f64) -> Self {
        Self { rate_hz, noise: 0.0, bias: [0.0; 3], bias_walk: 0.0, jitter_ns: 0.0, offset_ns: 0 }
    }

    /// A phone-grade gyroscope at `rate_hz` with errors drawn from documented ranges:
    /// noise 0.002–0.01 rad/s, bias up to ±0.01 rad/s, drift 1e-4–1e-3 rad/s/√s, jitter
    /// 0–50 µs, a clock offset of ±1 ms that the recording does not declare (see `sample.rs`).
    pub fn draw(rate_hz: f64, rng: &mut Rng) -> Self {
        Self {
            rate_hz,
            noise: rng.range(0.002, 0.01),
            bias: [0; 3].map(|_| rng.range(-0.01, 0.01)),
            bias_walk: rng.log_range(1e-4, 1e-3),
            jitter_ns: rng.range(0.0, 50_000.0),
            offset_ns: rng.range(-1e6, 1e6).round() as i64,
        }
    }
}

/// `M` with `ω_cam = M ω_device` for `android.sensor.orientation` `degrees` (0/90/180/270),
/// restated from `docs/conventions.md`.
pub fn device_to_camera(degrees: u32, back: bool) -> Matrix3<f64> {
    let th = f64::from(degrees).to_radians();
    let (s, c) = (th.sin().round(), th.cos().round());
    if back {
        Matrix3::new(c, -s, 0.0, -s, -c, 0.0, 0.0, 0.0, -1.0)
    } else {
        Matrix3::new(-c, -s, 0.0, s, -c, 0.0, 0.0, 0.0, 1.0)
    }
}

/// Gyro samples `(timestamp_ns on the gyro clock, device rates)` whose true instants cover
/// `[from_ns, to_ns]` on the camera clock; `origin_ns` is the trajectory's `t = 0`.
pub fn sample(
    motion: &CameraMotion,
    device_to_camera: &Matrix3<f64>,
    model: &GyroModel,
    origin_ns: i64,
    (from_ns, to_ns): (i64, i64),
    rng: &mut Rng,
) -> Vec<(i64, [f64; 3])> {
    let period_ns = (1e9 / model.rate_hz).round().max(1.0) as i64;
    let mut bias = Vector3::from(model.bias);
    let step_walk = model.bias_walk * (period_ns as f64 * 1e-9).sqrt();
    let mut out = Vec::new();
    let mut k = 0i64;
    loop {
        let nominal = from_ns + k * period_ns;
        if nominal > to_ns + period_ns {
            break;
        }
        // Jitter within a third of a period keeps the samples in order.
        let jitter = (model.jitter_ns * rng.normal())
            .clamp(-(period_ns as f64) / 3.0, period_ns as f64 / 3.0);
        let true_ns = nominal + jitter.round() as i64;
        let t = (true_ns - origin_ns) as f64 * 1e-9;
        let rate = device_to_camera.transpose() * motion.body_rate(t);
        let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * model.noise;
        let measured = rate + bias + noise;
        out.push((nominal + model.offset_ns, [measured.x, measured.y, measured.z]));
        bias += Vector3::new(rng.normal(), rng.normal(), rng.normal()) * step_walk;
        k += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::ShakeRanges;

    #[test]
    fn the_mi_cc9_axis_map_is_the_documented_one() {
        let m = device_to_camera(90, true);
        assert_eq!(m, Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0));
        for deg in [0, 90, 180, 270] {
            for back in [true, false] {
                let m = device_to_camera(deg, back);
                assert!((m * m.transpose() - Matrix3::identity()).norm() < 1e-15);
                assert!((m.determinant() - 1.0).abs() < 1e-15, "{deg} {back}");
            }
        }
    }

    #[test]
    fn an_ideal_gyro_reads_the_body_rate_on_time() {
        let motion = CameraMotion::shake(&mut Rng::new(2, 0), &ShakeRanges::HANDHELD, false);
        let m = device_to_camera(90, true);
        let s =
            sample(&motion, &m, &GyroModel::ideal(200.0), 0, (0, 100_000_000), &mut Rng::new(0, 0));
        assert_eq!(s.len(), 22, "0..=100 ms at 5 ms, one more past the end");
        for (t, r) in &s {
            let want = m.transpose() * motion.body_rate(*t as f64 * 1e-9);
            assert!((Vector3::from(*r) - want).norm() < 1e-15);
        }
        let noisy = GyroModel { offset_ns: 1234, ..GyroModel::draw(200.0, &mut Rng::new(1, 0)) };
        let n = sample(&motion, &m, &noisy, 0, (0, 100_000_000), &mut Rng::new(0, 0));
        assert_eq!(n[0].0, 1234, "the timestamp is on the gyro clock");
        assert!(n.windows(2).all(|w| w[0].0 < w[1].0));
    }
}
