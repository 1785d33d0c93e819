//! `gyrofuse eval`: arguments, the worker threads over samples (sequences of a sequence
//! benchmark, or pairs of the real recording), the report files, and `--compare`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use gyrofuse_core::{FieldSettings, HistoryConfig, SyncConfig};

use gyrofuse_eval::EvalError;
use gyrofuse_eval::dataset::{Entry, Truth, category_order, read_index, sample_dir};
use gyrofuse_eval::methods::{BUILT_IN, Method, Outcome, Prediction, Timing, read_prediction};
use gyrofuse_eval::metrics::{
    apply_homography, flow_scores, mean_epe, point_scores, sample_flow, static_and_moving_aepe,
};
use gyrofuse_eval::real;
use gyrofuse_eval::report::{
    DATASET_METRICS, FORMAT, MethodReport, Metric, REAL_METRICS, Report, SampleScores, VERSION,
    compare_markdown,
};
use gyrofuse_eval::sequence::{
    SequenceEntry, SequenceGyro, SequenceSync, is_sequence_index, read_sequence_index,
};
use gyrofuse_io::image::{frame_files, read_rgb8};
use gyrofuse_io::replay::Replay;
use gyrofuse_io::write_file;

use crate::args::{InputArgs, parse_pairs};
use crate::commands::eval_model::ModelMethods;
use crate::commands::synth::progress;
use crate::error::CliError;

/// `gyrofuse eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Dataset folder (index.json + sample_*/), as `gyrofuse synth` writes it, or a sequence
    /// benchmark's (`gyrofuse synth --sequence N`: every sequence_*/pair_*/ is a sample).
    #[arg(long, conflicts_with_all = ["compare", "real"])]
    pub data: Option<PathBuf>,
    /// Split to score (`all`: every split).
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Categories to score, comma-separated (default: every category in the index).
    #[arg(long, value_delimiter = ',')]
    pub categories: Vec<String>,
    /// A built-in method: identity, gyro-banded, gyro-slerp, gyro-per-row, or one of those three
    /// with -solved (the landing row solved per pixel); any gyro one with -synced (sequences:
    /// the offset and readout synced from the sequence's frames) or -true (meta.json's offset
    /// and readout) (repeatable; default: all seven unless --predictions is given, on sequences
    /// each gyro one also -synced and -true).
    #[arg(long = "method")]
    pub methods: Vec<String>,
    /// An external method's predictions: NAME=DIR with DIR/sample_*/flow.flo or
    /// homography.json (real mode: DIR/pair_N/flow.flo); repeatable.
    #[arg(long = "predictions")]
    pub predictions: Vec<String>,
    /// A GyroFlow+ ONNX graph to run in-process (gyrofuse-runtime, one tract thread per worker)
    /// on every sample of a pair benchmark: its final flow, network flow (before the graph's
    /// motion search) and homography field are scored as three methods named after the file's
    /// stem (repeatable; like --predictions, it replaces the default methods).
    #[arg(long = "model", conflicts_with_all = ["compare", "real"])]
    pub models: Vec<PathBuf>,
    /// JSON report to write.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the JSON report without its per-sample records (means and counts only).
    #[arg(long, requires = "out")]
    pub summary: bool,
    /// Markdown tables to write (also printed on stdout).
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Print these reports' methods side by side (Markdown on stdout) instead of scoring.
    #[arg(long, num_args = 1.., conflicts_with = "real")]
    pub compare: Vec<PathBuf>,
    /// Real-recording mode: photometric scores of frame a warped onto b.
    #[arg(long, requires_all = ["log", "frames", "pairs"])]
    pub real: bool,
    /// Real mode: the recorded log (any format gyrofuse reads).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Real mode: camera profile (TOML), unless the log carries the camera.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Real mode: folder of frames named with their number last (RE_frame-100.jpg).
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// Real mode: pairs A..B (inclusive): A→A+1 … B→B+1.
    #[arg(long)]
    pub pairs: Option<String>,
    /// Real mode: border excluded from the photometric score, px.
    #[arg(long, default_value_t = 40)]
    pub margin: usize,
    /// Sequences: the -synced methods' sync also estimates a constant gyro bias (as `gyrofuse
    /// sync --bias`).
    #[arg(long)]
    pub sync_bias: bool,
    /// Sequences: the -synced methods' sync uses the translating model (as `gyrofuse sync
    /// --translation`).
    #[arg(long)]
    pub sync_translation: bool,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `gyrofuse eval`.
pub fn run(args: &EvalArgs) -> Result<(), CliError> {
    if !args.compare.is_empty() {
        let reports =
            args.compare.iter().map(|p| Report::load(p)).collect::<Result<Vec<_>, _>>()?;
        let text = compare_markdown(&reports);
        print!("{text}");
        if let Some(path) = &args.markdown {
            write_file(path, |f| std::io::Write::write_all(f, text.as_bytes()))?;
        }
        return Ok(());
    }
    let sequences = match &args.data {
        Some(data) if !args.real => is_sequence_index(data)?,
        _ => false,
    };
    if sequences && !args.models.is_empty() {
        return Err(CliError::Usage(
            "--model scores pair benchmarks; a sequence benchmark's pairs are in its \
             sequence_*/pair_*/ folders"
                .into(),
        ));
    }
    let methods = methods(args, sequences)?;
    let models =
        args.models.iter().map(|p| ModelMethods::load(p)).collect::<Result<Vec<_>, _>>()?;
    let mut names: Vec<String> = methods.iter().map(Method::name).collect();
    names.extend(models.iter().flat_map(ModelMethods::names));
    names.sort();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(CliError::Usage(format!("method {:?} is named twice", w[0])));
    }
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let start = Instant::now();
    let report = if args.real {
        real_report(args, &methods, threads)?
    } else {
        let data = args.data.as_ref().ok_or_else(|| {
            CliError::Usage(
                "name a dataset with --data DIR, reports with --compare, or --real".into(),
            )
        })?;
        if sequences {
            sequence_report(args, data, &methods, threads)?
        } else {
            dataset_report(args, data, &methods, &models, threads)?
        }
    };
    eprintln!(
        "\nscored {} samples × {} methods in {:.1} s ({threads} threads)",
        report.methods.first().map_or(0, |m| m.samples),
        report.methods.len(),
        start.elapsed().as_secs_f64()
    );
    for m in &report.methods {
        if m.failures > 0 {
            eprintln!(
                "{}: {} samples without a prediction, scored as identity",
                m.name, m.failures
            );
        }
        if let Some(n) = m.fallbacks.filter(|n| *n > 0) {
            eprintln!("{}: {n} samples of refused syncs, scored with the declared field", m.name);
        }
    }
    if !report.sequences.is_empty() {
        let refused = report.sequences.iter().filter(|s| s.refused.is_some()).count();
        let seconds: f64 = report.sequences.iter().map(|s| s.seconds).sum();
        eprintln!(
            "synced {} sequences (one sync each) in {seconds:.1} s of worker time; {refused} refused",
            report.sequences.len()
        );
    }
    if let Some(path) = &args.out {
        if args.summary {
            report.summary().save(path)?
        } else {
            report.save(path)?
        }
        eprintln!("wrote {}", path.display());
    }
    let text = report.markdown();
    if let Some(path) = &args.markdown {
        write_file(path, |f| std::io::Write::write_all(f, text.as_bytes()))?;
        eprintln!("wrote {}", path.display());
    }
    print!("{text}");
    Ok(())
}

/// The methods asked for, in order: `--method`s, then `--predictions`; by default (no method,
/// prediction or `--model`) the built-in ones, on a sequence benchmark (`sequences`) each gyro
/// one followed by its `-synced` and `-true`.
fn methods(args: &EvalArgs, sequences: bool) -> Result<Vec<Method>, CliError> {
    let mut methods =
        args.methods.iter().map(|m| Method::built_in(m)).collect::<Result<Vec<_>, _>>()?;
    for p in &args.predictions {
        methods.push(Method::predictions(p)?);
    }
    if methods.is_empty() && args.models.is_empty() {
        for name in BUILT_IN {
            let method = Method::built_in(name)?;
            if let (true, Method::Gyro(mode, landing)) = (sequences, &method) {
                let (mode, landing) = (*mode, *landing);
                methods.push(method);
                methods.push(Method::GyroTimed(mode, landing, Timing::Synced));
                methods.push(Method::GyroTimed(mode, landing, Timing::True));
            } else {
                methods.push(method);
            }
        }
    }
    Ok(methods)
}

/// One method's column of the report: its name, kind and details.
struct Column {
    name: String,
    kind: String,
    details: Option<String>,
}

/// The columns of `methods`, then of `models`' outputs.
fn columns(methods: &[Method], models: &[ModelMethods]) -> Vec<Column> {
    let mut out: Vec<Column> = methods
        .iter()
        .map(|m| Column { name: m.name(), kind: m.kind(), details: m.details() })
        .collect();
    for model in models {
        for name in model.names() {
            out.push(Column { name, kind: "flow".into(), details: Some(model.details()) });
        }
    }
    out
}

/// Stack of each worker thread, bytes.
const WORKER_STACK_BYTES: usize = 64 << 20;

/// Runs `job(i)` for `i in 0..count` on `threads` workers, with a progress bar; results in index
/// order, the first error (by index) returned.
fn parallel<T: Send>(
    count: usize,
    threads: usize,
    job: impl Fn(usize) -> Result<T, CliError> + Sync,
) -> Result<Vec<T>, CliError> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failed = std::sync::atomic::AtomicBool::new(false);
    let slots: Mutex<Vec<Option<Result<T, CliError>>>> =
        Mutex::new((0..count).map(|_| None).collect());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads.min(count.max(1)) {
            // A sequence's sync holds the core's estimator, whose construction needs more than
            // a spawned thread's 2 MiB of stack (the dev build overflows it at once); the
            // stack is reserved, not touched, so a generous one costs nothing.
            let spawned =
                std::thread::Builder::new().stack_size(WORKER_STACK_BYTES).spawn_scoped(s, || {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= count || failed.load(Ordering::Relaxed) {
                            break;
                        }
                        let result = job(i);
                        failed.fetch_or(result.is_err(), Ordering::Relaxed);
                        if let Ok(mut slots) = slots.lock() {
                            slots[i] = Some(result);
                        }
                        progress(done.fetch_add(1, Ordering::Relaxed) + 1, count, start);
                    }
                });
            if spawned.is_err() {
                // The samples it would have taken stay unscored: "stopped early" below.
                failed.store(true, Ordering::Relaxed);
            }
        }
    });
    let slots = slots.into_inner().map_err(|_| CliError::Worker("a worker thread panicked"))?;
    let mut out = Vec::with_capacity(count);
    for slot in slots {
        match slot {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e),
            // Skipped after another sample's error; that error is further on.
            None => {}
        }
    }
    if out.len() != count {
        return Err(CliError::Worker("the evaluation stopped early"));
    }
    Ok(out)
}

/// Scores of one method's outcome on one sample of the dataset. A prediction with a non-finite
/// score (H sends a matched point to infinity) is a failure too: the sample is scored as
/// identity.
fn dataset_scores(
    truth: &Truth,
    outcome: Outcome,
) -> (Option<String>, BTreeMap<String, Option<f64>>) {
    let identity = || Prediction::Flow(vec![0.0; 2 * truth.width * truth.height]);
    match outcome {
        Outcome::Predicted(p) => {
            let values = prediction_scores(truth, &p);
            let bad: Vec<&str> = values
                .iter()
                .filter(|(_, v)| v.is_some_and(|v| !v.is_finite()))
                .map(|(k, _)| k.as_str())
                .collect();
            if bad.is_empty() {
                return (None, values);
            }
            (
                Some(format!("non-finite {} of the prediction", bad.join(", "))),
                prediction_scores(truth, &identity()),
            )
        }
        Outcome::Missing(why) => (Some(why), prediction_scores(truth, &identity())),
    }
}

/// The dataset metrics of one prediction on one sample.
fn prediction_scores(truth: &Truth, prediction: &Prediction) -> BTreeMap<String, Option<f64>> {
    let (w, h) = (truth.width, truth.height);
    let flow = match prediction {
        Prediction::Flow(f) | Prediction::Homography(_, f) => f,
    };
    let mut values = BTreeMap::new();
    let fs = truth.flow.as_ref().and_then(|gt| flow_scores(flow, &gt.flow, &gt.valid));
    values.insert("aepe".to_string(), fs.map(|s| s.aepe));
    values.insert("pck1".to_string(), fs.map(|s| s.pck1));
    values.insert("pck5".to_string(), fs.map(|s| s.pck5));
    let (still, moving) = match (&truth.flow, &truth.camera) {
        (Some(gt), Some(camera)) => {
            static_and_moving_aepe(flow, &gt.flow, &gt.valid, &camera.flow, &camera.valid)
        }
        _ => (None, None),
    };
    values.insert("aepe_static".to_string(), still);
    values.insert("aepe_moving".to_string(), moving);
    let ps = truth.points.as_ref().and_then(|points| match prediction {
        Prediction::Homography(hm, _) => point_scores(points, |x, y| apply_homography(hm, x, y)),
        Prediction::Flow(f) => point_scores(points, |x, y| {
            let (u, v) = sample_flow(f, w, h, x, y);
            (x + u, y + v)
        }),
    });
    values.insert("pme".to_string(), ps.map(|s| s.pme));
    values.insert("pme_pck1".to_string(), ps.map(|s| s.pck1));
    values.insert(
        "camera_epe".to_string(),
        truth.camera.as_ref().and_then(|gt| mean_epe(flow, &gt.flow, &gt.valid)),
    );
    values
}

fn dataset_report(
    args: &EvalArgs,
    data: &std::path::Path,
    methods: &[Method],
    models: &[ModelMethods],
    threads: usize,
) -> Result<Report, CliError> {
    if let Some(m) = methods.iter().find(|m| matches!(m, Method::GyroTimed(_, _, Timing::Synced))) {
        return Err(CliError::Usage(format!(
            "{}: {} is a pair benchmark, and one pair cannot tell the gyro time offset; -synced \
             methods score sequence benchmarks (gyrofuse synth --sequence N)",
            m.name(),
            data.display()
        )));
    }
    let mut entries: Vec<Entry> = read_index(data, &args.split)?;
    keep_categories(&mut entries, |e| &e.category, args, data, "samples")?;
    let per_sample = parallel(entries.len(), threads, |i| {
        let entry = &entries[i];
        let dir = sample_dir(data, entry);
        let truth = Truth::load(&dir)?;
        let mut outcomes = methods
            .iter()
            .map(|m| m.predict(&dir, &entry.sample, truth.width, truth.height))
            .collect::<Result<Vec<_>, _>>()?;
        for model in models {
            outcomes.extend(model.predict(&dir, truth.width, truth.height)?);
        }
        Ok(outcomes
            .into_iter()
            .map(|outcome| {
                let (failure, values) = dataset_scores(&truth, outcome);
                SampleScores {
                    sample: entry.sample.clone(),
                    category: entry.category.clone(),
                    failure,
                    fallback: None,
                    values,
                }
            })
            .collect())
    })?;
    let categories = category_order(entries.iter().map(|e| e.category.as_str()));
    Ok(assemble(
        "dataset",
        data.display().to_string(),
        Some(args.split.clone()),
        categories,
        &DATASET_METRICS,
        &columns(methods, models),
        per_sample,
    ))
}

/// Turns per-sample rows (one `Vec` of columns per sample) into the report.
fn assemble(
    mode: &str,
    data: String,
    split: Option<String>,
    categories: Vec<String>,
    metrics: &[Metric],
    columns: &[Column],
    mut per_sample: Vec<Vec<SampleScores>>,
) -> Report {
    let mut scores: Vec<Vec<SampleScores>> =
        columns.iter().map(|_| Vec::with_capacity(per_sample.len())).collect();
    for row in &mut per_sample {
        for (column, s) in scores.iter_mut().zip(row.drain(..)) {
            column.push(s);
        }
    }
    let methods = columns
        .iter()
        .zip(scores)
        .map(|(c, column)| {
            MethodReport::aggregate(
                c.name.clone(),
                c.kind.clone(),
                c.details.clone(),
                metrics,
                &categories,
                column,
            )
        })
        .collect();
    Report {
        format: FORMAT.into(),
        version: VERSION,
        mode: mode.into(),
        data,
        split,
        categories,
        metrics: metrics.iter().map(|m| m.key.to_string()).collect(),
        methods,
        sequences: Vec::new(),
    }
}

/// Sequence mode: one job per sequence (its sync when a `-synced` method is asked for, then its
/// pairs in order), the pairs reported as samples in index order.
fn sequence_report(
    args: &EvalArgs,
    data: &std::path::Path,
    methods: &[Method],
    threads: usize,
) -> Result<Report, CliError> {
    let mut entries: Vec<SequenceEntry> = read_sequence_index(data, &args.split)?;
    keep_categories(&mut entries, |e| &e.category, args, data, "sequences")?;
    let sync = methods
        .iter()
        .any(|m| matches!(m, Method::GyroTimed(_, _, Timing::Synced)))
        .then_some(SyncConfig {
            estimate_bias: args.sync_bias,
            estimate_translation: args.sync_translation,
            ..SyncConfig::default()
        });
    let per_sequence = parallel(entries.len(), threads, |i| {
        let entry = &entries[i];
        let (gyro, record) = SequenceGyro::load(data, entry, sync)?;
        let mut rows = Vec::new();
        for (k, pair) in entry.pairs().into_iter().enumerate() {
            let truth = Truth::load(&sample_dir(data, &pair))?;
            let row = methods
                .iter()
                .map(|m| {
                    let (outcome, fallback) =
                        gyro.predict(m, &pair.sample, k, truth.width, truth.height)?;
                    let (failure, values) = dataset_scores(&truth, outcome);
                    Ok(SampleScores {
                        sample: pair.sample.clone(),
                        category: pair.category.clone(),
                        failure,
                        fallback,
                        values,
                    })
                })
                .collect::<Result<Vec<_>, CliError>>()?;
            rows.push(row);
        }
        Ok((rows, record))
    })?;
    let mut per_sample = Vec::new();
    let mut syncs: Vec<SequenceSync> = Vec::new();
    for (rows, record) in per_sequence {
        per_sample.extend(rows);
        syncs.extend(record);
    }
    let categories = category_order(entries.iter().map(|e| e.category.as_str()));
    let mut report = assemble(
        "sequence",
        data.display().to_string(),
        Some(args.split.clone()),
        categories,
        &DATASET_METRICS,
        &columns(methods, &[]),
        per_sample,
    );
    for (m, r) in methods.iter().zip(&mut report.methods) {
        if matches!(m, Method::GyroTimed(_, _, Timing::Synced)) {
            r.fallbacks = Some(r.per_sample.iter().filter(|s| s.fallback.is_some()).count());
        }
    }
    report.sequences = syncs;
    Ok(report)
}

/// Real mode: pairs are split into contiguous runs, one per worker, each with its own replay
/// (a replay must be fed in order).
fn real_report(args: &EvalArgs, methods: &[Method], threads: usize) -> Result<Report, CliError> {
    let (Some(log), Some(frames_dir), Some(pairs)) = (&args.log, &args.frames, &args.pairs) else {
        return Err(CliError::Usage("--real needs --log, --frames and --pairs".into()));
    };
    if let Some(m) = methods.iter().find(|m| matches!(m, Method::GyroTimed(..))) {
        return Err(CliError::Usage(format!(
            "{}: -synced and -true methods score synthetic sequences (and -true pair samples), \
             which know the truth; sync a real recording with gyrofuse sync",
            m.name()
        )));
    }
    let (first, last) = parse_pairs(pairs)?;
    let input = InputArgs { log: log.clone(), format: None, camera: args.camera.clone() };
    let (loaded, profile) = input.load()?;
    let files = frame_files(frames_dir)?;
    for n in first..=last + 1 {
        if !files.contains_key(&n) {
            return Err(CliError::Usage(format!(
                "{}: no frame numbered {n}, which pair {}→{} needs (--pairs is inclusive: A..B scores A→A+1 … B→B+1)",
                frames_dir.display(),
                n.saturating_sub(1).max(first),
                n.saturating_sub(1).max(first) + 1
            )));
        }
    }
    let count = (last - first + 1) as usize;
    let workers = threads.min(count).max(1);
    let chunk = count.div_ceil(workers);
    // One job per worker: its contiguous run of pairs.
    let runs = parallel(workers, workers, |k| {
        let mut replay = Replay::new(
            &loaded.log.gyro,
            &loaded.frames,
            profile.clone(),
            HistoryConfig::default(),
        )?;
        let lo = first + (k * chunk) as u64;
        let hi = (lo + chunk as u64).min(last + 1);
        let mut rows = Vec::new();
        for a in lo..hi {
            rows.push(real_pair(args, methods, &mut replay, &files, a)?);
        }
        Ok(rows)
    })?;
    let per_sample: Vec<Vec<SampleScores>> = runs.into_iter().flatten().collect();
    Ok(assemble(
        "real",
        log.display().to_string(),
        None,
        vec!["real".into()],
        &REAL_METRICS,
        &columns(methods, &[]),
        per_sample,
    ))
}

fn real_pair(
    args: &EvalArgs,
    methods: &[Method],
    replay: &mut Replay<'_>,
    files: &BTreeMap<u64, PathBuf>,
    a: u64,
) -> Result<Vec<SampleScores>, CliError> {
    let frame = |n: u64| -> Result<(usize, usize, Vec<u8>), CliError> {
        let path =
            files.get(&n).ok_or_else(|| CliError::Usage(format!("no frame numbered {n}")))?;
        Ok(read_rgb8(path)?)
    };
    let ((w, h, img_a), (wb, hb, img_b)) = (frame(a)?, frame(a + 1)?);
    if (w, h) != (wb, hb) {
        return Err(CliError::Usage(format!("frames {a} and {} differ in size", a + 1)));
    }
    let name = format!("pair_{a}");
    let mut outcomes = Vec::with_capacity(methods.len());
    for m in methods {
        outcomes.push(match m {
            Method::Identity => Outcome::Predicted(Prediction::Flow(vec![0.0; 2 * w * h])),
            Method::Gyro(mode, landing) | Method::GyroTimed(mode, landing, _) => {
                let settings =
                    FieldSettings { mode: *mode, landing: *landing, ..FieldSettings::default() };
                let field = replay.forward_field(a, &settings, (w, h))?;
                Outcome::checked(Prediction::Flow(field), || {
                    format!("the {} field of {name}", m.name())
                })
            }
            Method::Predictions { dir, kind, .. } => {
                read_prediction(&dir.join(&name), kind == "homography", w, h)?
            }
        });
    }
    let (failures, flows): (Vec<Option<String>>, Vec<Vec<f32>>) = outcomes
        .into_iter()
        .map(|outcome| match outcome {
            Outcome::Predicted(Prediction::Flow(f) | Prediction::Homography(_, f)) => (None, f),
            Outcome::Missing(why) => (Some(why), vec![0.0; 2 * w * h]),
        })
        .unzip();
    let flows: Vec<&[f32]> = flows.iter().map(Vec::as_slice).collect();
    let scores = real::score_common(&img_a, &img_b, &flows, w, h, args.margin)
        .map_err(|e| pair_error(a, e))?;
    Ok(failures
        .into_iter()
        .zip(scores)
        .map(|(failure, s)| {
            let mut values = BTreeMap::new();
            values.insert("l1".to_string(), s.l1);
            values.insert("psnr".to_string(), s.psnr);
            values.insert("scored".to_string(), Some(s.scored));
            values.insert("coverage".to_string(), Some(s.coverage));
            SampleScores {
                sample: name.clone(),
                category: "real".into(),
                failure,
                fallback: None,
                values,
            }
        })
        .collect())
}

/// A pair's scoring error, naming the pair.
fn pair_error(a: u64, e: EvalError) -> CliError {
    match e {
        EvalError::Size(m) => CliError::Eval(EvalError::Size(format!("pair {a}→{}: {m}", a + 1))),
        other => CliError::Eval(other),
    }
}

/// Keeps the `entries` (`what`: samples or sequences) of `--categories`, noting each category
/// with none; none left is a usage error naming the index.
fn keep_categories<T>(
    entries: &mut Vec<T>,
    category: impl Fn(&T) -> &String,
    args: &EvalArgs,
    data: &std::path::Path,
    what: &str,
) -> Result<(), CliError> {
    if !args.categories.is_empty() {
        for c in &args.categories {
            if !entries.iter().any(|e| category(e).eq_ignore_ascii_case(c)) {
                eprintln!("note: no {c} {what} in split {}", args.split);
            }
        }
        entries.retain(|e| args.categories.iter().any(|c| c.eq_ignore_ascii_case(category(e))));
    }
    if entries.is_empty() {
        return Err(CliError::Usage(format!(
            "{}: no {what} of split {:?}{}",
            data.join("index.json").display(),
            args.split,
            if args.categories.is_empty() {
                String::new()
            } else {
                format!(" in {}", args.categories.join(","))
            }
        )));
    }
    Ok(())
}
