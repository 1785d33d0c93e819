//! Criterion benchmarks of the core's warp beside the SLERP field of the same size, on one
//! core, with synthetic input, so that the two run back to back and their ratio can be read.
//!
//! Measured, at 800×600 and 1920×1080, level 0, [`FieldMode::Slerp`]:
//! - `warp/WxH/field_slerp`: [`write_field`], forward, into a `2·W·H` f32 buffer.
//! - `warp/WxH/gray` and `warp/WxH/rgb`: [`warp_plane`] of a u8 plane with 1 and 3 interleaved
//!   channels, [`Border::Constant`]; `gray_f32`: the same of an f32 plane.
//!
//! Each time includes the frame pair's integration and every row's homography. The input is the
//! gyro stream, camera and frame pair of `field.rs`: smooth sinusoidal rates (0.3 rad/s), a back
//! camera at 90° with `fx = fy = 0.72·W`, frames 33.3 ms apart with a 33 ms rolling-shutter
//! skew, so most output pixels sample well inside the source and a thin margin reads the border.
//!
//! Run with `cargo bench -p gyrofuse-core --bench warp`; see `docs/runtime.md`, "The core's
//! warp".

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyrofuse_core::{
    Border, FieldDirection, FieldMode, FieldSettings, Pixel, Plane, PlaneMut, warp_plane,
    write_field,
};

mod input;

use input::{camera, frames, history};

/// A busy texture of `len` samples, so that no tap is predictable.
fn texture<T: Pixel>(len: usize) -> Vec<T> {
    (0..len).map(|i| T::from_f32(((i * 7919) % 251) as f32)).collect()
}

fn bench_warp(c: &mut Criterion) {
    let history = history();
    let (a, b) = frames();
    let settings = FieldSettings { mode: FieldMode::Slerp, ..FieldSettings::default() };
    for (width, height) in [(800usize, 600usize), (1920, 1080)] {
        let camera = camera(width as u32, height as u32);
        let mut group = c.benchmark_group(format!("warp/{width}x{height}"));
        group.throughput(Throughput::Elements((width * height) as u64));
        let mut field = vec![0.0f32; 2 * width * height];
        group.bench_function("field_slerp", |bench| {
            bench.iter(|| {
                write_field(
                    &history,
                    &camera,
                    black_box(&settings),
                    black_box(&a),
                    black_box(&b),
                    0,
                    FieldDirection::Forward,
                    &mut field,
                    width,
                    height,
                    2 * width,
                )
                .expect("the stream covers the pair");
                black_box(&field);
            })
        });
        let mut run = |name: &str, channels: usize, warp: &mut dyn FnMut(usize)| {
            group.bench_function(name, |bench| bench.iter(|| warp(black_box(channels))));
        };
        for (name, channels) in [("gray", 1), ("rgb", 3)] {
            let src = texture::<u8>(width * height * channels);
            let mut dst = vec![0u8; width * height * channels];
            run(name, channels, &mut |channels| {
                let src = Plane { data: &src, width, height, stride: width * channels, channels };
                let mut dst =
                    PlaneMut { data: &mut dst, width, height, stride: width * channels, channels };
                warp_plane(
                    &history,
                    &camera,
                    &settings,
                    &a,
                    &b,
                    0,
                    &src,
                    &mut dst,
                    Border::Constant(0),
                )
                .expect("the stream covers the pair");
                black_box(&dst.data);
            });
        }
        let src = texture::<f32>(width * height);
        let mut dst = vec![0.0f32; width * height];
        run("gray_f32", 1, &mut |channels| {
            let src = Plane { data: &src, width, height, stride: width, channels };
            let mut dst = PlaneMut { data: &mut dst, width, height, stride: width, channels };
            warp_plane(
                &history,
                &camera,
                &settings,
                &a,
                &b,
                0,
                &src,
                &mut dst,
                Border::Constant(0.0),
            )
            .expect("the stream covers the pair");
            black_box(&dst.data);
        });
        group.finish();
    }
}

criterion_group!(benches, bench_warp);
criterion_main!(benches);
