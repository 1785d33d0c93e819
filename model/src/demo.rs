//! `gyrofuse demo`: the gyro-field pipeline on an embedded default, no download, no arguments.
//!
//! A phone (the Mi CC9 profile shipped in `model/cameras/`) shakes in the hand: smooth random
//! rotation rates, sampled by a 1 kHz gyro. Two rolling-shutter frames of a far textured wall
//! are rendered from the continuous trajectory, every row at its own time, by a renderer that
//! shares nothing with the core but the camera constants. The core then turns the gyro samples
//! into patch homographies and dense fields (banded, SLERP, per-row) and aligns frame a onto
//! frame b with each; the report gives the photometric error before and after.

use std::fmt::Write as _;
use std::path::PathBuf;

use gyrofuse_core::rotation::{self, Rotation};
use gyrofuse_core::{
    Border, CameraModel, FieldDirection, FieldMode, FieldSettings, Frame, GyroHistory, GyroSample, HistoryConfig,
    Plane, PlaneMut,
};
use nalgebra::{Matrix3, Vector3};

use crate::cli::{CliError, write_file};
use crate::flow_png;
use crate::photometric::{error_map_rgb8, psnr_rgb8};
use crate::profile::CameraProfile;

const PROFILE: &str = include_str!("../cameras/xiaomi-mi-cc9-pro.toml");
/// Gyro sample spacing, ns (1 kHz).
const GYRO_STEP_NS: i64 = 1_000_000;
/// Fine integration step of the renderer's reference trajectory, ns.
const RENDER_STEP_NS: i64 = 10_000;
/// Frame interval, ns (30 fps).
const FRAME_INTERVAL_NS: i64 = 33_333_333;

/// `gyrofuse demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Folder for the pictures and the report (created if missing).
    #[arg(long, default_value = "gyrofuse-demo")]
    pub out: PathBuf,
    /// Seed of the hand-shake trajectory.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
}

/// Hand shake: a few sinusoids per camera axis, rad/s.
struct Shake {
    terms: Vec<(usize, f64, f64, f64)>,
}

impl Shake {
    fn new(seed: u64) -> Self {
        let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = move || {
            // xorshift64*: deterministic and good enough for picking amplitudes and phases.
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut terms = Vec::new();
        for axis in 0..3 {
            for _ in 0..3 {
                let amp = (0.15 + 0.45 * next()) * if axis == 2 { 0.5 } else { 1.0 };
                terms.push((axis, amp, 1.0 + 11.0 * next(), std::f64::consts::TAU * next()));
            }
        }
        Self { terms }
    }

    /// Camera-axis rate at `t` s.
    fn rate(&self, t: f64) -> Vector3<f64> {
        let mut w = Vector3::zeros();
        for &(axis, amp, freq, phase) in &self.terms {
            w[axis] += amp * (std::f64::consts::TAU * freq * t + phase).sin();
        }
        w
    }
}

/// Body→world orientation of the camera on a fine grid, by midpoint steps of the body rates.
struct Trajectory {
    orientations: Vec<Rotation>,
}

impl Trajectory {
    fn integrate(shake: &Shake, until_ns: i64) -> Self {
        let steps = (until_ns / RENDER_STEP_NS + 2) as usize;
        let mut q = Rotation::identity();
        let mut orientations = Vec::with_capacity(steps);
        let h = RENDER_STEP_NS as f64 * 1e-9;
        for i in 0..steps {
            orientations.push(q);
            let mid = (i as f64 + 0.5) * h;
            q *= rotation::from_rotation_vector(shake.rate(mid) * h);
        }
        Self { orientations }
    }

    /// Orientation at `t_ns`, interpolated between grid points.
    fn at(&self, t_ns: f64) -> Rotation {
        let s = t_ns / RENDER_STEP_NS as f64;
        let i = (s.floor().max(0.0) as usize).min(self.orientations.len() - 2);
        rotation::slerp(&self.orientations[i], &self.orientations[i + 1], s - i as f64)
    }
}

/// Colour of the far wall at world direction `d` (the camera starts looking along +z).
fn wall(d: &Vector3<f64>) -> [f64; 3] {
    let (u, v) = (d.x / d.z, d.y / d.z);
    let checker = if ((u * 6.0).floor() as i64 + (v * 6.0).floor() as i64) % 2 == 0 { 0.75 } else { 0.3 };
    let ripple = 0.12 * (40.0 * u).sin() * (33.0 * v).cos();
    let disc = if ((u - 0.1).powi(2) + (v + 0.05).powi(2)).sqrt() < 0.12 { 0.25 } else { 0.0 };
    [
        (checker + ripple + disc).clamp(0.0, 1.0),
        (0.8 * checker - ripple + 0.5 * disc).clamp(0.0, 1.0),
        (0.6 * checker + 0.3 * (12.0 * u).sin().abs() - disc).clamp(0.0, 1.0),
    ]
}

/// Renders one rolling-shutter RGB8 frame: row `y` seen at `t + skew · y / H`.
fn render(camera: &CameraModel, traj: &Trajectory, frame: &Frame) -> Vec<u8> {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let k = camera.intrinsics().matrix();
    let k_inv = k.try_inverse().unwrap_or_else(Matrix3::identity);
    let mut rgb = vec![0u8; w * h * 3];
    for y in 0..h {
        let t = frame.timestamp_ns as f64 + frame.rolling_shutter_skew_ns as f64 * y as f64 / h as f64;
        let r = rotation::to_matrix(&traj.at(t));
        for x in 0..w {
            let d = r * (k_inv * Vector3::new(x as f64, y as f64, 1.0));
            let c = wall(&d);
            for (ch, v) in c.iter().enumerate() {
                rgb[(y * w + x) * 3 + ch] = (v * 255.0).round() as u8;
            }
        }
    }
    rgb
}

/// Runs the demo and writes its folder.
pub fn run(args: &DemoArgs) -> Result<(), CliError> {
    let profile = CameraProfile::parse(PROFILE).map_err(|e| CliError::Profile("embedded profile".into(), e))?;
    let camera = profile.camera;
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let shake = Shake::new(args.seed);
    let m = *camera.device_to_camera();
    let frame = |number: u64| Frame {
        number,
        timestamp_ns: 100_000_000 + (number as i64 - 1) * FRAME_INTERVAL_NS,
        exposure_ns: 5_000_000,
        rolling_shutter_skew_ns: profile.readout_ns,
    };
    let (fa, fb) = (frame(1), frame(2));
    let end_ns = fb.timestamp_ns + fb.rolling_shutter_skew_ns + 50_000_000;

    // The gyro: instantaneous device-axis rates at 1 kHz (ω_device = Mᵀ ω_cam).
    let mut history: Box<GyroHistory<1024>> =
        Box::new(GyroHistory::new(HistoryConfig::default()).map_err(|e| CliError::Arg(e.to_string()))?);
    for t in (0..=end_ns).step_by(GYRO_STEP_NS as usize) {
        let w_dev = m.transpose() * shake.rate(t as f64 * 1e-9);
        history
            .push(GyroSample::new(t, [w_dev.x, w_dev.y, w_dev.z]))
            .map_err(|e| CliError::Arg(format!("synthetic gyro: {e}")))?;
    }

    std::fs::create_dir_all(&args.out).map_err(|e| CliError::Io(args.out.clone(), e))?;
    let out = |name: &str| args.out.join(name);
    let traj = Trajectory::integrate(&shake, end_ns);
    let (img_a, img_b) = (render(&camera, &traj, &fa), render(&camera, &traj, &fb));
    let png = |name: &str, ch: usize, data: &[u8]| {
        flow_png::write_png(&out(name), w, h, ch, data).map_err(|e| CliError::Io(out(name), e))
    };
    png("frame_a.png", 3, &img_a)?;
    png("frame_b.png", 3, &img_b)?;
    png("error_unaligned.png", 1, &error_map_rgb8(&img_a, &img_b))?;

    let margin = 40;
    let mut report = String::new();
    let _ = writeln!(report, "# gyrofuse demo\n");
    let _ = writeln!(
        report,
        "Camera: {} ({w}×{h}), gyro 1 kHz, frames {} → {} ({:.1} ms apart, readout {:.3} ms), seed {}.\n",
        profile.name,
        fa.number,
        fb.number,
        FRAME_INTERVAL_NS as f64 / 1e6,
        profile.readout_ns as f64 / 1e6,
        args.seed
    );
    let _ = writeln!(report, "| alignment | longest motion (px) | PSNR vs frame b (dB) |\n|---|---|---|");
    let _ = writeln!(report, "| none | – | {:.2} |", psnr_rgb8(&img_a, &img_b, w, h, margin));
    let mut flow = vec![0.0f32; 2 * w * h];
    for (name, mode) in [("banded", FieldMode::Banded), ("slerp", FieldMode::Slerp), ("per-row", FieldMode::PerRow)] {
        let settings = FieldSettings { mode, ..FieldSettings::default() };
        gyrofuse_core::write_field(
            &history,
            &camera,
            &settings,
            &fa,
            &fb,
            0,
            FieldDirection::Forward,
            &mut flow,
            w,
            h,
            2 * w,
        )
        .map_err(CliError::Field)?;
        let longest = flow.chunks_exact(2).map(|uv| uv[0].hypot(uv[1])).fold(0.0f32, f32::max);
        png(&format!("field_{name}.png"), 3, &flow_png::flow_to_rgb(&flow, w, h, None))?;
        write_file(&out(&format!("field_{name}.flo")), |f| crate::flo::write(f, w, h, &flow))?;
        let mut aligned = vec![0u8; w * h * 3];
        let src = Plane { data: &img_a, width: w, height: h, stride: 3 * w, channels: 3 };
        let mut dst = PlaneMut { data: &mut aligned, width: w, height: h, stride: 3 * w, channels: 3 };
        gyrofuse_core::warp_plane(&history, &camera, &settings, &fa, &fb, 0, &src, &mut dst, Border::Constant(0u8))
            .map_err(CliError::Field)?;
        png(&format!("aligned_{name}.png"), 3, &aligned)?;
        png(&format!("error_{name}.png"), 1, &error_map_rgb8(&aligned, &img_b))?;
        let _ = writeln!(
            report,
            "| gyro field, {name} | {longest:.2} | {:.2} |",
            psnr_rgb8(&aligned, &img_b, w, h, margin)
        );
    }
    let _ = writeln!(
        report,
        "\nPSNR over pixels at least {margin} px from the border. Files: frame_a/b.png, field_*.png \
         (Middlebury colour wheel), field_*.flo, aligned_*.png (frame a warped onto b), error_*.png (|difference| × 4)."
    );
    write_file(&out("report.md"), |f| std::io::Write::write_all(f, report.as_bytes()))?;
    print!("{report}");
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
