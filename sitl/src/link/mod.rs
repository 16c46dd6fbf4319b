//! UDP links in the `mavlink` crate's address forms: `udpout:HOST:PORT` (send to one peer,
//! hear its replies) and `udpin:HOST:PORT` (bind, and talk to every peer that has been heard,
//! each at its own address). A receiver thread per link feeds one bounded channel.

use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};

/// A datagram heard on link `link` from `from`.
#[derive(Debug, Clone)]
pub struct Inbound {
    /// Index of the link.
    pub link: usize,
    /// Sender's address.
    pub from: SocketAddr,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// One UDP link.
#[derive(Debug)]
pub struct Link {
    socket: UdpSocket,
    /// Peers to send telemetry to.
    pub peers: Vec<SocketAddr>,
    fixed: bool,
    /// The URL it was made from.
    pub url: String,
}

/// Counters shared with the receiver threads.
#[derive(Debug, Default)]
pub struct LinkStats {
    /// Datagrams dropped because the main loop fell behind.
    pub overflow: AtomicU64,
}

/// Parses a link URL into (bind or peer) address and direction.
pub fn parse_url(url: &str) -> Result<(bool, SocketAddr), String> {
    let (kind, rest) = url
        .split_once(':')
        .ok_or_else(|| format!("link '{url}': expected udpin:HOST:PORT or udpout:HOST:PORT"))?;
    let inbound = match kind {
        "udpin" => true,
        "udpout" | "udp" => false,
        other => {
            return Err(format!(
                "link '{url}': unsupported kind '{other}' (the SITL speaks udpin and udpout)"
            ));
        }
    };
    let addr = rest
        .to_socket_addrs()
        .map_err(|e| format!("link '{url}': bad address '{rest}': {e}"))?
        .next()
        .ok_or_else(|| format!("link '{url}': address '{rest}' resolves to nothing"))?;
    Ok((inbound, addr))
}

impl Link {
    /// Opens the link and starts its receiver thread feeding `tx`.
    pub fn open(
        index: usize,
        url: &str,
        tx: SyncSender<Inbound>,
        stats: Arc<LinkStats>,
    ) -> Result<Link, String> {
        let (inbound, addr) = parse_url(url)?;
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
        let peers = if inbound { Vec::new() } else { vec![addr] };
        Ok(Link {
            socket,
            peers,
            fixed: !inbound,
            url: url.to_string(),
        })
    }

    /// Remembers `from` as a peer of an `udpin` link (at most 16, oldest forgotten).
    pub fn heard(&mut self, from: SocketAddr) {
        if self.fixed || self.peers.contains(&from) {
            return;
        }
        if self.peers.len() >= 16 {
            self.peers.remove(0);
        }
        self.peers.push(from);
    }

    /// Sends `bytes` to `to` (errors are counted by the caller, never fatal).
    pub fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        self.socket.send_to(bytes, to).is_ok()
    }
}

/// The bounded channel all receiver threads feed.
pub fn channel() -> (SyncSender<Inbound>, Receiver<Inbound>) {
    sync_channel(4096)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_address_forms() {
        assert_eq!(
            parse_url("udpin:127.0.0.1:14540").unwrap(),
            (true, "127.0.0.1:14540".parse().unwrap())
        );
        assert!(!parse_url("udpout:127.0.0.1:14550").unwrap().0);
        assert!(
            parse_url("tcpin:1.2.3.4:5")
                .unwrap_err()
                .contains("unsupported")
        );
        assert!(parse_url("udpin").unwrap_err().contains("expected"));
        assert!(
            parse_url("udpin:nonsense")
                .unwrap_err()
                .contains("bad address")
        );
    }
}
