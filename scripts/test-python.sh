#!/usr/bin/env bash
# Tests the Python side (model/python/: the OpenCV baselines, the GHOF converter, the GyroFlow+
# network and its exports, the shipped weights, and the tract runtime against onnxruntime and
# PyTorch through `gyrofuse flow`).
#
# Creates the virtual environment target/python-venv from model/python/requirements.txt when it
# is missing or the requirements changed (installing Debian's python3-venv first where
# `python3 -m venv` cannot work), then runs the unit tests with plain `python -m unittest`.
# The tests that read a real `gyrofuse synth` dataset use the gyrofuse tool, built here in the
# dev profile (already built by the workspace tests, so this is quick).
#
#   ./scripts/test-python.sh               # exits non-zero when a test fails
#   ./scripts/test-python.sh --setup-only  # only creates the environment
set -euo pipefail
cd "$(dirname "$0")/.."

as_root() {
    if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi
}

PYTHON=${PYTHON:-python3}
VENV=target/python-venv
REQ=model/python/requirements.txt

if ! "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1; then
    echo "installing python3-venv (needed by '$PYTHON -m venv')"
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
fi
if [ ! -x "$VENV/bin/python" ] || ! cmp -s "$REQ" "$VENV/requirements.txt"; then
    rm -rf "$VENV"
    "$PYTHON" -m venv "$VENV"
    "$VENV/bin/pip" install -q --disable-pip-version-check -r "$REQ"
    cp "$REQ" "$VENV/requirements.txt"
fi
[ "${1:-}" = --setup-only ] && exit 0

cargo build -q -p gyrofuse-model --bin gyrofuse --locked
export GYROFUSE_BIN="$PWD/target/debug/gyrofuse"
cd model/python
PYTHONDONTWRITEBYTECODE=1 "../../$VENV/bin/python" -m unittest discover -s tests -t . -v
