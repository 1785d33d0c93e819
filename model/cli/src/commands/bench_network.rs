//! `gyrofuse bench-network`: how long tract takes for one run of a model at its input size, and
//! where the time goes, per operator kind and per node (`gyrofuse_runtime::node_times`). The
//! network alone: no gyro field, no resizes (those are `cargo bench -p gyrofuse-runtime --bench
//! runtime`). Timing every node adds a little overhead per node; the total is measured around
//! the whole run.

use std::path::PathBuf;

use gyrofuse_runtime::node_times::profile;

use crate::error::CliError;
use crate::pair::{load_model, model_error};

/// `gyrofuse bench-network`.
#[derive(Debug, clap::Args)]
pub struct BenchNetworkArgs {
    /// ONNX models of the GyroFlow+ contract (e.g. model/weights/gyroflow-mobile-int8.onnx).
    #[arg(long, required = true, num_args = 1..)]
    pub model: Vec<PathBuf>,
    /// Thread counts to run each model with.
    #[arg(long, num_args = 1.., default_values_t = [1usize])]
    pub threads: Vec<usize>,
    /// Timed runs per model and thread count (after one warm-up run); medians are printed.
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Slowest nodes to list.
    #[arg(long, default_value_t = 12)]
    pub nodes: usize,
}

/// `gyrofuse bench-network`.
pub fn run(args: &BenchNetworkArgs) -> Result<(), CliError> {
    if args.runs == 0 {
        return Err(CliError::Usage("--runs must be at least 1".into()));
    }
    for path in &args.model {
        for &threads in &args.threads {
            let model = load_model(path, threads)?;
            let info = model.info().clone();
            eprintln!(
                "{}: {} runs on {} thread(s) ...",
                path.display(),
                args.runs + 1,
                info.threads
            );
            let p = profile(&model, args.runs).map_err(|e| model_error(path, e))?;
            let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
            println!(
                "\n{} ({:?}, {}×{}), {} thread(s): {:.1} ms per run (median of {})",
                path.display(),
                info.precision,
                info.input_width,
                info.input_height,
                info.threads,
                ms(p.total),
                args.runs
            );
            let summed: f64 = p.kinds.iter().map(|k| ms(k.time)).sum();
            println!("\n| operator | nodes | ms | share |\n|---|---:|---:|---:|");
            for k in &p.kinds {
                let share = if summed > 0.0 { 100.0 * ms(k.time) / summed } else { 0.0 };
                println!("| {} | {} | {:.1} | {share:.1} % |", k.op, k.nodes, ms(k.time));
            }
            println!("\n| slowest node | operator | ms |\n|---|---|---:|");
            for n in p.nodes.iter().take(args.nodes) {
                println!("| {} | {} | {:.1} |", n.name, n.op, ms(n.time));
            }
        }
    }
    Ok(())
}
