//! Reading the files users hand in (a model, a sweep or fit spec, a recording, a series, an
//! oscilloscope capture, a NeuroML document): one check for all of them, so that no input can
//! block a command or take the machine's memory.
//!
//! * Only a regular file is read: a FIFO, a socket, a device such as `/dev/zero` or a folder is
//!   refused before it is opened (opening a FIFO blocks until a writer comes).
//! * Its size is checked against the reader's limit before anything is read, and again while it
//!   is read (a file may grow meanwhile): what is read never exceeds the limit.
//! * A parser that holds several times its text in memory (JSON and XML trees) is handed at most
//!   what the machine's available memory allows ([`memory_limit`]).
//!
//! ```
//! use undulate_core::input;
//! let dir = tempfile::tempdir().unwrap();
//! let p = dir.path().join("spec.toml");
//! std::fs::write(&p, "samples = 10\n").unwrap();
//! assert_eq!(input::read_text(&p, 1 << 20).unwrap(), "samples = 10\n");
//! let e = input::read_text(&p, 4).unwrap_err().to_string();
//! assert!(e.contains("13 bytes, more than the 4"), "{e}");
//! assert!(input::read_text(dir.path(), 1 << 20).unwrap_err().to_string().contains("a folder"));
//! ```

use std::io::Read;
use std::path::Path;

/// A file that cannot be read as an input: missing, unreadable, not a regular file, too large
/// or not UTF-8 text. Displays as `PATH: REASON`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct InputError {
    /// The file, as given.
    pub path: String,
    /// What is wrong with it.
    pub reason: String,
    /// Which check it failed.
    pub kind: InputErrorKind,
}

/// Which check an input failed ([`InputError::kind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputErrorKind {
    /// Missing or unreadable (the OS error is the reason).
    Io,
    /// A folder, FIFO, socket or device.
    NotRegular,
    /// Larger than the reader's limit.
    TooLarge,
    /// Not UTF-8 text.
    NotText,
}

impl InputError {
    fn new(path: &Path, kind: InputErrorKind, reason: impl Into<String>) -> Self {
        InputError {
            path: path.display().to_string(),
            reason: reason.into(),
            kind,
        }
    }

    /// The same error as an [`std::io::Error`], for readers whose error type carries one.
    pub fn into_io(self) -> std::io::Error {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, self.reason)
    }
}

/// Checks that `path` is a regular file of at most `limit` bytes, without opening it; returns
/// its length.
pub fn check_file(path: &Path, limit: u64) -> Result<u64, InputError> {
    let meta = std::fs::metadata(path)
        .map_err(|e| InputError::new(path, InputErrorKind::Io, e.to_string()))?;
    if meta.is_dir() {
        return Err(InputError::new(
            path,
            InputErrorKind::NotRegular,
            "a folder, not a file",
        ));
    }
    if !meta.is_file() {
        return Err(InputError::new(
            path,
            InputErrorKind::NotRegular,
            "not a regular file (a FIFO, socket or device); inputs must be regular files",
        ));
    }
    if meta.len() > limit {
        return Err(InputError::new(
            path,
            InputErrorKind::TooLarge,
            format!(
                "{} bytes, more than the {limit} this input may have",
                meta.len()
            ),
        ));
    }
    Ok(meta.len())
}

/// Opens `path` for reading after [`check_file`]; the reader stops after `limit` bytes, so a
/// file that grows while it is read is cut at the limit (see [`read_bytes`] to have that
/// refused).
pub fn open(path: &Path, limit: u64) -> Result<std::io::Take<std::fs::File>, InputError> {
    check_file(path, limit)?;
    let f = std::fs::File::open(path)
        .map_err(|e| InputError::new(path, InputErrorKind::Io, e.to_string()))?;
    Ok(f.take(limit))
}

/// The bytes of `path`, a regular file of at most `limit` bytes.
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    let len = check_file(path, limit)?;
    let f = std::fs::File::open(path)
        .map_err(|e| InputError::new(path, InputErrorKind::Io, e.to_string()))?;
    let mut bytes = Vec::with_capacity(len as usize);
    f.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| InputError::new(path, InputErrorKind::Io, e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(InputError::new(
            path,
            InputErrorKind::TooLarge,
            format!("grew past the {limit} bytes this input may have while it was read"),
        ));
    }
    Ok(bytes)
}

/// The UTF-8 text of `path`, a regular file of at most `limit` bytes.
pub fn read_text(path: &Path, limit: u64) -> Result<String, InputError> {
    let bytes = read_bytes(path, limit)?;
    String::from_utf8(bytes).map_err(|e| {
        InputError::new(
            path,
            InputErrorKind::NotText,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// The machine's memory, from `/proc/meminfo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MachineMemory {
    /// `MemTotal`.
    pub total: u128,
    /// `MemAvailable`: what can be allocated without swapping.
    pub available: u128,
}

impl MachineMemory {
    /// Reads `/proc/meminfo`; `None` where it does not exist or lacks the two fields (the check
    /// is then skipped).
    pub fn read() -> Option<MachineMemory> {
        Self::parse(&std::fs::read_to_string("/proc/meminfo").ok()?)
    }

    /// Parses the text of `/proc/meminfo` (values in kB).
    pub fn parse(text: &str) -> Option<MachineMemory> {
        let field = |name: &str| -> Option<u128> {
            let line = text.lines().find(|l| l.starts_with(name))?;
            let kb: u128 = line[name.len()..]
                .trim()
                .trim_end_matches("kB")
                .trim()
                .parse()
                .ok()?;
            Some(kb * 1024)
        };
        Some(MachineMemory {
            total: field("MemTotal:")?,
            available: field("MemAvailable:")?,
        })
    }
}

/// The most text a parser that holds about `factor` times its input in memory may be handed:
/// `limit`, or the machine's available memory over `factor` where that is less (on machines
/// without `/proc/meminfo`, `limit`).
pub fn memory_limit(limit: u64, factor: u64) -> u64 {
    match MachineMemory::read() {
        Some(m) => {
            let fits = m.available / u128::from(factor.max(1));
            limit.min(u64::try_from(fits).unwrap_or(u64::MAX))
        }
        None => limit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_are_refused_before_they_are_opened() {
        let e = read_text(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(e.reason.contains("not a regular file"), "{e}");
        #[cfg(unix)]
        {
            let dir = tempfile::tempdir().unwrap();
            let fifo = dir.path().join("in.fifo");
            if std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .is_ok_and(|s| s.success())
            {
                // Would block forever if it were opened.
                let e = read_bytes(&fifo, 1 << 20).unwrap_err();
                assert!(e.reason.contains("not a regular file"), "{e}");
                assert!(open(&fifo, 1 << 20).is_err());
            }
        }
        let missing = read_text(Path::new("/nonexistent/undulate-input"), 10).unwrap_err();
        assert!(missing.path.contains("undulate-input"), "{missing}");
    }

    #[test]
    fn sizes_are_checked_and_text_must_be_utf8() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x");
        std::fs::write(&p, [b'a', 0xff, b'b']).unwrap();
        assert!(read_bytes(&p, 3).is_ok());
        assert!(
            read_bytes(&p, 2)
                .unwrap_err()
                .reason
                .contains("more than the 2")
        );
        let e = read_text(&p, 3).unwrap_err();
        assert!(
            e.reason.contains("not UTF-8") && e.reason.contains("offset 1"),
            "{e}"
        );
        let mut limited = open(&p, 3).unwrap();
        let mut all = Vec::new();
        limited.read_to_end(&mut all).unwrap();
        assert_eq!(all.len(), 3);
    }

    #[test]
    fn the_memory_limit_never_exceeds_the_limit() {
        assert!(memory_limit(1000, 16) <= 1000);
        assert!(memory_limit(u64::MAX, 16) < u64::MAX);
    }
}
