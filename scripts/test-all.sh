#!/usr/bin/env bash
# Every test of gyrofuse: what CI (.ci/run) calls and the README's full test command. Installs
# what it needs first (scripts/setup.sh), then runs the stages in order; each prints its time.
# scripts/test.sh is the fast subset.
#
#   ./scripts/test-all.sh                        # setup, then every stage
#   ./scripts/test-all.sh --only tsan,python     # setup, then those stages
#   ./scripts/test-all.sh --list                 # the stages
#   ./scripts/test-all.sh --only aarch64-runtime # setup, then the extra stage (about 15 min)
#
# The real recording is read from ../shared/data/xiaomi-cc9-20200109 beside the checkout, or
# from $GYROFUSE_DATA.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/stages.sh

# +aarch64-runtime, tract built for aarch64 and run under qemu-user, is an extra: its build alone
# is a quarter of a full run, which CI's time limit cannot hold (docs/testing.md).
stages=(lint workspace c-abi network loom miri space no-std aarch64-core aarch64-c tsan
        python learning android-java android cmake fuzz-seeds fuzz-smoke results +aarch64-runtime)
if [ "${1:-}" != --list ]; then
    ./scripts/setup.sh
    printf '==> setup: %d s\n' "$SECONDS"
fi
run_stages "$0" "${stages[@]}" -- "$@"
