//! Invariants of the core under arbitrary input (proptest), and one rejection test for every
//! kind of bad input the public API takes.

use gyrofuse_core::rotation::{self, Rotation};
use gyrofuse_core::{
    Border, CameraModel, CoverageError, DeviceToCamera, FieldDirection, FieldError, FieldMode,
    FieldSettings, Frame, FrameError, GyroHistory, GyroSample, HistoryConfig, Integrator,
    Intrinsics, LandingRow, LensFacing, PairError, PatchAnchor, PatchHomographies, PatchLayout,
    Plane, PlaneMut, RateModel, ReadoutDirection, RowInstant, write_field,
};
use nalgebra::Vector3;
use proptest::prelude::*;

const W: u32 = 64;
const H: u32 = 48;

fn camera(width: u32, height: u32, readout: ReadoutDirection) -> CameraModel {
    let s = f64::from(width) / 64.0;
    let k = Intrinsics {
        fx: 50.0 * s,
        fy: 51.0 * s,
        cx: 31.5 * s + 0.3,
        cy: 23.5 * s - 0.2,
        skew: 0.1 * s,
    };
    let facing = DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back };
    CameraModel::from_stream_intrinsics(
        width,
        height,
        k,
        facing,
        0,
        readout,
        RowInstant::ExposureStart,
    )
    .unwrap()
}

/// 1 kHz samples of a smooth rate for 200 ms.
fn history(amp: f64, freq: f64) -> GyroHistory<512> {
    let mut h = GyroHistory::new(HistoryConfig::default()).unwrap();
    for i in 0..=200i64 {
        let t = i as f64 * 1e-3;
        let w = [
            amp * (6.0 * freq * t).sin(),
            amp * (4.0 * freq * t).cos(),
            0.3 * amp * (9.0 * freq * t).sin(),
        ];
        h.push(GyroSample::new(10_000_000 + i * 1_000_000, w)).unwrap();
    }
    h
}

fn frame(number: u64, t: i64) -> Frame {
    Frame { number, timestamp_ns: t, exposure_ns: 4_000_000, rolling_shutter_skew_ns: 30_000_000 }
}

fn pair() -> (Frame, Frame) {
    (frame(1, 50_000_000), frame(2, 83_333_333))
}

fn field(
    hist: &GyroHistory<512>,
    cam: &CameraModel,
    settings: &FieldSettings,
    level: u32,
    dir: FieldDirection,
) -> (usize, usize, Vec<f32>) {
    let (w, h) = gyrofuse_core::level_size(cam, level).unwrap();
    let mut out = vec![f32::NAN; 2 * w * h];
    let (a, b) = pair();
    write_field(hist, cam, settings, &a, &b, level, dir, &mut out, w, h, 2 * w).unwrap();
    (w, h, out)
}

fn any_sample() -> impl Strategy<Value = GyroSample> {
    let t = prop_oneof![0i64..2_000, Just(i64::MAX), Just(i64::MIN), -5i64..0];
    let r = prop_oneof![-80.0f64..80.0, Just(f64::NAN), Just(f64::INFINITY), Just(0.0)];
    (t, r.clone(), r.clone(), r).prop_map(|(t, x, y, z)| GyroSample::new(t, [x, y, z]))
}

proptest! {
    #[test]
    fn history_stays_sorted_bounded_and_accounted(samples in proptest::collection::vec(any_sample(), 0..200)) {
        let mut h = GyroHistory::<16>::new(HistoryConfig { max_gap_ns: 50, max_abs_rate: 70.0 }).unwrap();
        for s in &samples {
            let _ = h.push(*s);
        }
        prop_assert!(h.len() <= 16);
        let times: Vec<i64> = h.iter().map(|s| s.t_ns).collect();
        prop_assert!(times.windows(2).all(|w| w[0] < w[1]));
        let st = h.stats();
        prop_assert_eq!(st.accepted + st.duplicates + st.rejected, samples.len() as u64);
        prop_assert_eq!(st.accepted - st.dropped_oldest, h.len() as u64);
        // Any window query answers without panicking.
        for s in samples.iter().take(10) {
            let _ = h.window(s.t_ns, s.t_ns.saturating_add(100));
        }
    }

    #[test]
    fn patch_rotations_are_unit_quaternions(amp in 0.0f64..8.0, freq in 0.5f64..20.0, patches in 1usize..=64) {
        let hist = history(amp, freq);
        let cam = camera(W, H, ReadoutDirection::TopToBottom);
        let (a, b) = pair();
        for integrator in [Integrator::Official, Integrator::Exact(RateModel::Linear), Integrator::Exact(RateModel::ZeroOrderHold)] {
            let layout = PatchLayout::new(patches, PatchAnchor::BandCenter).unwrap();
            let set = PatchHomographies::compute(&hist, &cam, integrator, layout, &a, &b).unwrap();
            prop_assert_eq!(set.len(), patches);
            for g in set.rotations() {
                prop_assert!((g.quaternion().norm() - 1.0).abs() < 1e-12);
            }
            for h in set.homographies() {
                prop_assert_eq!(h[8], 1.0);
            }
        }
    }

    #[test]
    fn slerp_hits_its_end_points_and_fixes_equal_rotations(
        v0 in prop::array::uniform3(-3.0f64..3.0), v1 in prop::array::uniform3(-3.0f64..3.0), t in -1.0f64..2.0,
    ) {
        let (a, b) = (rotation::from_rotation_vector(Vector3::from(v0)), rotation::from_rotation_vector(Vector3::from(v1)));
        let d = |x: &Rotation, y: &Rotation| rotation::angle(&(x.inverse() * y));
        prop_assert!(d(&rotation::slerp(&a, &b, 0.0), &a) < 1e-12);
        prop_assert!(d(&rotation::slerp(&a, &b, 1.0), &b) < 1e-9);
        prop_assert!(d(&rotation::slerp(&a, &a, t), &a) < 1e-12);
        prop_assert!((rotation::slerp(&a, &b, t).quaternion().norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn homography_times_its_inverse_is_identity(v in prop::array::uniform3(-0.5f64..0.5)) {
        let cam = camera(W, H, ReadoutDirection::TopToBottom);
        let g = rotation::from_rotation_vector(Vector3::from(v));
        let to_m = |h: [f64; 9]| nalgebra::Matrix3::from_row_slice(&h);
        let k = cam.intrinsics();
        let product = to_m(gyrofuse_core::patches::homography(k, &g)) * to_m(gyrofuse_core::patches::homography(k, &g.inverse()));
        let product = product / product[(2, 2)];
        prop_assert!((product - nalgebra::Matrix3::identity()).abs().max() < 1e-9);
    }

    #[test]
    fn a_pyramid_level_equals_the_field_of_the_smaller_camera(
        amp in 0.1f64..4.0, freq in 0.5f64..10.0, level in 1u32..=3, mode_i in 0usize..3, bottom_up in any::<bool>(),
        solved in any::<bool>(),
    ) {
        let mode = [FieldMode::Banded, FieldMode::Slerp, FieldMode::PerRow][mode_i];
        let readout = if bottom_up { ReadoutDirection::BottomToTop } else { ReadoutDirection::TopToBottom };
        let hist = history(amp, freq);
        let landing = if solved { LandingRow::Solved } else { LandingRow::SameRow };
        let settings = FieldSettings { mode, landing, layout: PatchLayout::new(6, PatchAnchor::BandStart).unwrap(), ..FieldSettings::default() };
        let big = camera(W, H, readout);
        let s = 1u32 << level;
        let k = big.intrinsics().at_level(level);
        let small = CameraModel::from_stream_intrinsics(
            W / s, H / s, k, DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back },
            0, readout, RowInstant::ExposureStart,
        ).unwrap();
        let (_, _, at_level) = field(&hist, &big, &settings, level, FieldDirection::Forward);
        let (_, _, direct) = field(&hist, &small, &settings, 0, FieldDirection::Forward);
        let worst = at_level.iter().zip(&direct).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        prop_assert!(worst < 1e-4, "level {} {:?} {:?}: {}", level, mode, landing, worst);
    }

    #[test]
    fn write_field_never_panics_and_writes_nothing_on_error(
        level in 0u32..16, w in 0usize..80, h in 0usize..60, stride in 0usize..200, len in 0usize..20_000,
        ta in prop_oneof![Just(50_000_000i64), any::<i64>()], skew in prop_oneof![Just(30_000_000i64), any::<i64>()],
        solved in any::<bool>(), backward in any::<bool>(),
    ) {
        let hist = history(1.0, 2.0);
        let cam = camera(W, H, ReadoutDirection::TopToBottom);
        let a = Frame { number: 1, timestamp_ns: ta, exposure_ns: 0, rolling_shutter_skew_ns: skew };
        let b = frame(2, 83_333_333);
        let mut out = vec![7.0f32; len];
        let landing = if solved { LandingRow::Solved } else { LandingRow::SameRow };
        let settings = FieldSettings { landing, ..FieldSettings::default() };
        let dir = if backward { FieldDirection::Backward } else { FieldDirection::Forward };
        let r = write_field(&hist, &cam, &settings, &a, &b, level, dir, &mut out, w, h, stride);
        if r.is_err() {
            prop_assert!(out.iter().all(|v| *v == 7.0));
        }
    }
}

proptest! {
    #[test]
    fn warp_never_panics_even_for_violent_motion(amp in 0.0f64..60.0, freq in 0.1f64..40.0, mode_i in 0usize..3, replicate in any::<bool>()) {
        let mode = [FieldMode::Banded, FieldMode::Slerp, FieldMode::PerRow][mode_i];
        let hist = history(amp, freq);
        let cam = camera(W, H, ReadoutDirection::TopToBottom);
        let (a, b) = pair();
        let src_data: Vec<u8> = (0..64 * 48).map(|i| (i % 251) as u8).collect();
        let mut dst_data = vec![0u8; 64 * 48];
        let src = Plane { data: &src_data, width: 64, height: 48, stride: 64, channels: 1 };
        let mut dst = PlaneMut { data: &mut dst_data, width: 64, height: 48, stride: 64, channels: 1 };
        let border = if replicate { Border::Replicate } else { Border::Constant(0) };
        let s = FieldSettings { mode, ..FieldSettings::default() };
        prop_assert!(gyrofuse_core::warp_plane(&hist, &cam, &s, &a, &b, 0, &src, &mut dst, border).is_ok());
    }
}

#[test]
fn zero_rates_give_a_zero_field_in_every_mode_and_direction() {
    let mut hist = GyroHistory::<512>::new(HistoryConfig::default()).unwrap();
    for i in 0..=200i64 {
        hist.push(GyroSample::new(10_000_000 + i * 1_000_000, [0.0; 3])).unwrap();
    }
    let cam = camera(W, H, ReadoutDirection::TopToBottom);
    for mode in [FieldMode::Banded, FieldMode::Slerp, FieldMode::PerRow] {
        for dir in
            [FieldDirection::Forward, FieldDirection::Backward, FieldDirection::NegatedForward]
        {
            for landing in [LandingRow::SameRow, LandingRow::Solved] {
                let settings = FieldSettings { mode, landing, ..FieldSettings::default() };
                let (_, _, f) = field(&hist, &cam, &settings, 0, dir);
                assert!(f.iter().all(|v| v.abs() < 1e-4), "{mode:?} {dir:?} {landing:?}");
            }
        }
    }
}

#[test]
fn forward_then_backward_returns_to_the_start() {
    // Backward field of b → a at the point a pixel lands on brings it back, up to the change of
    // row (the landing row's own rotation): small for this motion, bounded here by 0.05 px.
    let hist = history(1.0, 2.0);
    let cam = camera(W, H, ReadoutDirection::TopToBottom);
    let settings = FieldSettings {
        mode: FieldMode::Banded,
        layout: PatchLayout::new(1, PatchAnchor::BandStart).unwrap(),
        ..FieldSettings::default()
    };
    let (w, _, fwd) = field(&hist, &cam, &settings, 0, FieldDirection::Forward);
    let (_, _, bwd) = field(&hist, &cam, &settings, 0, FieldDirection::Backward);
    // One patch: one homography, so H⁻¹(H p) = p exactly; the backward field is sampled
    // bilinearly.
    let worst = round_trip_error(&fwd, &bwd, w, H as usize);
    assert!(worst < 0.05, "round trip error {worst} px");
}

/// Largest distance, over the inner pixels, between a pixel and where the backward field
/// (sampled bilinearly) brings back the point the forward field sends it to.
fn round_trip_error(fwd: &[f32], bwd: &[f32], w: usize, h: usize) -> f32 {
    let mut worst = 0.0f32;
    for y in 6..h - 6 {
        for x in 6..w - 6 {
            let i = 2 * (y * w + x);
            let (px, py) = (x as f32 + fwd[i], y as f32 + fwd[i + 1]);
            if !(px >= 0.0 && py >= 0.0 && px < (w - 1) as f32 && py < (h - 1) as f32) {
                continue; // lands outside frame b
            }
            let (x0, y0) = (px.floor() as usize, py.floor() as usize);
            let (fx, fy) = (px - x0 as f32, py - y0 as f32);
            let at = |xx: usize, yy: usize, c: usize| bwd[2 * (yy * w + xx) + c];
            let lerp = |c| {
                (1.0 - fy) * ((1.0 - fx) * at(x0, y0, c) + fx * at(x0 + 1, y0, c))
                    + fy * ((1.0 - fx) * at(x0, y0 + 1, c) + fx * at(x0 + 1, y0 + 1, c))
            };
            worst = worst.max((px + lerp(0) - x as f32).hypot(py + lerp(1) - y as f32));
        }
    }
    worst
}

#[test]
fn solving_the_landing_row_makes_forward_and_backward_inverse() {
    // With the landing row solved in both directions, the forward and backward per-row fields
    // describe the same correspondence (a's row y_a at t_a(y_a) with b's row y_b at t_b(y_b)),
    // so a round trip returns to the start up to the bilinear sampling of the backward field;
    // pairing equal rows does not, by the rotation during the landing row's offset. A fast
    // shake (up to 1.5 rad/s), a 640 × 480 camera; both readout directions.
    let hist = history(1.5, 2.0);
    for readout in [ReadoutDirection::TopToBottom, ReadoutDirection::BottomToTop] {
        let cam = camera(640, 480, readout);
        let err = |landing| {
            let settings =
                FieldSettings { mode: FieldMode::PerRow, landing, ..FieldSettings::default() };
            let (w, h, fwd) = field(&hist, &cam, &settings, 0, FieldDirection::Forward);
            let (_, _, bwd) = field(&hist, &cam, &settings, 0, FieldDirection::Backward);
            round_trip_error(&fwd, &bwd, w, h)
        };
        let (same, solved) = (err(LandingRow::SameRow), err(LandingRow::Solved));
        eprintln!("{readout:?}: round trip, same row {same} px, solved {solved} px");
        assert!(
            solved < 0.01 && solved < same / 20.0,
            "{readout:?}: same row {same} px, solved {solved} px"
        );
    }
}

#[test]
fn every_bad_request_gets_its_own_error() {
    let hist = history(1.0, 2.0);
    let cam = camera(W, H, ReadoutDirection::TopToBottom);
    let s = FieldSettings::default();
    let (a, b) = pair();
    let mut out = vec![0.0f32; 2 * 64 * 48];
    let mut call = |a: &Frame, b: &Frame, level, w, h, stride, len: usize| {
        write_field(
            &hist,
            &cam,
            &s,
            a,
            b,
            level,
            FieldDirection::Forward,
            &mut out[..len],
            w,
            h,
            stride,
        )
    };
    let full = 2 * 64 * 48;
    assert_eq!(call(&a, &b, 13, 0, 0, 0, full), Err(FieldError::BadLevel));
    assert_eq!(
        call(&a, &b, 7, 0, 0, 0, full),
        Err(FieldError::BadLevel),
        "64 >> 7 leaves no pixel"
    );
    assert_eq!(
        call(&a, &b, 0, 32, 48, 128, full),
        Err(FieldError::SizeMismatch { expected: (64, 48), given: (32, 48) })
    );
    assert_eq!(call(&a, &b, 0, 64, 48, 100, full), Err(FieldError::StrideTooSmall));
    assert_eq!(
        call(&a, &b, 0, 64, 48, 128, full - 1),
        Err(FieldError::BufferTooSmall { needed: full, given: full - 1 })
    );
    let mut bad = |f: Frame| call(&f, &b, 0, 64, 48, 128, full);
    assert_eq!(
        bad(Frame { timestamp_ns: -1, ..a }),
        Err(FieldError::Pair(PairError::FrameA(FrameError::NegativeTimestamp)))
    );
    assert_eq!(
        bad(Frame { exposure_ns: -1, ..a }),
        Err(FieldError::Pair(PairError::FrameA(FrameError::BadExposure)))
    );
    assert_eq!(
        bad(Frame { rolling_shutter_skew_ns: 2_000_000_000, ..a }),
        Err(FieldError::Pair(PairError::FrameA(FrameError::BadSkew)))
    );
    assert!(matches!(
        bad(frame(1, 1_000_000)),
        Err(FieldError::Pair(PairError::Coverage(CoverageError::NotCovered { .. })))
    ));
    let empty = GyroHistory::<8>::new(HistoryConfig::default()).unwrap();
    let mut out2 = vec![0.0f32; full];
    assert_eq!(
        write_field(&empty, &cam, &s, &a, &b, 0, FieldDirection::Forward, &mut out2, 64, 48, 128),
        Err(FieldError::Pair(PairError::Coverage(CoverageError::Empty)))
    );
    // A frame at the end of time is refused, not wrapped around.
    let mid = cam.with_row_instant(RowInstant::MidExposure);
    let late = Frame { timestamp_ns: i64::MAX, ..b };
    assert_eq!(
        write_field(&hist, &mid, &s, &a, &late, 0, FieldDirection::Forward, &mut out2, 64, 48, 128),
        Err(FieldError::Pair(PairError::FrameB(FrameError::TimeOverflow)))
    );
    // Its exposure window ends beyond i64 even at exposure start.
    assert_eq!(
        write_field(&hist, &cam, &s, &a, &late, 0, FieldDirection::Forward, &mut out2, 64, 48, 128),
        Err(FieldError::Pair(PairError::FrameB(FrameError::TimeOverflow)))
    );
    // A late frame whose window is representable is simply not covered.
    let later = Frame { timestamp_ns: i64::MAX - 2_000_000_000, ..b };
    assert!(matches!(
        write_field(
            &hist,
            &cam,
            &s,
            &a,
            &later,
            0,
            FieldDirection::Forward,
            &mut out2,
            64,
            48,
            128
        ),
        Err(FieldError::Pair(PairError::Coverage(CoverageError::NotCovered { .. })))
    ));
    assert!(PatchLayout::new(0, PatchAnchor::BandStart).is_err());
    assert!(PatchLayout::new(65, PatchAnchor::BandStart).is_err());
}

#[test]
fn warp_rejects_mismatched_planes() {
    let hist = history(1.0, 2.0);
    let cam = camera(W, H, ReadoutDirection::TopToBottom);
    let (a, b) = pair();
    let src_data = vec![0u8; 64 * 48 * 3];
    let mut dst_data = vec![9u8; 64 * 48 * 3];
    let src = Plane { data: &src_data, width: 64, height: 48, stride: 192, channels: 3 };
    let s = FieldSettings::default();
    let mut dst = PlaneMut { data: &mut dst_data, width: 64, height: 48, stride: 192, channels: 1 };
    let r =
        gyrofuse_core::warp_plane(&hist, &cam, &s, &a, &b, 0, &src, &mut dst, Border::Replicate);
    assert_eq!(r, Err(FieldError::BadChannels));
    let mut dst = PlaneMut { data: &mut dst_data, width: 32, height: 48, stride: 192, channels: 3 };
    let r =
        gyrofuse_core::warp_plane(&hist, &cam, &s, &a, &b, 0, &src, &mut dst, Border::Replicate);
    assert!(matches!(r, Err(FieldError::SizeMismatch { .. })));
    let short = Plane { data: &src_data[..100], ..src };
    let mut dst = PlaneMut { data: &mut dst_data, width: 64, height: 48, stride: 192, channels: 3 };
    let r =
        gyrofuse_core::warp_plane(&hist, &cam, &s, &a, &b, 0, &short, &mut dst, Border::Replicate);
    assert!(matches!(r, Err(FieldError::BufferTooSmall { .. })));
    assert!(dst_data.iter().all(|v| *v == 9), "nothing written on error");
}

#[test]
fn warping_by_zero_motion_copies_the_plane() {
    let mut hist = GyroHistory::<512>::new(HistoryConfig::default()).unwrap();
    for i in 0..=200i64 {
        hist.push(GyroSample::new(10_000_000 + i * 1_000_000, [0.0; 3])).unwrap();
    }
    let cam = camera(W, H, ReadoutDirection::TopToBottom);
    let (a, b) = pair();
    let src_data: Vec<f32> = (0..64 * 48).map(|i| (i % 97) as f32).collect();
    let mut dst_data = vec![0.0f32; 64 * 48];
    let src = Plane { data: &src_data, width: 64, height: 48, stride: 64, channels: 1 };
    let mut dst = PlaneMut { data: &mut dst_data, width: 64, height: 48, stride: 64, channels: 1 };
    gyrofuse_core::warp_plane(
        &hist,
        &cam,
        &FieldSettings::default(),
        &a,
        &b,
        0,
        &src,
        &mut dst,
        Border::Constant(0.0),
    )
    .unwrap();
    let worst = src_data.iter().zip(&dst_data).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    assert!(worst < 1e-3, "{worst}");
}
