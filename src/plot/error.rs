//! [`PlotError`]: why a figure was not written; every variant names the file.

use std::path::PathBuf;

/// Why a figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters failed while drawing in memory.
    #[error("cannot draw figure '{}': {cause}", path.display())]
    Draw {
        /// The figure's file.
        path: PathBuf,
        /// What plotters said; in the message, not a `source()`, so a chain prints it once.
        cause: plotters::drawing::DrawingAreaErrorKind<std::io::Error>,
    },
    /// The panels could not be laid out.
    #[error("cannot lay out svg '{}'", path.display())]
    Layout {
        /// The figure's file.
        path: PathBuf,
    },
    /// The drawn figure cannot be written (a missing directory, no permission).
    #[error("cannot write figure '{}': {cause}", path.display())]
    Write {
        /// The figure's file.
        path: PathBuf,
        /// The OS error; in the message, not a `source()`, so a chain prints it once.
        cause: std::io::Error,
    },
}
