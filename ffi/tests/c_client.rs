//! The C client `tests/c/replay.c`, built with gcc (C99, `-Wall -Wextra -Werror`, AddressSanitizer
//! and UndefinedBehaviorSanitizer) against `libgyrofuse.a`, replays the real recording
//! (`../shared/data/xiaomi-cc9-20200109`, or `$GYROFUSE_DATA`), warps a plane and checks bad
//! input; its homographies, field and warps must equal, bit for bit, gyrofuse_core's computed
//! here from the same samples (`tests/common/replay.rs`). Also: the header compiles as C99 and
//! as C++. The same client on aarch64 under qemu-user is `tests/c_aarch64.rs`.
//!
//! Needs gcc and g++ with libasan and libubsan.

#[path = "common/cbuild.rs"]
mod cbuild;
#[path = "common/replay.rs"]
mod replay;

use std::process::Command;

use cbuild::{asan_env, c_source, gcc_asan, host_staticlib, include_dir, run, scratch};
use replay::SourcePlane;

#[test]
fn header_compiles_as_c99_and_cxx11() {
    let header = include_dir().join("gyrofuse.h");
    run(Command::new("gcc")
        .args(["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", "-x", "c"])
        .arg(&header));
    run(Command::new("g++")
        .args(["-std=c++11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", "-x", "c++"])
        .arg(&header));
}

#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn c_client_replays_the_recording_bit_identically() {
    let tmp = scratch("c_client");
    let recording = tmp.join("recording.txt");
    replay::convert_recording(&recording);
    let plane = SourcePlane::synthetic();
    let plane_path = tmp.join("plane.bin");
    plane.write(&plane_path);

    let exe = tmp.join("replay");
    gcc_asan(&c_source("replay.c"), &host_staticlib(), &exe, "c99");
    let out = tmp.join("replay-out.txt");
    run(asan_env(
        Command::new(&exe)
            .arg(&recording)
            .arg(&plane_path)
            .arg(&out)
            .arg(env!("CARGO_PKG_VERSION")),
    ));

    let text = std::fs::read_to_string(&out).unwrap();
    // The core engine (256 KiB) is built on the stack, several copies deep in a debug build.
    let check = std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(move || replay::check_output(&recording, &plane, &text, "x86-64 C client"))
        .unwrap();
    check.join().unwrap();
}
