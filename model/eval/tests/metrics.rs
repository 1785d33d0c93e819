//! The paper's metrics on hand-made fields and points whose scores are worked out by hand
//! (`gyrofuse eval` end to end is tested in model/cli/tests/eval.rs).

use gyrofuse_eval::metrics::{
    MOVING_PX, apply_homography, banded_field, flow_scores, homography_field, point_scores,
    sample_flow, static_and_moving_aepe,
};

#[test]
fn flow_metrics_of_a_constant_error_field() {
    let (w, h) = (8usize, 6usize);
    // Ground truth: some field of exactly representable values.
    let gt: Vec<f32> =
        (0..w * h).flat_map(|i| [(i % w) as f32 * 0.25, -((i / w) as f32) * 0.5]).collect();
    // Every error is 1.5 px long, in directions whose components are exact in f32 (±1.5, 0)
    // and (0, ±1.5); the invalid pixels carry a 100 px error that must not count.
    let dirs = [(1.5f32, 0.0f32), (0.0, 1.5), (-1.5, 0.0), (0.0, -1.5)];
    let valid: Vec<bool> = (0..w * h).map(|i| i % 5 != 0).collect();
    let pred: Vec<f32> = (0..w * h)
        .flat_map(|i| {
            let (du, dv) = if valid[i] { dirs[i % 4] } else { (100.0, 0.0) };
            [gt[2 * i] + du, gt[2 * i + 1] + dv]
        })
        .collect();
    let scores = flow_scores(&pred, &gt, &valid).unwrap();
    assert_eq!((scores.aepe, scores.pck1, scores.pck5), (1.5, 0.0, 1.0));

    // Half the valid pixels off by 0.5 px, half by 3 px: AEPE 1.75, PCK-1 0.5, PCK-5 1; and a
    // pixel at exactly 5 px would not count under PCK-5 (strict).
    let valid = vec![true; 4];
    let gt = vec![0.0f32; 8];
    let pred = [0.5, 0.0, 0.0, 3.0, -0.5, 0.0, 0.0, -3.0];
    let s = flow_scores(&pred, &gt, &valid).unwrap();
    assert_eq!((s.aepe, s.pck1, s.pck5), (1.75, 0.5, 1.0));
    let s = flow_scores(&[5.0, 0.0], &[0.0, 0.0], &[true]).unwrap();
    assert_eq!((s.aepe, s.pck1, s.pck5), (5.0, 0.0, 0.0));
    // No valid pixel: absent, not 0.
    assert!(flow_scores(&[1.0, 1.0], &[0.0, 0.0], &[false]).is_none());
}

#[test]
fn the_aepe_splits_at_the_camera_motion_into_static_and_moving_pixels() {
    // Five pixels; the camera moves everything by (1, 0). Truth: pixels 0-1 move with the camera,
    // pixel 2 is a mover at (4, 0), pixel 3 is just within MOVING_PX of the camera motion (static),
    // pixel 4 is a mover the camera mask leaves out.
    let camera = [1.0f32, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0];
    let gt = [1.0f32, 0.0, 1.0, 0.0, 4.0, 0.0, 1.0, MOVING_PX as f32, 9.0, 0.0];
    let valid = [true; 5];
    let camera_valid = [true, true, true, true, false];
    // The camera-motion field itself as the prediction: exact on the static scene, off by the
    // movers' own motion on them.
    let (still, moving) = static_and_moving_aepe(&camera, &gt, &valid, &camera, &camera_valid);
    assert_eq!(still, Some(MOVING_PX / 3.0));
    assert_eq!(moving, Some(3.0));
    // The truth as the prediction: both parts 0.
    assert_eq!(
        static_and_moving_aepe(&gt, &gt, &valid, &camera, &camera_valid),
        (Some(0.0), Some(0.0))
    );
    // A flow mask that leaves the mover out: no moving part, not 0.
    let valid = [true, true, false, true, true];
    let (still, moving) = static_and_moving_aepe(&camera, &gt, &valid, &camera, &camera_valid);
    assert_eq!((still, moving), (Some(MOVING_PX / 3.0), None));
    // Lengths that disagree: nothing.
    assert_eq!(
        static_and_moving_aepe(&camera[..8], &gt, &valid, &camera, &camera_valid),
        (None, None)
    );
}

#[test]
fn point_metrics_of_known_homographies() {
    // A translation by (3, 4) against points that did not move: every error is 5 px.
    let t = [1.0, 0.0, 3.0, 0.0, 1.0, 4.0, 0.0, 0.0, 1.0];
    let still = [[10.0, 20.0, 10.0, 20.0], [55.5, 7.25, 55.5, 7.25]];
    let s = point_scores(&still, |x, y| apply_homography(&t, x, y)).unwrap();
    assert_eq!((s.pme, s.pck1), (5.0, 0.0));
    // Half the points moved by exactly the translation: PME 2.5, PCK-1 0.5.
    let half = [[10.0, 20.0, 13.0, 24.0], [55.5, 7.25, 55.5, 7.25]];
    let s = point_scores(&half, |x, y| apply_homography(&t, x, y)).unwrap();
    assert_eq!((s.pme, s.pck1), (2.5, 0.5));

    // A projective homography: (100, 50) ↦ (100, 50) / (0.001·100 + 1) = (100/1.1, 50/1.1);
    // against (90, 45) the error is |(100/1.1 − 90, 50/1.1 − 45)|.
    let p = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.001, 0.0, 1.0];
    let by_hand = (100.0f64 / 1.1 - 90.0).hypot(50.0 / 1.1 - 45.0);
    let s = point_scores(&[[100.0, 50.0, 90.0, 45.0]], |x, y| apply_homography(&p, x, y)).unwrap();
    assert!((s.pme - by_hand).abs() < 1e-12, "{} vs {by_hand}", s.pme);
    // |(0.909…, 0.454…)| = 1.016… px: just over 1 px.
    assert!(by_hand > 1.0);
    assert_eq!(s.pck1, 0.0);

    // The same translation as a flow field, sampled bilinearly at sub-pixel points, is exact
    // (an affine field): the flow method scores like the homography.
    let (w, h) = (64, 32);
    let field = homography_field(&t, w, h);
    let s_flow = point_scores(&still, |x, y| {
        let (u, v) = sample_flow(&field, w, h, x, y);
        (x + u, y + v)
    })
    .unwrap();
    assert!((s_flow.pme - 5.0).abs() < 1e-6);
    // The authors' bands: 3 bands of 32 rows → 10 rows each, the last 12.
    let bands = banded_field(&[t, p, t], w, h);
    assert_eq!(bands[2 * (31 * w)], 3.0);
    assert_eq!(bands[2 * (15 * w)], 0.0);
}
