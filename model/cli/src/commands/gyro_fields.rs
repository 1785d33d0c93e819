//! `gyrofuse gyro-fields`: for every sample of a benchmark folder, the gyro fields the
//! GyroFlow+ network trains on, written next to the sample as Middlebury `.flo` files:
//! `gyro_<mode>[-solved]_forward.flo` (frame a → b) and `gyro_<mode>[-solved]_backward.flo`
//! (b → a, from the inverse rotations). Every field comes from the code paths of `gyrofuse
//! eval`'s gyro methods (`gyrofuse_eval::methods`): the core's field of the sample's
//! `recording.txt` (level 0, `FieldSettings::default()` with the mode and landing row changed),
//! or for banded with the same landing row the authors' banded field of `gyro_homo.npy` when
//! the sample has one. Samples are done in parallel; one that fails does not stop the others,
//! and the failures are listed at the end with a non-zero exit.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use gyrofuse_core::{FieldDirection, FieldMode, FieldSettings, LandingRow};

use gyrofuse_eval::dataset::{Entry, read_flo, read_index, sample_dir};
use gyrofuse_eval::methods::{Method, SampleRecording, gyro_homo_field, uses_gyro_homo};
use gyrofuse_io::image::read_png;
use gyrofuse_io::{FileError, flo, write_file};

use crate::args::{LandingArg, ModeArg};
use crate::commands::synth::progress;
use crate::error::CliError;

/// `gyrofuse gyro-fields`.
#[derive(Debug, clap::Args)]
pub struct GyroFieldsArgs {
    /// Dataset folder (index.json + sample_*/), as `gyrofuse synth` or the GHOF converter writes
    /// it.
    #[arg(long)]
    pub data: PathBuf,
    /// Split to write (`all`: every split).
    #[arg(long, default_value = "all", value_parser = ["train", "val", "test", "all"])]
    pub split: String,
    /// How rows between patches get their rotation.
    #[arg(long, value_enum, default_value_t = ModeArg::Slerp)]
    pub mode: ModeArg,
    /// Which row of the other frame a pixel is read at: the same row (the paper's field) or the
    /// row where it lands, solved per pixel (`-solved` in the file names).
    #[arg(long, value_enum, default_value_t = LandingArg::SameRow)]
    pub landing: LandingArg,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Rewrite fields that already exist (by default they are kept).
    #[arg(long)]
    pub force: bool,
}

/// The two files of a sample, forward then backward: `gyro_<method>_forward.flo` and
/// `gyro_<method>_backward.flo`, the method named as `eval` names it without `gyro-`.
pub fn file_names(mode: FieldMode, landing: LandingRow) -> [String; 2] {
    let name = Method::Gyro(mode, landing).name();
    let stem = name.strip_prefix("gyro-").unwrap_or(&name);
    [format!("gyro_{stem}_forward.flo"), format!("gyro_{stem}_backward.flo")]
}

/// What became of one sample.
#[derive(Clone, Copy, Debug, Default)]
struct Done {
    written: usize,
    kept: usize,
}

/// Runs `gyrofuse gyro-fields`.
pub fn run(args: &GyroFieldsArgs) -> Result<(), CliError> {
    let mode = match args.mode {
        ModeArg::Banded => FieldMode::Banded,
        ModeArg::Slerp => FieldMode::Slerp,
        ModeArg::PerRow => FieldMode::PerRow,
    };
    let landing = match args.landing {
        LandingArg::SameRow => LandingRow::SameRow,
        LandingArg::Solved => LandingRow::Solved,
    };
    let entries = read_index(&args.data, &args.split)?;
    if entries.is_empty() {
        return Err(CliError::Usage(format!(
            "{}: no samples of split {:?}",
            args.data.join("index.json").display(),
            args.split
        )));
    }
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let names = file_names(mode, landing);
    let start = Instant::now();
    let results = for_each_sample(&entries, threads, |entry| {
        sample(&sample_dir(&args.data, entry), mode, landing, &names, args.force)
    });
    eprintln!();
    let (mut written, mut kept, mut failures) = (0, 0, Vec::new());
    for (entry, result) in entries.iter().zip(results) {
        match result {
            Ok(done) => (written, kept) = (written + done.written, kept + done.kept),
            Err(e) => failures.push(format!("{}: {e}", entry.sample)),
        }
    }
    eprintln!(
        "{}: {written} files written, {kept} kept, {} samples in {:.1} s ({threads} threads)",
        names.join(" + "),
        entries.len(),
        start.elapsed().as_secs_f64()
    );
    if failures.is_empty() {
        return Ok(());
    }
    for f in &failures {
        eprintln!("failed: {f}");
    }
    Err(CliError::Incomplete(format!(
        "{} of {} samples have no gyro fields (listed above; the others are written)",
        failures.len(),
        entries.len()
    )))
}

/// Runs `job` on every entry on `threads` workers with a progress bar on stderr; one result per
/// entry, in the index's order, an error not stopping the others.
fn for_each_sample(
    entries: &[Entry],
    threads: usize,
    job: impl Fn(&Entry) -> Result<Done, CliError> + Sync,
) -> Vec<Result<Done, CliError>> {
    let count = entries.len();
    let (next, done) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let slots: Mutex<Vec<Option<Result<Done, CliError>>>> =
        Mutex::new((0..count).map(|_| None).collect());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads.min(count.max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= count {
                        break;
                    }
                    let result = job(&entries[i]);
                    if let Ok(mut slots) = slots.lock() {
                        slots[i] = Some(result);
                    }
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, count, start);
                }
            });
        }
    });
    let slots = slots.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    slots
        .into_iter()
        .map(|s| s.unwrap_or(Err(CliError::Worker("its worker thread panicked"))))
        .collect()
}

/// Writes the sample folder `dir`'s missing fields (all of them with `force`).
fn sample(
    dir: &Path,
    mode: FieldMode,
    landing: LandingRow,
    names: &[String; 2],
    force: bool,
) -> Result<Done, CliError> {
    if !dir.is_dir() {
        return Err(CliError::Malformed {
            path: dir.to_path_buf(),
            what: "the sample folder is missing".into(),
        });
    }
    let paths: [PathBuf; 2] = [dir.join(&names[0]), dir.join(&names[1])];
    let todo: Vec<bool> = paths.iter().map(|p| force || !p.exists()).collect();
    let mut done = Done { written: 0, kept: todo.iter().filter(|t| !**t).count() };
    if done.kept == paths.len() {
        return Ok(done);
    }
    let directions = [FieldDirection::Forward, FieldDirection::Backward];
    let (npy, recording) = (dir.join("gyro_homo.npy"), dir.join("recording.txt"));
    let (width, height, fields) = if uses_gyro_homo(mode, landing) && npy.exists() {
        // The size of the frames the homographies map: the sample's own.
        let (width, height) = frame_size(dir)?.ok_or_else(|| CliError::Malformed {
            path: dir.to_path_buf(),
            what: "no flow.flo, camera_flow.flo or img1.png to size the field".into(),
        })?;
        let fields = directions
            .iter()
            .map(|&d| gyro_homo_field(&npy, d, width, height))
            .collect::<Result<Vec<_>, _>>()?;
        (width, height, fields)
    } else if recording.exists() {
        let recording = SampleRecording::load(&recording)?;
        let (width, height) = recording.size()?;
        if let Some((w, h)) = frame_size(dir)?
            && (w, h) != (width, height)
        {
            return Err(CliError::Malformed {
                path: dir.to_path_buf(),
                what: format!(
                    "the recording's camera is {width}×{height} but the sample's frames are {w}×{h}"
                ),
            });
        }
        let settings = FieldSettings { mode, landing, ..FieldSettings::default() };
        (width, height, recording.fields(settings, &directions, width, height)?)
    } else if npy.exists() {
        return Err(CliError::Usage(format!(
            "{}: no recording.txt, and gyro_homo.npy gives only --mode banded with --landing same-row",
            dir.display()
        )));
    } else {
        return Err(CliError::Malformed {
            path: dir.to_path_buf(),
            what: "no recording.txt or gyro_homo.npy".into(),
        });
    };
    for ((path, field), todo) in paths.iter().zip(&fields).zip(todo) {
        if !todo {
            continue;
        }
        if let Some(i) = field.iter().position(|v| !v.is_finite()) {
            return Err(CliError::Malformed {
                path: path.clone(),
                what: format!(
                    "non-finite value at pixel ({}, {})",
                    (i / 2) % width,
                    (i / 2) / width
                ),
            });
        }
        // Written under a temporary name and renamed, so that an interrupted run leaves no
        // partial file a later run would keep.
        let mut tmp = path.clone().into_os_string();
        tmp.push(".partial");
        let tmp = PathBuf::from(tmp);
        write_file(&tmp, |f| flo::write(f, width, height, field))?;
        std::fs::rename(&tmp, path).map_err(|e| FileError::new(path, e))?;
        done.written += 1;
    }
    Ok(done)
}

/// The sample's frame size from `flow.flo`, else `camera_flow.flo`, else `img1.png` (as `eval`
/// sizes a sample); `None` when it has none of them.
fn frame_size(dir: &Path) -> Result<Option<(usize, usize)>, CliError> {
    for name in ["flow.flo", "camera_flow.flo"] {
        let path = dir.join(name);
        if path.exists() {
            let (w, h, _) = read_flo(&path)?;
            return Ok(Some((w, h)));
        }
    }
    let path = dir.join("img1.png");
    if path.exists() {
        let image = read_png(&path)?;
        return Ok(Some((image.width, image.height)));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_follow_the_eval_method_names() {
        assert_eq!(
            file_names(FieldMode::Slerp, LandingRow::SameRow),
            ["gyro_slerp_forward.flo", "gyro_slerp_backward.flo"]
        );
        assert_eq!(
            file_names(FieldMode::PerRow, LandingRow::Solved),
            ["gyro_per-row-solved_forward.flo", "gyro_per-row-solved_backward.flo"]
        );
    }
}
