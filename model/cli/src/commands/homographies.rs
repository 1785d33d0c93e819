//! `gyrofuse homographies`: the per-patch homographies of frame pairs as a float64 `.npy`.

use std::path::PathBuf;

use gyrofuse_core::FieldMode;
use gyrofuse_io::replay::Replay;
use gyrofuse_io::{npy, write_file};

use crate::args::{LogArgs, parse_pairs, report_push_stats};
use crate::error::CliError;

/// `gyrofuse homographies`.
#[derive(Debug, clap::Args)]
pub struct HomographiesArgs {
    /// Log, camera and integration options.
    #[command(flatten)]
    pub log: LogArgs,
    /// Frame pairs `A..B` (inclusive): pairs A→A+1 … B→B+1, frames numbered as in the log.
    #[arg(long)]
    pub pairs: String,
    /// Output .npy.
    #[arg(long)]
    pub out: PathBuf,
}

/// `gyrofuse homographies`.
pub fn run(args: &HomographiesArgs) -> Result<(), CliError> {
    let (first, last) = parse_pairs(&args.pairs)?;
    let settings = args.log.settings(FieldMode::Banded)?;
    let (loaded, profile) = args.log.load()?;
    let mut replay =
        Replay::new(&loaded.log.gyro, &loaded.frames, profile, args.log.history_config()?)?;
    let p = settings.layout.count();
    let mut data = Vec::with_capacity(((last - first + 1) as usize) * p * 9);
    for a in first..=last {
        let set = replay.homographies(a, &settings)?;
        set.homographies().for_each(|h| data.extend_from_slice(&h));
    }
    report_push_stats(&replay);
    let shape = [(last - first + 1) as usize, p, 9];
    write_file(&args.out, |w| npy::write_f64(w, &shape, &data))?;
    eprintln!("wrote {} ({}×{}×9 float64)", args.out.display(), shape[0], p);
    Ok(())
}
