//! The SITL's links, in the `mavlink` crate's address forms: `udpout:HOST:PORT` (send to one
//! peer, hear its replies), `udpin:HOST:PORT` (bind, and talk to every peer that has been
//! heard, each at its own address), `tcpin:HOST:PORT` (listen; every client connected is a
//! peer), `tcpout:HOST:PORT` (connect, and reconnect when refused or dropped) and
//! `serial:PATH:BAUD` (a raw tty, reopened if it goes away). Threads per link feed one bounded
//! channel; stream links send only whole frames ([`skylane_model::transport::stream`]), so
//! the core decodes every [`Inbound`] alike.
//!
//! The bytes on the wire (termios, framing, peer tables, backoff) are the transport layer's,
//! `skylane_model::transport`, shared with the daemon; this folder holds the thread adapters
//! over it, the URL forms and the link errors ([`LinkError`]). What the SITL answers (its
//! reading of the firmware) is not here.
//!
//! May import: the model's `transport`, `std` and `mavlink` (the common dialect's CRC_EXTRA);
//! nothing else of the SITL.

mod error;
mod serial;
mod stream;
mod tcp;
mod udp;

use std::net::{SocketAddr, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

pub use error::LinkError;
pub use skylane_model::transport::peers::SERIAL_PEER;
pub use skylane_model::transport::serial::BAUDS;
use stream::Conns;
use udp::UdpLink;

/// A datagram, or whole frames from a stream, heard on link `link` from `from`.
#[derive(Debug, Clone)]
pub struct Inbound {
    /// Index of the link.
    pub link: usize,
    /// Sender's address ([`SERIAL_PEER`] on a serial line).
    pub from: SocketAddr,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// A parsed link URL.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkUrl {
    /// `udpin` (`inbound`) or `udpout`.
    Udp {
        /// Bind (`udpin`) rather than send.
        inbound: bool,
        /// The address bound or sent to.
        addr: SocketAddr,
    },
    /// `tcpin` (`inbound`) or `tcpout`.
    Tcp {
        /// Listen (`tcpin`) rather than connect.
        inbound: bool,
        /// The address listened on or connected to.
        addr: SocketAddr,
    },
    /// `serial:PATH:BAUD`.
    Serial {
        /// The device.
        path: String,
        /// One of [`BAUDS`].
        baud: u32,
    },
}

/// One link.
#[derive(Debug)]
pub struct Link {
    io: Io,
    local: Option<SocketAddr>,
    /// The URL it was made from.
    pub url: String,
}

/// The transport under a [`Link`].
#[derive(Debug)]
enum Io {
    Udp(UdpLink),
    Stream(Arc<Conns>),
}

/// Counters shared with the link threads.
#[derive(Debug, Default)]
pub struct LinkStats {
    /// Datagrams (or chunks of frames) dropped because the main loop fell behind, and frames
    /// a stream connection's full send queue dropped.
    pub overflow: AtomicU64,
    /// Stream links: losses of synchronisation (garbage skipped, a frame cut short).
    pub resyncs: AtomicU64,
}

/// Resolves `HOST:PORT` of `url`.
fn resolve(url: &str, rest: &str) -> Result<SocketAddr, LinkError> {
    rest.to_socket_addrs()
        .map_err(|cause| LinkError::Address {
            url: url.to_owned(),
            addr: rest.to_owned(),
            cause,
        })?
        .next()
        .ok_or_else(|| LinkError::NoAddress {
            url: url.to_owned(),
            addr: rest.to_owned(),
        })
}

/// Parses a link URL (resolving its host).
pub fn parse_url(url: &str) -> Result<LinkUrl, LinkError> {
    let (kind, rest) = url.split_once(':').ok_or_else(|| LinkError::Syntax {
        url: url.to_owned(),
    })?;
    Ok(match kind {
        "udpin" => LinkUrl::Udp {
            inbound: true,
            addr: resolve(url, rest)?,
        },
        "udpout" | "udp" => LinkUrl::Udp {
            inbound: false,
            addr: resolve(url, rest)?,
        },
        "tcpin" => LinkUrl::Tcp {
            inbound: true,
            addr: resolve(url, rest)?,
        },
        "tcpout" => LinkUrl::Tcp {
            inbound: false,
            addr: resolve(url, rest)?,
        },
        "serial" => {
            let (path, baud) = rest
                .rsplit_once(':')
                .filter(|(p, _)| !p.is_empty())
                .ok_or_else(|| LinkError::SerialSyntax {
                    url: url.to_owned(),
                })?;
            let baud = baud
                .parse::<u32>()
                .ok()
                .filter(|b| BAUDS.contains(b))
                .ok_or_else(|| LinkError::Baud {
                    url: url.to_owned(),
                    baud: baud.to_owned(),
                })?;
            LinkUrl::Serial {
                path: path.to_owned(),
                baud,
            }
        }
        other => {
            return Err(LinkError::Kind {
                url: url.to_owned(),
                kind: other.to_owned(),
            });
        }
    })
}

impl Link {
    /// Opens the link and starts its threads feeding `tx`.
    pub fn open(
        index: usize,
        url: &str,
        tx: SyncSender<Inbound>,
        stats: Arc<LinkStats>,
    ) -> Result<Link, LinkError> {
        let (io, local) = match parse_url(url)? {
            LinkUrl::Udp { inbound, addr } => {
                let udp = UdpLink::open(index, url, inbound, addr, tx, stats)?;
                let local = udp.local_addr();
                (Io::Udp(udp), local)
            }
            LinkUrl::Tcp { inbound, addr } => {
                let conns = Arc::new(Conns::default());
                let local = if inbound {
                    Some(tcp::listen(index, url, addr, conns.clone(), tx, stats)?)
                } else {
                    tcp::connect(index, url, addr, conns.clone(), tx, stats)?;
                    None
                };
                (Io::Stream(conns), local)
            }
            LinkUrl::Serial { path, baud } => {
                let first = serial::open(url, &path, baud)?;
                let conns = Arc::new(Conns::default());
                serial::start(index, url, path, baud, first, conns.clone(), tx, stats)?;
                (Io::Stream(conns), None)
            }
        };
        Ok(Link {
            io,
            local,
            url: url.to_string(),
        })
    }

    /// The local address (`udpin`, `udpout`, `tcpin`).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.local
    }

    /// Remembers `from` as a peer of an `udpin` link (at most 16, oldest forgotten); stream
    /// links know their peers.
    pub fn heard(&mut self, from: SocketAddr) {
        if let Io::Udp(u) = &mut self.io {
            u.heard(from);
        }
    }

    /// The peers telemetry goes to now.
    pub fn peers(&self) -> Vec<SocketAddr> {
        match &self.io {
            Io::Udp(u) => u.peers().to_vec(),
            Io::Stream(c) => c.peers(),
        }
    }

    /// Sends `bytes` to `to` (errors are counted by the caller, never fatal).
    pub fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        match &self.io {
            Io::Udp(u) => u.send_to(bytes, to),
            Io::Stream(c) => c.send_to(bytes, to),
        }
    }

    /// Sends `bytes` to every peer; returns how many refused them.
    pub fn broadcast(&self, bytes: &[u8]) -> u64 {
        match &self.io {
            Io::Udp(u) => u.peers().iter().filter(|&&p| !u.send_to(bytes, p)).count() as u64,
            Io::Stream(c) => c.broadcast(bytes),
        }
    }
}

impl Drop for Link {
    /// Ends the threads of a stream link (within a tick) when the SITL stops.
    fn drop(&mut self) {
        if let Io::Stream(c) = &self.io {
            c.closed.store(true, Ordering::Relaxed);
        }
    }
}

/// The bounded channel all receiver threads feed.
pub fn channel() -> (SyncSender<Inbound>, Receiver<Inbound>) {
    sync_channel(4096)
}

#[cfg(test)]
mod tests;
