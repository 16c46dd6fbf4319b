//! What the SITL's byte-stream links (TCP, serial) share: the open connections of a link,
//! each read by its own thread through a [`Cutter`] (only whole, CRC-valid frames go to the
//! main loop, one [`Inbound`] per read that held any) and written by its own thread from a
//! bounded queue, so that a stalled peer never blocks the physics loop: a full queue drops the
//! frame (counted in [`LinkStats::overflow`]). A connection that ends, on either side, stops
//! being a peer at once.
//!
//! Owns only the threads and queues; the connection table ([`peers::Conns`]) and the frame
//! cutting ([`Cutter`]) are the transport layer's. Imports the transport layer, `std` and
//! `mavlink` (the common dialect's CRC_EXTRA).

use std::io::{ErrorKind, Read, Write};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};

use mavlink::Message;
use mavlink::dialects::common::MavMessage;
use skylane_model::transport::peers;
use skylane_model::transport::stream::Cutter;

use super::{Inbound, LinkStats};

/// Frames queued for one connection before it drops more.
const SEND_QUEUE: usize = 256;

/// The connections of one stream link, and whether the link was closed (the SITL stopped).
#[derive(Debug, Default)]
pub(super) struct Conns {
    table: peers::Conns<SyncSender<Arc<[u8]>>>,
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
        self.table.peers()
    }

    /// How many connections are open.
    pub(super) fn len(&self) -> usize {
        self.table.len()
    }

    /// Queues `bytes` for the newest connection to `to`; false if there is none or its queue
    /// is full.
    pub(super) fn send_to(&self, bytes: &[u8], to: SocketAddr) -> bool {
        let out = self.table.sender_to(to);
        out.is_some_and(|o| o.try_send(Arc::from(bytes)).is_ok())
    }

    /// Queues `bytes` for every connection; returns how many refused it (queue full).
    pub(super) fn broadcast(&self, bytes: &[u8]) -> u64 {
        let frame: Arc<[u8]> = Arc::from(bytes);
        let mut refused = 0;
        self.table.each_sender(|o| {
            if matches!(o.try_send(frame.clone()), Err(TrySendError::Full(_))) {
                refused += 1;
            }
        });
        refused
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
        let id = self.table.add(peer, out);
        let conns = self.clone();
        let spawned = std::thread::Builder::new()
            .name(format!("sitl-tx-{link}"))
            .spawn(move || {
                for frame in queue {
                    if writer.write_all(&frame).is_err() {
                        break;
                    }
                }
                conns.table.remove(id);
            });
        if spawned.is_err() {
            self.table.remove(id);
            return End::Gone;
        }
        let mut cutter = Cutter::new(MavMessage::extra_crc);
        let end = loop {
            if self.closed.load(Ordering::Relaxed) {
                break End::Closed;
            }
            if !self.table.is_open(id) {
                break End::Gone;
            }
            let n = match reader.read(cutter.buf()) {
                Ok(0) if gone() => break End::Gone,
                Ok(n) => n,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => 0,
                Err(e) if e.kind() == ErrorKind::Interrupted => 0,
                Err(_) => break End::Gone,
            };
            let cut = cutter.cut(n);
            stats.resyncs.fetch_add(cut.resyncs, Ordering::Relaxed);
            if cut.count == 0 {
                continue;
            }
            let pkt = Inbound {
                link,
                from: peer,
                bytes: cut.frames,
            };
            match tx.try_send(pkt) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => {
                    stats.overflow.fetch_add(1, Ordering::Relaxed);
                }
                Err(TrySendError::Disconnected(_)) => break End::Closed,
            }
        };
        if cutter.cut_short() {
            stats.resyncs.fetch_add(1, Ordering::Relaxed);
        }
        // Dropping the queue's sender ends the writer thread.
        self.table.remove(id);
        end
    }
}
