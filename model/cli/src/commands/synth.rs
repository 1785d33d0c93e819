//! The `gyrofuse synth` subcommand: arguments, the worker threads, the index; pairs by default,
//! or with `--sequence N` sequences of N frames (`gyrofuse_synth::sequence`).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use gyrofuse_io::FileError;
use gyrofuse_io::profile::CameraProfile;
use gyrofuse_synth::dataset::{sample_name, write_index, write_sample};
use gyrofuse_synth::render::RenderOptions;
use gyrofuse_synth::sample::{SynthConfig, generate};
use gyrofuse_synth::scene::SceneRanges;
use gyrofuse_synth::sequence::{self, Sequence, SequenceConfig, TruthRanges};
use gyrofuse_synth::texture::Photo;
use gyrofuse_synth::weather::Category;

use crate::error::CliError;

/// The profile the benchmark uses unless `--camera` names another: the Mi CC9 Pro's.
const DEFAULT_PROFILE: &str = include_str!("../../../cameras/xiaomi-mi-cc9-pro.toml");

/// `gyrofuse synth`.
#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// Dataset folder (created; an existing index.json is replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of samples (pairs), or of sequences with --sequence.
    #[arg(long, default_value_t = 10)]
    pub count: usize,
    /// Write sequences of this many consecutive frames (≥ 2) instead of pairs, each with a drawn
    /// gyro time offset and readout that its recording does not declare.
    #[arg(long, value_name = "N")]
    pub sequence: Option<usize>,
    /// Sequences: the true gyro time offset is uniform in ± this, ms.
    #[arg(long, default_value_t = 10.0, requires = "sequence")]
    pub offset_range_ms: f64,
    /// Sequences: the true readout is the profile's × (1 + u), u uniform in ± this.
    #[arg(long, default_value_t = 0.2, requires = "sequence")]
    pub readout_range: f64,
    /// Sequences: the gyro rate is uniform in LO,HI Hz.
    #[arg(
        long,
        value_name = "LO,HI",
        value_delimiter = ',',
        default_value = "400,1000",
        requires = "sequence"
    )]
    pub gyro_rate_range: Vec<f64>,
    /// Sequences: a camera that does not move (movers still may), for testing that an estimator
    /// refuses.
    #[arg(long, requires = "sequence")]
    pub at_rest: bool,
    /// Frame rate, frames per second.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Categories, comma-separated (RE, Dark, Fog, Rain, Snow); sample i gets the
    /// (i mod n)-th, so every category gets count/n samples.
    #[arg(long, value_delimiter = ',', default_value = "RE,Dark,Fog,Rain,Snow")]
    pub categories: Vec<Category>,
    /// The dataset's seed: the same seed gives the same files.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Split name written into the index (train, val, test).
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Camera profile (TOML with stream intrinsics); default: the Mi CC9 Pro at 800×600.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Gyro rate, Hz (pairs; sequences draw theirs from --gyro-rate-range).
    #[arg(long, default_value_t = 1000.0, conflicts_with = "sequence")]
    pub gyro_rate: f64,
    /// A perfect gyroscope: no noise, bias, drift, jitter or clock offset (sequences keep their
    /// drawn time offset).
    #[arg(long)]
    pub ideal_gyro: bool,
    /// Rotation only: no camera translation.
    #[arg(long)]
    pub no_translation: bool,
    /// No independently moving objects.
    #[arg(long)]
    pub no_movers: bool,
    /// Motion blur: time samples per row over the exposure (1 = off).
    #[arg(long, default_value_t = 1)]
    pub blur: usize,
    /// Supersamples per pixel side.
    #[arg(long, default_value_t = 2)]
    pub supersample: usize,
    /// A folder of PNG/JPEG photographs to texture half of the surfaces with (e.g. the real
    /// recording's frames).
    #[arg(long)]
    pub textures: Option<PathBuf>,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `gyrofuse synth`.
pub fn run(args: &SynthArgs) -> Result<(), CliError> {
    if args.categories.is_empty() {
        return Err(CliError::Usage("--categories: name at least one category".into()));
    }
    if !(args.gyro_rate >= 1.0 && args.gyro_rate <= 10_000.0) {
        return Err(CliError::Usage(format!(
            "--gyro-rate {}: must be 1..=10000 Hz",
            args.gyro_rate
        )));
    }
    if args.blur == 0 || args.supersample == 0 || args.supersample > 8 || args.blur > 64 {
        return Err(CliError::Usage("--blur must be 1..=64 and --supersample 1..=8".into()));
    }
    let profile = match &args.camera {
        Some(path) => CameraProfile::load(path)
            .map_err(|e| CliError::Malformed { path: path.clone(), what: e.to_string() })?,
        None => CameraProfile::parse(DEFAULT_PROFILE).map_err(|e| CliError::Malformed {
            path: "embedded profile".into(),
            what: e.to_string(),
        })?,
    };
    let mut config = SynthConfig::new(profile, args.seed);
    config.camera()?;
    config.gyro_rate_hz = args.gyro_rate;
    config.ideal_gyro = args.ideal_gyro;
    config.translation = !args.no_translation;
    if args.no_movers {
        config.scene = SceneRanges::STATIC;
    }
    if !(args.fps >= 1.0 && args.fps <= 1000.0) {
        return Err(CliError::Usage(format!("--fps {}: must be 1..=1000", args.fps)));
    }
    config.frame_interval_ns = (1e9 / args.fps).round() as i64;
    config.render = RenderOptions { supersample: args.supersample, blur_samples: args.blur };
    if let Some(dir) = &args.textures {
        config.photos = Photo::load_dir(dir)?;
    }
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let start = Instant::now();
    let written = match args.sequence {
        Some(frames) => write_sequences(args, config, frames, threads)?,
        None => write_pairs(args, &config, threads)?,
    };
    eprintln!(
        "\nwrote {written} to {} in {:.1} s ({threads} threads)",
        args.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Renders and writes `args.count` pair samples and the index.
fn write_pairs(args: &SynthArgs, config: &SynthConfig, threads: usize) -> Result<String, CliError> {
    create_out(&args.out)?;
    let entries = Mutex::new(vec![serde_json::Value::Null; args.count]);
    run_jobs(threads, args.count, |i| {
        let category = args.categories[i % args.categories.len()];
        let sample = generate(config, i, category)?;
        write_sample(&args.out, &sample)?;
        if let Ok(mut e) = entries.lock() {
            e[i] = serde_json::json!({
                "sample": sample_name(i),
                "category": category.name(),
                "split": args.split,
                "seed": sample.seed,
            });
        }
        Ok(())
    })?;
    write_index(&args.out, &entries.into_inner().unwrap_or_default())?;
    Ok(format!("{} samples", args.count))
}

/// Draws `args.count` sequences of `frames` frames, writes their recordings, then renders their
/// frames and pairs on `threads` workers, and writes the index.
fn write_sequences(
    args: &SynthArgs,
    base: SynthConfig,
    frames: usize,
    threads: usize,
) -> Result<String, CliError> {
    let [lo, hi] = args.gyro_rate_range[..] else {
        return Err(CliError::Usage("--gyro-rate-range takes LO,HI".into()));
    };
    let ranges = TruthRanges {
        offset_ns: (args.offset_range_ms * 1e6).round() as i64,
        readout: args.readout_range,
        gyro_rate_hz: (lo, hi),
    };
    let usage = |e: sequence::SequenceConfigError| CliError::Usage(e.to_string());
    let config = SequenceConfig::new(base, frames, ranges, args.at_rest).map_err(usage)?;
    let sequences = (0..args.count)
        .map(|i| Sequence::draw(&config, i, args.categories[i % args.categories.len()]))
        .collect::<Result<Vec<Sequence>, _>>()?;
    create_out(&args.out)?;
    let mut parts = Vec::new();
    for s in &sequences {
        sequence::write_head(&args.out, s)?;
        parts.extend(s.parts().map(|part| (s, part)));
    }
    run_jobs(threads, parts.len(), |j| {
        let (s, part) = parts[j];
        Ok(sequence::write_part(&args.out, s, part)?)
    })?;
    let entries: Vec<serde_json::Value> =
        sequences.iter().map(|s| s.index_entry(&args.split)).collect();
    sequence::write_index(&args.out, &entries)?;
    Ok(format!("{} sequences of {frames} frames", args.count))
}

/// Creates the dataset folder.
fn create_out(out: &Path) -> Result<(), CliError> {
    Ok(std::fs::create_dir_all(out).map_err(|e| FileError::new(out, e))?)
}

/// Runs `job(0)`, …, `job(count − 1)` on `threads` workers with a progress line; the first
/// error stops the workers and is returned.
fn run_jobs(
    threads: usize,
    count: usize,
    job: impl Fn(usize) -> Result<(), CliError> + Sync,
) -> Result<(), CliError> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let first_error: Mutex<Option<CliError>> = Mutex::new(None);
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= count || first_error.lock().is_ok_and(|e| e.is_some()) {
                        break;
                    }
                    match job(i) {
                        Ok(()) => {
                            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                            progress(n, count, start);
                        }
                        Err(e) => {
                            if let Ok(mut slot) = first_error.lock() {
                                slot.get_or_insert(e);
                            }
                        }
                    }
                }
            });
        }
    });
    match first_error.into_inner().ok().flatten() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// One progress line on stderr, rewritten in place.
pub fn progress(done: usize, total: usize, start: Instant) {
    let width = 30;
    let filled = (done * width).checked_div(total).unwrap_or(width);
    let elapsed = start.elapsed().as_secs_f64();
    let eta = if done > 0 { elapsed / done as f64 * (total - done) as f64 } else { 0.0 };
    eprint!(
        "\r[{}{}] {done}/{total}  {elapsed:.0} s elapsed, ~{eta:.0} s left ",
        "#".repeat(filled),
        " ".repeat(width - filled)
    );
}
