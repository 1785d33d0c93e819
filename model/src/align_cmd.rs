//! `gyrofuse align`: frame N+1 aligned onto frame N by the gyro field, by the network's fitted
//! homography or by its fused flow, with pictures to look at and a photometric score.
//!
//! For each method it writes `aligned-<method>.png` (frame N+1 resampled onto frame N's grid),
//! `ghost-<method>.png` (the 50/50 blend of frame N and the aligned frame: sharp where aligned,
//! doubled where not) and `error-<method>.png` (the |N − aligned| heat map of
//! [`crate::photometric::error_map_rgb8`], black outside the valid mask), and prints the PSNR of
//! frame N against the aligned frame over the valid mask: pixels at least `--margin` px from the
//! border whose source lies inside frame N+1. `none` (frame N+1 as it is) is printed as the floor.
//!
//! `gyro` warps through `gyrofuse-core`'s `warp_plane` (its per-row homographies, here of the
//! pair taken from N+1 to N, so that N+1 is resampled onto N's grid); `homography` and `flow`
//! resample N+1 at `p + f(p)` for the forward field `f` (the homography's field or the fused
//! flow) with the same bilinear convention (pixel centres at integer coordinates).

use std::path::PathBuf;

use clap::ValueEnum;
use gyrofuse_core::{Border, Plane, PlaneMut};

use crate::cli::{CliError, InputArgs};
use crate::eval::metrics::homography_field;
use crate::flow_cmd::{PairInput, format_homography, load_model, run_model};
use crate::runtime::FlowModel;

/// `gyrofuse align`.
#[derive(Debug, clap::Args)]
pub struct AlignArgs {
    /// The network (ONNX); needed by `--by homography`, `flow` and `all`.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Log and camera options.
    #[command(flatten)]
    pub input: InputArgs,
    /// Folder of the frames, each named with its frame number last (img1.png, RE_frame-100.jpg).
    #[arg(long)]
    pub frames: PathBuf,
    /// Frame pair N→N+1, N as numbered in the log.
    #[arg(long)]
    pub pair: u64,
    /// What aligns the frames.
    #[arg(long, value_enum, default_value_t = AlignBy::All)]
    pub by: AlignBy,
    /// Pixels this close to the border are left out of the score.
    #[arg(long, default_value_t = 16)]
    pub margin: usize,
    /// Threads of the network's runtime (0: every core).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Output folder (created).
    #[arg(long)]
    pub out: PathBuf,
}

/// `--by`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum AlignBy {
    /// The core's gyro field (the model's gyro mode when a model is given, else the default).
    Gyro,
    /// The network's 3×3 homography.
    Homography,
    /// The network's fused flow.
    Flow,
    /// All three.
    All,
}

/// One method's alignment and score.
#[derive(Clone, Debug)]
pub struct Alignment {
    /// `none`, `gyro`, `homography` or `flow`.
    pub method: &'static str,
    /// Frame N+1 on frame N's grid, RGB8.
    pub aligned: Vec<u8>,
    /// The pixels scored.
    pub valid: Vec<bool>,
    /// PSNR over `valid`, dB (NaN when nothing is valid).
    pub psnr: f64,
}

/// `gyrofuse align`.
pub fn run(args: &AlignArgs) -> Result<(), CliError> {
    let needs_model = args.by != AlignBy::Gyro;
    let model = match (&args.model, needs_model) {
        (Some(path), _) => Some(load_model(path, args.threads)?),
        (None, true) => return Err(CliError::Arg(format!("--by {:?} needs --model <onnx>", args.by).to_lowercase())),
        (None, false) => None,
    };
    let pair = PairInput::load(&args.input, &args.frames, args.pair)?;
    let (w, h) = (pair.width, pair.height);
    let settings = model.as_ref().map_or_else(gyrofuse_core::FieldSettings::default, FlowModel::field_settings);

    let mut results = vec![score("none", &pair, pair.frame_b.clone(), &vec![0.0; 2 * w * h], args.margin)];
    if matches!(args.by, AlignBy::Gyro | AlignBy::All) {
        results.push(gyro_alignment(&pair, args.pair, settings, args.margin)?);
    }
    if let (Some(model), Some(path)) = (&model, &args.model)
        && needs_model
    {
        let out = run_model(model, path, &pair, args.pair)?;
        if matches!(args.by, AlignBy::Homography | AlignBy::All) {
            if out.homography.iter().any(|v| !v.is_finite()) {
                return Err(CliError::Arg(
                    "the network's homography field gives no homography (degenerate fit)".into(),
                ));
            }
            println!("homography {}→{}:\n{}", args.pair, args.pair + 1, format_homography(&out.homography));
            let field = homography_field(&out.homography, w, h);
            results.push(score("homography", &pair, remap(&pair.frame_b, w, h, &field), &field, args.margin));
        }
        if matches!(args.by, AlignBy::Flow | AlignBy::All) {
            results.push(score("flow", &pair, remap(&pair.frame_b, w, h, &out.flow), &out.flow, args.margin));
        }
    }

    std::fs::create_dir_all(&args.out).map_err(|e| CliError::Io(args.out.clone(), e))?;
    for r in &results {
        let ghost: Vec<u8> = pair
            .frame_a
            .iter()
            .zip(&r.aligned)
            .map(|(a, b)| (u16::from(*a) + u16::from(*b)).div_ceil(2) as u8)
            .collect();
        let error: Vec<u8> = crate::photometric::error_map_rgb8(&pair.frame_a, &r.aligned)
            .into_iter()
            .zip(&r.valid)
            .map(|(e, v)| if *v { e } else { 0 })
            .collect();
        for (name, channels, data) in [("aligned", 3, &r.aligned), ("ghost", 3, &ghost), ("error", 1, &error)] {
            let path = args.out.join(format!("{name}-{}.png", r.method));
            crate::flow_png::write_png(&path, w, h, channels, data).map_err(|e| CliError::Io(path.clone(), e))?;
        }
    }
    eprintln!("wrote aligned-, ghost- and error-<method>.png into {}", args.out.display());
    println!(
        "pair {}→{} aligned onto frame {} ({w}×{h}, margin {} px):",
        args.pair,
        args.pair + 1,
        args.pair,
        args.margin
    );
    for r in &results {
        let share = r.valid.iter().filter(|v| **v).count() as f64 / (w * h) as f64;
        println!("{:>10}: PSNR {:7.3} dB over {:5.1}% of the frame", r.method, r.psnr, 100.0 * share);
    }
    Ok(())
}

/// The core's gyro warp of frame N+1 onto frame N's grid; valid where the forward gyro field's
/// source lies inside N+1.
fn gyro_alignment(
    pair: &PairInput,
    n: u64,
    settings: gyrofuse_core::FieldSettings,
    margin: usize,
) -> Result<Alignment, CliError> {
    let (w, h) = (pair.width, pair.height);
    let mut replay = pair.replay()?;
    let field = crate::eval::methods::field_of_pair(&mut replay, n, settings, w, h)?;
    let (fa, fb) = replay.prepare_pair(n)?;
    let camera = replay.profile().camera;
    let mut aligned = vec![0u8; 3 * w * h];
    let src = Plane { data: &pair.frame_b, width: w, height: h, stride: 3 * w, channels: 3 };
    let mut dst = PlaneMut { data: &mut aligned, width: w, height: h, stride: 3 * w, channels: 3 };
    // (b, a): the core resamples its first frame onto its second's grid.
    gyrofuse_core::warp_plane(replay.history(), &camera, &settings, &fb, &fa, 0, &src, &mut dst, Border::Constant(0))
        .map_err(CliError::Field)?;
    Ok(score("gyro", pair, aligned, &field, margin))
}

/// Scores `aligned` against frame N over the pixels at least `margin` from the border whose
/// source `p + flow(p)` lies inside the frame.
fn score(method: &'static str, pair: &PairInput, aligned: Vec<u8>, flow: &[f32], margin: usize) -> Alignment {
    let (w, h) = (pair.width, pair.height);
    let valid: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let (sx, sy) = (x as f64 + f64::from(flow[2 * i]), y as f64 + f64::from(flow[2 * i + 1]));
            x >= margin
                && y >= margin
                && x + margin < w
                && y + margin < h
                && (0.0..=(w - 1) as f64).contains(&sx)
                && (0.0..=(h - 1) as f64).contains(&sy)
        })
        .collect();
    let (mut squared, mut count) = (0.0f64, 0usize);
    for (i, _) in valid.iter().enumerate().filter(|(_, v)| **v) {
        for c in 0..3 {
            let d = f64::from(pair.frame_a[3 * i + c]) - f64::from(aligned[3 * i + c]);
            squared += d * d;
            count += 1;
        }
    }
    let psnr = if count == 0 { f64::NAN } else { 10.0 * (255.0f64 * 255.0 / (squared / count as f64)).log10() };
    Alignment { method, aligned, valid, psnr }
}

/// RGB8 `img` resampled at `p + flow(p)` (bilinear, pixel centres at integers, 0 outside).
pub fn remap(img: &[u8], w: usize, h: usize, flow: &[f32]) -> Vec<u8> {
    let mut out = vec![0u8; 3 * w * h];
    for (i, px) in out.chunks_exact_mut(3).enumerate() {
        let (x, y) = ((i % w) as f64, (i / w) as f64);
        let (sx, sy) = (x + f64::from(flow[2 * i]), y + f64::from(flow[2 * i + 1]));
        if !(0.0..=(w - 1) as f64).contains(&sx) || !(0.0..=(h - 1) as f64).contains(&sy) {
            continue;
        }
        let (x0, y0) = (sx.floor() as usize, sy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (sx - x0 as f64, sy - y0 as f64);
        let at = |xi: usize, yi: usize, c: usize| f64::from(img[3 * (yi * w + xi) + c]);
        for (c, v) in px.iter_mut().enumerate() {
            let top = at(x0, y0, c) * (1.0 - fx) + at(x1, y0, c) * fx;
            let bottom = at(x0, y1, c) * (1.0 - fx) + at(x1, y1, c) * fx;
            *v = (top * (1.0 - fy) + bottom * fy).round().clamp(0.0, 255.0) as u8;
        }
    }
    out
}
