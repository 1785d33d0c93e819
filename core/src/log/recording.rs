//! The gyrofuse recording format: one versioned, line-oriented text file that carries all a
//! replay needs — camera characteristics, per-frame capture results and gyro events — so that
//! nothing is guessed. A writer sits beside the reader; write → read is lossless (floats are
//! written in Rust's shortest round-trip form and parsed back to the same bits; infinities and
//! −0 included, a NaN keeps its sign but not its payload, which carries no value). Specification
//! with a worked example: `docs/recording-format.md`.
//!
//! ```text
//! gyrofuse-recording 1
//! # Xiaomi Mi CC9 Pro, back camera
//! camera stream_size 800 600
//! camera stream_intrinsics 573.8534 575.0448 406.0101 309.0112 -0.6974
//! camera sensor_orientation 90
//! camera lens_facing back
//! camera readout_time_ns 33312000
//! frame 4328040426246000 number=1 exposure_ns=5248000
//! gyro 4328040426741000 0.003973 0.038338 0.014778
//! ```

use core::fmt::{self, Write};

use super::{
    CameraRecord, FrameRecord, GyroKind, LineParser, LogErrorKind, Record, TimestampSource,
};
use crate::camera::{LensFacing, ReadoutDirection, Rect, RowInstant};
use crate::gyro::GyroSample;

/// First token of a gyrofuse recording.
pub const MAGIC: &str = "gyrofuse-recording";
/// The version this reader reads and the writer writes.
pub const VERSION: u32 = 1;

/// Parser of recording lines. The first line that is not a comment must be
/// `gyrofuse-recording 1`; otherwise it is refused with [`LogErrorKind::BadMagic`] and the rest
/// is read as version 1.
#[derive(Clone, Copy, Debug, Default)]
pub struct RecordingParser {
    seen_magic: bool,
}

impl LineParser for RecordingParser {
    fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
        let line = line.trim();
        if line.starts_with('#') {
            return Ok(None);
        }
        let mut f = line.split_ascii_whitespace();
        let keyword = f.next().unwrap_or_default();
        if !self.seen_magic {
            self.seen_magic = true;
            return if keyword == MAGIC && f.next() == Some("1") && f.next().is_none() {
                Ok(None)
            } else {
                Err(LogErrorKind::BadMagic)
            };
        }
        let record = match keyword {
            "gyro" => Record::Gyro(gyro(&mut f)?, GyroKind::Calibrated),
            "gyro_uncal" => Record::Gyro(gyro(&mut f)?, GyroKind::Uncalibrated),
            "frame" => Record::Frame(frame(&mut f)?),
            "camera" => Record::Camera(camera(&mut f)?),
            _ => return Err(LogErrorKind::UnknownLine),
        };
        if f.next().is_some() {
            return Err(LogErrorKind::ExtraField);
        }
        Ok(Some(record))
    }
}

fn int<'a, T: core::str::FromStr>(
    f: &mut impl Iterator<Item = &'a str>,
    name: &'static str,
) -> Result<T, LogErrorKind> {
    f.next()
        .ok_or(LogErrorKind::MissingField(name))?
        .parse()
        .map_err(|_| LogErrorKind::BadNumber(name))
}

fn float<'a>(
    f: &mut impl Iterator<Item = &'a str>,
    name: &'static str,
) -> Result<f64, LogErrorKind> {
    f.next()
        .ok_or(LogErrorKind::MissingField(name))?
        .parse()
        .map_err(|_| LogErrorKind::BadNumber(name))
}

fn floats<'a, const K: usize>(
    f: &mut impl Iterator<Item = &'a str>,
    name: &'static str,
) -> Result<[f64; K], LogErrorKind> {
    let mut out = [0.0; K];
    for slot in &mut out {
        *slot = float(f, name)?;
    }
    Ok(out)
}

/// A time field: a plain integer of ns, negative ones included (the writer writes whatever a
/// source delivered; the history judges it).
fn time(s: &str, name: &'static str) -> Result<i64, LogErrorKind> {
    let digits = s.strip_prefix('-').unwrap_or(s);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(LogErrorKind::BadNumber(name));
    }
    s.parse().map_err(|_| LogErrorKind::BadNumber(name))
}

/// A duration field: a plain non-negative integer of ns.
fn ns(s: &str, name: &'static str) -> Result<i64, LogErrorKind> {
    time(s, name)
        .ok()
        .filter(|v| *v >= 0 && !s.starts_with('-'))
        .ok_or(LogErrorKind::BadNumber(name))
}

fn gyro<'a>(f: &mut impl Iterator<Item = &'a str>) -> Result<GyroSample, LogErrorKind> {
    let t = time(f.next().ok_or(LogErrorKind::MissingField("t_ns"))?, "t_ns")?;
    Ok(GyroSample::new(t, floats::<3>(f, "rate")?))
}

fn frame<'a>(f: &mut impl Iterator<Item = &'a str>) -> Result<FrameRecord, LogErrorKind> {
    let t = time(f.next().ok_or(LogErrorKind::MissingField("timestamp_ns"))?, "timestamp_ns")?;
    let mut r = FrameRecord::at(t);
    for field in f {
        let (key, value) = field.split_once('=').ok_or(LogErrorKind::BadValue("frame field"))?;
        let taken = match key {
            "number" => r
                .number
                .replace(value.parse().map_err(|_| LogErrorKind::BadNumber("number"))?)
                .is_some(),
            "exposure_ns" => r.exposure_ns.replace(ns(value, "exposure_ns")?).is_some(),
            "frame_duration_ns" => {
                r.frame_duration_ns.replace(ns(value, "frame_duration_ns")?).is_some()
            }
            "skew_ns" => r.rolling_shutter_skew_ns.replace(ns(value, "skew_ns")?).is_some(),
            "intrinsics" => {
                let mut parts = value.split(',');
                let k = floats::<5>(&mut parts, "intrinsics")?;
                if parts.next().is_some() {
                    return Err(LogErrorKind::BadNumber("intrinsics"));
                }
                r.intrinsics.replace(k).is_some()
            }
            _ => return Err(LogErrorKind::BadValue("frame field")),
        };
        if taken {
            return Err(LogErrorKind::Conflict("frame field"));
        }
    }
    Ok(r)
}

fn rect<'a>(
    f: &mut impl Iterator<Item = &'a str>,
    name: &'static str,
) -> Result<Rect, LogErrorKind> {
    let [l, t, w, h] = floats::<4>(f, name)?;
    Ok(Rect::new(l, t, w, h))
}

fn camera<'a>(f: &mut impl Iterator<Item = &'a str>) -> Result<CameraRecord, LogErrorKind> {
    let key = f.next().ok_or(LogErrorKind::MissingField("camera key"))?;
    Ok(match key {
        "stream_size" => {
            CameraRecord::StreamSize { width: int(f, "width")?, height: int(f, "height")? }
        }
        "intrinsic_calibration" => {
            CameraRecord::IntrinsicCalibration(floats::<5>(f, "intrinsic_calibration")?)
        }
        "stream_intrinsics" => CameraRecord::StreamIntrinsics(floats::<5>(f, "stream_intrinsics")?),
        "pre_correction_active_array" => {
            CameraRecord::PreCorrectionActiveArray(rect(f, "pre_correction_active_array")?)
        }
        "active_array" => CameraRecord::ActiveArray(rect(f, "active_array")?),
        "crop_region" => CameraRecord::CropRegion(rect(f, "crop_region")?),
        "sensor_orientation" => CameraRecord::SensorOrientation(int(f, "sensor_orientation")?),
        "lens_facing" => CameraRecord::LensFacing(match f.next() {
            Some("back") => LensFacing::Back,
            Some("front") => LensFacing::Front,
            Some(_) => return Err(LogErrorKind::BadValue("lens_facing")),
            None => return Err(LogErrorKind::MissingField("lens_facing")),
        }),
        "pose_rotation" => CameraRecord::PoseRotation(floats::<4>(f, "pose_rotation")?),
        "distortion" => CameraRecord::Distortion(floats::<5>(f, "distortion")?),
        "timestamp_source" => CameraRecord::TimestampSource(match f.next() {
            Some("realtime") => TimestampSource::Realtime,
            Some("unknown") => TimestampSource::Unknown,
            Some(_) => return Err(LogErrorKind::BadValue("timestamp_source")),
            None => return Err(LogErrorKind::MissingField("timestamp_source")),
        }),
        "readout_time_ns" => CameraRecord::ReadoutTimeNs(ns(
            f.next().ok_or(LogErrorKind::MissingField("readout_time_ns"))?,
            "readout_time_ns",
        )?),
        "readout_direction" => CameraRecord::ReadoutDirection(match f.next() {
            Some("top-to-bottom") => ReadoutDirection::TopToBottom,
            Some("bottom-to-top") => ReadoutDirection::BottomToTop,
            Some(_) => return Err(LogErrorKind::BadValue("readout_direction")),
            None => return Err(LogErrorKind::MissingField("readout_direction")),
        }),
        "row_instant" => CameraRecord::RowInstant(match f.next() {
            Some("exposure-start") => RowInstant::ExposureStart,
            Some("mid-exposure") => RowInstant::MidExposure,
            Some(_) => return Err(LogErrorKind::BadValue("row_instant")),
            None => return Err(LogErrorKind::MissingField("row_instant")),
        }),
        "gyro_time_offset_ns" => CameraRecord::GyroTimeOffsetNs(int(f, "gyro_time_offset_ns")?),
        "axis_map" => {
            let m = floats::<9>(f, "axis_map")?;
            CameraRecord::AxisMap([[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]])
        }
        _ => return Err(LogErrorKind::BadValue("camera key")),
    })
}

/// A real as the recording writes it: Rust's shortest round-trip form (`{:?}`), and a NaN with its
/// sign (`-NaN`), which `{:?}` drops. A NaN's payload bits carry no value and are not kept.
struct Real(f64);

impl fmt::Display for Real {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            v if v.is_nan() && v.is_sign_negative() => f.write_str("-NaN"),
            v => write!(f, "{v:?}"),
        }
    }
}

/// Writes the first line, `gyrofuse-recording 1`.
pub fn write_header(out: &mut impl Write) -> fmt::Result {
    writeln!(out, "{MAGIC} {VERSION}")
}

/// Writes one record as one line (floats in shortest round-trip form).
pub fn write_record(out: &mut impl Write, record: &Record) -> fmt::Result {
    match record {
        Record::Gyro(s, kind) => {
            let keyword = match kind {
                GyroKind::Calibrated => "gyro",
                GyroKind::Uncalibrated => "gyro_uncal",
            };
            let [x, y, z] = s.rate.map(Real);
            writeln!(out, "{keyword} {} {x} {y} {z}", s.t_ns)
        }
        Record::Frame(r) => {
            write!(out, "frame {}", r.timestamp_ns)?;
            if let Some(n) = r.number {
                write!(out, " number={n}")?;
            }
            for (key, value) in [
                ("exposure_ns", r.exposure_ns),
                ("frame_duration_ns", r.frame_duration_ns),
                ("skew_ns", r.rolling_shutter_skew_ns),
            ] {
                if let Some(v) = value {
                    write!(out, " {key}={v}")?;
                }
            }
            if let Some(k) = r.intrinsics {
                let [fx, fy, cx, cy, s] = k.map(Real);
                write!(out, " intrinsics={fx},{fy},{cx},{cy},{s}")?;
            }
            writeln!(out)
        }
        Record::Camera(c) => {
            out.write_str("camera ")?;
            write_camera(out, c)?;
            writeln!(out)
        }
    }
}

fn write_floats(out: &mut impl Write, values: &[f64]) -> fmt::Result {
    values.iter().try_for_each(|v| write!(out, " {}", Real(*v)))
}

fn write_camera(out: &mut impl Write, c: &CameraRecord) -> fmt::Result {
    let rect = |out: &mut dyn Write, name: &str, r: &Rect| -> fmt::Result {
        let [l, t, w, h] = [r.left, r.top, r.width, r.height].map(Real);
        write!(out, "{name} {l} {t} {w} {h}")
    };
    match c {
        CameraRecord::StreamSize { width, height } => write!(out, "stream_size {width} {height}"),
        CameraRecord::IntrinsicCalibration(k) => {
            out.write_str("intrinsic_calibration")?;
            write_floats(out, k)
        }
        CameraRecord::StreamIntrinsics(k) => {
            out.write_str("stream_intrinsics")?;
            write_floats(out, k)
        }
        CameraRecord::PreCorrectionActiveArray(r) => rect(out, "pre_correction_active_array", r),
        CameraRecord::ActiveArray(r) => rect(out, "active_array", r),
        CameraRecord::CropRegion(r) => rect(out, "crop_region", r),
        CameraRecord::SensorOrientation(d) => write!(out, "sensor_orientation {d}"),
        CameraRecord::LensFacing(LensFacing::Back) => out.write_str("lens_facing back"),
        CameraRecord::LensFacing(LensFacing::Front) => out.write_str("lens_facing front"),
        CameraRecord::PoseRotation(q) => {
            out.write_str("pose_rotation")?;
            write_floats(out, q)
        }
        CameraRecord::Distortion(k) => {
            out.write_str("distortion")?;
            write_floats(out, k)
        }
        CameraRecord::TimestampSource(TimestampSource::Realtime) => {
            out.write_str("timestamp_source realtime")
        }
        CameraRecord::TimestampSource(TimestampSource::Unknown) => {
            out.write_str("timestamp_source unknown")
        }
        CameraRecord::ReadoutTimeNs(v) => write!(out, "readout_time_ns {v}"),
        CameraRecord::ReadoutDirection(ReadoutDirection::TopToBottom) => {
            out.write_str("readout_direction top-to-bottom")
        }
        CameraRecord::ReadoutDirection(ReadoutDirection::BottomToTop) => {
            out.write_str("readout_direction bottom-to-top")
        }
        CameraRecord::RowInstant(RowInstant::ExposureStart) => {
            out.write_str("row_instant exposure-start")
        }
        CameraRecord::RowInstant(RowInstant::MidExposure) => {
            out.write_str("row_instant mid-exposure")
        }
        CameraRecord::GyroTimeOffsetNs(v) => write!(out, "gyro_time_offset_ns {v}"),
        CameraRecord::AxisMap(m) => {
            out.write_str("axis_map")?;
            m.iter().try_for_each(|row| write_floats(out, row))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{LogError, TextReader};
    use core::f64::consts::FRAC_1_SQRT_2;
    use std::string::String;
    use std::vec::Vec;

    fn all_kinds() -> Vec<Record> {
        let rect = Rect::new(8.0, 4.0, 4000.0, 3000.0);
        std::vec![
            Record::Camera(CameraRecord::StreamSize { width: 1920, height: 1080 }),
            Record::Camera(CameraRecord::IntrinsicCalibration([
                3000.1, 2999.9, 2000.5, 1500.25, -0.5
            ])),
            Record::Camera(CameraRecord::StreamIntrinsics([
                573.8534, 575.0448, 406.0101, 309.0112, -0.6974
            ])),
            Record::Camera(CameraRecord::PreCorrectionActiveArray(rect)),
            Record::Camera(CameraRecord::ActiveArray(rect)),
            Record::Camera(CameraRecord::CropRegion(Rect::new(0.0, 375.0, 4000.0, 2250.0))),
            Record::Camera(CameraRecord::SensorOrientation(270)),
            Record::Camera(CameraRecord::LensFacing(LensFacing::Front)),
            Record::Camera(CameraRecord::LensFacing(LensFacing::Back)),
            Record::Camera(CameraRecord::PoseRotation([FRAC_1_SQRT_2, -FRAC_1_SQRT_2, 0.0, 0.0])),
            Record::Camera(CameraRecord::Distortion([0.1, -0.02, 1e-3, 5e-5, -6e-6])),
            Record::Camera(CameraRecord::TimestampSource(TimestampSource::Realtime)),
            Record::Camera(CameraRecord::TimestampSource(TimestampSource::Unknown)),
            Record::Camera(CameraRecord::ReadoutTimeNs(33_312_000)),
            Record::Camera(CameraRecord::ReadoutDirection(ReadoutDirection::BottomToTop)),
            Record::Camera(CameraRecord::ReadoutDirection(ReadoutDirection::TopToBottom)),
            Record::Camera(CameraRecord::RowInstant(RowInstant::MidExposure)),
            Record::Camera(CameraRecord::RowInstant(RowInstant::ExposureStart)),
            Record::Camera(CameraRecord::GyroTimeOffsetNs(-1_250_000)),
            Record::Camera(CameraRecord::AxisMap([
                [0.0, -1.0, 0.0],
                [-1.0, 0.0, 0.0],
                [0.0, 0.0, -1.0]
            ])),
            Record::Frame(FrameRecord::at(0)),
            Record::Frame(FrameRecord::at(i64::MIN)),
            Record::Gyro(GyroSample::new(-5, [0.0; 3]), GyroKind::Calibrated),
            Record::Frame(FrameRecord {
                number: Some(7),
                timestamp_ns: i64::MAX,
                exposure_ns: Some(5_248_000),
                frame_duration_ns: Some(33_333_333),
                rolling_shutter_skew_ns: Some(0),
                intrinsics: Some([1.0, 2.0, 3.5, -4.25, 1e-300]),
            }),
            Record::Gyro(
                GyroSample::new(4_328_040_426_741_000, [0.003973, -0.038338, 1e-310]),
                GyroKind::Calibrated
            ),
            Record::Gyro(
                GyroSample::new(1, [f64::NAN, f64::INFINITY, -0.0]),
                GyroKind::Uncalibrated
            ),
            Record::Gyro(
                GyroSample::new(2, [-f64::NAN, f64::NEG_INFINITY, f64::MIN_POSITIVE]),
                GyroKind::Calibrated
            ),
        ]
    }

    fn write_all(records: &[Record]) -> String {
        let mut text = String::new();
        write_header(&mut text).unwrap();
        for r in records {
            write_record(&mut text, r).unwrap();
        }
        text
    }

    fn read_all(text: &str) -> (Vec<Record>, Vec<LogError>) {
        let mut reader = TextReader::<_, 512>::new(RecordingParser::default());
        let (mut records, mut errors) = (Vec::new(), Vec::new());
        let mut sink = |r: Result<Record, LogError>| match r {
            Ok(r) => records.push(r),
            Err(e) => errors.push(e),
        };
        reader.feed(text.as_bytes(), &mut sink);
        reader.finish(&mut sink);
        (records, errors)
    }

    /// Bit-exact equality (NaN == NaN, 0.0 != -0.0) through the writer's own text, which is
    /// unique per bit pattern.
    fn same(a: &[Record], b: &[Record]) -> bool {
        write_all(a) == write_all(b) && a.len() == b.len()
    }

    #[test]
    fn write_then_read_is_lossless_for_every_record_kind() {
        let records = all_kinds();
        let text = write_all(&records);
        let (back, errors) = read_all(&text);
        assert!(errors.is_empty(), "{errors:?}");
        assert!(same(&records, &back), "{text}");
        // And exactly so: the gyro sample's rates keep their bits.
        for i in [25, 26] {
            let (Record::Gyro(a, _), Record::Gyro(b, _)) = (records[i], back[i]) else { panic!() };
            assert!(
                a.rate.iter().zip(b.rate).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn the_header_is_required_and_versioned() {
        let (_, errors) = read_all("gyrofuse-recording 2\ngyro 1 0 0 0\n");
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].kind, LogErrorKind::BadMagic);
        let (records, errors) = read_all("# a comment first\ngyrofuse-recording 1\ngyro 1 0 0 0\n");
        assert!(errors.is_empty() && records.len() == 1);
        let (_, errors) = read_all("gyro 1 0 0 0\n");
        assert_eq!(errors[0].kind, LogErrorKind::BadMagic);
    }

    #[test]
    fn malformed_lines_are_refused_and_reading_goes_on() {
        let text = "gyrofuse-recording 1\n\
                    gyro 1 0 0\n\
                    gyro --1 0 0 0\n\
                    gyro 1e3 0 0 0\n\
                    gyro 5 0 0 0 0\n\
                    frame 10 number=1 number=2\n\
                    frame 10 speed=3\n\
                    frame 10 intrinsics=1,2,3\n\
                    camera lens_facing sideways\n\
                    camera warp_drive 9\n\
                    teleport 3\n\
                    gyro 9 0.5 0.25 0.125\n";
        let (records, errors) = read_all(text);
        let kinds: Vec<LogErrorKind> = errors.iter().map(|e| e.kind).collect();
        assert_eq!(
            kinds,
            [
                LogErrorKind::MissingField("rate"),
                LogErrorKind::BadNumber("t_ns"),
                LogErrorKind::BadNumber("t_ns"),
                LogErrorKind::ExtraField,
                LogErrorKind::Conflict("frame field"),
                LogErrorKind::BadValue("frame field"),
                LogErrorKind::MissingField("intrinsics"),
                LogErrorKind::BadValue("lens_facing"),
                LogErrorKind::BadValue("camera key"),
                LogErrorKind::UnknownLine,
            ]
        );
        assert_eq!(errors[0].position, crate::log::Position::Line(2));
        assert_eq!(
            records,
            [Record::Gyro(GyroSample::new(9, [0.5, 0.25, 0.125]), GyroKind::Calibrated)]
        );
    }
}
