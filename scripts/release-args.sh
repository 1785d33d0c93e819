# The one package and feature set of every x86-64 release build of the test scripts
# (sourced): cargo unifies features per invocation, dev-dependencies included only when tests are
# built, so a build of another set (one package, or without --all-targets) rebuilds tract, about
# 10 minutes on 2 cores. Build with `cargo build --release --all-targets "${RELEASE_ARGS[@]}"`,
# test with `cargo test --release "${RELEASE_ARGS[@]}" --test NAME`.
RELEASE_ARGS=(--locked --workspace --features gyrofuse-ffi/jni,gyrofuse-ffi/network)
