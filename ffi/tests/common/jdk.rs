//! The JDK for the JVM tests: `javac` and `java` from `$JAVA_HOME/bin` or the PATH, and the
//! `dev.gyrofuse` classes (API and tests) compiled as Java 8 with every lint an error.
//!
//! Included by `#[path]` from each JVM test; not every test uses every helper.
#![allow(dead_code)] // Reason: each test binary uses a different part of these helpers.

use std::path::{Path, PathBuf};

use super::cbuild::{ffi_dir, run};
use std::process::Command;

/// The JDK tool `name`: `$JAVA_HOME/bin/<name>` if it exists, else `name` on the PATH.
pub fn jdk_tool(name: &str) -> PathBuf {
    std::env::var_os("JAVA_HOME")
        .map(|h| Path::new(&h).join("bin").join(name))
        .filter(|p| p.exists())
        .unwrap_or_else(|| name.into())
}

/// The `.java` files directly in `dir`.
pub fn java_sources(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "java"))
        .collect();
    files.sort();
    files
}

/// Compiles the `dev.gyrofuse` API and its tests (android-shim/java/src/{main,test}/java/
/// dev/gyrofuse) into a fresh `classes` folder with `javac --release 8 -Xlint:all -Werror`.
pub fn compile_dev_gyrofuse(classes: &Path) {
    let java = ffi_dir().join("../android-shim/java/src");
    let _ = std::fs::remove_dir_all(classes);
    // -Xlint:-options: a newer JDK's note that release 8 is old is not a warning about the code.
    run(Command::new(jdk_tool("javac"))
        .args(["--release", "8", "-Xlint:all", "-Xlint:-options", "-Werror", "-d"])
        .arg(classes)
        .args(java_sources(&java.join("main/java/dev/gyrofuse")))
        .args(java_sources(&java.join("test/java/dev/gyrofuse"))));
}
