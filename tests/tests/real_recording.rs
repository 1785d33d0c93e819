//! The core against the real Mi CC9 Pro recording: parity with the authors' published
//! homographies, the physical integrator beside it, gap refusal, and the real frames aligned.

use gyrofuse_core::{
    Border, CoverageError, FieldMode, FieldSettings, HistoryConfig, Integrator, PairError,
    PatchAnchor, PatchLayout, Plane, PlaneMut, RateModel,
};
use gyrofuse_eval::photometric::psnr_rgb8;
use gyrofuse_io::replay::{Replay, ReplayError};
use gyrofuse_tests::{authors_homographies, cc9_profile, field_distance, frame_rgb, hal_dump};

fn settings(integrator: Integrator, patches: usize) -> FieldSettings {
    FieldSettings {
        integrator,
        layout: PatchLayout::new(patches, PatchAnchor::BandStart).unwrap(),
        mode: FieldMode::Banded,
        ..FieldSettings::default()
    }
}

/// Homographies of pairs `first..=last` for one integrator.
fn homographies(
    integrator: Integrator,
    patches: usize,
    first: u64,
    last: u64,
) -> Vec<Vec<[f64; 9]>> {
    let dump = hal_dump();
    let mut replay =
        Replay::new(&dump.gyro, &dump.frames, cc9_profile(), HistoryConfig::default()).unwrap();
    (first..=last)
        .map(|a| {
            replay.homographies(a, &settings(integrator, patches)).unwrap().homographies().collect()
        })
        .collect()
}

#[test]
fn official_integrator_reproduces_the_authors_homographies() {
    // Outside reference: gyro_homo_h33_source.npy, written by the authors' gyro_readings_to_H.py
    // from gyro.txt/framestamp.txt in float64 seconds. Our times are exact integer ns, which
    // moves the translation terms by about 3e-7; the tolerance is 1e-6 per element.
    let reference = authors_homographies();
    assert_eq!(reference.shape, [101, 10, 9]);
    let ours = homographies(Integrator::Official, 10, 100, 200);
    let mut worst = 0.0f64;
    for (pair, patches) in ours.iter().enumerate() {
        for (n, h) in patches.iter().enumerate() {
            for (i, v) in h.iter().enumerate() {
                let r = reference.data[(pair * 10 + n) * 9 + i];
                worst = worst.max((v - r).abs());
            }
        }
    }
    assert!(worst <= 1e-6, "max element difference {worst:e}");
}

#[test]
fn physical_order_with_zero_order_hold_stays_near_the_authors_field() {
    // REFERENCE §2: the authors' product differs from the physical one only in the order of the
    // small factors, about 0.012 px on this recording. Bound: 0.02 px over pairs 100..=200.
    let official = homographies(Integrator::Official, 10, 100, 200);
    let zoh = homographies(Integrator::Exact(RateModel::ZeroOrderHold), 10, 100, 200);
    let worst = official
        .iter()
        .flatten()
        .zip(zoh.iter().flatten())
        .map(|(a, b)| field_distance(a, b, 800, 600, 40))
        .fold(0.0, f64::max);
    assert!(worst < 0.02, "physical ZOH vs authors: {worst} px");
    assert!(worst > 0.0, "the two orders must not coincide exactly");
}

#[test]
fn linear_rate_model_is_the_zero_order_hold_without_its_half_sample_lag() {
    // Zero-order hold forward holds each rate over the interval after its sample, which delays
    // the motion by half a sample spacing (2.43 ms here / 2). Shifting the ZOH frame times by
    // that much must bring it much closer to the linear model than the unshifted ZOH.
    let dump = hal_dump();
    let profile = cc9_profile();
    let half_step_ns = 1_213_000;
    let run = |integrator, offset_ns| {
        let mut p = profile.clone();
        p.camera = p.camera.with_gyro_time_offset(offset_ns);
        let mut replay =
            Replay::new(&dump.gyro, &dump.frames, p, HistoryConfig::default()).unwrap();
        (100..=140u64)
            .map(|a| {
                replay
                    .homographies(a, &settings(integrator, 14))
                    .unwrap()
                    .homographies()
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    let linear = run(Integrator::Exact(RateModel::Linear), 0);
    let zoh = run(Integrator::Exact(RateModel::ZeroOrderHold), 0);
    let zoh_shifted = run(Integrator::Exact(RateModel::ZeroOrderHold), half_step_ns);
    let dist = |x: &Vec<Vec<[f64; 9]>>| {
        linear
            .iter()
            .flatten()
            .zip(x.iter().flatten())
            .map(|(a, b)| field_distance(a, b, 800, 600, 40))
            .fold(0.0, f64::max)
    };
    let (plain, shifted) = (dist(&zoh), dist(&zoh_shifted));
    assert!(plain > 0.05, "linear and ZOH should differ visibly on real shake: {plain} px");
    assert!(shifted < plain / 3.0, "half-sample shift: {shifted} px vs unshifted {plain} px");
}

#[test]
fn a_pair_spanning_the_real_gyro_gap_is_refused() {
    let dump = hal_dump();
    let profile = cc9_profile();
    let mut replay =
        Replay::new(&dump.gyro, &dump.frames, profile.clone(), HistoryConfig::default()).unwrap();
    // Find the gap the README describes (235 ms near t = 70.6 s after the first sample).
    let mut sorted: Vec<i64> = dump.gyro.iter().map(|s| s.t_ns).collect();
    sorted.dedup();
    let (gap_start, gap_end) =
        sorted.windows(2).map(|w| (w[0], w[1])).max_by_key(|(a, b)| b - a).unwrap();
    let gap_ms = (gap_end - gap_start) as f64 / 1e6;
    assert!((230.0..240.0).contains(&gap_ms), "gap {gap_ms} ms");
    let since_start_s = (gap_start - sorted[0]) as f64 / 1e9;
    assert!((70.0..71.5).contains(&since_start_s), "gap at {since_start_s} s");
    // The frame interval that holds the gap's start: the recording dropped frames there too
    // (frame 2119 → 2120 is 266.5 ms).
    let a = dump
        .frames
        .windows(2)
        .find(|w| w[0].timestamp_ns <= gap_start && gap_start < w[1].timestamp_ns)
        .and_then(|w| w[0].number)
        .unwrap();
    assert_eq!(a, 2119);
    match replay.homographies(a, &settings(Integrator::default(), 14)) {
        Err(ReplayError::Pair {
            error: PairError::Coverage(CoverageError::Gap { from_ns, to_ns }),
            ..
        }) => {
            assert_eq!((from_ns, to_ns), (gap_start, gap_end));
        }
        other => panic!("pair {a} spans the gap but gave {other:?}"),
    }
    assert!(replay.stats().gaps >= 1);
    // The pairs well before it still work.
    let mut fresh =
        Replay::new(&dump.gyro, &dump.frames, profile, HistoryConfig::default()).unwrap();
    assert!(fresh.homographies(a - 5, &settings(Integrator::default(), 14)).is_ok());
}

#[test]
fn the_gyro_field_aligns_the_real_frames() {
    // The sign conventions (device→camera map, transpose, direction) checked against the
    // pictures themselves: warping frame N onto N+1 with the gyro must beat not warping, on
    // every pair of a stretch of the recording with visible shake, and warping with the
    // inverted motion must be worse than not warping.
    let dump = hal_dump();
    let mut replay =
        Replay::new(&dump.gyro, &dump.frames, cc9_profile(), HistoryConfig::default()).unwrap();
    let camera = replay.profile().camera;
    let settings = FieldSettings::default();
    let mut improved = 0;
    let pairs = 100..=112u64;
    for a in pairs.clone() {
        let (fa, fb) = replay.prepare_pair(a).unwrap();
        let ((w, h, img_a), (_, _, img_b)) = (frame_rgb(a), frame_rgb(a + 1));
        let mut aligned = vec![0u8; img_a.len()];
        let src = Plane { data: &img_a, width: w, height: h, stride: 3 * w, channels: 3 };
        let mut dst =
            PlaneMut { data: &mut aligned, width: w, height: h, stride: 3 * w, channels: 3 };
        gyrofuse_core::warp_plane(
            replay.history(),
            &camera,
            &settings,
            &fa,
            &fb,
            0,
            &src,
            &mut dst,
            Border::Replicate,
        )
        .unwrap();
        // Backwards in time: aligning with the motion of b → a applied to frame a.
        let mut wrong = vec![0u8; img_a.len()];
        let mut dst =
            PlaneMut { data: &mut wrong, width: w, height: h, stride: 3 * w, channels: 3 };
        gyrofuse_core::warp_plane(
            replay.history(),
            &camera,
            &settings,
            &fb,
            &fa,
            0,
            &src,
            &mut dst,
            Border::Replicate,
        )
        .unwrap();
        let (before, after, inverted) = (
            psnr_rgb8(&img_a, &img_b, w, h, 40),
            psnr_rgb8(&aligned, &img_b, w, h, 40),
            psnr_rgb8(&wrong, &img_b, w, h, 40),
        );
        eprintln!(
            "pair {a}: unaligned {before:.2} dB, gyro {after:.2} dB, inverted {inverted:.2} dB"
        );
        if after > before && inverted < before {
            improved += 1;
        }
    }
    let total = pairs.count();
    assert!(improved == total, "gyro alignment helped on {improved} of {total} pairs");
}
