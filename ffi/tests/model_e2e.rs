//! End to end: the shipped int8 GyroFlow+ model (`model/weights/gyroflow-mobile-int8.onnx`) on
//! the real recording's pair 100 → 101, through the three ways a user runs it, gives the same
//! flow:
//!
//! - the command line: `gyrofuse flow --model .. --log recording.txt --frames .. --pair 100`;
//! - C: `tests/c/fused_flow.c` (gcc, `-Wall -Wextra -Werror`, ASan + UBSan) against
//!   `libgyrofuse.a` built with the feature `network`: an engine fed the recording, the model
//!   loaded from bytes, `gyrofuse_engine_fused_flow`;
//! - the JVM: `FusedFlowTest.java` under `-Xcheck:jni` against `libgyrofuse.so` built with the
//!   features `jni` and `model`: `FlowModel.load(byte[])`, `GyroFuse.fusedFlow`.
//!
//! C and the JVM make the same engine calls: the same bits. The command line's replay keeps the
//! recording's float64 gyro rates where the C API takes float32, so its gyro field differs from
//! C's in the last bits, and its flow by what the HD's registration step and the motion search
//! make of them (the searched-flow rule of model/python/gyrofuse_py/training/parity.py: end points
//! 5e-2 px apart on average and 0.5 px at the 99th percentile at most; measured 1.4e-2 px,
//! 0.11 px, none more than 1 px apart; the gaps are printed). The frames are the recording's
//! JPEGs, decoded here by the tool's own reader (C and Java get the RGB8 bytes). Each client
//! also checks its own refused input. Then one outside check: the flow is the gyro field of
//! gyrofuse-core plus a residual of the network, so it must differ from the field, but by less
//! than the motion search can reach (a network output of zeros or of unbounded noise fails).
//!
//! The library and the tool are built in release beforehand (the network in a debug build takes
//! minutes a run) and named by environment variables: `scripts/test-all.sh --only network-e2e`
//! builds them and runs this `#[ignore]`d test. Needs gcc with libasan/libubsan and a JDK.

#[path = "common/cbuild.rs"]
mod cbuild;
#[path = "common/jdk.rs"]
mod jdk;
#[path = "common/replay.rs"]
mod replay;

use std::path::{Path, PathBuf};
use std::process::Command;

use cbuild::{asan_env, c_source, ffi_dir, gcc_asan, run, scratch};
use gyrofuse_core::{Engine, FieldDirection, FieldSettings, HistoryConfig};
use jdk::jdk_tool;
use replay::PAIR_FROM;

/// The environment of every run of the network here: tract 0.23.10's AMX int8 matrix kernel
/// (`avx512amx_mmm_i32_16x16`, chosen on x86-64 CPUs with AMX) reads past the end of a buffer:
/// under AddressSanitizer the C client died with SEGV inside it, reading an unmapped page just
/// after a heap block. Off here (tract's `TRACT_CPU_ISA` knob), for the three clients alike so
/// that they run the same kernels; phones (ARM) never have AMX. docs/runtime.md has the details.
const TRACT_ISA: (&str, &str) = ("TRACT_CPU_ISA", "-amx-int8");

/// The shipped int8 model.
fn int8_model() -> PathBuf {
    ffi_dir().join("../model/weights/gyroflow-mobile-int8.onnx")
}

/// `libgyrofuse.{a,so}` with the features `jni` and `network`, and the `gyrofuse` tool, built
/// before this test (scripts/test-all.sh, stage `network-e2e`, builds them in release) and named
/// by `GYROFUSE_E2E_LIB_DIR` (the folder of both libraries) and `GYROFUSE_E2E_TOOL`.
fn built_library_and_tool() -> (PathBuf, PathBuf) {
    let var = |name: &str| {
        let path = std::env::var_os(name).map(PathBuf::from).unwrap_or_else(|| {
            panic!("{name} is not set: scripts/test-all.sh --only network-e2e builds the library and the tool")
        });
        assert!(path.exists(), "{name}: {} does not exist", path.display());
        path
    };
    let (lib_dir, tool) = (var("GYROFUSE_E2E_LIB_DIR"), var("GYROFUSE_E2E_TOOL"));
    for lib in ["libgyrofuse.a", "libgyrofuse.so"] {
        assert!(lib_dir.join(lib).is_file(), "{} has no {lib}", lib_dir.display());
    }
    (lib_dir, tool)
}

/// Writes frame `n` of the recording, decoded by the tool's JPEG reader, as an RGB8 plane file
/// ("gyrofuse-plane 0 W H 3\n" + bytes); returns its size.
fn write_rgb_frame(n: u64, out: &Path) -> (usize, usize) {
    let files = gyrofuse_io::image::frame_files(&replay::data_dir().join("frames")).unwrap();
    let (w, h, rgb) = gyrofuse_io::image::read_rgb8(&files[&n]).unwrap();
    let mut bytes = format!("gyrofuse-plane 0 {w} {h} 3\n").into_bytes();
    bytes.extend_from_slice(&rgb);
    std::fs::write(out, bytes).unwrap();
    (w, h)
}

/// A .flo file's flow values (after the 12-byte header, whose magic and size are checked).
fn flo_values(bytes: &[u8], w: usize, h: usize, who: &str) -> Vec<f32> {
    assert!(bytes.len() >= 12 + 8 * w * h, "{who}: a .flo of {} bytes", bytes.len());
    let word = |i: usize| <[u8; 4]>::try_from(&bytes[4 * i..4 * i + 4]).unwrap();
    assert_eq!(f32::from_le_bytes(word(0)), 202021.25, "{who}: .flo magic");
    assert_eq!(
        (u32::from_le_bytes(word(1)) as usize, u32::from_le_bytes(word(2)) as usize),
        (w, h),
        "{who}: size"
    );
    (0..2 * w * h).map(|i| f32::from_le_bytes(word(3 + i))).collect()
}

/// The "homography" line the C and Java clients write after the flow: 9 doubles.
fn homography_line(bytes: &[u8], w: usize, h: usize, who: &str) -> [f64; 9] {
    let text =
        std::str::from_utf8(&bytes[12 + 8 * w * h..]).unwrap_or_else(|e| panic!("{who}: {e}"));
    let values: Vec<f64> = text
        .trim()
        .strip_prefix("homography ")
        .unwrap_or_else(|| panic!("{who}: no homography line: {text:?}"))
        .split(' ')
        .map(|v| f64::from_bits(u64::from_str_radix(v, 16).unwrap()))
        .collect();
    values.try_into().unwrap_or_else(|v| panic!("{who}: {v:?} is not 9 values"))
}

/// The 9 numbers of the tool's printed homography (3 rows "[a, b, c]").
fn printed_homography(stdout: &str) -> [f64; 9] {
    let values: Vec<f64> = stdout
        .lines()
        .filter(|l| l.starts_with('['))
        .flat_map(|l| {
            l.trim_matches(|c| c == '[' || c == ']').split(", ").map(|v| v.parse::<f64>().unwrap())
        })
        .collect();
    values.try_into().unwrap_or_else(|v| panic!("the tool printed {v:?}:\n{stdout}"))
}

#[test]
#[ignore = "needs the release library (jni, network) and tool: scripts/test-all.sh --only network-e2e"]
fn the_shipped_int8_model_gives_the_same_flow_through_the_cli_c_and_the_jvm() {
    // The core engine (256 KiB) is built on the stack, several copies deep in a debug build.
    std::thread::Builder::new().stack_size(64 << 20).spawn(end_to_end).unwrap().join().unwrap();
}

fn end_to_end() {
    let tmp = scratch("model_e2e");
    let recording = tmp.join("recording.txt");
    replay::convert_recording(&recording);
    let (image_a, image_b) = (tmp.join("frame-a.rgb"), tmp.join("frame-b.rgb"));
    let (w, h) = write_rgb_frame(PAIR_FROM, &image_a);
    assert_eq!(write_rgb_frame(PAIR_FROM + 1, &image_b), (w, h));
    let model = int8_model();
    let (built, tool) = built_library_and_tool();

    // The command line.
    let cli_flo = tmp.join("cli.flo");
    let cli = run(Command::new(&tool)
        .env(TRACT_ISA.0, TRACT_ISA.1)
        .args(["flow", "--model"])
        .arg(&model)
        .arg("--log")
        .arg(&recording)
        .arg("--frames")
        .arg(replay::data_dir().join("frames"))
        .args(["--pair", &PAIR_FROM.to_string(), "--out"])
        .arg(&cli_flo));
    let cli_stdout = String::from_utf8_lossy(&cli.stdout).into_owned();
    let cli_flow = flo_values(&std::fs::read(&cli_flo).unwrap(), w, h, "gyrofuse flow");

    // C.
    let exe = tmp.join("fused_flow");
    gcc_asan(&c_source("fused_flow.c"), &built.join("libgyrofuse.a"), &exe, "c99");
    let c_flo = tmp.join("c.flo");
    let c_run = run(asan_env(
        Command::new(&exe)
            .env(TRACT_ISA.0, TRACT_ISA.1)
            .arg(&recording)
            .arg(&model)
            .arg(&image_a)
            .arg(&image_b)
            .arg(&c_flo),
    ));
    let c_bytes = std::fs::read(&c_flo).unwrap();
    let c_flow = flo_values(&c_bytes, w, h, "C");

    // The JVM.
    let classes = tmp.join("classes");
    jdk::compile_dev_gyrofuse(&classes);
    let java_flo = tmp.join("java.flo");
    let java = run(Command::new(jdk_tool("java"))
        .env(TRACT_ISA.0, TRACT_ISA.1)
        .arg("-Xcheck:jni")
        .arg(format!("-Djava.library.path={}", built.display()))
        .arg("-cp")
        .arg(&classes)
        .arg("dev.gyrofuse.FusedFlowTest")
        .arg(&recording)
        .arg(&model)
        .arg(&image_a)
        .arg(&image_b)
        .arg(&java_flo));
    let printed =
        [String::from_utf8_lossy(&java.stdout), String::from_utf8_lossy(&java.stderr)].concat();
    let warnings: Vec<&str> = printed.lines().filter(|l| l.contains("WARNING")).collect();
    assert!(warnings.is_empty(), "-Xcheck:jni warned:\n{}", warnings.join("\n"));
    assert!(printed.contains("FusedFlowTest: every check passed"), "{printed}");
    let java_bytes = std::fs::read(&java_flo).unwrap();
    let java_flow = flo_values(&java_bytes, w, h, "Java");

    // C and the JVM: the same engine calls, the same bits.
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let differ =
        |a: &[f32], b: &[f32]| a.iter().zip(b).filter(|(x, y)| x.to_bits() != y.to_bits()).count();
    assert!(
        bits(&java_flow) == bits(&c_flow),
        "Java vs C: {} of {} values differ",
        differ(&java_flow, &c_flow),
        c_flow.len()
    );
    let (c_h, java_h) =
        (homography_line(&c_bytes, w, h, "C"), homography_line(&java_bytes, w, h, "Java"));
    assert_eq!(c_h.map(f64::to_bits), java_h.map(f64::to_bits), "C and Java homographies");
    // The command line against C: the C API takes gyro rates as float32 while the tool's
    // replay keeps the recording's float64 rates, so the gyro fields differ in their last bits
    // (the flows by 1.4e-6 px at most before the network had the HD's registration step). That
    // step's float32 Gauss–Newton solve carries such a difference of its first step into its
    // fourth larger (measured 2.1e-2 px here before the motion search), and the motion search
    // is a choice among displacements that flips at a few pixels for such a difference
    // (net/motion_search.py). So the flows must meet the searched-flow rule of
    // model/python/gyrofuse_py/training/parity.py, whose bounds come from 200 validation pairs
    // under
    // a larger perturbation: end points within 5e-2 px on average and 0.5 px at the 99th
    // percentile (the share beyond 1 px and the largest difference are printed, not bounded);
    // and the printed homography (no search) must map the frame's corners within 5e-2 px of C's.
    let mut gaps: Vec<f64> = (0..w * h)
        .map(|i| {
            f64::from(cli_flow[2 * i] - c_flow[2 * i])
                .hypot(f64::from(cli_flow[2 * i + 1] - c_flow[2 * i + 1]))
        })
        .collect();
    gaps.sort_by(f64::total_cmp);
    let mean_gap = gaps.iter().sum::<f64>() / gaps.len() as f64;
    let p99 = gaps[(gaps.len() * 99) / 100];
    let max_diff = gaps[gaps.len() - 1];
    let flipped =
        gaps.iter().filter(|&&g| g > 1.0 || g.is_nan()).count() as f64 / gaps.len() as f64;
    println!(
        "command line vs C: {} of {} values differ; end points {mean_gap:e} px apart on average, {p99:e} px at the 99th percentile, {max_diff:e} px at most, {flipped:e} of the pixels beyond 1 px",
        differ(&cli_flow, &c_flow),
        c_flow.len()
    );
    assert!(mean_gap <= 5e-2, "command line vs C: {mean_gap} px on average");
    assert!(p99 <= 0.5, "command line vs C: {p99} px at the 99th percentile");
    let printed = printed_homography(&cli_stdout);
    let apply = |m: &[f64; 9], x: f64, y: f64| {
        let d = m[6] * x + m[7] * y + m[8];
        ((m[0] * x + m[1] * y + m[2]) / d, (m[3] * x + m[4] * y + m[5]) / d)
    };
    let (wf, hf) = ((w - 1) as f64, (h - 1) as f64);
    for (x, y) in [(0.0, 0.0), (wf, 0.0), (0.0, hf), (wf, hf)] {
        let (p, q) = (apply(&printed, x, y), apply(&c_h, x, y));
        let gap = (p.0 - q.0).hypot(p.1 - q.1);
        assert!(gap <= 5e-2, "corner ({x}, {y}): the printed homography maps it {gap} px from C's");
    }
    println!("{}", String::from_utf8_lossy(&c_run.stdout));

    // Outside check: flow = core's gyro field + the network's residual.
    let rec = replay::parse(&std::fs::read_to_string(&recording).unwrap());
    let mut engine: Engine =
        Engine::new(rec.camera, FieldSettings::default(), HistoryConfig::default()).unwrap();
    for s in &rec.gyro {
        let _ = engine.push_gyro(*s);
    }
    let mut gyro = vec![0.0f32; 2 * w * h];
    let (a, b) = (rec.frame(PAIR_FROM), rec.frame(PAIR_FROM + 1));
    engine.write_field(&a, &b, 0, FieldDirection::Forward, &mut gyro, w, h, 2 * w).unwrap();
    let mean = |f: &dyn Fn(usize) -> f64| (0..w * h).map(f).sum::<f64>() / (w * h) as f64;
    let norm = |u: f32, v: f32| f64::from(u).hypot(f64::from(v));
    let residual =
        mean(&|i| norm(cli_flow[2 * i] - gyro[2 * i], cli_flow[2 * i + 1] - gyro[2 * i + 1]));
    let motion = mean(&|i| norm(gyro[2 * i], gyro[2 * i + 1]));
    println!("mean |gyro field| {motion:.3} px, mean |fused flow - gyro field| {residual:.4} px");
    assert!(motion > 1.0, "the camera turned between frames 100 and 101 ({motion} px)");
    assert!(residual > 1e-4, "the network adds a residual to the gyro field ({residual} px)");
    // The motion search moves what the gyro field misses (this pair: 2.5 px on average, the
    // moving and near things), within its reach of 10 px per axis at the input size (21 px
    // here); whether that aligns the frames better is model/cli/tests/network.rs's check.
    assert!(residual < 10.0, "the residual ({residual} px) is beyond the motion search's reach");
}
