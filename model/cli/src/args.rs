//! Options shared by the subcommands: where a log comes from, how it is integrated, and the
//! value enums of the field options.

use std::path::PathBuf;

use clap::ValueEnum;
use gyrofuse_core::log::Format;
use gyrofuse_core::{
    FieldMode, FieldSettings, HistoryConfig, Integrator, LandingRow, PatchAnchor, PatchLayout,
    RateModel,
};
use gyrofuse_io::input::Loaded;
use gyrofuse_io::logs::LoadedLog;
use gyrofuse_io::profile::CameraProfile;
use gyrofuse_io::replay::Replay;

use crate::error::CliError;

/// Where a log comes from and how to read it.
#[derive(Debug, clap::Args)]
pub struct InputArgs {
    /// The recorded log: HAL dump, gyro.txt (+ framestamp.txt), .gcsv, OpenCamera *_gyro.csv
    /// (+ *_timestamps.csv), binary sensor events or a gyrofuse recording.
    #[arg(long)]
    pub log: PathBuf,
    /// The log's format, when detection from its first bytes is not wanted: hal-dump, gyro-txt,
    /// framestamp-txt, gcsv, opencamera-gyro, opencamera-timestamps, sensor-events,
    /// gyrofuse-recording.
    #[arg(long, value_parser = parse_format)]
    pub format: Option<Format>,
    /// Camera profile (TOML), e.g. model/cameras/xiaomi-mi-cc9-pro.toml; needed unless the log
    /// carries the camera's characteristics (a gyrofuse recording does).
    #[arg(long)]
    pub camera: Option<PathBuf>,
}

fn parse_format(s: &str) -> Result<Format, String> {
    Format::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Format::ALL.iter().map(|f| f.name()).collect();
        format!("unknown format {s:?}; one of {}", names.join(", "))
    })
}

/// Options shared by every command that integrates a recorded log.
#[derive(Debug, clap::Args)]
pub struct LogArgs {
    /// Log and camera options.
    #[command(flatten)]
    pub input: InputArgs,
    /// Number of rolling-shutter row patches (1..=64).
    #[arg(long, default_value_t = 14)]
    pub patches: usize,
    /// Where a patch's rotation is taken: its band's first row (the authors'), its middle, or
    /// auto: the first row with `--integrator official` (the authors' pipeline), else the middle.
    #[arg(long, value_enum, default_value_t = AnchorArg::Auto)]
    pub anchor: AnchorArg,
    /// Rates → rotations: the authors' code, or the physical model (linear or zero-order-hold
    /// rates).
    #[arg(long, value_enum, default_value_t = IntegratorArg::Exact)]
    pub integrator: IntegratorArg,
    /// Spacing between gyro samples above which a pair is refused, ms.
    #[arg(long, default_value_t = 20.0)]
    pub max_gap_ms: f64,
}

/// `--landing`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LandingArg {
    /// Row y of frame a with row y of frame b (the paper).
    SameRow,
    /// The row where each pixel lands in the other frame.
    Solved,
}

/// `--integrator`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// The authors' released code, factor for factor.
    Official,
    /// Physical order, linear rate model (default).
    Exact,
    /// Physical order, zero-order-hold rates.
    ExactZoh,
}

/// `--anchor`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum AnchorArg {
    /// `start` with the official integrator, `center` with the others.
    Auto,
    /// The band's first row.
    Start,
    /// The band's middle row.
    Center,
}

/// `--mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// One homography per band.
    Banded,
    /// SLERP between patches.
    Slerp,
    /// Every row at its own time.
    PerRow,
}

/// `--direction`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DirectionArg {
    /// Frame N's pixels into frame N+1.
    Forward,
    /// Frame N+1's pixels into frame N.
    Backward,
    /// Minus the forward field.
    NegatedForward,
}

impl LogArgs {
    pub fn settings(&self, mode: FieldMode) -> Result<FieldSettings, CliError> {
        let anchor = match (self.anchor, self.integrator) {
            (AnchorArg::Start, _) | (AnchorArg::Auto, IntegratorArg::Official) => {
                PatchAnchor::BandStart
            }
            (AnchorArg::Center | AnchorArg::Auto, _) => PatchAnchor::BandCenter,
        };
        let layout = PatchLayout::new(self.patches, anchor)
            .map_err(|e| CliError::Usage(format!("--patches: {e}")))?;
        let integrator = match self.integrator {
            IntegratorArg::Official => Integrator::Official,
            IntegratorArg::Exact => Integrator::Exact(RateModel::Linear),
            IntegratorArg::ExactZoh => Integrator::Exact(RateModel::ZeroOrderHold),
        };
        Ok(FieldSettings { integrator, layout, mode, landing: LandingRow::SameRow })
    }

    pub fn history_config(&self) -> Result<HistoryConfig, CliError> {
        let ns = self.max_gap_ms * 1e6;
        if !(1.0..1e15).contains(&ns) {
            return Err(CliError::Usage(format!(
                "--max-gap-ms must be positive, not {}",
                self.max_gap_ms
            )));
        }
        Ok(HistoryConfig { max_gap_ns: ns as i64, ..HistoryConfig::default() })
    }

    pub fn load(&self) -> Result<(Loaded, CameraProfile), CliError> {
        self.input.load()
    }
}

impl InputArgs {
    /// Loads the log and the camera: the profile given, with the log's own characteristics
    /// overriding it, else the log's characteristics; reports rejected lines on stderr.
    pub fn load(&self) -> Result<(Loaded, CameraProfile), CliError> {
        let (loaded, profile) =
            gyrofuse_io::input::load(&self.log, self.format, self.camera.as_deref())?;
        report_rejections(&loaded.log);
        Ok((loaded, profile))
    }
}

/// Prints how many lines were rejected and the first few of them.
fn report_rejections(log: &LoadedLog) {
    if log.errors.is_empty() {
        return;
    }
    eprintln!("log: {} lines or records rejected; the first ones:", log.errors.len());
    for (path, e) in log.errors.iter().take(5) {
        eprintln!("  {}: {e}", path.display());
    }
}

/// Parses `A..B` (inclusive, A <= B).
pub fn parse_pairs(s: &str) -> Result<(u64, u64), CliError> {
    let bad = || CliError::Usage(format!("--pairs must be A..B with A <= B, not {s:?}"));
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let (a, b): (u64, u64) =
        (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
    if a > b {
        return Err(bad());
    }
    Ok((a, b))
}

/// Prints the replay's push counters and its first rejected sample.
pub fn report_push_stats(replay: &Replay<'_>) {
    let s = replay.stats();
    eprintln!(
        "gyro: {} accepted, {} duplicates dropped, {} rejected, {} gaps over the limit (longest spacing {:.1} ms)",
        s.accepted,
        s.duplicates,
        s.rejected,
        s.gaps,
        s.longest_spacing_ns as f64 / 1e6
    );
    if let Some(r) = &replay.first_rejection {
        eprintln!("gyro: first rejected sample: {r}");
    }
}
