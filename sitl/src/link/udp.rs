//! `udpout:HOST:PORT` (send to one peer, hear its replies) and `udpin:HOST:PORT` (bind, and
//! talk to every peer that has been heard, each at its own address, at most 16). A receiver
//! thread per link; a datagram holds whole frames and goes on as it came.
//!
//! Owns only the socket and its receiver thread; the peer table and the bind address are the
//! transport layer's ([`UdpPeers`], [`udp_bind_addr`]), shared with the daemon.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{SyncSender, TrySendError};

use skylane_model::transport::peers::{UdpPeers, udp_bind_addr};

use super::{Inbound, LinkError, LinkStats};

/// One UDP link.
#[derive(Debug)]
pub(super) struct UdpLink {
    socket: UdpSocket,
    peers: UdpPeers,
}

impl UdpLink {
    /// Binds (`inbound`: `addr` itself; else any port, talking to `addr`) and starts the
    /// receiver thread feeding `tx`.
    pub(super) fn open(
        index: usize,
        url: &str,
        inbound: bool,
        addr: SocketAddr,
        tx: SyncSender<Inbound>,
        stats: Arc<LinkStats>,
    ) -> Result<UdpLink, LinkError> {
        let socket = UdpSocket::bind(udp_bind_addr(addr, inbound)).map_err(|cause| {
            let url = url.to_owned();
            if inbound {
                LinkError::Bind { url, addr, cause }
            } else {
                LinkError::BindLocal { url, cause }
            }
        })?;
        let reader = socket.try_clone().map_err(LinkError::socket(url))?;
        std::thread::Builder::new()
            .name(format!("sitl-rx-{index}"))
            .spawn(move || {
                let mut buf = vec![0u8; 65536];
                while let Ok((n, from)) = reader.recv_from(&mut buf) {
                    let pkt = Inbound {
                        link: index,
                        from,
                        bytes: buf[..n].to_vec(),
                    };
                    match tx.try_send(pkt) {
                        Ok(()) => {}
                        Err(TrySendError::Full(_)) => {
                            stats.overflow.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(TrySendError::Disconnected(_)) => break,
                    }
                }
            })
            .map_err(LinkError::thread(url, "receiver"))?;
        Ok(UdpLink {
            socket,
            peers: UdpPeers::new((!inbound).then_some(addr)),
        })
    }

    /// The socket's local address.
    pub(super) fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Remembers `from` as a peer of an `udpin` link.
    pub(super) fn heard(&mut self, from: SocketAddr) {
        self.peers.heard(from);
    }

    /// The peers.
    pub(super) fn peers(&self) -> &[SocketAddr] {
        self.peers.as_slice()
    }

    /// Sends one datagram.
    pub(super) fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        self.socket.send_to(bytes, to).is_ok()
    }
}
