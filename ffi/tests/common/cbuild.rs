//! Building and running the C clients of `tests/c/`: the libraries they link (built before the
//! tests and named by environment variables, [`prebuilt`]; only the ThreadSanitizer build, whose
//! instrumented std is what it tests, is built here), and the commands that compile and run C.
//!
//! `cargo test` links the tests against the rlib and leaves `target/debug/libgyrofuse.a` as the
//! last `cargo build` made it, so the tests that link the static or dynamic library are
//! `#[ignore]`d and run by the test scripts after they build it.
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
/// which would need a linker for the target) into `target_dir`: the ThreadSanitizer build.
pub fn staticlib_args(cmd: &mut Command, target_dir: &Path) {
    cmd.args([
        "rustc",
        "--quiet",
        "-p",
        "gyrofuse-ffi",
        "--lib",
        "--crate-type",
        "staticlib",
        "--target-dir",
    ])
    .arg(target_dir);
}

/// `file` in the folder the environment variable `var` names: a library built before the tests
/// (scripts/test.sh and scripts/test-all.sh build them and set the variables; `cargo test` does
/// not build a static or dynamic library from the current sources for its tests).
pub fn prebuilt(var: &str, file: &str) -> PathBuf {
    let dir = std::env::var_os(var).map(PathBuf::from).unwrap_or_else(|| {
        panic!("{var} is not set: it names the folder of {file}, built first (scripts/test.sh --only c-abi)")
    });
    let path = dir.join(file);
    assert!(path.is_file(), "{var}: no {file} in {}", dir.display());
    path
}

/// `libgyrofuse.a` for the host (default features), from `GYROFUSE_LIB_DIR`.
pub fn host_staticlib() -> PathBuf {
    prebuilt("GYROFUSE_LIB_DIR", "libgyrofuse.a")
}

/// `libgyrofuse.so` for the host with the features `jni` and `jni-test-hooks`, from
/// `GYROFUSE_JNI_LIB_DIR`.
pub fn jni_cdylib() -> PathBuf {
    prebuilt("GYROFUSE_JNI_LIB_DIR", "libgyrofuse.so")
}

/// `libgyrofuse.a` for aarch64-unknown-linux-gnu, from `GYROFUSE_AARCH64_LIB_DIR`.
pub fn aarch64_staticlib() -> PathBuf {
    prebuilt("GYROFUSE_AARCH64_LIB_DIR", "libgyrofuse.a")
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
    cmd.arg(format!("-std={std}"))
        .args(["-pedantic", "-Wall", "-Wextra", "-Werror", "-g", "-I"])
        .arg(include_dir());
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
    cmd.args([
        "-fsanitize=address,undefined",
        "-fno-omit-frame-pointer",
        "-fno-sanitize-recover=all",
    ])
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
