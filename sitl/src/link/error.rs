//! Why a SITL link URL was refused or its link did not open. Every message names the link
//! first (`link '{url}': …`), the wording `skylane-sitl` prints. Imports only `std` and the
//! transport layer's [`SerialError`] and [`BAUDS`].
//! An OS cause is a `cause` field in the message, not also a `source()`: a printed chain shows
//! it once (ARCHITECTURE, "Errors").

use std::io;
use std::net::SocketAddr;

use skylane_model::transport::serial::{BAUDS, SerialError};

/// A link URL refused, or a link that could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// No `KIND:` in front.
    #[error(
        "link '{url}': expected udpin:HOST:PORT, udpout:HOST:PORT, tcpin:HOST:PORT, \
         tcpout:HOST:PORT or serial:PATH:BAUD"
    )]
    Syntax {
        /// The URL.
        url: String,
    },
    /// A kind the SITL does not speak.
    #[error(
        "link '{url}': unsupported kind '{kind}' (the SITL speaks udpin, udpout, tcpin, \
         tcpout and serial)"
    )]
    Kind {
        /// The URL.
        url: String,
        /// What stood before the first colon.
        kind: String,
    },
    /// `HOST:PORT` did not parse or resolve.
    #[error("link '{url}': bad address '{addr}': {cause}")]
    Address {
        /// The URL.
        url: String,
        /// The `HOST:PORT` part.
        addr: String,
        /// What the resolver said.
        cause: io::Error,
    },
    /// `HOST:PORT` resolved to no address.
    #[error("link '{url}': address '{addr}' resolves to nothing")]
    NoAddress {
        /// The URL.
        url: String,
        /// The `HOST:PORT` part.
        addr: String,
    },
    /// `serial:` without a path or a baud.
    #[error("link '{url}': expected serial:PATH:BAUD")]
    SerialSyntax {
        /// The URL.
        url: String,
    },
    /// A baud that is not one of [`BAUDS`].
    #[error("link '{url}': baud '{baud}' is not a standard rate {BAUDS:?}")]
    Baud {
        /// The URL.
        url: String,
        /// The baud as written.
        baud: String,
    },
    /// An `udpin` socket did not bind its address.
    #[error("link '{url}': cannot bind {addr}: {cause}")]
    Bind {
        /// The URL.
        url: String,
        /// The address.
        addr: SocketAddr,
        /// What `bind(2)` said.
        cause: io::Error,
    },
    /// An `udpout` socket did not bind any local port.
    #[error("link '{url}': cannot bind a local port: {cause}")]
    BindLocal {
        /// The URL.
        url: String,
        /// What `bind(2)` said.
        cause: io::Error,
    },
    /// A `tcpin` socket did not listen.
    #[error("link '{url}': cannot listen on {addr}: {cause}")]
    Listen {
        /// The URL.
        url: String,
        /// The address.
        addr: SocketAddr,
        /// What `bind(2)`/`listen(2)` said.
        cause: io::Error,
    },
    /// A socket call on an open link failed (clone, local address, non-blocking mode).
    #[error("link '{url}': {cause}")]
    Socket {
        /// The URL.
        url: String,
        /// What failed.
        cause: io::Error,
    },
    /// The serial device did not open as a raw tty.
    #[error("link '{url}': {cause}")]
    Serial {
        /// The URL.
        url: String,
        /// What failed.
        cause: SerialError,
    },
    /// A link thread did not start.
    #[error("link '{url}': cannot start its {role}: {cause}")]
    Thread {
        /// The URL.
        url: String,
        /// Which thread (`receiver`, `listener`, `connector`).
        role: &'static str,
        /// What the OS said.
        cause: io::Error,
    },
}

impl LinkError {
    /// [`LinkError::Socket`] for `url`, as a `map_err` closure.
    pub(super) fn socket(url: &str) -> impl FnOnce(io::Error) -> LinkError + '_ {
        move |cause| LinkError::Socket {
            url: url.to_owned(),
            cause,
        }
    }

    /// [`LinkError::Thread`] for `url`'s `role` thread, as a `map_err` closure.
    pub(super) fn thread<'a>(
        url: &'a str,
        role: &'static str,
    ) -> impl FnOnce(io::Error) -> LinkError + 'a {
        move |cause| LinkError::Thread {
            url: url.to_owned(),
            role,
            cause,
        }
    }
}
