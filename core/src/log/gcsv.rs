//! Gyroflow's `.gcsv` IMU log: a magic first line, `key,value` header rows, a column header,
//! then one CSV row per sample.
//!
//! ```text
//! GYROFLOW IMU LOG
//! version,1.3
//! id,potatocam_mark1
//! orientation,YxZ
//! frame_readout_time,15.23
//! frame_readout_direction,0
//! tscale,0.001
//! gscale,0.00122173047
//! ascale,0.00048828125
//! t,gx,gy,gz,ax,ay,az
//! 0,39,86,183,-1137,-15689,-2986
//! ```
//!
//! What the rows mean (Gyroflow's format description, `docs.gyroflow.xyz`
//! `technical-details/gcsv-format.md`, and its reader, `AdrianEddy/telemetry-parser`
//! `src/gyroflow/gcsv.rs`, whose defaults are the ones used here):
//! - First line `GYROFLOW IMU LOG` or `CAMERA IMU LOG` (anything after it on that line is ignored,
//!   as Gyroflow compares only that prefix); otherwise [`LogErrorKind::BadMagic`]. The parser then
//!   reads on as if the line had been right, so a damaged first line costs only that line.
//! - Header rows `key,value` until a row whose first field is `t` or `time`. A key starts with a
//!   letter or `_`; the value is everything after the first comma, trimmed, so free text may hold
//!   commas. Unknown keys (`note`, `fwversion`, `lens_info`, …) and the free-text keys `version`,
//!   `id`, `vendor`, `lensprofile` carry no record. A key given twice takes its last value, as in
//!   Gyroflow. A row before the column header that is not a header (e.g. a data row: its first
//!   field is a number) is [`LogErrorKind::UnknownLine`]: Gyroflow would read it as data, this
//!   reader requires the column header.
//! - `tscale` (default 0.001): `t · tscale` is the time in seconds, computed exactly from the
//!   decimal text ([`Decimal::times`], then rounded to the nearest ns, ties to even).
//! - `gscale` (default 1): `raw · gscale` is the rate in rad/s. Gyroflow's reader converts with the
//!   same factor (it stores `π / (180 · gscale)` as a divisor to reach deg/s).
//! - `ascale` (→ g) and `mscale` (→ gauss) are checked but not used: accelerometer and
//!   magnetometer columns are parsed for validity and dropped.
//! - Every scale must be a finite positive number, else [`LogErrorKind::BadHeader`] with the key's
//!   name. Gyroflow's reader panics on a malformed scale; this one refuses the row and keeps the
//!   previous value (the default if none).
//! - `frame_readout_time`, ms as a decimal → [`CameraRecord::ReadoutTimeNs`] (exact; 0 is a
//!   global shutter). Malformed or signed: [`LogErrorKind::BadHeader`].
//! - `frame_readout_direction` → [`CameraRecord::ReadoutDirection`]: `0`, `TopToBottom` → top to
//!   bottom; `1`, `180`, `BottomToTop` → bottom to top. Gyroflow also knows `2`, `270`,
//!   `LeftToRight` and `3`, `90`, `RightToLeft`, which gyrofuse's camera model cannot represent
//!   (Gyroflow itself only corrects 0 and 1): those and any other value are
//!   [`LogErrorKind::BadValue`].
//! - The column header row gives [`CameraRecord::AxisMap`]`(`[`GYROFLOW_TO_CAMERA`]`)`: the map
//!   from the axes the samples are emitted in to gyrofuse's camera axes.
//! - Data rows `t,gx,gy,gz`, optionally `,ax,ay,az` and then `,mx,my,mz` (4, 7 or 10 fields, not
//!   tied to the column header's names): a [`Record::Gyro`] with [`GyroKind::Calibrated`]. Missing
//!   fields are [`LogErrorKind::MissingField`], more than 10 [`LogErrorKind::ExtraField`], a bad
//!   number [`LogErrorKind::BadNumber`], a bad time [`LogErrorKind::BadTimestamp`] (times are
//!   unsigned: a leading sign is refused). Non-finite rates (`nan`, `inf`) are passed on: the
//!   [`crate::GyroHistory`] rejects them. No CSV quoting.
//!
//! # Orientation and axes
//! `orientation` (default `xzY`) is three letters from `XYZxyz`; lowercase negates. Letter `i`
//! names the IMU axis that becomes output axis `i`: `YxZ` means `out = (imu_y, -imu_x, imu_z)`
//! (Gyroflow's `IMUTransforms::orient`, `gyroflow/gyroflow`
//! `src/core/gyro_source/imu_transforms.rs`,
//! and telemetry-parser's `Vector3::orient`). Each axis must appear once, else
//! [`LogErrorKind::BadHeader`]`("orientation")`.
//!
//! Gyroflow applies the string to the raw rates and from then on treats them as right-handed
//! rates in its camera frame, whose axes (its format description's figure) are x right, y up and
//! z out of the back of the camera, towards the operator; the lens looks along −z. This reader
//! does the same: **samples are emitted after the orientation, in Gyroflow's camera axes**, in
//! rad/s. The [`CameraRecord::AxisMap`] it emits is then not the orientation string but the fixed
//! proper rotation from Gyroflow's camera axes to gyrofuse's (OpenCV's: x right, y down, z along
//! the optical axis), `diag(1, −1, −1)`; applying the string's matrix a second time would be
//! wrong. [`GcsvParser::orientation`] gives the string's matrix for anyone who wants the raw axes
//! back (`raw = Oᵀ · sample`).
//!
//! Improper strings (determinant −1) are accepted, as Gyroflow accepts them: its default `xzY` is
//! one, its "guess IMU orientation" tries all 48 signed permutations, and some cameras' readers
//! use such strings (their IMUs log rates of the other handedness, which the string undoes).
//! Because the string is applied here, the emitted axis map stays a proper rotation whatever the
//! string's handedness.
//!
//! ```
//! use gyrofuse_core::log::gcsv::{GcsvParser, GYROFLOW_TO_CAMERA};
//! use gyrofuse_core::log::{CameraRecord, LogError, Record, TextReader};
//!
//! let log = b"GYROFLOW IMU LOG\nversion,1.3\norientation,XYZ\ntscale,0.000001\ngscale,0.5\n\
//!             t,gx,gy,gz\n1000,0.2,0,-0.4\n";
//! let mut reader: TextReader<GcsvParser> = TextReader::new(GcsvParser::new());
//! let mut out: Vec<Result<Record, LogError>> = Vec::new();
//! let mut sink = |r| out.push(r);
//! reader.feed(log, &mut sink);
//! reader.finish(&mut sink);
//! assert_eq!(out[0], Ok(Record::Camera(CameraRecord::AxisMap(GYROFLOW_TO_CAMERA))));
//! let Ok(Record::Gyro(sample, _)) = out[1] else { panic!() };
//! assert_eq!((sample.t_ns, sample.rate), (1_000_000, [0.1, 0.0, -0.2]));
//! ```

use super::timestamp::{self, Decimal, TimeUnit};
use super::{CameraRecord, GyroKind, LineParser, LogErrorKind, Record};
use crate::camera::ReadoutDirection;
use crate::gyro::GyroSample;

/// The rotation from Gyroflow's camera axes (x right, y up, z towards the operator) to
/// gyrofuse's camera axes (x right, y down, z along the optical axis): `ω_cam = M ω_gyroflow`.
pub const GYROFLOW_TO_CAMERA: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];

/// Parser of `.gcsv` lines (see the [module documentation](self)).
#[derive(Clone, Copy, Debug)]
pub struct GcsvParser {
    state: State,
    orientation: Orientation,
    /// `None`: the default 0.001, i.e. `t` in ms.
    tscale: Option<Decimal>,
    gscale: f64,
}

impl GcsvParser {
    /// A parser at the start of a file, with Gyroflow's defaults (`xzY`, `tscale` 0.001,
    /// `gscale` 1).
    pub const fn new() -> Self {
        Self { state: State::Magic, orientation: Orientation::DEFAULT, tscale: None, gscale: 1.0 }
    }

    /// The orientation string's signed permutation `O`, row-major: emitted rates are
    /// `O · raw · gscale`.
    pub fn orientation(&self) -> [[f64; 3]; 3] {
        self.orientation.matrix()
    }

    /// The gyro scale: raw value → rad/s.
    pub fn gscale(&self) -> f64 {
        self.gscale
    }

    /// Whether the column header has been read (rows are now data).
    pub fn in_data(&self) -> bool {
        self.state == State::Data
    }

    fn header_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
        let (key, value) = match line.split_once(',') {
            Some((k, v)) => (k.trim(), v.trim()),
            None => (line.trim(), ""),
        };
        if key == "t" || key == "time" {
            self.state = State::Data;
            return Ok(Some(Record::Camera(CameraRecord::AxisMap(GYROFLOW_TO_CAMERA))));
        }
        if !key.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            return Err(LogErrorKind::UnknownLine);
        }
        match key {
            "orientation" => {
                self.orientation =
                    Orientation::parse(value).ok_or(LogErrorKind::BadHeader("orientation"))?;
            }
            "tscale" => {
                let scale = Decimal::parse(value).ok().filter(|d| !d.is_zero());
                self.tscale = Some(scale.ok_or(LogErrorKind::BadHeader("tscale"))?);
            }
            "gscale" => self.gscale = positive(value).ok_or(LogErrorKind::BadHeader("gscale"))?,
            // Checked so that a damaged header is reported, though the columns are dropped.
            "ascale" => {
                positive(value).ok_or(LogErrorKind::BadHeader("ascale"))?;
            }
            "mscale" => {
                positive(value).ok_or(LogErrorKind::BadHeader("mscale"))?;
            }
            "frame_readout_time" => {
                let ns = timestamp::parse(value, TimeUnit::Millis)
                    .map_err(|_| LogErrorKind::BadHeader("frame_readout_time"))?;
                return Ok(Some(Record::Camera(CameraRecord::ReadoutTimeNs(ns))));
            }
            "frame_readout_direction" => {
                let direction = readout_direction(value)
                    .ok_or(LogErrorKind::BadValue("frame_readout_direction"))?;
                return Ok(Some(Record::Camera(CameraRecord::ReadoutDirection(direction))));
            }
            _ => {}
        }
        Ok(None)
    }

    fn data_line(&self, line: &str) -> Result<Record, LogErrorKind> {
        let mut fields = line.split(',').map(str::trim).peekable();
        let t = fields.next().ok_or(LogErrorKind::MissingField("t"))?;
        let t = Decimal::parse(t).map_err(|e| LogErrorKind::BadTimestamp("t", e))?;
        let t_ns = match &self.tscale {
            Some(scale) => t.times(scale).to_ns(TimeUnit::Seconds),
            None => t.to_ns(TimeUnit::Millis),
        }
        .map_err(|e| LogErrorKind::BadTimestamp("t", e))?;
        let raw = vector(&mut fields, ["gx", "gy", "gz"])?;
        for names in [["ax", "ay", "az"], ["mx", "my", "mz"]] {
            if fields.peek().is_none() {
                break;
            }
            vector(&mut fields, names)?;
        }
        if fields.next().is_some() {
            return Err(LogErrorKind::ExtraField);
        }
        let rate = self.orientation.apply(raw.map(|v| v * self.gscale));
        Ok(Record::Gyro(GyroSample::new(t_ns, rate), GyroKind::Calibrated))
    }
}

impl Default for GcsvParser {
    fn default() -> Self {
        Self::new()
    }
}

impl LineParser for GcsvParser {
    fn parse_line(&mut self, line: &str) -> Result<Option<Record>, LogErrorKind> {
        match self.state {
            State::Magic => {
                self.state = State::Header;
                let first = line.strip_prefix('\u{feff}').unwrap_or(line).trim_start();
                if first.starts_with("GYROFLOW IMU LOG") || first.starts_with("CAMERA IMU LOG") {
                    Ok(None)
                } else {
                    Err(LogErrorKind::BadMagic)
                }
            }
            State::Header => self.header_line(line),
            State::Data => self.data_line(line).map(Some),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// The next line is the first.
    Magic,
    /// Header rows until the column header.
    Header,
    /// Data rows.
    Data,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Axis {
    X,
    Y,
    Z,
}

/// Output axis `i` is `±` IMU axis `self.0[i]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Orientation([(Axis, bool); 3]);

impl Orientation {
    /// `xzY`: Gyroflow's default when a log gives none.
    const DEFAULT: Self = Self([(Axis::X, true), (Axis::Z, true), (Axis::Y, false)]);

    fn parse(text: &str) -> Option<Self> {
        let &[a, b, c] = text.as_bytes() else { return None };
        let mut seen = [false; 3];
        let mut out = [(Axis::X, false); 3];
        for (slot, letter) in out.iter_mut().zip([a, b, c]) {
            let axis = match letter.to_ascii_uppercase() {
                b'X' => Axis::X,
                b'Y' => Axis::Y,
                b'Z' => Axis::Z,
                _ => return None,
            };
            let once = seen.get_mut(axis as usize)?;
            if *once {
                return None;
            }
            *once = true;
            *slot = (axis, letter.is_ascii_lowercase());
        }
        Some(Self(out))
    }

    fn apply(self, [x, y, z]: [f64; 3]) -> [f64; 3] {
        self.0.map(|(axis, negate)| {
            let v = match axis {
                Axis::X => x,
                Axis::Y => y,
                Axis::Z => z,
            };
            if negate { -v } else { v }
        })
    }

    fn matrix(self) -> [[f64; 3]; 3] {
        self.0.map(|(axis, negate)| {
            let mut row = [0.0; 3];
            if let Some(v) = row.get_mut(axis as usize) {
                *v = if negate { -1.0 } else { 1.0 };
            }
            row
        })
    }
}

/// A finite positive number.
fn positive(text: &str) -> Option<f64> {
    text.parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0)
}

fn readout_direction(text: &str) -> Option<ReadoutDirection> {
    match text {
        "0" | "TopToBottom" => Some(ReadoutDirection::TopToBottom),
        "1" | "180" | "BottomToTop" => Some(ReadoutDirection::BottomToTop),
        // 2 / 270 / LeftToRight and 3 / 90 / RightToLeft: columns, not rows, read in order.
        _ => None,
    }
}

/// Three numbers named `names` from `fields`.
fn vector<'a>(
    fields: &mut impl Iterator<Item = &'a str>,
    names: [&'static str; 3],
) -> Result<[f64; 3], LogErrorKind> {
    let mut v = [0.0f64; 3];
    for (name, slot) in names.into_iter().zip(v.iter_mut()) {
        let text = fields.next().ok_or(LogErrorKind::MissingField(name))?;
        *slot = text.parse().map_err(|_| LogErrorKind::BadNumber(name))?;
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::TimestampError;
    use std::vec::Vec;

    type Out = Vec<Result<Record, (u64, LogErrorKind)>>;

    fn read(text: &str) -> Out {
        crate::log::read_text(GcsvParser::new(), text)
    }

    fn gyro(t_ns: i64, rate: [f64; 3]) -> Result<Record, (u64, LogErrorKind)> {
        Ok(Record::Gyro(GyroSample::new(t_ns, rate), GyroKind::Calibrated))
    }

    const AXIS_MAP: Result<Record, (u64, LogErrorKind)> =
        Ok(Record::Camera(CameraRecord::AxisMap(GYROFLOW_TO_CAMERA)));

    /// One header row, then the column header and one data row, through a fresh parser.
    fn header(row: &str) -> Out {
        read(&std::format!("GYROFLOW IMU LOG\n{row}\nt,gx,gy,gz\n1,1,2,3\n"))
    }

    fn data(row: &str) -> Result<Option<Record>, LogErrorKind> {
        let mut p = GcsvParser::new();
        assert_eq!(p.parse_line("CAMERA IMU LOG"), Ok(None));
        assert_eq!(p.parse_line("orientation,XYZ"), Ok(None));
        assert!(p.parse_line("t,gx,gy,gz,ax,ay,az,mx,my,mz").unwrap().is_some());
        p.parse_line(row)
    }

    #[test]
    fn a_full_log_with_every_known_key() {
        let log = "GYROFLOW IMU LOG\r\nversion,1.3\r\nid,potatocam_mark1\r\norientation,YxZ\r\n\
                   note,a note, with a comma\r\nvendor,potatocam\r\nlensprofile,potatocam/mark1_7_5mm_4k\r\n\
                   frame_readout_time,15.23\r\nframe_readout_direction,1\r\ntscale,0.001\r\n\
                   gscale,0.5\r\nascale,0.00048828125\r\nmscale,0.0006\r\n\r\n\
                   t,gx,gy,gz,ax,ay,az\r\n0,2,4,6,-1137,-15689,-2986\r\n1,-2,0,8,1,2,3\r\n";
        assert_eq!(
            read(log),
            [
                Ok(Record::Camera(CameraRecord::ReadoutTimeNs(15_230_000))),
                Ok(Record::Camera(CameraRecord::ReadoutDirection(ReadoutDirection::BottomToTop))),
                AXIS_MAP,
                // YxZ: (imu_y, -imu_x, imu_z) · gscale.
                gyro(0, [2.0, -1.0, 3.0]),
                gyro(1_000_000, [0.0, 1.0, 4.0]),
            ]
        );
    }

    #[test]
    fn defaults_are_gyroflow_s() {
        // No orientation: xzY = (-imu_x, -imu_z, imu_y); no tscale: ms; no gscale: rad/s.
        let out = read("CAMERA IMU LOG\ntime,gx,gy,gz\n1234567,1,2,3\n");
        assert_eq!(out, [AXIS_MAP, gyro(1_234_567_000_000, [-1.0, -3.0, 2.0])]);
        let p = GcsvParser::default();
        assert_eq!(p.orientation(), [[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]);
        assert_eq!(p.gscale(), 1.0);
        assert!(!p.in_data());
    }

    #[test]
    fn times_are_exact_for_any_tscale() {
        let out = read(
            "GYROFLOW IMU LOG\norientation,XYZ\ntscale,0.000001\nt,gx,gy,gz\n1644159993123457,0,0,0\n",
        );
        assert_eq!(out[1], gyro(1_644_159_993_123_457_000, [0.0; 3]));
        // 1/3 ms written out: rounds to the nearest ns.
        let out = read(
            "GYROFLOW IMU LOG\ntscale,0.00033333333333333333\nt,gx,gy,gz\n3,0,0,0\n10.5,0,0,0\n",
        );
        assert_eq!(out[1], gyro(1_000_000, [0.0; 3]));
        assert_eq!(out[2], gyro(3_500_000, [0.0; 3]));
        let out = read("GYROFLOW IMU LOG\ntscale,1e-9\nt,gx,gy,gz\n9223372036854775807,0,0,0\n");
        assert_eq!(out[1], gyro(i64::MAX, [0.0; 3]));
    }

    #[test]
    fn the_magic_line_forms() {
        for first in [
            "GYROFLOW IMU LOG",
            "CAMERA IMU LOG",
            "\u{feff}GYROFLOW IMU LOG",
            "  CAMERA IMU LOG,,",
            "GYROFLOW IMU LOG v2",
        ] {
            let out = read(&std::format!("{first}\nt,gx,gy,gz\n1,0,0,0\n"));
            assert_eq!(out, [AXIS_MAP, gyro(1_000_000, [0.0; 3])], "{first:?}");
        }
        // Blank lines before the magic are not lines to the parser.
        assert_eq!(read("\n\nGYROFLOW IMU LOG\nt\n"), [AXIS_MAP]);
    }

    #[test]
    fn a_wrong_first_line_is_bad_magic_and_reading_goes_on() {
        let out = read("GYROFLOW LOG\norientation,XYZ\nt,gx,gy,gz\n1,1,2,3\n");
        assert_eq!(
            out,
            [Err((1, LogErrorKind::BadMagic)), AXIS_MAP, gyro(1_000_000, [1.0, 2.0, 3.0])]
        );
        assert_eq!(read("t,gx,gy,gz\n")[0], Err((1, LogErrorKind::BadMagic)));
        assert_eq!(read("version,1.3\n"), [Err((1, LogErrorKind::BadMagic))]);
    }

    #[test]
    fn every_signed_permutation_is_accepted_and_applied_as_its_matrix() {
        let raw = [1.0, 2.0, 3.0];
        let mut count = 0;
        for a in "XYZxyz".chars() {
            for b in "XYZxyz".chars() {
                for c in "XYZxyz".chars() {
                    let text = std::format!("{a}{b}{c}");
                    let o = Orientation::parse(&text);
                    let upper: Vec<char> = text.chars().map(|c| c.to_ascii_uppercase()).collect();
                    let distinct =
                        upper[0] != upper[1] && upper[1] != upper[2] && upper[0] != upper[2];
                    assert_eq!(o.is_some(), distinct, "{text}");
                    let Some(o) = o else { continue };
                    count += 1;
                    let m = o.matrix();
                    let product: Vec<f64> =
                        m.iter().map(|row| row.iter().zip(raw).map(|(m, r)| m * r).sum()).collect();
                    assert_eq!(o.apply(raw).to_vec(), product, "{text}");
                    // An orthogonal matrix: Oᵀ O = I.
                    for i in 0..3 {
                        for j in 0..3 {
                            let dot: f64 = (0..3).map(|k| m[k][i] * m[k][j]).sum();
                            assert_eq!(dot, if i == j { 1.0 } else { 0.0 });
                        }
                    }
                }
            }
        }
        assert_eq!(count, 48);
    }

    #[test]
    fn the_orientation_letter_says_which_imu_axis_lands_where() {
        let row = |o: &str| header(&std::format!("orientation,{o}"))[1];
        assert_eq!(row("XYZ"), gyro(1_000_000, [1.0, 2.0, 3.0]));
        assert_eq!(row("ZXY"), gyro(1_000_000, [3.0, 1.0, 2.0]));
        assert_eq!(row("yzX"), gyro(1_000_000, [-2.0, -3.0, 1.0]));
        // Improper (determinant -1), like Gyroflow's own default: accepted.
        assert_eq!(row("xyz"), gyro(1_000_000, [-1.0, -2.0, -3.0]));
        // The axis map stays the fixed proper rotation whatever the string.
        assert_eq!(header("orientation,xyz")[0], AXIS_MAP);
    }

    #[test]
    fn bad_orientations_are_bad_headers() {
        for o in ["", "XY", "XYZX", "XXY", "XxZ", "zYz", "XYW", "X Y", "ABC", "ξYZ", "XYZ,1"] {
            let out = header(&std::format!("orientation,{o}"));
            assert_eq!(out[0], Err((2, LogErrorKind::BadHeader("orientation"))), "{o:?}");
            // The default stays.
            assert_eq!(out[2], gyro(1_000_000, [-1.0, -3.0, 2.0]), "{o:?}");
        }
        assert_eq!(header("orientation")[0], Err((2, LogErrorKind::BadHeader("orientation"))));
    }

    #[test]
    fn scales_must_be_finite_and_positive() {
        for key in ["tscale", "gscale", "ascale", "mscale"] {
            for value in ["", "0", "0.000", "-1", "+", "abc", "1,2", "0x10"] {
                let out = header(&std::format!("{key},{value}"));
                assert_eq!(out[0], Err((2, LogErrorKind::BadHeader(key))), "{key},{value}");
            }
            assert_eq!(
                header(key)[0],
                Err((2, LogErrorKind::BadHeader(key))),
                "{key} without a value"
            );
        }
        for key in ["gscale", "ascale", "mscale"] {
            for value in ["inf", "NaN", "1e400", "1e-400"] {
                let out = header(&std::format!("{key},{value}"));
                assert_eq!(out[0], Err((2, LogErrorKind::BadHeader(key))), "{key},{value}");
            }
        }
        // A refused scale leaves the previous one.
        let out =
            read("GYROFLOW IMU LOG\ngscale,2\ngscale,0\ntscale,1\ntscale,0\nt,gx,gy,gz\n3,1,1,1\n");
        assert_eq!(out[3], gyro(3_000_000_000, [-2.0, -2.0, 2.0]));
    }

    #[test]
    fn the_last_value_of_a_repeated_key_counts() {
        let out = read(
            "GYROFLOW IMU LOG\ngscale,2\ngscale,3\norientation,xyz\norientation,XYZ\nt,gx,gy,gz\n1,1,1,1\n",
        );
        assert_eq!(out[1], gyro(1_000_000, [3.0, 3.0, 3.0]));
    }

    #[test]
    fn readout_time_and_direction() {
        assert_eq!(
            header("frame_readout_time,0")[0],
            Ok(Record::Camera(CameraRecord::ReadoutTimeNs(0)))
        );
        assert_eq!(
            header("frame_readout_time, 33.312 ")[0],
            Ok(Record::Camera(CameraRecord::ReadoutTimeNs(33_312_000)))
        );
        assert_eq!(
            header("frame_readout_time,1.0000005")[0],
            Ok(Record::Camera(CameraRecord::ReadoutTimeNs(1_000_000))),
            "half a ns rounds to even"
        );
        for value in ["", "-15", "fast", "1e20", "15 ms"] {
            let out = header(&std::format!("frame_readout_time,{value}"));
            assert_eq!(
                out[0],
                Err((2, LogErrorKind::BadHeader("frame_readout_time"))),
                "{value:?}"
            );
        }
        for (value, d) in [
            ("0", ReadoutDirection::TopToBottom),
            ("TopToBottom", ReadoutDirection::TopToBottom),
            ("1", ReadoutDirection::BottomToTop),
            ("180", ReadoutDirection::BottomToTop),
            ("BottomToTop", ReadoutDirection::BottomToTop),
        ] {
            let out = header(&std::format!("frame_readout_direction,{value}"));
            assert_eq!(out[0], Ok(Record::Camera(CameraRecord::ReadoutDirection(d))), "{value}");
        }
        for value in ["2", "270", "LeftToRight", "3", "90", "RightToLeft", "", "4", "toptobottom"] {
            let out = header(&std::format!("frame_readout_direction,{value}"));
            assert_eq!(
                out[0],
                Err((2, LogErrorKind::BadValue("frame_readout_direction"))),
                "{value:?}"
            );
        }
    }

    #[test]
    fn unknown_and_free_text_keys_carry_nothing() {
        for row in [
            "version,2.0",
            "id,",
            "vendor,a, b, c",
            "lensprofile,x/y",
            "note,hi",
            "fwversion,1",
            "_x,1",
            "lone",
        ] {
            assert_eq!(header(row), [AXIS_MAP, gyro(1_000_000, [-1.0, -3.0, 2.0])], "{row:?}");
        }
    }

    #[test]
    fn rows_before_the_column_header_must_be_headers() {
        for row in ["0,39,86,183", "-1,2", ",value", ".5,1"] {
            assert_eq!(header(row)[0], Err((2, LogErrorKind::UnknownLine)), "{row:?}");
        }
    }

    #[test]
    fn data_rows_of_4_7_and_10_fields() {
        let rec =
            |rate| Ok(Some(Record::Gyro(GyroSample::new(5_000_000, rate), GyroKind::Calibrated)));
        assert_eq!(data("5,1,2,3"), rec([1.0, 2.0, 3.0]));
        assert_eq!(data(" 5 , 1 , 2 , 3 "), rec([1.0, 2.0, 3.0]));
        assert_eq!(data("5,1,2,3,9,9,9"), rec([1.0, 2.0, 3.0]));
        assert_eq!(data("5,1,2,3,9,9,9,7,7,7"), rec([1.0, 2.0, 3.0]));
        assert_eq!(data("5.0,1e-3,-2.5,+3"), rec([0.001, -2.5, 3.0]));
        // Non-finite rates are the history's to reject.
        let Ok(Some(Record::Gyro(s, _))) = data("5,nan,inf,-inf") else { panic!() };
        assert!(s.rate[0].is_nan() && s.rate[1] == f64::INFINITY && s.rate[2] == f64::NEG_INFINITY);
    }

    #[test]
    fn malformed_data_rows_say_what_is_wrong() {
        use LogErrorKind::*;
        let cases = [
            ("5", MissingField("gx")),
            ("5,1", MissingField("gy")),
            ("5,1,2", MissingField("gz")),
            ("5,1,2,3,4", MissingField("ay")),
            ("5,1,2,3,4,5", MissingField("az")),
            ("5,1,2,3,4,5,6,7", MissingField("my")),
            ("5,1,2,3,4,5,6,7,8", MissingField("mz")),
            ("5,1,2,3,4,5,6,7,8,9,10", ExtraField),
            ("5,x,2,3", BadNumber("gx")),
            ("5,1,,3", BadNumber("gy")),
            ("5,1,2,3z", BadNumber("gz")),
            ("5,1,2,3,", BadNumber("ax")),
            ("5,1,2,3,4,5,a", BadNumber("az")),
            ("5,1,2,3,4,5,6,m,8,9", BadNumber("mx")),
            ("5,1,2,3,4,5,6,7,8,-", BadNumber("mz")),
            ("-5,1,2,3", BadTimestamp("t", TimestampError::Sign)),
            (",1,2,3", BadTimestamp("t", TimestampError::Empty)),
            ("5s,1,2,3", BadTimestamp("t", TimestampError::Junk)),
            ("t,gx,gy,gz", BadTimestamp("t", TimestampError::Junk)),
            ("1e30,1,2,3", BadTimestamp("t", TimestampError::Overflow)),
        ];
        for (row, kind) in cases {
            assert_eq!(data(row), Err(kind), "{row:?}");
        }
        // Past the header, a key,value row is a short data row.
        assert_eq!(data("gscale,2"), Err(BadTimestamp("t", TimestampError::Junk)));
        // A bad row costs only itself.
        let out = read("GYROFLOW IMU LOG\norientation,XYZ\nt,gx,gy,gz\n1,x,0,0\n2,1,1,1\n");
        assert_eq!(out[1..], [Err((4, BadNumber("gx"))), gyro(2_000_000, [1.0; 3])]);
    }

    #[test]
    fn after_the_column_header_the_parser_is_in_data() {
        let mut p = GcsvParser::new();
        for line in ["GYROFLOW IMU LOG", "t"] {
            let _ = p.parse_line(line);
        }
        assert!(p.in_data());
    }
}
