//! The Python side's own virtual environment: created on first use, once, under a lock so
//! that parallel processes (tests, shards) do not race, from pinned requirements embedded in
//! the binary. Nothing is downloaded at render time.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{bail, Context, Result};
use sha2::{Digest, Sha256};

/// Pinned packages of the Mitsuba worker.
pub const MITSUBA_REQUIREMENTS: &str = include_str!("../../python/requirements-mitsuba.txt");

/// Pinned packages of the Blender worker (`bpy` needs CPython 3.11: see `QUINTET_PYTHON`).
pub const BLENDER_REQUIREMENTS: &str = include_str!("../../python/requirements-blender.txt");

/// A ready virtual environment.
#[derive(Debug, Clone)]
pub struct PythonEnv {
    pub root: PathBuf,
}

impl PythonEnv {
    /// The environment's interpreter.
    pub fn python(&self) -> PathBuf {
        self.root.join("bin").join("python")
    }

    /// Writes `source` as `name` inside the environment (if it differs) and returns its path,
    /// so that the binary carries its helpers and works from any directory.
    pub fn script(&self, name: &str, source: &str) -> Result<PathBuf> {
        let path = self.root.join("quintet-scripts").join(name);
        if std::fs::read_to_string(&path).ok().as_deref() != Some(source) {
            std::fs::create_dir_all(path.parent().expect("has a parent"))?;
            let tmp = tempfile::NamedTempFile::new_in(path.parent().expect("has a parent"))?;
            std::fs::write(tmp.path(), source)?;
            tmp.persist(&path).map_err(|e| e.error)?;
        }
        Ok(path)
    }
}

/// Where environments live: `$QUINTET_HOME`, else `$XDG_CACHE_HOME/quintet`, else
/// `~/.cache/quintet`.
pub fn home() -> PathBuf {
    if let Some(dir) = std::env::var_os("QUINTET_HOME") {
        return PathBuf::from(dir);
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    cache.join("quintet")
}

/// The environment for `requirements`, created if needed. Its folder name carries a hash of
/// the requirements, so a change of pins makes a new environment rather than a mixed one.
pub fn ensure(requirements: &str) -> Result<PythonEnv> {
    let hash: String = Sha256::digest(requirements.as_bytes()).iter().take(6).map(|b| format!("{b:02x}")).collect();
    let home = home();
    std::fs::create_dir_all(&home).with_context(|| format!("cannot create {}", home.display()))?;
    let root = home.join(format!("venv-{hash}"));
    let ready = root.join(".quintet-ready");
    if ready.is_file() {
        return Ok(PythonEnv { root });
    }
    let lock_path = home.join(format!("venv-{hash}.lock"));
    let lock = std::fs::File::create(&lock_path).with_context(|| format!("cannot create {}", lock_path.display()))?;
    lock.lock().with_context(|| format!("cannot lock {}", lock_path.display()))?;
    if !ready.is_file() {
        create(&root, requirements)?;
        std::fs::write(&ready, requirements)?;
    }
    Ok(PythonEnv { root })
}

fn create(root: &Path, requirements: &str) -> Result<()> {
    let python = std::env::var("QUINTET_PYTHON").unwrap_or_else(|_| "python3".into());
    let packages: Vec<&str> =
        requirements.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')).collect();
    eprintln!(
        "quintet: setting up its Python environment (once) in {}\nquintet: installing {} — this takes a minute",
        root.display(),
        packages.join(", ")
    );
    if root.exists() {
        std::fs::remove_dir_all(root).with_context(|| format!("cannot remove the unfinished {}", root.display()))?;
    }
    run(Command::new(&python).arg("-m").arg("venv").arg(root), &format!("`{python} -m venv` failed"))?;
    let requirements_file = root.join("requirements.txt");
    std::fs::write(&requirements_file, requirements)?;
    run(
        Command::new(root.join("bin").join("python"))
            .args(["-m", "pip", "install", "--disable-pip-version-check", "--no-input", "-q", "-r"])
            .arg(&requirements_file),
        "installing the pinned Python packages failed (is the package index reachable?)",
    )
}

fn run(command: &mut Command, what: &str) -> Result<()> {
    // pip's progress goes to our stderr, never to stdout (which may carry data).
    let status = command
        .stdin(Stdio::null())
        .stdout(Stdio::from(std::io::stderr()))
        .status()
        .with_context(|| format!("{what}: cannot start {:?}", command.get_program()))?;
    if !status.success() {
        bail!("{what} ({status})");
    }
    Ok(())
}
