//! The C stress client `tests/c/stress.c`: a sensor thread pushing 1 kHz gyro samples (some of
//! them bad, some as `ASensorEvent` records, then a backlog larger than the queue while the
//! compute side stalls) and a camera thread pushing 30 fps frames and computing homographies and
//! level-2 fields, for `SECONDS` s, on one engine; afterwards the statistics must account for
//! every sample pushed. stress.c checks that itself; its summary line is checked again here.
//!
//! Two builds of it:
//! - under AddressSanitizer and UndefinedBehaviorSanitizer (gcc, `libgyrofuse.a` not
//!   instrumented), in every `cargo test`;
//! - under ThreadSanitizer with the library instrumented too (`#[ignore]`d: it needs nightly
//!   with `rust-src`; `scripts/test-c-tsan.sh` installs those and runs it). The library and
//!   std are built with `-Zsanitizer=thread -Zbuild-std`; stress.c is compiled by gcc with
//!   `-fsanitize=thread` and linked with the Rust toolchain's own TSan runtime, not gcc's
//!   libtsan: gcc 12's lacks entry points the LLVM instrumentation calls (`__tsan_memcpy`,
//!   `__tsan_memset`, `__tsan_memmove`, `__tsan_unaligned_read2/4/8`), and gcc's instrumentation
//!   only calls entry points that LLVM's runtime also has. A deliberate race between a C write
//!   and the library's read of the same array must be reported first, which proves that
//!   ThreadSanitizer sees the Rust side; `halt_on_error=1` then makes any report in the stress
//!   run fail it.

#[path = "common/cbuild.rs"]
mod cbuild;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use cbuild::{asan_env, c_source, gcc_asan, host_staticlib, host_triple, nested_cargo, output, run, scratch};

/// The stress run's length: 4 s of samples, as long as the queue (4096 samples) lasts at 1 kHz.
const SECONDS: u64 = 4;
/// stress.c's backlog (`BURST`) and the queue's capacity.
const BURST: u64 = 6000;
const QUEUE_CAPACITY: u64 = 4096;

#[test]
fn stress_under_asan_and_ubsan() {
    let tmp = scratch("c_stress");
    let exe = tmp.join("stress-asan");
    gcc_asan(&c_source("stress.c"), &host_staticlib(), &exe, "c11");
    let out = run(asan_env(Command::new(&exe).arg(SECONDS.to_string())));
    check_summary(&String::from_utf8_lossy(&out.stdout), "ASan+UBSan");
}

#[test]
#[ignore = "needs nightly with rust-src (scripts/test-c-tsan.sh installs them and runs this)"]
fn stress_under_thread_sanitizer_with_the_library_instrumented() {
    let tmp = scratch("c_stress_tsan");
    let triple = host_triple();
    let started = std::time::Instant::now();
    let lib = tsan_staticlib(&tmp.join("target"), &triple);
    eprintln!("instrumented libgyrofuse.a built in {:.1} s", started.elapsed().as_secs_f64());
    let exe = tmp.join("stress-tsan");
    gcc_tsan(&c_source("stress.c"), &lib, &tsan_runtime(&triple), &exe);

    let canary = output(tsan_env(Command::new(&exe).arg("--race-canary")));
    let report = String::from_utf8_lossy(&canary.stderr);
    assert!(
        !canary.status.success() && report.contains("ThreadSanitizer: data race") && report.contains("push_gyro"),
        "the deliberate race between C and the library was not reported ({}): ThreadSanitizer does not see the \
         library's accesses\n{report}",
        canary.status
    );

    let started = std::time::Instant::now();
    let out = run(tsan_env(Command::new(&exe).arg(SECONDS.to_string())));
    eprintln!("stress under TSan: {:.1} s", started.elapsed().as_secs_f64());
    check_summary(&String::from_utf8_lossy(&out.stdout), "TSan");
}

/// stress.c's `stress key=value ...` line, checked again: every sample is counted once, and
/// every counter is where the kinds pushed put it.
fn check_summary(stdout: &str, who: &str) {
    eprintln!("{who}: {stdout}");
    let line = stdout.lines().find_map(|l| l.strip_prefix("stress ")).unwrap_or_else(|| panic!("{who}: {stdout}"));
    let v: HashMap<&str, f64> = line
        .split_ascii_whitespace()
        .map(|kv| {
            let (k, v) = kv.split_once('=').unwrap_or_else(|| panic!("{who}: {kv}"));
            (k, v.parse().unwrap_or_else(|e| panic!("{who}: {kv}: {e}")))
        })
        .collect();
    let get = |k: &str| *v.get(k).unwrap_or_else(|| panic!("{who}: no {k} in {line}")) as u64;
    assert_eq!(get("failures"), 0, "{who}");
    assert_eq!(get("seconds"), SECONDS, "{who}");
    assert_eq!(get("pushed_good"), SECONDS * 1000, "{who}");
    let kinds = ["good", "nan", "negative", "absurd", "out_of_order", "conflict", "duplicate", "bad_version"];
    let pushed: u64 = kinds.iter().map(|k| get(&format!("pushed_{k}"))).sum::<u64>() + get("burst");
    assert_eq!(get("pushed"), pushed, "{who}: accelerometer records are not gyro samples");
    assert_eq!(get("burst"), BURST, "{who}");
    assert_eq!(
        get("accepted") + get("duplicates") + get("rejected") + get("queue_dropped"),
        pushed,
        "{who}: a sample was lost without being counted"
    );
    assert_eq!(get("held") + get("dropped_oldest"), get("accepted"), "{who}");
    for k in ["nan", "negative", "absurd", "out_of_order", "conflict", "duplicate", "bad_version", "accel"] {
        assert!(get(&format!("pushed_{k}")) > 0, "{who}: no {k} sample was pushed: the mix does not exercise it");
    }
    // Before the backlog nothing can have filled the queue unless the camera thread stalled
    // for 4 s; stress.c then skips the exact per-kind checks and says so on stderr.
    if get("snapshot_queue_dropped") == 0 {
        assert_eq!(get("snapshot_accepted"), get("pushed_good"), "{who}");
        assert_eq!(get("snapshot_duplicates"), get("pushed_duplicate"), "{who}");
        assert_eq!(get("snapshot_rejected"), get("refused_at_push") + get("refused_at_drain"), "{who}");
        assert_eq!(get("queue_dropped"), BURST - QUEUE_CAPACITY, "{who}: the stalled backlog overflows the queue");
    }
    assert!(get("queue_full_results") > 0, "{who}");
    assert!(get("f_ok") > 0 && get("h_ok") > 0, "{who}: no pair was computed");
    assert_eq!(get("f_other") + get("h_other"), 0, "{who}");
    assert!(v["max_motion_px"] > 0.1, "{who}: the fields do not move");
    assert_eq!(get("recompute_differ"), 0, "{who}");
}

/// `libgyrofuse.a` and std instrumented for ThreadSanitizer, with nightly.
fn tsan_staticlib(target_dir: &Path, triple: &str) -> PathBuf {
    let mut cmd = nested_cargo("rustup");
    cmd.args(["run", "nightly", "cargo"]);
    cbuild::staticlib_args(&mut cmd, target_dir);
    run(cmd.args(["-Zbuild-std", "--target", triple, "--locked"]).env("RUSTFLAGS", "-Zsanitizer=thread"));
    target_dir.join(triple).join("debug/libgyrofuse.a")
}

/// The Rust toolchain's ThreadSanitizer runtime (LLVM compiler-rt) in nightly's sysroot.
fn tsan_runtime(triple: &str) -> PathBuf {
    let out = run(nested_cargo("rustup").args(["run", "nightly", "rustc", "--print", "sysroot"]));
    let dir = Path::new(String::from_utf8_lossy(&out.stdout).trim()).join("lib/rustlib").join(triple).join("lib");
    std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.ends_with("_rt.tsan.a")))
        .unwrap_or_else(|| panic!("no *_rt.tsan.a in {}", dir.display()))
}

/// Compiles `source` with gcc's ThreadSanitizer instrumentation and links it with `lib` and the
/// Rust toolchain's runtime `rt` (whole, as rustc links it into a sanitized executable).
fn gcc_tsan(source: &Path, lib: &Path, rt: &Path, exe: &Path) {
    let object = exe.with_extension("o");
    let mut cc = Command::new("gcc");
    cbuild::strict_c(&mut cc, "c11");
    run(cc.args(["-O1", "-fsanitize=thread", "-c"]).arg(source).arg("-o").arg(&object));
    let mut link = Command::new("gcc");
    link.arg(&object).arg(lib).arg("-Wl,--whole-archive").arg(rt).arg("-Wl,--no-whole-archive");
    cbuild::system_libs(&mut link);
    run(link.arg("-lrt").arg("-o").arg(exe));
}

fn tsan_env(cmd: &mut Command) -> &mut Command {
    cmd.env("TSAN_OPTIONS", "halt_on_error=1:second_deadlock_stack=1")
}
