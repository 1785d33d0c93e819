//! The C client `tests/c/abuse.c` (issue 24): two producers with a watchdog, a far-future
//! sample and reset, aliased outputs, configs that would fail every later call and handles that
//! are no engine, built with gcc under AddressSanitizer and UndefinedBehaviorSanitizer against
//! `libgyrofuse.a`; then its `--after-free` part (a second free, a push after free) built
//! without sanitizers, since it reads freed memory on purpose. And `tests/c/sync.c`: the sync
//! calls given NULLs, short buffers, unknown frames, an engine without sync and an estimate
//! refused, under the same sanitizers.
//!
//! Needs gcc with libasan and libubsan.

#[path = "common/cbuild.rs"]
mod cbuild;

use std::process::Command;

use cbuild::{asan_env, c_source, gcc_asan, host_staticlib, run, scratch, strict_c, system_libs};

#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn c_abuse_under_asan_and_ubsan() {
    let exe = scratch("c_abuse").join("abuse-asan");
    gcc_asan(&c_source("abuse.c"), &host_staticlib(), &exe, "c11");
    let out = run(asan_env(&mut Command::new(&exe)));
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(printed.contains("abuse ok"), "{printed}");
    eprint!("{printed}");
}

#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn c_calls_after_free_are_bad_handles() {
    let exe = scratch("c_abuse").join("abuse-plain");
    let mut cc = Command::new("gcc");
    strict_c(&mut cc, "c11");
    cc.arg("-O1").arg(c_source("abuse.c")).arg(host_staticlib());
    system_libs(&mut cc);
    run(cc.arg("-o").arg(&exe));
    let out = run(Command::new(&exe).arg("--after-free"));
    assert!(String::from_utf8_lossy(&out.stdout).contains("abuse ok"));
}

#[test]
#[ignore = "links libgyrofuse built first: scripts/test.sh --only c-abi"]
fn c_sync_calls_under_asan_and_ubsan() {
    let exe = scratch("c_abuse").join("sync-asan");
    gcc_asan(&c_source("sync.c"), &host_staticlib(), &exe, "c11");
    let out = run(asan_env(&mut Command::new(&exe)));
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(printed.contains("sync ok"), "{printed}");
    eprint!("{printed}");
}
