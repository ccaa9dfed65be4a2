//! Shared by the CLI tests: running the binary, its output, the bundled machines, scratch
//! directories. Each test file uses some of these.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `rcsa ARGS` run in `dir`.
pub fn rcsa(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rcsa"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Standard output then standard error.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A bundled machine file's path.
pub fn example(name: &str) -> String {
    root().join("examples/machines").join(name).display().to_string()
}

/// A scratch directory of one test, removed when the test ends (passed or failed).
pub fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("rcsa-cli-{name}-"))
        .tempdir()
        .unwrap()
}

// `shared_uff`: the same as rcsa-io's tests (the crates sit at the same depth).
#[path = "../../../rcsa-io/tests/common/mod.rs"]
mod io_common;
#[allow(unused_imports)] // Not every test file reads the samples.
pub use io_common::shared_uff;
