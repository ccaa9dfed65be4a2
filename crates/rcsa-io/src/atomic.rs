//! The one way this crate writes a file: to `<name>.tmp`, synced, then renamed into place, so a
//! failure never leaves a half-written file (the temporary file is removed).

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{IoError, Result};

/// Writes `bytes` to `path` atomically.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    let tmp = PathBuf::from(name);
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        IoError::File {
            path: path.display().to_string(),
            source,
        }
    })
}
