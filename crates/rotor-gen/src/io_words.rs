//! I/O errors in words, for messages that name the file themselves: no
//! "(os error N)", and the causes a user can act on said plainly.

use std::io;

/// The most bytes a file name may have (a path component).
pub const NAME_MAX: usize = 255;

#[cfg(target_os = "linux")]
const ENAMETOOLONG: i32 = 36;
#[cfg(target_os = "linux")]
const ELOOP: i32 = 40;
#[cfg(not(target_os = "linux"))]
const ENAMETOOLONG: i32 = 63;
#[cfg(not(target_os = "linux"))]
const ELOOP: i32 = 62;

/// A loop of links, in words.
pub fn too_many_links() -> String {
    "too many levels of symbolic links (a loop of links?)".into()
}

/// An I/O error in words, without its number, for a message that has
/// already named the file.
pub fn io_words(e: &io::Error) -> String {
    use io::ErrorKind as K;
    match e.raw_os_error() {
        Some(ENAMETOOLONG) => {
            return format!(
                "the name is too long (a file name has at most {NAME_MAX} bytes, a path 4096)"
            );
        }
        Some(ELOOP) => return too_many_links(),
        _ => {}
    }
    let words = match e.kind() {
        K::NotFound => "no such file or directory",
        K::PermissionDenied => "permission denied",
        K::AlreadyExists => "a file of that name already exists",
        K::NotADirectory => "a folder on its path is not a directory",
        K::IsADirectory => "it is a directory",
        K::ReadOnlyFilesystem => "the file system is read-only",
        K::StorageFull => "no space left on the device",
        K::QuotaExceeded => "the disk quota is exceeded",
        K::FileTooLarge => "the file is too large for the file system",
        _ => {
            // The system's own words, without " (os error N)".
            let text = e.to_string();
            let text = text.split(" (os error").next().unwrap_or_default();
            let mut chars = text.chars();
            return match chars.next() {
                Some(c) => c.to_lowercase().chain(chars).collect(),
                None => "an error of the file system".into(),
            };
        }
    };
    words.into()
}
