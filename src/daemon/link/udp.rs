//! `udpin:HOST:PORT` (bind; every peer heard is answered at its own address, at most 16) and
//! `udpout:HOST:PORT` (one fixed peer) over a plain tokio socket. A datagram holds whole
//! frames, so it is decoded as it comes: no framing.

use std::net::SocketAddr;
use std::sync::Mutex;

use tokio::net::UdpSocket;

/// Peers an `udpin` link remembers (the oldest is forgotten first).
const MAX_PEERS: usize = 16;

/// One UDP link.
#[derive(Debug)]
pub(super) struct UdpLink {
    socket: UdpSocket,
    fixed: Option<SocketAddr>,
    peers: Mutex<Vec<SocketAddr>>,
}

impl UdpLink {
    /// Binds `peer` itself (`udpin`) or any port of its family (`udpout`, talking to `peer`).
    pub(super) async fn open(url: &str, peer: SocketAddr, inbound: bool) -> Result<Self, String> {
        let bind: SocketAddr = if inbound {
            peer
        } else if peer.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            ([0u16; 8], 0).into()
        };
        let socket = UdpSocket::bind(bind)
            .await
            .map_err(|e| format!("'{url}': cannot bind {bind}: {e}"))?;
        Ok(UdpLink {
            socket,
            fixed: (!inbound).then_some(peer),
            peers: Mutex::new(Vec::new()),
        })
    }

    /// The socket's local address.
    pub(super) fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Remembers a peer of an `udpin` link.
    pub(super) fn heard(&self, from: SocketAddr) {
        if self.fixed.is_some() {
            return;
        }
        if let Ok(mut p) = self.peers.lock() {
            if !p.contains(&from) {
                if p.len() >= MAX_PEERS {
                    p.remove(0);
                }
                p.push(from);
            }
        }
    }

    /// The fixed peer, or every peer heard.
    pub(super) fn peers(&self) -> Vec<SocketAddr> {
        let mut out = Vec::new();
        self.each_peer(|p| out.push(p));
        out
    }

    /// Calls `f` with the fixed peer, or every peer heard (allocates nothing).
    pub(super) fn each_peer(&self, mut f: impl FnMut(SocketAddr)) {
        match self.fixed {
            Some(a) => f(a),
            None => {
                if let Ok(p) = self.peers.lock() {
                    p.iter().copied().for_each(f);
                }
            }
        }
    }

    /// One datagram into `buf`.
    pub(super) async fn recv(&self, buf: &mut [u8]) -> std::io::Result<(usize, SocketAddr)> {
        self.socket.recv_from(buf).await
    }

    /// Sends one datagram; false if the socket refused it.
    pub(super) async fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        self.socket.send_to(bytes, to).await.is_ok()
    }
}
