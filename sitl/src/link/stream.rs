//! What the SITL's byte-stream links (TCP, serial) share: the open connections of a link,
//! each read by its own thread through a [`Framer`] (only whole, CRC-valid frames go to the
//! main loop, one [`Inbound`] per read that held any) and written by its own thread from a
//! bounded queue, so that a stalled peer never blocks the physics loop: a full queue drops the
//! frame (counted in [`LinkStats::overflow`]). A connection that ends, on either side, stops
//! being a peer at once.

use std::io::{ErrorKind, Read, Write};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};

use mavlink::Message;
use mavlink::dialects::common::MavMessage;
use skylane_model::framing::Framer;

use super::{Inbound, LinkStats};

/// Frames queued for one connection before it drops more.
const SEND_QUEUE: usize = 256;
/// Bytes asked for per read.
const READ_SIZE: usize = 4096;

/// One open connection.
#[derive(Debug)]
struct Conn {
    id: u64,
    peer: SocketAddr,
    out: SyncSender<Arc<[u8]>>,
}

/// The connections of one stream link, and whether the link was closed (the SITL stopped).
#[derive(Debug, Default)]
pub(super) struct Conns {
    list: Mutex<Vec<Conn>>,
    next_id: AtomicU64,
    /// Set when the link is dropped: every thread of the link ends at its next wake-up.
    pub(super) closed: AtomicBool,
}

/// Why a read loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum End {
    /// The link was closed.
    Closed,
    /// The peer or the device went away (end of stream, an error, the writer failed).
    Gone,
}

impl Conns {
    /// The peers connected now.
    pub(super) fn peers(&self) -> Vec<SocketAddr> {
        self.list
            .lock()
            .map(|l| l.iter().map(|c| c.peer).collect())
            .unwrap_or_default()
    }

    /// How many connections are open.
    pub(super) fn len(&self) -> usize {
        self.list.lock().map(|l| l.len()).unwrap_or(0)
    }

    fn is_open(&self, id: u64) -> bool {
        self.list
            .lock()
            .map(|l| l.iter().any(|c| c.id == id))
            .unwrap_or(false)
    }

    fn remove(&self, id: u64) {
        if let Ok(mut l) = self.list.lock() {
            l.retain(|c| c.id != id);
        }
    }

    /// Queues `bytes` for the newest connection to `to`; false if there is none or its queue
    /// is full.
    pub(super) fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        let out = match self.list.lock() {
            Ok(l) => l.iter().rev().find(|c| c.peer == to).map(|c| c.out.clone()),
            Err(_) => None,
        };
        out.is_some_and(|o| o.try_send(Arc::from(bytes)).is_ok())
    }

    /// Queues `bytes` for every connection; returns how many refused it (queue full).
    pub(super) fn broadcast(&self, bytes: &[u8]) -> u64 {
        let frame: Arc<[u8]> = Arc::from(bytes);
        let Ok(l) = self.list.lock() else { return 0 };
        l.iter()
            .filter(|c| matches!(c.out.try_send(frame.clone()), Err(TrySendError::Full(_))))
            .count() as u64
    }

    /// Serves one connection on the calling thread until it ends: `writer` gets a thread of
    /// its own, `reader` is read here (it must wake up now and then, by a read timeout, so that
    /// a closed link is noticed). `gone` tells, after a read of 0 bytes, whether the peer went
    /// away (TCP: always; a tty: when its device node is gone) or it was only a timeout.
    #[expect(clippy::too_many_arguments, reason = "one connection's whole context")]
    pub(super) fn serve(
        self: &Arc<Self>,
        link: usize,
        peer: SocketAddr,
        mut reader: impl Read,
        mut writer: impl Write + Send + 'static,
        tx: &SyncSender<Inbound>,
        stats: &LinkStats,
        gone: impl Fn() -> bool,
    ) -> End {
        let (out, queue) = sync_channel::<Arc<[u8]>>(SEND_QUEUE);
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut l) = self.list.lock() {
            l.push(Conn { id, peer, out });
        }
        let conns = self.clone();
        let spawned = std::thread::Builder::new()
            .name(format!("sitl-tx-{link}"))
            .spawn(move || {
                for frame in queue {
                    if writer.write_all(&frame).is_err() {
                        break;
                    }
                }
                conns.remove(id);
            });
        if spawned.is_err() {
            self.remove(id);
            return End::Gone;
        }
        let mut framer = Framer::new(MavMessage::extra_crc);
        let mut buf = vec![0u8; READ_SIZE];
        let end = loop {
            if self.closed.load(Ordering::Relaxed) {
                break End::Closed;
            }
            if !self.is_open(id) {
                break End::Gone;
            }
            let n = match reader.read(&mut buf) {
                Ok(0) if gone() => break End::Gone,
                Ok(n) => n,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => 0,
                Err(e) if e.kind() == ErrorKind::Interrupted => 0,
                Err(_) => break End::Gone,
            };
            let mut frames = Vec::new();
            let p = framer.push(&buf[..n], &mut frames);
            stats.resyncs.fetch_add(p.resyncs, Ordering::Relaxed);
            if p.frames == 0 {
                continue;
            }
            let pkt = Inbound {
                link,
                from: peer,
                bytes: frames,
            };
            match tx.try_send(pkt) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => {
                    stats.overflow.fetch_add(1, Ordering::Relaxed);
                }
                Err(TrySendError::Disconnected(_)) => break End::Closed,
            }
        };
        if framer.pending() > 0 {
            stats.resyncs.fetch_add(1, Ordering::Relaxed);
        }
        // Dropping the queue's sender ends the writer thread.
        self.remove(id);
        end
    }
}
