//! Criterion benchmarks of the point tracker, on one core, with synthetic input.
//!
//! Measured: `track/400x300` and `track/800x600`, one [`track`] call with the default
//! [`TrackerConfig`] (3 levels, 9×9 window, up to 300 corners, forward–backward check) on a
//! pair of luma frames: a smooth random texture (plane waves of 6–150 px wavelength) and the
//! same moved by (2.3, −1.6) px. Each call builds both pyramids, scores every pixel and tracks
//! every chosen corner both ways; the workspace is allocated once, outside the loop. Not
//! measured: frames with little texture (fewer corners, less tracking), other configs.
//!
//! Run with `cargo bench -p gyrofuse-core --bench track`.

use std::f64::consts::TAU;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyrofuse_core::{Plane, PointMatch, TrackerConfig, track, workspace_len};

/// A `w` × `h` luma frame of a fixed random texture seen shifted by (`sx`, `sy`) px.
fn frame(w: usize, h: usize, sx: f64, sy: f64) -> Vec<u8> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let waves: Vec<([f64; 2], f64, f64)> = (0..24)
        .map(|i| {
            let wavelength = 6.0 * 25.0f64.powf(f64::from(i) / 23.0);
            let angle = next() * TAU;
            let k = TAU / wavelength;
            let amp = 12.0 * (wavelength / 150.0).powf(0.75) * (0.5 + next());
            ([k * angle.cos(), k * angle.sin()], next() * TAU, amp)
        })
        .collect();
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (px, py) = (x as f64 - sx, y as f64 - sy);
            let v: f64 =
                waves.iter().map(|(k, phi, a)| a * (k[0] * px + k[1] * py + phi).sin()).sum();
            out.push((128.0 + v).round().clamp(0.0, 255.0) as u8);
        }
    }
    out
}

fn bench_track(c: &mut Criterion) {
    let config = TrackerConfig::default();
    for (w, h) in [(400usize, 300usize), (800, 600)] {
        let (a, b) = (frame(w, h, 0.0, 0.0), frame(w, h, 2.3, -1.6));
        let plane = |data| Plane { data, width: w, height: h, stride: w, channels: 1 };
        let (pa, pb) = (plane(&a), plane(&b));
        let mut workspace = vec![0.0f32; workspace_len(w, h, &config).expect("valid size")];
        let mut out = vec![PointMatch::default(); config.max_corners];
        let n = track(&pa, &pb, &config, &mut workspace, &mut out).expect("valid input");
        let mut group = c.benchmark_group(format!("track/{w}x{h}"));
        group.throughput(Throughput::Elements((w * h) as u64));
        group.bench_function(format!("default_{n}_matches"), |bench| {
            bench.iter(|| {
                let n = track(black_box(&pa), black_box(&pb), &config, &mut workspace, &mut out)
                    .expect("valid input");
                black_box((n, &out));
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench_track);
criterion_main!(benches);
