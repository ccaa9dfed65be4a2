//! NumPy arrays of receptances, complex128 of shape (poses, lines, n, n), streamed pose by pose
//! and renamed into place only when every pose is in.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
use npyz::WriterBuilder;
use rcsa_core::FrfArray;

use crate::write::AtomicFile;

/// Bytes of an array written between two write-backs ([`AtomicFile::start_writeback`]).
const WRITEBACK_BYTES: usize = 256 << 20;

/// One `.npy` file per output, being written.
pub struct NpyArrays {
    files: Vec<AtomicFile>,
    /// Per file, the bytes written since its last write-back started.
    unsynced: Vec<usize>,
    /// One pose's values of one output, as bytes.
    block: Vec<u8>,
    poses: usize,
    expected: usize,
}

impl NpyArrays {
    /// Starts `<dir>/<name>.npy` for each `(name, n)`: arrays of `poses × lines × n × n`.
    /// npyz writes each header; [`NpyArrays::push`] then writes a pose's values as one
    /// little-endian block (pushing them one by one through npyz cost more than the sweep's
    /// coupling).
    pub fn create(dir: &Path, outputs: &[(&str, usize)], poses: usize, lines: usize) -> Result<Self> {
        let complex128: npyz::TypeStr = "<c16".parse().context("the .npy dtype")?;
        let mut files = Vec::with_capacity(outputs.len());
        for &(name, n) in outputs {
            let mut f = AtomicFile::create(&dir.join(format!("{name}.npy")))?;
            npyz::WriteOptions::new_header_only()
                .dtype(npyz::DType::new_scalar(complex128.clone()))
                .shape(&[poses as u64, lines as u64, n as u64, n as u64])
                .writer(f.writer())
                .write_header_only()
                .with_context(|| format!("starting {name}.npy"))?;
            files.push(f);
        }
        Ok(Self {
            unsynced: vec![0; files.len()],
            files,
            block: Vec::new(),
            poses: 0,
            expected: poses,
        })
    }

    /// Appends the next pose: one receptance per output, in the order of `create`.
    pub fn push<'a>(&mut self, receptances: impl IntoIterator<Item = &'a FrfArray>) -> Result<()> {
        for ((f, unsynced), frf) in self.files.iter_mut().zip(&mut self.unsynced).zip(receptances) {
            self.block.clear();
            for z in frf.data() {
                self.block.extend_from_slice(&z.re.to_le_bytes());
                self.block.extend_from_slice(&z.im.to_le_bytes());
            }
            f.writer().write_all(&self.block)?;
            *unsynced += self.block.len();
            if *unsynced >= WRITEBACK_BYTES {
                f.start_writeback()?;
                *unsynced = 0;
            }
        }
        self.poses += 1;
        Ok(())
    }

    /// Renames the files into place; fails unless every pose was pushed.
    pub fn finish(self) -> Result<()> {
        if !self.files.is_empty() && self.poses != self.expected {
            anyhow::bail!("the .npy files hold {} of {} poses", self.poses, self.expected);
        }
        for f in self.files {
            f.finish()?;
        }
        Ok(())
    }
}
