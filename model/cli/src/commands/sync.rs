//! `gyrofuse sync`: the gyro time offset and rolling-shutter readout of a recorded log,
//! estimated from its frames (docs/sync.md), written as JSON and, with `--apply`, declared in
//! a gyrofuse recording that every other command then uses.

use std::path::PathBuf;
use std::time::Instant;

use gyrofuse_core::{SyncConfig, SyncEstimate, TrackerConfig};
use gyrofuse_io::image::frame_files;
use gyrofuse_io::sync::{SyncRun, apply, sync_recording};
use gyrofuse_io::write_file;

use crate::args::{InputArgs, parse_pairs};
use crate::error::CliError;

/// `gyrofuse sync`.
#[derive(Debug, clap::Args)]
pub struct SyncArgs {
    /// Log and camera options.
    #[command(flatten)]
    pub input: InputArgs,
    /// Folder of the frames, each named with its frame number last (RE_frame-100.jpg).
    #[arg(long)]
    pub frames: PathBuf,
    /// Frame pairs A..B (A→A+1 … B→B+1), numbered as in the log; default: every pair whose two
    /// frames are in the folder, from the first.
    #[arg(long)]
    pub pairs: Option<String>,
    /// The estimate as JSON.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the log as a gyrofuse recording with the estimate declared (the camera's
    /// offset, every frame's rolling-shutter skew).
    #[arg(long)]
    pub apply: Option<PathBuf>,
    /// Also write the tracker's matches of every pair as JSON (docs/sync.md): to check them
    /// against a ground truth or to feed them back through the C ABI.
    #[arg(long)]
    pub matches: Option<PathBuf>,
    /// Half-width of the offset search around the declared offset, ms.
    #[arg(long, default_value_t = 50.0)]
    pub range_ms: f64,
    /// Keep the declared readout; estimate the offset only.
    #[arg(long)]
    pub keep_readout: bool,
    /// Estimate a constant gyro bias too.
    #[arg(long)]
    pub bias: bool,
    /// The camera also travels: estimate one direction of travel for the window and measure
    /// each match across its epipolar line (docs/sync.md).
    #[arg(long)]
    pub translation: bool,
    /// Scale of the robust (Cauchy) loss on each match's transfer error, px.
    #[arg(long, default_value_t = SyncConfig::default().robust_scale_px)]
    pub robust_px: f64,
}

/// `gyrofuse sync`.
pub fn run(args: &SyncArgs) -> Result<(), CliError> {
    let given_pairs = args.pairs.as_deref().map(parse_pairs).transpose()?;
    let range_ns = args.range_ms * 1e6;
    if !(0.0..=1e9).contains(&range_ns) {
        return Err(CliError::Usage(format!(
            "--range-ms must be in 0..=1000, not {}",
            args.range_ms
        )));
    }
    let config = SyncConfig {
        search_range_ns: range_ns.round() as i64,
        estimate_readout: !args.keep_readout,
        estimate_bias: args.bias,
        estimate_translation: args.translation,
        robust_scale_px: args.robust_px,
        ..SyncConfig::default()
    };
    config.validate().map_err(|e| CliError::Usage(e.to_string()))?;
    let (mut loaded, profile) = args.input.load()?;
    let files = frame_files(&args.frames)?;
    let pairs = match given_pairs {
        Some(p) => p,
        None => every_pair(&files).ok_or_else(|| {
            CliError::Usage(format!("{}: no two consecutive frames", args.frames.display()))
        })?,
    };
    let started = Instant::now();
    let run = sync_recording(&loaded, &profile, &files, pairs, &TrackerConfig::default(), config)
        .map_err(|e| CliError::Incomplete(e.to_string()))?;
    let seconds = started.elapsed().as_secs_f64();
    let json = report(&run, pairs, seconds);
    let text = serde_json::to_string_pretty(&json).unwrap_or_default() + "\n";
    write_file(&args.out, |f| std::io::Write::write_all(f, text.as_bytes()))?;
    if let Some(path) = &args.matches {
        let text = serde_json::to_string(&matches_json(&run)).unwrap_or_default() + "\n";
        write_file(path, |f| std::io::Write::write_all(f, text.as_bytes()))?;
    }
    let tracked: usize = run.pairs.iter().map(|p| p.matches.len()).sum();
    eprintln!(
        "sync: {} pairs ({}..{}), {tracked} matches tracked, {seconds:.1} s; wrote {}",
        run.pairs.len(),
        pairs.0,
        pairs.1,
        args.out.display()
    );
    let estimate = run.estimate.map_err(|e| CliError::Incomplete(format!("sync refused: {e}")))?;
    eprintln!(
        "sync: offset {:.3} ms ± {:.3} (declared {:.3}), readout {:.3} ms ± {:.3} (declared {:.3})",
        estimate.gyro_time_offset_ns as f64 * 1e-6,
        estimate.offset_std_ns * 1e-6,
        run.declared_offset_ns as f64 * 1e-6,
        estimate.readout_ns as f64 * 1e-6,
        estimate.readout_std_ns * 1e-6,
        run.declared_readout_ns as f64 * 1e-6,
    );
    if let Some(path) = &args.apply {
        let synced = apply(&mut loaded, &profile, &estimate)
            .map_err(|e| CliError::Incomplete(e.to_string()))?;
        let producer = format!("gyrofuse {} sync", env!("CARGO_PKG_VERSION"));
        let text = gyrofuse_io::input::recording_text(&loaded, &synced, &producer);
        write_file(path, |f| std::io::Write::write_all(f, text.as_bytes()))?;
        eprintln!("wrote {} with the estimate declared", path.display());
    }
    Ok(())
}

/// The first run of consecutive frame numbers in the folder, as pairs `A..B`.
fn every_pair(files: &std::collections::BTreeMap<u64, PathBuf>) -> Option<(u64, u64)> {
    let first = *files.keys().find(|n| files.contains_key(&(**n + 1)))?;
    let mut last = first;
    while files.contains_key(&(last + 2)) {
        last += 1;
    }
    Some((first, last))
}

/// The estimate (or the refusal) as `gyrofuse sync --out` writes it (docs/sync.md).
pub fn report(run: &SyncRun, pairs: (u64, u64), seconds: f64) -> serde_json::Value {
    let pairs_json: Vec<serde_json::Value> = run
        .pairs
        .iter()
        .map(|p| serde_json::json!({"a": p.a, "matches": p.matches.len(), "kept": p.kept}))
        .collect();
    let mut json = serde_json::json!({
        "format": "gyrofuse-sync",
        "version": 1,
        "pairs": format!("{}..{}", pairs.0, pairs.1),
        "declared_time_offset_ns": run.declared_offset_ns,
        "declared_readout_ns": run.declared_readout_ns,
        "seconds": (seconds * 1000.0).round() / 1000.0,
        "per_pair": pairs_json,
    });
    match &run.estimate {
        Ok(e) => merge(&mut json, estimate_json(e)),
        Err(e) => merge(&mut json, serde_json::json!({"refused": e.to_string()})),
    }
    json
}

/// Every pair's matches as `gyrofuse sync --matches` writes them (docs/sync.md).
pub fn matches_json(run: &SyncRun) -> serde_json::Value {
    let pairs: Vec<serde_json::Value> = run
        .pairs
        .iter()
        .map(|p| {
            let points: Vec<[f32; 4]> =
                p.matches.iter().map(|m| [m.a[0], m.a[1], m.b[0], m.b[1]]).collect();
            serde_json::json!({"a": p.a, "matches": points})
        })
        .collect();
    serde_json::json!({"format": "gyrofuse-sync-matches", "version": 1, "pairs": pairs})
}

/// The fields of an estimate (docs/sync.md).
pub fn estimate_json(e: &SyncEstimate) -> serde_json::Value {
    serde_json::json!({
        "gyro_time_offset_ns": e.gyro_time_offset_ns,
        "readout_ns": e.readout_ns,
        "offset_std_ns": e.offset_std_ns.round(),
        "readout_std_ns": e.readout_std_ns.round(),
        "pairs_used": e.pairs_used,
        "pairs_uncovered": e.pairs_uncovered,
        "points_used": e.points_used,
        "inlier_fraction": e.inlier_fraction,
        "inlier_rms_px": e.inlier_rms_px,
        "sensitivity_px_per_ms": e.sensitivity_px_per_ms,
        "gyro_bias_rad_s": e.gyro_bias_rad_s,
    })
}

fn merge(into: &mut serde_json::Value, from: serde_json::Value) {
    if let (Some(a), serde_json::Value::Object(b)) = (into.as_object_mut(), from) {
        a.extend(b);
    }
}
