#!/usr/bin/env bash
# Runs every cargo-fuzz target of fuzz/ for N seconds each (default 20) and fails on any
# crash, printing each target's number of executions. Needs cargo-fuzz 0.13 and a nightly
# toolchain (AddressSanitizer needs nightly), which scripts/setup.sh installs; without nightly it
# falls back to stable with `--sanitizer none`.
#
#   scripts/fuzz.sh [seconds-per-target]
#
# Environment: FUZZ_JOBS (targets run at once, default: the number of CPUs), FUZZ_TARGETS
# (space-separated subset), FUZZ_TOOLCHAIN (nightly or stable), FUZZ_SANITIZER (address, none),
# FUZZ_BUILD_STD=1 (nightly: also build std instrumented, adding rust-src).
#
# Each run starts from the seeds in fuzz/corpus/<target>/ and writes what it finds into a
# scratch corpus under fuzz/target/, so the checked-in seeds stay as they are. A crash leaves
# its input in fuzz/artifacts/<target>/; `cargo +nightly fuzz run <target> <that file>` replays
# it, and `cargo fuzz fmt <target> <that file>` prints it.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-20}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
    echo "usage: $0 [seconds-per-target]" >&2
    exit 2
fi

step() { printf '\n==> %s\n' "$*"; }

# cargo-fuzz 0.13 (any 0.13.x will do).
if ! cargo fuzz --version 2>/dev/null | grep -q '^cargo-fuzz 0\.13\.'; then
    echo "$0: cargo-fuzz 0.13 is missing: run scripts/setup.sh" >&2
    exit 1
fi

toolchain="${FUZZ_TOOLCHAIN:-}"
if [ -z "$toolchain" ]; then
    if rustup run nightly rustc --version >/dev/null 2>&1; then
        toolchain=nightly
    else
        echo "no nightly toolchain: falling back to stable without a sanitizer" >&2
        toolchain=stable
    fi
fi
sanitizer="${FUZZ_SANITIZER:-}"
build_args=()
if [ "$toolchain" = nightly ]; then
    sanitizer="${sanitizer:-address}"
    # cargo-fuzz 0.13 uses the prebuilt std unless asked for --build-std (std with debug
    # assertions and the sanitizer), which needs nightly's rust-src.
    if [ -n "${FUZZ_BUILD_STD:-}" ]; then
        build_args+=(--build-std)
    fi
else
    # On stable only `--sanitizer none` works.
    sanitizer=none
fi
build_args+=(--sanitizer "$sanitizer")

targets="${FUZZ_TARGETS:-$(cargo "+$toolchain" fuzz list)}"
jobs="${FUZZ_JOBS:-$(nproc)}"
count=$(wc -w <<<"$targets")

step "building $count fuzz targets ($toolchain, sanitizer $sanitizer)"
cargo "+$toolchain" fuzz build "${build_args[@]}"

work=fuzz/target/smoke
rm -rf "$work"
mkdir -p "$work/logs"

run_target() {
    local t="$1"
    mkdir -p "$work/corpus/$t"
    set +e
    cargo "+$toolchain" fuzz run "${build_args[@]}" "$t" "$work/corpus/$t" "fuzz/corpus/$t" -- \
        -max_total_time="$seconds" -print_final_stats=1 >"$work/logs/$t.log" 2>&1
    echo $? >"$work/logs/$t.rc"
}

step "running each target for $seconds s, $jobs at a time"
for t in $targets; do
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do
        wait -n || true
    done
    run_target "$t" &
done
wait

failed=0
printf '\n%-22s %12s %10s  %s\n' target executions "exec/s" result
for t in $targets; do
    log="$work/logs/$t.log"
    rc=$(cat "$work/logs/$t.rc" 2>/dev/null || echo 1)
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    [ -n "$execs" ] || execs=$(sed -n 's/^#\([0-9]*\)[[:space:]]*DONE.*/\1/p' "$log" | tail -1)
    execs="${execs:-0}"
    result=ok
    [ "$rc" = 0 ] || { result="FAILED (exit $rc)"; failed=1; }
    printf '%-22s %12s %10s  %s\n' "$t" "$execs" "$((execs / seconds))" "$result"
done

if [ "$failed" != 0 ]; then
    for t in $targets; do
        [ "$(cat "$work/logs/$t.rc" 2>/dev/null || echo 1)" = 0 ] && continue
        step "$t failed: end of its log ($work/logs/$t.log)"
        log="$work/logs/$t.log"
        if grep -q 'panicked at' "$log"; then
            grep -m1 -A12 'panicked at' "$log"
            grep -E '^SUMMARY|Test unit written|^Base64' "$log" || true
        else
            grep -v '^\s*[0-9]*: \|^\s*at ' "$log" | tail -40
        fi
        echo "replay: cargo +$toolchain fuzz run ${build_args[*]} $t <artifact>"
    done
    exit 1
fi
echo "all $count fuzz targets ran $seconds s without a crash"
