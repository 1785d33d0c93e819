//! Criterion benchmark of the whole network pipeline per pair at 800×600: the core's gyro field
//! of the pair from a replayed recording, the resizes to the network's size, the network on
//! tract, and the outputs back at the frame size with the homography fit
//! (`FlowModel::run_replay`), for the mobile network in f32 and int8 on 1 and 2 threads.
//!
//! The pair is a `gyrofuse synth` sample (RE, the Mi CC9 at 800×600) rendered at start-up. The
//! models: `model/weights/gyroflow-mobile-f32.onnx` (else `$GYROFUSE_BENCH_F32`, else the
//! untrained graph `target/gyroflow/dev/mobile-untrained.onnx`: the same operators and sizes, so
//! the same cost) and `model/weights/gyroflow-mobile-int8.onnx` (else `$GYROFUSE_BENCH_INT8`);
//! a missing file is skipped with a message. Each configuration also prints one run's stages.
//! Run with `cargo bench -p gyrofuse-model --bench runtime`; see docs/runtime.md.
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use gyrofuse_core::HistoryConfig;
use gyrofuse_model::profile::{CameraProfile, CameraSpec};
use gyrofuse_model::replay::Replay;
use gyrofuse_model::runtime::{FlowModel, Options, RgbView};
use gyrofuse_model::synth::sample::{SynthConfig, generate};
use gyrofuse_model::synth::weather::Category;

const PROFILE: &str = include_str!("../cameras/xiaomi-mi-cc9-pro.toml");

fn model_path(file: &str, env: &str, fallback: Option<&str>) -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let shipped = root.join("model/weights").join(file);
    let candidates = [Some(shipped), std::env::var_os(env).map(PathBuf::from), fallback.map(|f| root.join(f))];
    candidates.into_iter().flatten().find(|p| p.is_file())
}

fn pipeline(c: &mut Criterion) {
    let config = SynthConfig::new(CameraProfile::parse(PROFILE).expect("the shipped profile parses"), 1);
    let sample = generate(&config, 0, Category::Re).expect("a sample renders");
    let recording = std::env::temp_dir().join(format!("gyrofuse-bench-runtime-{}.txt", std::process::id()));
    std::fs::write(&recording, &sample.recording).expect("the recording is written");
    let log = gyrofuse_model::logs::load(&recording, None).expect("the recording loads");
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
    let mut group = c.benchmark_group("runtime/800x600");
    group.sample_size(10);
    for (precision, path) in models {
        let Some(path) = path else {
            eprintln!("runtime/800x600/{precision}: no model file, skipped");
            continue;
        };
        for threads in [1, 2] {
            let model = FlowModel::from_path(&path, &Options { threads }).expect("the model loads");
            let run = || {
                let mut replay = Replay::new(&log.gyro, &frames, profile.clone(), HistoryConfig::default())
                    .expect("the recording replays");
                model.run_replay(&mut replay, 1, a, b).expect("the pair runs")
            };
            let t = run().timings;
            let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
            eprintln!(
                "{precision} ({}), {threads} thread(s): gyro field {:.1} ms, preprocess {:.1} ms, network {:.1} ms, postprocess {:.1} ms",
                path.display(),
                ms(t.gyro_field),
                ms(t.preprocess),
                ms(t.network),
                ms(t.postprocess)
            );
            group.bench_function(format!("{precision}/{threads}-thread"), |bench| bench.iter(|| black_box(run())));
        }
    }
    group.finish();
}

criterion_group!(benches, pipeline);
criterion_main!(benches);
