//! `gyrofuse`: the command-line tool. One module per subcommand in [`commands`]; the options
//! several share in [`args`]; every failure is a [`error::CliError`], printed by `main` with
//! its exit status.

#![forbid(unsafe_code)]

mod args;
mod commands;
mod error;
mod pair;

use clap::{Parser, Subcommand};

use crate::error::CliError;

/// gyrofuse: gyroscope-guided homography and optical flow (GyroFlow+) for phone cameras.
#[derive(Debug, Parser)]
#[command(name = "gyrofuse", version, about)]
struct Cli {
    /// What to do.
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
enum Command {
    /// Per-patch homographies of frame pairs N→N+1, as float64 (pairs, P, 9) .npy.
    Homographies(commands::homographies::HomographiesArgs),
    /// The dense gyro field of one frame pair as a Middlebury .flo (and a colour-wheel PNG).
    Field(commands::field::FieldArgs),
    /// Any supported log (plus a camera profile) as a gyrofuse recording.
    Convert(commands::convert::ConvertArgs),
    /// The whole pipeline on a rendered Dark pair with exact ground truth: gyro field, the embedded
    /// GyroFlow+ network, alignments, pictures and a report.
    Demo(commands::demo::DemoArgs),
    /// Renders a GHOF-like benchmark with exact ground truth (frames, gyro recording, flow).
    Synth(commands::synth::SynthArgs),
    /// Scores methods on a benchmark folder (AEPE, PCK, PME, camera-field error) or on a real
    /// recording (masked photometric error of frame a warped onto b); compares reports.
    Eval(commands::eval::EvalArgs),
    /// Writes each benchmark sample's gyro fields (forward and backward .flo) for training.
    GyroFields(commands::gyro_fields::GyroFieldsArgs),
    /// The GyroFlow+ network (ONNX, on tract) on one frame pair: fused flow (.flo) and homography.
    Flow(commands::flow::FlowArgs),
    /// Frame N+1 aligned onto frame N by gyro, homography or flow: pictures and PSNR.
    Align(commands::align::AlignArgs),
    /// How long tract takes for one network run, per operator kind and node.
    BenchNetwork(commands::bench_network::BenchNetworkArgs),
    /// The gyro time offset and rolling-shutter readout estimated from the frames (JSON; with
    /// --apply, a recording that declares them).
    Sync(commands::sync::SyncArgs),
}

fn run(command: Command) -> Result<(), CliError> {
    match command {
        Command::Homographies(args) => commands::homographies::run(&args),
        Command::Field(args) => commands::field::run(&args),
        Command::Convert(args) => commands::convert::run(&args),
        Command::Demo(args) => commands::demo::run(&args),
        Command::Synth(args) => commands::synth::run(&args),
        Command::Eval(args) => commands::eval::run(&args),
        Command::GyroFields(args) => commands::gyro_fields::run(&args),
        Command::Flow(args) => commands::flow::run(&args),
        Command::Align(args) => commands::align::run(&args),
        Command::BenchNetwork(args) => commands::bench_network::run(&args),
        Command::Sync(args) => commands::sync::run(&args),
    }
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse().command) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gyrofuse: error: {e}");
            e.exit_code()
        }
    }
}
