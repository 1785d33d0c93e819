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
//! 33.3 ms apart with a 33 ms rolling-shutter skew (`input/`, shared with `warp.rs`, which measures
//! the warp beside the field). Not measured here: warping, other pyramid levels,
//! backward fields (they share the loops measured here).
//!
//! Run with `cargo bench -p gyrofuse-core --bench field`; see `docs/benchmarks.md`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyrofuse_core::patches::DEFAULT_PATCHES;
use gyrofuse_core::{
    FieldDirection, FieldMode, FieldSettings, Integrator, LandingRow, PatchHomographies,
    PatchLayout, write_field,
};

mod input;

use input::{camera, frames, history};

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
