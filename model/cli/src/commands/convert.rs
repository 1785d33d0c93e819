//! `gyrofuse convert`: any supported log, with its camera, as a gyrofuse recording
//! (docs/recording-format.md).

use std::path::PathBuf;

use gyrofuse_io::write_file;

use crate::args::InputArgs;
use crate::error::CliError;

/// `gyrofuse convert`.
#[derive(Debug, clap::Args)]
pub struct ConvertArgs {
    /// Log and camera options.
    #[command(flatten)]
    pub input: InputArgs,
    /// Output gyrofuse recording.
    #[arg(long)]
    pub out: PathBuf,
}

/// `gyrofuse convert`.
pub fn run(args: &ConvertArgs) -> Result<(), CliError> {
    let (loaded, profile) = args.input.load()?;
    let producer = format!("gyrofuse {}", env!("CARGO_PKG_VERSION"));
    let text = gyrofuse_io::input::recording_text(&loaded, &profile, &producer);
    write_file(&args.out, |w| std::io::Write::write_all(w, text.as_bytes()))?;
    eprintln!(
        "wrote {}: {} frames, {} gyro samples ({} uncalibrated), camera {}",
        args.out.display(),
        loaded.frames.len(),
        loaded.log.gyro.len(),
        loaded.log.gyro_uncalibrated.len(),
        profile.name
    );
    Ok(())
}
