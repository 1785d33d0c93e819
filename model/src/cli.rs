//! The `gyrofuse` command line: argument parsing and one function per subcommand. Every error
//! names its cause; `main` prints it and exits non-zero.

use std::fmt;
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand, ValueEnum};
use gyrofuse_core::{
    FieldDirection, FieldMode, FieldSettings, HistoryConfig, Integrator, LandingRow, PatchAnchor, PatchLayout,
    RateModel,
};

use crate::logs::{self, LoadedLog};
use crate::profile::CameraProfile;
use crate::replay::Replay;
use crate::{flo, flow_png, npy};
use gyrofuse_core::log::{Format, FrameRecord};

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
    /// Any supported log (plus a camera profile) as a gyrofuse recording.
    Convert(ConvertArgs),
    /// The whole pipeline on a rendered Dark pair with exact ground truth: gyro field, the embedded
    /// GyroFlow+ network, alignments, pictures and a report.
    Demo(crate::demo::DemoArgs),
    /// Renders a GHOF-like benchmark with exact ground truth (frames, gyro recording, flow).
    Synth(crate::synth::command::SynthArgs),
    /// Scores methods on a benchmark folder (AEPE, PCK, PME, camera-field error) or on a real
    /// recording (masked photometric error of frame a warped onto b); compares reports.
    Eval(crate::eval::command::EvalArgs),
    /// Writes each benchmark sample's gyro fields (forward and backward .flo) for training.
    GyroFields(crate::gyro_fields::GyroFieldsArgs),
    /// The GyroFlow+ network (ONNX, on tract) on one frame pair: fused flow (.flo) and homography.
    #[cfg(feature = "runtime")]
    Flow(crate::flow_cmd::FlowArgs),
    /// Frame N+1 aligned onto frame N by gyro, homography or flow: pictures and PSNR.
    #[cfg(feature = "runtime")]
    Align(crate::align_cmd::AlignArgs),
    /// How long tract takes for one network run, per operator kind and node.
    #[cfg(feature = "runtime")]
    BenchNetwork(crate::bench_network_cmd::BenchNetworkArgs),
}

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
    /// Which row of the other frame a pixel is read at: the same row (the paper's field) or the
    /// row where it lands, solved per pixel (more accurate with a rolling shutter).
    #[arg(long, value_enum, default_value_t = LandingArg::SameRow)]
    pub landing: LandingArg,
    /// Output .flo.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write a colour-wheel picture of the field.
    #[arg(long)]
    pub png: Option<PathBuf>,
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
        Command::Convert(args) => convert(&args),
        Command::Demo(args) => crate::demo::run(&args),
        Command::Synth(args) => crate::synth::command::run(&args),
        Command::Eval(args) => crate::eval::command::run(&args),
        Command::GyroFields(args) => crate::gyro_fields::run(&args),
        #[cfg(feature = "runtime")]
        Command::Flow(args) => crate::flow_cmd::run(&args),
        #[cfg(feature = "runtime")]
        Command::Align(args) => crate::align_cmd::run(&args),
        #[cfg(feature = "runtime")]
        Command::BenchNetwork(args) => crate::bench_network_cmd::run(&args),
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
        Ok(FieldSettings { integrator, layout, mode, landing: LandingRow::SameRow })
    }

    fn history_config(&self) -> Result<HistoryConfig, CliError> {
        let ns = self.max_gap_ms * 1e6;
        if !(1.0..1e15).contains(&ns) {
            return Err(CliError::Arg(format!("--max-gap-ms must be positive, not {}", self.max_gap_ms)));
        }
        Ok(HistoryConfig { max_gap_ns: ns as i64, ..HistoryConfig::default() })
    }

    fn load(&self) -> Result<(Loaded, CameraProfile), CliError> {
        self.input.load()
    }
}

/// A log loaded with its frames in order.
pub struct Loaded {
    /// Everything read.
    pub log: LoadedLog,
    /// One record per frame number, in order.
    pub frames: Vec<FrameRecord>,
}

impl InputArgs {
    /// Loads the log and the camera: the profile given, else the log's own characteristics.
    pub fn load(&self) -> Result<(Loaded, CameraProfile), CliError> {
        let log = logs::load(&self.log, self.format).map_err(|e| CliError::Log(self.log.clone(), e.to_string()))?;
        report_rejections(&log);
        let frames = log.frames().map_err(|e| CliError::Log(self.log.clone(), e.to_string()))?;
        let profile = match &self.camera {
            // The log's own characteristics (a .gcsv's axis map and readout, say) override the
            // profile's.
            Some(path) => {
                let profile = CameraProfile::load(path).map_err(|e| CliError::Profile(path.clone(), e))?;
                if log.camera.is_empty() {
                    profile
                } else {
                    let mut records = profile.spec.to_records();
                    records.extend_from_slice(&log.camera);
                    crate::profile::CameraSpec::from_records(&records)
                        .and_then(|spec| {
                            CameraProfile::from_spec(format!("{} with the log's values", profile.name), spec)
                        })
                        .map_err(|e| CliError::Profile(path.clone(), e))?
                }
            }
            None if !log.camera.is_empty() => crate::profile::CameraSpec::from_records(&log.camera)
                .and_then(|spec| CameraProfile::from_spec("from the log".into(), spec))
                .map_err(|e| CliError::Profile(self.log.clone(), e))?,
            None => {
                return Err(CliError::Arg(format!(
                    "{} carries no camera characteristics: pass --camera <profile.toml>",
                    self.log.display()
                )));
            }
        };
        Ok((Loaded { log, frames }, profile))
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
    let (loaded, profile) = args.log.load()?;
    let mut replay = Replay::new(&loaded.log.gyro, &loaded.frames, profile, args.log.history_config()?)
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
    let landing = match args.landing {
        LandingArg::SameRow => LandingRow::SameRow,
        LandingArg::Solved => LandingRow::Solved,
    };
    let settings = FieldSettings { landing, ..args.log.settings(mode)? };
    let (loaded, profile) = args.log.load()?;
    let camera = profile.camera;
    let (w, h) = gyrofuse_core::level_size(&camera, args.level).map_err(CliError::Field)?;
    let mut replay = Replay::new(&loaded.log.gyro, &loaded.frames, profile, args.log.history_config()?)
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

fn convert(args: &ConvertArgs) -> Result<(), CliError> {
    let (loaded, profile) = args.input.load()?;
    let mut text = String::new();
    let fmt_err = |_| CliError::Arg("formatting the recording failed".into());
    gyrofuse_core::log::recording::write_header(&mut text).map_err(fmt_err)?;
    for (path, format) in &loaded.log.files {
        text.push_str(&format!(
            "# converted from {} ({}) by gyrofuse {}\n",
            path.display(),
            format.name(),
            env!("CARGO_PKG_VERSION")
        ));
    }
    text.push_str(&format!("# camera: {}\n", profile.name));
    let records = profile
        .spec
        .to_records()
        .into_iter()
        .map(gyrofuse_core::log::Record::Camera)
        .chain(loaded.frames.iter().map(|f| gyrofuse_core::log::Record::Frame(*f)))
        .chain(
            loaded
                .log
                .gyro
                .iter()
                .map(|s| gyrofuse_core::log::Record::Gyro(*s, gyrofuse_core::log::GyroKind::Calibrated)),
        )
        .chain(
            loaded
                .log
                .gyro_uncalibrated
                .iter()
                .map(|s| gyrofuse_core::log::Record::Gyro(*s, gyrofuse_core::log::GyroKind::Uncalibrated)),
        );
    for r in records {
        gyrofuse_core::log::recording::write_record(&mut text, &r).map_err(fmt_err)?;
    }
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
