//! MAVLink 2 links for the daemon, one type over every transport of [`LinkAddr`]:
//! `udpin`/`udpout` ([`udp`]), `tcpin`/`tcpout` ([`tcp`]) and `serial` ([`serial`]). The
//! `mavlink` crate's own connections are not used: its `udpin` answers only the last peer
//! (which would send setpoints to a ground station), and its TCP and serial connections are
//! blocking and neither reconnect nor tell which client a frame came from. So the daemon keeps
//! its own per-peer addressing over tokio: a UDP datagram holds whole frames; a byte stream is
//! cut into frames by [`skylane_model::transport::stream::Cutter`], one per connection
//! ([`stream`]). Every link hands the router the same thing: bytes of whole frames and the
//! peer they came from (a TCP client's address; [`SERIAL_PEER`] on a serial line), so that a
//! reply (`Dest::Peer`) goes back the way the command came. The addresses come parsed from the
//! config; their host names are resolved only here, when a link opens.
//!
//! The bytes on the wire (termios, framing, peer tables, backoff) are the transport layer's,
//! `skylane_model::transport`, shared with the SITL; this folder holds the tokio adapters over
//! it, the MAVLink codec of the ardupilotmega dialect and the link errors ([`LinkError`]).
//!
//! May import: the model's `transport`, tokio, `mavlink`, the config's [`LinkAddr`] and the
//! daemon's signing ([`Auth`]); nothing else of the daemon.

mod error;
mod serial;
mod stream;
mod tcp;
mod udp;

use std::net::SocketAddr;
use std::sync::Arc;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{
    MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message,
};
use tokio::task::JoinSet;
use tokio_util::sync::CancellationToken;

use super::signing::Auth;
use crate::config::{Direction, LinkAddr, Transport};
pub use error::LinkError;
pub use skylane_model::transport::mission_item::{MISSION_ITEM_INT_ID, RawMissionItem};
pub use skylane_model::transport::peers::SERIAL_PEER;
use stream::Streams;
use udp::UdpLink;

/// One open link.
#[derive(Debug)]
pub struct Link {
    io: Io,
    local: Option<SocketAddr>,
}

/// The transport under a [`Link`].
#[derive(Debug)]
enum Io {
    /// `udpin` / `udpout`.
    Udp(UdpLink),
    /// `tcpin` / `tcpout` / `serial`: connections served by tasks in the daemon's set.
    Stream(Arc<Streams>),
}

/// What one receive gave: `len` bytes of the buffer, from `from`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Received {
    /// Bytes written to the buffer (whole frames on a stream link; one datagram on UDP).
    pub len: usize,
    /// The peer they came from.
    pub from: SocketAddr,
    /// Stream links: losses of synchronisation (garbage skipped, a frame cut short), to be
    /// counted as bad frames.
    pub resyncs: u64,
}

/// Resolves `host:port` (an error names the URL).
async fn resolve(url: &str, host: &str, port: u16) -> Result<SocketAddr, LinkError> {
    tokio::net::lookup_host((host, port))
        .await
        .map_err(|cause| LinkError::Resolve {
            url: url.to_owned(),
            host: host.to_owned(),
            cause,
        })?
        .next()
        .ok_or_else(|| LinkError::NoAddress {
            url: url.to_owned(),
            host: host.to_owned(),
        })
}

impl Link {
    /// Opens `addr`: resolves its host (the only place a link name is looked up, so a name
    /// that does not resolve fails here, naming the URL), then binds (`udpin`), binds any port
    /// of the peer's family (`udpout`), listens (`tcpin`) or opens the device (`serial`).
    /// `tcpout` only starts connecting: a server that is not up yet is tried again and again.
    /// The tasks serving a stream link go into `tasks` and end with `cancel`.
    pub async fn open(
        addr: &LinkAddr,
        tasks: &mut JoinSet<()>,
        cancel: &CancellationToken,
    ) -> Result<Link, LinkError> {
        let url = addr.to_string();
        match addr {
            LinkAddr::Net {
                transport: Transport::Udp,
                direction,
                host,
                port,
            } => {
                let peer = resolve(&url, host, *port).await?;
                let udp = UdpLink::open(&url, peer, *direction == Direction::Inbound).await?;
                Ok(Link {
                    local: udp.local_addr(),
                    io: Io::Udp(udp),
                })
            }
            LinkAddr::Net {
                transport: Transport::Tcp,
                direction,
                host,
                port,
            } => {
                let at = resolve(&url, host, *port).await?;
                let streams = Streams::new();
                let local = match direction {
                    Direction::Inbound => {
                        let listener = tcp::listen(&url, at).await?;
                        let local = listener.local_addr().ok();
                        let s = streams.clone();
                        tasks.spawn(tcp::accept(url, listener, s, cancel.clone()));
                        local
                    }
                    Direction::Outbound => {
                        let s = streams.clone();
                        tasks.spawn(tcp::connect(url, at, s, cancel.clone()));
                        None
                    }
                };
                Ok(Link {
                    io: Io::Stream(streams),
                    local,
                })
            }
            LinkAddr::Serial { path, baud } => {
                let tty = serial::open(&url, path, *baud)?;
                let streams = Streams::new();
                let s = streams.clone();
                let (path, baud) = (path.clone(), *baud);
                tasks.spawn(serial::run(url, path, baud, tty, s, cancel.clone()));
                Ok(Link {
                    io: Io::Stream(streams),
                    local: None,
                })
            }
        }
    }

    /// The local address (`udpin`, `udpout`, `tcpin`), to tell a test peer where we listen.
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.local
    }

    /// Remembers a peer of an `udpin` link (at most 16); stream links know theirs.
    pub fn heard(&self, from: SocketAddr) {
        if let Io::Udp(u) = &self.io {
            u.heard(from);
        }
    }

    /// Every peer to send broadcast messages to: the `udpout` peer, the `udpin` peers heard,
    /// the TCP connections open, the serial device while it is open.
    pub fn peers(&self) -> Vec<SocketAddr> {
        match &self.io {
            Io::Udp(u) => u.peers(),
            Io::Stream(s) => s.peers(),
        }
    }

    /// Calls `f` with each of [`Link::peers`] without collecting them (allocates nothing).
    pub fn each_peer(&self, f: impl FnMut(SocketAddr)) {
        match &self.io {
            Io::Udp(u) => u.each_peer(f),
            Io::Stream(s) => s.each_peer(f),
        }
    }

    /// Waits for the next datagram or chunk of whole frames, written to `buf`.
    pub async fn recv(&self, buf: &mut [u8]) -> std::io::Result<Received> {
        match &self.io {
            Io::Udp(u) => {
                let (len, from) = u.recv(buf).await?;
                Ok(Received {
                    len,
                    from,
                    resyncs: 0,
                })
            }
            Io::Stream(s) => {
                let (len, from, resyncs) = s.recv(buf).await;
                Ok(Received { len, from, resyncs })
            }
        }
    }

    /// Sends one frame to `to`; false if it could not go (a socket error, no such connection,
    /// a connection's queue full).
    pub async fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        match &self.io {
            Io::Udp(u) => u.send_to(bytes, to).await,
            Io::Stream(s) => s.send_to(bytes, to),
        }
    }
}

/// What one datagram held.
#[derive(Debug, Default, Clone, Copy)]
pub struct Decoded {
    /// MAVLink 1 frames refused.
    pub mavlink1: u64,
    /// Frames that did not decode.
    pub bad: u64,
    /// MISSION_ITEM_INTs the dialect could not decode, kept by their numbers.
    pub raw_items: u64,
}

/// What a datagram held besides the messages the dialect decodes.
#[derive(Debug, Default)]
pub struct Undecoded {
    /// MISSION_ITEM_INTs of a command or frame the dialect does not know ([`RawMissionItem`]),
    /// each with its header and what the check said of its frame.
    pub items: Vec<(MavHeader, RawMissionItem, Auth)>,
}

/// Decodes the MAVLink 2 messages of a datagram into `out`.
pub fn decode(datagram: &[u8], out: &mut Vec<(MavHeader, MavMessage)>) -> Decoded {
    let mut all = Vec::new();
    let d = decode_with(
        datagram,
        |_| Auth::Unsigned,
        &mut all,
        &mut Undecoded::default(),
    );
    out.extend(all.into_iter().map(|(h, m, _)| (h, m)));
    d
}

/// Decodes the MAVLink 2 messages of a datagram into `out`, each with what `check` says of
/// its whole frame (the signature); a MISSION_ITEM_INT the dialect cannot decode goes to
/// `undecoded` with its numbers (counted in `raw_items`, not `bad`).
pub fn decode_with(
    datagram: &[u8],
    mut check: impl FnMut(&[u8]) -> Auth,
    out: &mut Vec<(MavHeader, MavMessage, Auth)>,
    undecoded: &mut Undecoded,
) -> Decoded {
    let mut d = Decoded::default();
    let mut reader = MavlinkReader::new(datagram);
    loop {
        match reader.read_any_raw_message::<MavMessage>() {
            Ok(MAVLinkMessageRaw::V1(_)) => d.mavlink1 += 1,
            Ok(MAVLinkMessageRaw::V2(raw)) => {
                let header = MavHeader {
                    system_id: raw.system_id(),
                    component_id: raw.component_id(),
                    sequence: raw.sequence(),
                };
                match MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload()) {
                    Ok(msg) => out.push((header, msg, check(raw.raw_bytes()))),
                    Err(_) if raw.message_id() == MISSION_ITEM_INT_ID => {
                        match RawMissionItem::parse(raw.payload()) {
                            Some(item) => {
                                d.raw_items += 1;
                                let auth = check(raw.raw_bytes());
                                undecoded.items.push((header, item, auth));
                            }
                            None => d.bad += 1,
                        }
                    }
                    Err(_) => d.bad += 1,
                }
            }
            Err(MessageReadError::Io(_)) => break,
            Err(_) => d.bad += 1,
        }
    }
    d
}

/// One MAVLink 2 frame.
pub fn encode(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut out = Vec::new();
    encode_into(header, msg, &mut out);
    out
}

/// [`encode`] into `out` (cleared first), which keeps its capacity: no allocation once it
/// has held the largest frame.
pub fn encode_into(header: MavHeader, msg: &MavMessage, out: &mut Vec<u8>) {
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.serialize_message(header, msg);
    out.clear();
    out.extend_from_slice(raw.raw_bytes());
}

#[cfg(test)]
mod tests;
