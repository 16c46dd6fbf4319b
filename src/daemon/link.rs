//! MAVLink 2 over UDP for the daemon: `udpin:HOST:PORT` (bind; every peer heard is answered at
//! its own address) and `udpout:HOST:PORT` (one fixed peer). The `mavlink` crate's own `udpin`
//! answers only the last peer, which would send setpoints to a ground station; so the daemon
//! keeps its own per-peer addressing over plain tokio sockets. The addresses come parsed from
//! the config ([`LinkAddr`]); their host names are resolved only here, when a link opens.

use std::net::SocketAddr;
use std::sync::Mutex;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{
    MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message,
};
use tokio::net::UdpSocket;

use super::signing::Auth;
use crate::config::{Direction, LinkAddr};

/// One open link.
#[derive(Debug)]
pub struct Link {
    /// The socket.
    pub socket: UdpSocket,
    fixed: Option<SocketAddr>,
    peers: Mutex<Vec<SocketAddr>>,
}

impl Link {
    /// Opens `addr`: resolves its host (the only place a link name is looked up, so a name
    /// that does not resolve fails here, naming the URL), then binds (`udpin`) or binds any
    /// port of the peer's family (`udpout`).
    pub async fn open(addr: &LinkAddr) -> Result<Link, String> {
        let inbound = addr.direction == Direction::Inbound;
        let peer = tokio::net::lookup_host((addr.host.as_str(), addr.port))
            .await
            .map_err(|e| format!("'{addr}': cannot resolve '{}': {e}", addr.host))?
            .next()
            .ok_or_else(|| format!("'{addr}': '{}' resolves to nothing", addr.host))?;
        let bind: SocketAddr = if inbound {
            peer
        } else if peer.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            ([0u16; 8], 0).into()
        };
        let socket = UdpSocket::bind(bind)
            .await
            .map_err(|e| format!("'{addr}': cannot bind {bind}: {e}"))?;
        Ok(Link {
            socket,
            fixed: (!inbound).then_some(peer),
            peers: Mutex::new(Vec::new()),
        })
    }

    /// The local address (to tell a test peer where we listen).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Remembers a peer of an `udpin` link (at most 16).
    pub fn heard(&self, from: SocketAddr) {
        if self.fixed.is_some() {
            return;
        }
        if let Ok(mut p) = self.peers.lock() {
            if !p.contains(&from) {
                if p.len() >= 16 {
                    p.remove(0);
                }
                p.push(from);
            }
        }
    }

    /// Every peer to send broadcast messages to.
    pub fn peers(&self) -> Vec<SocketAddr> {
        match self.fixed {
            Some(a) => vec![a],
            None => self.peers.lock().map(|p| p.clone()).unwrap_or_default(),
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
}

/// Decodes the MAVLink 2 messages of a datagram into `out`.
pub fn decode(datagram: &[u8], out: &mut Vec<(MavHeader, MavMessage)>) -> Decoded {
    let mut all = Vec::new();
    let d = decode_with(datagram, |_| Auth::Unsigned, &mut all);
    out.extend(all.into_iter().map(|(h, m, _)| (h, m)));
    d
}

/// Decodes the MAVLink 2 messages of a datagram into `out`, each with what `check` says of
/// its whole frame (the signature).
pub fn decode_with(
    datagram: &[u8],
    mut check: impl FnMut(&[u8]) -> Auth,
    out: &mut Vec<(MavHeader, MavMessage, Auth)>,
) -> Decoded {
    let mut d = Decoded::default();
    let mut reader = MavlinkReader::new(datagram);
    loop {
        match reader.read_any_raw_message::<MavMessage>() {
            Ok(MAVLinkMessageRaw::V1(_)) => d.mavlink1 += 1,
            Ok(MAVLinkMessageRaw::V2(raw)) => {
                match MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload()) {
                    Ok(msg) => out.push((
                        MavHeader {
                            system_id: raw.system_id(),
                            component_id: raw.component_id(),
                            sequence: raw.sequence(),
                        },
                        msg,
                        check(raw.raw_bytes()),
                    )),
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
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.serialize_message(header, msg);
    raw.raw_bytes().to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn opens_an_inbound_link_and_names_the_url_when_a_host_does_not_resolve() {
        let link = Link::open(&"udpin:127.0.0.1:0".parse().unwrap())
            .await
            .unwrap();
        assert!(link.local_addr().unwrap().port() > 0);
        assert!(link.peers().is_empty());
        let out = Link::open(&"udpout:127.0.0.1:14550".parse().unwrap())
            .await
            .unwrap();
        assert_eq!(out.peers(), vec![SocketAddr::from(([127, 0, 0, 1], 14550))]);
        // `.invalid` never resolves (RFC 6761), with or without a network.
        let e = Link::open(&"udpout:no-such-host.invalid:14550".parse().unwrap())
            .await
            .unwrap_err();
        assert!(
            e.contains("'udpout:no-such-host.invalid:14550'") && e.contains("resolve"),
            "{e}"
        );
    }

    #[test]
    fn ardupilots_own_messages_decode_and_a_mavlink1_frame_is_counted() {
        use mavlink::dialects::ardupilotmega::{EKF_STATUS_REPORT_DATA, HEARTBEAT_DATA};
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let mut datagram = encode(
            h,
            &MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA::default()),
        );
        datagram.extend(encode(h, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())));
        let mut v1 = Vec::new();
        let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        mavlink::write_v1_msg(&mut v1, h, &msg).unwrap();
        datagram.extend(v1);
        let mut out = Vec::new();
        let d = decode_with(&datagram, |_| Auth::Unsigned, &mut out);
        assert_eq!((out.len(), d.bad, d.mavlink1), (2, 0, 1), "{out:?}");
        assert!(matches!(out[0].1, MavMessage::EKF_STATUS_REPORT(_)));
    }
}
