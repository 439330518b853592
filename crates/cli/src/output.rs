//! Checks on output paths, made before any work so that a long render never ends in a
//! failed write.

use anyhow::{Result, bail};
use std::path::Path;

/// Checks that a file can be written at `path`: it is not a folder, its folder exists,
/// and a new file can be made there (tried with a probe file that is removed at once, the
/// only test that also catches read-only and virtual file systems such as /proc).
///
/// # Errors
/// The folder is missing, is not a folder, or refuses a new file.
pub fn check_writable(path: &Path) -> Result<()> {
    if path.is_dir() {
        bail!("cannot write {}: it is a folder", path.display());
    }
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !folder.exists() {
        bail!("cannot write {}: the folder {} does not exist", path.display(), folder.display());
    }
    if !folder.is_dir() {
        bail!("cannot write {}: {} is not a folder", path.display(), folder.display());
    }
    let probe = folder.join(format!(".whitted-write-check-{}", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => bail!(
            "cannot write {}: the folder {} does not take new files ({e})",
            path.display(),
            folder.display()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_and_unwritable_folders_are_named() {
        let e = check_writable(Path::new("/nonexistent_dir/x.png")).unwrap_err().to_string();
        assert!(e.contains("the folder /nonexistent_dir does not exist"), "{e}");
        let dir = std::env::temp_dir();
        assert!(check_writable(&dir).unwrap_err().to_string().contains("it is a folder"));
        assert!(check_writable(&dir.join("whitted-ok.png")).is_ok());
        assert!(!dir.join(format!(".whitted-write-check-{}", std::process::id())).exists());
    }
}
