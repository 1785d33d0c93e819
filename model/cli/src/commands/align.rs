//! `gyrofuse align`: frame N+1 aligned onto frame N by the gyro field, by the network's fitted
//! homography or by its fused flow, with pictures to look at and a photometric score.
//!
//! For each method it writes `aligned-<method>.png` (frame N+1 resampled onto frame N's grid),
//! `ghost-<method>.png` and `error-<method>.png` (`gyrofuse_eval::align`, shared with `gyrofuse
//! demo`), and prints the PSNR of frame N against the aligned frame over the valid mask: pixels
//! at least `--margin` px from the border whose source lies inside frame N+1. `none` (frame N+1
//! as it is) is printed as the floor.
//!
//! `gyro` warps through `gyrofuse-core`'s `warp_plane` (its per-row homographies, here of the
//! pair taken from N+1 to N, so that N+1 is resampled onto N's grid); `homography` and `flow`
//! resample N+1 at `p + f(p)` for the forward field `f` (the homography's field or the fused
//! flow) with the same bilinear convention (pixel centres at integer coordinates).

use std::path::PathBuf;

use clap::ValueEnum;
use gyrofuse_eval::align::{Alignment, gyro_warp, remap, score, write_pictures};
use gyrofuse_eval::metrics::{format_homography, homography_field};
use gyrofuse_io::FileError;
use gyrofuse_runtime::FlowModel;

use crate::args::InputArgs;
use crate::error::CliError;
use crate::pair::{PairInput, load_model, run_model};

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

/// `gyrofuse align`.
pub fn run(args: &AlignArgs) -> Result<(), CliError> {
    let needs_model = args.by != AlignBy::Gyro;
    let model = match (&args.model, needs_model) {
        (Some(path), _) => Some(load_model(path, args.threads)?),
        (None, true) => {
            return Err(CliError::Usage(
                format!("--by {:?} needs --model <onnx>", args.by).to_lowercase(),
            ));
        }
        (None, false) => None,
    };
    let pair = PairInput::load(&args.input, &args.frames, args.pair)?;
    let (w, h) = (pair.width, pair.height);
    let settings = model
        .as_ref()
        .map_or_else(gyrofuse_core::FieldSettings::default, FlowModel::field_settings);

    let mut results = vec![score(
        "none",
        &pair.frame_a,
        w,
        h,
        pair.frame_b.clone(),
        &vec![0.0; 2 * w * h],
        args.margin,
    )];
    if matches!(args.by, AlignBy::Gyro | AlignBy::All) {
        results.push(gyro_alignment(&pair, args.pair, settings, args.margin)?);
    }
    if let (Some(model), Some(path)) = (&model, &args.model)
        && needs_model
    {
        let (out, _) = run_model(model, path, &pair, args.pair)?;
        if matches!(args.by, AlignBy::Homography | AlignBy::All) {
            if out.homography.iter().any(|v| !v.is_finite()) {
                return Err(CliError::Model {
                    path: path.clone(),
                    error: gyrofuse_runtime::RuntimeError::Run(
                        "the network's homography field gives no homography (degenerate fit)"
                            .into(),
                    ),
                });
            }
            println!(
                "homography {}→{}:\n{}",
                args.pair,
                args.pair + 1,
                format_homography(&out.homography)
            );
            let field = homography_field(&out.homography, w, h);
            results.push(score(
                "homography",
                &pair.frame_a,
                w,
                h,
                remap(&pair.frame_b, w, h, &field),
                &field,
                args.margin,
            ));
        }
        if matches!(args.by, AlignBy::Flow | AlignBy::All) {
            results.push(score(
                "flow",
                &pair.frame_a,
                w,
                h,
                remap(&pair.frame_b, w, h, &out.flow),
                &out.flow,
                args.margin,
            ));
        }
    }

    std::fs::create_dir_all(&args.out).map_err(|e| FileError::new(&args.out, e))?;
    for r in &results {
        write_pictures(&args.out, &pair.frame_a, w, h, r)?;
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
        println!(
            "{:>10}: PSNR {:7.3} dB over {:5.1}% of the frame",
            r.method,
            r.psnr,
            100.0 * r.coverage()
        );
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
    let field = replay.forward_field(n, &settings, (w, h))?;
    let aligned = gyro_warp(&mut replay, n, settings, &pair.frame_b, w, h)?;
    Ok(score("gyro", &pair.frame_a, w, h, aligned, &field, margin))
}
