//! Why a daemon link did not open. Every message names the link's URL first (`'{url}': …`),
//! the wording `skylane check-config` and `skylane run` print. Imports only `std` and the
//! transport layer's [`SerialError`].
//! An OS cause is a `cause` field in the message, not also a `source()`: a printed chain shows
//! it once (ARCHITECTURE, "Errors").

use std::io;
use std::net::SocketAddr;

use skylane_model::transport::serial::SerialError;

/// A link that could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The host name did not resolve.
    #[error("'{url}': cannot resolve '{host}': {cause}")]
    Resolve {
        /// The link's URL.
        url: String,
        /// The host asked for.
        host: String,
        /// What the resolver said.
        cause: io::Error,
    },
    /// The host name resolved to no address.
    #[error("'{url}': '{host}' resolves to nothing")]
    NoAddress {
        /// The link's URL.
        url: String,
        /// The host asked for.
        host: String,
    },
    /// A UDP socket did not bind.
    #[error("'{url}': cannot bind {addr}: {cause}")]
    Bind {
        /// The link's URL.
        url: String,
        /// The local address tried.
        addr: SocketAddr,
        /// What `bind(2)` said.
        cause: io::Error,
    },
    /// A `tcpin` socket did not listen.
    #[error("'{url}': cannot listen on {addr}: {cause}")]
    Listen {
        /// The link's URL.
        url: String,
        /// The local address tried.
        addr: SocketAddr,
        /// What `bind(2)`/`listen(2)` said.
        cause: io::Error,
    },
    /// The serial device did not open as a raw tty.
    #[error("'{url}': {cause}")]
    Serial {
        /// The link's URL.
        url: String,
        /// What failed.
        cause: SerialError,
    },
    /// tokio's reactor refused the tty.
    #[error("'{url}': cannot poll {path}: {cause}")]
    Poll {
        /// The link's URL.
        url: String,
        /// The device.
        path: String,
        /// What epoll said.
        cause: io::Error,
    },
}
