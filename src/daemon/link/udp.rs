//! `udpin:HOST:PORT` (bind; every peer heard is answered at its own address, at most 16) and
//! `udpout:HOST:PORT` (one fixed peer) over a plain tokio socket. A datagram holds whole
//! frames, so it is decoded as it comes: no framing.
//!
//! Owns only the tokio socket; the peer table and the bind address are the transport layer's
//! ([`UdpPeers`], [`udp_bind_addr`]), shared with the SITL.

use std::net::SocketAddr;
use std::sync::Mutex;

use skylane_model::transport::peers::{UdpPeers, udp_bind_addr};
use tokio::net::UdpSocket;

use super::LinkError;

/// One UDP link.
#[derive(Debug)]
pub(super) struct UdpLink {
    socket: UdpSocket,
    peers: Mutex<UdpPeers>,
}

impl UdpLink {
    /// Binds `peer` itself (`udpin`) or any port of its family (`udpout`, talking to `peer`).
    pub(super) async fn open(
        url: &str,
        peer: SocketAddr,
        inbound: bool,
    ) -> Result<Self, LinkError> {
        let bind = udp_bind_addr(peer, inbound);
        let socket = UdpSocket::bind(bind)
            .await
            .map_err(|cause| LinkError::Bind {
                url: url.to_owned(),
                addr: bind,
                cause,
            })?;
        Ok(UdpLink {
            socket,
            peers: Mutex::new(UdpPeers::new((!inbound).then_some(peer))),
        })
    }

    /// The socket's local address.
    pub(super) fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Remembers a peer of an `udpin` link.
    pub(super) fn heard(&self, from: SocketAddr) {
        if let Ok(mut p) = self.peers.lock() {
            p.heard(from);
        }
    }

    /// The fixed peer, or every peer heard.
    pub(super) fn peers(&self) -> Vec<SocketAddr> {
        let mut out = Vec::new();
        self.each_peer(|p| out.push(p));
        out
    }

    /// Calls `f` with the fixed peer, or every peer heard (allocates nothing).
    pub(super) fn each_peer(&self, f: impl FnMut(SocketAddr)) {
        if let Ok(p) = self.peers.lock() {
            p.as_slice().iter().copied().for_each(f);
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
