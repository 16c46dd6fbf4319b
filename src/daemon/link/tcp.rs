//! `tcpin:HOST:PORT` (listen; every client is a peer while it is connected, at most 16) and
//! `tcpout:HOST:PORT` (connect to one server; when the connection is refused or drops, try
//! again with a backoff from 100 ms doubling to 5 s, for ever: the daemon never exits because
//! an autopilot or a router restarted). Each connection is served by [`Streams::serve`].

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use tokio::net::{TcpListener, TcpStream};
use tokio::task::JoinSet;
use tokio_util::sync::CancellationToken;

use super::stream::Streams;

/// Clients a `tcpin` link serves at once; one more is refused (closed at once).
const MAX_CLIENTS: usize = 16;
/// The first wait before reconnecting, and the wait after a connection that was up.
const BACKOFF_MIN: Duration = Duration::from_millis(100);
/// The longest wait between two connection attempts.
const BACKOFF_MAX: Duration = Duration::from_secs(5);
/// How long one connection attempt may take (a peer that drops SYNs would otherwise hold it
/// for the kernel's two minutes).
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// The next wait after `now` failed.
pub(super) fn backoff(now: Duration) -> Duration {
    (now * 2).min(BACKOFF_MAX)
}

/// Binds the listening socket of a `tcpin` link (an error names the URL).
pub(super) async fn listen(url: &str, at: SocketAddr) -> Result<TcpListener, String> {
    TcpListener::bind(at)
        .await
        .map_err(|e| format!("'{url}': cannot listen on {at}: {e}"))
}

/// Accepts clients until `cancel`, serving each; waits for them to end before it returns.
pub(super) async fn accept(
    url: String,
    listener: TcpListener,
    streams: Arc<Streams>,
    cancel: CancellationToken,
) {
    let mut clients = JoinSet::new();
    loop {
        let (stream, peer) = tokio::select! {
            _ = cancel.cancelled() => break,
            Some(_) = clients.join_next(), if !clients.is_empty() => continue,
            r = listener.accept() => match r {
                Ok(x) => x,
                Err(e) => {
                    // Out of descriptors, or a client that reset before we took it.
                    tracing::debug!("'{url}': accept failed: {e}");
                    tokio::select! {
                        _ = cancel.cancelled() => break,
                        _ = tokio::time::sleep(BACKOFF_MIN) => continue,
                    }
                }
            },
        };
        if streams.len() >= MAX_CLIENTS {
            tracing::warn!("'{url}': refused {peer}: {MAX_CLIENTS} clients already");
            continue;
        }
        let _ = stream.set_nodelay(true);
        tracing::info!("'{url}': client {peer} connected");
        let (s, c, u) = (streams.clone(), cancel.clone(), url.clone());
        clients.spawn(async move {
            let (r, w) = stream.into_split();
            s.serve(peer, r, w, &c).await;
            if !c.is_cancelled() {
                tracing::info!("'{u}': client {peer} gone");
            }
        });
    }
    while clients.join_next().await.is_some() {}
}

/// Connects to `server` and serves the connection, again and again, until `cancel`.
pub(super) async fn connect(
    url: String,
    server: SocketAddr,
    streams: Arc<Streams>,
    cancel: CancellationToken,
) {
    let mut wait = BACKOFF_MIN;
    let mut down_logged = false;
    loop {
        let attempt = tokio::time::timeout(CONNECT_TIMEOUT, TcpStream::connect(server));
        let result = tokio::select! {
            _ = cancel.cancelled() => return,
            r = attempt => r,
        };
        match result {
            Ok(Ok(stream)) => {
                let _ = stream.set_nodelay(true);
                tracing::info!("'{url}': connected to {server}");
                let (r, w) = stream.into_split();
                streams.serve(server, r, w, &cancel).await;
                if cancel.is_cancelled() {
                    return;
                }
                tracing::warn!("'{url}': connection to {server} lost; reconnecting");
                wait = BACKOFF_MIN;
                down_logged = true;
            }
            Ok(Err(e)) => {
                if !down_logged {
                    tracing::warn!("'{url}': cannot connect to {server}: {e}; retrying");
                    down_logged = true;
                }
            }
            Err(_) => {
                if !down_logged {
                    tracing::warn!("'{url}': no answer from {server}; retrying");
                    down_logged = true;
                }
            }
        }
        tokio::select! {
            _ = cancel.cancelled() => return,
            _ = tokio::time::sleep(wait) => {}
        }
        wait = backoff(wait);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_backoff_doubles_up_to_its_cap() {
        let mut w = BACKOFF_MIN;
        let mut seen = vec![w];
        for _ in 0..10 {
            w = backoff(w);
            seen.push(w);
        }
        assert_eq!(seen[1], Duration::from_millis(200));
        assert_eq!(seen[5], Duration::from_millis(3200));
        assert!(seen[6..].iter().all(|&w| w == BACKOFF_MAX), "{seen:?}");
    }
}
