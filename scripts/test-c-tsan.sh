#!/usr/bin/env bash
# Runs the C stress client (ffi/tests/c/stress.c) under ThreadSanitizer with libgyrofuse and
# Rust's std instrumented too (ffi/tests/c_stress.rs, the #[ignore]d test). Needs a nightly
# toolchain with rust-src (for -Zsanitizer=thread -Zbuild-std; scripts/setup.sh installs it);
# gcc builds the C.
#
#   scripts/test-c-tsan.sh
#
# The instrumented build goes to target/tmp/c_stress_tsan/target, apart from the main cache;
# from scratch it takes about a minute on 2 cores, the stress run itself 4 s.
set -euo pipefail
cd "$(dirname "$0")/.."


if ! rustup component list --toolchain nightly --installed 2>/dev/null | grep -q '^rust-src'; then
    echo "$0: nightly with rust-src is missing: run scripts/setup.sh" >&2
    exit 1
fi
cargo test -p gyrofuse-ffi --test c_stress --locked -- --ignored --nocapture thread_sanitizer
