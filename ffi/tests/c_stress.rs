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
#[path = "common/stress.rs"]
mod stress;

use std::path::{Path, PathBuf};
use std::process::Command;

use cbuild::{
    asan_env, c_source, gcc_asan, host_staticlib, host_triple, nested_cargo, output, run, scratch,
};
use stress::{SECONDS, check_summary};

#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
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
        !canary.status.success()
            && report.contains("ThreadSanitizer: data race")
            && report.contains("push_gyro"),
        "the deliberate race between C and the library was not reported ({}): ThreadSanitizer does not see the \
         library's accesses\n{report}",
        canary.status
    );

    let started = std::time::Instant::now();
    let out = run(tsan_env(Command::new(&exe).arg(SECONDS.to_string())));
    eprintln!("stress under TSan: {:.1} s", started.elapsed().as_secs_f64());
    check_summary(&String::from_utf8_lossy(&out.stdout), "TSan");
}

/// `libgyrofuse.a` and std instrumented for ThreadSanitizer, with nightly.
fn tsan_staticlib(target_dir: &Path, triple: &str) -> PathBuf {
    let mut cmd = nested_cargo("rustup");
    cmd.args(["run", "nightly", "cargo"]);
    cbuild::staticlib_args(&mut cmd, target_dir);
    run(cmd
        .args(["-Zbuild-std", "--target", triple, "--locked"])
        .env("RUSTFLAGS", "-Zsanitizer=thread"));
    target_dir.join(triple).join("debug/libgyrofuse.a")
}

/// The Rust toolchain's ThreadSanitizer runtime (LLVM compiler-rt) in nightly's sysroot.
fn tsan_runtime(triple: &str) -> PathBuf {
    let out = run(nested_cargo("rustup").args(["run", "nightly", "rustc", "--print", "sysroot"]));
    let dir = Path::new(String::from_utf8_lossy(&out.stdout).trim())
        .join("lib/rustlib")
        .join(triple)
        .join("lib");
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
