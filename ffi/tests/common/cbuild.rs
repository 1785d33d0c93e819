//! Building and running the C clients of `tests/c/`: `libgyrofuse.a` from the current sources
//! (for the host, for another target, or with nightly and ThreadSanitizer), each in a target
//! folder of its own under `CARGO_TARGET_TMPDIR`, and the commands that compile and run C.
//!
//! `cargo test` links the tests against the rlib and leaves `target/debug/libgyrofuse.a` as the
//! last `cargo build` made it, so the static library is built here; never in the main target
//! folder, whose lock the outer cargo may hold and whose cache special flags would spoil.
//!
//! Included by `#[path]` from each C test; not every test uses every helper.
#![allow(dead_code)] // Reason: each test binary uses a different part of these helpers.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The ffi crate's folder.
pub fn ffi_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The folder of `gyrofuse.h`.
pub fn include_dir() -> PathBuf {
    ffi_dir().join("include")
}

/// The C source `tests/c/<name>`.
pub fn c_source(name: &str) -> PathBuf {
    ffi_dir().join("tests/c").join(name)
}

/// A scratch folder `CARGO_TARGET_TMPDIR/<name>`, created.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    dir
}

/// Runs `cmd`, panicking with its output unless it succeeds.
pub fn run(cmd: &mut Command) -> Output {
    let out = output(cmd);
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs `cmd` and returns what it did, whatever its status.
pub fn output(cmd: &mut Command) -> Output {
    cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e} (is it installed?)"))
}

/// A cargo command for a nested build: without the variables the outer `cargo test` (or a
/// rustup proxy) set, which would otherwise pick its toolchain, target folder or flags.
pub fn nested_cargo(program: &str) -> Command {
    let mut cmd = Command::new(program);
    for var in [
        "CARGO",
        "CARGO_TARGET_DIR",
        "CARGO_BUILD_TARGET",
        "CARGO_ENCODED_RUSTFLAGS",
        "CARGO_BUILD_RUSTFLAGS",
        "RUSTFLAGS",
        "RUSTC",
        "RUSTC_WRAPPER",
        "RUSTC_WORKSPACE_WRAPPER",
        "RUSTDOC",
        "RUSTUP_TOOLCHAIN",
    ] {
        cmd.env_remove(var);
    }
    cmd.current_dir(ffi_dir());
    cmd
}

/// This test's cargo with its toolchain kept (`RUSTUP_TOOLCHAIN` stays: a dependency's own
/// rust-toolchain file, as simd_cesu8's under jni naming nightly, would otherwise pick another
/// rustc), without the outer target folder, target and flags; run in the ffi crate.
pub fn toolchain_cargo() -> Command {
    let mut cmd = Command::new(env!("CARGO"));
    for var in ["CARGO_TARGET_DIR", "CARGO_BUILD_TARGET", "RUSTFLAGS", "CARGO_ENCODED_RUSTFLAGS"] {
        cmd.env_remove(var);
    }
    cmd.current_dir(ffi_dir());
    cmd
}

/// `cargo rustc` arguments that build gyrofuse-ffi as a static library only (not the cdylib,
/// which would need a linker for the target) into `target_dir`.
pub fn staticlib_args(cmd: &mut Command, target_dir: &Path) {
    cmd.args(["rustc", "--quiet", "-p", "gyrofuse-ffi", "--lib", "--crate-type", "staticlib", "--target-dir"])
        .arg(target_dir);
}

/// `libgyrofuse.a` for the host with this test's cargo (debug), shared by the host C tests.
pub fn host_staticlib() -> PathBuf {
    let target = scratch("c-host").join("target");
    let mut cmd = nested_cargo(env!("CARGO"));
    staticlib_args(&mut cmd, &target);
    run(&mut cmd);
    target.join("debug/libgyrofuse.a")
}

/// `libgyrofuse.a` for `triple` with this test's cargo (debug); the rustup target must be
/// installed.
pub fn cross_staticlib(triple: &str) -> PathBuf {
    let target = scratch(&format!("c-{triple}")).join("target");
    let mut cmd = nested_cargo(env!("CARGO"));
    staticlib_args(&mut cmd, &target);
    run(cmd.args(["--target", triple]));
    target.join(triple).join("debug/libgyrofuse.a")
}

/// The host's target triple, from `rustc -vV`.
pub fn host_triple() -> String {
    let out = run(nested_cargo("rustc").arg("-vV"));
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_owned))
        .expect("rustc -vV names the host")
}

/// The gcc flags of every C client: C99/C11 as given, warnings as errors, debug info.
pub fn strict_c(cmd: &mut Command, std: &str) {
    cmd.arg(format!("-std={std}")).args(["-pedantic", "-Wall", "-Wextra", "-Werror", "-g", "-I"]).arg(include_dir());
}

/// The libraries a program linking `libgyrofuse.a` needs (Rust's std: threads, dl, libm).
pub fn system_libs(cmd: &mut Command) {
    cmd.args(["-lpthread", "-ldl", "-lm"]);
}

/// Compiles `source` with gcc under AddressSanitizer and UndefinedBehaviorSanitizer against
/// `lib` into `exe`.
pub fn gcc_asan(source: &Path, lib: &Path, exe: &Path, std: &str) {
    let mut cmd = Command::new("gcc");
    strict_c(&mut cmd, std);
    cmd.args(["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=all"])
        .arg(source)
        .arg(lib);
    system_libs(&mut cmd);
    run(cmd.arg("-o").arg(exe));
}

/// The environment that makes any sanitizer report fatal.
pub fn asan_env(cmd: &mut Command) -> &mut Command {
    cmd.env("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=1")
        .env("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
}
