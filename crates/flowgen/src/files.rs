//! Atomic file output: write under a temporary name in the same directory, then rename, so a
//! file under its final name is always complete (which is what resuming relies on).

use anyhow::Context;
use std::collections::VecDeque;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Writes `bytes` to `path` atomically: through a temporary name and a rename, so a crash
/// leaves no torn file under the final name. Not synced to disk, unlike the main crate's
/// `package::write_atomic`: a sample lost in a crash is simply generated again when the run
/// resumes, and waiting for the disk on every 7 MB sample would hold up the workers (writes
/// that waited, with `O_DIRECT`, took 18 to 38 ms each; `docs/benchmarks.md`).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_atomic_then(path, bytes, |_| ())
}

/// [`write_atomic`], calling `written` on the file once its bytes are in.
fn write_atomic_then(path: &Path, bytes: &[u8], written: impl FnOnce(&File)) -> anyhow::Result<()> {
    let temp = temp_name(path);
    let mut file = File::create(&temp).with_context(|| format!("cannot create {}", temp.display()))?;
    file.write_all(bytes).with_context(|| format!("cannot write {}", temp.display()))?;
    written(&file);
    drop(file);
    std::fs::rename(&temp, path).with_context(|| format!("cannot rename {} to {}", temp.display(), path.display()))
}

/// How many files a [`WriteBehind`] writes before it drops an earlier one from the page cache:
/// enough for that file's write-back, started when it was written, to have ended.
const UNCACHE_AFTER: usize = 3;

/// Writes a series of large output files atomically, from any number of threads, keeping them
/// out of the page cache (as `dd oflag=nocache` does): each file's write-back starts as soon as
/// it is written, and its cached pages are dropped a few files later, once written back. The
/// writes then reuse those pages. Otherwise every file takes fresh pages for its copy in the
/// cache: on this 2-core VM the write of a 7 MB sample took 15 to 23 ms, against 3 ms
/// (`docs/benchmarks.md`), and a long run fills memory with files that nothing reads back soon.
#[derive(Default)]
pub struct WriteBehind {
    recent: Mutex<VecDeque<PathBuf>>,
}

impl WriteBehind {
    /// Writes `bytes` to `path` atomically, then drops the oldest recent file from the cache.
    pub fn write(&self, path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
        write_atomic_then(path, bytes, advise_not_needed)?;
        let oldest = {
            let mut recent = self.recent.lock().expect("no panic while holding the lock");
            recent.push_back(path.to_owned());
            if recent.len() > UNCACHE_AFTER {
                recent.pop_front()
            } else {
                None
            }
        };
        // Only a hint: a file removed meanwhile is no error.
        if let Some(file) = oldest.and_then(|path| File::open(path).ok()) {
            advise_not_needed(&file);
        }
        Ok(())
    }
}

/// Tells the kernel that the file's cached pages are not needed: it starts writing back the
/// dirty ones and drops the clean ones. A hint without effect on the file's contents.
fn advise_not_needed(file: &File) {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: the descriptor is open for the duration of the call; posix_fadvise reads
        // nothing from memory.
        unsafe {
            libc::posix_fadvise(file.as_raw_fd(), 0, 0, libc::POSIX_FADV_DONTNEED);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = file;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_behind_writes_every_file_whole_and_tolerates_removed_ones() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let files = WriteBehind::default();
        let contents = |i: usize| vec![i as u8; 10_000 + i];
        for i in 0..2 * UNCACHE_AFTER + 1 {
            let path = dir.path().join(format!("{i}.bin"));
            files.write(&path, &contents(i)).expect("written");
            if i == 0 {
                // Dropped from the cache later: its removal must not fail that write.
                std::fs::remove_file(&path).expect("removed");
            }
        }
        for i in 1..2 * UNCACHE_AFTER + 1 {
            assert_eq!(std::fs::read(dir.path().join(format!("{i}.bin"))).expect("read"), contents(i));
        }
        let names: Vec<_> =
            std::fs::read_dir(dir.path()).expect("listed").map(|e| e.expect("entry").file_name()).collect();
        assert_eq!(names.len(), 2 * UNCACHE_AFTER, "no temporary file is left: {names:?}");
    }
}
