//! What the daemon's byte-stream links (TCP, serial) share: the open connections of a link
//! (the transport layer's [`Conns`]), each with its own receive buffer ([`Cutter`]) and its
//! own bounded send queue, and one bounded channel of complete frames to the link's receive
//! task.
//!
//! Invariants: a connection's frames reach the router whole and in order; a slow or dead
//! connection never blocks the send task (its queue is tried, a full one refuses the frame,
//! which the caller counts) nor any other connection; a connection that ends (end of stream,
//! a read or write error, shutdown) is dropped from the link at once, so its address is no
//! longer a peer.
//!
//! Owns only the tokio tasks and queues; imports the transport layer, tokio and `mavlink`
//! (the dialect's CRC_EXTRA).

use std::net::SocketAddr;
use std::sync::Arc;

use mavlink::Message;
use mavlink::dialects::ardupilotmega::MavMessage;
use skylane_model::transport::peers::Conns;
use skylane_model::transport::stream::Cutter;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;

/// Frames queued for one connection before it refuses more (about a second of telemetry
/// requests and setpoints).
const SEND_QUEUE: usize = 64;
/// Chunks of frames queued for the receive task, per link.
const RECV_QUEUE: usize = 256;

/// Complete frames cut from one read of one connection.
#[derive(Debug)]
pub(super) struct Chunk {
    /// The connection's peer.
    pub(super) from: SocketAddr,
    /// Whole frames, back to back.
    pub(super) frames: Vec<u8>,
    /// Losses of synchronisation (garbage runs, frames cut short), counted as bad frames.
    pub(super) resyncs: u64,
}

/// The connections of one stream link.
#[derive(Debug)]
pub(super) struct Streams {
    conns: Conns<mpsc::Sender<Arc<[u8]>>>,
    tx: mpsc::Sender<Chunk>,
    rx: tokio::sync::Mutex<mpsc::Receiver<Chunk>>,
}

impl Streams {
    /// A link with no connection yet.
    pub(super) fn new() -> Arc<Streams> {
        let (tx, rx) = mpsc::channel(RECV_QUEUE);
        Arc::new(Streams {
            conns: Conns::default(),
            tx,
            rx: tokio::sync::Mutex::new(rx),
        })
    }

    /// The peers connected now.
    pub(super) fn peers(&self) -> Vec<SocketAddr> {
        self.conns.peers()
    }

    /// Calls `f` with each peer connected now (allocates nothing).
    pub(super) fn each_peer(&self, f: impl FnMut(SocketAddr)) {
        self.conns.each_peer(f);
    }

    /// How many connections are open.
    pub(super) fn len(&self) -> usize {
        self.conns.len()
    }

    /// Queues `bytes` for the newest connection to `to`; false if there is none or its queue
    /// is full.
    pub(super) fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        let out = self.conns.sender_to(to);
        out.is_some_and(|o| o.try_send(Arc::from(bytes)).is_ok())
    }

    /// The next chunk of frames from any connection, copied into `buf` (cut to its length,
    /// which a chunk never exceeds with the router's buffer); waits until there is one.
    pub(super) async fn recv(&self, buf: &mut [u8]) -> (usize, SocketAddr, u64) {
        let chunk = self.rx.lock().await.recv().await;
        // `self` holds a sender, so the channel never closes while the link exists.
        let Some(c) = chunk else {
            return std::future::pending().await;
        };
        let n = c.frames.len().min(buf.len());
        buf[..n].copy_from_slice(&c.frames[..n]);
        (n, c.from, c.resyncs)
    }

    /// Serves one connection until it ends or `cancel`: its frames to the receive task, its
    /// queue to the writer. The connection is a peer of the link for exactly that long.
    pub(super) async fn serve<R, W>(
        &self,
        peer: SocketAddr,
        mut reader: R,
        mut writer: W,
        cancel: &CancellationToken,
    ) where
        R: AsyncRead + Unpin,
        W: AsyncWrite + Unpin,
    {
        let (out, mut queue) = mpsc::channel::<Arc<[u8]>>(SEND_QUEUE);
        let id = self.conns.add(peer, out);
        let read = async {
            let mut cutter = Cutter::new(MavMessage::extra_crc);
            loop {
                let n = match reader.read(cutter.buf()).await {
                    Ok(0) | Err(_) => break,
                    Ok(n) => n,
                };
                let cut = cutter.cut(n);
                if cut.count + cut.resyncs > 0 {
                    let chunk = Chunk {
                        from: peer,
                        frames: cut.frames,
                        resyncs: cut.resyncs,
                    };
                    if self.tx.send(chunk).await.is_err() {
                        return;
                    }
                }
            }
            if cutter.cut_short() {
                // The stream ended inside a frame: one bad frame.
                let cut = Chunk {
                    from: peer,
                    frames: Vec::new(),
                    resyncs: 1,
                };
                let _ = self.tx.send(cut).await;
            }
        };
        let write = async {
            while let Some(frame) = queue.recv().await {
                if writer.write_all(&frame).await.is_err() {
                    break;
                }
            }
        };
        tokio::select! {
            _ = cancel.cancelled() => {}
            _ = read => {}
            _ = write => {}
        }
        self.conns.remove(id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skylane_model::transport::framing::heartbeat;

    #[tokio::test]
    async fn a_connection_is_a_peer_while_it_lasts_and_its_frames_arrive_whole() {
        let streams = Streams::new();
        let (ours, theirs) = tokio::io::duplex(64);
        let (r, w) = tokio::io::split(ours);
        let (mut tr, mut tw) = tokio::io::split(theirs);
        let peer: SocketAddr = ([10, 0, 0, 1], 5760).into();
        let cancel = CancellationToken::new();
        let s = streams.clone();
        let c = cancel.clone();
        let served = tokio::spawn(async move { s.serve(peer, r, w, &c).await });
        // The frame goes in three pieces, with garbage before it.
        let f = heartbeat(3);
        let sent = [&[0x55, 0x00][..], &f].concat();
        for piece in sent.chunks(7) {
            tw.write_all(piece).await.unwrap();
        }
        let mut buf = vec![0u8; 65536];
        let mut got = Vec::new();
        let mut resyncs = 0;
        while got.len() < f.len() {
            let (n, from, r) = streams.recv(&mut buf).await;
            assert_eq!(from, peer);
            got.extend_from_slice(&buf[..n]);
            resyncs += r;
        }
        assert_eq!((got, resyncs), (f.clone(), 1));
        assert_eq!(streams.peers(), vec![peer]);
        assert!(streams.send_to(&f, peer));
        assert!(
            !streams.send_to(&f, ([10, 0, 0, 2], 1).into()),
            "no such peer"
        );
        let mut back = vec![0u8; f.len()];
        tr.read_exact(&mut back).await.unwrap();
        assert_eq!(back, f);
        // The far end goes away with half a frame sent: the connection is dropped.
        tw.write_all(&f[..5]).await.unwrap();
        drop((tw, tr));
        let (n, _, r) = streams.recv(&mut buf).await;
        assert_eq!((n, r), (0, 1), "the cut frame counts once");
        served.await.unwrap();
        assert!(streams.peers().is_empty());
        assert!(!streams.send_to(&f, peer));
    }
}
