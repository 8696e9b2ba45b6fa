//! `rotor-gen`: model files → symbolic Lagrangian → linearized matrices →
//! specialized Rust.
//!
//! A build script turns every model file into Rust in a few lines, as
//! prost-build does for protobuf:
//!
//! ```no_run
//! // build.rs
//! rotor_gen::Builder::new().models_in("models").compile_or_exit();
//! ```
//!
//! and the crate includes the registry it writes:
//!
//! ```ignore
//! include!(concat!(env!("OUT_DIR"), "/rotor_models/mod.rs"));
//! ```
//!
//! The same compilation can be run at run time ([`compile_str`]) and its
//! tapes interpreted, so a model file works without a rebuild.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod derive;
pub mod diag;
pub mod emit;
pub mod io_words;
pub mod lower;
pub mod symbolic;
pub mod syntax;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use derive::{CompiledModel, Timings};
pub use diag::{Diag, MAX_ERRORS, ModelError, Span, render_diags};
pub use lower::ParamRange;
pub use rotor_model::{ModelInfo, ParamInfo, ReportInfo};

/// Version written into every generated file's header.
pub const GENERATOR_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The largest model file accepted (bytes).
pub const MAX_SOURCE_LEN: usize = 4 << 20;

/// Compile a model from its source text. `file` names it in diagnostics;
/// `name` is the model's name (normally the file stem).
pub fn compile_str(name: &str, file: &str, source: &str) -> Result<CompiledModel, ModelError> {
    let t0 = Instant::now();
    let sym = front(file, source, false)?;
    let mut m = derive::derive(&sym, name, t0.elapsed());
    m.warnings_text = render_diags(file, source, &m.warnings);
    Ok(m)
}

/// Parse and lower a model for reading its expressions (`rotor symbolic`):
/// as [`compile_str`] up to the derivation; with `keep_names`, the
/// parameter-only definitions stay names ([`lower::lower_named`]).
pub fn lower_str(
    file: &str,
    source: &str,
    keep_names: bool,
) -> Result<lower::SymModel, ModelError> {
    front(file, source, keep_names)
}

/// Parse, validate and lower.
fn front(file: &str, source: &str, named: bool) -> Result<lower::SymModel, ModelError> {
    let fail = |mut diags: Vec<Diag>| {
        diags.retain(|d| !d.warning);
        let truncated = diags.len() > MAX_ERRORS;
        diags.truncate(MAX_ERRORS);
        ModelError {
            file: file.to_string(),
            source: source.to_string(),
            diags,
            truncated,
        }
    };
    if source.len() > MAX_SOURCE_LEN {
        return Err(fail(vec![too_large(&format!("{} bytes", source.len()))]));
    }
    let mut diags = Vec::new();
    let stmts = syntax::parse(source, &mut diags);
    if diags.len() > MAX_ERRORS {
        // The parser gave up early: lowering the rest would only add noise.
        return Err(fail(diags));
    }
    let whole = Span::new(
        0,
        source.len().min(source.find('\n').unwrap_or(source.len())),
    );
    let lowered = if named {
        lower::lower_named(&stmts, source, whole)
    } else {
        lower::lower(&stmts, source, whole)
    };
    match lowered {
        Ok(m) if diags.iter().all(|d| d.warning) => Ok(m),
        Ok(_) => Err(fail(diags)),
        Err(more) => {
            diags.extend(more);
            diags.sort_by_key(|d| d.primary.0.start);
            Err(fail(diags))
        }
    }
}

/// The "file too large" error; `size` says how large, e.g. `5000000 bytes`.
fn too_large(size: &str) -> Diag {
    Diag::error(
        "E0006",
        format!("model file is {size}; the limit is {MAX_SOURCE_LEN} bytes"),
        Span::new(0, 0),
        "file starts here",
    )
    .with_help("model files are small text files; is this the right file?")
}

/// Why a model file could not be read.
#[derive(Debug)]
pub enum ReadError {
    /// Opening or reading failed.
    Io(std::io::Error),
    /// The path is not a regular file (a directory, a FIFO, a device, a
    /// socket): it is refused before it is opened for reading, so that a
    /// FIFO without a writer or `/dev/zero` cannot hang or exhaust memory.
    NotRegular(&'static str),
    /// The file is larger than [`MAX_SOURCE_LEN`] (its size, as read or as
    /// the file system reports it).
    TooLarge(u64),
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Io(e) => write!(f, "{}", io_words::io_words(e)),
            ReadError::NotRegular(kind) => write!(f, "it is {kind}, not a regular file"),
            ReadError::TooLarge(n) if *n > MAX_SOURCE_LEN as u64 + 1 => {
                write!(f, "it is {n} bytes; the limit is {MAX_SOURCE_LEN} bytes")
            }
            ReadError::TooLarge(_) => {
                write!(f, "it is larger than the limit of {MAX_SOURCE_LEN} bytes")
            }
        }
    }
}

impl std::error::Error for ReadError {}

/// What kind of file system object `t` is, unless it is a regular file.
fn special_kind(t: std::fs::FileType) -> Option<&'static str> {
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// Read a model file: a regular file (symbolic links are followed) of at
/// most [`MAX_SOURCE_LEN`] bytes. Special files are refused before they are
/// opened (and the file is opened without blocking, then checked again, so
/// a FIFO swapped in meanwhile cannot hang the read); at most the limit plus
/// one byte is read, whatever the file system claims.
pub fn read_model_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    use std::io::Read as _;
    let meta = std::fs::metadata(path).map_err(ReadError::Io)?;
    if let Some(kind) = special_kind(meta.file_type()) {
        return Err(ReadError::NotRegular(kind));
    }
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NONBLOCK);
    }
    let file = opts.open(path).map_err(ReadError::Io)?;
    let meta = file.metadata().map_err(ReadError::Io)?;
    if let Some(kind) = special_kind(meta.file_type()) {
        return Err(ReadError::NotRegular(kind));
    }
    if meta.len() > MAX_SOURCE_LEN as u64 {
        return Err(ReadError::TooLarge(meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(MAX_SOURCE_LEN as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(ReadError::Io)?;
    if bytes.len() > MAX_SOURCE_LEN {
        return Err(ReadError::TooLarge(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Read and compile a model file. Non-UTF-8 bytes are reported as errors at
/// their place rather than refused wholesale; a file that is not a regular
/// file, or is larger than [`MAX_SOURCE_LEN`], is refused unread.
pub fn compile_file(path: &Path) -> Result<CompiledModel, ModelError> {
    let file = path.display().to_string();
    let fail = |d: Diag| ModelError {
        file: file.clone(),
        source: String::new(),
        diags: vec![d],
        truncated: false,
    };
    let bytes = read_model_file(path).map_err(|e| {
        fail(match e {
            ReadError::TooLarge(n) if n > MAX_SOURCE_LEN as u64 + 1 => {
                too_large(&format!("{n} bytes"))
            }
            ReadError::TooLarge(_) => too_large(&format!("more than {MAX_SOURCE_LEN} bytes")),
            ReadError::NotRegular(_) => Diag::error(
                "E0000",
                format!("cannot read the model file: {e}"),
                Span::new(0, 0),
                "",
            )
            .with_help("a model file is a regular text file (`*.rotor`); give its path"),
            ReadError::Io(_) => Diag::error(
                "E0000",
                format!("cannot read the model file: {e}"),
                Span::new(0, 0),
                "",
            )
            .with_help("check the path"),
        })
    })?;
    let source = String::from_utf8_lossy(&bytes).into_owned();
    compile_str(&model_name(path), &file, &source)
}

/// The model name of a path: its file stem.
pub fn model_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".to_string())
}

/// FNV-1a 64-bit hash (the input hash in generated headers).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The generated Rust source of one compiled model, with its header.
pub fn generate_source(m: &CompiledModel, display_path: &str, source: &str) -> String {
    let body = emit::format_file(&emit::emit_file(m));
    format!(
        "// @generated by rotor-gen {GENERATOR_VERSION} from {display_path} (FNV-1a 64 of input: {:016x}).\n\
         // Do not edit: edit the model file and rebuild.\n\
         // Five-matrix function: {}.\n\n{body}",
        fnv1a(source.as_bytes()),
        m.matrices.counts,
    )
}

/// Writes `contents` to `path` only if it differs, through a temporary file
/// and a rename, so a failed or interrupted build never leaves half a file.
pub fn write_if_changed(path: &Path, contents: &str) -> std::io::Result<bool> {
    if std::fs::read(path).is_ok_and(|old| old == contents.as_bytes()) {
        return Ok(false);
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = path.with_extension("rs.tmp");
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, path)?;
    Ok(true)
}

/// One generated model.
#[derive(Debug, Clone)]
pub struct Generated {
    /// Model name.
    pub name: String,
    /// Module name in the registry.
    pub module: String,
    /// Where the Rust was written.
    pub path: PathBuf,
    /// The compilation (tapes, counts, timings).
    pub model: CompiledModel,
}

/// A build failed: the model errors (all of them), or an I/O problem.
#[derive(Debug)]
pub enum BuildError {
    /// One or more model files are invalid.
    Models(Vec<ModelError>),
    /// Reading the model folder or writing output failed.
    Io(String),
}

impl std::fmt::Display for BuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BuildError::Models(errs) => {
                for e in errs {
                    f.write_str(&e.render())?;
                }
                Ok(())
            }
            BuildError::Io(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for BuildError {}

/// Configures code generation for a build script.
#[derive(Debug, Clone, Default)]
pub struct Builder {
    models: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
    out_dir: Option<PathBuf>,
    extension: Option<String>,
}

impl Builder {
    /// A builder with no models; output goes to `$OUT_DIR/rotor_models`.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add one model file.
    pub fn model(mut self, path: impl Into<PathBuf>) -> Self {
        self.models.push(path.into());
        self
    }

    /// Add every `*.rotor` file of a folder (sorted by name).
    pub fn models_in(mut self, dir: impl Into<PathBuf>) -> Self {
        self.dirs.push(dir.into());
        self
    }

    /// Write into this folder instead of `$OUT_DIR/rotor_models`.
    pub fn out_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Model-file extension looked for by [`Builder::models_in`] (default `rotor`).
    pub fn extension(mut self, ext: &str) -> Self {
        self.extension = Some(ext.to_string());
        self
    }

    /// Compile every model, then (only if all succeeded) write one Rust file
    /// per model and the registry `mod.rs`. Prints `cargo:rerun-if-changed`
    /// for every file and folder read.
    pub fn compile(self) -> Result<Vec<Generated>, BuildError> {
        let ext = self
            .extension
            .clone()
            .unwrap_or_else(|| "rotor".to_string());
        let mut paths = self.models.clone();
        for d in &self.dirs {
            println!("cargo:rerun-if-changed={}", d.display());
            let rd = std::fs::read_dir(d).map_err(|e| {
                BuildError::Io(format!("cannot read model folder {}: {e}", d.display()))
            })?;
            let mut found: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == ext.as_str()))
                .collect();
            found.sort();
            paths.extend(found);
        }
        println!("cargo:rerun-if-env-changed=OUT_DIR");
        let out_dir = match &self.out_dir {
            Some(d) => d.clone(),
            None => PathBuf::from(std::env::var_os("OUT_DIR").ok_or_else(|| {
                BuildError::Io(
                    "OUT_DIR is not set: call from build.rs or set Builder::out_dir".into(),
                )
            })?)
            .join("rotor_models"),
        };
        let mut errors = Vec::new();
        let mut outputs = Vec::new();
        let mut seen = std::collections::HashMap::new();
        for p in &paths {
            println!("cargo:rerun-if-changed={}", p.display());
            let display = p.display().to_string();
            let bytes = match read_model_file(p) {
                Ok(b) => b,
                Err(e) => {
                    return Err(BuildError::Io(format!(
                        "cannot read model file {display}: {e}"
                    )));
                }
            };
            let source = String::from_utf8_lossy(&bytes).into_owned();
            let name = model_name(p);
            let module = emit::module_name(&name);
            if let Some(other) = seen.insert(module.clone(), display.clone()) {
                return Err(BuildError::Io(format!(
                    "model files {other} and {display} both map to the Rust module `{module}`; rename one"
                )));
            }
            match compile_str(&name, &display, &source) {
                Ok(m) => {
                    for line in m.warnings_text.lines() {
                        println!("cargo:warning={line}");
                    }
                    let src = generate_source(&m, &display.replace('\\', "/"), &source);
                    outputs.push((name, module, src, m));
                }
                Err(e) => errors.push(e),
            }
        }
        if !errors.is_empty() {
            return Err(BuildError::Models(errors));
        }
        let mut registry = String::from(
            "// @generated by rotor-gen: the registry of the models compiled by this build.\n\n",
        );
        let mut generated = Vec::new();
        for (name, module, src, model) in outputs {
            let path = out_dir.join(format!("{module}.rs"));
            write_if_changed(&path, &src)
                .map_err(|e| BuildError::Io(format!("cannot write {}: {e}", path.display())))?;
            let _ = writeln!(
                registry,
                "/// Generated from the `{name}` model file.\n#[allow(clippy::all, clippy::pedantic, unused, non_snake_case, non_upper_case_globals)]\npub mod {module} {{\n    include!({:?});\n}}\n",
                path.display().to_string()
            );
            generated.push(Generated {
                name,
                module,
                path,
                model,
            });
        }
        let _ = writeln!(
            registry,
            "/// A constructor of a model.\n#[allow(dead_code)]\npub type ModelCtor = fn() -> Box<dyn ::rotor_sim::Model>;\n\n/// Every model of this build: its name and a constructor. (A crate that\n/// names its models directly need not use it: no dead-code warning.)\n#[allow(dead_code)]\npub fn bundled() -> Vec<(&'static str, ModelCtor)> {{\n    vec![{}]\n}}",
            generated
                .iter()
                .map(|g| format!(
                    "(\"{}\", || Box::new({}::{}::new()))",
                    g.name,
                    g.module,
                    emit::type_name(&g.name)
                ))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let reg = out_dir.join("mod.rs");
        write_if_changed(&reg, &registry)
            .map_err(|e| BuildError::Io(format!("cannot write {}: {e}", reg.display())))?;
        Ok(generated)
    }

    /// [`Builder::compile`], printing every diagnostic and exiting with
    /// status 1 on failure (for build scripts).
    pub fn compile_or_exit(self) -> Vec<Generated> {
        match self.compile() {
            Ok(g) => g,
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        }
    }
}
