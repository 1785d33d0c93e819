//! The `gyrofuse` binary end to end on the real recording: parity of `homographies` with the
//! authors' array, `field` outputs, `demo`, and a clear message plus a non-zero exit for every
//! kind of bad input.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use support::Scratch;

fn data_dir() -> PathBuf {
    std::env::var_os("GYROFUSE_DATA").map(PathBuf::from).unwrap_or_else(|| {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/xiaomi-cc9-20200109")
    })
}

fn dump() -> PathBuf {
    data_dir().join("gyro_dump.txt")
}

fn profile() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cameras/xiaomi-mi-cc9-pro.toml")
}

fn scratch(name: &str) -> Scratch {
    Scratch::new("gyrofuse-cli", name)
}

fn gyrofuse(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofuse")).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn homographies_reproduce_the_authors_array() {
    // Outside reference: the authors' gyro_homo_h33_source.npy (float64 seconds); tolerance
    // 1e-6 per element, see tests/tests/real_recording.rs in gyrofuse-tests.
    let dir = scratch("h");
    let out = dir.join("h.npy");
    let run = gyrofuse(&[
        "homographies",
        "--log",
        s(&dump()),
        "--camera",
        s(&profile()),
        "--pairs",
        "100..200",
        "--patches",
        "10",
        "--integrator",
        "official",
        "--out",
        s(&out),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let ours = gyrofuse_io::npy::read_f64(&std::fs::read(&out).unwrap()).unwrap();
    let theirs = gyrofuse_io::npy::read_f64(
        &std::fs::read(data_dir().join("gyro_homo_h33_source.npy")).unwrap(),
    )
    .unwrap();
    assert_eq!(ours.shape, theirs.shape);
    let worst = ours.data.iter().zip(&theirs.data).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-6, "max difference {worst:e}");
    // H[2][2] = 1 for every patch.
    assert!(ours.data.chunks_exact(9).all(|h| h[8] == 1.0));
}

#[test]
fn field_writes_a_flo_at_the_level_size_and_a_png() {
    let dir = scratch("field");
    let (flo, png) = (dir.join("f.flo"), dir.join("f.png"));
    let run = gyrofuse(&[
        "field",
        "--log",
        s(&dump()),
        "--camera",
        s(&profile()),
        "--pair",
        "120",
        "--mode",
        "slerp",
        "--level",
        "1",
        "--out",
        s(&flo),
        "--png",
        s(&png),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let (w, h, data) = gyrofuse_io::flo::read(&std::fs::read(&flo).unwrap()).unwrap();
    assert_eq!((w, h), (400, 300));
    assert!(data.iter().all(|v| v.is_finite()));
    assert!(data.iter().any(|v| v.abs() > 0.1), "the phone moved between frames 120 and 121");
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

/// One cell of a Markdown table row of the demo's report: the row whose first cell is `row`,
/// column `col` (0 is the label), as a number.
fn report_cell(report: &str, row: &str, col: usize) -> f64 {
    let line = report
        .lines()
        .find(|l| l.starts_with(&format!("| {row} |")))
        .unwrap_or_else(|| panic!("no row {row:?} in the report:\n{report}"));
    let cell = line
        .split('|')
        .nth(col + 1)
        .unwrap_or_else(|| panic!("no column {col} in {line:?}"))
        .trim();
    cell.parse().unwrap_or_else(|_| panic!("{cell:?} of {line:?} is not a number"))
}

/// Mean |f − g| over `valid`, computed here from the files (not by the code under test).
fn mean_epe(f: &[f32], g: &[f32], valid: &[u8]) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for ((a, b), v) in f.chunks_exact(2).zip(g.chunks_exact(2)).zip(valid) {
        if *v == 255 {
            sum += (f64::from(a[0]) - f64::from(b[0])).hypot(f64::from(a[1]) - f64::from(b[1]));
            n += 1;
        }
    }
    sum / n as f64
}

#[test]
fn demo_runs_the_pipeline_and_writes_every_picture_and_the_report() {
    let dir = scratch("demo");
    let run = gyrofuse(&["demo", "--out", s(&dir)]);
    let (stdout, stderr) =
        (String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    assert!(run.status.success(), "{stderr}");
    assert!(stdout.contains(s(&dir)), "the folder it wrote is printed: {stdout}");
    assert!(stderr.contains("[1/") && stderr.contains("done in"), "progress on stderr: {stderr}");

    // Every picture decodes at the frame size: the embedded Mi CC9 profile's 800×600 stream.
    let mut methods = vec!["none", "gyro", "truth"];
    let mut pictures =
        vec![("frame-a.png", 3), ("frame-b.png", 3), ("flow-truth.png", 3), ("flow-gyro.png", 3)];
    methods.extend(["homography", "flow"]);
    pictures.extend([("flow-fused.png", 3), ("flow-homography.png", 3), ("fusion-map.png", 1)]);
    let names: Vec<(String, usize)> = methods
        .iter()
        .flat_map(|m| {
            [
                (format!("aligned-{m}.png"), 3),
                (format!("ghost-{m}.png"), 3),
                (format!("error-{m}.png"), 1),
            ]
        })
        .chain(pictures.iter().map(|(n, c)| (n.to_string(), *c)))
        .collect();
    for (name, channels) in &names {
        let gyrofuse_io::image::Image { width: w, height: h, channels: c, data: _ } =
            gyrofuse_io::image::read_png(&dir.join(name)).unwrap();
        assert_eq!((w, h, c), (800, 600, *channels), "{name}");
    }
    let sample = dir.join("sample_00000");
    for f in ["img1.png", "img2.png", "recording.txt", "flow.flo", "valid.png", "meta.json"] {
        assert!(sample.join(f).is_file(), "sample_00000/{f} missing");
    }
    assert!(dir.join("index.json").is_file());

    // The gyro field it draws is the one `gyrofuse field` computes from the recording it wrote.
    let flo = |path: &Path| {
        let (w, h, data) = gyrofuse_io::flo::read(&std::fs::read(path).unwrap()).unwrap();
        assert_eq!((w, h), (800, 600), "{}", path.display());
        data
    };
    let reference = dir.join("reference-gyro.flo");
    let field = gyrofuse(&[
        "field",
        "--log",
        s(&sample.join("recording.txt")),
        "--pair",
        "1",
        "--out",
        s(&reference),
    ]);
    assert!(field.status.success(), "{}", String::from_utf8_lossy(&field.stderr));
    let gyro = flo(&dir.join("flow-gyro.flo"));
    assert!(gyro == flo(&reference), "flow-gyro.flo is not the core's field of the recording");

    // The report's numbers parse and say what the files say.
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let truth = flo(&sample.join("flow.flo"));
    let gyrofuse_io::image::Image { width: _, height: _, channels: _, data: valid } =
        gyrofuse_io::image::read_png(&sample.join("valid.png")).unwrap();
    let identity_epe = report_cell(&report, "identity (zero flow)", 1);
    let gyro_epe = report_cell(&report, "gyro field (slerp)", 1);
    let zero = vec![0.0f32; truth.len()];
    assert!((identity_epe - mean_epe(&zero, &truth, &valid)).abs() < 1e-3, "{report}");
    assert!((gyro_epe - mean_epe(&gyro, &truth, &valid)).abs() < 1e-3, "{report}");
    // The phone shook (the truth moves), and the gyro field follows it.
    assert!(identity_epe > 1.0 && gyro_epe < 0.5 * identity_epe, "{report}");
    let psnr = |m: &str| report_cell(&report, m, 1);
    assert!(psnr("gyro") > psnr("none") + 1.0, "gyro alignment beats none:\n{report}");
    assert!(
        psnr("truth") > psnr("gyro") - 0.5,
        "the ground truth aligns at least about as well:\n{report}"
    );
    assert!(report_cell(&report, "gyro field (core, from the recording)", 1) >= 0.0);

    // The network roughly keeps the gyro field (docs/network.md): its flow must be finite and
    // close to the truth, its alignments within a sane band of the gyro one, not better.
    let fused = flo(&dir.join("flow-fused.flo"));
    let fused_epe = report_cell(&report, "fused flow", 1);
    assert!(fused_epe.is_finite() && fused_epe < 0.5 * identity_epe, "{report}");
    assert!((fused_epe - mean_epe(&fused, &truth, &valid)).abs() < 1e-3, "{report}");
    for m in ["flow", "homography"] {
        assert!((psnr(m) - psnr("gyro")).abs() < 2.0, "{m} far from the gyro alignment:\n{report}");
    }
    assert!(report_cell(&report, "network (tract)", 1) > 0.0, "{report}");
    assert!(report.contains("int8 weights, input 384×288"), "{report}");
    // The 3×3 homography: three rows of three numbers, h33 = 1, near the identity.
    let block = report.split("```\n").nth(1).unwrap();
    let h: Vec<f64> = block
        .lines()
        .take(3)
        .flat_map(|l| {
            l.trim_matches(|c| c == '[' || c == ']')
                .split(',')
                .map(|v| v.trim().parse::<f64>().unwrap())
        })
        .collect();
    assert_eq!(h.len(), 9, "{block}");
    assert_eq!(h[8], 1.0);
    assert!((h[0] - 1.0).abs() < 0.05 && (h[4] - 1.0).abs() < 0.05 && h[2].abs() < 50.0, "{h:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn demo_errors_name_their_cause() {
    let dir = scratch("demo-bad");
    let file = dir.join("a-file");
    std::fs::write(&file, b"").unwrap();
    let out = file.join("out");
    let err = fails(&["demo", "--out", s(&out)]);
    assert!(err.contains(s(&out)), "{err}");
    let dir = scratch("demo-bad-model");
    let err = fails(&["demo", "--out", s(&dir), "--model", "/nonexistent/net.onnx"]);
    assert!(err.contains("/nonexistent/net.onnx"), "{err}");
    let not_onnx = dir.join("not.onnx");
    std::fs::write(&not_onnx, b"not a model").unwrap();
    let err = fails(&["demo", "--out", s(&dir), "--model", s(&not_onnx)]);
    assert!(err.contains("not.onnx") && err.contains("ONNX"), "{err}");
}

/// Runs a command with arguments out of range and returns its stderr: exit status 2, as for
/// clap's own usage errors.
fn usage_error(args: &[&str]) -> String {
    let run = gyrofuse(args);
    assert_eq!(run.status.code(), Some(2), "{args:?}: a usage error");
    String::from_utf8_lossy(&run.stderr).into_owned()
}

/// Runs a failing command and returns its stderr.
fn fails(args: &[&str]) -> String {
    let run = gyrofuse(args);
    assert!(!run.status.success(), "{args:?} should fail");
    assert_eq!(run.status.code(), Some(1), "an error, not a crash or a usage message");
    String::from_utf8_lossy(&run.stderr).into_owned()
}

#[test]
fn bad_inputs_are_named_and_exit_non_zero() {
    let dir = scratch("bad");
    let out = dir.join("x.npy");
    let base = |log: &str, camera: &str, pairs: &str| {
        vec![
            "homographies".to_string(),
            "--log".into(),
            log.into(),
            "--camera".into(),
            camera.into(),
            "--pairs".into(),
            pairs.into(),
            "--out".into(),
            s(&out).into(),
        ]
    };
    let run = |v: Vec<String>| fails(&v.iter().map(String::as_str).collect::<Vec<_>>());
    let missing = run(base("/nonexistent/gyro_dump.txt", s(&profile()), "1..2"));
    assert!(missing.contains("/nonexistent/gyro_dump.txt"), "{missing}");
    let unknown = run(base(s(&dump()), s(&profile()), "99999..99999"));
    assert!(unknown.contains("no frame 99999"), "{unknown}");
    let gap = run(base(s(&dump()), s(&profile()), "2119..2119"));
    assert!(gap.contains("gyro gap"), "{gap}");
    let reversed = usage_error(
        &base(s(&dump()), s(&profile()), "5..3").iter().map(String::as_str).collect::<Vec<_>>(),
    );
    assert!(reversed.contains("--pairs"), "{reversed}");
    let bad_profile = dir.join("bad.toml");
    std::fs::write(
        &bad_profile,
        std::fs::read_to_string(profile()).unwrap().replace("\"back\"", "\"up\""),
    )
    .unwrap();
    let profile_err = run(base(s(&dump()), s(&bad_profile), "100..100"));
    assert!(profile_err.contains("facing"), "{profile_err}");
    let not_a_log = run(base(s(&profile()), s(&profile()), "1..1"));
    assert!(not_a_log.contains("not a log format gyrofuse reads"), "{not_a_log}");
    // The first frame's first row comes 0.5 ms before the first gyro sample: not covered.
    let mut first_rows = base(s(&dump()), s(&profile()), "1..1");
    first_rows.extend(["--anchor".to_string(), "start".to_string()]);
    let uncovered = run(first_rows);
    assert!(uncovered.contains("gyro samples cover"), "{uncovered}");
    let patches = usage_error(&[
        "homographies",
        "--log",
        s(&dump()),
        "--camera",
        s(&profile()),
        "--pairs",
        "100..100",
        "--patches",
        "0",
        "--out",
        s(&out),
    ]);
    assert!(patches.contains("--patches"), "{patches}");
}

#[test]
fn a_converted_recording_replays_to_bit_identical_homographies() {
    let dir = scratch("convert");
    let recording = dir.join("cc9.gfrec");
    let run = gyrofuse(&[
        "convert",
        "--log",
        s(&dump()),
        "--camera",
        s(&profile()),
        "--out",
        s(&recording),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = std::fs::read_to_string(&recording).unwrap();
    assert!(text.starts_with("gyrofuse-recording 1\n"));
    assert_eq!(text.lines().filter(|l| l.starts_with("frame ")).count(), 2146);
    // Same homographies from the dump + profile and from the recording alone, byte for byte,
    // with both integrators.
    for integrator in ["official", "exact"] {
        let (from_dump, from_rec) =
            (dir.join(format!("dump-{integrator}.npy")), dir.join(format!("rec-{integrator}.npy")));
        let a = gyrofuse(&[
            "homographies",
            "--log",
            s(&dump()),
            "--camera",
            s(&profile()),
            "--pairs",
            "100..300",
            "--integrator",
            integrator,
            "--out",
            s(&from_dump),
        ]);
        let b = gyrofuse(&[
            "homographies",
            "--log",
            s(&recording),
            "--pairs",
            "100..300",
            "--integrator",
            integrator,
            "--out",
            s(&from_rec),
        ]);
        assert!(a.status.success() && b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
        assert_eq!(
            std::fs::read(&from_dump).unwrap(),
            std::fs::read(&from_rec).unwrap(),
            "{integrator}"
        );
    }
    // The recording converted again is the same file but for the comment naming its source.
    let again = dir.join("again.gfrec");
    let run = gyrofuse(&["convert", "--log", s(&recording), "--out", s(&again)]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let strip = |t: String| {
        t.lines().filter(|l| !l.starts_with('#')).map(str::to_owned).collect::<Vec<_>>()
    };
    assert_eq!(strip(text), strip(std::fs::read_to_string(&again).unwrap()));
}

#[test]
fn every_format_is_read_by_the_tools() {
    // The authors' split pair converts to the same frames and samples as the dump.
    let dir = scratch("split");
    let (a, b) = (dir.join("from-dump.gfrec"), dir.join("from-split.gfrec"));
    let run =
        gyrofuse(&["convert", "--log", s(&dump()), "--camera", s(&profile()), "--out", s(&a)]);
    assert!(run.status.success());
    let run = gyrofuse(&[
        "convert",
        "--log",
        s(&data_dir().join("gyro.txt")),
        "--camera",
        s(&profile()),
        "--out",
        s(&b),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let frames = |p: &Path| {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("frame "))
            .map(|l| l.split(' ').take(3).collect::<Vec<_>>().join(" "))
            .collect::<Vec<_>>()
    };
    assert_eq!(frames(&a), frames(&b), "frame times and numbers");
    let bad = gyrofuse(&["convert", "--log", s(&dump()), "--format", "jpeg", "--out", s(&a)]);
    assert_eq!(bad.status.code(), Some(2), "a usage error");
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown format"));
    let no_camera = fails(&["convert", "--log", s(&dump()), "--out", s(&a)]);
    assert!(no_camera.contains("pass --camera"), "{no_camera}");
}

/// Converts `log` (with the shipped profile) and returns the recording's lines.
fn convert_lines(log: &Path, extra: &[&str]) -> Vec<String> {
    let (out, camera) = (log.with_extension("gfrec"), profile());
    let mut args = vec!["convert", "--log", s(log), "--camera", s(&camera), "--out", s(&out)];
    args.extend_from_slice(extra);
    let run = gyrofuse(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    std::fs::read_to_string(&out).unwrap().lines().map(str::to_owned).collect()
}

#[test]
fn gcsv_opencamera_and_binary_event_logs_convert() {
    let dir = scratch("formats");
    // Gyroflow .gcsv: t in ms (tscale), raw rates × gscale, its own readout time and axes.
    let gcsv = dir.join("cam.gcsv");
    std::fs::write(
        &gcsv,
        "GYROFLOW IMU LOG\nversion,1.3\norientation,YxZ\ntscale,0.001\ngscale,0.5\nframe_readout_time,15.5\n\
         t,gx,gy,gz\n1000,2,4,6\n1002.5,2,4,6\n1005,bad,4,6\n",
    )
    .unwrap();
    let lines = convert_lines(&gcsv, &[]);
    let gyro: Vec<&String> = lines.iter().filter(|l| l.starts_with("gyro ")).collect();
    // YxZ: out = (imu_y, -imu_x, imu_z), then × 0.5.
    assert_eq!(gyro, ["gyro 1000000000 2.0 -1.0 3.0", "gyro 1002500000 2.0 -1.0 3.0"]);
    assert!(
        lines.contains(&"camera readout_time_ns 15500000".to_string()),
        "the log's readout wins"
    );
    assert!(
        lines.iter().any(|l| l.starts_with("camera axis_map 1.0 0.0 0.0 0.0 -1.0")),
        "{lines:?}"
    );
    // OpenCamera Sensors: VID_gyro.csv brings VID_timestamps.csv.
    std::fs::write(dir.join("VID_gyro.csv"), "0.1,0.2,0.3,1000000\n0.1,0.2,0.3,2000000\n").unwrap();
    std::fs::write(dir.join("VID_timestamps.csv"), "1500000\n34833333\n").unwrap();
    let lines = convert_lines(&dir.join("VID_gyro.csv"), &[]);
    assert_eq!(lines.iter().filter(|l| l.starts_with("gyro ")).count(), 2);
    assert!(lines.contains(&"frame 34833333 number=2".to_string()), "{lines:?}");
    // Binary ASensorEvent records, calibrated and uncalibrated, with a truncated tail.
    use gyrofuse_core::log::GyroKind;
    use gyrofuse_core::log::sensor_event::encode;
    let mut bytes = Vec::new();
    bytes.extend_from_slice(&encode(GyroKind::Calibrated, 1, 5_000, [0.5, 0.25, -1.0], [0.0; 3]));
    bytes.extend_from_slice(&encode(
        GyroKind::Uncalibrated,
        2,
        6_000,
        [0.5, 0.25, -1.0],
        [0.01; 3],
    ));
    bytes.extend_from_slice(&[104, 0, 0]);
    let events = dir.join("events.bin");
    std::fs::write(&events, &bytes).unwrap();
    let lines = convert_lines(&events, &[]);
    assert!(lines.contains(&"gyro 5000 0.5 0.25 -1.0".to_string()), "{lines:?}");
    assert!(lines.contains(&"gyro_uncal 6000 0.5 0.25 -1.0".to_string()), "{lines:?}");
}

// ---------------------------------------------------------------- gyro-fields

/// A quarter-size Mi CC9 Pro (200×150) for the tiny synthetic sets of the gyro-fields tests.
const QUARTER_PROFILE: &str = r#"
name = "mi-cc9-quarter"
[stream]
width = 200
height = 150
[intrinsics]
fx = 143.46335
fy = 143.7612
cx = 101.127525
cy = 76.8778
skew = -0.17435
[orientation]
sensor_orientation = 90
facing = "back"
[timing]
readout_ns = 33312000
gyro_time_offset_ns = 0
readout_direction = "top-to-bottom"
row_instant = "exposure-start"
"#;

/// A fresh two-sample synthetic set (200×150, supersample 1) in `scratch(name)/d`: the scratch
/// folder, the set and its sample folders.
fn tiny_synth(name: &str) -> (Scratch, PathBuf, Vec<PathBuf>) {
    let dir = scratch(name);
    let profile = dir.join("quarter.toml");
    std::fs::write(&profile, QUARTER_PROFILE).unwrap();
    let data = dir.join("d");
    let _ = std::fs::remove_dir_all(&data);
    let run = gyrofuse(&[
        "synth",
        "--out",
        s(&data),
        "--count",
        "2",
        "--camera",
        s(&profile),
        "--no-movers",
        "--supersample",
        "1",
        "--seed",
        "7",
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let mut samples: Vec<PathBuf> = std::fs::read_dir(&data)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir() && p.file_name().unwrap().to_str().unwrap().starts_with("sample_"))
        .collect();
    samples.sort();
    assert_eq!(samples.len(), 2);
    (dir, data, samples)
}

/// What `gyrofuse field` writes for pair 1 → 2 of `recording` with `extra` options.
fn field_bytes(recording: &Path, out: &Path, extra: &[&str]) -> Vec<u8> {
    let mut args = vec!["field", "--log", s(recording), "--pair", "1", "--out", s(out)];
    args.extend_from_slice(extra);
    let run = gyrofuse(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    std::fs::read(out).unwrap()
}

#[test]
fn gyro_fields_are_bit_identical_to_the_field_command_and_kept_without_force() {
    // Outside reference: `gyrofuse field` on the sample's recording.txt (pair 1, the same
    // defaults), byte for byte.
    let (dir, data, samples) = tiny_synth("gf-synth");
    let ok = |args: &[&str]| {
        let run = gyrofuse(args);
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    };
    ok(&["gyro-fields", "--data", s(&data), "--threads", "2"]);
    let reference = dir.join("reference.flo");
    for dir in &samples {
        let rec = dir.join("recording.txt");
        let forward = std::fs::read(dir.join("gyro_slerp_forward.flo")).unwrap();
        let backward = std::fs::read(dir.join("gyro_slerp_backward.flo")).unwrap();
        assert_eq!(
            forward,
            field_bytes(&rec, &reference, &["--mode", "slerp"]),
            "{}",
            dir.display()
        );
        assert_eq!(
            backward,
            field_bytes(&rec, &reference, &["--mode", "slerp", "--direction", "backward"]),
            "{}",
            dir.display()
        );
        assert_ne!(forward, backward, "the backward field is not the forward one");
    }
    // Another mode with the solved landing row: its own names, the same parity.
    ok(&["gyro-fields", "--data", s(&data), "--mode", "banded", "--landing", "solved"]);
    let rec = samples[1].join("recording.txt");
    assert_eq!(
        std::fs::read(samples[1].join("gyro_banded-solved_backward.flo")).unwrap(),
        field_bytes(
            &rec,
            &reference,
            &["--mode", "banded", "--landing", "solved", "--direction", "backward"]
        )
    );
    // A second run keeps what is there (a marker in place of one file survives); --force
    // rewrites it.
    let kept = samples[0].join("gyro_slerp_forward.flo");
    std::fs::write(&kept, b"marker").unwrap();
    ok(&["gyro-fields", "--data", s(&data)]);
    assert_eq!(std::fs::read(&kept).unwrap(), b"marker");
    ok(&["gyro-fields", "--data", s(&data), "--force"]);
    assert_eq!(
        std::fs::read(&kept).unwrap(),
        field_bytes(&samples[0].join("recording.txt"), &reference, &["--mode", "slerp"])
    );
}

#[test]
fn a_sample_without_its_recording_is_named_and_the_others_are_written() {
    let (_dir, data, samples) = tiny_synth("gf-missing");
    std::fs::remove_file(samples[0].join("recording.txt")).unwrap();
    let err = fails(&["gyro-fields", "--data", s(&data), "--mode", "per-row"]);
    let name = samples[0].file_name().unwrap().to_str().unwrap();
    assert!(err.contains(&format!("failed: {name}")) && err.contains("no recording.txt"), "{err}");
    assert!(err.contains("1 of 2 samples"), "{err}");
    assert!(!samples[0].join("gyro_per-row_forward.flo").exists());
    for f in ["gyro_per-row_forward.flo", "gyro_per-row_backward.flo"] {
        assert!(samples[1].join(f).exists(), "{f} of the good sample");
    }
}

#[test]
fn a_ghof_sample_gives_the_banded_field_of_its_homographies() {
    // A GHOF-style sample: truth flow (for the size) and gyro_homo.npy, no recording. Expected
    // values: each band's homography applied by hand (the band rule of the authors' code: band
    // i covers rows [i·(H/P), (i+1)·(H/P)), the last takes the remainder).
    let data = scratch("gf-ghof");
    let dir = data.join("sample_00000");
    std::fs::create_dir_all(&dir).unwrap();
    let index = r#"{"samples": [{"sample": "sample_00000", "category": "RE", "split": "train"}]}"#;
    std::fs::write(data.join("index.json"), index).unwrap();
    let (w, h) = (40usize, 31usize);
    let mut flo = Vec::new();
    gyrofuse_io::flo::write(&mut flo, w, h, &vec![0.0; 2 * w * h]).unwrap();
    std::fs::write(dir.join("flow.flo"), flo).unwrap();
    let hs: [[f64; 9]; 3] = [
        [1.0, 0.0, 0.5, 0.0, 1.0, -0.25, 0.0, 0.0, 1.0],
        [1.01, 0.002, -0.3, -0.001, 0.99, 0.7, 0.0, 0.0, 1.0],
        [0.98, 0.01, 1.5, 0.004, 1.02, -1.0, 1e-4, -2e-4, 1.0],
    ];
    let mut npy = Vec::new();
    gyrofuse_io::npy::write_f64(&mut npy, &[3, 9], hs.as_flattened()).unwrap();
    std::fs::write(dir.join("gyro_homo.npy"), npy).unwrap();
    let err = fails(&["gyro-fields", "--data", s(&data)]);
    assert!(err.contains("sample_00000") && err.contains("--mode banded"), "{err}");
    let run = gyrofuse(&["gyro-fields", "--data", s(&data), "--mode", "banded"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let read =
        |name: &str| gyrofuse_io::flo::read(&std::fs::read(dir.join(name)).unwrap()).unwrap();
    let ((fw, fh, forward), (_, _, backward)) =
        (read("gyro_banded_forward.flo"), read("gyro_banded_backward.flo"));
    assert_eq!((fw, fh), (w, h));
    let apply = |m: &[f64; 9], x: f64, y: f64| {
        let z = m[6] * x + m[7] * y + m[8];
        ((m[0] * x + m[1] * y + m[2]) / z, (m[3] * x + m[4] * y + m[5]) / z)
    };
    // 31 rows, 3 bands: H/P = 10, bands [0,10), [10,20), [20,31).
    for (x, y, band) in [(0, 0, 0), (39, 9, 0), (5, 10, 1), (20, 19, 1), (7, 20, 2), (39, 30, 2)] {
        let i = 2 * (y * w + x);
        let (xf, yf) = (x as f64, y as f64);
        let (bx, by) = apply(&hs[band], xf, yf);
        assert!((f64::from(forward[i]) - (bx - xf)).abs() < 1e-5, "forward u at ({x}, {y})");
        assert!((f64::from(forward[i + 1]) - (by - yf)).abs() < 1e-5, "forward v at ({x}, {y})");
        // Backward: the inverse's field, so H maps p + backward(p) back onto p.
        let (qx, qy) = (xf + f64::from(backward[i]), yf + f64::from(backward[i + 1]));
        let (px, py) = apply(&hs[band], qx, qy);
        assert!(
            (px - xf).abs() < 1e-4 && (py - yf).abs() < 1e-4,
            "backward at ({x}, {y}): ({px}, {py})"
        );
    }
}
