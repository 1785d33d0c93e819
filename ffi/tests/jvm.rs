//! The Java client `android-shim/java/src/test/java/dev/gyrofuse/ReplayTest.java`, compiled with
//! `javac -Xlint:all -Werror` together with the `dev.gyrofuse` API classes and run with
//! `java -Xcheck:jni` against `libgyrofuse.so` built here with the `jni` feature (and the
//! `jni-test-hooks` panic probe). It replays the real recording through `dev.gyrofuse.GyroFuse`
//! (both `pushGyro` forms, frames, homographies, a field into a direct `FloatBuffer`, 8-bit warps
//! between direct `ByteBuffer`s with one stride and with separate source and destination
//! strides, a float-plane warp between direct `FloatBuffer`s) and checks every documented
//! exception, then closes engines from other threads while a thread pushes and one drains (the
//! in-flight guard of `close()`); its homographies, field and warps must equal, bit for bit,
//! gyrofuse_core's computed here from the same samples (reference: gyrofuse_core's `Engine`;
//! tolerance: none). Then `AbuseTest.java`: two Java producers at once with a watchdog,
//! `close()` racing them, a far-future sample and `reset()` (issue 24). CheckJNI must print no
//! warning.
//!
//! Needs a JDK (`javac`, `java` on the PATH or under `$JAVA_HOME/bin`).

#[path = "common/cbuild.rs"]
mod cbuild;
#[path = "common/jdk.rs"]
mod jdk;
#[path = "common/replay.rs"]
mod recording;

use std::path::Path;
use std::process::Command;

use cbuild::run;
use gyrofuse_core::{
    Border, Engine, FieldDirection, FieldSettings, HistoryConfig, Plane, PlaneMut,
};
use jdk::jdk_tool;
use recording::{PAIR_FROM, PAIR_TO};

/// ReplayTest.java's level of the field and warp, warp channels, row padding and border value.
const LEVEL: u32 = 2;
const CHANNELS: usize = 2;
const PAD: usize = 3;
const BORDER_VALUE: u8 = 17;

/// ReplayTest's strided warp: destination row padding and its fill byte.
const DST_PAD: usize = 7;
const DST_FILL: u8 = 0xee;
/// ReplayTest's float warp: source and destination row padding (floats), border value.
const F_SRC_PAD: usize = 5;
const F_DST_PAD: usize = 2;
const F_BORDER: f32 = -1.5;

/// ReplayTest.pattern: keep in sync.
fn pattern(x: usize, y: usize, ch: usize) -> u8 {
    (((x * 7 + y * 13 + ch * 50) ^ (x * y)) & 0xff) as u8
}

/// ReplayTest.floatPattern: keep in sync (Java's float arithmetic is IEEE single, as Rust's).
fn float_pattern(x: usize, y: usize) -> f32 {
    f32::from(pattern(x, y, 0)) * 0.37 - 20.0
}

/// The hex digits of `row`, `digits` per value.
fn hex_values(row: &str, digits: usize, what: &str) -> Vec<u32> {
    assert_eq!(row.len() % digits, 0, "{what}: {} hex digits", row.len());
    (0..row.len() / digits)
        .map(|i| u32::from_str_radix(&row[digits * i..digits * (i + 1)], 16).unwrap())
        .collect()
}

#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn java_client_replays_the_recording_bit_identically() {
    // The core engine (256 KiB) is built on the stack, several copies deep in a debug build.
    std::thread::Builder::new().stack_size(64 << 20).spawn(replay).unwrap().join().unwrap();
}

fn replay() {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("jvm");
    std::fs::create_dir_all(&tmp).unwrap();
    let rec_path = tmp.join("recording.txt");
    recording::convert_recording(&rec_path);

    // The cdylib with the JNI natives and the test hooks, built before the tests.
    let lib = cbuild::jni_cdylib();
    let lib_dir = lib.parent().unwrap().to_path_buf();

    let classes = tmp.join("classes");
    jdk::compile_dev_gyrofuse(&classes);

    let out_path = tmp.join("replay-out.txt");
    let ran = run(Command::new(jdk_tool("java"))
        .arg("-Xcheck:jni")
        .arg(format!("-Djava.library.path={}", lib_dir.display()))
        .arg("-cp")
        .arg(&classes)
        .arg("dev.gyrofuse.ReplayTest")
        .arg(&rec_path)
        .arg(&out_path)
        .arg(env!("CARGO_PKG_VERSION")));
    let printed =
        [String::from_utf8_lossy(&ran.stdout), String::from_utf8_lossy(&ran.stderr)].concat();
    let warnings: Vec<&str> = printed.lines().filter(|l| l.contains("WARNING")).collect();
    assert!(warnings.is_empty(), "-Xcheck:jni warned:\n{}", warnings.join("\n"));
    assert!(printed.contains("ReplayTest: every check passed"), "{printed}");

    check_output(&rec_path, &std::fs::read_to_string(&out_path).unwrap());

    // AbuseTest.java (issue 24): two Java producers at once with a watchdog, close() racing
    // them, a far-future sample and reset().
    let abused = run(Command::new(jdk_tool("java"))
        .arg("-Xcheck:jni")
        .arg(format!("-Djava.library.path={}", lib_dir.display()))
        .arg("-cp")
        .arg(&classes)
        .arg("dev.gyrofuse.AbuseTest"));
    let printed =
        [String::from_utf8_lossy(&abused.stdout), String::from_utf8_lossy(&abused.stderr)].concat();
    let warnings: Vec<&str> = printed.lines().filter(|l| l.contains("WARNING")).collect();
    assert!(warnings.is_empty(), "-Xcheck:jni warned:\n{}", warnings.join("\n"));
    assert!(printed.contains("AbuseTest: every check passed"), "{printed}");
    eprint!("{printed}");
}

/// ReplayTest's output against gyrofuse_core fed the same samples and frames, bit for bit.
fn check_output(rec_path: &Path, out: &str) {
    let rec = recording::parse(&std::fs::read_to_string(rec_path).unwrap());
    assert_eq!(rec.readout_ns, 33_312_000);
    let mut engine: Engine =
        Engine::new(rec.camera, FieldSettings::default(), HistoryConfig::default()).unwrap();
    for s in &rec.gyro {
        let _ = engine.push_gyro(*s);
    }
    let (a, b) = (rec.frame(PAIR_FROM), rec.frame(PAIR_FROM + 1));
    let mut lines = out.lines();
    let mut next =
        |what: &str| lines.next().unwrap_or_else(|| panic!("the output ends before {what}"));

    assert_eq!(next("accepted"), format!("accepted {}", engine.stats().accepted));
    for n in PAIR_FROM..=PAIR_TO {
        let h = engine.patch_homographies(&rec.frame(n), &rec.frame(n + 1)).unwrap();
        let want: String = std::iter::once(format!("pair {n}"))
            .chain(h.homographies().flatten().map(|v| format!("{:016x}", v.to_bits())))
            .collect::<Vec<_>>()
            .join(" ");
        assert_eq!(next("a pair"), want, "homographies of pair {n}");
    }

    let (w, h) = (rec.camera.width() as usize >> LEVEL, rec.camera.height() as usize >> LEVEL);
    assert_eq!(next("the field"), format!("field {w} {h}"));
    let mut field = vec![0.0f32; 2 * w * h];
    engine.write_field(&a, &b, LEVEL, FieldDirection::Forward, &mut field, w, h, 2 * w).unwrap();
    let got: Vec<u32> =
        (0..field.len()).map(|_| u32::from_str_radix(next("a field value"), 16).unwrap()).collect();
    same_bits("level-2 field", &field.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), &got);

    let stride = CHANNELS * w + PAD;
    let mut src = vec![0u8; stride * h];
    for y in 0..h {
        for x in 0..w {
            for ch in 0..CHANNELS {
                src[y * stride + CHANNELS * x + ch] = pattern(x, y, ch);
            }
        }
    }
    let mut warped = vec![0u8; stride * h];
    let plane = Plane { data: &src, width: w, height: h, stride, channels: CHANNELS };
    let mut dst = PlaneMut { data: &mut warped, width: w, height: h, stride, channels: CHANNELS };
    engine.warp(&a, &b, LEVEL, &plane, &mut dst, Border::Constant(BORDER_VALUE)).unwrap();
    assert_eq!(next("the warp"), format!("warp {w} {h} {stride} {CHANNELS} {BORDER_VALUE}"));
    let row = next("the warp's bytes");
    assert_eq!(row.len(), 2 * warped.len(), "warp bytes");
    let got: Vec<u32> = (0..warped.len())
        .map(|i| u32::from_str_radix(&row[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    same_bits("level-2 u8 warp", &warped.iter().map(|v| u32::from(*v)).collect::<Vec<_>>(), &got);
    assert_ne!(src, warped, "the camera turned: the warp moves pixels");

    // Separate strides, replicated border: the two-stride warp(..).
    let dst_stride = CHANNELS * w + DST_PAD;
    let mut wide = vec![DST_FILL; dst_stride * h];
    let mut dst =
        PlaneMut { data: &mut wide, width: w, height: h, stride: dst_stride, channels: CHANNELS };
    engine.warp(&a, &b, LEVEL, &plane, &mut dst, Border::Replicate).unwrap();
    assert_eq!(
        next("the strided warp"),
        format!("warp-strided {w} {h} {stride} {dst_stride} {CHANNELS}")
    );
    let got = hex_values(next("the strided warp's bytes"), 2, "strided warp");
    same_bits(
        "level-2 u8 warp, two strides",
        &wide.iter().map(|v| u32::from(*v)).collect::<Vec<_>>(),
        &got,
    );

    // The float plane: warpFloat(..).
    let (fs, fd) = (w + F_SRC_PAD, w + F_DST_PAD);
    let mut fsrc = vec![0.0f32; fs * h];
    for y in 0..h {
        for x in 0..w {
            fsrc[y * fs + x] = float_pattern(x, y);
        }
    }
    let mut fdst = vec![0.0f32; fd * h];
    let fplane = Plane { data: &fsrc, width: w, height: h, stride: fs, channels: 1 };
    let mut fout = PlaneMut { data: &mut fdst, width: w, height: h, stride: fd, channels: 1 };
    engine.warp(&a, &b, LEVEL, &fplane, &mut fout, Border::Constant(F_BORDER)).unwrap();
    assert_eq!(next("the float warp"), format!("warp-f32 {w} {h} {fs} {fd} 1 {F_BORDER:?}"));
    let got = hex_values(next("the float warp's values"), 8, "float warp");
    same_bits("level-2 f32 warp", &fdst.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), &got);
    assert!(fdst.iter().any(|v| v.fract() != 0.0 && *v != F_BORDER), "the float warp interpolates");
    assert_eq!(lines.next(), None, "the output goes on after the warps");
}

/// Every value the same bits; on failure, how many differ and the first few.
fn same_bits(what: &str, want: &[u32], got: &[u32]) {
    assert_eq!(got.len(), want.len(), "{what}: value count");
    let differ: Vec<_> = want.iter().zip(got).enumerate().filter(|(_, (a, b))| a != b).collect();
    assert!(
        differ.is_empty(),
        "{what}: {} of {} values differ from gyrofuse_core's; first (index, (core, Java)): {:x?}",
        differ.len(),
        want.len(),
        &differ[..differ.len().min(5)]
    );
}

/// `SyncTest.java`: the sync API of `GyroFuse` (an engine with a `SyncConfig`, matches from a
/// direct `FloatBuffer` that find a known offset, luma planes in direct buffers, refusals as
/// `SyncRefusedException` with their reason, apply and reset) under `-Xcheck:jni`.
#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn java_sync_api_estimates_applies_and_refuses() {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("jvm-sync");
    std::fs::create_dir_all(&tmp).unwrap();
    let lib = cbuild::jni_cdylib();
    let lib_dir = lib.parent().unwrap().to_path_buf();
    let classes = tmp.join("classes");
    jdk::compile_dev_gyrofuse(&classes);
    let ran = run(Command::new(jdk_tool("java"))
        .arg("-Xcheck:jni")
        .arg(format!("-Djava.library.path={}", lib_dir.display()))
        .arg("-cp")
        .arg(&classes)
        .arg("dev.gyrofuse.SyncTest"));
    let printed =
        [String::from_utf8_lossy(&ran.stdout), String::from_utf8_lossy(&ran.stderr)].concat();
    let warnings: Vec<&str> = printed.lines().filter(|l| l.contains("WARNING")).collect();
    assert!(warnings.is_empty(), "-Xcheck:jni warned:\n{}", warnings.join("\n"));
    assert!(printed.contains("SyncTest: every check passed"), "{printed}");
    eprint!("{printed}");
}
