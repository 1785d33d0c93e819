//! The C clients on aarch64 (phones are ARM): `libgyrofuse.a` for `aarch64-unknown-linux-gnu`,
//! `tests/c/replay.c` and `tests/c/stress.c` cross-compiled with `aarch64-linux-gnu-gcc`
//! (`-Wall -Wextra -Werror`, AddressSanitizer and UndefinedBehaviorSanitizer) and run under
//! `qemu-aarch64-static -L /usr/aarch64-linux-gnu`.
//!
//! replay.c's homographies, field and warps must equal, bit for bit, gyrofuse_core's computed
//! on the host (x86-64) from the same samples: the same comparison as `tests/c_client.rs`
//! (`tests/common/replay.rs`), no tolerance. They can: the core's float functions are the
//! `libm` crate's (Rust code, not the platform's libm), and rustc never fuses a multiply and an
//! add into an FMA unless the code asks, so both architectures run the same IEEE operations.
//! stress.c's two threads must account for every sample (`tests/common/stress.rs`).
//!
//! LeakSanitizer cannot stop the world under qemu-user, so leaks are checked on the host only
//! (`detect_leaks=0` here).
//!
//! `#[ignore]`d: needs the rustup target `aarch64-unknown-linux-gnu`, `gcc-aarch64-linux-gnu`,
//! `libc6-dev-arm64-cross` and `qemu-user-static` (scripts/setup.sh installs them) and
//! `libgyrofuse.a` built for aarch64 in `GYROFUSE_AARCH64_LIB_DIR` (`scripts/test-all.sh --only
//! aarch64-c` builds it and runs `cargo test -p gyrofuse-ffi --test c_aarch64 -- --ignored`).

#[path = "common/cbuild.rs"]
mod cbuild;
#[path = "common/replay.rs"]
mod replay;
#[path = "common/stress.rs"]
mod stress;

use std::path::Path;
use std::process::Command;

use cbuild::{aarch64_staticlib, c_source, run, scratch, strict_c, system_libs};
use replay::SourcePlane;

const NEEDS: &str = "needs aarch64-linux-gnu-gcc, qemu-aarch64-static and the rustup target aarch64-unknown-linux-gnu \
                     (scripts/test-all.sh installs them and runs this)";

#[test]
#[ignore = "needs aarch64 gcc, qemu-user and libgyrofuse.a for aarch64: scripts/test-all.sh --only aarch64-c"]
fn c_client_on_aarch64_is_bit_identical_to_the_host_core() {
    let tmp = scratch("c_aarch64");
    let recording = tmp.join("recording.txt");
    replay::convert_recording(&recording);
    let plane = SourcePlane::synthetic();
    let plane_path = tmp.join("plane.bin");
    plane.write(&plane_path);

    let exe = tmp.join("replay");
    cross_gcc(&c_source("replay.c"), &exe, "c99");
    let out = tmp.join("replay-out.txt");
    let started = std::time::Instant::now();
    run(qemu(&exe).arg(&recording).arg(&plane_path).arg(&out).arg(env!("CARGO_PKG_VERSION")));
    eprintln!("replay under qemu-aarch64: {:.1} s", started.elapsed().as_secs_f64());

    let text = std::fs::read_to_string(&out).unwrap();
    // The core engine (256 KiB) is built on the stack, several copies deep in a debug build.
    let check = std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(move || {
            replay::check_output(&recording, &plane, &text, "aarch64 C client under qemu")
        })
        .unwrap();
    check.join().unwrap();
}

#[test]
#[ignore = "needs aarch64 gcc, qemu-user and libgyrofuse.a for aarch64: scripts/test-all.sh --only aarch64-c"]
fn stress_on_aarch64_counts_every_sample() {
    let tmp = scratch("c_aarch64");
    let exe = tmp.join("stress");
    cross_gcc(&c_source("stress.c"), &exe, "c11");
    let out = run(qemu(&exe).arg(stress::SECONDS.to_string()));
    stress::check_summary(&String::from_utf8_lossy(&out.stdout), "aarch64 under qemu");
}

/// Cross-compiles `source` against the aarch64 `libgyrofuse.a` into `exe`.
fn cross_gcc(source: &Path, exe: &Path, std: &str) {
    let lib = aarch64_staticlib();
    let mut cmd = Command::new("aarch64-linux-gnu-gcc");
    strict_c(&mut cmd, std);
    cmd.args([
        "-fsanitize=address,undefined",
        "-fno-omit-frame-pointer",
        "-fno-sanitize-recover=all",
    ])
    .arg(source)
    .arg(&lib);
    system_libs(&mut cmd);
    let out = cmd
        .arg("-o")
        .arg(exe)
        .output()
        .unwrap_or_else(|e| panic!("aarch64-linux-gnu-gcc: {e}: {NEEDS}"));
    assert!(out.status.success(), "{cmd:?} failed: {}", String::from_utf8_lossy(&out.stderr));
}

/// `exe` under qemu-user, with the aarch64 sysroot and fatal sanitizer reports.
fn qemu(exe: &Path) -> Command {
    let mut cmd = Command::new("qemu-aarch64-static");
    cmd.args(["-L", "/usr/aarch64-linux-gnu"])
        .arg(exe)
        .env("ASAN_OPTIONS", "detect_leaks=0:abort_on_error=1")
        .env("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1");
    cmd
}
