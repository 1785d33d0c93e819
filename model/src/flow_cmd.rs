//! `gyrofuse flow`: the GyroFlow+ network (an ONNX file, run by [`crate::runtime`]) on one frame
//! pair of a recording: the fused flow as a Middlebury `.flo` (and a colour-wheel PNG), the
//! fitted 3×3 homography printed. Also the loading shared with `gyrofuse align`.
//!
//! Frames are found as `gyrofuse eval --real` finds them: the trailing digits of each
//! `.jpg`/`.jpeg`/`.png` name in `--frames` are its frame number (`img1.png` is frame 1, so a
//! `gyrofuse synth` sample folder is pair 1 of its `recording.txt`; `RE_frame-100.jpg` frame 100).

use std::path::{Path, PathBuf};

use gyrofuse_core::HistoryConfig;

use crate::cli::{CliError, InputArgs, write_file};
use crate::eval::metrics::format_homography;
use crate::eval::real::{frame_files, read_frame};
use crate::replay::Replay;
use crate::runtime::{FlowModel, FlowOutput, Options, RgbView, RuntimeError};
use crate::{flo, flow_png};

/// `gyrofuse flow`.
#[derive(Debug, clap::Args)]
pub struct FlowArgs {
    /// The network: an ONNX file of gyrofuse_py.net.export's contract.
    #[arg(long)]
    pub model: PathBuf,
    /// Log and camera options.
    #[command(flatten)]
    pub input: InputArgs,
    /// Folder of the frames, each named with its frame number last (img1.png, RE_frame-100.jpg).
    #[arg(long)]
    pub frames: PathBuf,
    /// Frame pair N→N+1, N as numbered in the log.
    #[arg(long)]
    pub pair: u64,
    /// Threads of the network's runtime (0: every core).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Output .flo of the fused flow (frame size, px).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a colour-wheel picture of the flow.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Also write the homography decoder's dense field as a .flo.
    #[arg(long)]
    pub homography_field: Option<PathBuf>,
}

/// A frame pair loaded with its recording, ready for the network or a warp.
pub struct PairInput {
    /// The log and its frames.
    pub loaded: crate::cli::Loaded,
    /// The camera.
    pub profile: crate::profile::CameraProfile,
    /// Frame N, RGB8.
    pub frame_a: Vec<u8>,
    /// Frame N+1, RGB8.
    pub frame_b: Vec<u8>,
    /// Frame width, px.
    pub width: usize,
    /// Frame height, px.
    pub height: usize,
}

impl PairInput {
    /// Loads the log, the camera and frames `pair` and `pair + 1` of `frames`.
    pub fn load(input: &InputArgs, frames: &Path, pair: u64) -> Result<Self, CliError> {
        let (loaded, profile) = input.load()?;
        let files = frame_files(frames)?;
        let read = |n: u64| {
            let path = files.get(&n).ok_or_else(|| {
                CliError::Arg(format!(
                    "{}: no frame numbered {n}, which pair {pair}→{} needs (frames are numbered by the digits ending their names)",
                    frames.display(),
                    pair + 1
                ))
            })?;
            read_frame(path)
        };
        let ((w, h, frame_a), (wb, hb, frame_b)) = (read(pair)?, read(pair + 1)?);
        if (w, h) != (wb, hb) {
            return Err(CliError::Arg(format!("frames {pair} ({w}×{h}) and {} ({wb}×{hb}) differ in size", pair + 1)));
        }
        let (cw, ch) = gyrofuse_core::level_size(&profile.camera, 0).map_err(CliError::Field)?;
        if (cw, ch) != (w, h) {
            return Err(CliError::Arg(format!(
                "the camera's stream is {cw}×{ch} but the frames are {w}×{h}: the gyro field is only defined at the stream size"
            )));
        }
        Ok(Self { loaded, profile, frame_a, frame_b, width: w, height: h })
    }

    /// A replay of the log (fed up to the pairs asked for).
    pub fn replay(&self) -> Result<Replay<'_>, CliError> {
        Replay::new(&self.loaded.log.gyro, &self.loaded.frames, self.profile.clone(), HistoryConfig::default())
            .map_err(|e| CliError::Arg(e.to_string()))
    }
}

/// Loads `path` as a [`FlowModel`] with `threads`, the error naming the file.
pub fn load_model(path: &Path, threads: usize) -> Result<FlowModel, CliError> {
    FlowModel::from_path(path, &Options { threads }).map_err(|e| model_error(path, e))
}

/// A runtime error as a command error naming the model file.
pub fn model_error(path: &Path, e: RuntimeError) -> CliError {
    match e {
        RuntimeError::Io(p, e) => CliError::Io(p, e),
        RuntimeError::Replay(e) => CliError::Replay(e),
        other => CliError::Arg(format!("{}: {other}", path.display())),
    }
}

/// Runs the network on the pair.
pub fn run_model(model: &FlowModel, model_path: &Path, pair: &PairInput, n: u64) -> Result<FlowOutput, CliError> {
    let mut replay = pair.replay()?;
    let a = RgbView::new(&pair.frame_a, pair.width, pair.height).map_err(|e| model_error(model_path, e))?;
    let b = RgbView::new(&pair.frame_b, pair.width, pair.height).map_err(|e| model_error(model_path, e))?;
    model.run_replay(&mut replay, n, a, b).map_err(|e| model_error(model_path, e))
}

/// `gyrofuse flow`.
pub fn run(args: &FlowArgs) -> Result<(), CliError> {
    let model = load_model(&args.model, args.threads)?;
    let pair = PairInput::load(&args.input, &args.frames, args.pair)?;
    let out = run_model(&model, &args.model, &pair, args.pair)?;
    let (w, h) = (out.width, out.height);
    write_file(&args.out, |f| flo::write(f, w, h, &out.flow))?;
    eprintln!("wrote {} ({w}×{h})", args.out.display());
    if let Some(path) = &args.homography_field {
        write_file(path, |f| flo::write(f, w, h, &out.homography_field))?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(png) = &args.png {
        let rgb = flow_png::flow_to_rgb(&out.flow, w, h, None);
        flow_png::write_png(png, w, h, 3, &rgb).map_err(|e| CliError::Io(png.clone(), e))?;
        eprintln!("wrote {}", png.display());
    }
    let t = out.timings;
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    eprintln!(
        "timings: gyro field {:.1} ms, preprocess {:.1} ms, network {:.1} ms ({} thread{}), postprocess {:.1} ms",
        ms(t.gyro_field),
        ms(t.preprocess),
        ms(t.network),
        model.info().threads,
        if model.info().threads == 1 { "" } else { "s" },
        ms(t.postprocess)
    );
    println!("homography {}→{} (frame {} pixels to frame {}):", args.pair, args.pair + 1, args.pair, args.pair + 1);
    println!("{}", format_homography(&out.homography));
    Ok(())
}
