//! The `gyrofuse synth` subcommand: arguments, the worker threads, the index.

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use gyrofuse_io::FileError;
use gyrofuse_io::profile::CameraProfile;
use gyrofuse_synth::dataset::{sample_name, write_index, write_sample};
use gyrofuse_synth::render::RenderOptions;
use gyrofuse_synth::sample::{SynthConfig, generate};
use gyrofuse_synth::scene::SceneRanges;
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
    /// Number of samples (pairs).
    #[arg(long, default_value_t = 10)]
    pub count: usize,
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
    /// Gyro rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub gyro_rate: f64,
    /// A perfect gyroscope: no noise, bias, drift, jitter or clock offset.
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
    config.render = RenderOptions { supersample: args.supersample, blur_samples: args.blur };
    if let Some(dir) = &args.textures {
        config.photos = Photo::load_dir(dir)?;
    }
    std::fs::create_dir_all(&args.out).map_err(|e| FileError::new(&args.out, e))?;

    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let entries = Mutex::new(vec![serde_json::Value::Null; args.count]);
    let first_error: Mutex<Option<CliError>> = Mutex::new(None);
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= args.count || first_error.lock().is_ok_and(|e| e.is_some()) {
                        break;
                    }
                    let category = args.categories[i % args.categories.len()];
                    let result = generate(&config, i, category)
                        .and_then(|sample| write_sample(&args.out, &sample).map(|()| sample))
                        .map_err(CliError::from);
                    match result {
                        Ok(sample) => {
                            if let Ok(mut e) = entries.lock() {
                                e[i] = serde_json::json!({
                                    "sample": sample_name(i),
                                    "category": category.name(),
                                    "split": args.split,
                                    "seed": sample.seed,
                                });
                            }
                            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                            progress(n, args.count, start);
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
    if let Some(e) = first_error.into_inner().ok().flatten() {
        return Err(e);
    }
    let entries = entries.into_inner().unwrap_or_default();
    write_index(&args.out, &entries)?;
    eprintln!(
        "\nwrote {} samples to {} in {:.1} s ({threads} threads)",
        args.count,
        args.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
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
