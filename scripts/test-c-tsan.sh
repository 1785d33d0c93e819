#!/usr/bin/env bash
# Runs the C stress client (ffi/tests/c/stress.c) under ThreadSanitizer with libgyrofuse and
# Rust's std instrumented too (ffi/tests/c_stress.rs, the #[ignore]d test). Installs what it
# needs: a nightly toolchain with rust-src (for -Zsanitizer=thread -Zbuild-std); gcc builds the C.
#
#   scripts/test-c-tsan.sh
#
# The instrumented build goes to target/tmp/c_stress_tsan/target, apart from the main cache;
# from scratch it takes about a minute on 2 cores, the stress run itself 4 s.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

if ! rustup run nightly rustc --version >/dev/null 2>&1; then
    step "installing the nightly toolchain"
    rustup toolchain install nightly --profile minimal --no-self-update
fi
if ! rustup component list --toolchain nightly --installed | grep -q '^rust-src'; then
    step "adding rust-src to nightly (for -Zbuild-std)"
    rustup component add rust-src --toolchain nightly
fi

step "C stress client under ThreadSanitizer (library instrumented)"
cargo test -p gyrofuse-ffi --test c_stress --locked -- --ignored --nocapture
