//! Files a backend generates for the renderer (meshes, curves), named by a hash of their
//! content so that identical geometry is written once and shared between jobs and backends.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// A generated file the renderer's scene description refers to.
#[derive(Debug, Clone)]
pub struct Asset {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
}

impl Asset {
    /// `bytes` under `dir`, named by their content hash with `extension`.
    pub fn content_addressed(dir: &Path, extension: &str, bytes: Vec<u8>) -> Asset {
        let digest = Sha256::digest(&bytes);
        let hex: String = digest.iter().take(12).map(|b| format!("{b:02x}")).collect();
        Asset { path: dir.join(format!("{hex}.{extension}")), bytes }
    }

    /// Writes the asset unless an identical one is already there (names are content hashes).
    pub fn write(&self) -> std::io::Result<()> {
        if self.path.is_file() {
            return Ok(());
        }
        let dir = self.path.parent().expect("assets live in a directory");
        std::fs::create_dir_all(dir)?;
        let tmp = tempfile::NamedTempFile::new_in(dir)?;
        std::fs::write(tmp.path(), &self.bytes)?;
        tmp.persist(&self.path).map_err(|e| e.error)?;
        Ok(())
    }
}
