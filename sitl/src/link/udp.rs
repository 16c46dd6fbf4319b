//! `udpout:HOST:PORT` (send to one peer, hear its replies) and `udpin:HOST:PORT` (bind, and
//! talk to every peer that has been heard, each at its own address, at most 16). A receiver
//! thread per link; a datagram holds whole frames and goes on as it came.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{SyncSender, TrySendError};

use super::{Inbound, LinkStats};

/// Peers an `udpin` link remembers (the oldest is forgotten first).
const MAX_PEERS: usize = 16;

/// One UDP link.
#[derive(Debug)]
pub(super) struct UdpLink {
    socket: UdpSocket,
    peers: Vec<SocketAddr>,
    fixed: bool,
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
    ) -> Result<UdpLink, String> {
        let socket = if inbound {
            UdpSocket::bind(addr).map_err(|e| format!("link '{url}': cannot bind {addr}: {e}"))?
        } else {
            let any: SocketAddr = if addr.is_ipv4() {
                ([0, 0, 0, 0], 0).into()
            } else {
                ([0u16; 8], 0).into()
            };
            UdpSocket::bind(any)
                .map_err(|e| format!("link '{url}': cannot bind a local port: {e}"))?
        };
        let reader = socket
            .try_clone()
            .map_err(|e| format!("link '{url}': {e}"))?;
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
            .map_err(|e| format!("link '{url}': cannot start its receiver: {e}"))?;
        Ok(UdpLink {
            socket,
            peers: if inbound { Vec::new() } else { vec![addr] },
            fixed: !inbound,
        })
    }

    /// The socket's local address.
    pub(super) fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Remembers `from` as a peer of an `udpin` link.
    pub(super) fn heard(&mut self, from: SocketAddr) {
        if self.fixed || self.peers.contains(&from) {
            return;
        }
        if self.peers.len() >= MAX_PEERS {
            self.peers.remove(0);
        }
        self.peers.push(from);
    }

    /// The peers.
    pub(super) fn peers(&self) -> &[SocketAddr] {
        &self.peers
    }

    /// Sends one datagram.
    pub(super) fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        self.socket.send_to(bytes, to).is_ok()
    }
}
