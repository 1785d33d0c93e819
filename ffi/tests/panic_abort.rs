//! A build with `panic = "abort"` must not compile (issue 24): the C ABI's promise that a bug
//! returns `GYROFUSE_PANIC` instead of taking the camera HAL down rests on catching panics, which
//! such a build turns into aborts. The feature `accept-panic-abort` documents the choice and
//! lets it build. Checked with `cargo check -C panic=abort` in a target folder of its own.

#[path = "common/cbuild.rs"]
mod cbuild;

use cbuild::{output, scratch, toolchain_cargo};

#[test]
fn a_panic_abort_build_fails_unless_the_feature_accepts_it() {
    let target = scratch("panic_abort").join("target");
    let check = |features: &[&str]| {
        let mut cmd = toolchain_cargo();
        cmd.args(["check", "--quiet", "-p", "gyrofuse-ffi", "--lib", "--target-dir"])
            .arg(&target)
            .args(features)
            .env("RUSTFLAGS", "-C panic=abort");
        output(&mut cmd)
    };
    let refused = check(&[]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success()
            && stderr.contains("panic = \"abort\"")
            && stderr.contains("accept-panic-abort"),
        "a panic=abort build was not refused with the message:\n{stderr}"
    );
    let accepted = check(&["--features", "accept-panic-abort"]);
    assert!(accepted.status.success(), "{}", String::from_utf8_lossy(&accepted.stderr));
}
