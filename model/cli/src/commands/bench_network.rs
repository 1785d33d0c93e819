//! `gyrofuse bench-network`: how long tract takes to load a model (parse, optimise, plan) and for
//! one run of it at its input size, where the run's time goes, per operator kind and per node
//! (`gyrofuse_runtime::node_times`), and the process's peak resident memory. The network alone:
//! no gyro field, no resizes (those are `cargo bench -p gyrofuse-runtime --bench runtime`).
//! Timing every node adds a little overhead per node; the total is measured around the whole
//! run.

use std::path::PathBuf;
use std::time::Instant;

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
            let started = Instant::now();
            let model = load_model(path, threads)?;
            let load = started.elapsed();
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
            println!(
                "load {:.0} ms (parse, optimise, plan); peak resident memory of the process so far: {}",
                ms(load),
                peak_resident_mib()
                    .map_or_else(|| "not known here".into(), |m| format!("{m:.0} MiB"))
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

/// The process's peak resident set size, MiB (`VmHWM` of `/proc/self/status`; `None` where
/// there is none, off Linux).
fn peak_resident_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 =
        line.trim_start_matches("VmHWM:").trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kib / 1024.0)
}
