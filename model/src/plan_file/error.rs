//! Why a plan file was refused: the file, where in it (a JSON key path or a line), and the
//! fault, as one lowercase line.

/// A refused or unreadable plan file.
#[derive(Debug, thiserror::Error)]
pub enum PlanFileError {
    /// The file could not be opened, read or written.
    #[error("cannot access '{path}': {source}")]
    Io {
        /// The file.
        path: String,
        /// The system's reason.
        source: std::io::Error,
    },
    /// Neither `.plan` nor a WPL extension.
    #[error(
        "'{path}': unknown plan file extension (a mission file is .plan for QGroundControl or .waypoints, .txt, .mission for QGC WPL 110)"
    )]
    Extension {
        /// The file.
        path: String,
    },
    /// A `.mission` that is QGroundControl's old JSON mission file, not WPL text.
    #[error(
        "'{path}' is QGroundControl's old JSON .mission file, not QGC WPL 110 text: open it in QGroundControl and save it as a .plan"
    )]
    OldQgcMission {
        /// The file.
        path: String,
    },
    /// Larger than [`super::MAX_FILE_BYTES`].
    #[error("'{path}' is larger than {limit} bytes, more than a plan file holds")]
    TooLarge {
        /// The file.
        path: String,
        /// The limit, bytes.
        limit: u64,
    },
    /// Not UTF-8 text.
    #[error("'{path}' is not UTF-8 text")]
    NotUtf8 {
        /// The file.
        path: String,
    },
    /// Not JSON at all (serde_json's message names the line and column).
    #[error("'{path}' is not JSON: {reason}")]
    Json {
        /// The file.
        path: String,
        /// serde_json's message.
        reason: String,
    },
    /// Read, but one part of it is wrong.
    #[error("'{path}': {at}: {fault}")]
    Invalid {
        /// The file.
        path: String,
        /// Where: a key path (`mission.items[3]`) or `line 7`.
        at: String,
        /// What is wrong there.
        fault: Fault,
    },
}

/// What is wrong at one place of a plan file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Fault {
    /// A required key is absent.
    #[error("'{key}' is missing")]
    Missing {
        /// The key.
        key: &'static str,
    },
    /// A key holds the wrong kind of value.
    #[error("'{key}' must be {expected}")]
    WrongType {
        /// The key.
        key: &'static str,
        /// What it must be.
        expected: &'static str,
    },
    /// A number that must be finite is not (or NaN where a position is needed).
    #[error("{key} is not a finite number")]
    NotFinite {
        /// The value's name.
        key: &'static str,
    },
    /// A number outside its range.
    #[error("{key} {value} is outside {range}")]
    OutOfRange {
        /// The value's name.
        key: &'static str,
        /// The value.
        value: f64,
        /// The range allowed.
        range: &'static str,
    },
    /// A coordinate off the globe.
    #[error("latitude {lat}, longitude {lon} is off the globe")]
    OffTheGlobe {
        /// Degrees.
        lat: f64,
        /// Degrees.
        lon: f64,
    },
    /// A WPL line without its 12 fields.
    #[error(
        "{found} fields, a QGC WPL 110 line has 12 (seq, current, frame, command, param1..7, autocontinue)"
    )]
    FieldCount {
        /// Fields found.
        found: usize,
    },
    /// A WPL field that is not a number of its kind.
    #[error("{field} '{text}' is not {expected}")]
    NotANumber {
        /// The field.
        field: &'static str,
        /// Its text.
        text: String,
        /// What it must be.
        expected: &'static str,
    },
    /// A WPL line's sequence number is not its place.
    #[error("sequence number {found}, expected {expected} (lines are numbered 0, 1, 2, ...)")]
    Sequence {
        /// The number on the line.
        found: u64,
        /// Its place.
        expected: u64,
    },
    /// Something the file holds that skylane does not read.
    #[error("{what}")]
    Unsupported {
        /// What, and what to do instead.
        what: String,
    },
    /// More items than allowed.
    #[error("{count} or more entries, more than the {limit} allowed")]
    TooMany {
        /// How many were seen.
        count: usize,
        /// The limit.
        limit: usize,
    },
    /// A DO_JUMP to an item that does not exist.
    #[error("DO_JUMP to {target}, which is not an item of this mission")]
    JumpTarget {
        /// The target named.
        target: f64,
    },
}
