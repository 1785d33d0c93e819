//! Criterion benchmark of the synthetic benchmark's cost per pair, on one thread: rendering both
//! 800×600 rolling-shutter frames (2×2 supersampling), the weather, the exact ground truth
//! (flow, occlusion, camera-motion field, points) and the gyro recording, as `gyrofuse synth`
//! does for one sample (without writing files). Categories RE and Snow (the most drawing), the
//! Mi CC9 camera, phone-grade 1 kHz gyro. Run with `cargo bench -p gyrofuse-synth --bench synth`;
//! see docs/synth.md.
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gyrofuse_io::profile::CameraProfile;
use gyrofuse_synth::sample::{SynthConfig, generate};
use gyrofuse_synth::weather::Category;

const PROFILE: &str = include_str!("../../cameras/xiaomi-mi-cc9-pro.toml");

fn pair(c: &mut Criterion) {
    let config =
        SynthConfig::new(CameraProfile::parse(PROFILE).expect("the shipped profile parses"), 1);
    let mut group = c.benchmark_group("synth/800x600");
    group.sample_size(10);
    for (name, category) in [("re", Category::Re), ("snow", Category::Snow)] {
        let mut index = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                index += 1;
                black_box(generate(&config, index, category).expect("a sample renders"))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, pair);
criterion_main!(benches);
