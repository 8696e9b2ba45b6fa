//! Output files written atomically: to a temporary name in the same folder,
//! then renamed over the target, so a failed or interrupted run leaves no
//! partial file and never clobbers an existing one.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// A temporary sibling of `target` whose name keeps the extension (plotters
/// picks the image encoder from it). Removed on drop unless committed.
pub struct TempFile {
    tmp: PathBuf,
    target: PathBuf,
    done: bool,
}

impl TempFile {
    /// Reserve a temporary name next to `target`. Fails early when the folder
    /// does not exist, naming the option.
    pub fn new(target: &Path, option: &str) -> Result<Self> {
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            bail!(
                "{option} {}: the folder {} does not exist",
                target.display(),
                dir.display()
            );
        }
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if name.is_empty() {
            bail!("{option} {}: not a file name", target.display());
        }
        let ext = target
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        let tmp = dir.join(format!(".{name}.{}.tmp{ext}", std::process::id()));
        Ok(TempFile {
            tmp,
            target: target.to_path_buf(),
            done: false,
        })
    }

    /// The temporary path to write to.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Move the finished temporary file onto the target.
    pub fn commit(mut self) -> Result<()> {
        std::fs::rename(&self.tmp, &self.target).with_context(|| {
            format!(
                "cannot move {} to {}",
                self.tmp.display(),
                self.target.display()
            )
        })?;
        self.done = true;
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Write `contents` to `target` atomically.
pub fn write_atomic(target: &Path, option: &str, contents: &[u8]) -> Result<()> {
    let tmp = TempFile::new(target, option)?;
    std::fs::write(tmp.path(), contents)
        .with_context(|| format!("cannot write {}", tmp.path().display()))?;
    tmp.commit()
}

/// Write `contents` to a temporary sibling of `target`, to be committed
/// once everything else of the run has succeeded (dropped otherwise).
pub fn staged(target: &Path, option: &str, contents: &[u8]) -> Result<TempFile> {
    let tmp = TempFile::new(target, option)?;
    std::fs::write(tmp.path(), contents)
        .with_context(|| format!("cannot write {}", tmp.path().display()))?;
    Ok(tmp)
}

/// Fail early, before any work, when an output's folder does not exist.
pub fn check_target(target: &Path, option: &str) -> Result<()> {
    TempFile::new(target, option).map(drop)
}
