//! The `gyrofuse` command line: argument parsing and one function per subcommand. Every error
//! names its cause; `main` prints it and exits non-zero.

use std::fmt;
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand, ValueEnum};
use gyrofuse_core::{
    FieldDirection, FieldMode, FieldSettings, HistoryConfig, Integrator, PatchAnchor, PatchLayout, RateModel,
};

use crate::hal_dump::{self, HalDump};
use crate::profile::CameraProfile;
use crate::replay::Replay;
use crate::{flo, flow_png, npy};

/// gyrofuse: gyroscope-guided homography and optical flow (GyroFlow+) for phone cameras.
#[derive(Debug, Parser)]
#[command(name = "gyrofuse", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Per-patch homographies of frame pairs N→N+1, as float64 (pairs, P, 9) .npy.
    Homographies(HomographiesArgs),
    /// The dense gyro field of one frame pair as a Middlebury .flo (and a colour-wheel PNG).
    Field(FieldArgs),
    /// The whole gyro-field pipeline on an embedded synthetic scene: fields, alignment, report.
    Demo(crate::demo::DemoArgs),
}

/// Options shared by every command that integrates a recorded log.
#[derive(Debug, clap::Args)]
pub struct LogArgs {
    /// The recorded log (the camera-HAL gyro dump `gyro_dump.txt`).
    #[arg(long)]
    pub log: PathBuf,
    /// Camera profile (TOML), e.g. model/cameras/xiaomi-mi-cc9-pro.toml.
    #[arg(long)]
    pub camera: PathBuf,
    /// Number of rolling-shutter row patches (1..=64).
    #[arg(long, default_value_t = 14)]
    pub patches: usize,
    /// Where a patch's rotation is taken: its band's first row (the authors'), its middle, or
    /// auto: the first row with `--integrator official` (the authors' pipeline), else the middle.
    #[arg(long, value_enum, default_value_t = AnchorArg::Auto)]
    pub anchor: AnchorArg,
    /// Rates → rotations: the authors' code, or the physical model (linear or zero-order-hold rates).
    #[arg(long, value_enum, default_value_t = IntegratorArg::Exact)]
    pub integrator: IntegratorArg,
    /// Spacing between gyro samples above which a pair is refused, ms.
    #[arg(long, default_value_t = 20.0)]
    pub max_gap_ms: f64,
}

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
    /// Forward (frame N into N+1), backward (from the inverse rotations) or the negated forward field.
    #[arg(long, value_enum, default_value_t = DirectionArg::Forward)]
    pub direction: DirectionArg,
    /// Output .flo.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a colour-wheel picture of the field.
    #[arg(long)]
    pub png: Option<PathBuf>,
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

/// A failed command.
#[derive(Debug)]
pub enum CliError {
    /// A file could not be read or written.
    Io(PathBuf, std::io::Error),
    /// The log is not in a supported format or is malformed.
    Log(PathBuf, String),
    /// The camera profile is unusable.
    Profile(PathBuf, crate::profile::ProfileError),
    /// An argument is out of range.
    Arg(String),
    /// A pair could not be computed.
    Replay(crate::replay::ReplayError),
    /// The core refused the field request.
    Field(gyrofuse_core::FieldError),
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io(p, e) => write!(f, "{}: {e}", p.display()),
            Self::Log(p, e) => write!(f, "{}: {e}", p.display()),
            Self::Profile(p, e) => write!(f, "{}: {e}", p.display()),
            Self::Arg(e) => f.write_str(e),
            Self::Replay(e) => write!(f, "{e}"),
            Self::Field(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for CliError {}

impl From<crate::replay::ReplayError> for CliError {
    fn from(e: crate::replay::ReplayError) -> Self {
        Self::Replay(e)
    }
}

/// Runs one parsed command.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Homographies(args) => homographies(&args),
        Command::Field(args) => field(&args),
        Command::Demo(args) => crate::demo::run(&args),
    }
}

impl LogArgs {
    fn settings(&self, mode: FieldMode) -> Result<FieldSettings, CliError> {
        let anchor = match (self.anchor, self.integrator) {
            (AnchorArg::Start, _) | (AnchorArg::Auto, IntegratorArg::Official) => PatchAnchor::BandStart,
            (AnchorArg::Center | AnchorArg::Auto, _) => PatchAnchor::BandCenter,
        };
        let layout = PatchLayout::new(self.patches, anchor).map_err(|e| CliError::Arg(format!("--patches: {e}")))?;
        let integrator = match self.integrator {
            IntegratorArg::Official => Integrator::Official,
            IntegratorArg::Exact => Integrator::Exact(RateModel::Linear),
            IntegratorArg::ExactZoh => Integrator::Exact(RateModel::ZeroOrderHold),
        };
        Ok(FieldSettings { integrator, layout, mode })
    }

    fn history_config(&self) -> Result<HistoryConfig, CliError> {
        let ns = self.max_gap_ms * 1e6;
        if !(1.0..1e15).contains(&ns) {
            return Err(CliError::Arg(format!("--max-gap-ms must be positive, not {}", self.max_gap_ms)));
        }
        Ok(HistoryConfig { max_gap_ns: ns as i64, ..HistoryConfig::default() })
    }

    fn load(&self) -> Result<(HalDump, CameraProfile), CliError> {
        let profile = CameraProfile::load(&self.camera).map_err(|e| CliError::Profile(self.camera.clone(), e))?;
        Ok((load_log(&self.log)?, profile))
    }
}

/// Reads and parses a log file.
pub fn load_log(path: &Path) -> Result<HalDump, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| CliError::Io(path.to_path_buf(), e))?;
    if !hal_dump::looks_like_hal_dump(&text) {
        return Err(CliError::Log(
            path.to_path_buf(),
            "not a camera-HAL gyro dump (lines starting `SOF` or `frameid:`)".into(),
        ));
    }
    hal_dump::parse(&text).map_err(|e| CliError::Log(path.to_path_buf(), e.to_string()))
}

/// Parses `A..B` (inclusive, A <= B).
pub fn parse_pairs(s: &str) -> Result<(u64, u64), CliError> {
    let bad = || CliError::Arg(format!("--pairs must be A..B with A <= B, not {s:?}"));
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let (a, b): (u64, u64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
    if a > b {
        return Err(bad());
    }
    Ok((a, b))
}

fn report_push_stats(replay: &Replay<'_>) {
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

fn homographies(args: &HomographiesArgs) -> Result<(), CliError> {
    let (first, last) = parse_pairs(&args.pairs)?;
    let settings = args.log.settings(FieldMode::Banded)?;
    let (dump, profile) = args.log.load()?;
    let mut replay = Replay::new(&dump.gyro, &dump.frames, profile, args.log.history_config()?)
        .map_err(|e| CliError::Arg(e.to_string()))?;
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

fn field(args: &FieldArgs) -> Result<(), CliError> {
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
    let settings = args.log.settings(mode)?;
    let (dump, profile) = args.log.load()?;
    let camera = profile.camera;
    let (w, h) = gyrofuse_core::level_size(&camera, args.level).map_err(CliError::Field)?;
    let mut replay = Replay::new(&dump.gyro, &dump.frames, profile, args.log.history_config()?)
        .map_err(|e| CliError::Arg(e.to_string()))?;
    let (fa, fb) = replay.prepare_pair(args.pair)?;
    let mut data = vec![0.0f32; 2 * w * h];
    gyrofuse_core::write_field(
        replay.history(),
        &camera,
        &settings,
        &fa,
        &fb,
        args.level,
        direction,
        &mut data,
        w,
        h,
        2 * w,
    )
    .map_err(|e| match e {
        gyrofuse_core::FieldError::Pair(error) => {
            CliError::Replay(crate::replay::ReplayError::Pair { a: args.pair, error })
        }
        other => CliError::Field(other),
    })?;
    report_push_stats(&replay);
    write_file(&args.out, |f| flo::write(f, w, h, &data))?;
    let longest = data.chunks_exact(2).map(|uv| uv[0].hypot(uv[1])).fold(0.0f32, f32::max);
    eprintln!("wrote {} ({w}×{h}, longest motion {longest:.3} px)", args.out.display());
    if let Some(png) = &args.png {
        let rgb = flow_png::flow_to_rgb(&data, w, h, None);
        flow_png::write_png(png, w, h, 3, &rgb).map_err(|e| CliError::Io(png.clone(), e))?;
        eprintln!("wrote {}", png.display());
    }
    Ok(())
}

/// Creates `path` and writes it through `f`, buffered.
pub fn write_file(
    path: &Path,
    f: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), CliError> {
    let io = |e| CliError::Io(path.to_path_buf(), e);
    let file = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::new(file);
    f(&mut w).map_err(io)?;
    std::io::Write::flush(&mut w).map_err(io)
}
