# The test stages of scripts/test.sh and scripts/test-all.sh, one function each, and the runner
# both use: `run_stages NAME... -- ARGS` runs the named stages in order (or only those given
# with --only), prints each one's time and a summary, and stops at the first failure. A name
# written `+NAME` is an extra stage: listed, and run only when --only names it.
# Sourced, not run. Everything it needs is installed by scripts/setup.sh.

# The real recording (../shared/data beside the checkout, or $GYROFUSE_DATA).
export GYROFUSE_DATA="${GYROFUSE_DATA:-$PWD/../shared/data/xiaomi-cc9-20200109}"
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64-static -L /usr/aarch64-linux-gnu"
VENV_PYTHON="$PWD/target/python-venv/bin/python"
source scripts/release-args.sh
# On CI every build starts clean, so incremental compilation's caches (gigabytes under
# target/debug/incremental) are disk spent for nothing.
if [ -n "${CI:-}" ]; then export CARGO_INCREMENTAL=0; fi

stage_help_lint="rustfmt, and clippy with warnings as errors (the workspace with gyrofuse-ffi's JNI and network features, and gyrofuse-ffi without them)"
stage_lint() {
    cargo fmt --all -- --check
    cargo clippy --workspace --all-targets --locked --features gyrofuse-ffi/jni-test-hooks,gyrofuse-ffi/network \
        -- -D warnings
    cargo clippy -p gyrofuse-ffi --all-targets --locked -- -D warnings
}

stage_help_unit="unit tests of every crate, the core's property tests, doc tests"
stage_unit() {
    cargo test --workspace --lib --bins --locked
    cargo test -p gyrofuse-core --tests --locked
    cargo test --workspace --doc --locked
}

stage_help_workspace="every test target of the workspace in release (unit, property, real recording, CLI, benches once), doc tests; the unit and property tests of the crates without tract in a debug build too"
stage_workspace() {
    # Release, sharing tract's build with every later stage (scripts/release-args.sh): the
    # network in an unoptimised build takes minutes a run.
    cargo test --release --all-targets "${RELEASE_ARGS[@]}"
    cargo test --release --doc "${RELEASE_ARGS[@]}"
    # Debug builds check integer overflow: the core's, gyrofuse-ffi's (default features) and
    # gyrofuse-io's unit tests and the core's property tests again.
    cargo test --locked -p gyrofuse-core --lib --tests
    cargo test --locked -p gyrofuse-ffi -p gyrofuse-io --lib
}

# The libraries the C and JVM tests link, built from the current sources (cargo test does not
# build them): libgyrofuse.a with the default features, libgyrofuse.so with the JNI natives and
# the test hooks. Copied out of target/debug, which the next build overwrites.
build_ffi_libraries() {
    local dir=target/ffi-libs
    rm -rf "$dir" && mkdir -p "$dir/default" "$dir/jni"
    cargo build -q -p gyrofuse-ffi --lib --locked
    cp target/debug/libgyrofuse.a "$dir/default/"
    cargo build -q -p gyrofuse-ffi --lib --features jni-test-hooks --locked
    cp target/debug/libgyrofuse.so "$dir/jni/"
    export GYROFUSE_LIB_DIR="$PWD/$dir/default" GYROFUSE_JNI_LIB_DIR="$PWD/$dir/jni"
}

stage_help_c_abi="the C clients of the C ABI under ASan and UBSan (replay, abuse, stress), the HAL glue, the JVM binding under -Xcheck:jni"
stage_c_abi() {
    build_ffi_libraries
    cargo test -p gyrofuse-ffi --locked --test c_client --test c_abuse --test c_stress --test hal_glue --test jvm \
        -- --ignored --skip thread_sanitizer
}

stage_help_c_abi_fast="the C clients of the C ABI under ASan and UBSan (replay, abuse, stress)"
stage_c_abi_fast() {
    build_ffi_libraries
    cargo test -p gyrofuse-ffi --locked --test c_client --test c_abuse --test c_stress -- --ignored --skip thread_sanitizer
}

stage_help_network="the shipped int8 network (release builds): aligning the real recording better than the gyro field; the same flow through the command line, C and the JVM"
stage_network() {
    # The tool, the libraries and the tests in one build (scripts/release-args.sh); the tool and
    # libraries copied out of target/release, which later builds overwrite.
    local dir=target/ffi-libs/network
    cargo build --release --all-targets -q "${RELEASE_ARGS[@]}"
    rm -rf "$dir" && mkdir -p "$dir"
    cp target/release/libgyrofuse.a target/release/libgyrofuse.so target/release/gyrofuse "$dir/"
    cargo test --release "${RELEASE_ARGS[@]}" --test network -- --ignored
    GYROFUSE_E2E_LIB_DIR="$PWD/$dir" GYROFUSE_E2E_TOOL="$PWD/$dir/gyrofuse" \
        cargo test --release "${RELEASE_ARGS[@]}" --test model_e2e -- --ignored --nocapture
}

stage_help_loom="the sensor queue's loom model: every interleaving of one and of two producers"
stage_loom() {
    # Its own target folder: --cfg loom rebuilds every crate.
    RUSTFLAGS="--cfg loom" CARGO_TARGET_DIR=target/loom \
        cargo test -p gyrofuse-ffi --lib --release --locked queue::loom_model
}

stage_help_miri="Miri on gyrofuse-ffi's unit tests (nightly; tests that need minutes under Miri say why they are ignored)"
stage_miri() {
    CARGO_TARGET_DIR=target/miri cargo +nightly miri test -p gyrofuse-ffi --lib --locked
}

stage_help_no_std="gyrofuse-core built for thumbv7em-none-eabihf: no_std without alloc"
stage_no_std() {
    cargo build -p gyrofuse-core --target thumbv7em-none-eabihf --locked
}

stage_help_aarch64_core="gyrofuse-core's tests for aarch64-unknown-linux-gnu under qemu-user"
stage_aarch64_core() {
    cargo test -p gyrofuse-core --target aarch64-unknown-linux-gnu --lib --tests --locked
}

stage_help_aarch64_c="the C clients (replay, stress) cross-built for aarch64 and run under qemu-user"
stage_aarch64_c() {
    cargo rustc -q -p gyrofuse-ffi --lib --crate-type staticlib --target aarch64-unknown-linux-gnu --locked
    GYROFUSE_AARCH64_LIB_DIR="$PWD/target/aarch64-unknown-linux-gnu/debug" \
        cargo test -p gyrofuse-ffi --test c_aarch64 --locked -- --ignored
}

stage_help_aarch64_runtime="the network runtime (tract) on aarch64 under qemu-user, against the x86-64 outputs"
stage_aarch64_runtime() {
    ./scripts/test-runtime-aarch64.sh
}

stage_help_tsan="the C stress client under ThreadSanitizer (library and std instrumented, nightly)"
stage_tsan() {
    ./scripts/test-c-tsan.sh
}

stage_help_learning="the network's learning tests: the diagnostic tasks, then short trainings on a shift, a mover, the fusion task (pinned and free maps) and the homography decoder alone that must learn (PyTorch, CPU, two processes)"
stage_learning() {
    # Each learning test trains on one thread for minutes: two processes, one per core.
    (
        cd model/python
        export PYTHONDONTWRITEBYTECODE=1
        "$VENV_PYTHON" -m unittest tests.test_tasks
        "$VENV_PYTHON" -m unittest tests.test_learning.Mover tests.test_learning.FreeFusionMap & mover=$!
        status=0
        "$VENV_PYTHON" -m unittest tests.test_learning.ConstantShift tests.test_learning.Fusion \
            tests.test_learning.HomographyDecoderAlone || status=$?
        wait "$mover" || status=$?
        exit "$status"
    )
}

stage_help_python="model/python but the learning tests: baselines, GHOF converter, the network, its exports, the shipped weights, tract parity"
stage_python() {
    ./scripts/test-python.sh
}

stage_help_android_java="android-shim Java: compile check against android.jar API 23, host tests"
stage_android_java() {
    ./scripts/test-android-java.sh
}

stage_help_android="libgyrofuse.a for aarch64-linux-android, its symbols, the HAL glue for aarch64"
stage_android() {
    ./scripts/build-android.sh
}

stage_help_cmake="the gyrofuse CMake package, built and run by a consumer"
stage_cmake() {
    ./android-shim/cmake/test-consumer.sh
}

stage_help_fuzz_seeds="every fuzz target's entry on every seed (stable)"
stage_fuzz_seeds() {
    cargo test --manifest-path fuzz/Cargo.toml --locked
}

stage_help_fuzz_smoke="20 s of libFuzzer per fuzz target (nightly, AddressSanitizer)"
stage_fuzz_smoke() {
    ./scripts/fuzz.sh 20
}

stage_help_results="docs/results.md and the README's results table match the JSON reports; the generator's tests"
stage_results() {
    python3 scripts/results.py --check
    python3 -m unittest discover -s scripts -p 'test_results.py'
}

stage_help_space="frees the disk the loom, Miri and end-to-end builds took (later stages need it)"
stage_space() {
    rm -rf target/loom target/miri
}

# run_stages "$0" STAGE... [+EXTRA...] -- [--only STAGE[,STAGE...]] [--list]
run_stages() {
    local script="$1"; shift
    local all=() defaults=()
    while [ $# -gt 0 ] && [ "$1" != -- ]; do
        all+=("${1#+}")
        [ "${1#+}" = "$1" ] && defaults+=("$1")
        shift
    done
    [ "${1:-}" = -- ] && shift
    local only=""
    while [ $# -gt 0 ]; do
        case "$1" in
            --only) only="${2:?--only needs a stage name}"; shift 2 ;;
            --only=*) only="${1#--only=}"; shift ;;
            --list)
                for s in "${all[@]}"; do
                    local h="stage_help_${s//-/_}" extra=""
                    [[ " ${defaults[*]} " == *" $s "* ]] || extra=" (extra: only with --only)"
                    printf '%-18s %s%s\n' "$s" "${!h}" "$extra"
                done
                return 0 ;;
            *) echo "usage: $script [--only STAGE[,STAGE...]] [--list]" >&2; return 2 ;;
        esac
    done
    local chosen=("${defaults[@]}")
    if [ -n "$only" ]; then
        chosen=()
        local want
        for want in ${only//,/ }; do
            local known=0 s
            for s in "${all[@]}"; do [ "$s" = "$want" ] && known=1; done
            if [ "$known" = 0 ]; then
                echo "$script: no stage '$want'; the stages: ${all[*]}" >&2
                return 2
            fi
            chosen+=("$want")
        done
    fi
    local summary=() start total_start=$SECONDS s stage_tmp_root
    stage_tmp_root=$(mktemp -d "${TMPDIR:-/tmp}/gyrofuse-stages.XXXXXX")
    for s in "${chosen[@]}"; do
        local help="stage_help_${s//-/_}"
        printf '\n==> %s: %s\n' "$s" "${!help}"
        start=$SECONDS
        # Each stage's temporary files (the tests' scratch folders, the C builds' objects) in a
        # folder of its own, removed when the stage ends: a clean CI machine may have little disk,
        # and a full disk kills the linker with SIGBUS. Outside the checkout: a Cargo project made
        # in it (Miri's sysroot build on a machine without one) would take this workspace for
        # its own and refuse to build.
        local tmp="$stage_tmp_root/$s"
        rm -rf "$tmp" && mkdir -p "$tmp"
        # A subshell of its own with errexit, run outside any condition (where bash would
        # ignore errexit inside the function): its first failing command fails the stage.
        local rc
        set +e
        ( set -euo pipefail; export TMPDIR="$tmp"; "stage_${s//-/_}" )
        rc=$?
        set -e
        rm -rf "$tmp"
        # Its time and the disk left as it ends: a run cut off before the summary (CI's time limit)
        # still says where its time went, and a stage that fails for want of disk says so.
        printf '==> %s: %d s (%d s in all), %s free on the disk of target/\n' "$s" $((SECONDS - start)) \
            $((SECONDS - total_start)) "$(df -h --output=avail target | tail -1 | tr -d ' ')"
        if [ "$rc" != 0 ]; then
            summary+=("$(printf '%-18s %5d s  FAILED' "$s" $((SECONDS - start)))")
            printf '\n'
            printf '%s\n' "${summary[@]}"
            printf '\nstage %s failed\n' "$s" >&2
            rmdir "$stage_tmp_root"
            return 1
        fi
        summary+=("$(printf '%-18s %5d s' "$s" $((SECONDS - start)))")
    done
    rmdir "$stage_tmp_root"
    printf '\n==> stage times\n'
    printf '%s\n' "${summary[@]}"
    printf '%-18s %5d s\n' total $((SECONDS - total_start))
    printf '\nall %d stages passed\n' "${#chosen[@]}"
}
