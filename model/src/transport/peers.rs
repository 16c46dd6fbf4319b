//! The peer tables of a link: [`Conns`], the open connections of a byte-stream link (TCP
//! clients, the one serial line), each with what sends to it; and [`UdpPeers`], the fixed peer
//! of `udpout` or the peers an `udpin` link has heard. Generic over the sender (a tokio or a
//! std channel), so that the daemon's tasks and the SITL's threads keep the same table.
//!
//! Invariants: a connection is a peer exactly from [`Conns::add`] to [`Conns::remove`]; a reply
//! goes to the newest connection from that address; a poisoned lock reads as an empty table,
//! never a panic. Imports only `std`.

use std::net::SocketAddr;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Peers an `udpin` link remembers (the oldest is forgotten first).
pub const MAX_UDP_PEERS: usize = 16;
/// Clients a `tcpin` link serves at once; one more is closed at once.
pub const MAX_CLIENTS: usize = 16;
/// The address a serial link's one peer goes by (in replies, the autopilot's address).
pub const SERIAL_PEER: SocketAddr = SocketAddr::V4(std::net::SocketAddrV4::new(
    std::net::Ipv4Addr::UNSPECIFIED,
    0,
));

/// One open connection: its id, its peer and what queues bytes for it.
#[derive(Debug)]
struct Conn<S> {
    id: u64,
    peer: SocketAddr,
    out: S,
}

/// The open connections of one stream link, `S` being a connection's send queue.
#[derive(Debug)]
pub struct Conns<S> {
    list: Mutex<Vec<Conn<S>>>,
    next_id: AtomicU64,
}

impl<S> Default for Conns<S> {
    fn default() -> Self {
        Conns {
            list: Mutex::new(Vec::new()),
            next_id: AtomicU64::new(0),
        }
    }
}

impl<S: Clone> Conns<S> {
    /// Adds a connection to `peer` sending through `out`; returns its id.
    pub fn add(&self, peer: SocketAddr, out: S) -> u64 {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut l) = self.list.lock() {
            l.push(Conn { id, peer, out });
        }
        id
    }

    /// Drops connection `id`: its address is no longer a peer.
    pub fn remove(&self, id: u64) {
        if let Ok(mut l) = self.list.lock() {
            l.retain(|c| c.id != id);
        }
    }

    /// Whether connection `id` is still open.
    pub fn is_open(&self, id: u64) -> bool {
        self.list
            .lock()
            .map(|l| l.iter().any(|c| c.id == id))
            .unwrap_or(false)
    }

    /// How many connections are open.
    pub fn len(&self) -> usize {
        self.list.lock().map(|l| l.len()).unwrap_or(0)
    }

    /// Whether no connection is open.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The peers connected now.
    pub fn peers(&self) -> Vec<SocketAddr> {
        let mut out = Vec::new();
        self.each_peer(|p| out.push(p));
        out
    }

    /// Calls `f` with each peer connected now (allocates nothing).
    pub fn each_peer(&self, f: impl FnMut(SocketAddr)) {
        if let Ok(l) = self.list.lock() {
            l.iter().map(|c| c.peer).for_each(f);
        }
    }

    /// The send queue of the newest connection to `to`, if there is one.
    pub fn sender_to(&self, to: SocketAddr) -> Option<S> {
        let l = self.list.lock().ok()?;
        l.iter().rev().find(|c| c.peer == to).map(|c| c.out.clone())
    }

    /// Calls `f` with the send queue of every connection (under the table's lock: `f` must
    /// not block).
    pub fn each_sender(&self, f: impl FnMut(&S)) {
        if let Ok(l) = self.list.lock() {
            l.iter().map(|c| &c.out).for_each(f);
        }
    }
}

/// The peers of one UDP link.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UdpPeers {
    list: Vec<SocketAddr>,
    fixed: bool,
}

impl UdpPeers {
    /// `udpout`: the one peer `to`, always. `udpin` (`None`): the peers heard, none yet.
    pub fn new(fixed: Option<SocketAddr>) -> UdpPeers {
        UdpPeers {
            list: fixed.into_iter().collect(),
            fixed: fixed.is_some(),
        }
    }

    /// Remembers `from` as a peer of an `udpin` link (at most [`MAX_UDP_PEERS`], the oldest
    /// forgotten); nothing on `udpout`.
    pub fn heard(&mut self, from: SocketAddr) {
        if self.fixed || self.list.contains(&from) {
            return;
        }
        if self.list.len() >= MAX_UDP_PEERS {
            self.list.remove(0);
        }
        self.list.push(from);
    }

    /// The fixed peer, or every peer heard, oldest first.
    pub fn as_slice(&self) -> &[SocketAddr] {
        &self.list
    }
}

/// The address a UDP link binds: `peer` itself for `udpin` (`inbound`), any port of the
/// peer's family for `udpout`.
pub fn udp_bind_addr(peer: SocketAddr, inbound: bool) -> SocketAddr {
    if inbound {
        peer
    } else if peer.is_ipv4() {
        ([0, 0, 0, 0], 0).into()
    } else {
        ([0u16; 8], 0).into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(port: u16) -> SocketAddr {
        ([10, 0, 0, 1], port).into()
    }

    #[test]
    fn a_connection_is_a_peer_until_removed_and_replies_go_to_the_newest() {
        let conns = Conns::<&str>::default();
        let a = conns.add(at(1), "first");
        let b = conns.add(at(1), "second");
        conns.add(at(2), "other");
        assert_eq!((conns.len(), conns.peers()), (3, vec![at(1), at(1), at(2)]));
        assert_eq!(conns.sender_to(at(1)), Some("second"));
        conns.remove(b);
        assert_eq!(conns.sender_to(at(1)), Some("first"));
        assert!(conns.is_open(a) && !conns.is_open(b));
        let mut all = Vec::new();
        conns.each_sender(|s| all.push(*s));
        assert_eq!(all, ["first", "other"]);
        conns.remove(a);
        assert_eq!(conns.sender_to(at(1)), None);
    }

    #[test]
    fn udpin_remembers_sixteen_peers_and_udpout_only_its_own() {
        let mut heard = UdpPeers::new(None);
        for p in 0..20 {
            heard.heard(at(p));
            heard.heard(at(p));
        }
        let want: Vec<_> = (4..20).map(at).collect();
        assert_eq!(heard.as_slice(), &want[..], "the oldest forgotten first");
        let mut fixed = UdpPeers::new(Some(at(14550)));
        fixed.heard(at(1));
        assert_eq!(fixed.as_slice(), &[at(14550)]);
    }

    #[test]
    fn udpout_binds_any_port_of_the_peers_family() {
        let v6: SocketAddr = "[::1]:14550".parse().unwrap();
        assert_eq!(udp_bind_addr(at(5), true), at(5));
        assert_eq!(udp_bind_addr(at(5), false), "0.0.0.0:0".parse().unwrap());
        assert_eq!(udp_bind_addr(v6, false), "[::]:0".parse().unwrap());
    }
}
