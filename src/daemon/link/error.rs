//! Why a daemon link did not open. Every message names the link's URL first (`'{url}': …`),
//! the wording `skylane check-config` and `skylane run` print. Imports only `std` and the
//! transport layer's [`SerialError`].

use std::io;
use std::net::SocketAddr;

use skylane_model::transport::serial::SerialError;

/// A link that could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The host name did not resolve.
    #[error("'{url}': cannot resolve '{host}': {source}")]
    Resolve {
        /// The link's URL.
        url: String,
        /// The host asked for.
        host: String,
        /// What the resolver said.
        #[source]
        source: io::Error,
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
    #[error("'{url}': cannot bind {addr}: {source}")]
    Bind {
        /// The link's URL.
        url: String,
        /// The local address tried.
        addr: SocketAddr,
        /// What `bind(2)` said.
        #[source]
        source: io::Error,
    },
    /// A `tcpin` socket did not listen.
    #[error("'{url}': cannot listen on {addr}: {source}")]
    Listen {
        /// The link's URL.
        url: String,
        /// The local address tried.
        addr: SocketAddr,
        /// What `bind(2)`/`listen(2)` said.
        #[source]
        source: io::Error,
    },
    /// The serial device did not open as a raw tty.
    #[error("'{url}': {source}")]
    Serial {
        /// The link's URL.
        url: String,
        /// What failed.
        #[source]
        source: SerialError,
    },
    /// tokio's reactor refused the tty.
    #[error("'{url}': cannot poll {path}: {source}")]
    Poll {
        /// The link's URL.
        url: String,
        /// The device.
        path: String,
        /// What epoll said.
        #[source]
        source: io::Error,
    },
}
