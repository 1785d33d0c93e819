//! Criterion benchmark of the whole network pipeline per pair at 800×600: the core's gyro field
//! of the pair from a replayed recording, the resizes to the network's size, the network on
//! tract, and the outputs back at the frame size with the homography fit (`FlowModel::run`),
//! for the mobile network in f32 and int8 on 1 and 2 threads.
//!
//! The pair is a `gyrofuse synth` sample (RE, the Mi CC9 at 800×600) rendered at start-up. The
//! models: `model/weights/gyroflow-mobile-f32.onnx` (else `$GYROFUSE_BENCH_F32`, else the
//! untrained graph `target/gyroflow/dev/mobile-untrained.onnx`: the same operators and sizes, so
//! the same cost) and `model/weights/gyroflow-mobile-int8.onnx` (else `$GYROFUSE_BENCH_INT8`);
//! a missing file is skipped with a message. Each configuration also prints one run's stages.
//! Run with `cargo bench -p gyrofuse-runtime --bench runtime`; see docs/runtime.md. Under
//! `cargo test` (criterion's test mode, each routine once, in an unoptimised build where the
//! int8 graph takes minutes a run) only the f32 graph on one thread runs, to check it still
//! works.
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use gyrofuse_core::HistoryConfig;
use gyrofuse_io::profile::{CameraProfile, CameraSpec};
use gyrofuse_io::replay::Replay;
use gyrofuse_runtime::{FlowModel, Options, RgbView};
use gyrofuse_synth::sample::{SynthConfig, generate};
use gyrofuse_synth::weather::Category;

const PROFILE: &str = include_str!("../../cameras/xiaomi-mi-cc9-pro.toml");

fn model_path(file: &str, env: &str, fallback: Option<&str>) -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let shipped = root.join("model/weights").join(file);
    let candidates =
        [Some(shipped), std::env::var_os(env).map(PathBuf::from), fallback.map(|f| root.join(f))];
    candidates.into_iter().flatten().find(|p| p.is_file())
}

fn pipeline(c: &mut Criterion) {
    let config =
        SynthConfig::new(CameraProfile::parse(PROFILE).expect("the shipped profile parses"), 1);
    let sample = generate(&config, 0, Category::Re).expect("a sample renders");
    let recording =
        std::env::temp_dir().join(format!("gyrofuse-bench-runtime-{}.txt", std::process::id()));
    std::fs::write(&recording, &sample.recording).expect("the recording is written");
    let log = gyrofuse_io::logs::load(&recording, None).expect("the recording loads");
    let _ = std::fs::remove_file(&recording);
    let frames = log.frames().expect("the recording has frames");
    let profile = CameraSpec::from_records(&log.camera)
        .and_then(|spec| CameraProfile::from_spec("synth".into(), spec))
        .expect("the recording carries its camera");
    let (w, h) = (800, 600);
    let a = RgbView::new(&sample.frames[0], w, h).expect("800×600 RGB");
    let b = RgbView::new(&sample.frames[1], w, h).expect("800×600 RGB");

    let models = [
        (
            "f32",
            model_path(
                "gyroflow-mobile-f32.onnx",
                "GYROFUSE_BENCH_F32",
                Some("target/gyroflow/dev/mobile-untrained.onnx"),
            ),
        ),
        ("int8", model_path("gyroflow-mobile-int8.onnx", "GYROFUSE_BENCH_INT8", None)),
    ];
    let benchmarking = std::env::args().any(|a| a == "--bench");
    let mut group = c.benchmark_group("runtime/800x600");
    group.sample_size(10);
    for (precision, path) in models.into_iter().take(if benchmarking { 2 } else { 1 }) {
        let Some(path) = path else {
            eprintln!("runtime/800x600/{precision}: no model file, skipped");
            continue;
        };
        for threads in if benchmarking { &[1, 2][..] } else { &[1][..] } {
            let threads = *threads;
            let model = FlowModel::from_path(&path, &Options { threads }).expect("the model loads");
            // The whole pair as `gyrofuse flow` runs it: the core's gyro field from a fresh replay,
            // then the network.
            let run = || {
                let t0 = std::time::Instant::now();
                let mut replay =
                    Replay::new(&log.gyro, &frames, profile.clone(), HistoryConfig::default())
                        .expect("the recording replays");
                let gyro = replay
                    .forward_field(1, &model.field_settings(), (w, h))
                    .expect("the pair's gyro field");
                let spent = t0.elapsed();
                (model.run(a, b, &gyro).expect("the pair runs"), spent)
            };
            let (out, gyro_time) = run();
            let t = out.timings;
            let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
            eprintln!(
                "{precision} ({}), {threads} thread(s): gyro field {:.1} ms, preprocess {:.1} ms, network {:.1} ms, postprocess {:.1} ms",
                path.display(),
                ms(gyro_time),
                ms(t.preprocess),
                ms(t.network),
                ms(t.postprocess)
            );
            group.bench_function(format!("{precision}/{threads}-thread"), |bench| {
                bench.iter(|| black_box(run()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, pipeline);
criterion_main!(benches);
