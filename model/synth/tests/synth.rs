//! Checks of the synthetic benchmark's ground truth against outside references:
//!
//! - Static scene, rotation only, a perfect 1 kHz gyroscope: the ground-truth flow (from the
//!   scene geometry, with frame b's rolling shutter solved) equals gyrofuse-core's per-row field
//!   with the landing row solved (`LandingRow::Solved`) within 0.02 px (the tolerance),
//!   and the flow of the core's integrated rotations with the landing row solved here by fixed
//!   point. The paper's pairing of row y with row y (`LandingRow::SameRow`) is reported, not
//!   asserted: its distance is the rolling-shutter landing term (docs/synth.md).
//! - Warping frame b by the ground-truth flow reproduces frame a in the valid region of RE
//!   samples: PSNR ≥ 35 dB (the bar).
//! - The same seed gives the same sample.

use gyrofuse_core::integrate::relative_rotation;
use gyrofuse_core::{
    CameraModel, DeviceToCamera, FieldDirection, FieldMode, FieldSettings, Frame, GyroHistory,
    GyroSample, HistoryConfig, Integrator, Intrinsics, LandingRow, LensFacing, RateModel,
    ReadoutDirection, RowInstant, write_field,
};
use gyrofuse_io::profile::CameraProfile;
use gyrofuse_synth::imu::{self, GyroModel};
use gyrofuse_synth::motion::{CameraMotion, ShakeRanges};
use gyrofuse_synth::rng::Rng;
use gyrofuse_synth::sample::{ORIGIN_NS, SynthConfig, generate};
use gyrofuse_synth::scene::{Scene, SceneRanges};
use gyrofuse_synth::truth::{Landing, Pair};
use gyrofuse_synth::view::{Capture, Pinhole};
use gyrofuse_synth::weather::Category;
use nalgebra::Vector3;

const PROFILE: &str = include_str!("../../cameras/xiaomi-mi-cc9-pro.toml");
const K: [f64; 5] = [573.8534, 575.0448, 406.0101, 309.0112, -0.6974];
const SKEW_NS: i64 = 33_312_000;

#[test]
fn pure_rotation_truth_equals_the_core_rotations_with_the_landing_row_solved() {
    let cam = Pinhole::new(800, 600, K);
    let core_camera = CameraModel::from_stream_intrinsics(
        800,
        600,
        Intrinsics { fx: K[0], fy: K[1], cx: K[2], cy: K[3], skew: K[4] },
        DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back },
        0,
        ReadoutDirection::TopToBottom,
        RowInstant::ExposureStart,
    )
    .unwrap();
    let m = imu::device_to_camera(90, true);
    let (mut worst_landing, mut worst_per_row, mut worst_solved, mut worst_slerp_solved) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for seed in 0..3 {
        let motion = CameraMotion::shake(&mut Rng::new(seed, 1), &ShakeRanges::HANDHELD, false);
        let scene =
            Scene::random(&mut Rng::new(seed, 2), &SceneRanges::STATIC, K[0], cam.half_fov(), &[]);
        let a_ns = ORIGIN_NS + 200_000_000;
        let b_ns = a_ns + 33_333_333;
        let capture = |ns: i64| Capture {
            start: (ns - ORIGIN_NS) as f64 * 1e-9,
            skew: SKEW_NS as f64 * 1e-9,
            exposure: 0.005,
            mid_exposure: false,
        };
        let (ca, cb) = (capture(a_ns), capture(b_ns));
        let pair = Pair { scene: &scene, motion: &motion, camera: &cam, a: &ca, b: &cb };

        let samples = imu::sample(
            &motion,
            &m,
            &GyroModel::ideal(1000.0),
            ORIGIN_NS,
            (a_ns - 50_000_000, b_ns + 100_000_000),
            &mut Rng::new(0, 0),
        );
        let mut history: Box<GyroHistory<1024>> =
            Box::new(GyroHistory::new(HistoryConfig::default()).unwrap());
        for (t, r) in samples {
            history.push(GyroSample::new(t, r)).unwrap();
        }
        let (fa, fb) = [a_ns, b_ns]
            .map(|t| Frame {
                number: 0,
                timestamp_ns: t,
                exposure_ns: 5_000_000,
                rolling_shutter_skew_ns: SKEW_NS,
            })
            .into();
        let field = |settings: FieldSettings| {
            let mut out = vec![0.0f32; 2 * 800 * 600];
            write_field(
                &history,
                &core_camera,
                &settings,
                &fa,
                &fb,
                0,
                FieldDirection::Forward,
                &mut out,
                800,
                600,
                1600,
            )
            .unwrap();
            out
        };
        let per_row_mode = FieldSettings { mode: FieldMode::PerRow, ..FieldSettings::default() };
        let per_row = field(per_row_mode);
        let solved = field(FieldSettings { landing: LandingRow::Solved, ..per_row_mode });
        let slerp_solved =
            field(FieldSettings { landing: LandingRow::Solved, ..FieldSettings::default() });
        let k = cam.k;
        let integrator = Integrator::Exact(RateModel::Linear);
        for y in (0..600).step_by(23) {
            for x in (0..800).step_by(29) {
                let (xf, yf) = (x as f64, y as f64);
                let Landing::Visible(gx, gy) = pair.land(xf, yf, true).0 else { continue };
                let t_a = a_ns + (SKEW_NS as f64 * yf / 600.0).round() as i64;
                // The core's rotation to frame b's row where the point lands, by fixed point.
                let mut y_b = yf;
                let mut p = (0.0, 0.0);
                for _ in 0..20 {
                    let t_b = b_ns + (SKEW_NS as f64 * y_b / 600.0).round() as i64;
                    let g = relative_rotation(&history, &m, integrator, t_a, t_b).unwrap();
                    let q = k
                        * (gyrofuse_core::rotation::to_matrix(&g)
                            * (cam.k_inv * Vector3::new(xf, yf, 1.0)));
                    p = (q.x / q.z, q.y / q.z);
                    y_b = p.1;
                }
                worst_landing = worst_landing.max((p.0 - gx).hypot(p.1 - gy));
                let i = 2 * (y * 800 + x);
                let off =
                    |f: &[f32]| (xf + f64::from(f[i]) - gx).hypot(yf + f64::from(f[i + 1]) - gy);
                worst_per_row = worst_per_row.max(off(&per_row));
                worst_solved = worst_solved.max(off(&solved));
                worst_slerp_solved = worst_slerp_solved.max(off(&slerp_solved));
            }
        }
    }
    eprintln!(
        "ground truth vs: core rotations with the landing row solved here {worst_landing:.4} px max; \
         core per-row field, landing solved {worst_solved:.4} px; SLERP field, landing solved \
         {worst_slerp_solved:.4} px; per-row field, same row (the paper's pairing) {worst_per_row:.4} px"
    );
    assert!(worst_landing < 0.02, "{worst_landing} px");
    assert!(worst_solved < 0.02, "{worst_solved} px");
}

#[test]
fn warping_frame_b_by_the_truth_reproduces_frame_a() {
    let profile = CameraProfile::parse(PROFILE).unwrap();
    let config = SynthConfig::new(profile, 17);
    for index in [0, 5] {
        let s = generate(&config, index, Category::Re).unwrap();
        let t = &s.truth;
        let (w, h) = (t.width, t.height);
        let (a, b) = (&s.frames[0], &s.frames[1]);
        let (mut se, mut n) = (0.0f64, 0usize);
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if !t.valid[i] {
                    continue;
                }
                let (sx, sy) =
                    (x as f64 + f64::from(t.flow[2 * i]), y as f64 + f64::from(t.flow[2 * i + 1]));
                let (x0, y0) = ((sx.floor() as usize).min(w - 2), (sy.floor() as usize).min(h - 2));
                let (fx, fy) = (sx - x0 as f64, sy - y0 as f64);
                for c in 0..3 {
                    let px = |xx: usize, yy: usize| f64::from(b[(yy * w + xx) * 3 + c]);
                    let v = (px(x0, y0) * (1.0 - fx) + px(x0 + 1, y0) * fx) * (1.0 - fy)
                        + (px(x0, y0 + 1) * (1.0 - fx) + px(x0 + 1, y0 + 1) * fx) * fy;
                    se += (v - f64::from(a[i * 3 + c])).powi(2);
                }
                n += 3;
            }
        }
        let psnr = 10.0 * (255.0f64.powi(2) / (se / n as f64)).log10();
        eprintln!(
            "sample {index}: PSNR of frame b warped by the truth vs frame a, valid region: {psnr:.2} dB"
        );
        assert!(psnr >= 35.0, "sample {index}: {psnr} dB");
        assert!(n > w * h * 3 / 2, "most pixels are valid");
    }
}

#[test]
fn the_same_seed_gives_the_same_sample() {
    let profile = CameraProfile::parse(PROFILE).unwrap();
    let mut config = SynthConfig::new(profile, 3);
    config.render.supersample = 1;
    let (a, b) = (
        generate(&config, 2, Category::Fog).unwrap(),
        generate(&config, 2, Category::Fog).unwrap(),
    );
    assert_eq!(a.frames, b.frames);
    assert_eq!(a.recording, b.recording);
    assert_eq!(a.truth.flow, b.truth.flow);
    let c = generate(&config, 3, Category::Fog).unwrap();
    assert_ne!(a.frames, c.frames);
}

#[test]
fn photographs_texture_the_surfaces() {
    // The real recording's JPEG frames as textures (../shared/data, or $GYROFUSE_DATA).
    let data = std::env::var_os("GYROFUSE_DATA").map_or_else(
        || {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../../shared/data/xiaomi-cc9-20200109")
        },
        std::path::PathBuf::from,
    );
    let photos = gyrofuse_synth::texture::Photo::load_dir(&data.join("frames")).unwrap();
    assert!(photos.len() >= 50, "{} photos", photos.len());
    // About half of the surfaces of scenes made with photographs show one.
    let (mut photo_surfaces, mut surfaces) = (0, 0);
    for seed in 0..20 {
        let scene = Scene::random(
            &mut Rng::new(seed, 2),
            &SceneRanges::DEFAULT,
            K[0],
            (0.7, 0.52),
            &photos,
        );
        surfaces += scene.surfaces.len();
        photo_surfaces += scene
            .surfaces
            .iter()
            .filter(|s| matches!(s.texture, gyrofuse_synth::texture::Texture::Photo { .. }))
            .count();
    }
    assert!(
        photo_surfaces * 5 > surfaces && photo_surfaces * 5 < surfaces * 4,
        "{photo_surfaces} of {surfaces}"
    );
    let profile = CameraProfile::parse(PROFILE).unwrap();
    let mut config = SynthConfig::new(profile, 4);
    config.photos = photos;
    let with = generate(&config, 0, Category::Re).unwrap();
    assert!(
        with.truth.points.len() >= 6 && with.truth.valid.iter().filter(|v| **v).count() > 400 * 300
    );
}

#[test]
fn the_recording_declares_the_nominal_clock_offset_not_the_true_one() {
    let profile = CameraProfile::parse(PROFILE).unwrap();
    let config = SynthConfig::new(profile, 21);
    let mut cfg = config.clone();
    cfg.render.supersample = 1;
    let s = generate(&cfg, 1, Category::Re).unwrap();
    let true_offset = s.meta["gyro"]["time_offset_ns"].as_i64().unwrap();
    assert!(true_offset != 0 && true_offset.abs() <= 1_000_000, "{true_offset}");
    assert!(
        s.recording.lines().any(|l| l == "camera gyro_time_offset_ns 0"),
        "the profile's nominal 0"
    );
    // Gyro timestamps sit on the nominal 1 kHz grid shifted by the true offset.
    let first_gyro: i64 = s
        .recording
        .lines()
        .find_map(|l| l.strip_prefix("gyro "))
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!((first_gyro - true_offset).rem_euclid(1_000_000), 0);
}
