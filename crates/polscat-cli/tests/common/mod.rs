//! What the integration tests of the `polscat` binary share: running it, the example
//! files, scratch directories.
#![allow(dead_code)] // each test file uses its own part

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the built binary with `args`.
pub fn polscat(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_polscat"))
        .args(args)
        .output()
        .expect("the polscat binary runs")
}

/// The repository's `examples/` directory.
pub fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// A fresh, empty scratch directory `polscat-{suite}-{pid}-{test}` in the temp directory.
pub fn scratch(suite: &str, test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("polscat-{suite}-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
