//! Files that are never half-written: everything goes to `<name>.tmp` and is renamed into place
//! only when complete; a failed or abandoned write removes the temporary file.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// A file being written under a temporary name.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<BufWriter<File>>,
    /// Write-backs started by [`AtomicFile::start_writeback`], each on its own thread.
    writebacks: Vec<std::thread::JoinHandle<std::io::Result<()>>>,
}

impl AtomicFile {
    /// Starts writing `path` (as `path.tmp`).
    pub fn create(path: &Path) -> Result<Self> {
        let tmp = temporary(path);
        let file = File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            writer: Some(BufWriter::new(file)),
            writebacks: Vec::new(),
        })
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("not finished")
    }

    /// Starts putting what was written so far on disk, on another thread, so that a large
    /// file's final sync in [`AtomicFile::finish`] waits only for its last part. (The page
    /// cache of a machine with much memory otherwise holds gigabytes until then.)
    pub fn start_writeback(&mut self) -> Result<()> {
        let tmp = &self.tmp;
        let w = self.writer.as_mut().expect("not finished");
        w.flush().with_context(|| format!("cannot write {}", tmp.display()))?;
        let file = w
            .get_ref()
            .try_clone()
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        self.writebacks.push(std::thread::spawn(move || file.sync_data()));
        Ok(())
    }

    /// Flushes and renames into place.
    pub fn finish(mut self) -> Result<()> {
        for writeback in std::mem::take(&mut self.writebacks) {
            let done = writeback
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("write-back thread failed")));
            done.with_context(|| format!("cannot write {}", self.tmp.display()))?;
        }
        let w = self.writer.take().expect("not finished");
        let file = w
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("cannot write {}", self.tmp.display()))?;
        file.sync_all()
            .with_context(|| format!("cannot write {}", self.tmp.display()))?;
        std::fs::rename(&self.tmp, &self.path).with_context(|| format!("cannot create {}", self.path.display()))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.writer()
        .write_all(bytes)
        .with_context(|| format!("cannot write {}", path.display()))?;
    f.finish()
}

/// `<path>.tmp`, keeping the extension visible to tools that sniff it (plotters picks the
/// encoder from the file name, so images use [`temporary_with_ext`]).
pub fn temporary(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

/// `<stem>.tmp.<ext>` for encoders that choose the format by extension.
pub fn temporary_with_ext(path: &Path) -> PathBuf {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    path.with_extension(format!("tmp.{ext}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_backs_keep_every_byte_and_an_abandoned_file_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("rcsa-writeback-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.bin");
        let mut f = AtomicFile::create(&path).unwrap();
        let mut expected = Vec::new();
        for part in 0..3u8 {
            let bytes = vec![part; 10_000 + part as usize];
            f.writer().write_all(&bytes).unwrap();
            expected.extend_from_slice(&bytes);
            f.start_writeback().unwrap();
        }
        assert!(!path.exists(), "nothing under the final name before finish");
        f.finish().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), expected);
        assert!(!temporary(&path).exists());

        let other = dir.join("b.bin");
        let mut g = AtomicFile::create(&other).unwrap();
        g.writer().write_all(&[7; 5000]).unwrap();
        g.start_writeback().unwrap();
        drop(g);
        assert!(
            !other.exists() && !temporary(&other).exists(),
            "an abandoned file leaves nothing"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
