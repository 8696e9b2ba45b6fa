//! Output files, all or none: every path is checked before any work
//! ([`Outputs::plan`]), each output is written to a temporary file beside its
//! target ([`Outputs::stage`]), and the temporary files are renamed over
//! their targets only once all of them are written ([`Outputs::commit`]). A
//! failed or interrupted run leaves no partial file and replaces none.
//!
//! Only regular files (or names not yet taken) are replaced, keeping their
//! permissions; a symbolic link is followed and its target replaced the same
//! way. Directories, devices, FIFOs and sockets are refused up front.
//!
//! The temporary files are `.rotor-PID-N.tmp` in the target's folder (short,
//! whatever the target's name) and are created new: never through an
//! existing file or symbolic link of that name. Planning an output creates
//! one and removes it at once, so that a folder where no file can be made
//! is found before the work.

use std::fs;
use std::io::{self, Write as _};
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, Result, bail};

use crate::signals;

/// A planned output, by its index in [`Outputs`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputId(usize);

struct Item {
    /// The option that named it (for messages).
    option: String,
    /// The path as given.
    given: PathBuf,
    /// The file that will be replaced (symbolic links resolved).
    target: PathBuf,
    /// `target` with its folder canonicalized, to recognise two names of one file.
    identity: PathBuf,
    /// The existing target's metadata, to carry its permissions and owner over.
    existing: Option<fs::Metadata>,
    /// The written temporary file, once staged.
    staged: Option<PathBuf>,
}

/// The outputs of one run.
#[derive(Default)]
pub struct Outputs {
    items: Vec<Item>,
}

impl Outputs {
    /// No outputs yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Check an output path before any work: its folder exists and a file
    /// can be created in it, it is a regular file or a new name (after
    /// following symbolic links), and no other output of the run names the
    /// same file.
    pub fn plan(&mut self, path: &Path, option: &str) -> Result<OutputId> {
        let shown = || format!("{option} {}", path.display());
        if path.file_name().is_none() {
            bail!("{}: not a file name", shown());
        }
        let target = resolve_links(path).with_context(shown)?;
        let existing = match fs::metadata(&target) {
            Ok(m) => Some(m),
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(e) => return Err(e).with_context(|| format!("{}: cannot inspect it", shown())),
        };
        if let Some(m) = &existing {
            let ft = m.file_type();
            if ft.is_dir() {
                bail!("{}: is a directory; give a file name", shown());
            }
            if !ft.is_file() {
                let kind = if ft.is_char_device() {
                    "a character device"
                } else if ft.is_block_device() {
                    "a block device"
                } else if ft.is_fifo() {
                    "a FIFO (named pipe)"
                } else if ft.is_socket() {
                    "a socket"
                } else {
                    "not a regular file"
                };
                bail!(
                    "{}: is {kind}; outputs are written to a temporary file and renamed \
                     over the target, so only regular files (or new names) can be outputs",
                    shown()
                );
            }
        }
        if existing
            .as_ref()
            .is_some_and(|m| m.permissions().readonly())
        {
            bail!(
                "{}: is read-only; it is not replaced (make it writable, or give another name)",
                shown()
            );
        }
        let dir = folder_of(&target);
        if !dir.is_dir() {
            bail!("{}: the folder {} does not exist", shown(), dir.display());
        }
        let name = target.file_name().unwrap_or_default();
        let identity = fs::canonicalize(&dir)
            .with_context(|| format!("{}: cannot resolve the folder {}", shown(), dir.display()))?
            .join(name);
        let same_file = |i: &Item| {
            i.identity == identity
                || matches!((&i.existing, &existing), (Some(a), Some(b)) if same_inode(a, b))
        };
        if let Some(other) = self.items.iter().find(|i| same_file(i)) {
            bail!(
                "{} and {} {} name the same file; give each output its own name",
                shown(),
                other.option,
                other.given.display()
            );
        }
        // A file can be created in the folder (permissions, a read-only file
        // system, the temporary name): found now, not after the work.
        let probe = {
            let mut live = signals::lock();
            create_temp(&dir, &mut live).map(|(tmp, file)| {
                drop(file);
                let _ = fs::remove_file(&tmp);
                live.unregister(&tmp);
            })
        };
        probe.with_context(|| {
            format!(
                "{}: cannot create a file in the folder {}",
                shown(),
                dir.display()
            )
        })?;
        self.items.push(Item {
            option: option.to_string(),
            given: path.to_path_buf(),
            target,
            identity,
            existing,
            staged: None,
        });
        Ok(OutputId(self.items.len() - 1))
    }

    /// Refuse an input (`option path`, e.g. a part to merge) that is one of
    /// the planned outputs: replacing it would destroy what is read.
    pub fn refuse_input(&self, path: &Path, option: &str) -> Result<()> {
        let Ok(meta) = fs::metadata(path) else {
            return Ok(()); // reading it will say what is wrong
        };
        if let Some(out) = self
            .items
            .iter()
            .find(|i| i.existing.as_ref().is_some_and(|m| same_inode(m, &meta)))
        {
            bail!(
                "{option} {} is also the output {} {}: it would be replaced while read; \
                 write the result to another file",
                path.display(),
                out.option,
                out.given.display()
            );
        }
        Ok(())
    }

    /// Write an output's contents to a new temporary file in its target's
    /// folder (committed later).
    pub fn stage(&mut self, id: OutputId, contents: &[u8]) -> Result<()> {
        let item = &mut self.items[id.0];
        let dir = folder_of(&item.target);
        let created = {
            let mut live = signals::lock();
            if let Some(old) = item.staged.take() {
                let _ = fs::remove_file(&old);
                live.unregister(&old);
            }
            create_temp(&dir, &mut live)
        };
        let (tmp, mut file) = created.with_context(|| {
            format!(
                "{} {}: cannot create a temporary file in {}",
                item.option,
                item.given.display(),
                dir.display()
            )
        })?;
        item.staged = Some(tmp.clone());
        let existing = item.existing.as_ref();
        let mut write = || -> io::Result<()> {
            file.write_all(contents)?;
            if let Some(m) = existing {
                file.set_permissions(m.permissions())?;
                // Keep the owner where we may (as root); otherwise the file
                // becomes ours, as any rewrite by this user would.
                let _ = std::os::unix::fs::fchown(&file, Some(m.uid()), Some(m.gid()));
            }
            file.sync_all()
        };
        write().with_context(|| {
            format!(
                "{} {}: cannot write the temporary file {}",
                item.option,
                item.given.display(),
                tmp.display()
            )
        })
    }

    /// Move every staged output onto its target (a signal waits until all
    /// are moved). Fails, replacing nothing, when an output was planned but
    /// not staged.
    pub fn commit(mut self) -> Result<()> {
        if let Some(i) = self.items.iter().find(|i| i.staged.is_none()) {
            bail!(
                "{} {}: nothing was written for this output",
                i.option,
                i.given.display()
            );
        }
        let mut live = signals::lock();
        for item in &mut self.items {
            let Some(tmp) = item.staged.take() else {
                continue;
            };
            let moved = fs::rename(&tmp, &item.target);
            if moved.is_err() {
                let _ = fs::remove_file(&tmp);
            }
            live.unregister(&tmp);
            moved.with_context(|| {
                format!(
                    "{} {}: cannot move {} onto it",
                    item.option,
                    item.given.display(),
                    tmp.display()
                )
            })?;
        }
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        let mut live = signals::lock();
        for item in &mut self.items {
            if let Some(tmp) = item.staged.take() {
                let _ = fs::remove_file(&tmp);
                live.unregister(&tmp);
            }
        }
    }
}

/// The folder of a path (`.` for a bare file name).
fn folder_of(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Follow symbolic links (relative ones from the link's folder) to the file
/// they name, which need not exist yet.
fn resolve_links(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = fs::read_link(&p).context("cannot read the symbolic link")?;
                p = if to.is_absolute() {
                    to
                } else {
                    folder_of(&p).join(to)
                };
            }
            _ => return Ok(p),
        }
    }
    bail!("too many levels of symbolic links")
}

/// The next number of a temporary name in this process.
static TEMP_COUNT: AtomicU64 = AtomicU64::new(0);

/// Create a new temporary file `dir/.rotor-PID-N.tmp` (never opening an
/// existing file or link), recorded in `live` for the cleanup on signals.
fn create_temp(dir: &Path, live: &mut signals::Live) -> io::Result<(PathBuf, fs::File)> {
    let mut last = None;
    for _ in 0..100 {
        let n = TEMP_COUNT.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".rotor-{}-{n}.tmp", std::process::id()));
        live.register(&tmp);
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(file) => return Ok((tmp, file)),
            Err(e) => {
                live.unregister(&tmp);
                if e.kind() != io::ErrorKind::AlreadyExists {
                    return Err(e);
                }
                last = Some(e);
            }
        }
    }
    Err(last.unwrap_or_else(|| io::Error::from(io::ErrorKind::AlreadyExists)))
}

/// Whether two metadata are of one file (one inode: also hard links).
fn same_inode(a: &fs::Metadata, b: &fs::Metadata) -> bool {
    a.dev() == b.dev() && a.ino() == b.ino()
}
