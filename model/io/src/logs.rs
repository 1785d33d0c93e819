//! Loading recorded logs of any supported format through the core's streaming readers, into
//! memory: gyro samples in file order, frames, camera characteristics, and every rejected line
//! with its position. The split formats (`gyro.txt` + `framestamp.txt`, OpenCamera's
//! `*_gyro.csv` + `*_timestamps.csv`) are loaded as a pair from either file's path.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use gyrofuse_core::GyroSample;
use gyrofuse_core::log::gcsv::GcsvParser;
use gyrofuse_core::log::hal_dump::HalDumpParser;
use gyrofuse_core::log::opencamera::{GyroCsvParser, TimestampsCsvParser};
use gyrofuse_core::log::recording::RecordingParser;
use gyrofuse_core::log::sensor_event::SensorEventReader;
use gyrofuse_core::log::split_text::{FramestampTxtParser, GyroTxtParser};
use gyrofuse_core::log::{
    CameraRecord, Format, FrameRecord, GyroKind, LineParser, LogError, ReadStats, Reader, Record,
    TextReader, detect,
};

/// Longest line the loader accepts, bytes.
pub const MAX_LINE: usize = 4096;
/// Bytes handed to a reader at a time.
const CHUNK: usize = 1 << 16;

/// A log in memory.
#[derive(Clone, Debug, Default)]
pub struct LoadedLog {
    /// The files read and their formats.
    pub files: Vec<(PathBuf, Format)>,
    /// Calibrated gyro samples in file order (repeats included: the history drops them).
    pub gyro: Vec<GyroSample>,
    /// Uncalibrated gyro samples in file order.
    pub gyro_uncalibrated: Vec<GyroSample>,
    /// Frame records in file order (repeats included).
    pub frame_records: Vec<FrameRecord>,
    /// Camera characteristics in file order.
    pub camera: Vec<CameraRecord>,
    /// Every rejected line or record, with its file.
    pub errors: Vec<(PathBuf, LogError)>,
    /// Counters summed over the files.
    pub stats: ReadStats,
}

/// Why a log could not be loaded.
#[derive(Debug)]
pub enum LoadError {
    /// A file could not be read.
    Io(PathBuf, std::io::Error),
    /// The format could not be recognised from the file's first bytes.
    UnknownFormat(PathBuf),
    /// The partner file of a split format is missing.
    MissingPartner(PathBuf, PathBuf),
    /// Two frame records with one number disagree.
    ConflictingFrames(u64),
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io(p, e) => write!(f, "{}: {e}", p.display()),
            Self::UnknownFormat(p) => {
                write!(f, "{}: not a log format gyrofuse reads (see --format)", p.display())
            }
            Self::MissingPartner(p, q) => {
                write!(f, "{}: its partner file {} is missing", p.display(), q.display())
            }
            Self::ConflictingFrames(n) => write!(f, "frame {n} appears twice with other values"),
        }
    }
}

impl std::error::Error for LoadError {}

impl LoadedLog {
    /// The frames, one per number in increasing order: exact repeats are dropped, records
    /// without a number are numbered by their order (from 1).
    pub fn frames(&self) -> Result<Vec<FrameRecord>, LoadError> {
        let mut by_number: BTreeMap<u64, FrameRecord> = BTreeMap::new();
        for (i, r) in self.frame_records.iter().enumerate() {
            let number = r.number.unwrap_or(i as u64 + 1);
            let r = FrameRecord { number: Some(number), ..*r };
            match by_number.get(&number) {
                Some(held) if *held != r => return Err(LoadError::ConflictingFrames(number)),
                Some(_) => {}
                None => {
                    by_number.insert(number, r);
                }
            }
        }
        Ok(by_number.into_values().collect())
    }

    fn take(
        &mut self,
        path: &Path,
        format: Format,
        records: Vec<Record>,
        errors: Vec<LogError>,
        stats: ReadStats,
    ) {
        for r in records {
            match r {
                Record::Gyro(s, GyroKind::Calibrated) => self.gyro.push(s),
                Record::Gyro(s, GyroKind::Uncalibrated) => self.gyro_uncalibrated.push(s),
                Record::Frame(f) => self.frame_records.push(f),
                Record::Camera(c) => self.camera.push(c),
            }
        }
        self.errors.extend(errors.into_iter().map(|e| (path.to_path_buf(), e)));
        self.stats.units += stats.units;
        self.stats.records += stats.records;
        self.stats.rejected += stats.rejected;
        self.stats.skipped += stats.skipped;
        self.files.push((path.to_path_buf(), format));
    }
}

/// Loads `path` in `format`, or the format detected from its first bytes; a split format's
/// partner file is loaded with it.
pub fn load(path: &Path, format: Option<Format>) -> Result<LoadedLog, LoadError> {
    let bytes = std::fs::read(path).map_err(|e| LoadError::Io(path.to_path_buf(), e))?;
    let format = match format {
        Some(f) => f,
        None => detect(bytes.get(..4096).unwrap_or(&bytes))
            .ok_or_else(|| LoadError::UnknownFormat(path.to_path_buf()))?,
    };
    let mut log = LoadedLog::default();
    read_into(&mut log, path, format, &bytes);
    if let Some((partner, partner_format)) = partner(path, format) {
        let bytes = std::fs::read(&partner)
            .map_err(|_| LoadError::MissingPartner(path.to_path_buf(), partner.clone()))?;
        read_into(&mut log, &partner, partner_format, &bytes);
    }
    Ok(log)
}

/// Reads `bytes` of one file in `format` into `log`.
pub fn read_into(log: &mut LoadedLog, path: &Path, format: Format, bytes: &[u8]) {
    let (records, errors, stats) = match format {
        Format::HalDump => read_text(HalDumpParser, bytes),
        Format::GyroTxt => read_text(GyroTxtParser, bytes),
        Format::FramestampTxt => read_text(FramestampTxtParser::default(), bytes),
        Format::Gcsv => read_text(GcsvParser::default(), bytes),
        Format::OpenCameraGyro => read_text(GyroCsvParser::default(), bytes),
        Format::OpenCameraTimestamps => read_text(TimestampsCsvParser::default(), bytes),
        Format::Recording => read_text(RecordingParser::default(), bytes),
        Format::SensorEvents => read_all(SensorEventReader::new(), bytes),
    };
    log.take(path, format, records, errors, stats);
}

fn read_text<P: LineParser>(parser: P, bytes: &[u8]) -> (Vec<Record>, Vec<LogError>, ReadStats) {
    read_all(TextReader::<P, MAX_LINE>::new(parser), bytes)
}

/// Feeds all of `bytes` to `reader` in chunks and collects what it hands out.
fn read_all(mut reader: impl Reader, bytes: &[u8]) -> (Vec<Record>, Vec<LogError>, ReadStats) {
    let (mut records, mut errors) = (Vec::new(), Vec::new());
    let mut sink = |r: Result<Record, LogError>| match r {
        Ok(r) => records.push(r),
        Err(e) => errors.push(e),
    };
    for chunk in bytes.chunks(CHUNK) {
        reader.feed(chunk, &mut sink);
    }
    reader.finish(&mut sink);
    (records, errors, *reader.stats())
}

/// The other file of a split format, by the naming convention of its source.
fn partner(path: &Path, format: Format) -> Option<(PathBuf, Format)> {
    let name = path.file_name()?.to_str()?;
    let sibling = |n: &str| path.with_file_name(n);
    let renamed = |from: &str, to: &str| Some(name.replace(from, to)).filter(|n| n != name);
    match format {
        Format::GyroTxt => Some((sibling(&renamed("gyro", "framestamp")?), Format::FramestampTxt)),
        Format::FramestampTxt => Some((sibling(&renamed("framestamp", "gyro")?), Format::GyroTxt)),
        Format::OpenCameraGyro => Some((
            sibling(&format!("{}_timestamps.csv", name.strip_suffix("_gyro.csv")?)),
            Format::OpenCameraTimestamps,
        )),
        Format::OpenCameraTimestamps => Some((
            sibling(&format!("{}_gyro.csv", name.strip_suffix("_timestamps.csv")?)),
            Format::OpenCameraGyro,
        )),
        _ => None,
    }
}

/// Frame intervals longer than 1.5 times the median interval: `(frame number before the
/// interval, interval in ns)`. Such an interval means frames were dropped (or the stream paused).
pub fn long_frame_intervals(frames: &[FrameRecord]) -> Vec<(u64, i64)> {
    let intervals: Vec<(u64, i64)> = frames
        .windows(2)
        .filter_map(|w| match w {
            [a, b] => Some((a.number.unwrap_or(0), b.timestamp_ns.saturating_sub(a.timestamp_ns))),
            _ => None,
        })
        .collect();
    let mut sorted: Vec<i64> = intervals.iter().map(|(_, d)| *d).collect();
    sorted.sort_unstable();
    let Some(&median) = sorted.get(sorted.len() / 2) else { return Vec::new() };
    intervals.into_iter().filter(|(_, d)| *d * 2 > median * 3).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(number: u64, t: i64) -> FrameRecord {
        FrameRecord { number: Some(number), ..FrameRecord::at(t) }
    }

    #[test]
    fn long_intervals_are_found() {
        let frames = [frame(1, 0), frame(2, 33), frame(3, 66), frame(4, 166), frame(5, 199)];
        assert_eq!(long_frame_intervals(&frames), [(3, 100)]);
        assert!(long_frame_intervals(&frames[..1]).is_empty());
    }

    #[test]
    fn frames_are_numbered_deduplicated_and_checked() {
        let mut log = LoadedLog {
            frame_records: vec![frame(2, 50), frame(1, 10), frame(2, 50)],
            ..LoadedLog::default()
        };
        let frames = log.frames().unwrap();
        assert_eq!(frames.iter().map(|f| f.number).collect::<Vec<_>>(), [Some(1), Some(2)]);
        log.frame_records.push(frame(1, 11));
        assert!(matches!(log.frames(), Err(LoadError::ConflictingFrames(1))));
        let unnumbered = LoadedLog {
            frame_records: vec![FrameRecord::at(5), FrameRecord::at(9)],
            ..LoadedLog::default()
        };
        assert_eq!(unnumbered.frames().unwrap()[1].number, Some(2));
    }

    #[test]
    fn split_formats_find_their_partner() {
        let p = |s: &str| PathBuf::from(s);
        assert_eq!(
            partner(&p("/d/gyro.txt"), Format::GyroTxt),
            Some((p("/d/framestamp.txt"), Format::FramestampTxt))
        );
        assert_eq!(
            partner(&p("/d/framestamp.txt"), Format::FramestampTxt),
            Some((p("/d/gyro.txt"), Format::GyroTxt))
        );
        assert_eq!(
            partner(&p("/d/VID_1_gyro.csv"), Format::OpenCameraGyro),
            Some((p("/d/VID_1_timestamps.csv"), Format::OpenCameraTimestamps))
        );
        assert_eq!(partner(&p("/d/rates.txt"), Format::GyroTxt), None);
        assert_eq!(partner(&p("/d/log.txt"), Format::HalDump), None);
    }
}
