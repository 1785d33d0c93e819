//! What the tool's test files share: scratch folders that remove themselves.

use std::ops::Deref;
use std::path::{Path, PathBuf};

/// A fresh folder under the system's temporary folder, `<prefix>-<pid>-<name>`, removed when
/// this guard drops, unless the test is failing: then it stays, to be looked at.
pub struct Scratch(PathBuf);

impl Scratch {
    pub fn new(prefix: &str, name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("{prefix}-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    /// The folder, no longer removed: for data a `static` shares between tests, which is
    /// never dropped. The test runner's temporary folder (scripts/stages.sh) takes it.
    #[allow(dead_code)]
    pub fn keep(self) -> PathBuf {
        let dir = self.0.clone();
        std::mem::forget(self);
        dir
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
