//! Atomic file output: write under a temporary name in the same directory, then rename, so a
//! file under its final name is always complete (which is what resuming relies on).

use anyhow::Context;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let temp = temp_name(path);
    std::fs::write(&temp, bytes).with_context(|| format!("cannot write {}", temp.display()))?;
    std::fs::rename(&temp, path).with_context(|| format!("cannot rename {} to {}", temp.display(), path.display()))
}

/// `dir/.name.tmp-<pid>`: hidden, and distinct per process so concurrent runs never collide.
fn temp_name(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// The path of sample `index` under the output directory: `samples/<index, 6 digits>.exr`.
pub fn sample_path(out: &Path, index: u64) -> PathBuf {
    out.join("samples").join(format!("{index:06}.exr"))
}
