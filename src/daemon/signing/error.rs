//! The signing errors: a key file that cannot be used ([`KeyContentError`],
//! [`KeyAccessError`]), a state file that cannot be read or written ([`SigningError`]), and a
//! saved streams file that does not parse ([`StreamsError`]).

use super::verifier::MAX_STREAMS;

/// What stops signing from starting or persisting its state; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum SigningError {
    /// The key file cannot be read.
    #[error("mavlink.signing.key_file '{path}': {cause}")]
    KeyFileIo {
        /// The key file.
        path: String,
        /// The OS error, or larger than [`super::MAX_KEY_FILE_BYTES`]; in the message, not a
        /// `source()`, so that a chain prints it once.
        cause: skylane_model::files::ReadError,
    },
    /// The key file may be read by others or is not ours.
    #[error("mavlink.signing.key_file '{path}': {problem}")]
    KeyFileAccess {
        /// The key file.
        path: String,
        /// What is wrong with its permissions or owner.
        problem: KeyAccessError,
    },
    /// The key file's contents are not a key.
    #[error("mavlink.signing.key_file '{path}' {problem}")]
    KeyFileContent {
        /// The key file.
        path: String,
        /// What is wrong with its contents.
        problem: KeyContentError,
    },
    /// The timestamp high-water mark file holds something other than a timestamp.
    #[error(
        "signing state '{path}' holds {content:?}, not a timestamp; remove it only if no frame \
         was signed in the last minute"
    )]
    BadMark {
        /// The state file.
        path: String,
        /// What it holds, trimmed.
        content: String,
    },
    /// A state file exists but cannot be read: the OS error, not a regular file, or over
    /// [`super::MAX_STATE_FILE_BYTES`].
    #[error("signing state '{path}': {cause}")]
    StateRead {
        /// The state file.
        path: String,
        /// Why; in the message, not a `source()`, so that a chain prints it once.
        cause: skylane_model::files::ReadError,
    },
    /// A state file cannot be read or written.
    #[error("signing state '{path}': {cause}")]
    StateIo {
        /// The state file.
        path: String,
        /// The OS error; in the message, not a `source()`, so that a chain prints it once.
        cause: std::io::Error,
    },
    /// A thread panicked while holding the verifier's lock.
    #[error("poisoned")]
    Poisoned,
}

/// Why a key file's permissions or owner are refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum KeyAccessError {
    /// A directory, device or other non-regular file.
    #[error("is not a regular file")]
    NotAFile,
    /// Group or other permission bits are set.
    #[error("has mode {mode:04o}; a signing key must be 0600 or stricter (chmod 600)")]
    Open {
        /// The permission bits (`0o7777` of the mode).
        mode: u32,
    },
    /// Another user owns the file.
    #[error("is owned by uid {owner}, not by the running user (uid {euid})")]
    NotOurs {
        /// The file's owner.
        owner: u32,
        /// The running user.
        euid: u32,
    },
}

/// Why a key file's contents are not a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum KeyContentError {
    /// Not 32 bytes and not UTF-8.
    #[error("is neither 32 raw bytes, 64 hex digits nor a UTF-8 passphrase")]
    NotAKey,
    /// 64 characters that looked hex but did not parse.
    #[error("bad hex digit")]
    BadHex,
    /// An empty passphrase.
    #[error("is empty")]
    Empty,
    /// Read as a passphrase (not 32 bytes, not 64 hex digits), it is longer than one.
    #[error(
        "is {len} bytes of text, read as a passphrase (it is not 32 raw bytes nor 64 hex \
         digits), but a passphrase is at most {max} bytes: is this the right file?"
    )]
    LongPassphrase {
        /// Its length, bytes (trailing newlines trimmed).
        len: usize,
        /// [`super::MAX_PASSPHRASE_BYTES`].
        max: usize,
    },
    /// Read as a passphrase, it holds more than one line.
    #[error(
        "holds {lines} lines of text, read as a passphrase (it is not 32 raw bytes nor 64 hex \
         digits), but a passphrase is one line: is this the right file?"
    )]
    ManyLines {
        /// Its number of lines.
        lines: usize,
    },
}

/// Why a saved streams file was ignored (1-based `line`s).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StreamsError {
    /// The file is not UTF-8.
    #[error("is not text")]
    NotText,
    /// A line with a word that is not a number.
    #[error("line {line} is not numbers")]
    NotNumbers {
        /// The line, from 1.
        line: usize,
    },
    /// A link, system or component id above 255.
    #[error("line {line}: {value} > 255")]
    IdTooLarge {
        /// The line, from 1.
        line: usize,
        /// The id.
        value: u64,
    },
    /// A line without exactly four numbers.
    #[error("line {line} is not `link system component timestamp`")]
    WrongShape {
        /// The line, from 1.
        line: usize,
    },
    /// More streams than [`MAX_STREAMS`].
    #[error("more than {} streams", MAX_STREAMS)]
    TooMany,
}
