//! `tcpin:HOST:PORT` (listen; every client is a peer while connected, at most
//! [`MAX_CLIENTS`]) and `tcpout:HOST:PORT` (connect to one server; refused or dropped: try
//! again with the shared [`Backoff`], 100 ms doubling to 5 s, until the SITL stops). Threads
//! only, like the UDP links.
//!
//! Owns only the accepting and connecting threads and the tick they wait in; imports the
//! transport layer and its siblings.

use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::SyncSender;
use std::time::Duration;

use skylane_model::transport::backoff::{Backoff, CONNECT_TIMEOUT};
use skylane_model::transport::peers::MAX_CLIENTS;

use super::stream::{Conns, End};
use super::{Inbound, LinkError, LinkStats};

/// How often a waiting thread looks whether the link was closed.
pub(super) const TICK: Duration = Duration::from_millis(50);

/// Sleeps `d` in ticks; false if the link was closed meanwhile.
pub(super) fn pause(conns: &Conns, d: Duration) -> bool {
    let mut left = d;
    while !left.is_zero() {
        if conns.closed.load(Ordering::Relaxed) {
            return false;
        }
        let step = left.min(TICK);
        std::thread::sleep(step);
        left -= step;
    }
    !conns.closed.load(Ordering::Relaxed)
}

/// Serves one TCP connection on the calling thread.
fn serve(
    conns: &Arc<Conns>,
    link: usize,
    stream: TcpStream,
    tx: &SyncSender<Inbound>,
    stats: &LinkStats,
) -> End {
    let Ok(peer) = stream.peer_addr() else {
        return End::Gone;
    };
    let _ = stream.set_nodelay(true);
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(TICK));
    let Ok(writer) = stream.try_clone() else {
        return End::Gone;
    };
    let end = conns.serve(link, peer, &stream, writer, tx, stats, || true);
    // Wakes a writer blocked on a peer that stopped reading.
    let _ = stream.shutdown(Shutdown::Both);
    end
}

/// Binds a `tcpin` link and starts its accepting thread.
pub(super) fn listen(
    link: usize,
    url: &str,
    at: SocketAddr,
    conns: Arc<Conns>,
    tx: SyncSender<Inbound>,
    stats: Arc<LinkStats>,
) -> Result<SocketAddr, LinkError> {
    let listener = TcpListener::bind(at).map_err(|cause| LinkError::Listen {
        url: url.to_owned(),
        addr: at,
        cause,
    })?;
    let local = listener.local_addr().map_err(LinkError::socket(url))?;
    listener
        .set_nonblocking(true)
        .map_err(LinkError::socket(url))?;
    std::thread::Builder::new()
        .name(format!("sitl-accept-{link}"))
        .spawn(move || {
            while !conns.closed.load(Ordering::Relaxed) {
                let stream = match listener.accept() {
                    Ok((s, _)) => s,
                    Err(_) => {
                        std::thread::sleep(TICK);
                        continue;
                    }
                };
                if conns.len() >= MAX_CLIENTS {
                    continue;
                }
                let (c, t, s) = (conns.clone(), tx.clone(), stats.clone());
                let _ = std::thread::Builder::new()
                    .name(format!("sitl-rx-{link}"))
                    .spawn(move || serve(&c, link, stream, &t, &s));
            }
        })
        .map_err(LinkError::thread(url, "listener"))?;
    Ok(local)
}

/// Starts the connecting thread of a `tcpout` link.
pub(super) fn connect(
    link: usize,
    url: &str,
    server: SocketAddr,
    conns: Arc<Conns>,
    tx: SyncSender<Inbound>,
    stats: Arc<LinkStats>,
) -> Result<(), LinkError> {
    std::thread::Builder::new()
        .name(format!("sitl-rx-{link}"))
        .spawn(move || {
            let mut backoff = Backoff::new();
            loop {
                if let Ok(stream) = TcpStream::connect_timeout(&server, CONNECT_TIMEOUT) {
                    if serve(&conns, link, stream, &tx, &stats) == End::Closed {
                        return;
                    }
                    backoff.reset();
                }
                if !pause(&conns, backoff.wait()) {
                    return;
                }
                // An attempt that fails again waits twice as long; one that connects resets it.
                backoff.failed();
            }
        })
        .map(|_| ())
        .map_err(LinkError::thread(url, "connector"))
}
