//! Criterion benchmarks of the gyro field's hot paths, on one core, with synthetic input.
//!
//! Measured:
//! - `field/800x600` and `field/1920x1080`: the dense forward field at level 0 in
//!   [`FieldMode::Banded`] and [`FieldMode::Slerp`] (and [`FieldMode::PerRow`] at 1920×1080, for
//!   reference), and SLERP with the landing row solved per pixel ([`LandingRow::Solved`]), each
//!   beside `fill`, a plain `fill(0.0)` of the same buffer (2·W·H f32). A field's time over
//!   `fill`'s is the cost of the field relative to just writing its output.
//!   Each field time includes the frame pair's integration, which is small beside the pixels.
//! - `homographies/14`: [`PatchHomographies::compute`] for one frame pair plus collecting all 14
//!   homographies, with the default integrator `Exact(Linear)` and with `Official`.
//!
//! The input is a 1 kHz gyro stream of smooth sinusoidal rates (0.3 rad/s amplitudes), a back
//! camera at 90° with `fx = fy = 0.72·W` and the principal point at the centre, and two frames
//! 33.3 ms apart with a 33 ms rolling-shutter skew. Not measured: warping, other pyramid levels,
//! backward fields (they share the loops measured here).
//!
//! Run with `cargo bench -p gyrofuse-core --bench field`; see `docs/benchmarks.md`.

use std::f64::consts::TAU;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyrofuse_core::patches::DEFAULT_PATCHES;
use gyrofuse_core::{
    CameraModel, DeviceToCamera, FieldDirection, FieldMode, FieldSettings, Frame, GyroHistory,
    GyroSample, HistoryConfig, Integrator, Intrinsics, LandingRow, LensFacing, PatchHomographies,
    PatchLayout, ReadoutDirection, RowInstant, write_field,
};

/// History capacity: 2 s at 1 kHz.
const CAPACITY: usize = 2048;
/// The gyro stream's length, ms (one sample per ms).
const STREAM_MS: i64 = 1000;
/// Frame a's timestamp, well inside the stream.
const FRAME_A_NS: i64 = 400_000_000;
/// 30 fps.
const FRAME_INTERVAL_NS: i64 = 33_333_333;
const SKEW_NS: i64 = 33_000_000;
const EXPOSURE_NS: i64 = 5_000_000;

/// A 1 kHz stream of smooth rates around all three axes, 0.3 rad/s amplitude each.
fn history() -> Box<GyroHistory<CAPACITY>> {
    let mut history =
        Box::new(GyroHistory::new(HistoryConfig::default()).expect("default config is valid"));
    for ms in 0..=STREAM_MS {
        let t = ms as f64 * 1e-3;
        let rate = [
            0.3 * (TAU * 1.3 * t).sin(),
            0.3 * (TAU * 0.7 * t + 1.0).sin(),
            0.3 * (TAU * 0.9 * t).cos(),
        ];
        history.push(GyroSample::new(ms * 1_000_000, rate)).expect("synthetic samples are valid");
    }
    history
}

/// A back camera at 90° of `width` × `height` px, `fx = fy = 0.72·W`, centred principal point.
fn camera(width: u32, height: u32) -> CameraModel {
    let f = 0.72 * f64::from(width);
    let k = Intrinsics {
        fx: f,
        fy: f,
        cx: 0.5 * f64::from(width - 1),
        cy: 0.5 * f64::from(height - 1),
        skew: 0.0,
    };
    let orientation = DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back };
    CameraModel::from_stream_intrinsics(
        width,
        height,
        k,
        orientation,
        0,
        ReadoutDirection::TopToBottom,
        RowInstant::ExposureStart,
    )
    .expect("benchmark camera is valid")
}

/// Two consecutive frames, 33.3 ms apart.
fn frames() -> (Frame, Frame) {
    let frame = |number, timestamp_ns| Frame {
        number,
        timestamp_ns,
        exposure_ns: EXPOSURE_NS,
        rolling_shutter_skew_ns: SKEW_NS,
    };
    (frame(1, FRAME_A_NS), frame(2, FRAME_A_NS + FRAME_INTERVAL_NS))
}

fn bench_fields(c: &mut Criterion) {
    let history = history();
    let (a, b) = frames();
    for (width, height) in [(800usize, 600usize), (1920, 1080)] {
        let camera = camera(width as u32, height as u32);
        let mut buf = vec![0.0f32; 2 * width * height];
        let mut group = c.benchmark_group(format!("field/{width}x{height}"));
        group.throughput(Throughput::Elements((width * height) as u64));
        group.bench_function("fill", |bench| {
            bench.iter(|| {
                black_box(&mut buf).fill(0.0);
                black_box(&buf);
            })
        });
        let same = LandingRow::SameRow;
        let mut modes =
            vec![("banded", FieldMode::Banded, same), ("slerp", FieldMode::Slerp, same)];
        if width == 1920 {
            modes.push(("per_row", FieldMode::PerRow, same));
        }
        modes.push(("slerp_landing_solved", FieldMode::Slerp, LandingRow::Solved));
        for (name, mode, landing) in modes {
            let settings = FieldSettings { mode, landing, ..FieldSettings::default() };
            group.bench_function(name, |bench| {
                bench.iter(|| {
                    write_field(
                        &history,
                        &camera,
                        black_box(&settings),
                        black_box(&a),
                        black_box(&b),
                        0,
                        FieldDirection::Forward,
                        &mut buf,
                        width,
                        height,
                        2 * width,
                    )
                    .expect("the stream covers the pair");
                    black_box(&buf);
                })
            });
        }
        group.finish();
    }
}

fn bench_homographies(c: &mut Criterion) {
    let history = history();
    let camera = camera(800, 600);
    let (a, b) = frames();
    let layout = PatchLayout::default();
    let mut group = c.benchmark_group(format!("homographies/{}", layout.count()));
    for (name, integrator) in
        [("exact_linear", Integrator::default()), ("official", Integrator::Official)]
    {
        group.bench_function(name, |bench| {
            bench.iter(|| {
                let patches = PatchHomographies::compute(
                    &history,
                    &camera,
                    black_box(integrator),
                    layout,
                    &a,
                    black_box(&b),
                )
                .expect("the stream covers the pair");
                let mut all = [[0.0f64; 9]; DEFAULT_PATCHES];
                all.iter_mut().zip(patches.homographies()).for_each(|(slot, h)| *slot = h);
                black_box(all)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_fields, bench_homographies);
criterion_main!(benches);
