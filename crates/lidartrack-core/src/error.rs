//! The library's error type. Every error names where it happened (a file, and where useful a byte
//! offset, line or message index) and what was wrong, so a user can find the bad input.

use std::path::{Path, PathBuf};

/// Errors of the lidartrack library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read or write.
    #[error("{}: {cause}", path.display())]
    Io {
        /// File or folder involved.
        path: PathBuf,
        /// What the OS said. Part of the message and deliberately not the error's `source()`:
        /// a chain printer (`anyhow`'s `{:#}`) would print it a second time.
        cause: std::io::Error,
    },
    /// Input that does not follow its format. `location` names the file and, where known, the
    /// byte offset, line or record (for example `scan.pcd: byte 1234` or `gt.csv: line 7`).
    #[error("{location}: {message}")]
    Format {
        /// File and position.
        location: String,
        /// What was wrong.
        message: String,
    },
    /// A value that is well-formed but not acceptable (a negative radius, an empty pose list).
    #[error("{what}: {message}")]
    Invalid {
        /// Which parameter or input.
        what: String,
        /// Why it was refused.
        message: String,
    },
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            cause: source,
        }
    }

    /// A format error at `location` (file plus offset or line).
    pub fn format(location: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Format {
            location: location.into(),
            message: message.into(),
        }
    }

    /// An invalid value for `what`.
    pub fn invalid(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Invalid {
            what: what.into(),
            message: message.into(),
        }
    }
}

impl Error {
    /// The same error with `context` (e.g. `frame 12`) put before where it happened; I/O errors
    /// already name their file and stay as they are.
    pub fn in_context(self, context: impl std::fmt::Display) -> Self {
        match self {
            Error::Format { location, message } => Error::Format {
                location: format!("{context}: {location}"),
                message,
            },
            Error::Invalid { what, message } => Error::Invalid {
                what: format!("{context}: {what}"),
                message,
            },
            io => io,
        }
    }
}

/// Opens `path` for reading when it is a regular file (or a link to one). Devices such as
/// `/dev/zero` never end and a FIFO blocks until someone writes to it, so every reader of
/// external files opens them through here and refuses those up front, naming the path.
pub fn open_regular_file(path: &Path) -> Result<std::fs::File> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::invalid(
            path.display().to_string(),
            "is a folder, expected a file",
        ));
    }
    if !meta.is_file() {
        return Err(Error::invalid(
            path.display().to_string(),
            "is not a regular file (a device, FIFO or socket); give a file",
        ));
    }
    std::fs::File::open(path).map_err(|e| Error::io(path, e))
}

/// The bytes of the regular file `path` (see [`open_regular_file`]).
pub fn read_regular_file(path: &Path) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut open_regular_file(path)?, &mut bytes)
        .map_err(|e| Error::io(path, e))?;
    Ok(bytes)
}

/// The text of the regular file `path` (see [`open_regular_file`]).
pub fn read_regular_text(path: &Path) -> Result<String> {
    let mut text = String::new();
    std::io::Read::read_to_string(&mut open_regular_file(path)?, &mut text)
        .map_err(|e| Error::io(path, e))?;
    Ok(text)
}

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_and_folders_are_refused_by_name() {
        let e = read_regular_file(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/dev/zero") && e.contains("not a regular file"),
            "{e}"
        );
        let dir = tempfile::tempdir().unwrap();
        let e = read_regular_text(dir.path()).unwrap_err().to_string();
        assert!(e.contains("is a folder"), "{e}");
        // The OS reason once, not twice, also through a chain printer.
        // (`anyhow`'s `{:#}` prints the message, then every `source()`.)
        let e = read_regular_file(&dir.path().join("none")).unwrap_err();
        assert!(std::error::Error::source(&e).is_none());
        let text = e.to_string();
        assert_eq!(text.matches("os error 2").count(), 1, "{text}");
        let f = dir.path().join("a.txt");
        std::fs::write(&f, "abc").unwrap();
        assert_eq!(read_regular_text(&f).unwrap(), "abc");
    }
}
