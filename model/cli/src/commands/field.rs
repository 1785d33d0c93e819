//! `gyrofuse field`: the dense gyro field of one frame pair as a Middlebury `.flo`, with an
//! optional colour-wheel picture.

use std::path::PathBuf;

use gyrofuse_core::{FieldDirection, FieldMode, FieldSettings, LandingRow};
use gyrofuse_io::image::write_png;
use gyrofuse_io::replay::Replay;
use gyrofuse_io::{flo, flow_colour, write_file};

use crate::args::{DirectionArg, LandingArg, LogArgs, ModeArg, report_push_stats};
use crate::error::CliError;

/// `gyrofuse field`.
#[derive(Debug, clap::Args)]
pub struct FieldArgs {
    /// Log, camera and integration options.
    #[command(flatten)]
    pub log: LogArgs,
    /// Frame pair N→N+1, N as numbered in the log.
    #[arg(long)]
    pub pair: u64,
    /// How rows between patches get their rotation.
    #[arg(long, value_enum, default_value_t = ModeArg::Slerp)]
    pub mode: ModeArg,
    /// Pyramid level: the field at 1/2^level of the stream size, in that level's pixels.
    #[arg(long, default_value_t = 0)]
    pub level: u32,
    /// Forward (frame N into N+1), backward (from the inverse rotations) or the negated forward
    /// field.
    #[arg(long, value_enum, default_value_t = DirectionArg::Forward)]
    pub direction: DirectionArg,
    /// Which row of the other frame a pixel is read at: the same row (the paper's field) or the
    /// row where it lands, solved per pixel (more accurate with a rolling shutter).
    #[arg(long, value_enum, default_value_t = LandingArg::SameRow)]
    pub landing: LandingArg,
    /// Output .flo.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a colour-wheel picture of the field.
    #[arg(long)]
    pub png: Option<PathBuf>,
}

/// `gyrofuse field`.
pub fn run(args: &FieldArgs) -> Result<(), CliError> {
    let mode = match args.mode {
        ModeArg::Banded => FieldMode::Banded,
        ModeArg::Slerp => FieldMode::Slerp,
        ModeArg::PerRow => FieldMode::PerRow,
    };
    let direction = match args.direction {
        DirectionArg::Forward => FieldDirection::Forward,
        DirectionArg::Backward => FieldDirection::Backward,
        DirectionArg::NegatedForward => FieldDirection::NegatedForward,
    };
    let landing = match args.landing {
        LandingArg::SameRow => LandingRow::SameRow,
        LandingArg::Solved => LandingRow::Solved,
    };
    let settings = FieldSettings { landing, ..args.log.settings(mode)? };
    let (loaded, profile) = args.log.load()?;
    let camera = profile.camera;
    let (w, h) = gyrofuse_core::level_size(&camera, args.level).map_err(CliError::Field)?;
    let mut replay =
        Replay::new(&loaded.log.gyro, &loaded.frames, profile, args.log.history_config()?)?;
    let data = replay
        .fields(args.pair, &settings, args.level, &[direction], (w, h))?
        .pop()
        .unwrap_or_default();
    report_push_stats(&replay);
    write_file(&args.out, |f| flo::write(f, w, h, &data))?;
    let longest = data.chunks_exact(2).map(|uv| uv[0].hypot(uv[1])).fold(0.0f32, f32::max);
    eprintln!("wrote {} ({w}×{h}, longest motion {longest:.3} px)", args.out.display());
    if let Some(png) = &args.png {
        let rgb = flow_colour::flow_to_rgb(&data, w, h, None);
        write_png(png, w, h, 3, &rgb)?;
        eprintln!("wrote {}", png.display());
    }
    Ok(())
}
