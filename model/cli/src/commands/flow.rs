//! `gyrofuse flow`: the GyroFlow+ network (an ONNX file, run by gyrofuse-runtime) on one frame
//! pair of a recording: the fused flow as a Middlebury `.flo` (and a colour-wheel PNG), the
//! fitted 3×3 homography printed. Frames are numbered as [`crate::pair`] says.

use std::path::PathBuf;

use gyrofuse_eval::metrics::format_homography;
use gyrofuse_io::image::write_png;
use gyrofuse_io::{flo, flow_colour, write_file};

use crate::args::InputArgs;
use crate::error::CliError;
use crate::pair::{PairInput, load_model, run_model};

/// `gyrofuse flow`.
#[derive(Debug, clap::Args)]
pub struct FlowArgs {
    /// The network: an ONNX file of gyrofuse_py.training.export's contract.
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
    /// Also write the network's own flow, before the graph's motion search, as a .flo (the
    /// `network_flow` output; equal to the flow when the graph has no search).
    #[arg(long)]
    pub network_flow: Option<PathBuf>,
}

/// `gyrofuse flow`.
pub fn run(args: &FlowArgs) -> Result<(), CliError> {
    let started = std::time::Instant::now();
    let model = load_model(&args.model, args.threads)?;
    let load_time = started.elapsed();
    if args.network_flow.is_some() && !model.info().has_network_flow {
        return Err(CliError::Usage(format!(
            "--network-flow: {} has no network_flow output (exported before it existed; \
             export it again with python -m gyrofuse_py export)",
            args.model.display()
        )));
    }
    let pair = PairInput::load(&args.input, &args.frames, args.pair)?;
    let (out, gyro_time) = run_model(&model, &args.model, &pair, args.pair)?;
    let (w, h) = (out.width, out.height);
    write_file(&args.out, |f| flo::write(f, w, h, &out.flow))?;
    eprintln!("wrote {} ({w}×{h})", args.out.display());
    if let Some(path) = &args.homography_field {
        write_file(path, |f| flo::write(f, w, h, &out.homography_field))?;
        eprintln!("wrote {}", path.display());
    }
    if let (Some(path), Some(network_flow)) = (&args.network_flow, &out.network_flow) {
        write_file(path, |f| flo::write(f, w, h, network_flow))?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(png) = &args.png {
        let rgb = flow_colour::flow_to_rgb(&out.flow, w, h, None);
        write_png(png, w, h, 3, &rgb)?;
        eprintln!("wrote {}", png.display());
    }
    let t = out.timings;
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    eprintln!(
        "timings: model load {:.0} ms, gyro field {:.1} ms, preprocess {:.1} ms, network {:.1} ms ({} thread{}), postprocess {:.1} ms",
        ms(load_time),
        ms(gyro_time),
        ms(t.preprocess),
        ms(t.network),
        model.info().threads,
        if model.info().threads == 1 { "" } else { "s" },
        ms(t.postprocess)
    );
    println!(
        "homography {}→{} (frame {} pixels to frame {}):",
        args.pair,
        args.pair + 1,
        args.pair,
        args.pair + 1
    );
    println!("{}", format_homography(&out.homography));
    Ok(())
}
