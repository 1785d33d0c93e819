#!/usr/bin/env bash
# Installs what scripts/test.sh and scripts/test-all.sh need, once per machine; each step is
# skipped when what it installs is there, and any failure stops the script.
#
#   ./scripts/setup.sh           # everything
#   ./scripts/setup.sh --fast    # only what scripts/test.sh needs
#
# - Debian packages (sudo where not root): gcc and g++ with their sanitizer runtimes, a JDK
#   (javac, java), Python 3 with venv; for the full set also the aarch64 cross compiler, its C
#   library and qemu-user.
# - rustup: rustfmt and clippy; the targets thumbv7em-none-eabihf (the no_std build), and for
#   the full set aarch64-unknown-linux-gnu and aarch64-linux-android; a nightly toolchain with
#   miri and rust-src (Miri, ThreadSanitizer, the fuzzers).
# - cargo-fuzz 0.13 (full set).
# - The Python environment target/python-venv from model/python/requirements.txt (PyTorch from
#   PyPI, about 5 GB; remade when the requirements change).
set -euo pipefail
cd "$(dirname "$0")/.."

full=1
case "${1:-}" in
    "") ;;
    --fast) full=0 ;;
    *) echo "usage: $0 [--fast]" >&2; exit 2 ;;
esac

step() { printf '\n==> setup: %s\n' "$*"; }

as_root() {
    if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi
}

need=()
command -v gcc >/dev/null || need+=(gcc)
command -v g++ >/dev/null || need+=(g++)
{ command -v javac >/dev/null && command -v java >/dev/null; } || need+=(openjdk-17-jdk-headless)
command -v python3 >/dev/null || need+=(python3)
python3 -c 'import ensurepip, venv' >/dev/null 2>&1 || need+=(python3-venv)
if [ "$full" = 1 ]; then
    command -v aarch64-linux-gnu-gcc >/dev/null || need+=(gcc-aarch64-linux-gnu libc6-dev-arm64-cross)
    command -v qemu-aarch64-static >/dev/null || need+=(qemu-user-static)
fi
if [ ${#need[@]} -gt 0 ]; then
    step "Debian packages: ${need[*]}"
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi

step "rustup components and targets"
rustup component add rustfmt clippy >/dev/null
targets=(thumbv7em-none-eabihf)
[ "$full" = 1 ] && targets+=(aarch64-unknown-linux-gnu aarch64-linux-android)
rustup target add "${targets[@]}" >/dev/null

if [ "$full" = 1 ]; then
    if ! rustup run nightly rustc --version >/dev/null 2>&1; then
        step "the nightly toolchain"
        rustup toolchain install nightly --profile minimal --no-self-update
    fi
    rustup component add --toolchain nightly miri rust-src >/dev/null
    if ! cargo fuzz --version 2>/dev/null | grep -q '^cargo-fuzz 0\.13\.'; then
        step "cargo-fuzz 0.13"
        cargo install cargo-fuzz --locked --version '^0.13'
    fi
fi

venv=target/python-venv
req=model/python/requirements.txt
if [ ! -x "$venv/bin/python" ] || ! cmp -s "$req" "$venv/requirements.txt"; then
    step "the Python environment $venv ($req)"
    rm -rf "$venv"
    python3 -m venv "$venv"
    # No wheel cache: PyTorch's wheels are gigabytes that a CI machine's disk need not hold twice.
    "$venv/bin/pip" install -q --disable-pip-version-check --no-cache-dir -r "$req"
    cp "$req" "$venv/requirements.txt"
fi
step "done"
