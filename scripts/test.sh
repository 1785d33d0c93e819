#!/usr/bin/env bash
# The fast test command, to run before each commit: formatting and lints, every crate's unit
# tests and the core's property tests, the C ABI's clients under ASan and UBSan, the no_std
# build, the fuzz targets on their seeds, the network's learning tests and the generated
# results. Meant for 10 minutes or less on 2 cores once scripts/setup.sh has run and the first
# build is done; it downloads nothing. scripts/test-all.sh runs everything.
#
#   ./scripts/test.sh                    # every fast stage
#   ./scripts/test.sh --only lint,unit   # some of them
#   ./scripts/test.sh --list             # the stages
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/stages.sh

run_stages "$0" lint unit c-abi-fast no-std fuzz-seeds learning results -- "$@"
