//! Which Mitsuba variant to render with: `cuda_ad_rgb` with an NVIDIA GPU, `llvm_ad_rgb` when
//! a usable libLLVM is installed (LLVM 16 or newer: Debian's LLVM 14 and 15 abort inside
//! Dr.Jit), else the slow `scalar_rgb`. `QUINTET_MITSUBA_VARIANT` overrides the choice.

use std::path::{Path, PathBuf};

/// A chosen variant and, for LLVM, the library Dr.Jit must load.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MitsubaVariant {
    pub name: String,
    pub libllvm: Option<PathBuf>,
    /// Why this variant, and how to get a faster one, for the user.
    pub note: String,
}

/// LLVM versions older than this crash Dr.Jit's LLVM backend.
const MIN_LLVM: u32 = 16;

pub fn choose() -> MitsubaVariant {
    let libllvm = find_libllvm();
    if let Ok(name) = std::env::var("QUINTET_MITSUBA_VARIANT") {
        return MitsubaVariant { name, libllvm, note: "chosen by QUINTET_MITSUBA_VARIANT".into() };
    }
    if Path::new("/dev/nvidia0").exists() {
        return MitsubaVariant { name: "cuda_ad_rgb".into(), libllvm, note: "an NVIDIA GPU is present".into() };
    }
    match libllvm {
        Some(path) => MitsubaVariant {
            name: "llvm_ad_rgb".into(),
            note: format!("vectorised on the CPU with {}", path.display()),
            libllvm: Some(path),
        },
        None => MitsubaVariant {
            name: "scalar_rgb".into(),
            libllvm: None,
            note: format!(
                "no libLLVM {MIN_LLVM}+ found: rendering is many times slower; `apt-get install libllvm19` \
                 (or set DRJIT_LIBLLVM_PATH) enables the llvm_ad_rgb variant"
            ),
        },
    }
}

/// `DRJIT_LIBLLVM_PATH` when set, else the newest `libLLVM` of version 16+ in the usual places.
pub fn find_libllvm() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("DRJIT_LIBLLVM_PATH").map(PathBuf::from) {
        return path.is_file().then_some(path);
    }
    let mut dirs: Vec<PathBuf> =
        ["/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib", "/usr/local/lib"]
            .iter()
            .map(PathBuf::from)
            .collect();
    if let Ok(entries) = std::fs::read_dir("/usr/lib") {
        let mut llvm_dirs: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("llvm-")))
            .map(|p| p.join("lib"))
            .collect();
        llvm_dirs.sort();
        dirs.extend(llvm_dirs);
    }
    let mut best: Option<(u32, PathBuf)> = None;
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        let mut names: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        names.sort();
        for path in names {
            let Some(version) = path.file_name().and_then(|n| n.to_str()).and_then(llvm_version) else { continue };
            if version >= MIN_LLVM && best.as_ref().is_none_or(|(v, _)| version > *v) {
                best = Some((version, path));
            }
        }
    }
    best.map(|(_, path)| path)
}

/// The major version in `libLLVM.so.19.1` or `libLLVM-19.so`.
fn llvm_version(file_name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix("libLLVM")?;
    let digits = rest.strip_prefix(".so.").or_else(|| rest.strip_prefix('-'))?;
    let major: String = digits.chars().take_while(char::is_ascii_digit).collect();
    major.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_llvm_versions_from_file_names() {
        assert_eq!(llvm_version("libLLVM.so.19.1"), Some(19));
        assert_eq!(llvm_version("libLLVM-15.so.1"), Some(15));
        assert_eq!(llvm_version("libLLVM-14.0.6.so.1"), Some(14));
        assert_eq!(llvm_version("libLLVMSupport.a"), None);
    }
}
