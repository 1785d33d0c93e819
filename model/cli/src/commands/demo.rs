//! `gyrofuse demo`: the whole pipeline on an embedded default, no download, no arguments.
//!
//! 1. A pair of the synthetic benchmark (`gyrofuse synth`'s renderer, sample 0 of `--seed`, the
//!    Mi CC9 profile shipped in `model/cameras/`, category `--category`: Dark by default) with
//!    its exact ground truth, and the gyro sampled from the same hand-shake trajectory (noise,
//!    bias, jitter and a clock offset) into a gyrofuse recording. The sample is written in the
//!    benchmark's folder format (`sample_00000/`, `index.json`), so that `gyrofuse align`,
//!    `flow` and `eval` can be run on it afterwards.
//! 2. The gyro field of `gyrofuse-core` from the recording's gyro samples (as `gyrofuse eval`
//!    computes it), in the network's gyro mode.
//! 3. The GyroFlow+ network on tract, the int8 mobile
//!    model embedded in the binary (or `--model`): fused flow, fusion map, homography field and
//!    the fitted 3×3 homography.
//! 4. Frame b aligned onto frame a's grid by nothing, the gyro field (the core's warp), the
//!    homography, the fused flow and the ground truth (`gyrofuse_eval::align`, as `gyrofuse
//!    align`),
//!    the PSNR of each, and the end-point error of every field against the ground truth
//!    (`gyrofuse_eval::metrics`, as `gyrofuse eval`).
//!
//! Pictures and `report.md` go to `--out`; a summary goes to stdout, progress to stderr.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use gyrofuse_core::{FieldDirection, FieldMode, FieldSettings};

use gyrofuse_eval::align::{Alignment, gyro_warp, remap, score, write_pictures};
use gyrofuse_eval::methods::SampleRecording;
use gyrofuse_eval::metrics::{
    FlowScores, flow_scores, format_homography, homography_field, mean_epe,
};
use gyrofuse_io::image::write_png;
use gyrofuse_io::profile::CameraProfile;
use gyrofuse_io::{FileError, flo, flow_colour, write_file};
use gyrofuse_runtime::{FlowModel, Options, Precision};
use gyrofuse_synth::dataset::{sample_name, write_index, write_sample};
use gyrofuse_synth::sample::{Sample, SynthConfig, generate};
use gyrofuse_synth::weather::Category;

use crate::error::CliError;
use crate::pair::load_model;

const PROFILE: &str = include_str!("../../../cameras/xiaomi-mi-cc9-pro.toml");
/// The network a phone ships: the trained mobile GyroFlow+ quantised to int8.
const MODEL: &[u8] = include_bytes!("../../../weights/gyroflow-mobile-int8.onnx");
const MODEL_NAME: &str = "gyroflow-mobile-int8.onnx";
/// Pixels this close to the border are left out of the PSNR (`gyrofuse align`'s default).
const MARGIN: usize = 16;

/// `gyrofuse demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Folder for the pictures and the report (created if missing; files in it are replaced).
    #[arg(long, default_value = "gyrofuse-demo")]
    pub out: PathBuf,
    /// Category of the rendered pair: Dark or Fog (where images fail and the gyro does not);
    /// RE, Rain and Snow render too.
    #[arg(long, default_value = "Dark")]
    pub category: Category,
    /// Seed of the scene, the hand-shake trajectory, the weather and the gyro's errors (the
    /// default, 2, gives a Dark pair with an independently moving object the gyro cannot see).
    #[arg(long, default_value_t = 2)]
    pub seed: u64,
    /// The network: an ONNX file of gyrofuse_py.training.export's contract (default: the embedded
    /// int8 mobile model, model/weights/gyroflow-mobile-int8.onnx).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Threads of the network's runtime (default: 2, or the cores there are if fewer; 0: every
    /// core).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// What the network gave, at the frame size.
struct Fused {
    /// Which model, its precision, input size and threads.
    description: String,
    flow: Vec<f32>,
    fusion_map: Vec<f32>,
    homography_field: Vec<f32>,
    homography: [f64; 9],
    load: Duration,
    preprocess: Duration,
    network: Duration,
    postprocess: Duration,
}

/// Progress on stderr: one line per step, then its time.
struct Progress {
    steps: usize,
    done: usize,
    started: Instant,
}

impl Progress {
    fn begin(&mut self, what: &str) {
        self.done += 1;
        self.started = Instant::now();
        eprintln!("[{}/{}] {what}…", self.done, self.steps);
    }

    fn end(&self) -> Duration {
        let spent = self.started.elapsed();
        eprintln!("      done in {:.2} s", spent.as_secs_f64());
        spent
    }
}

/// Runs the demo and writes its folder.
pub fn run(args: &DemoArgs) -> Result<(), CliError> {
    let mut progress = Progress { steps: 5, done: 0, started: Instant::now() };
    std::fs::create_dir_all(&args.out).map_err(|e| FileError::new(&args.out, e))?;
    // The shipped profile parses: gyrofuse-io's tests parse the same file.
    let profile = CameraProfile::parse(PROFILE).map_err(|e| CliError::Malformed {
        path: "embedded profile".into(),
        what: e.to_string(),
    })?;
    let config = SynthConfig::new(profile, args.seed);
    let (w, h) = (config.profile.spec.width as usize, config.profile.spec.height as usize);

    let (model, description, load_time) = {
        progress.begin("loading and optimising the network");
        let (model, description) = load_network(args)?;
        (model, description, progress.end())
    };
    let settings = model.field_settings();

    progress.begin(&format!(
        "rendering a {} pair ({w}×{h}, rolling shutter, {}×{} supersampling) with its ground truth and gyro",
        args.category, config.render.supersample, config.render.supersample
    ));
    let sample = generate(&config, 0, args.category)?;
    write_sample(&args.out, &sample)?;
    let entry = serde_json::json!({
        "sample": sample_name(0),
        "category": args.category.name(),
        "split": "test",
        "seed": sample.seed,
    });
    write_index(&args.out, &[entry])?;
    let render_time = progress.end();
    let [frame_a, frame_b] = &sample.frames;
    let truth = &sample.truth;

    progress.begin(&format!(
        "gyro field ({}) from the recording's gyro samples",
        mode_name(settings.mode)
    ));
    let recording_path = args.out.join(sample_name(0)).join("recording.txt");
    let recording = SampleRecording::load(&recording_path)?;
    let t0 = Instant::now();
    let gyro = recording.fields(settings, &[FieldDirection::Forward], w, h)?.remove(0);
    let gyro_time = t0.elapsed();
    progress.end();

    let fused = {
        use gyrofuse_runtime::RgbView;
        progress.begin("GyroFlow+ network (fused flow, fusion map, homography)");
        let named = |error| CliError::Model { path: description.clone().into(), error };
        let a = RgbView::new(frame_a, w, h).map_err(named)?;
        let b = RgbView::new(frame_b, w, h).map_err(named)?;
        let out = model.run(a, b, &gyro).map_err(named)?;
        progress.end();
        Some(Fused {
            description,
            flow: out.flow,
            fusion_map: out.fusion_map,
            homography_field: out.homography_field,
            homography: out.homography,
            load: load_time,
            preprocess: out.timings.preprocess,
            network: out.timings.network,
            postprocess: out.timings.postprocess,
        })
    };

    progress.begin("alignments, scores and pictures");
    // The ground truth's invalid pixels (occluded, out of view) as NaN: black in its pictures
    // and outside its alignment's score.
    let truth_nan: Vec<f32> = truth
        .flow
        .chunks_exact(2)
        .zip(&truth.valid)
        .flat_map(|(uv, v)| if *v { [uv[0], uv[1]] } else { [f32::NAN; 2] })
        .collect();
    let h3 = fused.as_ref().map(|f| f.homography).filter(|h| h.iter().all(|v| v.is_finite()));
    let h3_field = h3.map(|hm| homography_field(&hm, w, h));
    let zero = vec![0.0f32; 2 * w * h];
    let mut alignments = vec![score("none", frame_a, w, h, frame_b.clone(), &zero, MARGIN)];
    let mut replay = recording.replay()?;
    let gyro_aligned = gyro_warp(&mut replay, recording.first(), settings, frame_b, w, h)?;
    alignments.push(score("gyro", frame_a, w, h, gyro_aligned, &gyro, MARGIN));
    if let Some(field) = &h3_field {
        alignments.push(score(
            "homography",
            frame_a,
            w,
            h,
            remap(frame_b, w, h, field),
            field,
            MARGIN,
        ));
    }
    if let Some(f) = &fused {
        alignments.push(score(
            "flow",
            frame_a,
            w,
            h,
            remap(frame_b, w, h, &f.flow),
            &f.flow,
            MARGIN,
        ));
    }
    alignments.push(score(
        "truth",
        frame_a,
        w,
        h,
        remap(frame_b, w, h, &truth_nan),
        &truth_nan,
        MARGIN,
    ));

    let mut fields: Vec<(String, &[f32])> = vec![
        ("identity (zero flow)".into(), &zero),
        (format!("gyro field ({})", mode_name(settings.mode)), &gyro),
    ];
    if let Some(f) = &fused {
        fields.push(("fused flow".into(), &f.flow));
        fields.push(("homography field".into(), &f.homography_field));
    }
    if let Some(field) = &h3_field {
        fields.push(("homography (3×3)".into(), field));
    }
    let epe: Vec<(String, Option<FlowScores>, Option<f64>)> = fields
        .iter()
        .map(|(name, f)| {
            (
                name.clone(),
                flow_scores(f, &truth.flow, &truth.valid),
                mean_epe(f, &truth.camera_flow, &truth.camera_valid),
            )
        })
        .collect();

    let out = &args.out;
    let png = |name: &str, channels: usize, data: &[u8]| {
        let path = out.join(name);
        write_png(&path, w, h, channels, data)
    };
    png("frame-a.png", 3, frame_a)?;
    png("frame-b.png", 3, frame_b)?;
    // One colour scale for every field: the longest vector of any of them.
    let mut drawn: Vec<(&str, &[f32])> =
        vec![("flow-truth.png", &truth_nan), ("flow-gyro.png", &gyro)];
    if let Some(f) = &fused {
        drawn.push(("flow-fused.png", &f.flow));
        drawn.push(("flow-homography.png", &f.homography_field));
    }
    let scale = drawn
        .iter()
        .flat_map(|(_, f)| f.chunks_exact(2).map(|uv| uv[0].hypot(uv[1])))
        .filter(|l| l.is_finite())
        .fold(0.0f32, f32::max);
    for (name, f) in &drawn {
        png(name, 3, &flow_colour::flow_to_rgb(f, w, h, Some(scale)))?;
    }
    write_file(&out.join("flow-gyro.flo"), |file| flo::write(file, w, h, &gyro))?;
    if let Some(f) = &fused {
        write_file(&out.join("flow-fused.flo"), |file| flo::write(file, w, h, &f.flow))?;
        let map: Vec<u8> =
            f.fusion_map.iter().map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8).collect();
        png("fusion-map.png", 1, &map)?;
    }
    for a in &alignments {
        write_pictures(out, frame_a, w, h, a)?;
    }
    progress.end();

    let report = Report {
        args,
        sample: &sample,
        settings,
        fused: fused.as_ref(),
        alignments: &alignments,
        epe: &epe,
        scale,
        render: render_time,
        gyro: gyro_time,
    };
    let text = report.markdown();
    write_file(&out.join("report.md"), |f| std::io::Write::write_all(f, text.as_bytes()))?;
    print!("{}", report.summary());
    println!("wrote {} (report.md and the pictures it lists)", out.display());
    Ok(())
}

fn mode_name(mode: FieldMode) -> &'static str {
    match mode {
        FieldMode::Banded => "banded",
        FieldMode::Slerp => "slerp",
        FieldMode::PerRow => "per-row",
    }
}

/// The embedded model or `--model`, with `--threads`, and a line saying which it is.
fn load_network(args: &DemoArgs) -> Result<(FlowModel, String), CliError> {
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get().min(2)));
    let options = Options { threads };
    let (model, source) = match &args.model {
        Some(path) => (load_model(path, threads)?, path.display().to_string()),
        None => (
            FlowModel::from_bytes(MODEL, &options).map_err(|error| CliError::Model {
                path: format!("the embedded {MODEL_NAME}").into(),
                error,
            })?,
            format!("{MODEL_NAME} (embedded, {:.1} MB)", MODEL.len() as f64 / 1e6),
        ),
    };
    let info = model.info();
    let precision = match info.precision {
        Precision::F32 => "f32",
        Precision::Int8 => "int8",
    };
    let description = format!(
        "{source}: {precision} weights, input {}×{}, gyro mode {}, {} thread{}",
        info.input_width,
        info.input_height,
        mode_name(info.gyro_mode),
        info.threads,
        if info.threads == 1 { "" } else { "s" }
    );
    Ok((model, description))
}

/// Everything the report says.
struct Report<'a> {
    args: &'a DemoArgs,
    sample: &'a Sample,
    settings: FieldSettings,
    fused: Option<&'a Fused>,
    alignments: &'a [Alignment],
    epe: &'a [(String, Option<FlowScores>, Option<f64>)],
    scale: f32,
    render: Duration,
    gyro: Duration,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn number(v: Option<f64>, digits: usize) -> String {
    v.filter(|v| !v.is_nan()).map_or_else(|| "–".into(), |v| format!("{v:.digits$}"))
}

impl Report<'_> {
    fn rendered(&self) -> String {
        let m = &self.sample.meta;
        let t = &self.sample.truth;
        let f = |key: &str| m[key].as_f64().unwrap_or(f64::NAN);
        let g = |key: &str| m["gyro"][key].as_f64().unwrap_or(f64::NAN);
        format!(
            "a {} pair of the synthetic benchmark (`gyrofuse synth` sample 0 of seed {}), {}×{}, camera {}, \
             rolling shutter {:.1} ms, exposure {:.1} ms, {} surfaces of which {} move ({:.1} % of frame a), \
             the hand shaking with translation; weather {}. Gyro {:.0} Hz from the same trajectory with \
             noise {:.4} rad/s, a bias, jitter {:.0} µs and a clock offset {:.2} ms the recording does not know. \
             Ground truth valid on {:.1} % of frame a.",
            self.sample.category,
            self.args.seed,
            t.width,
            t.height,
            m["camera"].as_str().unwrap_or("?"),
            f("rolling_shutter_skew_ns") / 1e6,
            f("exposure_ns") / 1e6,
            m["surfaces"],
            m["moving_surfaces"],
            100.0 * f("moving_fraction"),
            short_numbers(m["weather"].as_str().unwrap_or("?")),
            g("rate_hz"),
            g("noise_rad_s"),
            g("jitter_ns") / 1e3,
            (g("time_offset_ns") - g("declared_time_offset_ns")) / 1e6,
            100.0 * f("valid_fraction"),
        )
    }

    fn markdown(&self) -> String {
        let mut r = String::new();
        let _ = writeln!(r, "# gyrofuse demo\n");
        let _ = writeln!(r, "Rendered: {}\n", self.rendered());
        let _ = writeln!(
            r,
            "Gyro field: `gyrofuse-core`, {} mode, from the recording's gyro samples.\n",
            mode_name(self.settings.mode)
        );
        match self.fused {
            Some(f) => {
                let _ = writeln!(r, "Network: {}.\n", f.description);
                let _ = writeln!(
                    r,
                    "## Homography\n\nFitted to the network's homography field (frame a pixels to frame b, h33 = 1):\n"
                );
                let _ = writeln!(r, "```\n{}\n```\n", format_homography(&f.homography));
            }
            None => {
                let _ = writeln!(
                    r,
                    "Network: not run (gyrofuse built without the `runtime` feature).\n"
                );
            }
        }
        let _ = writeln!(r, "## Flow against the ground truth\n");
        let _ = writeln!(
            r,
            "| field | AEPE (px) | PCK-1px | PCK-5px | camera-motion EPE (px) |\n|---|---|---|---|---|"
        );
        for (name, s, cam) in self.epe {
            let _ = writeln!(
                r,
                "| {name} | {} | {} | {} | {} |",
                number(s.map(|s| s.aepe), 3),
                number(s.map(|s| s.pck1), 3),
                number(s.map(|s| s.pck5), 3),
                number(*cam, 3)
            );
        }
        let _ = writeln!(
            r,
            "\nAEPE over the pixels with valid ground truth (moving objects included); the camera-motion \
             EPE against the flow of the static scene alone.\n"
        );
        let _ = writeln!(r, "## Alignment of frame b onto frame a\n");
        let _ = writeln!(r, "| alignment | PSNR (dB) | scored (% of frame) |\n|---|---|---|");
        for a in self.alignments {
            let _ = writeln!(
                r,
                "| {} | {} | {:.1} |",
                a.method,
                number(Some(a.psnr), 2),
                100.0 * a.coverage()
            );
        }
        let _ = writeln!(
            r,
            "\nFrame b resampled at p + f(p) for each forward field f (`gyro`: the core's warp), scored against \
             frame a over the pixels at least {MARGIN} px from the border whose source lies inside frame b \
             (`truth`: and whose ground truth is valid). `none` is the floor, `truth` the ceiling the noise \
             and the weather leave.\n"
        );
        let _ = writeln!(r, "## Timings\n\n| step | ms |\n|---|---|");
        let _ =
            writeln!(r, "| render the pair, its ground truth and gyro | {:.1} |", ms(self.render));
        let _ = writeln!(r, "| gyro field (core, from the recording) | {:.1} |", ms(self.gyro));
        if let Some(f) = self.fused {
            let _ = writeln!(r, "| load and optimise the network | {:.1} |", ms(f.load));
            let _ = writeln!(
                r,
                "| network: frames and gyro field resized in | {:.1} |",
                ms(f.preprocess)
            );
            let _ = writeln!(r, "| network (tract) | {:.1} |", ms(f.network));
            let _ = writeln!(
                r,
                "| network: outputs at frame size, homography fit | {:.1} |",
                ms(f.postprocess)
            );
        }
        let _ = writeln!(r, "\n## Files\n");
        let _ = writeln!(r, "- `frame-a.png`, `frame-b.png`: the rendered pair.");
        let _ = writeln!(
            r,
            "- `flow-truth.png`, `flow-gyro.png`{}: Middlebury colour wheel (hue: direction, saturation: length), \
             one scale for all: white is 0, full colour {:.2} px (the longest vector of any of them); black: no \
             valid ground truth.",
            if self.fused.is_some() {
                ", `flow-fused.png`, `flow-homography.png` (the network's homography field)"
            } else {
                ""
            },
            self.scale
        );
        if self.fused.is_some() {
            let _ = writeln!(
                r,
                "- `fusion-map.png`: the SGF fusion map M, the weight of the image-based flow against the gyro \
                 field (black 0, white 1; the finest level's M = 0.75 + 0.25·sigmoid(h), so 0.75 is its floor); \
                 {}.",
                self.fusion_stats()
            );
        }
        let methods: Vec<String> =
            self.alignments.iter().map(|a| format!("`{}`", a.method)).collect();
        let _ = writeln!(
            r,
            "- `aligned-<m>.png`, `ghost-<m>.png`, `error-<m>.png` for {}: frame b on frame a's grid, its 50/50 \
             blend with frame a (sharp where aligned, doubled where not), |a − aligned| × 4 (black outside the \
             scored pixels).",
            methods.join(", ")
        );
        let _ = writeln!(
            r,
            "- `flow-gyro.flo`{}: the fields as Middlebury .flo.",
            if self.fused.is_some() { ", `flow-fused.flo`" } else { "" }
        );
        let _ = writeln!(
            r,
            "- `{0}/` and `index.json`: the pair as a `gyrofuse synth` sample (frames, recording.txt with the \
             gyro, ground-truth flow, masks, points, meta.json); e.g. `gyrofuse align --model <onnx> --log \
             {1}/{0}/recording.txt --frames {1}/{0} --pair 1 --out aligned/`.",
            sample_name(0),
            self.args.out.display()
        );
        r
    }

    /// The fusion map's range and mean, in words.
    fn fusion_stats(&self) -> String {
        let Some(f) = self.fused else { return String::new() };
        let (lo, hi) = f
            .fusion_map
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
        let mean = f.fusion_map.iter().map(|v| f64::from(*v)).sum::<f64>()
            / f.fusion_map.len().max(1) as f64;
        format!("here from {lo:.3} to {hi:.3}, mean {mean:.3}")
    }

    fn summary(&self) -> String {
        let mut r = String::new();
        let t = &self.sample.truth;
        let _ = writeln!(
            r,
            "gyrofuse demo: {} pair {}×{} (seed {})",
            self.sample.category, t.width, t.height, self.args.seed
        );
        if let Some(f) = self.fused {
            let _ = writeln!(r, "  network: {}", f.description);
        }
        let epe: Vec<String> = self
            .epe
            .iter()
            .map(|(n, s, _)| format!("{n} {}", number(s.map(|s| s.aepe), 3)))
            .collect();
        let _ = writeln!(r, "  AEPE vs ground truth (px): {}", epe.join(", "));
        let psnr: Vec<String> = self
            .alignments
            .iter()
            .map(|a| format!("{} {}", a.method, number(Some(a.psnr), 2)))
            .collect();
        let _ = writeln!(r, "  PSNR of frame b aligned onto a (dB): {}", psnr.join(", "));
        let mut timings = format!("  timings: gyro field {:.1} ms", ms(self.gyro));
        if let Some(f) = self.fused {
            let _ = write!(
                timings,
                ", network {:.0} ms (+{:.0} ms resizing and fit)",
                ms(f.network),
                ms(f.preprocess + f.postprocess)
            );
            let _ = writeln!(r, "{timings}");
            let _ =
                writeln!(r, "  homography (a → b):\n{}", indent(&format_homography(&f.homography)));
        } else {
            let _ = writeln!(r, "{timings}");
        }
        r
    }
}

/// `s` with every decimal number cut to 3 significant digits (`32.44361133` → `32.4`).
fn short_numbers(s: &str) -> String {
    let mut out = String::new();
    let mut number = String::new();
    for c in s.chars().chain(std::iter::once('\0')) {
        if c.is_ascii_digit() || (c == '.' && !number.is_empty()) {
            number.push(c);
            continue;
        }
        match number.parse::<f64>() {
            Ok(v) if number.contains('.') && v != 0.0 => {
                let digits = (2 - v.abs().log10().floor() as i64).max(0) as usize;
                let _ = write!(out, "{v:.digits$}");
            }
            _ => out.push_str(&number),
        }
        number.clear();
        if c != '\0' {
            out.push(c);
        }
    }
    out
}

fn indent(s: &str) -> String {
    s.lines().map(|l| format!("    {l}")).collect::<Vec<_>>().join("\n")
}
