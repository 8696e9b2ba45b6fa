//! Output files, all or none: every path is checked before any work
//! ([`Outputs::plan`]), each output is written to a temporary file beside its
//! target ([`Outputs::stage`]), and the temporary files are renamed over
//! their targets only once all of them are written ([`Outputs::commit`]). A
//! failed or interrupted run leaves no partial file and replaces none.
//!
//! The checks of an output path, each refusal naming the option and path:
//! - it is a file name: not empty, not ending in `/`, its last component
//!   not `.` or `..`;
//! - its folder exists and is a directory, and a file can be created in it
//!   (a temporary file is created there and removed at once);
//! - a symbolic link is followed (a relative one from the link's folder) and
//!   its target replaced, the link staying a link; the target is checked as
//!   the path is;
//! - only regular files (or names not yet taken) are replaced, keeping their
//!   permissions (and owner, where the user may); directories, devices,
//!   FIFOs, sockets and read-only files are refused;
//! - no two outputs name the same file, and no output is one of the files
//!   the run reads ([`input`], [`Outputs::input`]: the model file, the parts
//!   to merge, a resumed partial scan). Two paths are one file when they are
//!   the same after canonicalization, or, for existing files, when they have
//!   one device and inode (hard links).
//!
//! The temporary files are `.rotor-PID-N.tmp` in the target's folder (short,
//! whatever the target's name) and are created new: never through an
//! existing file or symbolic link of that name.
//!
//! A file that a run writes in place as it goes (`rotor scan`'s
//! `FILE.part`) is checked by [`Outputs::in_place`]: its name fits in
//! [`NAME_MAX`] bytes, it is not a symbolic link (it is the run's own file:
//! neither written through a link nor replacing one) and it is none of the
//! run's outputs and inputs.
//!
//! Errors of the file system are said in words ([`io_words`]), with the
//! path and the option, never as error numbers.

use std::fs;
use std::io::{self, Write as _};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

use anyhow::{Result, anyhow, bail};

use crate::signals;

/// The longest file name (one component of a path), in bytes, that the
/// usual file systems take.
pub use rotor_gen::io_words::NAME_MAX;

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

/// A file the run reads.
struct Input {
    /// The option that named it (for messages).
    option: String,
    /// The path as given.
    given: PathBuf,
    /// The path canonicalized.
    identity: PathBuf,
    /// Its device and inode.
    inode: (u64, u64),
}

/// The inputs of the run, recorded as they are checked.
static INPUTS: Mutex<Vec<Input>> = Mutex::new(Vec::new());

fn inputs() -> MutexGuard<'static, Vec<Input>> {
    INPUTS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Check a file the run reads (`option path`, e.g. `--model-file`) before it
/// is read, and record it: it must be a regular file that can be opened, and
/// no output of the run may be it (every later [`Outputs::plan`] compares).
pub fn input(path: &Path, option: &str) -> Result<()> {
    let shown = || format!("{option} {}", path.display());
    let meta = fs::metadata(path).map_err(|e| anyhow!("{}: {}", shown(), path_words(path, &e)))?;
    if let Some(kind) = special_kind(&meta) {
        bail!("{}: is {kind}; give a regular file", shown());
    }
    fs::File::open(path)
        .map_err(|e| anyhow!("{}: cannot read it: {}", shown(), path_words(path, &e)))?;
    let identity = fs::canonicalize(path)
        .map_err(|e| anyhow!("{}: cannot resolve it: {}", shown(), path_words(path, &e)))?;
    inputs().push(Input {
        option: option.to_string(),
        given: path.to_path_buf(),
        identity,
        inode: (meta.dev(), meta.ino()),
    });
    Ok(())
}

/// A staged output as it is written. Each megabyte written is handed to the
/// disk at once (`sync_file_range`, Linux), so that the sync before the
/// commit waits for the last of it rather than for the whole file. The hint
/// changes no contents: the file is synced whole before it is committed.
pub struct Staged<'f> {
    file: &'f mut fs::File,
    /// Where the next write lands.
    at: u64,
    /// Where the bytes not yet handed to the disk start.
    pending: u64,
}

/// The bytes gathered before they are handed to the disk.
const WRITEBACK: u64 = 1 << 20;

impl<'f> Staged<'f> {
    fn new(file: &'f mut fs::File) -> Self {
        Staged {
            file,
            at: 0,
            pending: 0,
        }
    }
}

impl io::Write for Staged<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.file.write(&buf[..buf.len().min(WRITEBACK as usize)])?;
        self.at += n as u64;
        if self.at >= self.pending + WRITEBACK {
            start_writeback(self.file, self.pending, self.at - self.pending);
            self.pending = self.at;
        }
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl io::Seek for Staged<'_> {
    fn seek(&mut self, pos: io::SeekFrom) -> io::Result<u64> {
        self.at = self.file.seek(pos)?;
        self.pending = self.at;
        Ok(self.at)
    }
}

/// Start writing `len` bytes of `file` from `offset` to the disk, without
/// waiting. Only a hint: a failure shows, if at all, in the later sync.
#[cfg(target_os = "linux")]
fn start_writeback(file: &fs::File, offset: u64, len: u64) {
    use std::os::fd::AsRawFd;
    let (Ok(offset), Ok(len)) = (i64::try_from(offset), i64::try_from(len)) else {
        return;
    };
    // SAFETY: the descriptor is that of `file`, open for as long as the
    // borrow; the call reads no memory of ours.
    let _ = unsafe {
        libc::sync_file_range(file.as_raw_fd(), offset, len, libc::SYNC_FILE_RANGE_WRITE)
    };
}

#[cfg(not(target_os = "linux"))]
fn start_writeback(_: &fs::File, _: u64, _: u64) {}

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

    /// Check an output path before any work (see the module's list): a file
    /// name in an existing directory where files can be created, a regular
    /// file or a new name (after following symbolic links), no other output
    /// of the run and none of its inputs.
    pub fn plan(&mut self, path: &Path, option: &str) -> Result<OutputId> {
        let shown = || format!("{option} {}", path.display());
        let fail = |why: String| anyhow!("{}: {why}", shown());
        name_problem(path).map_or(Ok(()), |why| Err(fail(why)))?;
        folder_problem(path).map_or(Ok(()), |why| Err(fail(why)))?;
        if let Some(fd) = open_descriptor(path) {
            return Err(fail(format!(
                "names the open file descriptor {} of this process (a stream such as the \
                 standard output, not a file); outputs are written to a temporary file and \
                 renamed over their target, so each must be a path to a regular file or a new \
                 name (e.g. out.csv)",
                fd.display()
            )));
        }
        let target = resolve_links(path).map_err(fail)?;
        if target != path {
            let via = |why: String| fail(format!("it links to {}, which {why}", target.display()));
            name_problem(&target).map_or(Ok(()), |why| Err(via(why)))?;
            folder_problem(&target).map_or(Ok(()), |why| Err(via(why)))?;
        }
        let existing = match fs::metadata(&target) {
            Ok(m) => Some(m),
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(e) => return Err(fail(path_words(&target, &e))),
        };
        if let Some(m) = &existing {
            match special_kind(m) {
                Some("a directory") => {
                    return Err(fail("is a directory; give a file name".into()));
                }
                Some(kind) => {
                    return Err(fail(format!(
                        "is {kind}; outputs are written to a temporary file and renamed \
                         over the target, so only regular files (or new names) can be outputs"
                    )));
                }
                None if m.permissions().readonly() => {
                    return Err(fail(
                        "is read-only; it is not replaced (make it writable, or give another name)"
                            .into(),
                    ));
                }
                None => {}
            }
        }
        let dir = folder_of(&target);
        let name = target.file_name().unwrap_or_default();
        let identity = fs::canonicalize(&dir)
            .map_err(|e| {
                fail(format!(
                    "cannot resolve the folder {}: {}",
                    dir.display(),
                    path_words(&dir, &e)
                ))
            })?
            .join(name);
        let inode = existing.as_ref().map(|m| (m.dev(), m.ino()));
        if let Some(other) = self.items.iter().find(|i| i.is(&identity, inode)) {
            bail!(
                "{} and {} {} name the same file; give each output its own name",
                shown(),
                other.option,
                other.given.display()
            );
        }
        if let Some(input) = inputs().iter().find(|i| i.is(&identity, inode)) {
            bail!(
                "{} is also the input {} {}: writing it would destroy what the run reads; \
                 write the output to another file",
                shown(),
                input.option,
                input.given.display()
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
        probe.map_err(|e| {
            fail(format!(
                "cannot create a file in the folder {}: {}",
                dir.display(),
                io_words(&e)
            ))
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

    /// Check and record an input (`option path`, e.g. a part to merge) as
    /// [`input`] does, refusing it if it is one of the outputs planned so
    /// far: replacing it would destroy what is read.
    pub fn input(&self, path: &Path, option: &str) -> Result<()> {
        input(path, option)?;
        let list = inputs();
        let Some(this) = list.last() else {
            return Ok(());
        };
        if let Some(out) = self.items.iter().find(|o| this.is_output(o)) {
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

    /// Check, before any work, the file `path` that the run writes in place
    /// as it goes, beside the output `option of` (scan's `FILE.part`): its
    /// name fits in [`NAME_MAX`] bytes, it is not a symbolic link (the file
    /// is the run's own: it is neither written through a link nor does it
    /// replace one), and it is none of the outputs and inputs. With
    /// `resume`, an existing one is read back (as the input `--resume`).
    /// Whether a file that is there is one to resume is the caller's to judge.
    pub fn in_place(&self, path: &Path, option: &str, of: &Path, resume: bool) -> Result<()> {
        let shown = || {
            format!(
                "{option} {}: its partial file {}",
                of.display(),
                path.display()
            )
        };
        let name = path.file_name().unwrap_or_default();
        if name.len() > NAME_MAX {
            bail!(
                "{option} {}: its partial file {} would have a name of {} bytes, beyond the \
                 limit of {NAME_MAX} bytes a file name may have; give a shorter {option} name",
                of.display(),
                path.display(),
                name.len()
            );
        }
        let existing = match fs::symlink_metadata(path) {
            Ok(m) if m.file_type().is_symlink() => bail!(
                "{}: is a symbolic link; the partial file is the scan's own and is not written \
                 through a link (remove the link)",
                shown()
            ),
            Ok(m) => Some(m),
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(e) => bail!("{}: {}", shown(), path_words(path, &e)),
        };
        let dir = folder_of(path);
        let identity = fs::canonicalize(&dir)
            .map_err(|e| {
                anyhow!(
                    "{}: cannot resolve the folder {}: {}",
                    shown(),
                    dir.display(),
                    path_words(&dir, &e)
                )
            })?
            .join(name);
        let inode = existing.as_ref().map(|m| (m.dev(), m.ino()));
        if let Some(out) = self.items.iter().find(|o| o.is(&identity, inode)) {
            if resume && existing.as_ref().is_some_and(fs::Metadata::is_file) {
                bail!(
                    "--resume {} is also the output {} {}: it would be replaced while read; \
                     write the result to another file",
                    path.display(),
                    out.option,
                    out.given.display()
                );
            }
            bail!(
                "{} is also the output {} {}; give each its own name",
                shown(),
                out.option,
                out.given.display()
            );
        }
        if let Some(input) = inputs().iter().find(|i| i.is(&identity, inode)) {
            bail!(
                "{} is also the input {} {}: writing it would destroy what the run reads",
                shown(),
                input.option,
                input.given.display()
            );
        }
        if resume && existing.as_ref().is_some_and(fs::Metadata::is_file) {
            fs::OpenOptions::new()
                .read(true)
                .write(true)
                .open(path)
                .map_err(|e| {
                    anyhow!(
                        "--resume {}: cannot open it to complete it: {}",
                        path.display(),
                        io_words(&e)
                    )
                })?;
        }
        Ok(())
    }

    /// Write an output's contents to a new temporary file in its target's
    /// folder (committed later).
    pub fn stage(&mut self, id: OutputId, contents: &[u8]) -> Result<()> {
        self.stage_with(id, |file| file.write_all(contents))
    }

    /// [`Outputs::stage`] with the contents written by `write`, as they are
    /// produced (a big output is not built in memory first).
    pub fn stage_with(
        &mut self,
        id: OutputId,
        write: impl FnOnce(&mut Staged<'_>) -> io::Result<()>,
    ) -> Result<()> {
        self.stage_by(id, |_, file| write(&mut Staged::new(file)))
    }

    /// [`Outputs::stage`] with the contents of the complete file `src`, in
    /// the target's folder: staged as a second name of it (a hard link; a
    /// copy where the file system has none), so that `src` stays until the
    /// caller removes it after the commit.
    pub fn stage_file(&mut self, id: OutputId, src: &Path) -> Result<()> {
        self.stage_by(id, |tmp, file| {
            fs::remove_file(tmp)?;
            if fs::hard_link(src, tmp).is_err() {
                fs::copy(src, tmp)?;
            }
            *file = fs::OpenOptions::new().write(true).open(tmp)?;
            Ok(())
        })
    }

    /// Create the temporary file of output `id`, have `fill` give it its
    /// contents (given its path and the open file), carry the existing
    /// target's permissions and owner over, and sync it.
    fn stage_by(
        &mut self,
        id: OutputId,
        fill: impl FnOnce(&Path, &mut fs::File) -> io::Result<()>,
    ) -> Result<()> {
        let item = &mut self.items[id.0];
        let shown = format!("{} {}", item.option, item.given.display());
        let dir = folder_of(&item.target);
        let created = {
            let mut live = signals::lock();
            if let Some(old) = item.staged.take() {
                let _ = fs::remove_file(&old);
                live.unregister(&old);
            }
            create_temp(&dir, &mut live)
        };
        let (tmp, mut file) = created.map_err(|e| {
            anyhow!(
                "{shown}: cannot create a temporary file in {}: {}",
                dir.display(),
                io_words(&e)
            )
        })?;
        item.staged = Some(tmp.clone());
        let existing = item.existing.as_ref();
        let write_all = || -> io::Result<()> {
            fill(&tmp, &mut file)?;
            if let Some(m) = existing {
                file.set_permissions(m.permissions())?;
                // Keep the owner where we may (as root); otherwise the file
                // becomes ours, as any rewrite by this user would.
                let _ = std::os::unix::fs::fchown(&file, Some(m.uid()), Some(m.gid()));
            }
            file.sync_all()
        };
        write_all().map_err(|e| {
            anyhow!(
                "{shown}: cannot write the temporary file {}: {}",
                tmp.display(),
                io_words(&e)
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
            moved.map_err(|e| {
                anyhow!(
                    "{} {}: cannot move {} onto it: {}",
                    item.option,
                    item.given.display(),
                    tmp.display(),
                    io_words(&e)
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

impl Item {
    /// Whether the file `identity` (with `inode`, if it exists) is this output.
    fn is(&self, identity: &Path, inode: Option<(u64, u64)>) -> bool {
        self.identity == identity
            || matches!((&self.existing, inode), (Some(m), Some(i)) if (m.dev(), m.ino()) == i)
    }
}

impl Input {
    /// Whether the file `identity` (with `inode`, if it exists) is this input.
    fn is(&self, identity: &Path, inode: Option<(u64, u64)>) -> bool {
        self.identity == identity || inode == Some(self.inode)
    }

    /// Whether the output `o` would replace this input.
    fn is_output(&self, o: &Item) -> bool {
        o.is(&self.identity, Some(self.inode))
    }
}

/// The folder of a path (`.` for a bare file name).
fn folder_of(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Why `p` is not a file name, if it is not: it is empty, ends with `/`, or
/// its last component is `.` or `..` (all name directories).
fn name_problem(p: &Path) -> Option<String> {
    let bytes = p.as_os_str().as_bytes();
    let last = bytes.rsplit(|&b| b == b'/').next().unwrap_or_default();
    if bytes.is_empty() {
        Some("is empty; give a file name".into())
    } else if bytes.ends_with(b"/") {
        Some("ends with `/`, so it names a directory; give a file name".into())
    } else if last == b"." || last == b".." {
        Some(format!(
            "ends with `{}`, so it names a directory; give a file name",
            String::from_utf8_lossy(last)
        ))
    } else {
        None
    }
}

/// Why the folder of `p` cannot hold it, if it cannot: it does not exist,
/// is not a directory, or cannot be looked at.
fn folder_problem(p: &Path) -> Option<String> {
    let dir = folder_of(p);
    match fs::metadata(&dir) {
        Ok(m) if m.is_dir() => None,
        Ok(_) => Some(format!("{} is not a directory", dir.display())),
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            Some(format!("the folder {} does not exist", dir.display()))
        }
        Err(e) if e.kind() == io::ErrorKind::NotADirectory => Some(path_words(&dir, &e)),
        Err(e) => Some(format!(
            "the folder {}: {}",
            dir.display(),
            path_words(&dir, &e)
        )),
    }
}

/// Follow symbolic links (relative ones from the link's folder) to the file
/// they name, which need not exist yet; or why not, in words.
fn resolve_links(path: &Path) -> std::result::Result<PathBuf, String> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = fs::read_link(&p).map_err(|e| {
                    format!(
                        "cannot read the symbolic link {}: {}",
                        p.display(),
                        io_words(&e)
                    )
                })?;
                p = match p.parent() {
                    Some(d) if !to.is_absolute() && !d.as_os_str().is_empty() => d.join(to),
                    _ => to,
                };
            }
            Ok(_) => return Ok(p),
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(p),
            Err(e) => return Err(path_words(&p, &e)),
        }
    }
    Err(too_many_links())
}

/// Where `path` or a symbolic link it leads through is an entry of a
/// process's descriptor folder (`/dev/stdout` → `/proc/self/fd/1`,
/// `/dev/fd/3`), that entry (`/proc/self/fd/1`): a stream, not a file to
/// replace.
fn open_descriptor(path: &Path) -> Option<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        let in_fd_folder = fs::canonicalize(folder_of(&p)).is_ok_and(|d| {
            let parts: Vec<_> = d.components().map(|c| c.as_os_str().to_owned()).collect();
            parts.len() >= 4
                && parts[1] == "proc"
                && parts.last().is_some_and(|l| l == "fd" || l == "fdinfo")
        });
        if in_fd_folder {
            return Some(p);
        }
        match fs::read_link(&p) {
            Ok(to) => {
                p = match p.parent() {
                    Some(d) if !to.is_absolute() && !d.as_os_str().is_empty() => d.join(to),
                    _ => to,
                };
            }
            Err(_) => return None,
        }
    }
    None
}

/// What a file is when it is not a regular file.
fn special_kind(m: &fs::Metadata) -> Option<&'static str> {
    let ft = m.file_type();
    if ft.is_file() {
        None
    } else if ft.is_dir() {
        Some("a directory")
    } else if ft.is_char_device() {
        Some("a character device")
    } else if ft.is_block_device() {
        Some("a block device")
    } else if ft.is_fifo() {
        Some("a FIFO (named pipe)")
    } else if ft.is_socket() {
        Some("a socket")
    } else {
        Some("not a regular file")
    }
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

pub use rotor_gen::io_words::{io_words, too_many_links};

/// [`io_words`] for an error about `path`; a folder on the way that is not a
/// directory is named.
pub fn path_words(path: &Path, e: &io::Error) -> String {
    if e.kind() == io::ErrorKind::NotADirectory {
        let file = path
            .ancestors()
            .skip(1)
            .filter(|a| !a.as_os_str().is_empty())
            .filter(|a| fs::metadata(a).is_ok_and(|m| !m.is_dir()))
            .last();
        if let Some(file) = file {
            return format!("{} is not a directory", file.display());
        }
    }
    io_words(e)
}

/// Names listed in words: `a`, `a and b`, `a, b and c`.
pub fn listed(names: &[String]) -> String {
    match names {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}
