//! `ingest`: arbitrary gyro samples into a small history, then a field and patch homographies
//! for arbitrary frames. Nothing may panic; the history stays sorted, strictly increasing and
//! within its capacity, and its counters agree with what it holds.

use gyrofuse_core::{
    CameraModel, DeviceToCamera, FieldDirection, FieldError, FieldMode, FieldSettings, Frame,
    GyroHistory, GyroSample, HistoryConfig, Integrator, Intrinsics, LensFacing, PairError,
    PatchAnchor, PatchHomographies, PatchLayout, PushOutcome, RateModel, ReadoutDirection,
    RowInstant, level_size, write_field,
};

/// History capacity under test.
pub const CAPACITY: usize = 64;

/// Reads the input front to back; past its end every read is 0.
pub(crate) struct Input<'a>(pub(crate) &'a [u8]);

impl Input<'_> {
    pub(crate) fn bytes<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        let n = N.min(self.0.len());
        out[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        out
    }
    pub(crate) fn u8(&mut self) -> u8 {
        self.bytes::<1>()[0]
    }
    pub(crate) fn i16(&mut self) -> i16 {
        i16::from_le_bytes(self.bytes())
    }
    pub(crate) fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.bytes())
    }
    pub(crate) fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.bytes())
    }
    pub(crate) fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// A frame time: mostly near the oldest sample (`base` + up to ±327 ms in 10 µs steps), else raw.
pub(crate) struct FrameSpec {
    raw: bool,
    offset: i64,
    exposure_ns: i64,
    skew_ns: i64,
}

impl FrameSpec {
    pub(crate) fn read(input: &mut Input) -> Self {
        let mode = input.u8();
        let raw = mode & 0x80 != 0;
        let offset = if raw { input.i64() } else { i64::from(input.i16()) * 10_000 };
        let (exposure_ns, skew_ns) = if mode & 0x40 != 0 {
            (input.i64(), input.i64())
        } else {
            (i64::from(input.u8()) * 100_000, i64::from(input.u8()) * 200_000)
        };
        Self { raw, offset, exposure_ns, skew_ns }
    }

    pub(crate) fn frame(&self, number: u64, base: i64) -> Frame {
        let timestamp_ns = if self.raw { self.offset } else { base.saturating_add(self.offset) };
        Frame {
            number,
            timestamp_ns,
            exposure_ns: self.exposure_ns,
            rolling_shutter_skew_ns: self.skew_ns,
        }
    }
}

fn settings(flags: u8) -> FieldSettings {
    if flags & 0x80 == 0 {
        return FieldSettings::default();
    }
    let integrator = match flags & 3 {
        0 => Integrator::Official,
        1 => Integrator::Exact(RateModel::ZeroOrderHold),
        _ => Integrator::Exact(RateModel::Linear),
    };
    let mode = match (flags >> 2) & 3 {
        0 => FieldMode::Banded,
        1 => FieldMode::PerRow,
        _ => FieldMode::Slerp,
    };
    let anchor = if flags & 0x10 != 0 { PatchAnchor::BandStart } else { PatchAnchor::BandCenter };
    let count = [1, 2, 14, 64][usize::from((flags >> 5) & 3)];
    FieldSettings {
        integrator,
        layout: PatchLayout::new(count, anchor).unwrap(),
        mode,
        ..FieldSettings::default()
    }
}

/// Asserts the history's invariants.
fn check_history(h: &GyroHistory<CAPACITY>) {
    assert!(h.len() <= CAPACITY, "len {} above capacity", h.len());
    assert_eq!(h.iter().count(), h.len());
    let times: Vec<i64> = h.iter().map(|s| s.t_ns).collect();
    assert!(times.windows(2).all(|w| w[0] < w[1]), "history not strictly increasing: {times:?}");
    let stats = h.stats();
    assert_eq!(stats.accepted - stats.dropped_oldest, h.len() as u64, "{stats:?}");
    assert_eq!(h.oldest().map(|s| s.t_ns), times.first().copied());
    assert_eq!(h.newest().map(|s| s.t_ns), times.last().copied());
}

/// The `ingest` entry. Layout: settings flags, camera flags, gyro time offset, two frame specs,
/// a level byte, then samples until the input ends: a mode byte, a time (a step of 0..65535 µs
/// after the previous one, possibly backwards or repeated, or a raw i64) and three rates (i16
/// mrad/s, or raw f64 bits).
pub fn fuzz_ingest(data: &[u8]) {
    let _ = ingest(data);
}

/// [`fuzz_ingest`], returning whether the field and the patches could be computed.
pub fn ingest(data: &[u8]) -> (Result<(), FieldError>, Result<(), PairError>) {
    let mut input = Input(data);
    let settings = settings(input.u8());
    let camera_flags = input.u8();
    let offset_ns =
        if camera_flags & 0x80 != 0 { input.i64() } else { i64::from(input.i16()) * 10_000 };
    let (spec_a, spec_b) = (FrameSpec::read(&mut input), FrameSpec::read(&mut input));
    let level_byte = input.u8();

    let mut history = GyroHistory::<CAPACITY>::new(HistoryConfig::default()).unwrap();
    let mut t = 1_000_000_000i64;
    while !input.is_empty() {
        let mode = input.u8();
        t = match mode & 3 {
            0 => input.i64(),
            1 => t.wrapping_sub(i64::from(input.i16().unsigned_abs()) * 1_000),
            _ => t.wrapping_add(i64::from(input.i16().unsigned_abs()) * 1_000),
        };
        let rate = if mode & 4 != 0 {
            [input.f64(), input.f64(), input.f64()]
        } else {
            [0; 3].map(|_| f64::from(input.i16()) / 1000.0)
        };
        let before: Vec<GyroSample> = history.iter().copied().collect();
        let sample = GyroSample::new(t, rate);
        match history.push(sample) {
            Ok(PushOutcome::Accepted | PushOutcome::AcceptedAfterGap { .. }) => {
                assert_eq!(history.newest(), Some(&sample), "an accepted sample is the newest");
            }
            Ok(PushOutcome::Duplicate) | Err(_) => {
                let after: Vec<GyroSample> = history.iter().copied().collect();
                assert!(before == after, "a duplicate or rejected sample changed the history");
            }
        }
        check_history(&history);
    }

    let intrinsics = Intrinsics { fx: 28.7, fy: 28.75, cx: 15.5, cy: 11.5, skew: 0.0 };
    let orientation = DeviceToCamera::SensorOrientation {
        degrees: 90 * u32::from(camera_flags & 3),
        facing: if camera_flags & 4 != 0 { LensFacing::Front } else { LensFacing::Back },
    };
    let readout = if camera_flags & 8 != 0 {
        ReadoutDirection::BottomToTop
    } else {
        ReadoutDirection::TopToBottom
    };
    let instant =
        if camera_flags & 16 != 0 { RowInstant::MidExposure } else { RowInstant::ExposureStart };
    let camera = CameraModel::from_stream_intrinsics(
        32,
        24,
        intrinsics,
        orientation,
        offset_ns,
        readout,
        instant,
    )
    .expect("a valid 32x24 camera");

    let base = history.oldest().map_or(0, |s| s.t_ns);
    let (a, b) = (spec_a.frame(1, base), spec_b.frame(2, base));
    let direction = match level_byte >> 6 {
        0 => FieldDirection::Forward,
        1 => FieldDirection::Backward,
        _ => FieldDirection::NegatedForward,
    };
    let level = u32::from(level_byte & 15);
    let (w, h) = level_size(&camera, level).unwrap_or((32, 24));
    let stride = 2 * w + usize::from((level_byte >> 4) & 3);
    let mut out = vec![0.0f32; stride * h];
    let field =
        write_field(&history, &camera, &settings, &a, &b, level, direction, &mut out, w, h, stride);
    let patches =
        PatchHomographies::compute(&history, &camera, settings.integrator, settings.layout, &a, &b);
    if let Ok(p) = &patches {
        assert_eq!(p.len(), settings.layout.count());
        assert_eq!(p.homographies().count(), p.len());
    }
    // Banded and SLERP fields are made of the patches: with a valid level and buffer, one
    // exists exactly when the other does.
    if settings.mode != FieldMode::PerRow && level_size(&camera, level).is_ok() {
        assert_eq!(field.is_ok(), patches.is_ok(), "field {field:?} but patches {patches:?}");
    }
    if field.is_err() {
        assert!(out.iter().all(|&v| v == 0.0), "a failed write_field wrote into the buffer");
    }
    check_history(&history);
    (field, patches.map(|_| ()))
}
