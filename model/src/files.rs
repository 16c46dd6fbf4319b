//! Reading a file a user names, bounded: it must be a regular file (not a device, a FIFO or a
//! directory: `/dev/zero` would be read for ever) no larger than the caller's cap, checked on
//! the opened descriptor and again while reading, so a file that grows while it is read is
//! refused too. Every file skylane or the SITL reads goes through here with its cap
//! (documented in the README, "Files skylane reads").
//!
//! May import: [`crate::show`] only.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::show::bytes;

/// Why a file could not be read. The message is the cause alone (`No such file or directory
/// (os error 2)`, `not a regular file but a character device`), for the caller's own error to
/// name the file and its role around it.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The OS refused to open or read it.
    #[error("{0}")]
    Io(std::io::Error),
    /// A device, a FIFO, a socket or a directory.
    #[error("not a regular file but a {kind}")]
    NotAFile {
        /// What it is instead.
        kind: &'static str,
    },
    /// Larger than the cap.
    #[error("{} is more than the limit of {}", bytes(*size), bytes(*cap))]
    TooLarge {
        /// Its size (at least this many bytes).
        size: u64,
        /// The cap, bytes.
        cap: u64,
    },
    /// Not UTF-8 text.
    #[error("not UTF-8 text")]
    NotText,
}

impl ReadError {
    /// The OS error, if that is what it was (a caller may tell "not found" apart).
    pub fn io_kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            ReadError::Io(e) => Some(e.kind()),
            _ => None,
        }
    }
}

/// What a file that is not regular is.
fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "directory"
    } else if t.is_char_device() {
        "character device"
    } else if t.is_block_device() {
        "block device"
    } else if t.is_fifo() {
        "FIFO"
    } else if t.is_socket() {
        "socket"
    } else {
        "special file"
    }
}

/// The bytes of the regular file at `path`, at most `cap` of them.
pub fn read_bytes(path: &Path, cap: u64) -> Result<Vec<u8>, ReadError> {
    let file = File::open(path).map_err(ReadError::Io)?;
    let meta = file.metadata().map_err(ReadError::Io)?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile {
            kind: kind_of(&meta),
        });
    }
    if meta.len() > cap {
        return Err(ReadError::TooLarge {
            size: meta.len(),
            cap,
        });
    }
    let mut data = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.take(cap.saturating_add(1))
        .read_to_end(&mut data)
        .map_err(ReadError::Io)?;
    let read = data.len() as u64;
    if read > cap {
        return Err(ReadError::TooLarge { size: read, cap });
    }
    Ok(data)
}

/// The text of the regular file at `path`, at most `cap` bytes of UTF-8.
pub fn read_text(path: &Path, cap: u64) -> Result<String, ReadError> {
    String::from_utf8(read_bytes(path, cap)?).map_err(|_| ReadError::NotText)
}

/// One mebibyte.
pub const MIB: u64 = 1 << 20;

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn dev_zero_is_refused_not_read_for_ever() {
        let e = read_bytes(Path::new("/dev/zero"), MIB).unwrap_err();
        assert_eq!(e.to_string(), "not a regular file but a character device");
        let e = read_text(Path::new("/"), MIB).unwrap_err();
        assert_eq!(e.to_string(), "not a regular file but a directory");
    }

    #[test]
    fn a_file_over_its_cap_is_refused_with_both_sizes() {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(&[b'a'; 2048]).unwrap();
        let e = read_bytes(f.path(), 1024).unwrap_err();
        assert_eq!(e.to_string(), "2.0 KiB is more than the limit of 1.0 KiB");
        assert_eq!(read_bytes(f.path(), 2048).unwrap().len(), 2048);
    }

    #[test]
    fn a_missing_file_keeps_the_os_error_and_binary_text_is_named() {
        let e = read_text(Path::new("/no/such/file"), MIB).unwrap_err();
        assert_eq!(e.io_kind(), Some(std::io::ErrorKind::NotFound));
        assert!(e.to_string().contains("No such file"), "{e}");
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(&[0xff, 0xfe, 0x00]).unwrap();
        assert_eq!(
            read_text(f.path(), MIB).unwrap_err().to_string(),
            "not UTF-8 text"
        );
    }
}
