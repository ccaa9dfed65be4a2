//! Shared by the tests that read the real sample files beside the clone.

use std::path::{Path, PathBuf};

/// `../shared/data/uff`, or None (with a message) where it is absent. CI sets
/// `RCSA_REQUIRE_SHARED=1`, and then absence fails the test.
pub fn shared_uff() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/uff");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("RCSA_REQUIRE_SHARED").is_some() {
        panic!("{} is missing and RCSA_REQUIRE_SHARED is set", dir.display());
    }
    eprintln!(
        "skipping: {} not found (the shared sample data sits beside the clone)",
        dir.display()
    );
    None
}
