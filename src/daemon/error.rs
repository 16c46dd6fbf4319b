//! [`DaemonError`]: what stops [`super::Daemon::start`] (the machine's part: links, the
//! signing key and state, the tlog; the config was checked before).
//!
//! May import: the daemon's `link` and `signing` errors and the tlog's.

use super::link::LinkError;
use super::signing::SigningError;
use crate::tlog::TlogError;

/// Why the daemon could not start.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The signing key file or the signing state.
    #[error(transparent)]
    Signing(#[from] SigningError),
    /// Signing is configured but there is no state directory to keep its timestamps in.
    #[error(
        "signing needs a state directory to keep its timestamp in: set state_dir (or run under \
         systemd with StateDirectory=)"
    )]
    NoStateDir,
    /// A link that cannot be opened (a host that does not resolve, a port taken, a device).
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The tlog or its sidecar.
    #[error(transparent)]
    Tlog(#[from] TlogError),
}
